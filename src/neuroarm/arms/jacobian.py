"""Arm maths shared by the task, the baselines and the safety filter (joint-first layout).

Every array puts its feature axis (joint, xyz) first and batch axes after it, as task states
do. The tool Jacobian is never formed as a matrix: its columns come one per joint from a
forward-mode JVP of the forward kinematics, and the 3x3 systems of damped least squares are
solved elementwise over the batch by Cramer's rule (faster on CPU than batched ``linalg.solve``
on such tiny systems).

Damped least squares (Wampler 1986; Nakamura & Hanafusa 1986)::

    dq = J^T (J J^T + lambda^2 I)^-1 dx
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp

from neuroarm.arms.kinematics import tool_position_jf
from neuroarm.arms.spec import Arm

DLS_DAMPING = 0.02  # m: lambda of damped least squares


def column(values, like: jax.Array) -> jax.Array:
    """Constants (F,) shaped (F, 1, ..., 1) to broadcast against ``like`` (F, ...).

    >>> column([1.0, 2.0], jnp.zeros((2, 5, 3))).shape
    (2, 1, 1)
    """
    return jnp.asarray(values, like.dtype).reshape((-1,) + (1,) * (like.ndim - 1))


def norm(v: jax.Array) -> jax.Array:
    """Euclidean norm over the leading (feature) axis: (F, ...) -> (...)."""
    return jnp.sqrt((v * v).sum(axis=0))


def jacobian_columns(f: Callable[[jax.Array], jax.Array], q: jax.Array, joints: Sequence[int]) -> list[jax.Array]:
    """df/dq_j at joint-first ``q`` (J, ...) for each joint j in ``joints``, one forward-mode JVP
    each (the batch stays in the trailing axes)."""
    return [jax.jvp(f, (q,), (jnp.zeros_like(q).at[j].set(1.0),))[1] for j in joints]


def solve3(a: list[list[jax.Array]], b: jax.Array) -> list[jax.Array]:
    """Solve the 3x3 systems ``a y = b`` elementwise over batch axes (Cramer's rule); ``a`` is a
    nested 3x3 list of batch arrays, ``b`` (3, ...); returns [y0, y1, y2]."""
    def det(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

    d = det(a)
    out = []
    for k in range(3):
        m = [[b[r] if c == k else a[r][c] for c in range(3)] for r in range(3)]
        out.append(det(m) / d)
    return out


def dls_from_columns(cols: list[jax.Array], dx: jax.Array, damping: float = DLS_DAMPING) -> jax.Array:
    """Joint changes (len(cols), ...) moving the point whose Jacobian columns are ``cols`` (3, ...)
    each by ``dx`` (3, ...) to first order: dq = J^T (J J^T + damping^2 I)^-1 dx."""
    # J J^T + lambda^2 I, entry (r, k) = sum over joints of J_rj J_kj
    a = [[sum(c[r] * c[k] for c in cols) + (damping ** 2 if r == k else 0.0) for k in range(3)] for r in range(3)]
    y = solve3(a, dx)
    return jnp.stack([sum(c[r] * y[r] for r in range(3)) for c in cols])  # J^T y


def dls_step(arm: Arm, q: jax.Array, dx: jax.Array, free: jax.Array | None = None,
             damping: float = DLS_DAMPING) -> jax.Array:
    """Active-joint changes (n_active, ...) rad moving the tool by ``dx`` (3, ...) m to first order,
    by damped least squares on the tool Jacobian at joint-first ``q`` (J, ...). A joint that
    ``free`` (J, ...) marks False (locked) gets a zero column, so the working joints make up for it."""
    return dls_from_columns(tool_columns(arm, q, free), dx, damping)


def tool_columns(arm: Arm, q: jax.Array, free: jax.Array | None = None) -> list[jax.Array]:
    """The tool Jacobian's columns d tool / d q_j (3, ...) of the active joints at joint-first ``q``
    (J, ...); a joint that ``free`` (J, ...) marks False gets a zero column."""
    cols = jacobian_columns(lambda x: tool_position_jf(arm, x), q, arm.active_indices)
    if free is not None:
        cols = [c * free[j] for c, j in zip(cols, arm.active_indices)]
    return cols


def scaled_to_limit(dq: jax.Array, max_delta) -> jax.Array:
    """Joint changes (n, ...) scaled as a whole so that no joint moves more than ``max_delta``
    (rad; the direction is kept).

    >>> [round(float(v), 3) for v in scaled_to_limit(jnp.asarray([0.2, -0.1]), 0.1)]
    [0.1, -0.05]
    """
    biggest = jnp.max(jnp.abs(dq), axis=0)
    return dq * jnp.minimum(1.0, max_delta / jnp.maximum(biggest, 1e-12))


def resolved_ik(arm: Arm, q: jax.Array, target: jax.Array, free: Sequence[int], iters: int, damping: float,
                max_step: float, free_mask: jax.Array | None = None) -> jax.Array:
    """``iters`` damped-least-squares steps from joint-first ``q`` (J, ...) toward ``target`` (3, ...) m
    over the joints ``free``, each scaled as a whole to at most ``max_step`` rad (a trust region) and
    clipped to the joint limits: the joint angles (J, ...) rad
    (:class:`neuroarm.baselines.resolving_ik.ResolvingIK`). ``free_mask`` (J, ...): joints it marks
    False get a zero column (a failed joint of the episode)."""
    lower, upper = column(arm.lower, q), column(arm.upper, q)

    def tool(x):
        return tool_position_jf(arm, x)

    def iterate(_, x):
        e = target - tool(x)
        cols = jacobian_columns(tool, x, free)  # one forward-mode JVP per free joint: dp/dq_j (3, ...)
        if free_mask is not None:
            cols = [c * free_mask[j] for c, j in zip(cols, free)]
        dq = scaled_to_limit(dls_from_columns(cols, e, damping), max_step)
        return jnp.clip(x + jnp.zeros_like(x).at[jnp.asarray(free)].set(dq), lower, upper)

    return jax.lax.fori_loop(0, iters, iterate, q) if free else q
