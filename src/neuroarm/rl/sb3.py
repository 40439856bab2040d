"""Train a Stable-Baselines3 agent for a wall-clock budget and test it like an evolved controller.

One env (sac / td3 by default) is ``neuroarm/Reach-v0``, or ``neuroarm/ReachGoal-v0`` with
``--her``, in SB3's ``DummyVecEnv``; more (ppo: 64) are :class:`BatchedReachVecEnv`, the batched
task behind ``gymnasium.make_vec("neuroarm/Reach-v0")`` with SB3's vector-env interface
(same-step autoreset, ``terminal_observation`` and ``TimeLimit.truncated`` in the infos). Every env runs
the full protocol episode (``terminate_on_success=False``): the test measures the distance after
the last step, so the agent learns to stay at the target, not only to touch it. Observations
are normalised (``VecNormalize``; the statistics are saved beside the model and applied at test).
"""

from __future__ import annotations

import json
import io
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import jax.numpy as jnp
import numpy as np
import stable_baselines3
import torch
from gymnasium import spaces
from stable_baselines3 import PPO, SAC, TD3, HerReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

import neuroarm.envs  # noqa: F401 - registers the environment ids
from neuroarm.envs import core
from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.claim import RunDir
from neuroarm.rl.config import HER_KWARGS, HYPERPARAMETERS, RLConfig
from neuroarm.rl.episodes import env_task, evaluate_policy, observation, restart_where, rl_protocol

MODEL, NORMALIZER = "model.zip", "vecnormalize.npz"
LOG_EVERY_S = 5.0  # seconds between lines of metrics.jsonl


class BatchedReachVecEnv(VecEnv):
    """``num_envs`` episodes of ``neuroarm/Reach-v0`` (or ``-Goal``: ``goal=True``) in one jitted step, for SB3.

    Finished episodes restart in the same step with a target drawn from the protocol's family
    (SB3's autoreset: the returned observation is the new episode's, the last one is in
    ``infos[i]["terminal_observation"]``). Rewards are minus the distance after the step, metres.

    >>> envs = BatchedReachVecEnv(4, seed=0)
    >>> obs = envs.reset()
    >>> obs, reward, done, infos = envs.step(np.zeros((4, 6), np.float32))
    >>> obs.shape, reward.shape, bool(done.any())
    ((4, 11), (4,), False)
    """

    def __init__(self, num_envs: int, protocol: str = "thesis-multistep", goal: bool = False,
                 tolerance: float = core.DEFAULT_TOLERANCE, terminate_on_success: bool = False,
                 seed: int | None = None) -> None:
        self.protocol, self.goal = protocol, goal
        self.max_episode_steps = rl_protocol(protocol).n_steps
        self.tolerance, self.terminate_on_success = core.check_tolerance(tolerance), bool(terminate_on_success)
        self.task = env_task(protocol, goal)
        obs_space = core.observation_box(self.task)
        if goal:
            box = core.position_box(self.task)
            obs_space = spaces.Dict({"observation": obs_space, "achieved_goal": box, "desired_goal": box})
        self.render_mode = None
        super().__init__(num_envs, obs_space, core.action_box(self.task))
        self._rng = np.random.default_rng(seed)
        self._state, self._obs, self._actions = None, None, None
        self._steps = np.zeros(num_envs, np.int64)

    def _targets(self, n: int) -> np.ndarray:
        return np.ascontiguousarray(core.sample_targets(self.protocol, self._rng, n).T, np.float32)  # (3, n)

    def reset(self):
        if self._seeds[0] is not None:
            self._rng = np.random.default_rng(self._seeds[0])
        self._reset_seeds()
        self._state, self._obs, _ = core.reset(self.task, jnp.asarray(self._targets(self.num_envs)))
        self._steps[:] = 0
        return observation(self._state, self._obs, self.goal)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        self._state, self._obs, d = core.step(self.task, self._state, jnp.asarray(self._actions.T))
        d = np.asarray(d, np.float64)
        self._steps += 1
        success = d < self.tolerance
        terminated = success & self.terminate_on_success
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{"distance": float(d[i]), "is_success": bool(success[i]),
                                        "TimeLimit.truncated": bool(truncated[i])} for i in range(self.num_envs)]
        if done.any():
            last = observation(self._state, self._obs, self.goal)
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = ({k: v[i] for k, v in last.items()} if self.goal else last[i])
            targets = np.asarray(self._state.target, np.float32).copy()
            targets[:, done] = self._targets(int(done.sum()))
            self._state, self._obs, _ = restart_where(self.task, self._state, jnp.asarray(done), jnp.asarray(targets))
            self._steps[done] = 0
        return observation(self._state, self._obs, self.goal), -d.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        if method_name == "compute_reward" and self.goal:  # HER relabelling: one call for the whole batch
            return [self.compute_reward(*method_args, **method_kwargs)]
        raise AttributeError(f"{type(self).__name__} has no per-env method {method_name!r}")

    @staticmethod
    def compute_reward(achieved_goal, desired_goal, info) -> np.ndarray:
        """Minus the distance between goals (..., 3) metres, as ``neuroarm/ReachGoal-v0``'s (tested equal)."""
        diff = np.asarray(achieved_goal, np.float32) - np.asarray(desired_goal, np.float32)
        return -np.sqrt((diff * diff).sum(axis=-1))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class TimeBudget(BaseCallback):
    """Stops ``learn`` once ``budget_s`` seconds have passed since ``t0``; logs the training
    episodes' final distances to ``metrics.jsonl`` and shows progress."""

    def __init__(self, t0: float, budget_s: float, metrics_path: Path, label: str, show: bool) -> None:
        super().__init__()
        self.t0, self.budget_s, self.metrics_path, self.label, self.show = t0, budget_s, metrics_path, label, show
        self.episodes, self.recent = 0, []
        self._last_log = self._last_show = t0

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done:  # the info of an episode's last step holds its final distance
                self.episodes += 1
                self.recent = (self.recent + [info["distance"]])[-100:]
        now = time.perf_counter()
        if now - self._last_log >= LOG_EVERY_S:
            self._log(now)
        if self.show and now - self._last_show >= 1.0:
            self._last_show = now
            recent = f"{100 * np.mean(self.recent):.2f} cm" if self.recent else "-"
            print(f"\r{self.label}: {now - self.t0:6.0f}/{self.budget_s:.0f} s, {self.num_timesteps:,} steps, "
                  f"{self.episodes:,} episodes, last 100 final distance {recent}   ",
                  end="", file=sys.stderr, flush=True)
        return now - self.t0 < self.budget_s

    def _log(self, now: float) -> None:
        self._last_log = now
        line = {"wall_s": round(now - self.t0, 3), "timesteps": int(self.num_timesteps), "episodes": self.episodes,
                "recent_final_distance_m": float(np.mean(self.recent)) if self.recent else None}
        with self.metrics_path.open("a") as fh:
            fh.write(json.dumps(line) + "\n")

    def _on_training_end(self) -> None:
        self._log(time.perf_counter())
        if self.show:
            print(file=sys.stderr)


def _make_env(config: RLConfig) -> VecNormalize:
    """One episode at a time: the registered gym env in SB3's ``DummyVecEnv``; more: the batched env."""
    if config.envs == 1:
        env_id = "neuroarm/ReachGoal-v0" if config.her else "neuroarm/Reach-v0"
        steps = rl_protocol(config.protocol).n_steps
        venv = DummyVecEnv([lambda: gym.make(env_id, protocol=config.protocol, terminate_on_success=False,
                                             max_episode_steps=steps)])
    else:
        venv = BatchedReachVecEnv(config.envs, config.protocol, goal=config.her, seed=config.seed)
    return VecNormalize(venv, norm_obs=True, norm_reward=False)


def _make_model(config: RLConfig, env: VecNormalize):
    hp = dict(HYPERPARAMETERS[config.algo])
    common = dict(seed=config.seed, device=config.device, verbose=0)
    policy = "MultiInputPolicy" if config.her else "MlpPolicy"
    if config.algo == "ppo":
        return PPO(policy, env, **hp, **common)
    if config.her:
        hp.update(replay_buffer_class=HerReplayBuffer, replay_buffer_kwargs=dict(HER_KWARGS))
    if config.algo == "td3":
        n = env.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(n), hp.pop("action_noise_std") * np.ones(n))
        return TD3(policy, env, **hp, **common)
    return SAC(policy, env, **hp, **common)


def save_normalizer(env, path) -> None:
    """The observation normaliser's running statistics as arrays (SB3's ``VecNormalize.save``
    pickles the whole wrapper): ``obs_mean``, ``obs_var``, ``count`` (``_<key>`` for each key of a
    dict observation), ``clip_obs``, ``epsilon``."""
    rms = env.obs_rms  # one RunningMeanStd, or one per key of a dict observation (HER)
    arrays = {"clip_obs": np.float64(env.clip_obs), "epsilon": np.float64(env.epsilon)}
    for key, r in (rms.items() if isinstance(rms, dict) else [("", rms)]):
        sfx = f"_{key}" if key else ""
        arrays.update({f"obs_mean{sfx}": r.mean, f"obs_var{sfx}": r.var, f"count{sfx}": np.float64(r.count)})
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_normalizer(path, venv) -> VecNormalize:
    """A ``VecNormalize`` over ``venv`` with the statistics :func:`save_normalizer` wrote (no pickle)."""
    norm = VecNormalize(venv, norm_obs=True, norm_reward=False)
    with np.load(path, allow_pickle=False) as z:
        norm.clip_obs, norm.epsilon = float(z["clip_obs"]), float(z["epsilon"])
        rms = norm.obs_rms
        for key, r in (rms.items() if isinstance(rms, dict) else [("", rms)]):
            sfx = f"_{key}" if key else ""
            r.mean, r.var, r.count = z[f"obs_mean{sfx}"], z[f"obs_var{sfx}"], float(z[f"count{sfx}"])
    norm.training = False
    return norm


def train_and_test(config: RLConfig, run: RunDir, t0: float, progress: bool) -> dict:
    """Train for ``config.minutes`` of wall clock (from ``t0``), save the model into the claimed
    ``run``, test it deterministically on the protocol's targets; returns the summary written to
    ``summary.json``."""
    torch.set_num_threads(config.torch_threads)
    out = run.path
    env = _make_env(config)
    model = _make_model(config, env)
    budget = TimeBudget(t0, 60.0 * config.minutes, out / "metrics.jsonl", f"{config.label} {config.protocol}", progress)
    model.learn(total_timesteps=10**12, callback=budget)  # the callback ends it
    train_wall = time.perf_counter() - t0
    model.save(out / MODEL)
    save_normalizer(env, out / NORMALIZER)
    run.commit()  # the trained model is on disk: only now does it replace an old run
    out = run.path
    env.training = False

    def act(obs):
        return model.predict(env.normalize_obs(obs), deterministic=True)[0]

    metrics = evaluate_policy(act, config.protocol, goal=config.her)
    summary = {
        **config.model_dump(mode="json"), "label": config.label, "n_envs": config.envs,
        "timesteps": int(model.num_timesteps), "episodes": budget.episodes, "train_wall_s": round(train_wall, 3),
        "hyperparameters": {**HYPERPARAMETERS[config.algo], **({"her": HER_KWARGS} if config.her else {}),
                            "normalize_observations": True, "net_arch": model.policy.net_arch},
        "train_mean_distance_m": metrics["train"]["mean_distance_m"],
        "test_mean_distance_m": metrics["test"]["mean_distance_m"], **metrics,
        "model": MODEL, "vecnormalize": NORMALIZER,
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
    }
    summary["wall_s"] = round(time.perf_counter() - t0, 3)
    atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    return summary
