"""The schema of ``controller.json``: a hand-edited file is refused in one line naming the key.

Three checks, in order: every number anywhere in the file is finite (:func:`check_finite`); the
keys :func:`~neuroarm.experiments.controller_io.save_controller` and the NEAT search write are
present with their types, and no others (:func:`check_keys`, pydantic, strict); and once the task
is rebuilt, the network fits it (:func:`check_layout`): an MLP's first size is the observation
size of its input blocks, its last the action size of its mode, ``n_params`` what the sizes give;
a NEAT network's ``n_in``/``n_out`` likewise; the copies of task fields kept for readers
(``inputs``, ``mode``, ``n_steps``, ``max_delta_rad``, ``n_obstacles``, ``start_pose_rad``) agree
with ``task``; and ``controller.npz`` holds finite arrays of the shapes the network needs.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from neuroarm.arms import Arm
from neuroarm.errors import UserError

# added after format 1 files were written; their defaults when absent
_OPTIONAL_ARM_FIELDS = ("start", "link_radii", "link_extensions", "self_exclude", "link_offsets", "extra_capsules")

_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class _Block(BaseModel):
    model_config = _STRICT
    block: str
    units: str | None = None


class _MlpNetwork(BaseModel):
    model_config = _STRICT
    sizes: list[Annotated[int, Field(ge=1)]] = Field(min_length=2)
    hidden_activation: Literal["relu"]
    output_activation: Literal["sigmoid"]
    n_params: int = Field(ge=1)
    layout: str


class _NeatNetwork(BaseModel):
    model_config = _STRICT
    n_in: int = Field(ge=1)
    n_out: int = Field(ge=1)
    max_nodes: int = Field(ge=1)
    activations: list[str] = Field(min_length=1)
    layout: str


class _Common(BaseModel):
    model_config = _STRICT
    format_version: Literal[1]
    protocol: str
    arm: dict[str, Any]
    inputs: list[_Block] = Field(min_length=1)
    mode: str
    task: dict[str, Any] | None = None  # absent in files written before it existed
    n_obstacles: int = Field(ge=0)
    max_delta_rad: float = Field(gt=0)
    n_steps: int = Field(ge=1)
    start_pose_rad: list[float]
    units: dict[str, str]
    # the cartesian mode's, the safety filter's and the changing world's settings (task_meta)
    residual: bool | None = None
    max_cartesian: float | None = None
    residual_base: str | None = None
    safety_margin: float | None = None
    residual_fade: bool | None = None
    run_full: bool | None = None
    moving_obstacles: bool | None = None
    sensor_noise: float | None = None
    actuation_noise: float | None = None


class _MlpMeta(_Common):
    kind: Literal["mlp"] = "mlp"
    network: _MlpNetwork
    outputs: dict[str, Any]


class _NeatMeta(_Common):
    kind: Literal["neat"]
    network: _NeatNetwork
    genome: dict[str, Any]


def _key(loc) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".")


def check_finite(value, source: str, loc: tuple = ()) -> None:
    """Every number in the parsed JSON ``value`` is finite (Python's json reads NaN and Infinity)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(f"{source}: key {_key(loc)!r}: expected a finite number, got {value}")
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        check_finite(v, source, loc + (k,))


def check_keys(meta, source: str) -> None:
    """The keys of ``controller.json`` with their types (strict: 1 is not true, "1" is not 1)."""
    if not isinstance(meta, dict):
        raise UserError(f"{source}: expected a JSON object, got {type(meta).__name__}")
    if meta.get("kind", "mlp") not in ("mlp", "neat"):
        raise UserError(f"{source}: key 'kind': {meta['kind']!r}, expected 'mlp' or 'neat'")
    model = _NeatMeta if meta.get("kind") == "neat" else _MlpMeta
    try:
        model.model_validate(meta)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise UserError(f"{source}: key {_key(err['loc']) or 'kind'!r}: {err['msg']}") from None


def check_arm_keys(arm: dict, source: str) -> None:
    """The ``arm`` block has every field of :class:`~neuroarm.arms.Arm` (``start`` may be absent in
    older files), no other, and numbers, flags and names where the fields have them."""
    kinds = {"tuple[float, ...]": "numbers", "tuple[float, float, float]": "numbers", "tuple[bool, ...]": "flags",
             "tuple[float, ...] | None": "numbers or null", "int": "an integer", "str": "a string",
             "tuple[tuple[float, float], ...] | None": "number pairs or null",
             "tuple[tuple[int, int], ...]": "integer pairs",
             "tuple[tuple[float, float, float], ...] | None": "number triples or null",
             "tuple[tuple[int, tuple[float, float, float], tuple[float, float, float], float], ...]":
                 "[frame, [x, y, z], [x, y, z], radius] lists"}
    fields = {f.name: f for f in dataclasses.fields(Arm)}
    for name in sorted(set(arm) - set(fields)):
        raise UserError(f"{source}: key 'arm.{name}': not a field of an arm")
    for name, f in fields.items():
        if name not in arm:
            if name in _OPTIONAL_ARM_FIELDS:
                continue
            raise UserError(f"{source}: key 'arm.{name}': Field required")
        kind, v = kinds.get(str(f.type)), arm[name]
        number = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)
        ok = {"numbers": lambda: isinstance(v, list) and all(map(number, v)),
              "numbers or null": lambda: v is None or (isinstance(v, list) and all(map(number, v))),
              "flags": lambda: isinstance(v, list) and all(isinstance(x, bool) for x in v),
              "number pairs or null": lambda: v is None or (isinstance(v, list) and all(
                  isinstance(p, list) and len(p) == 2 and all(map(number, p)) for p in v)),
              "number triples or null": lambda: v is None or (isinstance(v, list) and all(
                  isinstance(p, list) and len(p) == 3 and all(map(number, p)) for p in v)),
              "integer pairs": lambda: isinstance(v, list) and all(
                  isinstance(p, list) and len(p) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                              for x in p) for p in v),
              "[frame, [x, y, z], [x, y, z], radius] lists": lambda: isinstance(v, list) and all(
                  isinstance(c, list) and len(c) == 4 and isinstance(c[0], int) and not isinstance(c[0], bool)
                  and all(isinstance(p, list) and len(p) == 3 and all(map(number, p)) for p in c[1:3])
                  and number(c[3]) for c in v),
              "an integer": lambda: isinstance(v, int) and not isinstance(v, bool),
              "a string": lambda: isinstance(v, str)}.get(kind, lambda: True)()
        if not ok:
            raise UserError(f"{source}: key 'arm.{name}': expected {kind}, got {v!r}")


def _agree(source: str, key: str, saved, task_value) -> None:
    numeric = isinstance(saved, float) or (isinstance(saved, list) and all(isinstance(v, float) for v in saved))
    same = np.shape(saved) == np.shape(task_value) and np.allclose(saved, task_value, rtol=0, atol=1e-12) \
        if numeric else saved == task_value
    if not same:
        raise UserError(f"{source}: key {key!r}: {saved!r}, but the network's task (key 'task') gives {task_value!r}")


def check_layout(meta: dict, task, arrays, source: str, npz_source: str) -> None:
    """The network of ``meta`` fits ``task`` (rebuilt from the same file) and ``arrays`` (the
    contents of controller.npz: ``theta`` for an MLP, a dict of arrays for NEAT)."""
    _agree(source, "inputs", [b["block"] for b in meta["inputs"]], list(task.inputs))
    for key, value in (("mode", task.mode), ("n_steps", task.n_steps), ("n_obstacles", task.n_obstacles),
                       ("max_delta_rad", task.max_delta), ("start_pose_rad", [float(q) for q in task.start_pose])):
        _agree(source, key, meta[key], value)
    net = meta["network"]
    if meta.get("kind", "mlp") == "neat":
        _agree(source, "network.n_in", net["n_in"], task.obs_size)
        _agree(source, "network.n_out", net["n_out"], task.action_size)
        slots = net["n_in"] + net["max_nodes"]
        shapes = {"W": (1, net["max_nodes"], slots), "bias": (1, net["max_nodes"]), "response": (1, net["max_nodes"]),
                  "act": (1, net["max_nodes"]), "out_onehot": (1, net["n_out"], slots)}
        for name, shape in shapes.items():
            _array(npz_source, name, arrays.get(name), shape)
        return
    sizes = net["sizes"]
    _agree(source, "network.sizes[0]", sizes[0], task.obs_size)
    _agree(source, "network.sizes[-1]", sizes[-1], task.action_size)
    n_params = sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))  # W (a x b) and b (b) per layer
    _agree(source, "network.n_params", net["n_params"], n_params)
    _array(npz_source, "theta", arrays, (n_params,))


def _array(source: str, name: str, a, shape: tuple) -> None:
    if a is None:
        raise UserError(f"{source}: no array {name!r}")
    if a.shape != shape or a.dtype.kind not in "fiu":
        raise UserError(f"{source}: array {name!r} has shape {a.shape} ({a.dtype}), the network needs {shape}")
    if not np.isfinite(a).all():
        raise UserError(f"{source}: array {name!r} holds non-finite values")
