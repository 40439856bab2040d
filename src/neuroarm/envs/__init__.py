"""Gymnasium environments over the same reach task (issue 8 part 1); importing registers them.

``neuroarm/Reach-v0``: thesis multi-step reaching (thesis §3.2.3, protocol ``thesis-multistep``),
one target per episode, stepped by :class:`neuroarm.tasks.ReachTask` itself (no second copy of
the kinematics). ``gymnasium.make_vec(..., num_envs=N)`` gives the native batched
:class:`~neuroarm.envs.vector.ReachVectorEnv`.
``neuroarm/ReachGoal-v0``: the same task with a dict observation (``observation`` = joint
angles, ``achieved_goal`` = tool, ``desired_goal`` = target) and a vectorised
``compute_reward(achieved_goal, desired_goal, info)``, for Stable-Baselines3's HER.

Units and rules:
- observation (Reach-v0, Box float32, 11 values): the 6 joint angles (rad, within the joint
  limits), the target x, y (m) and target - tool x, y, z (m); bounds on positions are +-1 x
  (target) and +-2 x (relative) the arm's reach (0.80 m).
- action (Box float32, 6 values in [-1, 1]): the change of each joint is ``action * 5 deg``
  (``clip(action, -1, 1) * max_delta`` radians), then clipped to the joint limits. The thesis
  controllers' stop output is not part of the action: under a reward of minus the distance at
  every step, a stop that ends the episode would pay an agent for stopping at once. Episodes end
  by the tolerance or the time limit instead.
- reward: minus the tool-target distance after the step, metres; ``info`` holds the term
  (``reward_distance``), ``distance`` (m) and ``is_success`` (distance < tolerance).
- ``terminated``: the tool is within ``tolerance`` of the target (default 0.01 m = 1 cm; pass
  ``terminate_on_success=False`` to run to the limit, e.g. with HER, which relabels rewards but
  not terminations). ``truncated``: after the protocol's step limit (thesis 20, report and
  arm-reach 30; ``env.spec.max_episode_steps``), from gymnasium's ``TimeLimit`` wrapper that the
  registered entry point puts around the env, never from the task; ``gymnasium.make(...,
  max_episode_steps=N)`` adds a shorter one.
- reset: the protocol's start pose; the target is ``options={"target": (x, y, z)}`` or drawn
  from the protocol's target family (thesis: uniform on the floor sector, radius 0.25-0.45 m,
  azimuth +-60 deg, z = 0) with the env's ``np_random``, so ``reset(seed=...)`` is reproducible.
- other protocols: ``gymnasium.make("neuroarm/Reach-v0", protocol="toy-reach")`` (10 steps).
- any arm: ``gymnasium.make("neuroarm/Reach-v0", arm="ur5")``, ``arm="my_arm.yaml"`` (docs/arms.md)
  or ``arm="robot.urdf"`` replaces the protocol's arm (default protocol then ``arm-reach``, 30
  steps); targets are drawn from poses of that arm within +-60 deg of its start (``arm-poses``).
  ``scene=None`` only, for now (scene files do not exist yet).
- ``render_mode="rgb_array"``: ``env.render()`` is an (H, W, 3) uint8 frame, top (x-y) and side
  (x-z) views of the arm, tool, target and obstacles (:mod:`neuroarm.envs.render`);
  ``"human"`` opens a window where a display exists, and is refused with a ValueError elsewhere.

``neuroarm/ReachObstacles-v0``: the report's obstacle task (protocol ``report-obstacles``, 30
steps): a sphere between start and target, collisions along the whole arm terminate the episode
with an extra reward of -1 (``info["reward_collision"]``), observation = the protocol's 15 inputs
(joints, target - tool in 10 cm units, range sensors); see :class:`~neuroarm.envs.reach.ReachObstaclesEnv`.

>>> import gymnasium as gym
>>> env = gym.make("neuroarm/Reach-v0")
>>> obs, info = env.reset(seed=0)
>>> env.spec.max_episode_steps, obs.shape
(20, (11,))
>>> gym.make("neuroarm/Reach-v0", protocol="report-reach").spec.max_episode_steps
30
"""

from __future__ import annotations

import gymnasium as gym

from neuroarm.envs.reach import ReachEnv, ReachGoalEnv, ReachObstaclesEnv
from neuroarm.envs.vector import ReachVectorEnv

__all__ = ["ENV_IDS", "ReachEnv", "ReachGoalEnv", "ReachObstaclesEnv", "ReachVectorEnv"]

# No max_episode_steps here: each entry point wraps its env in a TimeLimit at the protocol's n_steps.
_REGISTRATIONS = {
    "neuroarm/Reach-v0": dict(entry_point="neuroarm.envs.reach:make_reach",
                              vector_entry_point="neuroarm.envs.vector:ReachVectorEnv"),
    "neuroarm/ReachGoal-v0": dict(entry_point="neuroarm.envs.reach:make_reach_goal"),
    "neuroarm/ReachObstacles-v0": dict(entry_point="neuroarm.envs.reach:make_reach_obstacles"),
}
ENV_IDS = tuple(_REGISTRATIONS)

for _id, _kw in _REGISTRATIONS.items():
    if _id not in gym.registry:  # re-importing (e.g. importlib.reload) must not warn about overriding
        gym.register(_id, **_kw)
