"""The SB3 vector env against the single envs, and the rl-baseline CLI on a few seconds of training."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="rl-baseline needs pip install torch==2.13.0 && pip install -e '.[rl]'")

import neuroarm.envs  # noqa: E402,F401 - registers the ids
from neuroarm.envs.reach import ReachGoalEnv  # noqa: E402
from neuroarm.rl.episodes import evaluate_policy  # noqa: E402
from neuroarm.rl.sb3 import BatchedReachVecEnv  # noqa: E402

N = 4


KEYS = ("observation", "achieved_goal", "desired_goal")


def flat(obs, i=None):
    """One env's observation as a vector (a dict's entries concatenated); ``i``: its row of a batch."""
    if isinstance(obs, dict):
        return np.concatenate([obs[k] if i is None else obs[k][i] for k in KEYS])
    return obs if i is None else obs[i]


@pytest.mark.parametrize("goal", [False, True])
def test_batched_env_matches_single_envs_then_restarts_in_the_same_step(goal):
    envs = BatchedReachVecEnv(N, goal=goal, seed=0)
    obs = envs.reset()
    targets = np.asarray(envs._state.target).T
    singles = [gym.make("neuroarm/ReachGoal-v0" if goal else "neuroarm/Reach-v0", terminate_on_success=False)
               for _ in range(N)]
    ref = [e.reset(options={"target": t})[0] for e, t in zip(singles, targets)]
    rng = np.random.default_rng(1)
    for t in range(20):
        np.testing.assert_allclose([flat(obs, i) for i in range(N)], [flat(r) for r in ref], atol=1e-6)
        actions = rng.uniform(-1, 1, (N, 6)).astype(np.float32)
        obs, reward, done, infos = envs.step(actions)
        steps = [e.step(a) for e, a in zip(singles, actions)]
        ref = [s[0] for s in steps]
        np.testing.assert_allclose(reward, [s[1] for s in steps], atol=1e-6)
        assert done.all() if t == 19 else not done.any()
    # the last observation is in the infos; the returned one starts a new episode at a new target
    assert all(info["TimeLimit.truncated"] for info in infos)
    last = [flat(info["terminal_observation"]) for info in infos]
    np.testing.assert_allclose(last, [flat(r) for r in ref], atol=1e-6)
    start = flat(singles[0].reset(options={"target": targets[0]})[0])
    np.testing.assert_allclose(flat(obs, 0)[:6], start[:6], atol=1e-6)  # the joints: back at the start pose
    assert not np.allclose(np.asarray(envs._state.target).T, targets)


def test_goal_reward_is_the_goal_envs():
    rng = np.random.default_rng(0)
    a, d = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    np.testing.assert_allclose(BatchedReachVecEnv(1, goal=True).env_method("compute_reward", a, d, {})[0],
                               ReachGoalEnv().compute_reward(a, d, {}), atol=1e-6)


@pytest.mark.parametrize("args", [["--algo", "sac", "--her"], ["--algo", "ppo", "--n-envs", "16"]])
def test_cli_trains_saves_and_tests_like_evaluate(tmp_path, args):
    out = tmp_path / "rl"
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "rl-baseline", *args, "--protocol", "thesis-multistep",
                           "--minutes", "0.05", "--seed", "1", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "median" in proc.stdout and "within 1 cm" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["minutes"] == 0.05 and s["seed"] == 1 and s["timesteps"] >= 1
    assert 3.0 <= s["train_wall_s"] < 60 and s["wall_s"] >= s["train_wall_s"]
    for key in ("mean_distance_m", "median_distance_m", "p95_distance_m", "success_1cm", "success_5cm"):
        assert np.isfinite(s["test"][key]), key
    assert s["test"]["n_targets"] == 1000 and s["train"]["n_targets"] == 50
    # the saved model and normaliser reproduce the summary's test figures
    from stable_baselines3 import PPO, SAC
    from neuroarm.rl.sb3 import load_normalizer

    norm = load_normalizer(out / "vecnormalize.npz", BatchedReachVecEnv(1, goal=s["her"]))
    # HER's buffer needs the env; a small one is enough to act
    model = (SAC if s["algo"] == "sac" else PPO).load(out / "model.zip", env=norm, device="cpu",
                                                      custom_objects={"buffer_size": 100})
    m = evaluate_policy(lambda o: model.predict(norm.normalize_obs(o), deterministic=True)[0], "thesis-multistep",
                        goal=s["her"])
    assert m["test"]["median_distance_m"] == pytest.approx(s["test"]["median_distance_m"], abs=1e-6)


def test_cli_refuses_an_existing_directory(tmp_path):
    (tmp_path / "x").write_text("")
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "rl-baseline", "--algo", "td3", "--minutes", "0.01",
                           "--out", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2 and "not a neuroarm run directory" in proc.stderr and str(tmp_path) in proc.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["x"]
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "rl-baseline", "--algo", "td3", "--minutes", "0.01",
                           "--out", str(tmp_path), "--overwrite"], capture_output=True, text=True)
    assert proc.returncode == 2 and "not a neuroarm run directory" in proc.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["x"]
