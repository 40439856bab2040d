"""Closed forms: a link capsule against a half-space, a sphere and another capsule.

A capsule is the segment p0-p1 swollen by a radius, so its signed distance to a shape B is the
segment's signed distance minus the radius (a Minkowski sum with a ball adds its radius to
both the gap and the penetration depth). For a sphere or a capsule B the segment-to-core
distance is never a penetration (a segment and a point or two segments have no interior), so
signed distance = core distance - both radii exactly. Against a half-space the deepest point
of the segment is an endpoint.

Segment-segment closest points (Ericson, Real-Time Collision Detection §5.1.9) are taken as the
best of five candidate pairs, each a valid pair of points (so an upper bound), one of which is
the minimiser in exact arithmetic: the two lines' closest points (clamped), and each of the
four endpoints projected onto the other segment. The lines' parameters use cross products,
s = ((q0 - p0) x d2).(d1 x d2) / |d1 x d2|^2, with no ``a e - b^2`` cancellation, so nearly
parallel segments keep float32 accuracy.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.geometry import vec as v
from neuroarm.geometry.vec import Contact, Vec, make_contact


def segment_param(a: Vec, d: Vec, c: Vec) -> jax.Array:
    """t in [0, 1] of the point a + t d nearest to c (0 for a zero-length segment)."""
    dd = v.dot(d, d)
    return jnp.clip(v.dot(v.sub(c, a), d) / jnp.where(dd > 0.0, dd, 1.0), 0.0, 1.0)


def segment_segment(p0: Vec, d1: Vec, q0: Vec, d2: Vec) -> tuple[jax.Array, jax.Array]:
    """Parameters (s, t) of the closest points p0 + s d1, q0 + t d2 of two segments (module
    docstring)."""
    n = v.cross(d1, d2)
    nn = v.dot(n, n)
    r = v.sub(q0, p0)
    safe = jnp.where(nn > 0.0, nn, 1.0)
    s_in = jnp.clip(v.dot(v.cross(r, d2), n) / safe, 0.0, 1.0)
    t_in = jnp.clip(v.dot(v.cross(r, d1), n) / safe, 0.0, 1.0)
    p1, q1 = v.add(p0, d1), v.add(q0, d2)
    zero, one = jnp.zeros_like(s_in), jnp.ones_like(s_in)
    candidates = [(s_in, t_in),
                  (zero, segment_param(q0, d2, p0)), (one, segment_param(q0, d2, p1)),
                  (segment_param(p0, d1, q0), zero), (segment_param(p0, d1, q1), one)]
    best_s, best_t, best = None, None, None
    for s, t in candidates:
        gap = v.sub(v.madd(p0, s, d1), v.madd(q0, t, d2))
        g2 = v.dot(gap, gap)
        if best is None:
            best_s, best_t, best = s, t, g2
        else:
            better = g2 < best
            best_s, best_t, best = jnp.where(better, s, best_s), jnp.where(better, t, best_t), jnp.minimum(g2, best)
    return best_s, best_t


def core_contact(sa: Vec, sb: Vec, ra, rb, fallback: Vec) -> Contact:
    """Contact of two balls of radii ra, rb around core points sa (on A's segment) and sb
    (on B's core) at their core distance; ``fallback`` is the normal where sa = sb."""
    n = v.unit_or(v.sub(sa, sb), fallback)
    gap = v.norm(v.sub(sa, sb))
    pa, pb = v.madd(sa, -ra, n), v.madd(sb, rb, n)
    return make_contact(gap - ra - rb, pa, pb, n)


def capsule_sphere(p0: jax.Array, p1: jax.Array, radius, centre: jax.Array, sphere_radius) -> Contact:
    """Capsule (segment p0-p1 (3, ...), ``radius`` (...)) against a sphere (``centre`` (3, ...),
    ``sphere_radius`` (...)), metres; all arguments broadcast.

    >>> c = capsule_sphere(jnp.zeros(3), jnp.array([1.0, 0, 0]), 0.1, jnp.array([0.5, 0.5, 0]), 0.2)
    >>> round(float(c.distance), 6)
    0.2
    """
    a, b, c = v.unpack(p0), v.unpack(p1), v.unpack(centre)
    d = v.sub(b, a)
    s = v.madd(a, segment_param(a, d, c), d)
    return core_contact(s, c, radius, sphere_radius, v.perpendicular(d))


def capsule_capsule(p0: jax.Array, p1: jax.Array, radius, q0: jax.Array, q1: jax.Array, radius_b) -> Contact:
    """Capsule A (p0-p1, ``radius``) against capsule B (q0-q1, ``radius_b``); points (3, ...),
    radii (...), metres. Where the segments cross, the normal is perpendicular to both.

    >>> z = jnp.zeros(3)
    >>> c = capsule_capsule(z, jnp.array([1.0, 0, 0]), 0.1, jnp.array([0.5, -1, 0.5]), jnp.array([0.5, 1, 0.5]), 0.1)
    >>> round(float(c.distance), 6)
    0.3
    """
    a, b, qa, qb = v.unpack(p0), v.unpack(p1), v.unpack(q0), v.unpack(q1)
    d1, d2 = v.sub(b, a), v.sub(qb, qa)
    s, t = segment_segment(a, d1, qa, d2)
    # crossing segments: perpendicular to both; parallel ones: to A's (so to B's); a point A (a
    # zero-length link) on B's axis: to B's, or the witness points would run along B's axis
    fallback = v.unit_or(v.cross(d1, d2), v.perpendicular(v.unit_or(d1, d2)))
    return core_contact(v.madd(a, s, d1), v.madd(qa, t, d2), radius, radius_b, fallback)


def capsule_halfspace(p0: jax.Array, p1: jax.Array, radius, point: jax.Array, normal: jax.Array) -> Contact:
    """Capsule against the solid half-space {x : (x - point) . normal <= 0} (``normal`` (3, ...)
    points out of the solid, normalised here): a floor is point 0, normal +z.

    >>> c = capsule_halfspace(jnp.array([0, 0, 0.5]), jnp.array([1.0, 0, -0.1]), 0.05, jnp.zeros(3), jnp.array([0, 0, 1.0]))
    >>> round(float(c.distance), 6)
    -0.15
    """
    a, b, o = v.unpack(p0), v.unpack(p1), v.unpack(point)
    n = v.unit_or(v.unpack(normal), (0.0, 0.0, 1.0))
    ha, hb = v.dot(v.sub(a, o), n), v.dot(v.sub(b, o), n)
    s = v.where(ha <= hb, a, b)  # the deepest endpoint
    h = jnp.minimum(ha, hb)
    pa, pb = v.madd(s, -radius, n), v.madd(s, -h, n)
    return make_contact(h - radius, pa, pb, n)
