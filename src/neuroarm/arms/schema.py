"""The arm file format (``--arm FILE``, ``neuroarm arms --import``), as pydantic models.

Every key, its unit and its default is documented in ``docs/arms.md``; this module is the one
place that says which keys exist. Unknown keys are refused with the nearest known key
(``difflib.get_close_matches``), and a file that writes an angle must say in which unit
(``angles: degrees`` or ``angles: radians``): a silent default read degree values as radians.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Literal, Optional

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool, ValidationError

from neuroarm.errors import UserError


def _number(value):
    """A finite int or float as written in the file (not a bool, not a string)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r}")
    return float(value)


def _triple(value):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"expected 3 numbers, got {value!r}")
    return tuple(value)


Number = Annotated[float, BeforeValidator(_number)]
Triple = Annotated[tuple[Number, Number, Number], BeforeValidator(_triple)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class JointRow(_Strict):
    """One standard DH row (``Rz(q + theta_offset) Tz(d) Tx(a) Rx(alpha)``) and its joint."""

    name: Optional[str] = None  # label only (URDF joint name)
    d: Number = 0.0  # metres
    a: Number = 0.0  # metres
    alpha: Number = 0.0  # angle unit of the file
    theta_offset: Number = 0.0  # angle unit of the file
    lower: Optional[Number] = None  # angle unit; default -180 deg
    upper: Optional[Number] = None  # angle unit; default +180 deg
    fixed: Number = 0.0  # angle unit: the value an inactive joint is held at
    active: StrictBool = True


class ToolSection(_Strict):
    frame: Optional[int] = Field(default=None, strict=True)  # 0..J; default J (the last frame)
    offset: Triple = (0.0, 0.0, 0.0)  # metres, in that frame


class BaseSection(_Strict):
    xyz: Triple = (0.0, 0.0, 0.0)  # metres
    rpy: Triple = (0.0, 0.0, 0.0)  # angle unit: fixed-axis roll, pitch, yaw


def _pair(value):
    """A self_exclude entry: ``[i, j]`` or ``{links: [i, j], reason: text}`` -> (i, j)."""
    if isinstance(value, dict):
        if set(value) - {"links", "reason"} or "links" not in value:
            raise ValueError(f"expected [i, j] or {{links: [i, j], reason: text}}, got {value!r}")
        if not isinstance(value.get("reason", ""), str):
            raise ValueError(f"'reason' must be text, got {value['reason']!r}")
        value = value["links"]
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(i, int) and not isinstance(i, bool) for i in value)):
        raise ValueError(f"expected 2 capsule indices [i, j], got {value!r}")
    return tuple(value)


def _extension(value):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"expected [start, end] in metres, got {value!r}")
    return tuple(value)


Length = Annotated[float, BeforeValidator(_number), Field(ge=0.0)]
Pair = Annotated[tuple[int, int], BeforeValidator(_pair)]
Extension = Annotated[tuple[Number, Number], BeforeValidator(_extension)]  # negative: shortened


class ExtraCapsule(_Strict):
    """A capsule rigid in DH frame ``frame``: the segment ``p0``-``p1`` in that frame's coordinates."""

    frame: int = Field(ge=1, strict=True)  # 1 .. tool frame (checked against the arm); not a bool, string or float
    p0: Triple  # metres
    p1: Triple  # metres
    radius: Length  # metres
    name: str = ""  # a label for the reader (the body it holds): read, not kept in the arm


class CollisionSection(_Strict):
    """Link capsules (docs/arms.md "Collision geometry"): link k joins chain points k and k+1."""

    link_radii: Optional[list[Length]] = None  # metres, one per link (tool frame + 1 links)
    link_extensions: Optional[list[Extension]] = None  # metres beyond each link's start and end point (< 0: shorter)
    self_exclude: list[Pair] = []  # capsule pairs never checked for self-collision (adjacent links always are not)
    link_offsets: Optional[list[Triple]] = None  # metres, each link's capsule shifted in its own DH frame
    extra_capsules: list[ExtraCapsule] = []  # capsules beyond one per link, rigid in a DH frame (indices L, L+1, ...)


class ArmFile(_Strict):
    name: Optional[str] = None  # default: the file name's stem
    angles: Optional[Literal["degrees", "radians"]] = None  # required once any angle is written
    source: str = ""
    joints: list[JointRow] = Field(min_length=1)
    start: Optional[list[Number]] = None  # angle unit, one per joint; default: each joint's ``fixed``
    tool: ToolSection = ToolSection()
    base: BaseSection = BaseSection()
    collision: CollisionSection = CollisionSection()


ANGLE_KEYS = ("alpha", "theta_offset", "lower", "upper", "fixed")
_SECTIONS: dict[str, type[BaseModel]] = {"joints": JointRow, "tool": ToolSection, "base": BaseSection,
                                         "collision": CollisionSection, "extra_capsules": ExtraCapsule}


def parse_arm_file(data, where: str) -> ArmFile:
    """Validate ``data`` (the parsed YAML/TOML mapping); a :class:`UserError` of one line naming
    the key otherwise."""
    if not isinstance(data, dict):
        raise UserError(f"{where}: expected a mapping with a 'joints' list, got {type(data).__name__}")
    if "joints" not in data:
        raise UserError(f"{where}: missing key 'joints' (a list of DH rows, docs/arms.md)")
    try:
        spec = ArmFile.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()  # a misspelt key first: it is why a required one is missing
        raise UserError(f"{where}: {_one_line(next((e for e in errors if e['type'] == 'extra_forbidden'), errors[0]))}") \
            from None
    if spec.angles is None and (written := first_angle(spec)):
        raise UserError(f"{where}: {written} is an angle but the file gives no unit; add 'angles: degrees' or "
                        f"'angles: radians'")
    if spec.start is not None and len(spec.start) != len(spec.joints):
        raise UserError(f"{where}: 'start' has {len(spec.start)} angles, the arm has {len(spec.joints)} joints")
    return spec


def first_angle(spec: ArmFile) -> str:
    """Where the file first writes an angle ('' if nowhere): the keys whose unit ``angles`` sets."""
    for i, row in enumerate(spec.joints):
        for key in ANGLE_KEYS:
            if key in row.model_fields_set:
                return f"joint {i + 1} {key!r}"
    if spec.start is not None:
        return "'start'"
    if "rpy" in spec.base.model_fields_set:
        return "'base.rpy'"
    return ""


def _where(loc: tuple) -> str:
    """``('joints', 0, 'a')`` -> ``joint 1 'a'``; ``('tool', 'offset')`` -> ``'tool.offset'``."""
    if len(loc) >= 2 and loc[0] == "joints" and isinstance(loc[1], int):
        rest = ".".join(str(x) for x in loc[2:])
        return f"joint {loc[1] + 1}" + (f" {rest!r}" if rest else "")
    return repr(".".join(str(x) for x in loc))


def _one_line(err: dict) -> str:
    loc = tuple(err["loc"])
    if err["type"] == "extra_forbidden":
        model = next((_SECTIONS[k] for k in reversed(loc[:-1]) if k in _SECTIONS), ArmFile)  # the innermost section
        known = list(model.model_fields)
        close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.5)
        hint = f"did you mean {close[0]!r}?" if close else f"known keys: {', '.join(known)}"
        section = f" in {_where(loc[:-1])}" if len(loc) > 1 else ""
        return f"unknown key {loc[-1]!r}{section} ({hint})"
    msg = str(err["msg"]).removeprefix("Value error, ")
    return f"{_where(loc)}: {msg}"
