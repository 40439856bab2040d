"""Serial-chain arm description: standard Denavit-Hartenberg rows, limits and a tool point.

A frame i is reached from frame i-1 by ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i`` (standard DH, Spong & Vidyasagar). Frame 0 sits at an optional
fixed base pose in the world (identity for the presets; URDF imports need it when the first joint
axis is not the world z axis through the origin). Units are metres and radians.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from pathlib import Path

import numpy as np
import yaml

from neuroarm.arms.schema import parse_arm_file
from neuroarm.errors import UserError
from neuroarm.readers import load_yaml, read_text


@dataclasses.dataclass(frozen=True)
class Gripper:
    """Two-finger gripper mounted at the tool (not part of the serial chain).

    Attributes:
        finger_length: length of each finger, metres.
        lower, upper: finger joint limits, radians (0 = open, perpendicular to the last link).
    """

    finger_length: float = 0.06
    lower: float = 0.0
    upper: float = math.pi / 2


@dataclasses.dataclass(frozen=True)
class Arm:
    """A revolute serial chain.

    Attributes:
        name: registry name.
        d, a, alpha, theta_offset: DH rows, tuples of length J (metres, radians).
        lower, upper: joint limits, radians, length J.
        active: which joints a controller may move; inactive joints stay at ``fixed``.
        fixed: value of each joint when inactive, radians (and the start pose when ``start`` is None).
        tool_frame: index of the frame (0..J) the tool point is attached to.
        tool_offset: tool point in that frame, metres.
        base_xyz, base_rpy: pose of DH frame 0 in the world, URDF-style: translation (metres), then
            fixed-axis roll, pitch, yaw (radians), rotation ``Rz(yaw) Ry(pitch) Rx(roll)``.
        gripper: optional gripper at the tool.
        source: where the table comes from.
        start: the start pose, radians, length J (None: ``fixed``); see :attr:`start_pose`.
        link_radii: capsule radius of each link, metres (None: the task's single ``link_radius``).
            Link k is the segment from chain point k to k+1 of
            :func:`neuroarm.arms.kinematics.chain_points_jf` (frame origins 0..``tool_frame``, then
            the tool point), so there are :attr:`n_links` = ``tool_frame + 1`` links.
        link_extensions: per link, how far (metres) its capsule reaches beyond the segment's start
            and end point along the segment; negative shortens it, down to a ball, never past
            the other end (None: 0 at both ends; ignored for a zero-length link).
        self_exclude: capsule pairs (i, j), i < j (the links, then the extra capsules), never checked
            for self-collision (pairs that always touch); adjacent links (j = i + 1) are always
            excluded and need not be listed.
        link_offsets: per link, a shift of its capsule (metres) in the coordinates of the DH frame
            the link is rigid in (:meth:`link_frame`), so a capsule can lie on a body whose axis is
            beside the DH line (None: no shift).
        extra_capsules: capsules beyond the one per link, each ``(frame, p0, p1, radius)``: the
            segment from ``p0`` to ``p1`` (metres, in the coordinates of DH frame ``frame``, 1..
            ``tool_frame``, the frame it is rigid in) and its radius, for a body that one capsule
            along its DH link overstates (a hand across the flange axis). Capsule index
            :attr:`n_links` + e in ``self_exclude`` and everywhere capsules are listed.
    """

    name: str
    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    theta_offset: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    active: tuple[bool, ...]
    fixed: tuple[float, ...]
    tool_frame: int
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gripper: Gripper | None = None
    source: str = ""
    start: tuple[float, ...] | None = None
    link_radii: tuple[float, ...] | None = None
    link_extensions: tuple[tuple[float, float], ...] | None = None
    self_exclude: tuple[tuple[int, int], ...] = ()
    link_offsets: tuple[tuple[float, float, float], ...] | None = None
    extra_capsules: tuple[tuple[int, tuple[float, float, float], tuple[float, float, float], float], ...] = ()

    def __post_init__(self) -> None:
        n = len(self.d)
        for field in ("a", "alpha", "theta_offset", "lower", "upper", "active", "fixed"):
            if len(getattr(self, field)) != n:
                raise UserError(f"arm {self.name!r}: field {field!r} has {len(getattr(self, field))} entries, expected {n}")
        for field in ("tool_offset", "base_xyz", "base_rpy"):
            if len(getattr(self, field)) != 3:
                raise UserError(f"arm {self.name!r}: field {field!r} must have 3 numbers")
        values = (self.d + self.a + self.alpha + self.theta_offset + self.lower + self.upper + self.fixed
                  + self.tool_offset + self.base_xyz + self.base_rpy)
        if not all(math.isfinite(v) for v in values):
            raise UserError(f"arm {self.name!r}: non-finite number in the DH table")
        for i, (lo, hi, fx) in enumerate(zip(self.lower, self.upper, self.fixed)):
            if not lo <= hi:
                raise UserError(f"arm {self.name!r}: joint {i + 1} lower limit {lo} > upper limit {hi}")
            if not lo <= fx <= hi:
                raise UserError(f"arm {self.name!r}: joint {i + 1} fixed value {fx} outside [{lo}, {hi}]")
        if self.start is not None:
            if len(self.start) != n:
                raise UserError(f"arm {self.name!r}: 'start' has {len(self.start)} angles, expected {n}")
            for i, (lo, hi, q0) in enumerate(zip(self.lower, self.upper, self.start)):
                if not (math.isfinite(q0) and lo <= q0 <= hi):
                    raise UserError(f"arm {self.name!r}: joint {i + 1} start {q0} outside [{lo}, {hi}]")
        if not 0 <= self.tool_frame <= n:
            raise UserError(f"arm {self.name!r}: tool_frame {self.tool_frame} outside 0..{n}")
        self._check_links()

    def _check_links(self) -> None:
        """The per-link collision fields: one entry per link, finite, non-negative; pairs in range."""
        n_links = self.tool_frame + 1
        if self.link_radii is not None:
            if len(self.link_radii) != n_links:
                raise UserError(f"arm {self.name!r}: 'link_radii' has {len(self.link_radii)} entries, expected "
                                f"{n_links} (one per link: tool_frame + 1)")
            for k, r in enumerate(self.link_radii):
                if not (math.isfinite(r) and r >= 0.0):
                    raise UserError(f"arm {self.name!r}: link {k} radius {r} must be a finite number >= 0 (metres)")
        if self.link_extensions is not None:
            if len(self.link_extensions) != n_links:
                raise UserError(f"arm {self.name!r}: 'link_extensions' has {len(self.link_extensions)} entries, "
                                f"expected {n_links} (one [start, end] pair per link: tool_frame + 1)")
            for k, ext in enumerate(self.link_extensions):
                if len(ext) != 2 or not all(math.isfinite(e) for e in ext):
                    raise UserError(f"arm {self.name!r}: link {k} extension {list(ext)} must be 2 finite numbers "
                                    f"(metres beyond the start and the end point)")
                if self.link_length(k) > 0 and sum(ext) < -self.link_length(k) - 1e-9:
                    raise UserError(f"arm {self.name!r}: link {k} extension {list(ext)} shortens the link "
                                    f"({self.link_length(k):.6g} m) past its other end")
        if self.link_offsets is not None:
            if len(self.link_offsets) != n_links:
                raise UserError(f"arm {self.name!r}: 'link_offsets' has {len(self.link_offsets)} entries, expected "
                                f"{n_links} (one [x, y, z] per link: tool_frame + 1)")
            for k, off in enumerate(self.link_offsets):
                if len(off) != 3 or not all(math.isfinite(v) for v in off):
                    raise UserError(f"arm {self.name!r}: link {k} offset {list(off)} must be 3 finite numbers (metres)")
        extras = []
        for e, cap in enumerate(self.extra_capsules):
            try:
                f, p0, p1, r = cap
                p0, p1, r = tuple(float(v) for v in p0), tuple(float(v) for v in p1), float(r)
            except (TypeError, ValueError):
                raise UserError(f"arm {self.name!r}: extra capsule {e} must be (frame, [x, y, z], [x, y, z], radius), "
                                f"got {cap!r}") from None
            if isinstance(f, bool) or not isinstance(f, numbers.Integral) or not 1 <= f <= self.tool_frame:
                frames = f"a DH frame 1..{self.tool_frame}" if self.tool_frame else "a DH frame 1..tool_frame (this arm has none)"
                raise UserError(f"arm {self.name!r}: extra capsule {e} frame {f!r} must be {frames}")
            if len(p0) != 3 or len(p1) != 3 or not all(math.isfinite(v) for v in (*p0, *p1)):
                raise UserError(f"arm {self.name!r}: extra capsule {e} end points must be 3 finite numbers each (metres)")
            if not (math.isfinite(r) and r >= 0.0):
                raise UserError(f"arm {self.name!r}: extra capsule {e} radius {r} must be a finite number >= 0 (metres)")
            extras.append((int(f), p0, p1, r))
        object.__setattr__(self, "extra_capsules", tuple(extras))  # hashable plain numbers: the arm is a jit static
        n_caps = n_links + len(self.extra_capsules)
        seen = set()
        for pair in self.self_exclude:
            if len(pair) != 2 or not all(isinstance(i, int) and not isinstance(i, bool) for i in pair):
                raise UserError(f"arm {self.name!r}: self_exclude entry {list(pair)} must be 2 capsule indices")
            i, j = pair
            if not 0 <= i < j < n_caps:
                raise UserError(f"arm {self.name!r}: self_exclude pair {list(pair)} needs 0 <= i < j <= {n_caps - 1}")
            if (i, j) in seen:
                raise UserError(f"arm {self.name!r}: self_exclude pair {list(pair)} is listed twice")
            seen.add((i, j))

    @property
    def n_joints(self) -> int:
        """Number of chain joints J (the width of ``q``)."""
        return len(self.d)

    @property
    def n_links(self) -> int:
        """Number of link segments L (chain points - 1 = ``tool_frame + 1``)."""
        return self.tool_frame + 1

    @property
    def n_capsules(self) -> int:
        """Number of collision capsules: one per link, then the ``extra_capsules``."""
        return self.tool_frame + 1 + len(self.extra_capsules)

    def capsule_frame(self, c: int) -> int:
        """The DH frame capsule ``c`` is rigid in: :meth:`link_frame` for a link's, the given frame
        for an extra one."""
        return self.link_frame(c) if c < self.n_links else self.extra_capsules[c - self.n_links][0]

    def link_length(self, k: int) -> float:
        """Length (m) of link ``k``'s segment, the same in every pose: the DH row's hypot(a, d), or
        the tool offset's length for the last link."""
        if k == self.tool_frame:
            return math.hypot(*self.tool_offset)
        return math.hypot(self.a[k], self.d[k])

    def link_frame(self, k: int) -> int:
        """The DH frame link ``k`` is rigid in: frame k+1 (joint k+1 turns it; frame k's origin is on
        that joint's axis), and frame ``tool_frame`` for the last link (frame to tool point)."""
        return min(k + 1, self.tool_frame)

    @property
    def start_pose(self) -> tuple[float, ...]:
        """Where episodes start unless a protocol says otherwise, radians (J,): ``start``, else ``fixed``."""
        return self.fixed if self.start is None else self.start

    @property
    def active_indices(self) -> tuple[int, ...]:
        return tuple(i for i, on in enumerate(self.active) if on)

    @property
    def n_active(self) -> int:
        return len(self.active_indices)

    def reach(self) -> float:
        """Upper bound on the distance of the tool from the world origin, metres (base offset plus
        the link lengths up to the tool)."""
        links = sum(math.hypot(d, a) for d, a in zip(self.d[: self.tool_frame], self.a[: self.tool_frame]))
        return links + float(np.linalg.norm(self.tool_offset)) + float(np.linalg.norm(self.base_xyz))

    def with_active(self, active: tuple[bool, ...]) -> "Arm":
        return dataclasses.replace(self, active=tuple(active))


def arm_from_dict(data: dict, source: str = "") -> Arm:
    """Build an arm from a mapping in the arm file format of ``docs/arms.md`` (the layout of
    ``src/neuroarm/arms/data/ur5.yaml``; keys and checks in :mod:`neuroarm.arms.schema`), as
    :func:`write_arm_file` writes it.

    Lengths are metres; angles are in the file's ``angles:`` unit, which a file writing any angle
    must give. Refused with a :class:`UserError` naming the key: unknown keys (with the nearest
    known one), non-numbers, a ``start`` of the wrong length, limits out of order, and an arm whose
    tool point cannot move (zero reach).
    """
    where = source or "arm"
    spec = parse_arm_file(data, where)
    unit = math.radians if spec.angles == "degrees" else float
    rows = spec.joints
    cols = {
        "d": tuple(r.d for r in rows), "a": tuple(r.a for r in rows),
        "alpha": tuple(unit(r.alpha) for r in rows), "theta_offset": tuple(unit(r.theta_offset) for r in rows),
        "lower": tuple(-math.pi if r.lower is None else unit(r.lower) for r in rows),
        "upper": tuple(math.pi if r.upper is None else unit(r.upper) for r in rows),
        "active": tuple(r.active for r in rows), "fixed": tuple(unit(r.fixed) for r in rows),
    }
    arm = Arm(
        name=spec.name if spec.name is not None else (Path(source).stem if source else "custom"),
        **cols,  # type: ignore[arg-type]
        tool_frame=len(rows) if spec.tool.frame is None else spec.tool.frame,
        tool_offset=spec.tool.offset,
        base_xyz=spec.base.xyz,
        base_rpy=tuple(unit(v) for v in spec.base.rpy),  # type: ignore[arg-type]
        start=None if spec.start is None else tuple(unit(v) for v in spec.start),
        source=spec.source or source,
        link_radii=None if spec.collision.link_radii is None else tuple(spec.collision.link_radii),
        link_extensions=None if spec.collision.link_extensions is None else tuple(spec.collision.link_extensions),
        self_exclude=tuple(spec.collision.self_exclude),
        link_offsets=None if spec.collision.link_offsets is None else tuple(spec.collision.link_offsets),
        extra_capsules=tuple((c.frame, c.p0, c.p1, c.radius) for c in spec.collision.extra_capsules),
    )
    if tool_spread(arm) < 1e-6:
        raise UserError(f"{where}: degenerate arm: the tool point does not move (zero reach: every link length d, a "
                        f"up to tool frame {arm.tool_frame} and the tool offset are 0, or every joint is inactive)")
    return arm


def tool_spread(arm: Arm, n_poses: int = 64) -> float:
    """Largest distance (m) of the tool point from its place at the start pose over ``n_poses``
    poses drawn uniformly within the limits of the active joints (plain NumPy DH products): 0 for
    an arm that cannot move its tool point."""
    rng = np.random.default_rng(0)
    q = np.tile(np.asarray(arm.start_pose, np.float64), (n_poses, 1))
    for j in arm.active_indices:
        q[:, j] = rng.uniform(arm.lower[j], arm.upper[j], n_poses)
    home = _tool_point(arm, np.asarray(arm.start_pose, np.float64))
    return max(float(np.linalg.norm(_tool_point(arm, qi) - home)) for qi in q)


def _tool_point(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The tool point (3,) of pose ``q`` (J,) in DH frame 0 (the base pose only moves it rigidly)."""
    t = np.eye(4)
    for i in range(arm.tool_frame):
        th, ca, sa = q[i] + arm.theta_offset[i], math.cos(arm.alpha[i]), math.sin(arm.alpha[i])
        ct, st = math.cos(th), math.sin(th)
        t = t @ np.array([[ct, -st * ca, st * sa, arm.a[i] * ct], [st, ct * ca, -ct * sa, arm.a[i] * st],
                          [0.0, sa, ca, arm.d[i]], [0.0, 0.0, 0.0, 1.0]])
    return (t @ np.array([*arm.tool_offset, 1.0]))[:3]


def arm_to_dict(arm: Arm, joint_names: tuple[str, ...] = (), exclude_reasons: dict | None = None) -> dict:
    """The layout :func:`arm_from_dict` reads (radians, metres): ``arm_from_dict(arm_to_dict(arm))``
    equals ``arm`` (the gripper is not part of the file format). ``joint_names`` label the rows;
    ``exclude_reasons`` maps a ``self_exclude`` pair to the text written beside it."""
    rows = []
    for i in range(arm.n_joints):
        row = {"d": arm.d[i], "a": arm.a[i], "alpha": arm.alpha[i], "theta_offset": arm.theta_offset[i],
               "lower": arm.lower[i], "upper": arm.upper[i], "fixed": arm.fixed[i], "active": arm.active[i]}
        rows.append({"name": joint_names[i], **row} if joint_names else row)
    data: dict = {"name": arm.name, "angles": "radians", "joints": rows,
                  "tool": {"frame": arm.tool_frame, "offset": list(arm.tool_offset)}}
    if arm.start is not None:
        data["start"] = list(arm.start)
    if any(arm.base_xyz) or any(arm.base_rpy):
        data["base"] = {"xyz": list(arm.base_xyz), "rpy": list(arm.base_rpy)}
    if arm.source:
        data["source"] = arm.source
    collision: dict = {}
    if arm.link_radii is not None:
        collision["link_radii"] = list(arm.link_radii)
    if arm.link_extensions is not None:
        collision["link_extensions"] = [list(e) for e in arm.link_extensions]
    if arm.link_offsets is not None:
        collision["link_offsets"] = [list(o) for o in arm.link_offsets]
    if arm.extra_capsules:
        collision["extra_capsules"] = [{"frame": f, "p0": list(p0), "p1": list(p1), "radius": r}
                                       for f, p0, p1, r in arm.extra_capsules]
    if arm.self_exclude:
        reasons = exclude_reasons or {}
        collision["self_exclude"] = [{"links": list(p), "reason": reasons[p]} if p in reasons else list(p)
                                     for p in arm.self_exclude]
    if collision:
        data["collision"] = collision
    return data


def write_arm_file(arm: Arm, path: str | Path, joint_names: tuple[str, ...] = (), comment: str = "",
                   exclude_reasons: dict | None = None) -> None:
    """Write ``arm`` as a YAML DH file that :func:`load_arm_file` (and ``--arm FILE``) reads back
    (``exclude_reasons``: :func:`arm_to_dict`)."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise UserError(f"{path}: arm files are written as YAML; use a .yaml or .yml name")
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    body = yaml.safe_dump(arm_to_dict(arm, joint_names, exclude_reasons), sort_keys=False, default_flow_style=None, width=200)
    try:
        path.write_text(header + body)
    except OSError as exc:
        raise UserError(f"{path}: cannot write: {exc.strerror}") from None


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF ``rpy`` (fixed-axis roll, pitch, yaw, radians) as the rotation ``Rz(yaw) Ry(pitch) Rx(roll)``, (3, 3)."""
    (sr, sp, sy), (cr, cp, cy) = np.sin(rpy), np.cos(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def load_arm_file(path: str | Path) -> Arm:
    """Read an arm from a YAML or TOML file."""
    path = Path(path)
    text = read_text(path, "arm")  # UTF-8, a byte-order mark accepted
    if path.suffix.lower() != ".toml":
        return arm_from_dict(load_yaml(text, path), source=str(path))  # duplicate keys refused
    try:
        data = tomllib.loads(text)
    except Exception as exc:  # parser errors carry line numbers; keep the first line only
        raise UserError(f"{path}: cannot parse: {str(exc).splitlines()[0]}") from None
    return arm_from_dict(data, source=str(path))
