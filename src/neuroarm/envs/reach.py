"""Single-episode Gymnasium environments over :class:`neuroarm.tasks.ReachTask`.

``ReachEnv`` (``neuroarm/Reach-v0``): the protocol's observation vector. ``ReachGoalEnv``
(``neuroarm/ReachGoal-v0``): a goal-conditioned dict observation for HER. Units and the
episode rules are in the package docstring (:mod:`neuroarm.envs`). The registered entry points
(:func:`make_reach` ...) wrap each in gymnasium's ``TimeLimit`` at its protocol's step limit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from neuroarm.envs import core, render
from neuroarm.experiments.protocols import get_protocol

RENDER_FPS = 10  # frames per second of a "human" window (one frame per step)


class ReachEnv(gym.Env):
    """Reach one target per episode with the protocol's arm, start pose and observation.

    Args:
        protocol: a protocol name (``neuroarm protocols``); ``thesis-multistep`` by default, ``arm-reach``
            when ``arm`` is given.
        tolerance: the episode terminates when the tool is this close to the target, metres.
        terminate_on_success: ``False`` runs every episode to the time limit.
        inputs: observation blocks replacing the protocol's (:data:`neuroarm.tasks.inputs.BLOCKS`).
        arm: a preset name, a DH arm file (.yaml/.toml) or a URDF file replacing the protocol's arm
            (:func:`neuroarm.envs.core.resolve_arm`); targets are then drawn in that arm's reach.
        scene: ``None`` (scene files are not supported yet; a ValueError otherwise).
        render_mode: ``None``, ``"rgb_array"`` (``render()`` returns an (H, W, 3) uint8 frame: top and
            side view of the arm, target and obstacles) or ``"human"`` (a window; needs a display).

    ``max_episode_steps`` is the protocol's step limit (thesis 20, report 30), applied by the
    ``TimeLimit`` wrapper of the registered entry point.

    >>> env = ReachEnv()
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape
    ((11,), (6,))
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(6, np.float32))
    >>> bool(np.isclose(reward, -info["distance"]))
    True
    """

    # "human" only where a window can open (render.human_problem); elsewhere the constructor refuses it
    metadata: dict[str, Any] = {"render_modes": render.render_modes(), "render_fps": RENDER_FPS}
    with_obstacles = False  # the protocols this env takes (envs.core.env_task)
    default_protocols = ("thesis-multistep", "arm-reach")  # without, with an ``arm``

    def __init__(self, protocol: str | None = None, tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True, inputs: tuple[str, ...] | None = None, arm=None,
                 scene=None, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        core.check_scene(scene)
        arm = core.resolve_arm(arm)
        self.protocol = protocol or self.default_protocols[arm is not None]
        self.tolerance = core.check_tolerance(tolerance)
        self.terminate_on_success = bool(terminate_on_success)
        self.task = core.env_task(self.protocol, inputs, obstacles=self.with_obstacles, arm=arm)
        self.max_episode_steps = get_protocol(self.protocol).n_steps
        self.observation_space = core.observation_box(self.task)
        self.action_space = core.action_box(self.task)
        self.render_mode = render_mode
        self._window = render.HumanWindow(RENDER_FPS) if render_mode == "human" else None
        self._renderer = None
        self._state = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at the protocol's pose; the target is ``options["target"]`` (x, y, z metres) or
        drawn with ``self.np_random`` from the protocol's target family (thesis: the floor sector)."""
        super().reset(seed=seed)
        if options and "target" in options:
            target = core.check_target(options["target"])
        else:
            target = core.sample_targets(self.protocol, self.np_random, 1, self.task)[0]
        self._state, obs, d = core.reset(self.task, jnp.asarray(target, jnp.float32))
        self._show()
        return self._observation(obs), {"distance": float(d)}

    def step(self, action):
        """Move each active joint by ``clip(action, -1, 1) * max_delta`` radians (clipped to the joint limits)."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        self._state, obs, d = core.step(self.task, self._state, jnp.asarray(action, jnp.float32))
        observation = self._observation(obs)
        reward, info = self._reward(observation, float(d))
        terminated = self.terminate_on_success and info["is_success"]
        self._show()
        return observation, reward, terminated, False, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the (H, W, 3) uint8 frame of the current state (top and side view: arm,
        tool, target, obstacles); ``human``: shows it in the window; no render mode: ``None``."""
        if self.render_mode is None:
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            self._renderer = render.ArmRenderer(self.task.arm, self.task.n_obstacles)
        s = self._state
        frame = self._renderer.frame(np.asarray(s.q), np.asarray(s.target), np.asarray(s.obstacles))
        if self._window is None:
            return frame
        self._window.show(frame)
        return None

    def close(self) -> None:
        for part in (self._renderer, self._window):
            if part is not None:
                part.close()
        self._renderer = self._window = None

    def _show(self) -> None:
        if self.render_mode == "human":  # gymnasium's rule: a human window follows every reset and step
            self.render()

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
    default_protocols = ("report-obstacles", "report-obstacles")

    def __init__(self, protocol: str | None = None, tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True, inputs: tuple[str, ...] | None = None,
                 collision_penalty: float = 1.0, arm=None, scene=None, render_mode: str | None = None) -> None:
        super().__init__(protocol, tolerance, terminate_on_success, inputs, arm, scene, render_mode)
        self.collision_penalty = float(collision_penalty)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)
        options = options or {}
        target = (core.check_target(options["target"]) if "target" in options
                  else core.sample_targets(self.protocol, self.np_random, 1, self.task)[0])
        if "obstacle" in options:
            sphere = np.asarray(options["obstacle"], np.float64)
            if sphere.shape != (4,) or not np.isfinite(sphere).all() or sphere[3] <= 0:
                raise ValueError(f"options obstacle must be finite (x, y, z, radius > 0) metres, got {options['obstacle']!r}")
        else:
            sphere = get_protocol(self.protocol).obstacles_for(target[None], self.task.arm, self.task.start_pose)[0, 0]
        self._state, obs, d = core.reset(self.task, jnp.asarray(target, jnp.float32), jnp.asarray(sphere[None], jnp.float32))
        self._show()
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

    def __init__(self, protocol: str | None = None, tolerance: float = core.DEFAULT_TOLERANCE,
                 terminate_on_success: bool = True, arm=None, scene=None, render_mode: str | None = None) -> None:
        super().__init__(protocol, tolerance, terminate_on_success, ("joints",), arm, scene, render_mode)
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


def make_reach(**kwargs) -> gym.Env:
    """``neuroarm/Reach-v0``: :class:`ReachEnv` in a ``TimeLimit`` at its protocol's step limit."""
    env = ReachEnv(**kwargs)
    return TimeLimit(env, env.max_episode_steps)


def make_reach_goal(**kwargs) -> gym.Env:
    """``neuroarm/ReachGoal-v0``: :class:`ReachGoalEnv` in a ``TimeLimit`` at its protocol's step limit."""
    env = ReachGoalEnv(**kwargs)
    return TimeLimit(env, env.max_episode_steps)


def make_reach_obstacles(**kwargs) -> gym.Env:
    """``neuroarm/ReachObstacles-v0``: :class:`ReachObstaclesEnv` in a ``TimeLimit`` at its protocol's step limit."""
    env = ReachObstaclesEnv(**kwargs)
    return TimeLimit(env, env.max_episode_steps)
