"""How many numbers each observation block and each action mode has: the one table of sizes.

JAX-free, so ``neuroarm protocols`` can print every protocol's network without building a task:
:data:`neuroarm.tasks.inputs.BLOCKS` and :data:`neuroarm.tasks.actions.ACTIONS` take their
sizes from here. A size is a function of anything with the task's shape fields (``arm``,
``n_obstacles``, ``sensor_points``): a :class:`~neuroarm.tasks.reach.ReachTask` or a
:class:`TaskShape`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from neuroarm.arms.spec import Arm

SENSOR_POINTS = (1, 2, -1)  # chain points of the obstacle sensors (ReachTask.sensor_points' default)


def _fixed(n: int) -> Callable:
    return lambda task: n


def has_surfaces(task) -> bool:
    """Whether ``task`` (a ReachTask or TaskShape) has scene primitives or a floor: what the sensors
    and ``obstacle_relative`` see besides spheres."""
    return bool(task.scene_slots) or task.floor_z is not None


BLOCK_SIZES: dict[str, Callable] = {
    "joints": lambda task: task.arm.n_active,
    "tool_xyz": _fixed(3),
    "target_xy": _fixed(2),
    "target_xyz": _fixed(3),
    "target_polar": _fixed(2),
    "relative": _fixed(3),
    "relative_scaled": _fixed(3),
    "relative_cm": _fixed(3),
    # centre - tool, radius per sphere; with primitives or a floor, the nearest surface point - tool, distance
    "obstacle_relative": lambda task: 4 * task.n_obstacles + 4 * has_surfaces(task),
    "obstacle_sensors": lambda task: 3 * len(task.sensor_points),  # x, y, z reading per sensor point
    "obstacle_velocity": lambda task: 3 * task.n_obstacles,
    "target_velocity": _fixed(3),
    "joint_health": lambda task: task.arm.n_active,
}

ACTION_SIZES: dict[str, Callable] = {
    "delta": lambda task: task.arm.n_active + 1,  # one change per active joint, then the stop value
    "absolute": lambda task: task.arm.n_active,  # the active joint angles
    "cartesian": _fixed(4),  # tool displacement x, y, z, then the stop value
}


@dataclasses.dataclass(frozen=True)
class TaskShape:
    """The fields of a reach task that fix its observation and action sizes."""

    arm: Arm
    inputs: tuple[str, ...]
    mode: str = "delta"
    n_obstacles: int = 0
    sensor_points: tuple[int, ...] = SENSOR_POINTS
    scene_slots: tuple[tuple[str, int], ...] = ()  # a scene's primitive kinds and slots (ReachTask.scene_slots)
    floor_z: float | None = None

    @property
    def obs_size(self) -> int:
        return sum(BLOCK_SIZES[k](self) for k in self.inputs)

    @property
    def action_size(self) -> int:
        return ACTION_SIZES[self.mode](self)
