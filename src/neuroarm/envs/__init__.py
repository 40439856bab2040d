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
  not terminations). ``truncated``: after 20 steps, from gymnasium's ``TimeLimit`` wrapper
  (``max_episode_steps=20`` in the registration), never from the task.
- reset: the thesis start pose; the target is ``options={"target": (x, y, z)}`` or drawn
  uniformly from the thesis floor sector (radius 0.25-0.45 m, azimuth +-60 deg, z = 0) with the
  env's ``np_random``, so ``reset(seed=...)`` is reproducible.
- other protocols: ``gymnasium.make("neuroarm/Reach-v0", protocol="toy-reach", max_episode_steps=10)``.

``neuroarm/ReachObstacles-v0``: the report's obstacle task (protocol ``report-obstacles``, 30
steps): a sphere between start and target, collisions along the whole arm terminate the episode
with an extra reward of -1 (``info["reward_collision"]``), observation = the protocol's 15 inputs
(joints, target - tool in 10 cm units, range sensors); see :class:`~neuroarm.envs.reach.ReachObstaclesEnv`.

>>> import gymnasium as gym
>>> env = gym.make("neuroarm/Reach-v0")
>>> obs, info = env.reset(seed=0)
>>> env.spec.max_episode_steps, obs.shape
(20, (11,))
"""

from __future__ import annotations

import gymnasium as gym

from neuroarm.envs.reach import ReachEnv, ReachGoalEnv, ReachObstaclesEnv
from neuroarm.envs.vector import ReachVectorEnv

__all__ = ["ENV_IDS", "ReachEnv", "ReachGoalEnv", "ReachObstaclesEnv", "ReachVectorEnv"]

MAX_EPISODE_STEPS = 20  # thesis §3.2.3: 20 steps per reach
REPORT_EPISODE_STEPS = 30  # report §3.1-3.2: at most 30 steps

_REGISTRATIONS = {
    "neuroarm/Reach-v0": dict(entry_point="neuroarm.envs.reach:ReachEnv",
                              vector_entry_point="neuroarm.envs.vector:ReachVectorEnv"),
    "neuroarm/ReachGoal-v0": dict(entry_point="neuroarm.envs.reach:ReachGoalEnv"),
    "neuroarm/ReachObstacles-v0": dict(entry_point="neuroarm.envs.reach:ReachObstaclesEnv",
                                       max_episode_steps=REPORT_EPISODE_STEPS),
}
ENV_IDS = tuple(_REGISTRATIONS)

for _id, _kw in _REGISTRATIONS.items():
    if _id not in gym.registry:  # re-importing (e.g. importlib.reload) must not warn about overriding
        gym.register(_id, **{"max_episode_steps": MAX_EPISODE_STEPS, **_kw})
