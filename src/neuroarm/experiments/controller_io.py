"""Controller export: ``controller.npz`` (flat parameters and per-layer weights) and
``controller.json`` (arm DH table, protocol, network shape, input/output layout and units)."""

from __future__ import annotations

import dataclasses

import io
import json
from pathlib import Path

import numpy as np

from neuroarm.arms import Arm
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes

FORMAT_VERSION = 1
INPUT_UNITS = {"joints": "rad", "tool_xyz": "m", "target_xy": "m", "target_xyz": "m", "target_polar": "m, rad", "relative": "m",
               "relative_scaled": "0.1 m", "relative_cm": "0.01 m", "obstacle_relative": "0.1 m (centre - tool, radius per obstacle)",
               "obstacle_sensors": "0..1 (0.5 + 0.5 offset/range; 1, 1, 1 = nothing within range)",
               "obstacle_velocity": "0.01 m per step (each sphere's displacement)",
               "target_velocity": "0.01 m per step (the target's displacement over the last step)",
               "joint_health": "1 working, 0 locked (per active joint)"}
# ReachTask settings saved in controller.json when they differ from the default, with their types
WORLD_FIELDS = {"residual_fade": bool, "run_full": bool, "moving_obstacles": bool, "sensor_noise": float,
                "actuation_noise": float}


def arm_dict(arm: Arm) -> dict:
    keys = ("name", "d", "a", "alpha", "theta_offset", "lower", "upper", "active", "fixed", "tool_frame", "tool_offset",
            "base_xyz", "base_rpy")
    return {k: getattr(arm, k) for k in keys}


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
        "inputs": [{"block": k, "units": INPUT_UNITS[k]} for k in task.inputs],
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
    """The optional task settings a run's metadata needs to rebuild its task: the cartesian mode's
    and the safety filter's ({} when neither is used)."""
    meta = {}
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
    run_dir = Path(run_dir)
    meta_path, npz_path = run_dir / "controller.json", run_dir / "controller.npz"
    if not meta_path.is_file() or not npz_path.is_file():
        raise UserError(f"{run_dir}: no controller.json/controller.npz (is this a finished run directory?)")
    try:
        meta = json.loads(meta_path.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{meta_path}: not valid JSON: {exc}") from None
    if meta.get("format_version") != FORMAT_VERSION:
        raise UserError(f"{meta_path}: controller format {meta.get('format_version')!r}, expected {FORMAT_VERSION}")
    try:
        with np.load(npz_path) as data:
            theta = data["theta"] if meta.get("kind", "mlp") == "mlp" else {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"{npz_path}: not a controller archive ({exc})") from None
    return meta, theta
