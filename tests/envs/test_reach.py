"""Single-episode Gymnasium envs: conformance, reward against independent kinematics, episode rules."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from dh_reference import dh_tool_point
from gymnasium.utils.env_checker import check_env

import neuroarm.envs
from neuroarm.arms import get_arm
from neuroarm.envs import ReachEnv, ReachGoalEnv
from neuroarm.experiments.protocols import THESIS_SECTOR, THESIS_START

ARM = get_arm("thesis6")
DEG = math.pi / 180


def tool_of(q) -> np.ndarray:
    """Tool point from a plain NumPy 4x4 DH matrix product (tests/dh_reference.py), metres."""
    return dh_tool_point(ARM, q)


@pytest.mark.parametrize("env_id", neuroarm.envs.ENV_IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [w for w in caught if "gymnasium" in w.filename], [str(w.message) for w in caught]


def test_reward_is_minus_distance_from_an_independent_dh_product():
    env = gym.make("neuroarm/Reach-v0")
    target = np.array([0.35, -0.12, 0.0])
    obs, _ = env.reset(seed=1, options={"target": target})
    rng = np.random.default_rng(0)
    q = np.array(THESIS_START)
    for _ in range(20):
        action = rng.uniform(-1.5, 1.5, 6).astype(np.float32)  # beyond [-1, 1]: clipped to 5 deg
        obs, reward, terminated, truncated, info = env.step(action)
        q = np.clip(q + np.clip(action, -1, 1) * 5 * DEG, ARM.lower, ARM.upper)
        d = np.linalg.norm(tool_of(q) - target)
        assert reward == pytest.approx(-d, abs=2e-6)
        assert info["reward_distance"] == reward and info["distance"] == pytest.approx(d, abs=2e-6)
        np.testing.assert_allclose(obs[:6], q, atol=2e-6)
        np.testing.assert_allclose(obs[6:8], target[:2], atol=1e-7)
        np.testing.assert_allclose(obs[8:], target - tool_of(q), atol=2e-6)
        assert not terminated
    assert truncated


def test_time_limit_truncates_at_20_steps():
    env = gym.make("neuroarm/Reach-v0")
    assert env.spec.max_episode_steps == 20
    assert any(isinstance(w, gym.wrappers.TimeLimit) for w in _wrappers(env))
    env.reset(seed=0)
    flags = [env.step(np.zeros(6, np.float32))[2:4] for _ in range(20)]
    assert flags == [(False, False)] * 19 + [(False, True)]
    assert env.unwrapped.task.n_steps > 10**6  # the task itself never ends an episode by time


def _wrappers(env):
    while isinstance(env, gym.Wrapper):
        yield env
        env = env.env


@pytest.mark.parametrize("offset, reached", [(0.005, True), (0.02, False)])
def test_terminates_within_1cm(offset, reached):
    env = gym.make("neuroarm/Reach-v0")
    target = tool_of(THESIS_START) + np.array([0.0, offset, 0.0])
    env.reset(options={"target": target})
    _, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    assert reward == pytest.approx(-offset, abs=1e-6)
    assert terminated is reached and info["is_success"] is reached and not truncated


def test_reset_draws_thesis_floor_targets_with_np_random():
    env = ReachGoalEnv()
    targets = np.array([env.reset(seed=s)[0]["desired_goal"] for s in range(5)])
    expected = np.array([THESIS_SECTOR.uniform(np.random.default_rng(s), 1)[0] for s in range(5)])
    np.testing.assert_allclose(targets, expected, atol=1e-7)
    assert THESIS_SECTOR.contains(targets.astype(np.float64), tol=1e-6).all()
    assert len(np.unique(targets[:, 0])) == 5


def test_goal_env_reward_is_compute_reward_and_vectorised():
    env = gym.make("neuroarm/ReachGoal-v0")
    obs, _ = env.reset(seed=3)
    obs, reward, *_ , info = env.step(np.full(6, 0.5, np.float32))
    q = np.clip(np.array(THESIS_START) + 2.5 * DEG, ARM.lower, ARM.upper)
    np.testing.assert_allclose(obs["observation"], q, atol=2e-6)
    np.testing.assert_allclose(obs["achieved_goal"], tool_of(q), atol=2e-6)
    assert reward == pytest.approx(-np.linalg.norm(tool_of(q) - obs["desired_goal"]), abs=2e-6)
    assert reward == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))  # HER relabels a batch at once
    rewards = env.unwrapped.compute_reward(a, b, [info] * 7)
    np.testing.assert_allclose(rewards, -np.linalg.norm(a - b, axis=1), rtol=1e-6)


@pytest.mark.parametrize("make, match", [
    (lambda: ReachEnv(tolerance=0.0), "tolerance must be > 0"),
    (lambda: ReachEnv().reset(options={"target": [0.3, 0.1]}), r"shape \(3,\)"),
    (lambda: ReachEnv().step(np.zeros(6)), "reset"),
])
def test_bad_arguments_raise_clear_errors(make, match):
    with pytest.raises((ValueError, RuntimeError), match=match):
        make()
