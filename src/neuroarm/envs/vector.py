"""A native batched ``VectorEnv``: N episodes of ``neuroarm/Reach-v0`` in one jitted task step.

``gymnasium.make_vec("neuroarm/Reach-v0", num_envs=N)`` builds it. Observations are (N, F),
actions (N, n_active), rewards / terminations / truncations (N,). Autoreset follows Gymnasium's
default ``NEXT_STEP`` mode: the step after an episode ends ignores that env's action and returns
its reset observation with reward 0 and both flags False (https://farama.org/Vector-Autoreset-Mode).
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from neuroarm.envs import core
from neuroarm.experiments.protocols import get_protocol


class ReachVectorEnv(VectorEnv):
    """``num_envs`` reaching episodes stepped together; the same rules as :class:`~neuroarm.envs.reach.ReachEnv`.

    Truncation at ``max_episode_steps`` (default: the protocol's step limit) is counted here (a
    vector env has no ``TimeLimit`` wrapper), as in Gymnasium's own ``CartPoleVectorEnv``. ``arm``
    and ``scene`` as in :class:`~neuroarm.envs.reach.ReachEnv`.

    >>> envs = ReachVectorEnv(num_envs=4)
    >>> obs, info = envs.reset(seed=0)
    >>> obs.shape, envs.action_space.shape
    ((4, 11), (4, 6))
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, protocol: str | None = None, max_episode_steps: int | None = None,
                 tolerance: float = core.DEFAULT_TOLERANCE, terminate_on_success: bool = True, arm=None,
                 scene=None) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        core.check_scene(scene)
        arm = core.resolve_arm(arm)
        protocol = protocol or ("thesis-multistep" if arm is None else "arm-reach")
        if max_episode_steps is None:
            max_episode_steps = get_protocol(protocol).n_steps
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.num_envs, self.max_episode_steps, self.protocol = int(num_envs), int(max_episode_steps), protocol
        self.tolerance = core.check_tolerance(tolerance)
        self.terminate_on_success = bool(terminate_on_success)
        self.task = core.env_task(protocol, arm=arm)
        self.single_observation_space = core.observation_box(self.task)
        self.single_action_space = core.action_box(self.task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._state = None
        self._targets = np.zeros((3, self.num_envs), np.float32)  # (3, N) metres, feature first
        self._steps = np.zeros(self.num_envs, np.int64)
        self._prev_done = np.zeros(self.num_envs, bool)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset all envs; targets are ``options["targets"]`` (N, 3) metres or drawn with ``self.np_random``."""
        super().reset(seed=seed)
        if options and "targets" in options:
            targets = core.check_target(options["targets"], self.num_envs)
        else:
            targets = core.sample_targets(self.protocol, self.np_random, self.num_envs, self.task)
        self._targets = np.ascontiguousarray(targets.T, np.float32)
        self._state, obs, d = core.reset(self.task, jnp.asarray(self._targets))
        self._steps[:] = 0
        self._prev_done[:] = False
        return np.array(obs.T, np.float32), {"distance": np.asarray(d, np.float64)}

    def step(self, actions):
        """Step all envs with ``actions`` (N, n_active) in [-1, 1] (times ``max_delta`` radians)."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, np.float32)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {actions.shape}")
        resetting = self._prev_done.copy()
        if resetting.any():
            self._targets[:, resetting] = core.sample_targets(self.protocol, self.np_random, int(resetting.sum()),
                                                              self.task).T
        self._state, obs, d = core.step_autoreset(self.task, self._state, jnp.asarray(actions.T),
                                                  jnp.asarray(resetting), jnp.asarray(self._targets))
        d = np.asarray(d, np.float64)
        self._steps = np.where(resetting, 0, self._steps + 1)
        success = d < self.tolerance
        terminated = success & ~resetting if self.terminate_on_success else np.zeros(self.num_envs, bool)
        truncated = (self._steps >= self.max_episode_steps) & ~resetting
        reward = np.where(resetting, 0.0, -d)
        self._prev_done = terminated | truncated
        info = {"distance": d, "reward_distance": reward.copy(), "is_success": success & ~resetting}
        return np.array(obs.T, np.float32), reward, terminated, truncated, info
