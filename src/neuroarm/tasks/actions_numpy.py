"""NumPy twins of the action adapters (:mod:`neuroarm.tasks.actions`) for exported controllers.

The joint step an action asks for, with the same float32 operations in the same order as the
simulator: joint deltas as they are; a Cartesian tool displacement turned into joint changes by
damped least squares on the tool Jacobian
(:func:`dls`; the Jacobian by the simulator's JVP rules, :mod:`neuroarm.arms.numpy_jacobian`), with its residual bases
``straight``, ``straight-clear`` (its links' clearance field, :func:`null_motion`, and the turn toward
the task's ``approach``, :func:`approach_motion`), ``cylindrical`` and ``resolving-ik`` (the re-solving IK's joint step, :func:`resolved_ik`). ``task``: anything with the :class:`~neuroarm.tasks.ReachTask`
fields (the task itself, or an export's settings from ``io.json``). Layout: batch first, the
feature axis (joint, xyz) last. NumPy only (copied into exports).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from neuroarm.arms.dh_chain import chain_frames
from neuroarm.arms.numpy_fk import sincos as np_sincos, tool_position
from neuroarm.arms.numpy_dual import seeded, sincos, value
from neuroarm.arms.numpy_jacobian import tangents, tool_columns
from neuroarm.tasks.scene_numpy import capsules_of, link_point_gaps

DLS_DAMPING = 0.02  # m: lambda of damped least squares (neuroarm.arms.jacobian.DLS_DAMPING)
BASES = ("straight", "straight-clear", "cylindrical", "resolving-ik")  # residual bases with a NumPy twin (the "ik" base has none)
STRAIGHT_CLEAR = (0.08, 10.0, 1e-3)  # actions.StraightClear: reach (m of gap), gain, v_floor (m/rad)
APPROACH = (2.0, 1e-3)  # actions.approach_motion: gain, g_floor (1/rad)


class ResolvingIKNumbers(NamedTuple):
    """The re-solving IK's numbers: the baseline's defaults and its residual base's
    (:class:`neuroarm.baselines.resolving_ik.ResolvingIK`, :class:`neuroarm.tasks.actions.ResolvedIK`)."""

    iters: int  # damped-least-squares iterations per step, from the current pose
    damping: float  # m, lambda
    max_step: float  # rad, the largest joint change of one iteration (the trust region)


RESOLVING_IK = ResolvingIKNumbers(10, 0.02, 0.2)


def f32(values) -> np.ndarray:
    return np.asarray(values, np.float32)


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis."""
    return np.sqrt((v * v).sum(axis=-1))


def _solve3(a, b):
    """Cramer's rule for the 3x3 systems a y = b elementwise (``neuroarm.arms.jacobian.solve3``)."""
    def det(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

    d = det(a)
    return [det([[b[r] if c == k else a[r][c] for c in range(3)] for r in range(3)]) / d for k in range(3)]


def dls(cols: list, dx: np.ndarray, damping: float = DLS_DAMPING) -> np.ndarray:
    """Joint changes (..., len(cols)) moving a point with Jacobian columns ``cols`` (each (..., 3))
    by ``dx`` (..., 3) to first order: dq = J^T (J J^T + damping^2 I)^-1 dx."""
    a = [[sum(c[..., r] * c[..., k] for c in cols) + (np.float32(damping ** 2) if r == k else 0.0) for k in range(3)]
         for r in range(3)]
    y = _solve3(a, [dx[..., r] for r in range(3)])
    return np.stack([sum(c[..., r] * y[r] for r in range(3)) for c in cols], axis=-1)


def scaled_to_limit(dq: np.ndarray, max_delta) -> np.ndarray:
    """Joint changes (..., n) scaled as a whole so no joint moves more than ``max_delta`` rad."""
    biggest = np.max(np.abs(dq), axis=-1)
    return dq * np.minimum(1.0, np.float32(max_delta) / np.maximum(biggest, np.float32(1e-12)))[..., None]


def cylindrical_step(tool: np.ndarray, target: np.ndarray, max_cartesian) -> np.ndarray:
    """The displacement (..., 3) ``max_cartesian`` along the path straight in (azimuth, horizontal
    distance, height) from ``tool`` to ``target`` (``neuroarm.tasks.actions.cylindrical_step``)."""
    rho, rho_t = norm(tool[..., :2]), norm(target[..., :2])
    phi = np.arctan2(tool[..., 1], tool[..., 0])
    pi = np.float32(np.pi)
    dphi = np.mod(np.arctan2(target[..., 1], target[..., 0]) - phi + pi, 2 * pi) - pi
    drho, dz = rho_t - rho, target[..., 2] - tool[..., 2]
    length = np.sqrt((0.5 * (rho + rho_t) * dphi) ** 2 + drho ** 2 + dz ** 2)
    s = np.minimum(1.0, np.float32(max_cartesian) / np.maximum(length, np.float32(1e-12)))
    r, ang = rho + s * drho, phi + s * dphi
    way = np.stack([r * np.cos(ang), r * np.sin(ang), tool[..., 2] + s * dz], axis=-1)
    return np.where((s >= 1.0)[..., None], target - tool, way - tool)


def resolved_ik(arm, q: np.ndarray, target: np.ndarray, joints: list[int], free: np.ndarray, iters: int,
                damping: float, max_step: float) -> np.ndarray:
    """``iters`` damped-least-squares steps from ``q`` (..., J) toward ``target`` (..., 3) m over
    ``joints`` (``neuroarm.arms.jacobian.resolved_ik``): the joint angles (..., J) rad."""
    lower, upper = f32(arm.lower), f32(arm.upper)
    x = f32(q)
    for _ in range(iters if joints else 0):
        e = target - tool_position(arm, x)
        cols = [c * free[..., j, None] for c, j in zip(tool_columns(arm, x, joints), joints)]
        step = np.zeros_like(x)
        step[..., joints] = scaled_to_limit(dls(cols, e, damping), max_step)
        x = np.clip(x + step, lower, upper)
    return x


def base_joint_step(task, q: np.ndarray, target: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The ``resolving-ik`` base's active-joint changes (..., n_active) rad (``ResolvedIK.joint_step``)."""
    iters, damping, max_step = RESOLVING_IK
    joints = [j for j in task.arm.active_indices if j not in task.locked]
    solution = resolved_ik(task.arm, q, target, joints, free, iters, damping, max_step)
    idx = list(task.arm.active_indices)
    md = np.float32(task.max_delta)
    return np.clip(solution[..., idx] - f32(q)[..., idx], -md, md)


def base_displacement(task, tool: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The residual base's tool displacement (..., 3) m (``RESIDUAL_BASES[task.residual_base]``)."""
    if task.residual_base == "cylindrical":
        return cylindrical_step(tool, target, task.max_cartesian)
    if task.residual_base not in ("straight", "straight-clear"):
        raise ValueError(f"residual base {task.residual_base!r} has no NumPy twin; choose from {BASES}")
    e = target - tool
    return e * np.minimum(1.0, np.float32(task.max_cartesian) / np.maximum(norm(e), np.float32(1e-12)))[..., None]


def null_motion(task, q: np.ndarray, free: np.ndarray, spheres: np.ndarray, scene: dict):
    """The ``straight-clear`` base's link motion (..., n_active) rad (``StraightClear.null_motion``),
    ``None`` with nothing to hit. Not in the simulator's order: its sum over the balls is XLA's
    reduction there, a running sum here (the step agrees to 1e-5 rad, tests/test_export_scene.py)."""
    gaps = link_point_gaps(task, capsules_of(task, q, duals=True), spheres, scene)
    if not gaps:
        return None
    reach, gain, v_floor = STRAIGHT_CLEAR
    idx = list(task.arm.active_indices)
    like = f32(q)[..., 0]
    span = np.float32(reach) - np.float32(task.safety_margin)
    v, w_max = np.zeros(like.shape + (len(idx),), np.float32), None
    for d in gaps:
        w = np.clip((np.float32(reach) - np.asarray(value(d), np.float32)) / span, 0.0, 1.0).astype(np.float32)
        v = v + np.where((w > 0)[..., None], w[..., None] * tangents(d, like, len(idx)), np.float32(0.0))
        w_max = w if w_max is None else np.maximum(w_max, w)
    v = v * free[..., idx]
    md = np.float32(task.max_delta)
    scale = np.float32(gain) * md * w_max / np.maximum(np.max(np.abs(v), axis=-1), np.float32(v_floor))
    return v * scale[..., None]


def approach_cosine(arm, q, direction) -> np.ndarray:
    """z . a (...): the tool frame's z axis at joint-last ``q`` (..., J) against the unit ``direction``."""
    _, r = chain_frames(arm, np.moveaxis(f32(q), -1, 0), arm.tool_frame, np_sincos)  # indexable by joint
    return np.asarray(sum(r[k][2] * a for k, a in enumerate(direction)), np.float32)


def approach_motion(task, q: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The ``straight-clear`` base's turn of the tool's approach axis toward ``task.approach``
    (..., n_active) rad (``actions.approach_motion``: the gradient of z . a by the simulator's JVP rules)."""
    gain, g_floor = APPROACH
    qf, idx = f32(q), list(task.arm.active_indices)
    _, r = chain_frames(task.arm, seeded(qf, idx), task.arm.tool_frame, sincos)
    c = sum(r[k][2] * a for k, a in enumerate(task.approach))
    g = tangents(c, qf[..., 0], len(idx)) * free[..., idx]
    md = np.float32(task.max_delta)
    scale = (np.float32(gain) * md * np.clip(np.float32(1.0) - np.asarray(value(c), np.float32), 0.0, 1.0)
             / np.maximum(np.max(np.abs(g), axis=-1), np.float32(g_floor)))
    return g * scale[..., None]


def deltas(task, q: np.ndarray, tool: np.ndarray, target: np.ndarray, free: np.ndarray, action: np.ndarray,
           spheres: np.ndarray | None = None, scene: dict | None = None):
    """The active-joint changes (..., n_active) rad a ``delta`` or ``cartesian`` action asks for at
    pose ``q`` (..., J) with the tool at ``tool`` (before the clip to +-max_delta and the filter);
    ``spheres`` and ``scene``: what the ``straight-clear`` base keeps the links clear of."""
    if task.mode == "delta":
        return action[..., :-1]
    dx, dq_base, away = action[..., :-1], None, None
    if task.residual:
        e = target - tool
        fade = np.minimum(1.0, norm(e) / np.float32(task.max_cartesian))[..., None] if task.residual_fade else 1.0
        dx = dx * fade
        if task.residual_base == "resolving-ik":
            dq_base = base_joint_step(task, q, target, free)
        else:
            dx = dx + base_displacement(task, tool, target)
        if task.residual_base == "straight-clear":
            away = null_motion(task, q, free, spheres, scene)
            if getattr(task, "approach", None) is not None:  # a kit exported before approach has none
                turn = approach_motion(task, q, free)
                away = turn if away is None else away + turn
    idx = task.arm.active_indices
    cols = [c * free[..., j, None] for c, j in zip(tool_columns(task.arm, q, idx), idx)]  # locked: a zero column
    dq = dls(cols, dx)
    if away is not None:  # the links' motion with the tool's part taken out (its null-space part)
        dq = dq + away - dls(cols, sum(c * away[..., k, None] for k, c in enumerate(cols)))
    return scaled_to_limit(dq if dq_base is None else dq + dq_base, task.max_delta)
