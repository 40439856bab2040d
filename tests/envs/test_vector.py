"""The native vector env against N single envs, and its NEXT_STEP autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import neuroarm.envs  # noqa: F401 - registers the ids
from neuroarm.envs import ReachVectorEnv
from neuroarm.experiments.protocols import THESIS_SECTOR
from neuroarm.tasks.targets import FloorSector

N = 5


def test_make_vec_builds_the_native_batched_env():
    envs = gym.make_vec("neuroarm/Reach-v0", num_envs=N)
    assert isinstance(envs.unwrapped, ReachVectorEnv)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.unwrapped.max_episode_steps == 20
    assert envs.observation_space.shape == (N, 11) and envs.action_space.shape == (N, 6)


def test_matches_single_envs_step_for_step_then_autoresets():
    targets = FloorSector().uniform(np.random.default_rng(7), N)
    envs = gym.make_vec("neuroarm/Reach-v0", num_envs=N)
    singles = [gym.make("neuroarm/Reach-v0") for _ in range(N)]
    obs, _ = envs.reset(seed=0, options={"targets": targets})
    single_obs = [e.reset(options={"target": t})[0] for e, t in zip(singles, targets)]
    np.testing.assert_allclose(obs, np.stack(single_obs), atol=1e-6)
    rng = np.random.default_rng(1)
    for _ in range(20):
        actions = rng.uniform(-1, 1, (N, 6)).astype(np.float32)
        obs, reward, terminated, truncated, info = envs.step(actions)
        ref = [e.step(a) for e, a in zip(singles, actions)]
        np.testing.assert_allclose(obs, np.stack([r[0] for r in ref]), atol=1e-6)
        np.testing.assert_allclose(reward, [r[1] for r in ref], atol=1e-6)
        assert terminated.tolist() == [r[2] for r in ref] and truncated.tolist() == [r[3] for r in ref]
    assert truncated.all() and not terminated.any()
    # NEXT_STEP: the step after the end ignores the actions and returns reset observations
    obs, reward, terminated, truncated, _ = envs.step(np.ones((N, 6), np.float32))
    reset_obs = np.stack([e.reset(options={"target": t})[0] for e, t in zip(singles, envs.unwrapped._targets.T)])
    np.testing.assert_allclose(obs, reset_obs, atol=1e-6)
    assert (reward == 0).all() and not terminated.any() and not truncated.any()
    new_targets = envs.unwrapped._targets.T.astype(np.float64)
    assert THESIS_SECTOR.contains(new_targets, tol=1e-6).all() and not np.allclose(new_targets, targets)


def test_terminated_env_restarts_alone():
    envs = ReachVectorEnv(num_envs=2)
    _, info = envs.reset(seed=0)
    start_tool = envs.unwrapped._state.tool[:, 0]
    targets = np.stack([np.asarray(start_tool), [0.3, 0.2, 0.0]])  # env 0 starts on its target
    envs.reset(options={"targets": targets})
    zero = np.zeros((2, 6), np.float32)
    _, reward, terminated, truncated, info = envs.step(zero)
    assert terminated.tolist() == [True, False] and info["is_success"].tolist() == [True, False]
    _, reward, terminated, _, _ = envs.step(zero)
    assert reward[0] == 0 and reward[1] < 0 and not terminated.any()
    assert envs._steps.tolist() == [0, 2]
    assert not np.allclose(envs._targets[:, 0], targets[0])


def test_bad_action_shape_is_a_clear_error():
    envs = ReachVectorEnv(num_envs=3)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 6\)"):
        envs.step(np.zeros((2, 6)))
