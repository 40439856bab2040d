"""Bounds of a reach task's observation vector, block by block (for spaces and random probes).

Joint angles lie within the joint limits (rad). Positions are bounded by the arm's reach from
the base (m): a target within +-reach on each axis, target - tool within +-2 x reach.
"""

from __future__ import annotations

import numpy as np

from neuroarm.tasks.reach import ReachTask


def observation_bounds(task: ReachTask) -> tuple[np.ndarray, np.ndarray]:
    """(low, high), each (obs_size,) float32, in the order of ``task.inputs``.

    >>> from neuroarm.arms import get_arm
    >>> low, high = observation_bounds(ReachTask(get_arm("planar2"), inputs=("joints", "relative")))
    >>> low.shape, round(float(high[-1]), 6)
    ((5,), 1.8)
    """
    idx = list(task.arm.active_indices)
    r = task.arm.reach()
    blocks = {
        "joints": (np.asarray(task.arm.lower)[idx], np.asarray(task.arm.upper)[idx]),
        "tool_xyz": (np.full(3, -r), np.full(3, r)),
        "target_xy": (np.full(2, -r), np.full(2, r)),
        "target_xyz": (np.full(3, -r), np.full(3, r)),
        "target_polar": (np.array([0.0, -np.pi]), np.array([r, np.pi])),
        "relative": (np.full(3, -2 * r), np.full(3, 2 * r)),
        "relative_scaled": (np.full(3, -20 * r), np.full(3, 20 * r)),
        "relative_cm": (np.full(3, -200 * r), np.full(3, 200 * r)),
        "obstacle_sensors": (np.zeros(3 * len(task.sensor_points)), np.ones(3 * len(task.sensor_points))),
        "obstacle_relative": (np.full(4 * task.n_obstacles, -20 * r), np.full(4 * task.n_obstacles, 20 * r)),
    }
    low = np.concatenate([blocks[k][0] for k in task.inputs]).astype(np.float32)
    high = np.concatenate([blocks[k][1] for k in task.inputs]).astype(np.float32)
    return low, high


def random_observations(task: ReachTask, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` observations (n, obs_size) float32, uniform within :func:`observation_bounds`."""
    low, high = observation_bounds(task)
    return rng.uniform(low, high, (n, low.size)).astype(np.float32)
