"""The scenario file: one scenario a line (JSON lines), as ``neuroarm targets --scene`` writes it.

Line 1 is a header ``{"format": "neuroarm-scenarios", "version": 1, ...}`` (scene, arm, seed,
link_radius, n, and ``scene_sha256``: :func:`scene_digest` of the scene they were drawn from, and
``generator``: :data:`neuroarm.scenes.generate.GENERATOR`; both absent in files written before they
were added); every other line one scenario: ``target`` [x, y, z]
(m), ``obstacles`` (a list of primitives, each ``kind`` and its parameters in the canonical form of
:func:`neuroarm.scenes.schema.canonical`), and ``ik_pose_rad``, the collision-free IK pose that
admitted the target. Floats are written by Python's shortest round-trip repr, so reading a file
gives back exactly the float64 values written, and the same scenarios give the same bytes.

:func:`read_scenarios` returns targets (E, 3) and an :class:`ObstacleSet`: per kind, padded
episode-first arrays and a validity mask, ready for :mod:`neuroarm.scenes.collision`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from neuroarm.arms.schema import Number, Triple
from neuroarm.atomic import atomic_write_bytes
from neuroarm.errors import UserError
from neuroarm.readers import read_text

FORMAT = "neuroarm-scenarios"
VERSION = 1

# kind -> (parameter, trailing shape) in the order the file writes them
KINDS: dict[str, tuple[tuple[str, tuple[int, ...]], ...]] = {
    "halfspace": (("point", (3,)), ("normal", (3,))),
    "sphere": (("centre", (3,)), ("radius", ())),
    "capsule": (("p0", (3,)), ("p1", (3,)), ("radius", ())),
    "box": (("centre", (3,)), ("half_extents", (3,)), ("quat_wxyz", (4,))),
    "cylinder": (("centre", (3,)), ("axis", (3,)), ("radius", ()), ("half_length", ())),
}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


def _nonzero(v):
    if sum(x * x for x in v) <= 1e-24:
        raise ValueError(f"must be a non-zero vector, got {list(v)!r}")
    return v


Positive = Annotated[Number, Field(gt=0.0)]
Quat = Annotated[tuple[Number, Number, Number, Number], AfterValidator(_nonzero)]
Direction = Annotated[Triple, AfterValidator(_nonzero)]


class HalfSpaceRow(_Strict):
    kind: Literal["halfspace"]
    point: Triple
    normal: Direction


class SphereRow(_Strict):
    kind: Literal["sphere"]
    centre: Triple
    radius: Positive


class CapsuleRow(_Strict):
    kind: Literal["capsule"]
    p0: Triple
    p1: Triple
    radius: Positive


class BoxRow(_Strict):
    kind: Literal["box"]
    centre: Triple
    half_extents: tuple[Positive, Positive, Positive]
    quat_wxyz: Quat


class CylinderRow(_Strict):
    kind: Literal["cylinder"]
    centre: Triple
    axis: Direction
    radius: Positive
    half_length: Positive


Row = Annotated[Union[HalfSpaceRow, SphereRow, CapsuleRow, BoxRow, CylinderRow], Field(discriminator="kind")]


class Scenario(_Strict):
    """One scenario: the target (m), its obstacles, the IK pose that reaches it (rad)."""

    target: Triple
    obstacles: list[Row] = []
    ik_pose_rad: Optional[list[Number]] = None


class Header(_Strict):
    format: Literal["neuroarm-scenarios"]
    version: Literal[1]
    scene: str
    arm: str
    seed: Annotated[int, Field(ge=0, strict=True)]
    link_radius: Positive
    n: Annotated[int, Field(ge=1, strict=True)]
    scene_sha256: Optional[Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]] = None
    # which admission rules drew the file (neuroarm.scenes.generate.GENERATOR); absent: before 2
    generator: Optional[Annotated[int, Field(ge=1, strict=True)]] = None


def scene_digest(scene) -> str:
    """sha256 of the parsed scene (a :class:`neuroarm.scenes.schema.Scene`, its ``bases`` included):
    equal for two files that differ only in comments, layout or how a value is spelled. A scene without
    ``target.approach`` keeps the digest it had before that key existed (its scenario files stay valid)."""
    exclude = {"target": {"approach"}} if scene.target.approach is None else None
    return hashlib.sha256(scene.model_dump_json(exclude=exclude).encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class Primitives:
    """One kind's obstacles, padded: ``params[name]`` (E, K, ...) float64 and ``mask`` (E, K) bool
    (False: a padding slot, to be ignored; its parameters are zeros)."""

    params: dict[str, np.ndarray]
    mask: np.ndarray


@dataclasses.dataclass(frozen=True)
class ObstacleSet:
    """Every scenario's obstacles by kind (:data:`KINDS`); a box's ``quat_wxyz`` is unit."""

    kinds: dict[str, Primitives]

    @property
    def n_episodes(self) -> int:
        return len(next(iter(self.kinds.values())).mask)


def obstacle_set(scenarios: list[list[dict]], slots: dict[str, int] | None = None) -> ObstacleSet:
    """Pad per-scenario obstacle lists (each a dict of :data:`KINDS` parameters) into an
    :class:`ObstacleSet`; ``slots[kind]`` fixes K (default: the most any scenario has)."""
    e = len(scenarios)
    kinds = {}
    for kind, fields in KINDS.items():
        rows = [[o for o in obs if o["kind"] == kind] for obs in scenarios]
        k = max([len(r) for r in rows] + [0]) if slots is None else slots[kind]
        params = {name: np.zeros((e, k) + shape) for name, shape in fields}
        mask = np.zeros((e, k), bool)
        for i, r in enumerate(rows):
            if len(r) > k:
                raise ValueError(f"scenario {i} has {len(r)} {kind} obstacles, only {k} slots")
            for j, o in enumerate(r):
                mask[i, j] = True
                for name, _ in fields:
                    params[name][i, j] = o[name]
        kinds[kind] = Primitives(params, mask)
    return ObstacleSet(kinds)


def _dumps(obj) -> str:
    return json.dumps(obj, ensure_ascii=True, allow_nan=False, separators=(", ", ": "))


def write_scenarios(path: str | Path, header: dict, scenarios: list[Scenario]) -> None:
    """Write the header and ``scenarios`` as JSON lines (module docstring), whole or not at all."""
    path = Path(path)
    head = Header.model_validate({**header, "format": FORMAT, "version": VERSION, "n": len(scenarios)})
    lines = [_dumps(head.model_dump(exclude_none=True))] + [_dumps(s.model_dump(exclude_none=True)) for s in scenarios]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode("ascii"))


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number this file may hold")


def _parse_line(line: str, where: str):
    try:
        return json.loads(line, parse_constant=_refuse_constant)
    except (ValueError, RecursionError) as exc:
        raise UserError(f"{where}: not a JSON object: {str(exc).splitlines()[0][:120]}") from None


def _field_error(exc: ValidationError, where: str) -> UserError:
    err = exc.errors()[0]
    loc = "".join(f"[{p}]" if isinstance(p, int) else ("." if i else "") + str(p)
                  for i, p in enumerate(p for p in err["loc"] if p not in KINDS))
    return UserError(f"{where}: field {loc or 'line'!r}: {err['msg'].removeprefix('Value error, ')}")


def is_scenario_file(path: str | Path) -> bool:
    """Whether ``path`` starts like a scenario file (for readers of other formats to refuse it)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(64).lstrip(b"\xef\xbb\xbf").lstrip()
    except OSError:
        return False
    return head.startswith(b"{") and FORMAT.encode() in head


def read_scenario_file(path: str | Path) -> tuple[Header, list[Scenario]]:
    """The header and scenarios of the file ``path``; a one-line :class:`UserError` naming the
    line and field otherwise."""
    path = Path(path)
    lines = read_text(path, "scenario").splitlines()
    numbered = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip()]
    if not numbered:
        raise UserError(f"{path}: empty scenario file; expected a header line and one scenario a line")
    first = _parse_line(numbered[0][1], f"{path}: line {numbered[0][0]}")
    if not isinstance(first, dict) or first.get("format") != FORMAT:
        raise UserError(f"{path}: line {numbered[0][0]}: not a scenario file header "
                        f"(expected {{\"format\": \"{FORMAT}\", ...}}; write one with `neuroarm targets --scene`)")
    try:
        header = Header.model_validate(first)
    except ValidationError as exc:
        raise _field_error(exc, f"{path}: line {numbered[0][0]}") from None
    scenarios = []
    for no, line in numbered[1:]:
        where = f"{path}: line {no}"
        try:
            scenarios.append(Scenario.model_validate(_parse_line(line, where)))
        except ValidationError as exc:
            raise _field_error(exc, where) from None
    if len(scenarios) != header.n:
        raise UserError(f"{path}: header says n = {header.n}, the file has {len(scenarios)} scenarios")
    return header, scenarios


def read_scenarios(path: str | Path) -> tuple[np.ndarray, ObstacleSet]:
    """Targets (E, 3) m and the padded :class:`ObstacleSet` of the scenario file ``path``."""
    _, scenarios = read_scenario_file(path)
    return as_arrays(scenarios)


def as_arrays(scenarios: list[Scenario], slots: dict[str, int] | None = None) -> tuple[np.ndarray, ObstacleSet]:
    """Targets (E, 3) and the :class:`ObstacleSet` of ``scenarios`` (box quaternions normalised)."""
    targets = np.array([s.target for s in scenarios], np.float64).reshape(-1, 3)
    rows = []
    for s in scenarios:
        obs = []
        for o in s.obstacles:
            d = o.model_dump()
            if o.kind == "box":
                q = np.asarray(d["quat_wxyz"], np.float64)
                d["quat_wxyz"] = q / np.linalg.norm(q)
            obs.append(d)
        rows.append(obs)
    return targets, obstacle_set(rows, slots)
