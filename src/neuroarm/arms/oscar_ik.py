"""Analytical inverse kinematics of the report arm (OSCAR-6, joints 1-3, tool at the wrist centre).

Report eq. 2.10-2.12 are garbled in the extracted text, so they are derived again here from the
DH rows of Table 2.1 (d1 = 0.46 m, a2 = 0.51 m, d4 = 0.50 m, alpha = -90, 0, -90 deg) in our
standard-DH convention. Multiplying the first three transforms out (docs/protocols.md):

    rho = l2 cos q2 - l3 sin(q2 + q3)        (horizontal distance of the wrist from the axis)
    h   = l1 - l2 sin q2 - l3 cos(q2 + q3)   (height of the wrist)
    x, y = rho cos q1, rho sin q1

Writing u = rho, v = l1 - h, the arm is a planar two-link chain with link angles q2 and
q2 + q3 + 90 deg, so with b = q3 + 90 deg (elbow angle)

    cos b = (u^2 + v^2 - l2^2 - l3^2) / (2 l2 l3)          (law of cosines)
    q2    = atan2(v, u) - atan2(l3 sin b, l2 + l3 cos b)
    q1    = atan2(y, x)  (or atan2(y, x) + pi with rho < 0: the arm reaching over its base)

Each target has up to four solutions (two for q1, elbow up/down); :func:`oscar_ik` returns all
four, and :func:`nearest_solution` picks the one closest to a given configuration. Out of reach,
cos b is clipped to [-1, 1]: the arm stretches (or folds) toward the target.
"""

from __future__ import annotations

import jax.numpy as jnp

import math

from neuroarm.arms.spec import Arm

# OSCAR-6's DH structure (report Table 2.1) for joints 1-4: alpha (deg) and which of d, a are zero;
# the IK below holds for any lengths d1, a2, d4 on this structure.
OSCAR_ALPHA_DEG = (-90.0, 0.0, -90.0)
OSCAR_ZERO_D = (1, 2)  # d2 = d3 = 0
OSCAR_ZERO_A = (0, 2, 3)  # a1 = a3 = a4 = 0


def _wrap(a):
    return jnp.mod(a + jnp.pi, 2 * jnp.pi) - jnp.pi


def oscar_lengths(arm: Arm) -> tuple[float, float, float]:
    """(l1, l2, l3) = (d1, a2, d4) m of an arm with OSCAR-6's DH structure for joints 1-3 and the
    tool at the wrist centre; ValueError naming the first row that differs (the IK would be wrong).

    >>> from neuroarm.arms import get_arm
    >>> oscar_lengths(get_arm("oscar6-wrist"))
    (0.46, 0.51, 0.5)
    """
    if arm.active_indices != (0, 1, 2) or arm.tool_frame != 4 or arm.n_joints < 4:
        raise ValueError(f"arm {arm.name!r}: the analytical IK solves OSCAR-6 joints 1-3 with the tool at the wrist "
                         "centre (oscar6-wrist)")
    for i, alpha in enumerate(OSCAR_ALPHA_DEG):
        if abs(math.degrees(arm.alpha[i]) - alpha) > 1e-9 or arm.theta_offset[i] != 0.0:
            raise ValueError(f"arm {arm.name!r}: DH row {i + 1} differs from OSCAR-6's (alpha {alpha:g} deg, theta "
                             "offset 0): the analytical IK does not apply")
    bad = [f"d{i + 1}" for i in OSCAR_ZERO_D if arm.d[i]] + [f"a{i + 1}" for i in OSCAR_ZERO_A if arm.a[i]]
    if bad or any(arm.tool_offset) or any(arm.base_xyz) or any(arm.base_rpy):
        raise ValueError(f"arm {arm.name!r}: {(bad or ['tool offset or base pose'])[0]} differs from OSCAR-6's "
                         "(0): the analytical IK does not apply")
    return float(arm.d[0]), float(arm.a[1]), float(arm.d[3])


def oscar_ik(p: jnp.ndarray, l1: float, l2: float, l3: float) -> jnp.ndarray:
    """All four solutions (4, 3, ...) rad for wrist positions ``p`` (3, ...) m of an arm with
    lengths ``l1, l2, l3`` (:func:`oscar_lengths`); order:
    (q1 toward the target, elbow +), (toward, elbow -), (over the base, +), (over the base, -)."""
    x, y, z = p[0], p[1], p[2]
    r = jnp.sqrt(x * x + y * y)
    v = l1 - z
    out = []
    for sign_rho, q1 in ((1.0, jnp.arctan2(y, x)), (-1.0, jnp.arctan2(y, x) + jnp.pi)):
        u = sign_rho * r
        cos_b = jnp.clip((u * u + v * v - l2 * l2 - l3 * l3) / (2 * l2 * l3), -1.0, 1.0)
        for elbow in (1.0, -1.0):
            b = elbow * jnp.arccos(cos_b)
            q2 = jnp.arctan2(v, u) - jnp.arctan2(l3 * jnp.sin(b), l2 + l3 * jnp.cos(b))
            out.append(jnp.stack([_wrap(q1), _wrap(q2), _wrap(b - jnp.pi / 2)]))
    return jnp.stack(out)


def nearest_solution(arm: Arm, p: jnp.ndarray, q: jnp.ndarray) -> jnp.ndarray:
    """The IK solution (3, ...) within the joint limits nearest (L2 over wrapped angle differences)
    to the current joints ``q`` (3, ...); without one inside the limits, the nearest after clipping."""
    sols = oscar_ik(p, *oscar_lengths(arm))  # (4, 3, ...)
    lo = jnp.asarray(arm.lower[:3]).reshape((1, 3) + (1,) * (p.ndim - 1))
    hi = jnp.asarray(arm.upper[:3]).reshape((1, 3) + (1,) * (p.ndim - 1))
    inside = jnp.all((sols >= lo - 1e-6) & (sols <= hi + 1e-6), axis=1)
    sols = jnp.clip(sols, lo, hi)
    cost = jnp.sum(_wrap(sols - q[None]) ** 2, axis=1) + jnp.where(inside, 0.0, 1e3)
    k = jnp.argmin(cost, axis=0)
    return jnp.take_along_axis(sols, k[None, None], axis=0)[0]


def check_oscar_wrist(arm: Arm) -> None:
    """ValueError unless ``arm`` has OSCAR-6's structure, moves joints 1-3 and has its tool at the
    wrist centre (:func:`oscar_lengths`)."""
    oscar_lengths(arm)


def delta_to_nearest(arm: Arm, p: jnp.ndarray, q: jnp.ndarray) -> jnp.ndarray:
    """The joint change (3, ...) rad, wrapped to [-pi, pi), from ``q`` to :func:`nearest_solution`."""
    return _wrap(nearest_solution(arm, p, q) - q)
