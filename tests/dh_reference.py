"""An independent forward-kinematics reference for tests: plain NumPy 4x4 homogeneous matrices.

Standard DH (Spong & Vidyasagar): ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i``, starting from the arm's base pose ``Tx,y,z(base_xyz)
Rz(yaw) Ry(pitch) Rx(roll)``, and the tool point ``tool_offset`` in frame ``tool_frame``.
It shares nothing with ``neuroarm.arms.kinematics`` (no unrolled chain, no sincos, no
``rpy_matrix``): only the Arm's numbers. Float64, one configuration at a time.
"""

import numpy as np


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], float)


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]], float)


def _trans(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def dh_transforms(arm, q) -> list[np.ndarray]:
    """World poses T_0 .. T_J (each 4x4) of the DH frames for one configuration ``q`` (J,), radians."""
    roll, pitch, yaw = arm.base_rpy
    t = _trans(*arm.base_xyz) @ _rz(yaw) @ _ry(pitch) @ _rx(roll)
    out = [t]
    for i, qi in enumerate(np.asarray(q, float)):
        t = t @ _rz(qi + arm.theta_offset[i]) @ _trans(0, 0, arm.d[i]) @ _trans(arm.a[i], 0, 0) @ _rx(arm.alpha[i])
        out.append(t)
    return out


def dh_frame_origins(arm, q) -> np.ndarray:
    """Origins of frames 0..J, shape (J+1, 3), metres."""
    return np.array([t[:3, 3] for t in dh_transforms(arm, q)])


def dh_tool_point(arm, q) -> np.ndarray:
    """The tool point, shape (3,), metres: ``T_tool_frame @ (tool_offset, 1)``."""
    t = dh_transforms(arm, q)[arm.tool_frame]
    return (t @ np.append(np.asarray(arm.tool_offset, float), 1.0))[:3]
