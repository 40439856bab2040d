"""Forward kinematics in NumPy, equal to the simulator's (:mod:`neuroarm.arms.kinematics`) to the bit.

The same DH walk (:func:`neuroarm.arms.dh_chain.chain_frames`) over NumPy arrays, with the same
single-precision sin/cos (Cody-Waite reduction, Cephes polynomials) written with the same
float32 operations in the same order: the targets a protocol draws and the tool points a
standalone export computes agree with the JAX simulator exactly (``tests/arms/test_numpy_fk.py``),
and the commands that only draw targets need no JAX. ``float64`` input computes in float64 with
``np.sin``/``np.cos`` (as the simulator does under ``jax_enable_x64``).
"""

from __future__ import annotations

import numpy as np

from neuroarm.arms.dh_chain import chain_frames as _chain_frames
from neuroarm.arms.dh_chain import tool_point
from neuroarm.arms.spec import Arm

_PIO2 = (1.5703125, 4.837512969970703125e-4, 7.54978995489188216e-8)  # pi/2 in three parts (kinematics._PIO2)
_TWO_OVER_PI = 0.6366197723675814  # 2 / pi


def sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos of float32 ``x`` exactly as :func:`neuroarm.arms.kinematics.sincos` computes them."""
    x = np.asarray(x)
    if x.dtype == np.float64:
        return np.sin(x), np.cos(x)
    x = x.astype(np.float32, copy=False)
    k = np.round(x * _TWO_OVER_PI)  # NumPy rounds half to even, as jnp.round
    r = ((x - k * _PIO2[0]) - k * _PIO2[1]) - k * _PIO2[2]
    r2 = r * r
    sin_r = r + r * r2 * (-1.6666654611e-1 + r2 * (8.3321608736e-3 + r2 * -1.9515295891e-4))
    cos_r = 1 - 0.5 * r2 + r2 * r2 * (4.166664568298827e-2 + r2 * (-1.388731625493765e-3 + r2 * 2.443315711809948e-5))
    quadrant = k.astype(np.int32)
    odd = (quadrant & 1) == 1
    sin = np.where(odd, cos_r, sin_r)
    cos = np.where(odd, sin_r, cos_r)
    return np.where((quadrant & 2) == 2, -sin, sin), np.where(((quadrant + 1) & 2) == 2, -cos, cos)


def _float(q) -> np.ndarray:
    q = np.asarray(q)
    return q if q.dtype == np.float64 else q.astype(np.float32)


def _joint(q: np.ndarray):
    return [q[..., i] for i in range(q.shape[-1])]


def _stack3(v, like: np.ndarray) -> np.ndarray:
    return np.stack([np.broadcast_to(np.asarray(x, like.dtype), like.shape) for x in v], axis=-1)


def frames(arm: Arm, q, upto: int | None = None) -> np.ndarray:
    """Frame origins 0..upto for ``q`` (..., J) rad; (..., upto+1, 3) m (:func:`neuroarm.arms.kinematics.frames`)."""
    q = _float(q)
    origins, _ = _chain_frames(arm, _joint(q), arm.n_joints if upto is None else upto, sincos)
    return np.stack([_stack3(p, q[..., 0]) for p in origins], axis=-2)


def tool_position(arm: Arm, q) -> np.ndarray:
    """Tool point (..., 3) m for ``q`` (..., J) rad (:func:`neuroarm.arms.kinematics.tool_position`).

    >>> from neuroarm.arms import get_arm
    >>> tool_position(get_arm("planar2"), np.zeros((1, 2))).round(3).tolist()
    [[0.9, 0.0, 0.0]]
    """
    q = _float(q)
    origins, r = _chain_frames(arm, _joint(q), arm.tool_frame, sincos)
    return _stack3(tool_point(arm, origins, r), q[..., 0])


def chain_points(arm: Arm, q) -> np.ndarray:
    """Frame origins 0..tool_frame then the tool point, (..., tool_frame+2, 3) m, for ``q`` (..., J)
    (:func:`neuroarm.arms.kinematics.chain_points`): the polyline the link capsules follow."""
    q = _float(q)
    origins, r = _chain_frames(arm, _joint(q), arm.tool_frame, sincos)
    return np.stack([_stack3(p, q[..., 0]) for p in origins + [tool_point(arm, origins, r)]], axis=-2)
