"""Forward-mode derivatives in NumPy with JAX's own JVP rules: the exported controllers' Jacobians.

The simulator takes its tool Jacobian and the safety filter's clearance gradient by ``jax.jvp``
(:func:`neuroarm.arms.jacobian.jacobian_columns`), one pass per joint with tangent e_j, through
the float32 sin/cos polynomials of the DH walk. A :class:`Dual` (value, tangent) runs the same
code (:func:`neuroarm.arms.dh_chain.chain_frames`, the sphere checks) with the tangent rules of
``jax._src.lax``: ``d(x y) = dx y + x dy``, ``d(x / y) = dx / y + (-dy x) (1 / y^2)``,
``d(x^2) = dx (2 x)``, ``d sqrt(x) = dx (0.5 / sqrt(x))``, ``d max(x, y) = dx [x = m] / (1 + [y = m])
+ dy [y = m] / (1 + [x = m])`` (the same for min; ties split), ``where`` selects tangents. Tangents in several joints travel together (a
trailing direction axis), each with its own pass's operations. The
float32 operations match the simulator's, so the columns agree to the bit where XLA keeps the
order (``tests/arms/test_numpy_jacobian.py``); an analytic Jacobian differs by float32 rounding,
which an ill-conditioned damped least squares step amplifies past 1e-5 m within an episode.
NumPy only (copied into exports).
"""

from __future__ import annotations

import numpy as np

from neuroarm.arms.dh_chain import float32_sincos


def _e(x):
    """A value against the tangents' trailing direction axis."""
    return x[..., None] if isinstance(x, np.ndarray) else x


class Dual:
    """A value ``v`` (batch shape) and its tangents ``d`` (batch shape + (directions,)): one
    forward-mode pass carries the derivative in every seeded joint at once, each direction with the
    float32 operations a pass of its own would run."""

    __array_ufunc__ = None  # ndarray op Dual -> Dual's reflected method

    def __init__(self, v, d) -> None:
        self.v, self.d = v, d

    def __add__(self, o):
        return Dual(self.v + o.v, self.d + o.d) if isinstance(o, Dual) else Dual(self.v + o, self.d)

    def __radd__(self, o):
        return Dual(o + self.v, self.d)

    def __sub__(self, o):
        return Dual(self.v - o.v, self.d - o.d) if isinstance(o, Dual) else Dual(self.v - o, self.d)

    def __rsub__(self, o):
        return Dual(o - self.v, -self.d)

    def __mul__(self, o):
        if isinstance(o, Dual):
            return Dual(self.v * o.v, self.d * _e(o.v) + _e(self.v) * o.d)
        return Dual(self.v * o, self.d * _e(o))

    def __rmul__(self, o):
        return Dual(o * self.v, _e(o) * self.d)

    def __truediv__(self, o):
        if isinstance(o, Dual):
            return Dual(self.v / o.v, self.d / _e(o.v) + (-o.d * _e(self.v)) * _e(1 / (o.v * o.v)))
        return Dual(self.v / o, self.d / _e(o))

    def __rtruediv__(self, o):
        return Dual(o / self.v, (-self.d * _e(o)) * _e(1 / (self.v * self.v)))

    def __neg__(self):
        return Dual(-self.v, -self.d)

    def __pow__(self, p):
        if p != 2:
            raise ValueError("Dual supports only ** 2")
        return Dual(self.v * self.v, self.d * _e(2 * self.v))


def value(x):
    return x.v if isinstance(x, Dual) else x


def _select(x, m, y):
    """JAX's ``_balanced_eq(x, m, y)``: 1 where x is the result, 1/2 on a tie, else 0."""
    one = np.ones_like(m)
    return np.where(x == m, one, 0 * one) / np.where(y == m, 2 * one, one)


def _extremum(fn, x, y):
    xv, yv = value(x), value(y)
    m = fn(xv, yv)
    if not isinstance(x, Dual) and not isinstance(y, Dual):
        return m
    d = None
    if isinstance(x, Dual):
        d = x.d * _e(_select(xv, m, yv))
    if isinstance(y, Dual):
        dy = y.d * _e(_select(yv, m, xv))
        d = dy if d is None else d + dy
    return Dual(m, d)


def maximum(x, y):
    return _extremum(np.maximum, x, y)


def minimum(x, y):
    return _extremum(np.minimum, x, y)


def clip(x, lo, hi):
    """``jnp.clip``: ``minimum(hi, maximum(lo, x))``."""
    return minimum(hi, maximum(lo, x))


def absolute(x):
    """``jnp.abs``: tangent ``sign(x) dx`` (0 at 0, JAX's rule)."""
    if not isinstance(x, Dual):
        return np.abs(x)
    return Dual(np.abs(x.v), x.d * _e(np.sign(x.v)))


def least(xs):
    """The least of ``xs`` (values or Duals that broadcast together), as one ``jnp.min`` over their
    stacked axis: ties share the tangent evenly (JAX's reduce-min rule)."""
    vals = np.broadcast_arrays(*[np.asarray(value(x)) for x in xs])
    m = np.min(np.stack(vals), axis=0)
    duals = [x for x in xs if isinstance(x, Dual)]
    if not duals:
        return m
    n = duals[0].d.shape[-1]
    hit = [(v == m) for v in vals]
    count = sum(h.astype(m.dtype) for h in hit)
    d = sum(x.d * _e(h.astype(m.dtype)) for x, h in zip(xs, hit) if isinstance(x, Dual))
    return Dual(m, np.broadcast_to(d, m.shape + (n,)) / _e(count))


def sqrt(x):
    if not isinstance(x, Dual):
        return np.sqrt(x)
    s = np.sqrt(x.v)
    return Dual(s, x.d * _e(0.5 / s))


def where(c, x, y):
    if not isinstance(x, Dual) and not isinstance(y, Dual):
        return np.where(c, x, y)
    # a constant's tangent is zero (also where it is inf or nan: 0 * inf would be nan)
    tx = x.d if isinstance(x, Dual) else np.zeros(np.shape(x) + (1,), np.float32)
    ty = y.d if isinstance(y, Dual) else np.zeros(np.shape(y) + (1,), np.float32)
    return Dual(np.where(c, value(x), value(y)), np.where(_e(np.asarray(c)), tx, ty))


class DualNumpy:
    """What :func:`neuroarm.arms.dh_chain.float32_sincos` asks of its array module, for Duals."""

    int32 = np.int32

    @staticmethod
    def round(x):
        return np.round(value(x))  # a step function: no tangent

    where = staticmethod(where)


def sincos(x):
    """float32 sin and cos of a Dual (or an array), as the simulator's (``dh_chain.float32_sincos``)."""
    return float32_sincos(x, DualNumpy if isinstance(x, Dual) else np)


def seeded(q: np.ndarray, joints) -> list:
    """Joint-last ``q`` (..., J) as per-joint Duals seeded with e_j for each j in ``joints`` (direction
    k of joint i is 1 where i = joints[k]: ``jnp.zeros_like(q).at[j].set(1)`` per pass)."""
    joints = list(joints)
    eye = np.zeros((q.shape[-1], len(joints)), q.dtype)
    for k, j in enumerate(joints):
        eye[j, k] = 1
    return [Dual(q[..., i], np.broadcast_to(eye[i], q.shape[:-1] + (len(joints),))) for i in range(q.shape[-1])]
