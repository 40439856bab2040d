"""MJCF (MuJoCo XML) built from a DH table: one hinge body per joint, one fixed body per DH frame.

Body ``joint{i}`` sits at frame i-1 rotated by ``Rz(theta_offset_i)`` and carries the hinge about
its z axis; body ``frame{i}`` inside it is offset by ``(a_i, 0, d_i)`` and rotated by
``Rx(alpha_i)``, so its origin is DH frame i. A body ``base`` at the arm's base pose (if it has
one) holds the chain. Used for the dynamics replay and, in tests, as an
independent reference for our forward kinematics.
"""

from __future__ import annotations

import math

from neuroarm.arms.spec import Arm, rpy_matrix


def _quat_z(phi: float) -> str:
    return f"{math.cos(phi / 2):.17g} 0 0 {math.sin(phi / 2):.17g}"


def _quat_x(alpha: float) -> str:
    return f"{math.cos(alpha / 2):.17g} {math.sin(alpha / 2):.17g} 0 0"


def arm_to_mjcf(arm: Arm) -> str:
    """MJCF text for ``arm``; joint ``q{i}`` (1-based) has the arm's limits, body ``frame{i}`` is DH frame i."""
    opened, closed = [], []
    for i in range(arm.n_joints):
        k = i + 1
        opened.append(
            f'<body name="joint{k}" quat="{_quat_z(arm.theta_offset[i])}">'
            f'<inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>'
            f'<joint name="q{k}" type="hinge" axis="0 0 1" limited="true" range="{arm.lower[i]:.17g} {arm.upper[i]:.17g}"/>'
            f'<body name="frame{k}" pos="{arm.a[i]:.17g} 0 {arm.d[i]:.17g}" quat="{_quat_x(arm.alpha[i])}">'
        )
        closed.append("</body></body>")
    body = "".join(opened) + "".join(reversed(closed))
    if any(arm.base_xyz) or any(arm.base_rpy):  # DH frame 0 at the arm's base pose
        r = rpy_matrix(arm.base_rpy)
        axes = " ".join(f"{v:.17g}" for v in (*r[:, 0], *r[:, 1]))
        pos = " ".join(f"{v:.17g}" for v in arm.base_xyz)
        body = f'<body name="base" pos="{pos}" xyaxes="{axes}">{body}</body>'
    return (f'<mujoco model="{arm.name}"><compiler angle="radian"/><option gravity="0 0 -9.81"/>'
            f"<worldbody>{body}</worldbody></mujoco>")
