"""ReachObstacles-v0: the report's obstacle task through Gymnasium, collisions end episodes."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import neuroarm.envs  # noqa: F401  (registers the ids)
from neuroarm.arms import chain_points, get_arm
from neuroarm.tasks.obstacles import collides


def test_check_env_and_time_limit():
    env = gym.make("neuroarm/ReachObstacles-v0")
    check_env(env.unwrapped)
    assert env.spec.max_episode_steps == 30
    obs, info = env.reset(seed=1)
    assert obs.shape == (15,) and info["obstacle"][3] == pytest.approx(0.08)


def test_collision_terminates_with_penalty_and_matches_the_geometry():
    env = gym.make("neuroarm/ReachObstacles-v0")
    arm = get_arm("oscar6-wrist")
    # the sphere sits on the forearm's sweep when joint 2 goes down from the start pose
    env.reset(seed=0, options={"target": [0.6, 0.0, 0.3], "obstacle": [0.8, 0.0, 0.46, 0.05]})
    sphere = np.array([[0.8, 0.0, 0.46, 0.05]], np.float32)[..., None]  # (K, 4, 1)
    hit_at = lambda q: bool(collides(np.asarray(chain_points(arm, q[None]))[0][..., None], sphere, 0.03)[0])  # noqa: E731
    q_prev = np.asarray(env.unwrapped._state.q, np.float32)
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0, 0.0], np.float32))
        q = np.asarray(env.unwrapped._state.q, np.float32)
        if terminated:
            break
        assert not hit_at(q) and not info["collided"]
        q_prev = q
    assert info["collided"] and terminated and info["reward_collision"] == -1.0
    assert reward == pytest.approx(-info["distance"] - 1.0)
    assert hit_at(q) or hit_at(0.5 * (q + q_prev))  # the task checks halfway and at the end of the step
    with pytest.raises(ValueError, match="obstacle"):
        env.reset(options={"obstacle": [0.1, 0.1, 0.1, -1.0]})
