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
from neuroarm.arms.dh_chain import float32_sincos, tool_point
from neuroarm.arms.spec import Arm



def sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos of float32 ``x`` exactly as :func:`neuroarm.arms.kinematics.sincos` computes them."""
    x = np.asarray(x)
    if x.dtype == np.float64:
        return np.sin(x), np.cos(x)
    return float32_sincos(x.astype(np.float32, copy=False), np)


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
