"""Per-target results of a run's controller (``neuroarm evaluate RUN --out results.csv``).

One row per target: where it is, the final distance, the steps taken, the tool's path length,
whether and how the episode collided, how often the safety filter held the arm, and whether the
target lies outside the training region. The training region is the cylindrical box around the
world z axis spanned by the run's training targets (the thesis sector and the report's sweep are
such boxes): radius ``r = hypot(x, y)`` and height ``z`` between the training targets' extremes,
azimuth on the smallest arc holding every training target's, each widened by
:data:`REGION_TOLERANCE_M` (the azimuth by that length at the target's radius).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from neuroarm.errors import UserError
from neuroarm.evaluate.metrics import COLLISION_KINDS as KIND_NAMES
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.evaluation import evaluated
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.scene_setup import run_split
from neuroarm.experiments.setup import load_scenarios
from neuroarm.readers import read_yaml

REGION_TOLERANCE_M = 1e-3
COLUMNS = ("target", "x", "y", "z", "final_distance_m", "steps", "stopped", "path_length_m", "collided",
           "collision_kind", "held_steps", "outside_training_region")
COLLISION_KINDS = {"": "no collision", "start_pose": "the start pose already touches an obstacle (0 steps)",
                   "obstacle": "a move hit an obstacle (the episode ends there)",
                   "floor": "a move would have gone below the floor (not taken: the episode ends before it)",
                   "self": "a move would have made two links touch (not taken: the episode ends before it)"}


def training_region(train: np.ndarray) -> dict:
    """The cylindrical box of training targets ``train`` (N, 3) m: ``r``, ``z`` ranges (m) and the
    azimuth arc ``phi0`` + [0, ``width``] (rad) that holds them all (the circle minus its largest gap)."""
    r, z = np.hypot(train[:, 0], train[:, 1]), train[:, 2]
    phi = np.sort(np.arctan2(train[r > 1e-9, 1], train[r > 1e-9, 0]))
    if len(phi) == 0:
        phi0, width = -math.pi, 2 * math.pi
    else:
        gaps = np.diff(np.concatenate([phi, phi[:1] + 2 * math.pi]))
        k = int(np.argmax(gaps))  # the arc starts after the largest gap
        phi0, width = float(phi[(k + 1) % len(phi)]), float(2 * math.pi - gaps[k])
    return {"r": (float(r.min()), float(r.max())), "z": (float(z.min()), float(z.max())), "phi0": phi0, "width": width}


def outside_region(region: dict, points: np.ndarray, tol: float = REGION_TOLERANCE_M) -> np.ndarray:
    """Whether each of ``points`` (E, 3) m lies outside ``region`` (:func:`training_region`), (E,) bool."""
    r, z = np.hypot(points[:, 0], points[:, 1]), points[:, 2]
    off = (r < region["r"][0] - tol) | (r > region["r"][1] + tol) | (z < region["z"][0] - tol) | (z > region["z"][1] + tol)
    rel = np.mod(np.arctan2(points[:, 1], points[:, 0]) - region["phi0"], 2 * math.pi)
    beyond = np.minimum(rel - region["width"], 2 * math.pi - rel)  # angle past the arc's nearer end, rad
    return off | ((rel > region["width"]) & (beyond * r > tol))


def train_targets_of(run_dir: Path, meta: dict, arm) -> np.ndarray:
    """The targets (N, 3) m the run trained on: its config's ``train_targets`` file, else the protocol's set."""
    if get_protocol(meta["protocol"]).scene is not None:  # a scene run keeps its training scenarios
        return run_split(run_dir, "train", None).targets
    config_path = run_dir / "config.yaml"
    path = (read_yaml(config_path, "run config") or {}).get("train_targets") if config_path.is_file() else None
    if path:
        if not Path(path).is_file():
            raise UserError(f"{run_dir}: its training targets {path} are gone; the training region is unknown")
        return load_scenarios(path, arm)[0]
    return get_protocol(meta["protocol"]).train_targets(arm)


def per_target_rows(run_dir: str | Path, targets: str | Path | None = None, locked: tuple[int, ...] = ()) -> list[dict]:
    """One dict per target (keys :data:`COLUMNS`): :func:`per_target_results`' rows."""
    return per_target_results(run_dir, targets, locked)[0]


def per_target_results(run_dir: str | Path, targets: str | Path | None = None,
                       locked: tuple[int, ...] = ()) -> tuple[list[dict], dict]:
    """One dict per target (keys :data:`COLUMNS`) of the run's controller on ``targets`` (default:
    its protocol's test set), with the same obstacles, world and start poses as ``evaluate``, and
    ``evaluate``'s metrics of the same episodes."""
    run_dir = Path(run_dir)
    meta, task, points, ep, metrics = evaluated(run_dir, targets, locked)
    outside = outside_region(training_region(train_targets_of(run_dir, meta, task.arm)), np.asarray(points))
    col = {f: np.asarray(getattr(ep, f)[0]) for f in ("final_distance", "steps", "stopped", "path_length", "collided", "held")}
    kinds = np.ones(len(points), int) if ep.hit_kind is None else np.asarray(ep.hit_kind[0])
    rows = []
    for i, p in enumerate(np.asarray(points)):
        hit = bool(col["collided"][i])
        kind = "" if not hit else ("start_pose" if int(col["steps"][i]) == 0 else KIND_NAMES[int(kinds[i]) - 1])
        rows.append({"target": i, "x": float(p[0]), "y": float(p[1]), "z": float(p[2]),
                     "final_distance_m": float(col["final_distance"][i]), "steps": int(col["steps"][i]),
                     "stopped": bool(col["stopped"][i]), "path_length_m": float(col["path_length"][i]),
                     "collided": hit, "collision_kind": kind, "held_steps": int(col["held"][i]),
                     "outside_training_region": bool(outside[i])})
    return rows, metrics


def write_rows_csv(rows: list[dict], out: Path, overwrite: bool = False) -> None:
    """``rows`` as CSV (header :data:`COLUMNS`; metres, booleans 0/1), written to a temporary file and moved."""
    if out.is_dir():
        raise UserError(f"--out {out}: is a directory")
    if out.exists() and not overwrite:
        raise UserError(f"--out {out}: exists; pass --overwrite to replace it")
    if not out.parent.is_dir():
        raise UserError(f"--out {out}: no directory {out.parent}")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([int(v) if isinstance(v, bool) else (f"{v:.6g}" if isinstance(v, float) else v)
                    for v in (r[c] for c in COLUMNS)])
    atomic_write_bytes(out, buf.getvalue().encode())
