"""What the obstacle inputs read in a task with a scene (:mod:`neuroarm.tasks.scene`).

A point query (a range sensor, the tool) against a primitive is a capsule of zero length and
zero radius (:func:`neuroarm.geometry.kinds.point_contact`: the box and the cylinder in
closed form): its signed distance and the primitive's nearest surface point. The floor's
nearest point lies straight below (or above) the query point.

- ``obstacle_sensors``: as among spheres (:mod:`neuroarm.tasks.obstacles`), each sensor reads the
  offset to the nearest surface point of the nearest sphere, primitive or floor: within
  ``sensor_range`` of it 0.5 + 0.5 offset / range per axis, else 1, 1, 1.
- ``obstacle_relative``: the spheres' entries (centre - tool, radius, in 0.1 m) as among spheres,
  then one more entry: the nearest surface point of the nearest primitive or the floor minus the
  tool, and its signed distance (0.1 m; negative: the tool is inside). An episode without any
  (every slot a padding slot, no floor) reads 0, 0, 0 and :data:`FAR`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.geometry.kinds import point_contact
from neuroarm.tasks.obstacles import _point_coordinates

FAR = 1.0  # m: the distance an episode with no primitive and no floor reads in obstacle_relative


def _surfaces(task, p, scene: dict):
    """(signed distance, offset to the nearest surface point (3-tuple)) of point ``p`` (x, y, z
    arrays) to every primitive slot and the floor; padding slots at +inf."""
    x = jnp.stack(jnp.broadcast_arrays(*p))
    for kind, n in task.scene_slots:
        o = scene[kind]
        for k in range(n):
            dist, near = point_contact(kind, x, {name: a[k] for name, a in o.items() if name != "mask"})
            yield jnp.where(o["mask"][k], dist, jnp.inf), [near[i] - x[i] for i in range(3)]
    if task.floor_z is not None:
        zero = jnp.zeros_like(x[2])
        yield x[2] - task.floor_z, [zero, zero, task.floor_z - x[2]]


def _spheres(task, spheres: jax.Array, p):
    for k in range(task.n_obstacles):
        v = [spheres[k, i] - p[i] for i in range(3)]
        dist = jnp.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        surface = dist - spheres[k, 3]
        scale = surface / jnp.maximum(dist, 1e-12)  # centre line -> surface point
        yield surface, [vi * scale for vi in v]


def _nearest(candidates):
    best, best_v = None, None
    for surface, off in candidates:
        if best is None:
            best, best_v = surface, off
        else:
            nearer = surface < best
            best_v = [jnp.where(nearer, o, b) for o, b in zip(off, best_v)]
            best = jnp.where(nearer, surface, best)
    return best, best_v


def sensor_readings(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> jax.Array:
    """Readings (3 S, ...) in 0..1 at the chain points ``task.sensor_points`` of pose ``q`` (J, ...):
    the nearest surface of any sphere, primitive or the floor (module docstring)."""
    pts = _point_coordinates(task.arm, q)
    rows = []
    for s in task.sensor_points:
        p = pts[s]
        best, best_v = _nearest(list(_spheres(task, spheres, p)) + list(_surfaces(task, p, scene)))
        inside = best <= params.sensor_range
        rows += [jnp.where(inside, 0.5 + 0.5 * o / params.sensor_range, 1.0) for o in best_v]
    return jnp.stack([jnp.broadcast_to(r, q.shape[1:]) for r in rows])


def nearest_surface(task, tool: jax.Array, scene: dict) -> jax.Array:
    """The extra ``obstacle_relative`` entry (4, ...), metres: the nearest surface point of the
    nearest primitive or floor minus ``tool`` (3, ...), then its signed distance; 0, 0, 0, FAR
    where there is none."""
    best, best_v = _nearest(_surfaces(task, (tool[0], tool[1], tool[2]), scene))
    some = jnp.isfinite(best)
    return jnp.stack([jnp.where(some, o, 0.0) for o in best_v] + [jnp.where(some, best, FAR)])
