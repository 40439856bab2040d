"""Serial-chain arm description: standard Denavit-Hartenberg rows, limits and a tool point.

A frame i is reached from frame i-1 by ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i`` (standard DH, Spong & Vidyasagar). Frame 0 sits at an optional
fixed base pose in the world (identity for the presets; URDF imports need it when the first joint
axis is not the world z axis through the origin). Units are metres and radians.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import yaml

from neuroarm.errors import UserError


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
        fixed: value of each joint when inactive (and the default start pose), radians.
        tool_frame: index of the frame (0..J) the tool point is attached to.
        tool_offset: tool point in that frame, metres.
        base_xyz, base_rpy: pose of DH frame 0 in the world, URDF-style: translation (metres), then
            fixed-axis roll, pitch, yaw (radians), rotation ``Rz(yaw) Ry(pitch) Rx(roll)``.
        gripper: optional gripper at the tool.
        source: where the table comes from.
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
        if not 0 <= self.tool_frame <= n:
            raise UserError(f"arm {self.name!r}: tool_frame {self.tool_frame} outside 0..{n}")

    @property
    def n_joints(self) -> int:
        """Number of chain joints J (the width of ``q``)."""
        return len(self.d)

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


def _deg_or_rad(row: dict, key: str, default: float, degrees: bool) -> float:
    value = row.get(key, default)
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise UserError(f"field {key!r}: expected a number, got {value!r}") from None
    return math.radians(value) if degrees else value


def arm_from_dict(data: dict, source: str = "") -> Arm:
    """Build an arm from a mapping: the YAML/TOML layout of ``src/neuroarm/arms/data/ur5.yaml``
    (``name``, ``angles``, ``source``; ``joints``: a list of rows with ``d``, ``a``, ``alpha``,
    ``theta_offset``, ``lower``, ``upper``, ``fixed``, ``active``; ``tool: {frame, offset}``;
    optional ``base: {xyz, rpy}``, docs/protocols.md), as :func:`write_arm_file` writes it.

    Angles are radians unless ``angles: degrees`` is given; lengths are metres.
    """
    where = source or "arm"
    if not isinstance(data, dict) or "joints" not in data:
        raise UserError(f"{where}: expected a mapping with a 'joints' list")
    degrees = str(data.get("angles", "radians")).lower().startswith("deg")
    rows = data["joints"]
    if not isinstance(rows, list) or not rows:
        raise UserError(f"{where}: 'joints' must be a non-empty list")
    cols: dict[str, list] = {k: [] for k in ("d", "a", "alpha", "theta_offset", "lower", "upper", "active", "fixed")}
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise UserError(f"{where}: joint {i + 1} must be a mapping")
        try:
            cols["d"].append(float(row.get("d", 0.0)))
            cols["a"].append(float(row.get("a", 0.0)))
        except (TypeError, ValueError):
            raise UserError(f"{where}: joint {i + 1}: 'd' and 'a' must be numbers") from None
        cols["alpha"].append(_deg_or_rad(row, "alpha", 0.0, degrees))
        cols["theta_offset"].append(_deg_or_rad(row, "theta_offset", 0.0, degrees))
        cols["lower"].append(_deg_or_rad(row, "lower", -math.pi, degrees))
        cols["upper"].append(_deg_or_rad(row, "upper", math.pi, degrees))
        cols["active"].append(bool(row.get("active", True)))
        cols["fixed"].append(_deg_or_rad(row, "fixed", 0.0, degrees))
    tool = _section(data, "tool", where)
    base = _section(data, "base", where)
    rpy = _triple(base, "rpy", f"{where}: base")
    return Arm(
        name=str(data.get("name", Path(source).stem if source else "custom")),
        **{k: tuple(v) for k, v in cols.items()},
        tool_frame=int(tool.get("frame", len(rows))),
        tool_offset=_triple(tool, "offset", f"{where}: tool"),
        base_xyz=_triple(base, "xyz", f"{where}: base"),
        base_rpy=tuple(math.radians(v) for v in rpy) if degrees else rpy,  # type: ignore[arg-type]
        source=str(data.get("source", source)),
    )


def _section(data: dict, key: str, where: str) -> dict:
    value = data.get(key, {}) or {}
    if not isinstance(value, dict):
        raise UserError(f"{where}: {key!r} must be a mapping")
    return value


def _triple(section: dict, key: str, where: str) -> tuple[float, float, float]:
    value = section.get(key, (0.0, 0.0, 0.0))
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        out = ()
    if len(out) != 3:
        raise UserError(f"{where}.{key} must have 3 numbers, got {value!r}")
    return out  # type: ignore[return-value]


def arm_to_dict(arm: Arm, joint_names: tuple[str, ...] = ()) -> dict:
    """The layout :func:`arm_from_dict` reads (radians, metres): ``arm_from_dict(arm_to_dict(arm))``
    equals ``arm`` (the gripper is not part of the file format). ``joint_names`` label the rows."""
    rows = []
    for i in range(arm.n_joints):
        row = {"d": arm.d[i], "a": arm.a[i], "alpha": arm.alpha[i], "theta_offset": arm.theta_offset[i],
               "lower": arm.lower[i], "upper": arm.upper[i], "fixed": arm.fixed[i], "active": arm.active[i]}
        rows.append({"name": joint_names[i], **row} if joint_names else row)
    data: dict = {"name": arm.name, "angles": "radians", "joints": rows,
                  "tool": {"frame": arm.tool_frame, "offset": list(arm.tool_offset)}}
    if any(arm.base_xyz) or any(arm.base_rpy):
        data["base"] = {"xyz": list(arm.base_xyz), "rpy": list(arm.base_rpy)}
    if arm.source:
        data["source"] = arm.source
    return data


def write_arm_file(arm: Arm, path: str | Path, joint_names: tuple[str, ...] = (), comment: str = "") -> None:
    """Write ``arm`` as a YAML DH file that :func:`load_arm_file` (and ``--arm FILE``) reads back."""
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise UserError(f"{path}: arm files are written as YAML; use a .yaml or .yml name")
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    body = yaml.safe_dump(arm_to_dict(arm, joint_names), sort_keys=False, default_flow_style=None, width=200)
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
    if not path.is_file():
        raise UserError(f"{path}: no such arm file")
    text = path.read_text()
    try:
        if path.suffix.lower() == ".toml":
            data = tomllib.loads(text)
        else:
            data = yaml.safe_load(text)
    except Exception as exc:  # parser errors carry line numbers; keep the first line only
        raise UserError(f"{path}: cannot parse: {str(exc).splitlines()[0]}") from None
    return arm_from_dict(data, source=str(path))
