"""Vectors as coordinate triples (structure of arrays), the unrolled layout of the kinematics.

A vector is a tuple ``(x, y, z)`` of arrays of one batch shape (or broadcastable ones); a
rotation is a tuple of three rows. Public geometry functions take feature-first arrays
(points (3, ...), rotations (3, 3, ...)) and unpack them here, so XLA fuses the arithmetic
per coordinate instead of materialising (..., 3) broadcasts (tasks/obstacles.py measured
13x on an obstacle rollout).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

Vec = tuple[jax.Array, jax.Array, jax.Array]
TINY = 1e-30  # floor under squared norms: sqrt keeps a finite gradient at zero


class Contact(NamedTuple):
    """Signed distance between a link capsule A and a primitive B, with witness points.

    distance: (...) metres; negative = penetration depth (the shortest translation of A that
        separates the two), 0 = touching.
    point_a: (3, ...) a point on A's surface; point_b: (3, ...) on B's surface (when separated,
        the nearest points; when penetrating, B's point lies on B's supporting plane along
        ``normal``).
    normal: (3, ...) unit direction from B to A: ``point_a = point_b + distance * normal``;
        moving A along it increases the distance.
    """

    distance: jax.Array
    point_a: jax.Array
    point_b: jax.Array
    normal: jax.Array


def make_contact(distance, pa: Vec, pb: Vec, n: Vec) -> Contact:
    """A :class:`Contact` with every field broadcast to one batch shape."""
    parts = jnp.broadcast_arrays(distance, *pa, *pb, *n)
    return Contact(parts[0], jnp.stack(parts[1:4]), jnp.stack(parts[4:7]), jnp.stack(parts[7:10]))


def collides(contact: Contact) -> jax.Array:
    """Collision verdict (...) bool: penetration (distance < 0); touching is not a collision."""
    return contact.distance < 0.0


def unpack(x: jax.Array) -> Vec:
    x = jnp.asarray(x)
    return (x[0], x[1], x[2])


def unpack_rotation(m: jax.Array) -> tuple[Vec, Vec, Vec]:
    m = jnp.asarray(m)
    return tuple((m[i, 0], m[i, 1], m[i, 2]) for i in range(3))  # type: ignore[return-value]


def pack(v: Vec) -> jax.Array:
    return jnp.stack(jnp.broadcast_arrays(*v))


def add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vec, s) -> Vec:
    return (a[0] * s, a[1] * s, a[2] * s)


def madd(a: Vec, s, b: Vec) -> Vec:
    """a + s b."""
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


def dot(a: Vec, b: Vec) -> jax.Array:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a: Vec) -> jax.Array:
    return jnp.sqrt(jnp.maximum(dot(a, a), TINY))


def where(c, a: Vec, b: Vec) -> Vec:
    return (jnp.where(c, a[0], b[0]), jnp.where(c, a[1], b[1]), jnp.where(c, a[2], b[2]))


def unit_or(a: Vec, fallback: Vec) -> Vec:
    """a / |a|, or ``fallback`` (a unit vector) where |a| is below 1e-6: a gap of a micrometre
    between float32 points near a metre from the origin is rounding noise, not a direction
    (measured: a sphere centred on a link's axis got the axis as its normal from a 7e-9 gap)."""
    n2 = dot(a, a)
    ok = n2 > 1e-12
    inv = 1.0 / jnp.sqrt(jnp.where(ok, n2, 1.0))
    return where(ok, scale(a, inv), fallback)


def perpendicular(a: Vec) -> Vec:
    """A unit vector perpendicular to ``a`` (any, where a = 0): a crossed with the world axis
    it is least aligned with."""
    ax, ay, az = (jnp.abs(c) for c in a)
    use_x = (ax <= ay) & (ax <= az)
    use_y = ~use_x & (ay <= az)
    one, zero = jnp.ones_like(ax), jnp.zeros_like(ax)
    e = (jnp.where(use_x, one, zero), jnp.where(use_y, one, zero), jnp.where(use_x | use_y, zero, one))
    return unit_or(cross(a, e), (one, zero, zero))


def rotate(m: tuple[Vec, Vec, Vec], v: Vec) -> Vec:
    """m @ v (local to world for a rotation whose columns are the local axes)."""
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


def rotate_t(m: tuple[Vec, Vec, Vec], v: Vec) -> Vec:
    """m^T @ v (world to local)."""
    return tuple(m[0][j] * v[0] + m[1][j] * v[1] + m[2][j] * v[2] for j in range(3))  # type: ignore[return-value]


def quat_to_matrix(q: jax.Array) -> jax.Array:
    """Rotation matrices (3, 3, ...) of quaternions (4, ...) ordered (w, x, y, z) as MuJoCo's,
    normalised first.

    >>> import numpy as np
    >>> np.round(np.asarray(quat_to_matrix(jnp.array([0.0, 0.0, 0.0, 1.0]))), 6).tolist()
    [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    q = jnp.asarray(q)
    q = q / jnp.sqrt(jnp.maximum((q * q).sum(axis=0), TINY))
    w, x, y, z = q[0], q[1], q[2], q[3]
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return jnp.stack([jnp.stack(r) for r in rows])


def core_points(a: Vec, b: Vec, s: Vec, q: Vec, n_out: Vec, depth, n_in: Vec, inside):
    """Normal and the two core points of a segment a-b against a convex solid: separated, the
    segment's nearest point ``s`` and the solid's ``q`` along ``n_out``; penetrating (``inside``),
    the segment's deepest point along ``n_in`` (an endpoint, or ``s`` where the segment runs across
    the normal) and that point pushed out by ``depth``. Returns ``(n, core_a, core_b)``."""
    sa, sb = dot(a, n_in), dot(b, n_in)
    deep = where(jnp.abs(sa - sb) <= 1e-7 * (jnp.abs(sa) + jnp.abs(sb) + 1e-6), s, where(sa < sb, a, b))
    return where(inside, n_in, n_out), where(inside, deep, s), where(inside, madd(deep, depth, n_in), q)
