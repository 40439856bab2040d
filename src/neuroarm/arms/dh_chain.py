"""The DH chain's algebra, independent of the array library (JAX or NumPy).

``chain_frames`` walks ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` one element at a time,
the DH table's constant zeros and ones folded away in Python (:mod:`neuroarm.arms.kinematics`
explains why); the arrays it multiplies and adds can be JAX (the simulator) or NumPy
(:mod:`neuroarm.arms.numpy_fk`), so both run the same operations in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from neuroarm.arms.spec import Arm, rpy_matrix


# pi/2 in three parts for Cody-Waite range reduction (Cephes' split): the first two have few
# significant bits, so k * part is exact in float32 for |k| < 2^12.
PIO2 = (1.5703125, 4.837512969970703125e-4, 7.54978995489188216e-8)


def float32_sincos(x: Any, xp: Any) -> tuple[Any, Any]:
    """sin and cos of float32 ``x`` with the array module ``xp`` (``jax.numpy`` or ``numpy``).

    One range reduction to [-pi/4, pi/4] around the nearest multiple k of pi/2, Cephes'
    single-precision minimax polynomials for sin and cos there, and a quadrant swap by k mod 4;
    the same float32 operations in the same order for both modules, so JAX and NumPy agree to the bit.
    """
    k = xp.round(x * (2 / math.pi))  # NumPy rounds half to even, as jnp.round
    r = ((x - k * PIO2[0]) - k * PIO2[1]) - k * PIO2[2]
    r2 = r * r
    sin_r = r + r * r2 * (-1.6666654611e-1 + r2 * (8.3321608736e-3 + r2 * -1.9515295891e-4))
    cos_r = 1 - 0.5 * r2 + r2 * r2 * (4.166664568298827e-2 + r2 * (-1.388731625493765e-3 + r2 * 2.443315711809948e-5))
    quadrant = k.astype(xp.int32)
    odd = (quadrant & 1) == 1
    sin = xp.where(odd, cos_r, sin_r)
    cos = xp.where(odd, sin_r, cos_r)
    return xp.where((quadrant & 2) == 2, -sin, sin), xp.where(((quadrant + 1) & 2) == 2, -cos, cos)


def _const(v: float) -> float:
    """Snap cos/sin of right angles to exact 0/1 so the terms drop out."""
    for exact in (0.0, 1.0, -1.0):
        if abs(v - exact) < 1e-12:
            return exact
    return v


def _mul(x: Any, y: Any) -> Any:
    if isinstance(x, float) and isinstance(y, float):
        return x * y
    for u, v in ((x, y), (y, x)):
        if isinstance(u, float):
            return 0.0 if u == 0.0 else v if u == 1.0 else -v if u == -1.0 else u * v
    return x * y


def _add(*terms: Any) -> Any:
    out: Any = 0.0
    for t in terms:
        if isinstance(t, float) and t == 0.0:
            continue
        out = t if (isinstance(out, float) and out == 0.0) else out + t
    return out


def _base_rotation(arm: Arm) -> list[list[Any]]:
    """Rotation of DH frame 0 as Python constants (the literal identity for the presets)."""
    if not any(arm.base_rpy):
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return [[_const(float(v)) for v in row] for row in rpy_matrix(arm.base_rpy)]


def chain_frames(arm: Arm, qs, upto: int, sincos: Callable) -> tuple[list[tuple], list[list]]:
    """Frame origins 0..upto (each a 3-tuple) and the rotation of frame ``upto`` (3x3 nested list).

    ``qs`` is indexable by joint: ``qs[i]`` is the batch of angles of joint i (any shape, any array
    type); ``sincos(theta) -> (sin, cos)`` of that array type.
    """
    r = _base_rotation(arm)
    p: tuple[Any, Any, Any] = tuple(float(v) for v in arm.base_xyz)  # type: ignore[assignment]
    origins = [p]
    for i in range(upto):
        theta = qs[i] + arm.theta_offset[i]
        s, c = sincos(theta)
        ca, sa = _const(math.cos(arm.alpha[i])), _const(math.sin(arm.alpha[i]))
        ac, as_ = _mul(arm.a[i], c), _mul(arm.a[i], s)
        p = tuple(_add(p[k], _mul(r[k][0], ac), _mul(r[k][1], as_), _mul(r[k][2], float(arm.d[i]))) for k in range(3))
        new = []
        for row in r:
            x0 = _add(_mul(row[0], c), _mul(row[1], s))
            perp = _add(_mul(row[1], c), _mul(-1.0, _mul(row[0], s)))  # (R Rz)[:, 1]
            x1 = _add(_mul(perp, ca), _mul(row[2], sa))
            x2 = _add(_mul(perp, -sa), _mul(row[2], ca))
            new.append([x0, x1, x2])
        r = new
        origins.append(p)
    return origins, r


def tool_point(arm: Arm, origins, r) -> tuple[Any, Any, Any]:
    o = arm.tool_offset
    return tuple(_add(origins[-1][k], *(_mul(r[k][j], float(o[j])) for j in range(3))) for k in range(3))
