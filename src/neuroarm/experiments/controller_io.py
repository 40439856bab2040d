"""Controller export: ``controller.npz`` (flat parameters and per-layer weights) and
``controller.json`` (arm DH table, protocol, network shape, input/output layout and units)."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from neuroarm.arms import Arm, Gripper
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.controller_schema import check_arm_keys, check_finite, check_keys, check_layout
from neuroarm.readers import read_text
from neuroarm.tasks.inputs import BLOCKS
from neuroarm.tasks.serialize import task_from_dict, task_to_dict

FORMAT_VERSION = 1
# ReachTask settings saved in controller.json when they differ from the default, with their types
WORLD_FIELDS = {"residual_fade": bool, "run_full": bool, "moving_obstacles": bool, "sensor_noise": float,
                "actuation_noise": float}


def arm_from_meta(a: dict) -> Arm:
    """The arm of ``controller.json`` (:func:`arm_dict`)."""
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in a.items()}
    for k in ("link_extensions", "self_exclude", "link_offsets"):  # lists of pairs and triples
        if fields.get(k) is not None:
            fields[k] = tuple(tuple(p) for p in fields[k])
    # extra_capsules stays lists of [frame, p0, p1, radius]: Arm itself makes them plain tuples
    if fields.get("gripper") is not None:
        fields["gripper"] = Gripper(**fields["gripper"])
    return Arm(**fields)


def task_from_meta(meta: dict, arm: Arm, source: str = "controller.json"):
    """The task a run trained, from its ``controller.json``: every field (``task``), or for files
    written before that key existed, the fields they carry (the rest at their defaults)."""
    if "task" in meta:
        try:
            return task_from_dict(arm, meta["task"])
        except (TypeError, ValueError) as exc:
            raise UserError(f"{source}: key 'task': {exc}") from None
    fields = dict(n_steps=int(meta["n_steps"]), max_delta=float(meta["max_delta_rad"]),
                  inputs=[b["block"] for b in meta["inputs"]], start=meta["start_pose_rad"],
                  mode=meta.get("mode", "delta"), n_obstacles=int(meta.get("n_obstacles", 0)),
                  residual=bool(meta.get("residual", False)), max_cartesian=float(meta.get("max_cartesian", 0.05)),
                  residual_base=meta.get("residual_base", "straight"),
                  safety_margin=float(meta.get("safety_margin", 0.0)))
    return task_from_dict(arm, {**fields, **{k: cast(meta[k]) for k, cast in WORLD_FIELDS.items() if k in meta}})


def arm_dict(arm: Arm) -> dict:
    keys = ("name", "d", "a", "alpha", "theta_offset", "lower", "upper", "active", "fixed", "tool_frame", "tool_offset",
            "base_xyz", "base_rpy", "source", "start")
    gripper = None if arm.gripper is None else dataclasses.asdict(arm.gripper)
    links = {}  # the per-link collision fields, written only when set (files before them stay as they were)
    if arm.link_radii is not None:
        links["link_radii"] = list(arm.link_radii)
    if arm.link_extensions is not None:
        links["link_extensions"] = [list(e) for e in arm.link_extensions]
    if arm.self_exclude:
        links["self_exclude"] = [list(p) for p in arm.self_exclude]
    if arm.link_offsets is not None:
        links["link_offsets"] = [list(o) for o in arm.link_offsets]
    if arm.extra_capsules:
        links["extra_capsules"] = [[f, list(p0), list(p1), r] for f, p0, p1, r in arm.extra_capsules]
    return {**{k: getattr(arm, k) for k in keys}, "gripper": gripper, **links}


def write_controller_files(out: Path, arrays: dict[str, np.ndarray], meta: dict) -> None:
    """``controller.npz`` (arrays) and ``controller.json`` (meta), each written atomically."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(out / "controller.npz", buf.getvalue())
    atomic_write_bytes(out / "controller.json", (json.dumps(meta, indent=2) + "\n").encode())


def save_controller(out: Path, setup, theta: np.ndarray) -> None:
    mlp: MLP = setup.mlp
    layers = mlp.unflatten(np.asarray(theta, np.float32))
    arrays = {"theta": np.asarray(theta, np.float32)}
    for k, (w, b) in enumerate(layers):
        arrays[f"W{k}"], arrays[f"b{k}"] = np.asarray(w), np.asarray(b)
    task = setup.task
    meta = {
        "format_version": FORMAT_VERSION,
        "kind": "mlp",
        "protocol": setup.protocol.name,
        "arm": arm_dict(setup.arm),
        "network": {"sizes": list(mlp.sizes), "hidden_activation": "relu", "output_activation": "sigmoid",
                    "n_params": mlp.n_params, "layout": "per layer: W (n_in x n_out, row-major) then b"},
        "inputs": [{"block": k, "units": BLOCKS[k].units} for k in task.inputs],
        "mode": task.mode,
        **task_meta(task),
        "n_obstacles": task.n_obstacles,
        "outputs": _outputs(task),
        "max_delta_rad": task.max_delta,
        "n_steps": task.n_steps,
        "start_pose_rad": list(task.start_pose),
        "units": {"length": "m", "angle": "rad"},
    }
    write_controller_files(out, arrays, meta)


def task_meta(task) -> dict:
    """The task settings of a run's metadata: ``task``, every field (:func:`task_to_dict`, what
    :func:`task_from_meta` rebuilds), and for readers the cartesian mode's and the safety filter's
    settings and the changing world's switches that differ from the default."""
    meta = {"task": task_to_dict(task)}
    if task.mode == "cartesian":
        meta.update(residual=task.residual, max_cartesian=task.max_cartesian, residual_base=task.residual_base)
    if task.safety_margin:
        meta["safety_margin"] = task.safety_margin
    defaults = {f.name: f.default for f in dataclasses.fields(task)}
    meta.update({k: getattr(task, k) for k in WORLD_FIELDS if getattr(task, k) != defaults[k]})
    return meta


def _outputs(task) -> dict:
    if task.mode == "absolute":
        return {"angles": {"n": task.arm.n_active, "map": "lower + y * (upper - lower) of each active joint",
                           "units": "rad"}}
    if task.mode == "cartesian":
        return {"displacement": {"n": 3, "map": "(2*y - 1) * max_cartesian, tool x, y, z; the task turns it into "
                                              "joint deltas (damped least squares, at most max_delta)",
                                 "units": "m", "max_cartesian": task.max_cartesian},
                "stop": {"threshold": task.stop_threshold}}
    return {"deltas": {"n": task.arm.n_active, "map": "(2*y - 1) * max_delta", "units": "rad"},
            "stop": {"threshold": task.stop_threshold}}


def load_controller(run_dir: str | Path) -> tuple[dict, np.ndarray]:
    """``controller.json`` and ``controller.npz`` of a run, validated (:mod:`~neuroarm.experiments.controller_schema`):
    a hand-edited or foreign file is a one-line UserError naming the key. Returns (meta, theta):
    the MLP's flat parameters, or NEAT's dict of arrays."""
    run_dir = Path(run_dir)
    meta_path, npz_path = run_dir / "controller.json", run_dir / "controller.npz"
    meta = controller_meta(run_dir)
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            theta = data["theta"] if meta.get("kind", "mlp") == "mlp" else {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise UserError(f"{npz_path}: not a controller archive ({exc})") from None
    check_finite(meta, str(meta_path))
    check_keys(meta, str(meta_path))
    check_arm_keys(meta["arm"], str(meta_path))
    try:
        arm = arm_from_meta(meta["arm"])
    except (TypeError, ValueError) as exc:
        raise UserError(f"{meta_path}: key 'arm': {exc}") from None
    check_layout(meta, task_from_meta(meta, arm, str(meta_path)), theta, str(meta_path), str(npz_path))
    return meta, theta


def controller_meta(run_dir: str | Path) -> dict:
    """The parsed ``controller.json`` of ``run_dir`` (format checked, not yet the schema)."""
    run_dir = Path(run_dir)
    meta_path, npz_path = run_dir / "controller.json", run_dir / "controller.npz"
    if not meta_path.is_file() or not npz_path.is_file():
        raise UserError(f"{run_dir}: no controller.json/controller.npz (is this a finished run directory?)")
    try:
        meta = json.loads(read_text(meta_path, "controller"))  # UTF-8, a byte-order mark accepted
    except json.JSONDecodeError as exc:
        raise UserError(f"{meta_path}: not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise UserError(f"{meta_path}: expected a JSON object, got {type(meta).__name__}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise UserError(f"{meta_path}: controller format {meta.get('format_version')!r}, expected {FORMAT_VERSION}")
    return meta
