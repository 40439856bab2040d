"""The numbers of a reach task that may change without recompiling: a frozen pytree.

:class:`~neuroarm.tasks.reach.ReachTask` is static (hashed by ``jit``): its arm, step limit, input
blocks, mode and which features are on fix the traced program. The numbers below only scale or
compare values, so the task step takes them as ``params`` (``ReachTask.step(..., params=)``);
``ReachTask.split()`` gives a structure whose numbers are placeholders plus these parameters, and
a jitted rollout that receives the parameters as an argument
(``rollout(..., task_params=)``) then reuses one compilation for any values.

What stays in the structure: whether the safety filter and each noise source are on (a margin or
a noise level of 0 removes code, not just a term), and everything that fixes array shapes.
"""

from __future__ import annotations

import dataclasses

import jax


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TaskParams:
    """Tunable numbers of a reach task (floats, or scalar arrays when traced).

    Attributes:
        max_delta: largest joint change per step, rad.
        stop_threshold: the stop output ends the episode above this value.
        max_cartesian: ``cartesian`` mode's largest tool displacement per axis and step, m.
        safety_margin: the safety filter's clearance, m (on/off is structure).
        sensor_noise: std of the position readings' noise, m (on/off is structure).
        actuation_noise: std of the executed joint steps' noise, rad (on/off is structure).
        link_radius: radius of every link capsule, m.
        sensor_range: range of the obstacle sensors, m.
    """

    max_delta: float | jax.Array
    stop_threshold: float | jax.Array
    max_cartesian: float | jax.Array
    safety_margin: float | jax.Array
    sensor_noise: float | jax.Array
    actuation_noise: float | jax.Array
    link_radius: float | jax.Array
    sensor_range: float | jax.Array


TUNABLE = tuple(f.name for f in dataclasses.fields(TaskParams))
# numbers whose zero / non-zero switches a feature (kept in the structure as 0.0 or SWITCH_ON's value)
SWITCHES = ("safety_margin", "sensor_noise", "actuation_noise")
# an "on" switch's placeholder: a margin of 5 cm passes every residual base's check (straight-clear's
# 0 < margin < 8 cm) and differs from every protocol's own 1 cm, so a traced program that read the
# placeholder instead of its argument would show (tests/tasks/test_params.py)
SWITCH_ON = {"safety_margin": 0.05, "sensor_noise": 1.0, "actuation_noise": 1.0}
