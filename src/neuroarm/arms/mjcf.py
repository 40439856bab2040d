"""MJCF (MuJoCo XML) built from a DH table: one hinge body per joint, one fixed body per DH frame.

Body ``joint{i}`` sits at frame i-1 rotated by ``Rz(theta_offset_i)`` and carries the hinge about
its z axis; body ``frame{i}`` inside it is offset by ``(a_i, 0, d_i)`` and rotated by
``Rx(alpha_i)``, so its origin is DH frame i. A body ``base`` at the arm's base pose (if it has
one) holds the chain. Used for the dynamics replay (:class:`Dynamics`,
:mod:`neuroarm.beyond.dynamics`) and, in tests, as an independent reference for our forward
kinematics.

With :class:`Dynamics` the model is a position-controlled arm: link i is a solid capsule from
frame i-1 to frame i (a sphere of the same radius where the two coincide), every joint has a
position actuator (PD servo) tuned from the joint-space inertia, and gravity acts on the links,
countered by the servo's model-based gravity feed-forward ("PD plus gravity compensation",
Takegaki & Arimoto 1981, the textbook regulator of position-controlled arms).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from neuroarm.arms.spec import Arm, rpy_matrix

_INERTIAL = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>'  # kinematics-only model


@dataclasses.dataclass(frozen=True)
class Dynamics:
    """Physical settings of the dynamic MJCF (SI units).

    The servo gains come from a target closed-loop response rather than fixed numbers, so one
    setting fits every arm: with M_ii the largest joint-space inertia of joint i over the poses
    (links plus armature, :func:`joint_inertia`), ``kp_i = wn^2 M_ii`` (N m/rad) and the joint
    damping ``b_i = 2 zeta wn M_ii`` (N m s/rad), so each joint alone, at its heaviest, is
    ``M_ii q'' + b_i q' + kp_i (q - ctrl) = 0`` with natural frequency wn and damping ratio zeta.
    wn = 40 rad/s, zeta = 1 (critical, no overshoot): a step of the command is 1 - (1 + wn t)
    exp(-wn t) done, 50 % after 42 ms and 91 % after 0.1 s, one control step of the replay: the arm
    mostly gets there within the step, but not instantly (the next observation still lags).
    Where the inertia is r times smaller the loop is overdamped, its slow pole tending to
    wn / (2 zeta) = 20 rad/s (86 % after 0.1 s); tuning at the lightest pose instead would leave
    the heaviest underdamped and slow. Coupling between the joints comes on top.

    Attributes:
        link_radius: capsule radius of every link, m (the task's collision radius, 3 cm).
        density: of the solid capsules, kg/m^3 (2700: aluminium); an OSCAR-6 link of 0.5 m weighs
            about 4 kg.
        armature: rotor inertia reflected through the gearbox, added to every joint, kg m^2
            (0.05: a 5e-6 kg m^2 motor behind a 100:1 gear); it keeps light distal joints stable.
        natural_frequency: wn of the servo loop, rad/s.
        damping_ratio: zeta of the servo loop.
        gravity_compensation: share of the links' weight the servo cancels by feed-forward
            (MuJoCo ``gravcomp`` routed through the actuators); 1 = exact model, 0 = a bare PD
            servo that sags by about tau_gravity / kp.
        timestep: of the MuJoCo integrator (``implicitfast``: damping is integrated implicitly), s.
    """

    link_radius: float = 0.03
    density: float = 2700.0
    armature: float = 0.05
    natural_frequency: float = 40.0
    damping_ratio: float = 1.0
    gravity_compensation: float = 1.0
    timestep: float = 0.002

    def __post_init__(self) -> None:
        for name in ("link_radius", "density", "armature", "natural_frequency", "damping_ratio", "timestep"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Dynamics.{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 <= self.gravity_compensation <= 1.0:
            raise ValueError(f"Dynamics.gravity_compensation must be in [0, 1], got {self.gravity_compensation}")


def _quat_z(phi: float) -> str:
    return f"{math.cos(phi / 2):.17g} 0 0 {math.sin(phi / 2):.17g}"


def _quat_x(alpha: float) -> str:
    return f"{math.cos(alpha / 2):.17g} {math.sin(alpha / 2):.17g} 0 0"


def _numbers(values) -> str:
    return " ".join(f"{float(v):.17g}" for v in values)


def _chain(arm: Arm, inside: list[str], joint_extra: list[str], body_extra: str = "") -> str:
    """The nested bodies; ``inside[i]`` goes in body ``joint{i+1}`` before its hinge (inertial or
    geom), ``joint_extra[i]`` is appended to the hinge's attributes."""
    opened, closed = [], []
    for i in range(arm.n_joints):
        k = i + 1
        opened.append(
            f'<body name="joint{k}" quat="{_quat_z(arm.theta_offset[i])}"{body_extra}>'
            f'{inside[i]}'
            f'<joint name="q{k}" type="hinge" axis="0 0 1" limited="true" range="{arm.lower[i]:.17g} {arm.upper[i]:.17g}"'
            f'{joint_extra[i]}/>'
            f'<body name="frame{k}" pos="{arm.a[i]:.17g} 0 {arm.d[i]:.17g}" quat="{_quat_x(arm.alpha[i])}">'
        )
        closed.append("</body></body>")
    body = "".join(opened) + "".join(reversed(closed))
    if any(arm.base_xyz) or any(arm.base_rpy):  # DH frame 0 at the arm's base pose
        r = rpy_matrix(arm.base_rpy)
        axes = " ".join(f"{v:.17g}" for v in (*r[:, 0], *r[:, 1]))
        pos = " ".join(f"{v:.17g}" for v in arm.base_xyz)
        body = f'<body name="base" pos="{pos}" xyaxes="{axes}">{body}</body>'
    return body


def _link_geom(arm: Arm, i: int, dyn: Dynamics) -> str:
    """Link i+1: a capsule from frame i to frame i+1 (``(a, 0, d)`` in body ``joint{i+1}``), or a
    sphere (the joint housing) where the two frames coincide; no contacts (the task checks them)."""
    common = f'size="{dyn.link_radius:.17g}" density="{dyn.density:.17g}" contype="0" conaffinity="0"'
    if math.hypot(arm.a[i], arm.d[i]) < 1e-9:
        return f'<geom type="sphere" {common}/>'
    return f'<geom type="capsule" fromto="0 0 0 {arm.a[i]:.17g} 0 {arm.d[i]:.17g}" {common}/>'


def _dynamic_xml(arm: Arm, dyn: Dynamics, kp: np.ndarray, damping: np.ndarray) -> str:
    """The dynamic model with servo gains ``kp`` (J,) N m/rad and joint damping (J,) N m s/rad."""
    geoms = [_link_geom(arm, i, dyn) for i in range(arm.n_joints)]
    extra = [f' damping="{damping[i]:.17g}" armature="{dyn.armature:.17g}" actuatorgravcomp="true"'
             for i in range(arm.n_joints)]
    body = _chain(arm, geoms, extra, f' gravcomp="{dyn.gravity_compensation:.17g}"')
    servos = "".join(f'<position name="servo{k}" joint="q{k}" kp="{kp[k - 1]:.17g}" ctrllimited="true" '
                     f'ctrlrange="{arm.lower[k - 1]:.17g} {arm.upper[k - 1]:.17g}"/>' for k in range(1, arm.n_joints + 1))
    fixed = _numbers(arm.fixed)  # inactive joints are held here by their servos (ctrl = arm.fixed)
    return (f'<mujoco model="{arm.name}"><compiler angle="radian"/>'
            f'<option gravity="0 0 -9.81" timestep="{dyn.timestep:.17g}" integrator="implicitfast"/>'
            f"<worldbody>{body}</worldbody><actuator>{servos}</actuator>"
            f'<keyframe><key name="fixed" qpos="{fixed}" ctrl="{fixed}"/></keyframe></mujoco>')


def joint_inertia(arm: Arm, dyn: Dynamics, n_poses: int = 64, seed: int = 0) -> np.ndarray:
    """Largest diagonal entry of the joint-space inertia matrix per joint, (J,) kg m^2 (armature
    included), over ``arm.fixed`` and ``n_poses - 1`` poses drawn uniformly within the joint
    limits by ``numpy.random.default_rng(seed)``."""
    import mujoco

    ones = np.ones(arm.n_joints)
    model = mujoco.MjModel.from_xml_string(_dynamic_xml(arm, dyn, ones, 0 * ones))
    data = mujoco.MjData(model)
    poses = np.random.default_rng(seed).uniform(arm.lower, arm.upper, (n_poses - 1, arm.n_joints))
    full, most = np.zeros((model.nv, model.nv)), np.zeros(model.nv)
    for q in (np.asarray(arm.fixed), *poses):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        most = np.maximum(most, np.diag(full))
    return most


def servo_gains(arm: Arm, dyn: Dynamics) -> tuple[np.ndarray, np.ndarray]:
    """Servo stiffness kp (J,) N m/rad and joint damping (J,) N m s/rad: kp = wn^2 M_ii,
    b = 2 zeta wn M_ii with M_ii the largest inertia of :func:`joint_inertia` (:class:`Dynamics`)."""
    m = joint_inertia(arm, dyn)
    wn = dyn.natural_frequency
    return wn * wn * m, 2.0 * dyn.damping_ratio * wn * m


def arm_to_mjcf(arm: Arm, dynamics: Dynamics | None = None) -> str:
    """MJCF text for ``arm``; joint ``q{i}`` (1-based) has the arm's limits, body ``frame{i}`` is DH frame i.

    ``dynamics`` ``None``: a kinematics-only model (a small point inertia per body, no actuators).
    Otherwise the dynamic model of :class:`Dynamics`: capsule links, a position actuator
    ``servo{i}`` per joint with ``ctrlrange`` = the joint limits, and a keyframe ``fixed`` at
    ``arm.fixed``, where the servos of inactive joints hold them.
    """
    if dynamics is not None:
        return _dynamic_xml(arm, dynamics, *servo_gains(arm, dynamics))
    body = _chain(arm, [_INERTIAL] * arm.n_joints, [""] * arm.n_joints)
    return (f'<mujoco model="{arm.name}"><compiler angle="radian"/><option gravity="0 0 -9.81"/>'
            f"<worldbody>{body}</worldbody></mujoco>")
