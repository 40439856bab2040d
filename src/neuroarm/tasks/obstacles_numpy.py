"""NumPy twins of :func:`neuroarm.tasks.obstacles.link_distances` and :func:`~neuroarm.tasks.obstacles.collides`:
the same float32 operations in the same order, so drawing a protocol's obstacle scenarios gives the
same verdicts without JAX (``tests/tasks/test_obstacles_numpy.py``). Layout: points (M, 3, ...),
obstacles (K, 4, ...) as x, y, z, radius, metres; batch last.
"""

from __future__ import annotations

import numpy as np


def link_distances(points: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """Distance (M-1, K, ...) from every link segment to every obstacle centre, metres."""
    a, b = np.expand_dims(points[:-1], 1), np.expand_dims(points[1:], 1)  # (M-1, 1, 3, ...)
    c = np.expand_dims(obstacles[:, :3], 0)  # (1, K, 3, ...)
    ab = b - a
    # XLA computes this broadcast division (K over the link's one length) as a product with the reciprocal;
    # so does this line, to give the same float32 bits (tests/tasks/test_obstacles_numpy.py)
    t = np.clip(((c - a) * ab).sum(axis=2) * (1.0 / np.maximum((ab * ab).sum(axis=2), 1e-12)), 0.0, 1.0)
    nearest = a + np.expand_dims(t, 2) * ab
    return np.sqrt(((nearest - c) ** 2).sum(axis=2))


def collides(points: np.ndarray, obstacles: np.ndarray, link_radius: float) -> np.ndarray:
    """Whether any link capsule touches any obstacle sphere, (...) bool."""
    clearance = link_distances(points, obstacles) - link_radius - np.expand_dims(obstacles[:, 3], 0)
    return (clearance < 0.0).any(axis=(0, 1))
