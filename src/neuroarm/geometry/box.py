"""A link capsule against an oriented box, exactly (no iteration).

Work in the box frame (local = R^T (world - centre), half-extents h). The capsule's signed
distance is the segment's minus its radius (geometry.simple).

Separated: the squared distance of the segment point a + t d to the box,
f(t)^2 = sum_i max(|a_i + t d_i| - h_i, 0)^2, is convex and piecewise quadratic in t, its pieces
split where the segment crosses a slab plane x_i = +-h_i (six crossings, clipped to [0, 1]).
On a piece each axis is below, inside or above its slab, so the piece is
sum_active (a_i + t d_i - b_i)^2 with its minimiser t* = sum_active d_i (b_i - a_i) / sum_active d_i^2,
clamped to the piece. The least of the seven pieces' minima is the exact distance.

Penetrating (f = 0 somewhere): the depth is the shortest translation separating segment and
box, the distance from the origin to the boundary of their Minkowski difference, a polytope
whose face normals are the box axes e_i and d x e_i. For any unit u the overlap
h_box(u) - min(a.u, b.u) (h_box(u) = sum_i h_i |u_i|) bounds the depth from above, and at a face
normal it is exact (the separating axis theorem), so the depth is the least overlap over
+-e_i and +-d x e_i.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.geometry import vec as v
from neuroarm.geometry.vec import Contact, Vec, make_contact


# a 12-comparator sorting network for 6 values (Knuth TAOCP 5.3.4): XLA sorts on CPU far slower
# than it runs these compare-exchanges fused (measured: the capsule-box distance 4x faster)
SORT6 = ((1, 2), (4, 5), (0, 2), (3, 5), (0, 1), (3, 4), (2, 5), (0, 3), (1, 4), (2, 4), (1, 3), (2, 3))


def _piece_minimum(a: Vec, d: Vec, h: Vec) -> tuple[jax.Array, jax.Array]:
    """(t, f(t)^2) at the minimum of the segment's squared distance to the box (docstring)."""
    inner = []
    for i in range(3):
        safe = jnp.where(d[i] != 0.0, d[i], 1.0)
        for bound in (-h[i], h[i]):
            inner.append(jnp.where(d[i] != 0.0, jnp.clip((bound - a[i]) / safe, 0.0, 1.0), 0.0))
    inner = jnp.broadcast_arrays(*inner)
    for i, j in SORT6:  # the crossings in [0, 1] in order: a sorting network (elementwise, fuses on CPU)
        inner[i], inner[j] = jnp.minimum(inner[i], inner[j]), jnp.maximum(inner[i], inner[j])
    ts = [jnp.zeros_like(inner[0])] + list(inner) + [jnp.ones_like(inner[0])]
    best_t, best_f2 = None, None
    for k in range(len(ts) - 1):
        lo, hi = ts[k], ts[k + 1]
        mid = 0.5 * (lo + hi)
        num, den = 0.0, 0.0
        for i in range(3):
            x = a[i] + mid * d[i]
            b = jnp.where(x < -h[i], -h[i], jnp.where(x > h[i], h[i], 0.0))
            active = (x < -h[i]) | (x > h[i])
            num = num + jnp.where(active, d[i] * (b - a[i]), 0.0)
            den = den + jnp.where(active, d[i] * d[i], 0.0)
        t = jnp.clip(jnp.where(den > 0.0, num / jnp.where(den > 0.0, den, 1.0), mid), lo, hi)
        f2 = sum(jnp.maximum(jnp.abs(a[i] + t * d[i]) - h[i], 0.0) ** 2 for i in range(3))
        if best_f2 is None:
            best_t, best_f2 = t, f2
        else:
            better = f2 < best_f2
            best_t, best_f2 = jnp.where(better, t, best_t), jnp.minimum(f2, best_f2)
    return best_t, best_f2


def _least_overlap(a: Vec, b: Vec, h: Vec) -> tuple[jax.Array, Vec]:
    """(depth, unit direction to move the segment) of the least overlap over the separating
    axes +-e_i, +-d x e_i of a segment a-b that meets the box (docstring)."""
    d = v.sub(b, a)
    dd = v.dot(d, d)
    zero, one = jnp.zeros_like(dd), jnp.ones_like(dd)
    axes = [((one, zero, zero), True), ((zero, one, zero), True), ((zero, zero, one), True)]
    for e in axes[:3]:
        c = v.cross(d, e[0])
        axes.append((c, v.dot(c, c) > 1e-10 * dd))  # skip axes of a segment along e_i
    best, best_u = None, None
    for u, valid in axes:
        u = v.unit_or(u, (one, zero, zero))
        sa, sb = v.dot(a, u), v.dot(b, u)
        rb = h[0] * jnp.abs(u[0]) + h[1] * jnp.abs(u[1]) + h[2] * jnp.abs(u[2])
        plus, minus = rb - jnp.minimum(sa, sb), rb + jnp.maximum(sa, sb)  # move along +u / -u
        depth = jnp.where(valid, jnp.minimum(plus, minus), jnp.inf)
        signed = v.where(plus <= minus, u, v.scale(u, -1.0))
        if best is None:
            best, best_u = depth, signed
        else:
            better = depth < best
            best, best_u = jnp.where(better, depth, best), v.where(better, signed, best_u)
    return best, best_u


def point_box(x: jax.Array, radius, centre: jax.Array, rotation: jax.Array, half_extents: jax.Array) -> jax.Array:
    """Signed distance (...) of balls (centres ``x`` (3, ...), ``radius``) to the box: what
    :func:`capsule_box` gives a zero-length capsule, in closed form (the same float operations and
    tie rules, so the same values and derivatives: no piece search, no separating axes along the
    segment).

    >>> round(float(point_box(jnp.array([0.5, 0.0, 0.0]), 0.1, jnp.zeros(3), jnp.eye(3), jnp.full(3, 0.2))), 6)
    0.2
    >>> round(float(point_box(jnp.array([0.15, 0.0, 0.0]), 0.1, jnp.zeros(3), jnp.eye(3), jnp.full(3, 0.2))), 6)
    -0.15
    """
    return point_box_contact(x, centre, rotation, half_extents)[0] - radius


def point_box_contact(x: jax.Array, centre: jax.Array, rotation: jax.Array, half_extents: jax.Array
                      ) -> tuple[jax.Array, jax.Array]:
    """(signed distance (...), the box's nearest surface point (3, ...)) of points ``x`` (3, ...):
    :func:`capsule_box`'s ``distance`` and ``point_b`` for a zero-length capsule of radius 0, in
    closed form with the same float operations (bit for bit op by op; compiled, XLA fuses the two
    programs differently and the point may differ by an ulp). Outside, the point clipped to the
    box; inside, the point pushed out through the face of least overlap (the first axis wins a
    tie, as in :func:`_least_overlap`).

    >>> d, p = point_box_contact(jnp.array([0.15, 0.05, 0.0]), jnp.zeros(3), jnp.eye(3), jnp.full(3, 0.2))
    >>> round(float(d), 6), [round(float(t), 6) for t in p]
    (-0.05, [0.2, 0.05, 0.0])
    """
    rot = v.unpack_rotation(rotation)
    c, h = v.unpack(centre), v.unpack(half_extents)
    a = v.rotate_t(rot, v.sub(v.unpack(x), c))
    f2 = sum(jnp.maximum(jnp.abs(a[i]) - h[i], 0.0) ** 2 for i in range(3))
    depth, axis, sign = None, None, None  # the least overlap over the face normals +-e_i (first wins a tie)
    for i in range(3):
        plus, minus = h[i] - a[i], h[i] + a[i]  # move along +e_i / -e_i
        d_i, s_i = jnp.minimum(plus, minus), jnp.where(plus <= minus, 1.0, -1.0)
        if depth is None:
            depth, axis, sign = d_i, jnp.zeros_like(d_i, jnp.int32), s_i
        else:
            better = d_i < depth
            depth, axis, sign = jnp.where(better, d_i, depth), jnp.where(better, i, axis), jnp.where(better, s_i, sign)
    inside = f2 <= 0.0
    n_in = tuple(jnp.where(axis == i, sign, 0.0) for i in range(3))
    core_b = v.where(inside, v.madd(a, depth, n_in), tuple(jnp.clip(a[i], -h[i], h[i]) for i in range(3)))
    dist = jnp.where(inside, -depth, jnp.sqrt(jnp.maximum(f2, v.TINY)))
    world = v.add(c, v.rotate(rot, core_b))
    parts = jnp.broadcast_arrays(dist, *world)
    return parts[0], jnp.stack(parts[1:])


def capsule_box(p0: jax.Array, p1: jax.Array, radius, centre: jax.Array, rotation: jax.Array,
                half_extents: jax.Array) -> Contact:
    """Capsule (segment p0-p1 (3, ...), ``radius`` (...)) against the box ``centre`` (3, ...),
    ``rotation`` (3, 3, ...; columns are the box axes in the world, as MuJoCo's geom_xmat),
    ``half_extents`` (3, ...), metres.

    >>> eye = jnp.eye(3)
    >>> c = capsule_box(jnp.array([-1.0, 0, 0.5]), jnp.array([1.0, 0, 0.5]), 0.1, jnp.zeros(3), eye, jnp.full(3, 0.2))
    >>> round(float(c.distance), 6)
    0.2
    >>> c = capsule_box(jnp.array([-1.0, 0, 0.15]), jnp.array([1.0, 0, 0.15]), 0.1, jnp.zeros(3), eye, jnp.full(3, 0.2))
    >>> round(float(c.distance), 6)
    -0.15
    """
    rot = v.unpack_rotation(rotation)
    c, h = v.unpack(centre), v.unpack(half_extents)
    a, b = v.rotate_t(rot, v.sub(v.unpack(p0), c)), v.rotate_t(rot, v.sub(v.unpack(p1), c))
    d = v.sub(b, a)
    t, f2 = _piece_minimum(a, d, h)
    s = v.madd(a, t, d)
    q = tuple(jnp.clip(s[i], -h[i], h[i]) for i in range(3))
    gap = jnp.sqrt(jnp.maximum(f2, v.TINY))
    n_out = v.unit_or(v.sub(s, q), v.perpendicular(d))
    depth, n_in = _least_overlap(a, b, h)
    inside = f2 <= 0.0
    n, core, core_b = v.core_points(a, b, s, q, n_out, depth, n_in, inside)
    dist = jnp.where(inside, -depth, gap) - radius
    to_world = lambda x: v.add(c, v.rotate(rot, x))  # noqa: E731
    return make_contact(dist, to_world(v.madd(core, -radius, n)), to_world(core_b), v.rotate(rot, n))
