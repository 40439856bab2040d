"""The RL baseline's test rollout against the evolution's, its observations, config and install errors
(no Stable-Baselines3 needed)."""

import dataclasses
import sys

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import neuroarm.envs  # noqa: F401 - registers the ids
from neuroarm.errors import UserError
from neuroarm.evaluate import episode_metrics, rollout
from neuroarm.experiments.protocols import get_protocol
from neuroarm.rl import INSTALL_HINT, make_rl_config, require_sb3
from neuroarm.rl.episodes import evaluate_policy, policy_episodes, rl_protocol


def test_policy_rollout_gives_the_evolution_rollouts_metrics():
    protocol = get_protocol("thesis-multistep")
    task = protocol.make_task()
    mlp = protocol.make_mlp(task)
    theta = jax.random.normal(jax.random.PRNGKey(3), (1, mlp.n_params)) * 0.3
    targets = protocol.test_targets()[:200]
    # the envs have no stop; a threshold above the sigmoid's range keeps the evolution's from firing
    ref = episode_metrics(rollout(dataclasses.replace(task, stop_threshold=2.0), mlp, theta, jnp.asarray(targets)))

    def act(obs):  # the network's deltas in the envs' [-1, 1] units: (2 y - 1) * max_delta rad
        y = np.asarray(mlp.apply(theta, jnp.asarray(obs.T)[:, None, :]))[:, 0]
        return (2.0 * y[:-1] - 1.0).T

    got = episode_metrics(policy_episodes(act, "thesis-multistep", targets))
    assert got.keys() == ref.keys()
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-4, abs=1e-6), key
    assert got["mean_steps"] == 20 and 0.01 < got["mean_distance_m"] < 1.0


def test_goal_observations_are_the_goal_envs():
    targets = get_protocol("thesis-multistep").test_targets()[:3]
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 3, 6)).astype(np.float32)
    seen = []

    def act(obs):
        seen.append(obs)
        return actions[len(seen) - 1]

    ep = policy_episodes(act, "thesis-multistep", targets, goal=True)
    for i, target in enumerate(targets):
        env = gym.make("neuroarm/ReachGoal-v0", terminate_on_success=False)
        obs, _ = env.reset(options={"target": target})
        for t in range(20):
            for key in ("observation", "achieved_goal", "desired_goal"):
                np.testing.assert_allclose(seen[t][key][i], obs[key], atol=1e-6)
            obs, reward, *_ = env.step(actions[t, i])
        assert float(ep.final_distance[0, i]) == pytest.approx(-reward, abs=1e-6)


def test_evaluate_policy_reports_train_and_test_sets():
    m = evaluate_policy(lambda obs: np.zeros((len(obs), 2), np.float32), "toy-reach")  # planar2: 2 joints
    assert m["train"]["n_targets"] == 10 and m["test"]["n_targets"] == 100
    assert m["test"]["mean_path_length_m"] == 0.0  # a policy that never moves


@pytest.mark.parametrize("name", ["report-obstacles", "thesis-singlestep"])
def test_protocols_the_envs_cannot_step_are_refused(name):
    with pytest.raises(UserError, match="multi-step protocol without obstacles"):
        rl_protocol(name)


@pytest.mark.parametrize("fields, match", [
    (dict(algo="ppo", her=True, minutes=1), "--her relabels a replay buffer: use it with sac or td3"),
    (dict(algo="a2c", minutes=1), "field 'algo'"),
    (dict(algo="sac", minutes=0), "field 'minutes'"),
    (dict(algo="sac", minutes=1, n_envs=0), "field 'n_envs'"),
])
def test_bad_config_is_one_user_error(fields, match):
    with pytest.raises(UserError, match=match):
        make_rl_config(**fields)


def test_missing_stable_baselines3_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import now fails as if not installed
    with pytest.raises(UserError, match="stable_baselines3 is not installed") as err:
        require_sb3()
    assert INSTALL_HINT in str(err.value) and "torch==2.13.0" in INSTALL_HINT


def test_an_install_found_but_broken_is_one_user_error(tmp_path, monkeypatch):
    import neuroarm.rl as rl

    monkeypatch.setattr(rl, "require_sb3", lambda: None)  # found, as find_spec would say
    monkeypatch.setitem(sys.modules, "neuroarm.rl.sb3", None)  # but importing it fails
    with pytest.raises(UserError, match="importing Stable-Baselines3 / PyTorch failed .*torch==2.13.0"):
        rl.run_rl_baseline(make_rl_config(algo="sac", minutes=1), tmp_path / "out")
