"""NumPy twins of the capsule-primitive signed distances (:mod:`neuroarm.geometry`) for exported
controllers: the same float32 operations in the same order, on coordinate triples of arrays or of
:class:`~neuroarm.arms.numpy_dual.Dual` numbers (the safety filter's clearance gradient, by JAX's
tangent rules).

Why a copy and not the JAX code run on another array module: the JAX functions use ``jnp``
functions (``jnp.where``, ``jnp.clip``, ``jax.lax.fori_loop``, ``jnp.broadcast_arrays``) that a
Dual cannot pass through, and the kit may carry only modules that import NumPy and the standard
library. The twins follow the JAX code line for line (names as there), only what a task step reads:
signed distances (the cylinder's without its depth search, ``exact_depth=False`` as the task core
calls it) and, for point queries (the sensors, ``obstacle_relative``), the primitive's surface point.
``tests/test_export_scene.py`` compares them with the JAX functions on random capsules and poses.

A vector is a tuple (x, y, z); a rotation a tuple of three rows; every argument broadcasts.
NumPy only (copied into exports).
"""

from __future__ import annotations

import math

import numpy as np

from neuroarm.arms.numpy_dual import absolute, clip, maximum, minimum, sqrt, value, where

TINY = 1e-30  # neuroarm.geometry.vec.TINY
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0  # neuroarm.geometry.cylinder
SEGMENT_STEPS = 40
SORT6 = ((1, 2), (4, 5), (0, 2), (3, 5), (0, 1), (3, 4), (2, 5), (0, 3), (1, 4), (2, 4), (1, 3), (2, 3))


def _v(x):
    return np.asarray(value(x))


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def madd(a, s, b):
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return sqrt(maximum(dot(a, a), TINY))


def vwhere(c, a, b):
    return (where(c, a[0], b[0]), where(c, a[1], b[1]), where(c, a[2], b[2]))


def unit_or(a, fallback):
    n2 = dot(a, a)
    ok = _v(n2) > 1e-12
    inv = 1.0 / sqrt(where(ok, n2, 1.0))
    return vwhere(ok, scale(a, inv), fallback)


def perpendicular(a):
    ax, ay, az = (np.abs(_v(c)) for c in a)
    use_x = (ax <= ay) & (ax <= az)
    use_y = ~use_x & (ay <= az)
    one, zero = np.ones_like(ax), np.zeros_like(ax)
    e = (np.where(use_x, one, zero), np.where(use_y, one, zero), np.where(use_x | use_y, zero, one))
    return unit_or(cross(a, e), (one, zero, zero))


def rotate(m, x):
    return (dot(m[0], x), dot(m[1], x), dot(m[2], x))


def rotate_t(m, x):
    return tuple(m[0][j] * x[0] + m[1][j] * x[1] + m[2][j] * x[2] for j in range(3))


def _best(pairs):
    """(argument, value) of the least value over ``pairs`` in order (strictly less replaces)."""
    best_x, best = None, None
    for x, f in pairs:
        if best is None:
            best_x, best = x, f
        else:
            better = _v(f) < _v(best)
            best_x = vwhere(better, x, best_x) if isinstance(x, tuple) else where(better, x, best_x)
            best = minimum(f, best)
    return best_x, best


# ---- closed forms (neuroarm.geometry.simple) ----

def segment_param(a, d, c):
    dd = dot(d, d)
    return clip(dot(sub(c, a), d) / where(_v(dd) > 0.0, dd, 1.0), 0.0, 1.0)


def segment_segment(p0, d1, q0, d2):
    n = cross(d1, d2)
    nn = dot(n, n)
    r = sub(q0, p0)
    safe = where(_v(nn) > 0.0, nn, 1.0)
    s_in = clip(dot(cross(r, d2), n) / safe, 0.0, 1.0)
    t_in = clip(dot(cross(r, d1), n) / safe, 0.0, 1.0)
    p1, q1 = add(p0, d1), add(q0, d2)
    zero, one = np.zeros_like(_v(s_in)), np.ones_like(_v(s_in))
    candidates = [(s_in, t_in), (zero, segment_param(q0, d2, p0)), (one, segment_param(q0, d2, p1)),
                  (segment_param(p0, d1, q0), zero), (segment_param(p0, d1, q1), one)]
    best_s, best_t, best = None, None, None
    for s, t in candidates:
        gap = sub(madd(p0, s, d1), madd(q0, t, d2))
        g2 = dot(gap, gap)
        if best is None:
            best_s, best_t, best = s, t, g2
        else:
            better = _v(g2) < _v(best)
            best_s, best_t, best = where(better, s, best_s), where(better, t, best_t), minimum(g2, best)
    return best_s, best_t


def core_contact(sa, sb, ra, rb, fallback):
    """(signed distance, B's surface point) of two balls around core points sa, sb."""
    n = unit_or(sub(sa, sb), fallback)
    return norm(sub(sa, sb)) - ra - rb, madd(sb, rb, n)


def capsule_sphere(a, b, radius, c, sphere_radius):
    d = sub(b, a)
    s = madd(a, segment_param(a, d, c), d)
    return core_contact(s, c, radius, sphere_radius, perpendicular(d))


def capsule_capsule(a, b, radius, qa, qb, radius_b):
    d1, d2 = sub(b, a), sub(qb, qa)
    s, t = segment_segment(a, d1, qa, d2)
    fallback = unit_or(cross(d1, d2), perpendicular(unit_or(d1, d2)))  # as geometry.simple.capsule_capsule
    return core_contact(madd(a, s, d1), madd(qa, t, d2), radius, radius_b, fallback)


def capsule_halfspace(a, b, radius, o, normal):
    n = unit_or(normal, (0.0, 0.0, 1.0))
    ha, hb = dot(sub(a, o), n), dot(sub(b, o), n)
    s = vwhere(_v(ha) <= _v(hb), a, b)
    h = minimum(ha, hb)
    return h - radius, madd(s, -h, n)


# ---- the oriented box (neuroarm.geometry.box) ----

def _piece_minimum(a, d, h):
    inner = []
    for i in range(3):
        nz = _v(d[i]) != 0.0
        safe = where(nz, d[i], 1.0)
        for bound in (-h[i], h[i]):
            inner.append(where(nz, clip((bound - a[i]) / safe, 0.0, 1.0), 0.0))
    for i, j in SORT6:
        inner[i], inner[j] = minimum(inner[i], inner[j]), maximum(inner[i], inner[j])
    shape = np.broadcast_shapes(*[_v(x).shape for x in inner])
    ts = [np.zeros(shape, _v(inner[0]).dtype)] + list(inner) + [np.ones(shape, _v(inner[0]).dtype)]
    pieces = []
    for k in range(len(ts) - 1):
        lo, hi = ts[k], ts[k + 1]
        mid = 0.5 * (lo + hi)
        num, den = 0.0, 0.0
        for i in range(3):
            x = _v(a[i] + mid * d[i])
            below, above = x < -h[i], x > h[i]
            b = np.where(below, -h[i], np.where(above, h[i], 0.0))
            active = below | above
            num = num + where(active, d[i] * (b - a[i]), 0.0)
            den = den + where(active, d[i] * d[i], 0.0)
        pos = _v(den) > 0.0
        t = clip(where(pos, num / where(pos, den, 1.0), mid), lo, hi)
        f2 = sum(maximum(absolute(a[i] + t * d[i]) - h[i], 0.0) ** 2 for i in range(3))
        pieces.append((t, f2))
    return _best(pieces)


def _least_overlap(a, b, h):
    d = sub(b, a)
    dd = dot(d, d)
    zero, one = np.zeros_like(_v(dd)), np.ones_like(_v(dd))
    axes = [((one, zero, zero), True), ((zero, one, zero), True), ((zero, zero, one), True)]
    for e in axes[:3]:
        c = cross(d, e[0])
        axes.append((c, _v(dot(c, c)) > 1e-10 * _v(dd)))
    best, best_u = None, None
    for u, valid in axes:
        u = unit_or(u, (one, zero, zero))
        sa, sb = dot(a, u), dot(b, u)
        rb = h[0] * absolute(u[0]) + h[1] * absolute(u[1]) + h[2] * absolute(u[2])
        plus, minus = rb - minimum(sa, sb), rb + maximum(sa, sb)
        depth = where(valid, minimum(plus, minus), np.inf)
        signed = vwhere(_v(plus) <= _v(minus), u, scale(u, -1.0))
        if best is None:
            best, best_u = depth, signed
        else:
            better = _v(depth) < _v(best)
            best, best_u = where(better, depth, best), vwhere(better, signed, best_u)
    return best, best_u


def capsule_box(p0, p1, radius, c, rot, h):
    """Signed distance of capsule p0-p1 against the box ``c``, rows ``rot`` of its rotation
    (columns: the box axes), half-extents ``h``."""
    a, b = rotate_t(rot, sub(p0, c)), rotate_t(rot, sub(p1, c))
    d = sub(b, a)
    _, f2 = _piece_minimum(a, d, h)
    gap = sqrt(maximum(f2, TINY))
    depth, _ = _least_overlap(a, b, h)
    inside = _v(f2) <= 0.0
    return where(inside, -depth, gap) - radius


def point_box(x, radius, c, rot, h):
    """:func:`neuroarm.geometry.box.point_box`: balls at ``x`` against the box (rows ``rot``); on
    arrays or Duals (the clearance field's gradient)."""
    return _point_box_parts(x, c, rot, h)[0] - radius


def point_box_contact(x, c, rot, h):
    """:func:`neuroarm.geometry.box.point_box_contact`: (signed distance, the box's nearest surface
    point) of points ``x``."""
    dist, inside, depth, axis, sign, a = _point_box_parts(x, c, rot, h)
    n_in = tuple(np.where(axis == i, sign, 0.0).astype(np.float32) for i in range(3))
    core_b = vwhere(inside, madd(a, depth, n_in), tuple(clip(a[i], -h[i], h[i]) for i in range(3)))
    return dist, add(c, rotate(rot, core_b))


def _point_box_parts(x, c, rot, h):
    """(signed distance, inside, least face overlap, its axis, its sign, x in the box frame) of points ``x``."""
    a = rotate_t(rot, sub(x, c))
    f2 = sum(maximum(absolute(a[i]) - h[i], 0.0) ** 2 for i in range(3))
    depth, axis, sign = None, None, None
    for i in range(3):
        plus, minus = h[i] - a[i], h[i] + a[i]
        d_i, s_i = minimum(plus, minus), np.where(_v(plus) <= _v(minus), 1.0, -1.0)
        if depth is None:
            depth, axis, sign = d_i, np.zeros(np.shape(_v(d_i)), np.int32), s_i
        else:
            better = _v(d_i) < _v(depth)
            depth, axis, sign = where(better, d_i, depth), np.where(better, i, axis), np.where(better, s_i, sign)
    inside = _v(f2) <= 0.0
    return where(inside, -depth, sqrt(maximum(f2, TINY))), inside, depth, axis, sign, a


# ---- the cylinder (neuroarm.geometry.cylinder) ----

def point_cylinder(x, c, w, radius, half):
    """(signed distance, nearest surface point) of point ``x``; ``w`` unit."""
    rel = sub(x, c)
    z = dot(rel, w)
    radial = madd(rel, -z, w)
    rho = norm(radial)
    rhat = unit_or(radial, perpendicular(w))
    dz, dr = absolute(z) - half, rho - radius
    sign = np.where(_v(z) >= 0.0, 1.0, -1.0)
    outside = (_v(dz) > 0.0) | (_v(dr) > 0.0)
    q_out = add(madd(c, clip(z, -half, half), w), scale(rhat, minimum(rho, radius)))
    gap = norm(sub(x, q_out))
    cap = _v(dz) > _v(dr)
    q_in = vwhere(cap, madd(add(c, radial), sign * half, w), add(madd(c, z, w), scale(rhat, radius)))
    return where(outside, gap, maximum(dz, dr)), vwhere(outside, q_out, q_in)


def _golden(f, lo, hi, steps: int):
    x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(steps):
        left = _v(f1) < _v(f2)
        lo, hi = np.where(left, lo, x1), np.where(left, x2, hi)
        new = np.where(left, hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo))
        fn = f(new)
        x1, x2 = np.where(left, new, x2), np.where(left, x1, new)
        f1, f2 = where(left, fn, f2), where(left, f1, fn)
    return np.where(_v(f1) < _v(f2), x1, x2), minimum(f1, f2)


def capsule_cylinder_clearance(a, b, radius, c, axis, cylinder_radius, half_length):
    """:func:`neuroarm.geometry.cylinder.capsule_cylinder_clearance`: the least signed point distance
    of the segment a-b to the cylinder (golden search, then both ends) less ``radius``."""
    w = unit_or(axis, (0.0, 0.0, 1.0))
    d = sub(b, a)
    sdf = lambda t: point_cylinder(madd(a, t, d), c, w, cylinder_radius, half_length)[0]  # noqa: E731
    zero = np.zeros_like(_v(dot(a, w) + dot(c, d)))
    t, f = _golden(sdf, zero, zero + 1.0, SEGMENT_STEPS)
    for end in (0.0, 1.0):
        fe = sdf(zero + end)
        t, f = np.where(_v(fe) < _v(f), end, t), minimum(fe, f)
    return f - radius


def kind_distance(kind: str, a, b, radius, g: dict):
    """:func:`neuroarm.geometry.kinds.kind_distance` (``exact_depth=False``) on coordinate triples:
    ``g`` the kind's parameters (points as triples, a box's ``rotation`` as three rows)."""
    if kind == "halfspace":
        return capsule_halfspace(a, b, radius, g["point"], g["normal"])[0]
    if kind == "sphere":
        return capsule_sphere(a, b, radius, g["centre"], g["radius"])[0]
    if kind == "capsule":
        return capsule_capsule(a, b, radius, g["p0"], g["p1"], g["radius"])[0]
    if kind == "box":
        return capsule_box(a, b, radius, g["centre"], g["rotation"], g["half_extents"])
    if kind == "cylinder":
        return capsule_cylinder_clearance(a, b, radius, g["centre"], g["axis"], g["radius"], g["half_length"])
    raise ValueError(f"unknown primitive kind {kind!r}")


def point_distance(kind: str, x, radius, g: dict):
    """:func:`neuroarm.geometry.kinds.point_distance`: balls at ``x`` against the primitives of ``kind``."""
    if kind == "box":
        return point_box(x, radius, g["centre"], g["rotation"], g["half_extents"])
    if kind == "cylinder":  # its closed form, as surface_point takes it
        return surface_point(kind, x, g)[0] - radius
    return kind_distance(kind, x, x, radius, g)  # the twin's kind_distance is exact_depth=False's


def surface_point(kind: str, x, g: dict):
    """(signed distance, nearest surface point) of point ``x`` to the primitives of ``kind``, as
    :func:`neuroarm.geometry.kinds.point_contact` takes them (a zero capsule; a box and a cylinder
    by their closed forms)."""
    if kind == "halfspace":
        return capsule_halfspace(x, x, 0.0, g["point"], g["normal"])
    if kind == "sphere":
        return capsule_sphere(x, x, 0.0, g["centre"], g["radius"])
    if kind == "capsule":
        return capsule_capsule(x, x, 0.0, g["p0"], g["p1"], g["radius"])
    if kind == "box":
        return point_box_contact(x, g["centre"], g["rotation"], g["half_extents"])
    w = unit_or(g["axis"], (0.0, 0.0, 1.0))
    return point_cylinder(x, g["centre"], w, g["radius"], g["half_length"])
