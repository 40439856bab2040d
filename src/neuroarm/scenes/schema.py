"""The scene file format (``neuroarm targets --scene FILE``), as pydantic models.

Every key, its unit and its default is documented in ``docs/scenes.md``; this module is the one
place that says which keys exist. Lengths are metres. An orientation names its unit in its key
(``rpy_deg``, ``rpy_rad`` or ``quat_wxyz``), so a degree value is never read as radians.
RPY is fixed-axis roll (x), pitch (y), yaw (z), R = Rz(yaw) Ry(pitch) Rx(roll), as URDF's.

:func:`canonical` turns a static primitive into the one parameterisation the scenario files and
the geometry use (half-space: point, unit normal; box: centre, half_extents, unit quat_wxyz;
capsule: p0, p1, radius; cylinder: centre, unit axis, radius, half_length; sphere: centre, radius).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from neuroarm.arms.schema import Number, Triple
from neuroarm.errors import UserError
from neuroarm.readers import read_yaml


def _nonzero(value):
    if sum(x * x for x in value) <= 1e-24:
        raise ValueError(f"must be a non-zero vector, got {list(value)!r}")
    return value


def _range(value):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"expected [low, high], got {value!r}")
    return tuple(value)


Positive = Annotated[Number, Field(gt=0.0)]
NonNegative = Annotated[Number, Field(ge=0.0)]
Span = Annotated[tuple[Number, Number], BeforeValidator(_range)]
Count = Annotated[int, Field(ge=0, le=8, strict=True)]  # obstacles of one rule per scenario


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Oriented(_Strict):
    """An orientation given at most once, in a key that names its unit (default: identity)."""

    rpy_deg: Optional[Triple] = None
    rpy_rad: Optional[Triple] = None
    quat_wxyz: Optional[tuple[Number, Number, Number, Number]] = None

    @model_validator(mode="after")
    def _one_orientation(self):
        given = [k for k in ("rpy_deg", "rpy_rad", "quat_wxyz") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give one orientation, not {' and '.join(given)}")
        if self.quat_wxyz is not None and sum(x * x for x in self.quat_wxyz) <= 1e-24:
            raise ValueError("quat_wxyz must be non-zero")
        return self

    def quaternion(self) -> tuple[float, float, float, float]:
        """Unit quaternion (w, x, y, z) of this orientation."""
        if self.quat_wxyz is not None:
            q = np.asarray(self.quat_wxyz, np.float64)
            return tuple(float(x) for x in q / np.linalg.norm(q))
        rpy = self.rpy_rad if self.rpy_rad is not None else tuple(map(math.radians, self.rpy_deg or (0, 0, 0)))
        return rpy_to_quat(rpy)


def rpy_to_quat(rpy) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of fixed-axis roll, pitch, yaw (rad): Rz(y) Ry(p) Rx(r)."""
    cr, sr = math.cos(rpy[0] / 2), math.sin(rpy[0] / 2)
    cp, sp = math.cos(rpy[1] / 2), math.sin(rpy[1] / 2)
    cy, sy = math.cos(rpy[2] / 2), math.sin(rpy[2] / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


class _Extents(_Oriented):
    """A box's extent: ``half_extents`` or ``size`` (full edge lengths), exactly one, metres."""

    centre: Triple
    half_extents: Optional[tuple[Positive, Positive, Positive]] = None
    size: Optional[tuple[Positive, Positive, Positive]] = None

    @model_validator(mode="after")
    def _one_extent(self):
        if (self.half_extents is None) == (self.size is None):
            raise ValueError("give exactly one of half_extents or size (metres)")
        return self

    def halves(self) -> tuple[float, float, float]:
        return tuple(self.half_extents) if self.half_extents is not None else tuple(s / 2 for s in self.size)


class HalfSpace(_Strict):
    """The solid {x : (x - point) . normal <= 0}: a floor, a table top, a wall."""

    kind: Literal["halfspace"]
    point: Triple
    normal: Triple

    @model_validator(mode="after")
    def _normal(self):
        _nonzero(self.normal)
        return self


class Box(_Extents):
    kind: Literal["box"]


class Capsule(_Strict):
    kind: Literal["capsule"]
    p0: Triple
    p1: Triple
    radius: Positive


class Cylinder(_Strict):
    kind: Literal["cylinder"]
    centre: Triple
    axis: Triple
    radius: Positive
    half_length: Optional[Positive] = None
    length: Optional[Positive] = None

    @model_validator(mode="after")
    def _checks(self):
        _nonzero(self.axis)
        if (self.half_length is None) == (self.length is None):
            raise ValueError("give exactly one of half_length or length (metres)")
        return self


class Sphere(_Strict):
    kind: Literal["sphere"]
    centre: Triple
    radius: Positive


Primitive = Annotated[Union[HalfSpace, Box, Capsule, Cylinder, Sphere], Field(discriminator="kind")]


class Region(_Extents):
    """A box region targets are drawn uniformly from (its orientation optional)."""


class TargetSpec(_Strict):
    regions: list[Region] = Field(min_length=1)  # each drawn with equal probability
    # the direction the tool should point at its targets (its approach axis, the tool frame's z), scene
    # frame, any length but zero: into a shelf's compartments, say. The straight-clear base turns the tool
    # toward it in the null space of the reach (neuroarm.tasks.actions.approach_motion); None: no preference
    approach: Optional[Annotated[Triple, AfterValidator(_nonzero)]] = None

    def approach_unit(self) -> tuple[float, float, float] | None:
        """``approach`` scaled to unit length (None where it is not set)."""
        if self.approach is None:
            return None
        a = np.asarray(self.approach, np.float64)
        return tuple(float(x) for x in a / np.linalg.norm(a))


class _Placed(_Strict):
    """Where a random obstacle goes: at a fraction ``along`` of the segment from the start pose's
    tool point to the target, offset up to ``lateral`` metres perpendicular to it."""

    count: Annotated[tuple[Count, Count], BeforeValidator(_range)]
    along: Span = (0.3, 0.7)
    lateral: NonNegative = 0.05

    @model_validator(mode="after")
    def _spans(self):
        if self.count[0] > self.count[1]:
            raise ValueError(f"count: low {self.count[0]} above high {self.count[1]}")
        if not 0.0 <= self.along[0] <= self.along[1] <= 1.0:
            raise ValueError(f"along: expected 0 <= low <= high <= 1, got {list(self.along)}")
        return self


def _span_ok(name: str, span) -> None:
    if not 0.0 < span[0] <= span[1]:
        raise ValueError(f"{name}: expected 0 < low <= high (metres), got {list(span)}")


class RandomBoxes(_Placed):
    kind: Literal["box"]
    size_min: tuple[Positive, Positive, Positive]  # full edge lengths, m
    size_max: tuple[Positive, Positive, Positive]
    yaw_deg: Span = (0.0, 0.0)  # rotation about the scene's z axis, degrees

    @model_validator(mode="after")
    def _sizes(self):
        if any(a > b for a, b in zip(self.size_min, self.size_max)):
            raise ValueError("size_min: above size_max on some axis")
        if self.yaw_deg[0] > self.yaw_deg[1]:
            raise ValueError(f"yaw_deg: low above high, got {list(self.yaw_deg)}")
        return self


class RandomSpheres(_Placed):
    kind: Literal["sphere"]
    radius: Span

    @model_validator(mode="after")
    def _radius(self):
        _span_ok("radius", self.radius)
        return self


class RandomCylinders(_Placed):
    kind: Literal["cylinder", "capsule"]
    radius: Span
    length: Span  # the cylinder's full length, or the capsule's segment length, m
    axis: Triple = (0.0, 0.0, 1.0)

    @model_validator(mode="after")
    def _axis(self):
        _nonzero(self.axis)
        _span_ok("radius", self.radius)
        _span_ok("length", self.length)
        return self


RandomRule = Annotated[Union[RandomBoxes, RandomSpheres, RandomCylinders], Field(discriminator="kind")]


class Base(_Strict):
    """Where an arm stands in the scene: its base frame's origin (m) and its turn about the scene's z axis."""

    xyz: Triple = (0.0, 0.0, 0.0)
    yaw_deg: Number = 0.0


class Scene(_Strict):
    name: Optional[str] = None  # default: the file name's stem
    description: str = ""
    link_radius: Positive = 0.03  # m: an arm without its own capsules: every link is one of this radius around its chain segment
    target_clearance: NonNegative = 0.01  # m: the target point at least this far outside every primitive
    start_clearance: NonNegative = 0.0  # m: the start pose's links at least this far from every primitive
    static: list[Primitive] = []
    target: TargetSpec
    random: list[RandomRule] = []
    max_tries: Annotated[int, Field(ge=1, le=10000, strict=True)] = 200  # draws per scenario before giving up
    ik_restarts: Annotated[int, Field(ge=1, le=256, strict=True)] = 16  # IK starts per target (the first: the start pose)
    bases: dict[str, Base] = {}  # arm name -> where it stands (neuroarm.scenes.mount); others: at the origin, unturned


def _loc(err: dict) -> str:
    """``static[2].size`` from pydantic's location tuple (the union's kind tag dropped)."""
    out = ""
    for part in err["loc"]:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part not in ("halfspace", "box", "capsule", "cylinder", "sphere"):
            out += ("." if out else "") + str(part)
    return out or "scene"


def parse_scene(data, where: str) -> Scene:
    """Validate ``data`` (the parsed YAML mapping); a one-line :class:`UserError` naming the field."""
    if not isinstance(data, dict):
        raise UserError(f"{where}: expected a mapping with 'target' (and 'static', 'random'), got {type(data).__name__}")
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key (docs/scenes.md lists the keys)"
        raise UserError(f"{where}: field {_loc(err)!r}: {msg}") from None


def read_scene(path: str | Path) -> Scene:
    """The scene in the YAML file ``path`` (UTF-8, no duplicate keys), validated; its name
    defaults to the file's stem."""
    path = Path(path)
    scene = parse_scene(read_yaml(path, "scene"), str(path))
    return scene if scene.name else scene.model_copy(update={"name": path.stem})


def canonical(p) -> dict:
    """The scenario-file parameters of a static primitive (module docstring), floats."""
    f = lambda v: [float(x) for x in v]  # noqa: E731
    unit = lambda v: f(np.asarray(v, np.float64) / np.linalg.norm(v))  # noqa: E731
    if p.kind == "halfspace":
        return {"kind": "halfspace", "point": f(p.point), "normal": unit(p.normal)}
    if p.kind == "box":
        return {"kind": "box", "centre": f(p.centre), "half_extents": f(p.halves()), "quat_wxyz": f(p.quaternion())}
    if p.kind == "capsule":
        return {"kind": "capsule", "p0": f(p.p0), "p1": f(p.p1), "radius": float(p.radius)}
    if p.kind == "cylinder":
        half = p.half_length if p.half_length is not None else p.length / 2
        return {"kind": "cylinder", "centre": f(p.centre), "axis": unit(p.axis), "radius": float(p.radius),
                "half_length": float(half)}
    return {"kind": "sphere", "centre": f(p.centre), "radius": float(p.radius)}
