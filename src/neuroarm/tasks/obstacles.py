"""Sphere obstacles against the whole arm (report §3.2): capsule collisions and range sensors.

Each link is the segment between consecutive chain points (frame origins up to the tool frame,
then the tool point) swollen by ``link_radius``: a capsule. A sphere (centre c, radius r) hits
the link when the segment-to-centre distance is below ``link_radius + r``. Segment distance:
t = clip(((c - a).(b - a)) / |b - a|^2, 0, 1), distance = |a + t (b - a) - c| (zero-length links
are spheres). Layout: points (M, 3, ...), obstacles (K, 4, ...) as x, y, z, radius; batch last.

Sensors (report Fig. 3.7): at chosen chain points, the offset v from the sensor to the nearest
point of the nearest obstacle surface. Within ``sensor_range`` of that surface each component
reads 0.5 + 0.5 v_i / range (in 0..1, 0.5 = no offset along that axis); out of range all three
read 1. (1, 1, 1) cannot occur in range (|v| <= range), so it means "nothing near".
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.arms.kinematics import chain_frames, tool_point


def _expand(x: jax.Array, axis: int) -> jax.Array:
    return jnp.expand_dims(x, axis)


def link_distances(points: jax.Array, obstacles: jax.Array) -> jax.Array:
    """Distance (M-1, K, ...) from every link segment to every obstacle centre, metres."""
    a, b = _expand(points[:-1], 1), _expand(points[1:], 1)  # (M-1, 1, 3, ...)
    c = _expand(obstacles[:, :3], 0)  # (1, K, 3, ...)
    ab = b - a
    t = jnp.clip(((c - a) * ab).sum(axis=2) / jnp.maximum((ab * ab).sum(axis=2), 1e-12), 0.0, 1.0)
    nearest = a + _expand(t, 2) * ab
    return jnp.sqrt(((nearest - c) ** 2).sum(axis=2))


def collides(points: jax.Array, obstacles: jax.Array, link_radius: float) -> jax.Array:
    """Whether any link capsule touches any obstacle sphere, (...) bool."""
    clearance = link_distances(points, obstacles) - link_radius - _expand(obstacles[:, 3], 0)
    return (clearance < 0.0).any(axis=(0, 1))


def sensor_readings(sensors: jax.Array, obstacles: jax.Array, sensor_range: float) -> jax.Array:
    """Readings (3 S, ...) in 0..1 of the sensors at points (S, 3, ...) (module docstring)."""
    v = _expand(obstacles[:, :3], 0) - _expand(sensors, 1)  # (S, K, 3, ...) sensor -> centre
    dist = jnp.sqrt((v * v).sum(axis=2))
    surface = dist - _expand(obstacles[:, 3], 0)  # (S, K, ...)
    k = jnp.argmin(surface, axis=1)  # nearest obstacle per sensor
    pick = lambda x: jnp.take_along_axis(x, _expand(k, 1), axis=1)[:, 0]  # noqa: E731
    vk = jnp.take_along_axis(v, _expand(_expand(k, 1), 2), axis=1)[:, 0]  # (S, 3, ...)
    dk, sk = pick(dist), pick(surface)
    offset = vk * _expand(sk / jnp.maximum(dk, 1e-12), 1)  # to the surface point along the centre line
    reading = jnp.where(_expand(sk <= sensor_range, 1), 0.5 + 0.5 * offset / sensor_range, 1.0)
    return reading.reshape((-1,) + reading.shape[2:])


def _point_coordinates(arm, q: jax.Array) -> list[tuple[jax.Array, jax.Array, jax.Array]]:
    """The chain points (frame origins to the tool frame, then the tool) of joint-first ``q``
    (J, ...) as (x, y, z) arrays of the batch shape: the unrolled layout of the forward kinematics."""
    origins, r = chain_frames(arm, q, arm.tool_frame)
    batch = q.shape[1:]
    return [tuple(jnp.broadcast_to(jnp.asarray(c, q.dtype), batch) for c in p)
            for p in origins + [tool_point(arm, origins, r)]]


def _link_sphere_sq(arm, q: jax.Array, obstacles: jax.Array, link_radius: float):
    """(squared segment-to-centre distance, squared reach = (radius + link_radius)^2) of every
    link and sphere of joint-first ``q`` (J, ...), unrolled per coordinate on the chain's points
    (structure of arrays, as the forward kinematics): XLA on CPU fuses it into one loop instead of
    materialising (links, K, 3, ...) broadcasts (measured: the stacked version made an obstacle
    rollout 13x slower than a plain one)."""
    pts = _point_coordinates(arm, q)
    for k in range(obstacles.shape[0]):
        c = (obstacles[k, 0], obstacles[k, 1], obstacles[k, 2])
        reach2 = (obstacles[k, 3] + link_radius) ** 2
        for a, b in zip(pts[:-1], pts[1:]):
            ab = [b[i] - a[i] for i in range(3)]
            ac = [c[i] - a[i] for i in range(3)]
            den = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]
            t = jnp.clip((ac[0] * ab[0] + ac[1] * ab[1] + ac[2] * ab[2]) / jnp.maximum(den, 1e-12), 0.0, 1.0)
            yield sum((ac[i] - t * ab[i]) ** 2 for i in range(3)), reach2


def collides_chain(arm, q: jax.Array, obstacles: jax.Array, link_radius: float) -> jax.Array:
    """:func:`collides` for joint-first ``q`` (J, ...) (:func:`_link_sphere_sq`)."""
    hit = jnp.zeros(q.shape[1:], bool)
    for d2, reach2 in _link_sphere_sq(arm, q, obstacles, link_radius):
        hit = hit | (d2 < reach2)
    return hit


def clearance_chain(arm, q: jax.Array, obstacles: jax.Array, link_radius: float) -> jax.Array:
    """The smallest gap (...) between any link capsule and any sphere of joint-first ``q`` (J, ...),
    metres (negative: they overlap); differentiable in ``q`` almost everywhere."""
    gap = None
    for d2, reach2 in _link_sphere_sq(arm, q, obstacles, link_radius):
        g = jnp.sqrt(jnp.maximum(d2, 1e-12)) - jnp.sqrt(reach2)
        gap = g if gap is None else jnp.minimum(gap, g)
    return jnp.full(q.shape[1:], jnp.inf, q.dtype) if gap is None else gap


def sensor_readings_chain(arm, q: jax.Array, obstacles: jax.Array, sensor_range: float,
                          sensor_points: tuple[int, ...]) -> jax.Array:
    """:func:`sensor_readings` at the chain points ``sensor_points`` for joint-first ``q`` (J, ...),
    unrolled per coordinate like :func:`collides_chain`; returns (3 S, ...)."""
    pts = _point_coordinates(arm, q)
    rows = []
    for s in sensor_points:
        p = pts[s]
        best_surface, best_v = None, None
        for k in range(obstacles.shape[0]):
            v = [obstacles[k, i] - p[i] for i in range(3)]
            dist = jnp.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            surface = dist - obstacles[k, 3]
            scale = surface / jnp.maximum(dist, 1e-12)  # centre line -> surface point
            off = [vi * scale for vi in v]
            if best_surface is None:
                best_surface, best_v = surface, off
            else:
                nearer = surface < best_surface
                best_v = [jnp.where(nearer, o, b) for o, b in zip(off, best_v)]
                best_surface = jnp.where(nearer, surface, best_surface)
        inside = best_surface <= sensor_range
        rows += [jnp.where(inside, 0.5 + 0.5 * o / sensor_range, 1.0) for o in best_v]
    return jnp.stack(rows)
