"""Batched forward kinematics in JAX (standard DH).

Frame i from frame i-1: ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, so
``p_i = p_{i-1} + R_{i-1} (a_i cos theta_i, a_i sin theta_i, d_i)`` and ``R_i = R_{i-1} Rot(A_i)``,
starting from the arm's fixed base pose ``(p_0, R_0)`` (the origin and identity for the presets).

The chain is unrolled element by element (structure of arrays): every rotation entry is its
own batch-shaped array or a Python constant, so products with the constant zeros and ones of
the DH table (alpha = 0 or +-90 deg, a or d = 0, the identity base frame) vanish at trace time
and XLA sees only large elementwise kernels. This is about 10x faster on CPU than 3x3 matmuls
over a trailing (3, 3) axis.
"""

from __future__ import annotations


import jax
import jax.numpy as jnp

from neuroarm.arms import dh_chain
from neuroarm.arms.dh_chain import tool_point
from neuroarm.arms.spec import Arm

Scalar = float | jax.Array


def sincos(x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """sin and cos together, about 3x faster than ``jnp.sin`` + ``jnp.cos`` on CPU.

    One range reduction to [-pi/4, pi/4] around the nearest multiple k of pi/2, Cephes'
    single-precision minimax polynomials for sin and cos there, and a quadrant swap by k mod 4.
    Max error 1e-7 for |x| <= 20 rad (joint angles are bounded by their limits); accuracy
    degrades for |x| beyond ~1e4 rad. Float64 input (with ``jax_enable_x64``) goes to ``jnp.sin``/``jnp.cos``.

    >>> s, c = sincos(jnp.asarray([0.0, 1.0, -3.0]))
    >>> bool(jnp.allclose(s, jnp.sin(jnp.asarray([0.0, 1.0, -3.0])), atol=1e-6))
    True
    """
    x = jnp.asarray(x)
    if x.dtype == jnp.float64:  # the polynomials are single precision; float64 (x64) callers get float64
        return jnp.sin(x), jnp.cos(x)
    return dh_chain.float32_sincos(x, jnp)


def chain_frames(arm: Arm, qs, upto: int) -> tuple[list[tuple[Scalar, Scalar, Scalar]], list[list[Scalar]]]:
    """Frame origins 0..upto (each a 3-tuple) and the rotation of frame ``upto`` (3x3 nested list).

    ``qs`` is indexable by joint: ``qs[i]`` is the batch of angles of joint i (any shape).
    """
    return dh_chain.chain_frames(arm, qs, upto, sincos)


class _joints_last:
    """View of a joint-last array (..., J) indexable by joint."""

    def __init__(self, q: jax.Array) -> None:
        self.q = q

    def __getitem__(self, i: int) -> jax.Array:
        return self.q[..., i]


def _stack3(v: tuple[Scalar, ...], like: jax.Array) -> jax.Array:
    return jnp.stack([jnp.broadcast_to(jnp.asarray(x, like.dtype), like.shape) for x in v], axis=-1)


def frame_positions(arm: Arm, q) -> jax.Array:
    """Origins of frames 0..J for a batch of configurations.

    Args:
        arm: the chain (``neuroarm.arms.get_arm(name)``).
        q: joint angles, shape (N, J), radians (NumPy or JAX).

    Returns:
        Array of shape (N, J+1, 3), metres; frame 0 is the base.

    >>> import numpy as np
    >>> from neuroarm.arms import get_arm
    >>> arm = get_arm("oscar6")
    >>> frame_positions(arm, np.zeros((2, 6))).shape
    (2, 7, 3)
    """
    q = jnp.asarray(q, dtype=jnp.result_type(float))
    if q.ndim != 2 or q.shape[1] != arm.n_joints:
        raise ValueError(f"q must have shape (N, {arm.n_joints}) for arm {arm.name!r}, got {tuple(q.shape)}")
    return frames(arm, q)


def frames(arm: Arm, q: jax.Array, upto: int | None = None) -> jax.Array:
    """Frame origins 0..upto for ``q`` of any batch shape (..., J); returns (..., upto+1, 3), metres."""
    origins, _ = chain_frames(arm, _joints_last(q), arm.n_joints if upto is None else upto)
    like = q[..., 0]
    return jnp.stack([_stack3(p, like) for p in origins], axis=-2)


def tool_position(arm: Arm, q: jax.Array) -> jax.Array:
    """Tool point for configurations ``q`` (..., J), metres, shape (..., 3)."""
    origins, r = chain_frames(arm, _joints_last(q), arm.tool_frame)
    return _stack3(tool_point(arm, origins, r), q[..., 0])


def tool_position_jf(arm: Arm, q: jax.Array) -> jax.Array:
    """Tool point for joint-first configurations ``q`` (J, ...), metres, shape (3, ...).

    The layout of task states: feature axis first keeps the batch axes contiguous.
    """
    origins, r = chain_frames(arm, q, arm.tool_frame)
    return jnp.stack([jnp.broadcast_to(jnp.asarray(x, q.dtype), q.shape[1:]) for x in tool_point(arm, origins, r)])


def chain_points(arm: Arm, q: jax.Array) -> jax.Array:
    """Frame origins 0..tool_frame then the tool point, (..., tool_frame+2, 3), metres.

    These are the polyline vertices used for plots and for collision along the whole arm.
    """
    origins, r = chain_frames(arm, _joints_last(q), arm.tool_frame)
    like = q[..., 0]
    return jnp.stack([_stack3(p, like) for p in origins + [tool_point(arm, origins, r)]], axis=-2)


def tool_pose(arm: Arm, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Tool point (..., 3) m and the rotation of the tool frame (..., 3, 3) for ``q`` (..., J);
    column k of the rotation is the frame's k-th axis in base coordinates (column 2 = approach)."""
    origins, r = chain_frames(arm, _joints_last(q), arm.tool_frame)
    like = q[..., 0]
    rot = jnp.stack([_stack3(tuple(r[k][j] for k in range(3)), like) for j in range(3)], axis=-1)
    return _stack3(tool_point(arm, origins, r), like), rot


def chain_points_jf(arm: Arm, q: jax.Array) -> jax.Array:
    """Joint-first :func:`chain_points`: ``q`` (J, ...) -> (tool_frame+2, 3, ...), metres (task-state layout)."""
    origins, r = chain_frames(arm, q, arm.tool_frame)
    batch = q.shape[1:]
    pts = origins + [tool_point(arm, origins, r)]
    return jnp.stack([jnp.stack([jnp.broadcast_to(jnp.asarray(x, q.dtype), batch) for x in p]) for p in pts])
