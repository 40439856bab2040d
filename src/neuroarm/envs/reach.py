"""Single-episode Gymnasium environments over :class:`neuroarm.tasks.ReachTask`.

``ReachEnv`` (``neuroarm/Reach-v0``): the protocol's observation vector. ``ReachGoalEnv``
(``neuroarm/ReachGoal-v0``): a goal-conditioned dict observation for HER. Units and the
episode rules are in the package docstring (:mod:`neuroarm.envs`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from neuroarm.envs import core
from neuroarm.experiments.protocols import get_protocol


class ReachEnv(gym.Env):
    """Reach one target per episode with the protocol's arm, start pose and observation.

    Args:
        protocol: a protocol name (``neuroarm protocols``); ``thesis-multistep`` by default.
        tolerance: the episode terminates when the tool is this close to the target, metres.
        terminate_on_success: ``False`` runs every episode to the time limit.

    >>> env = ReachEnv()
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape
    ((11,), (6,))
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    >>> bool(np.isclose(reward, -info["distance"]))
    True
    """

    metadata: dict[str, Any] = {"render_modes": []}
    with_obstacles = False  # the protocols this env takes (envs.core.env_task)

    def __init__(self, protocol: str = "thesis-multistep", tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True, inputs: tuple[str, ...] | None = None) -> None:
        self.protocol = protocol
        self.tolerance = core.check_tolerance(tolerance)
        self.terminate_on_success = bool(terminate_on_success)
        self.task = core.env_task(protocol, inputs, obstacles=self.with_obstacles)
        self.observation_space = core.observation_box(self.task)
        self.action_space = core.action_box(self.task)
        self._state = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at the protocol's pose; the target is ``options["target"]`` (x, y, z metres) or
        drawn with ``self.np_random`` from the protocol's target family (thesis: the floor sector)."""
        super().reset(seed=seed)
        if options and "target" in options:
            target = core.check_target(options["target"])
        else:
            target = core.sample_targets(self.protocol, self.np_random, 1)[0]
        self._state, obs, d = core.reset(self.task, jnp.asarray(target, jnp.float32))
        return self._observation(obs), {"distance": float(d)}

    def step(self, action):
        """Move each active joint by ``clip(action, -1, 1) * max_delta`` radians (clipped to the joint limits)."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        self._state, obs, d = core.step(self.task, self._state, jnp.asarray(action, jnp.float32))
        observation = self._observation(obs)
        reward, info = self._reward(observation, float(d))
        terminated = self.terminate_on_success and info["is_success"]
        return observation, reward, terminated, False, info

    def _observation(self, obs) -> Any:
        return np.array(obs, dtype=np.float32)

    def _reward(self, observation, d: float) -> tuple[float, dict[str, Any]]:
        # dense reward = -distance (metres); its single term is reported by name, as brax does
        return -d, {"distance": d, "reward_distance": -d, "is_success": d < self.tolerance}


class ReachObstaclesEnv(ReachEnv):
    """The report's obstacle task (§3.2): a sphere between the start tool position and the target,
    collisions along the whole arm (link capsules), the protocol's inputs (``report-obstacles``: 3
    joint angles, target - tool in 10 cm units, 9 range-sensor readings; docs/protocols.md).

    reward: minus the distance (m), and ``collision_penalty`` once on the step that hits
    (``info["reward_collision"]``); ``terminated`` on reaching within ``tolerance`` or on a
    collision (``info["collided"]``). Reset: ``options={"target": ..., "obstacle": (x, y, z, r)}``,
    or a target drawn from the protocol's family with the sphere at the midpoint.

    >>> env = ReachObstaclesEnv()
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape, info["obstacle"].shape
    ((15,), (3,), (4,))
    """

    with_obstacles = True

    def __init__(self, protocol: str = "report-obstacles", tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True, inputs: tuple[str, ...] | None = None,
                 collision_penalty: float = 1.0) -> None:
        super().__init__(protocol, tolerance, terminate_on_success, inputs)
        self.collision_penalty = float(collision_penalty)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)
        options = options or {}
        target = (core.check_target(options["target"]) if "target" in options
                  else core.sample_targets(self.protocol, self.np_random, 1)[0])
        if "obstacle" in options:
            sphere = np.asarray(options["obstacle"], np.float64)
            if sphere.shape != (4,) or not np.isfinite(sphere).all() or sphere[3] <= 0:
                raise ValueError(f"options obstacle must be finite (x, y, z, radius > 0) metres, got {options['obstacle']!r}")
        else:
            sphere = get_protocol(self.protocol).obstacles_for(target[None], self.task.arm, self.task.start_pose)[0, 0]
        self._state, obs, d = core.reset(self.task, jnp.asarray(target, jnp.float32), jnp.asarray(sphere[None], jnp.float32))
        return self._observation(obs), {"distance": float(d), "obstacle": sphere.astype(np.float32)}

    def step(self, action):
        was_hit = bool(self._state.collided) if self._state is not None else False
        observation, reward, terminated, truncated, info = super().step(action)
        hit = bool(self._state.collided)
        info["collided"] = hit
        info["reward_collision"] = -self.collision_penalty if hit and not was_hit else 0.0
        return observation, reward + info["reward_collision"], terminated or hit, truncated, info


class ReachGoalEnv(ReachEnv):
    """Goal-conditioned reaching for Stable-Baselines3's HER (``neuroarm/ReachGoal-v0``).

    Observation, a dict: ``observation`` = active joint angles (rad), ``achieved_goal`` = tool
    position (m), ``desired_goal`` = target (m). The goal appears only in the goal entries, so a
    relabelled goal stays consistent with the observation. Reward = ``compute_reward``.

    >>> env = ReachGoalEnv()
    >>> obs, _ = env.reset(seed=0)
    >>> sorted(obs), obs["observation"].shape
    (['achieved_goal', 'desired_goal', 'observation'], (6,))
    """

    def __init__(self, protocol: str = "thesis-multistep", tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True) -> None:
        super().__init__(protocol, tolerance, terminate_on_success, inputs=("joints",))
        self.observation_space = spaces.Dict({
            "observation": self.observation_space,
            "achieved_goal": core.position_box(self.task),
            "desired_goal": core.position_box(self.task),
        })

    def _observation(self, obs) -> dict[str, np.ndarray]:
        return {"observation": np.array(obs, dtype=np.float32),
                "achieved_goal": np.array(self._state.tool, dtype=np.float32),
                "desired_goal": np.array(self._state.target, dtype=np.float32)}

    def _reward(self, observation, d: float) -> tuple[float, dict[str, Any]]:
        reward = float(self.compute_reward(observation["achieved_goal"], observation["desired_goal"], {}))
        return reward, {"distance": -reward, "reward_distance": reward, "is_success": -reward < self.tolerance}

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """Minus the distance between goals (..., 3) metres, vectorised over leading axes (HER calls it with a batch)."""
        diff = np.asarray(achieved_goal, np.float32) - np.asarray(desired_goal, np.float32)
        return -np.sqrt((diff * diff).sum(axis=-1))
