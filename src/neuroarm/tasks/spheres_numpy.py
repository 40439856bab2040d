"""NumPy twins of the simulator's sphere checks along the chain (:mod:`neuroarm.tasks.obstacles`:
``collides_chain``, ``clearance_chain``, ``sensor_readings_chain``) for exported controllers.

The same float32 operations in the same order as the unrolled JAX versions: for each sphere k and
link (a, b), ``t = clip((ac . ab) / max(|ab|^2, 1e-12), 0, 1)`` and the squared distance
``|ac - t ab|^2`` against ``(radius + link_radius)^2``; the clearance of a pair is
``sqrt(max(d2, 1e-12)) - (radius + link_radius)``, its minimum over all pairs the arm's. Given
chain points as :class:`~neuroarm.arms.numpy_dual.Dual` numbers, :func:`clearance` carries their
derivative: the safety filter's gradient, by the simulator's own JVP rules. Layout: ``points``
(..., M, 3) or a list of M (x, y, z) tuples, spheres (..., K, 4) x, y, z, radius m. NumPy only
(copied into exports).
"""

from __future__ import annotations

import numpy as np

from neuroarm.arms.numpy_dual import clip, maximum, minimum, sqrt

EPS = np.float32(1e-12)


def point_tuples(points) -> list[tuple]:
    """Chain points (..., M, 3) as a list of M (x, y, z) tuples (a list is returned as it is)."""
    if isinstance(points, list):
        return points
    return [tuple(points[..., m, i] for i in range(3)) for m in range(points.shape[-2])]


def _pairs(points, spheres: np.ndarray, link_radius: float):
    """(squared distance, squared reach) of every sphere and link, in the simulator's order."""
    pts = point_tuples(points)
    for k in range(spheres.shape[-2]):
        c = [spheres[..., k, i] for i in range(3)]
        reach2 = (spheres[..., k, 3] + link_radius) ** 2
        for a, b in zip(pts[:-1], pts[1:]):
            ab = [b[i] - a[i] for i in range(3)]
            ac = [c[i] - a[i] for i in range(3)]
            den = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]
            t = clip((ac[0] * ab[0] + ac[1] * ab[1] + ac[2] * ab[2]) / maximum(den, EPS), 0.0, 1.0)
            yield (ac[0] - t * ab[0]) ** 2 + (ac[1] - t * ab[1]) ** 2 + (ac[2] - t * ab[2]) ** 2, reach2


def collides(points, spheres: np.ndarray, link_radius: float) -> np.ndarray:
    """Whether any link capsule touches any sphere, (...) bool."""
    hit = np.zeros(spheres.shape[:-2], bool)
    for d2, reach2 in _pairs(points, spheres, link_radius):
        hit = hit | (d2 < reach2)
    return hit


def clearance(points, spheres: np.ndarray, link_radius: float):
    """The smallest gap (...) m between any link capsule and any sphere (negative: overlap); a
    Dual carrying the points' derivative when they are Duals."""
    gap = None
    for d2, reach2 in _pairs(points, spheres, link_radius):
        g = sqrt(maximum(d2, EPS)) - np.sqrt(reach2)
        gap = g if gap is None else minimum(gap, g)
    return np.full(spheres.shape[:-2], np.inf, np.float32) if gap is None else gap


def sphere_surfaces(spheres: np.ndarray, p, n: int):
    """For each of the first ``n`` spheres (..., K, 4): (signed distance from point ``p`` (x, y, z)
    to its surface, [surface point - p per axis])."""
    for k in range(n):
        v = [spheres[..., k, i] - p[i] for i in range(3)]
        dist = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        surface = dist - spheres[..., k, 3]
        scale = surface / np.maximum(dist, np.float32(1e-12))  # centre line -> surface point
        yield surface, [vi * scale for vi in v]


def nearest(candidates):
    """(distance, offset) of the nearest of ``candidates`` ((distance, [offset per axis]) in order;
    strictly nearer replaces); (None, None) for none."""
    best, best_v = None, None
    for surface, off in candidates:
        if best is None:
            best, best_v = surface, off
        else:
            nearer = surface < best
            best_v = [np.where(nearer, o, b) for o, b in zip(off, best_v)]
            best = np.where(nearer, surface, best)
    return best, best_v


def sensor_readings(points: np.ndarray, spheres: np.ndarray, sensor_range: float, sensor_points) -> np.ndarray:
    """Readings (..., 3 S) in 0..1 of the sensors at chain points ``sensor_points``: within
    ``sensor_range`` of the nearest sphere surface, 0.5 + 0.5 offset / range per axis, else 1."""
    pts, rows = point_tuples(points), []
    for s in sensor_points:
        best_surface, best_v = nearest(sphere_surfaces(spheres, pts[s], spheres.shape[-2]))
        inside = best_surface <= sensor_range
        rows += [np.where(inside, 0.5 + 0.5 * o / np.float32(sensor_range), 1.0).astype(np.float32) for o in best_v]
    return np.stack(rows, axis=-1)
