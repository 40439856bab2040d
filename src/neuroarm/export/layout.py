"""What every export format shares: the run's MLP, its I/O layout, our reference actions, timing."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import outputs_to_action
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.controller_io import controller_meta
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.tasks import ReachTask
from neuroarm.tasks.inputs import export_layout, random_observations, unexportable

N_CHECK = 1000  # random observations each export is checked on
TOLERANCE = 1e-5  # largest allowed |exported action - neuroarm action|, in the action's units


@dataclasses.dataclass(frozen=True)
class RunController:
    """An MLP controller of a run: ``theta`` (1, n_params) as the rollout takes it."""

    meta: dict
    task: ReachTask
    mlp: MLP
    theta: jnp.ndarray

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(W (n_in, n_out), b (n_out,)), ...] float32: ``h @ W + b`` per layer."""
        return [(np.asarray(w[0], np.float32), np.asarray(b[0], np.float32)) for w, b in self.mlp.unflatten(self.theta)]

    def reference_actions(self, observations: np.ndarray) -> np.ndarray:
        """Our actions for observations (B, obs_size): the rollout's own network and output map, (B, action_size)."""
        x = jnp.asarray(observations, jnp.float32).T[:, None, :]  # (obs_size, P=1, E=B)
        return np.asarray(outputs_to_action(self.task, self.mlp.apply(self.theta, x))[:, 0, :].T)


def load_run(run_dir: str | Path) -> RunController:
    """The run's MLP controller; a clear error for kinds we cannot export."""
    kind = controller_meta(run_dir).get("kind", "mlp")  # before the schema: a NEAT file is refused by name
    if kind != "mlp":
        raise UserError(f"{run_dir}: exporting {kind!r} controllers is not supported yet (MLP controllers only)")
    meta, task, controller, theta = controller_from_run(run_dir)
    if task.mode == "cartesian":  # the action is a tool displacement; the joint step needs the arm's Jacobian
        raise UserError(f"{run_dir}: a cartesian-action controller (protocol {meta.get('protocol')!r}) cannot be "
                        "exported yet: its joint step (damped least squares on the tool Jacobian) is not in the export")
    blocks = unexportable(task.inputs)
    if blocks:  # the standalone observe() has no sensors or spheres to read (tasks.inputs: export = None)
        raise UserError(f"{run_dir}: a controller reading {', '.join(blocks)} (protocol {meta.get('protocol')!r}) "
                        "cannot be exported yet: the export assembles joints, target, tool, target motion and "
                        "joint health inputs only")
    return RunController(meta, task, controller, theta)


def write_file(path: Path, data: bytes) -> None:
    """Atomic write, with the mode of any file the user creates (0666 less the umask)."""
    atomic_write_bytes(path, data)


def action_affine(task: ReachTask) -> tuple[np.ndarray, np.ndarray]:
    """(scale, offset), each (action_size,): the rollout's output map is ``offset + scale * y``.

    Read off the map itself at y = 0 and y = 1 (it is affine per output), so every task mode's
    scaling is exported as the rollout applies it.
    """
    at = lambda v: np.asarray(outputs_to_action(task, jnp.full((task.action_size,), v, jnp.float32)), np.float64)
    offset = at(0.0)
    return (at(1.0) - offset).astype(np.float32), offset.astype(np.float32)


def _action_blocks(task: ReachTask, mode: str) -> list[dict]:
    n = task.arm.n_active
    if mode == "absolute":
        return [{"name": "angles", "size": n, "units": "rad", "meaning": "active joint angles, within the limits"}]
    return [{"name": "deltas", "size": n, "units": "rad",
             "meaning": f"change of each active joint, within +-{task.max_delta:.6g} rad; add, then clip to the limits"},
            {"name": "stop", "size": 1, "units": "1",
             "meaning": f"in (0, 1): end the episode when > {task.stop_threshold} (that step's deltas are not applied)"}]


def io_layout(rc: RunController) -> dict:
    """The ``io.json`` of an export: sizes, blocks with units, action map, limits, episode settings."""
    task, meta = rc.task, rc.meta
    mode = meta.get("mode", "delta")
    scale, offset = action_affine(task)
    idx = list(task.arm.active_indices)
    return {
        "protocol": meta.get("protocol"), "arm": task.arm.name, "mode": mode,
        "network": {"sizes": list(rc.mlp.sizes), "hidden_activation": "relu", "output_activation": "sigmoid"},
        "observation_size": task.obs_size, "action_size": task.action_size,
        "observation": export_layout(task),
        "action": _action_blocks(task, mode),
        "action_scale": scale.tolist(), "action_offset": offset.tolist(),
        "stop_threshold": task.stop_threshold if mode == "delta" else None,
        "max_delta_rad": task.max_delta, "n_steps": task.n_steps,
        "active_joints": [i + 1 for i in idx],
        "joint_lower_rad": [task.arm.lower[i] for i in idx], "joint_upper_rad": [task.arm.upper[i] for i in idx],
        "start_pose_rad": list(task.start_pose),
        "units": {"length": "m", "angle": "rad"},
    }


def us_per_call(fn, observation: np.ndarray, calls: int = 1000, repeats: int = 5) -> float:
    """Microseconds per ``fn(observation)``: the best of ``repeats`` means over ``calls`` calls."""
    fn(observation)  # warm-up (lazy initialisation, caches)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(observation)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


@dataclasses.dataclass(frozen=True)
class ExportResult:
    """What ``neuroarm export`` wrote and measured."""

    format: str
    path: Path  # the export directory (numpy) or model file (onnx)
    files: tuple[Path, ...]  # the files a deployment needs
    n_bytes: int  # their total size
    us_per_step: float  # microseconds per control step: one observation in, one action out, CPU
    max_abs_error: float  # largest |action - neuroarm action| on the check observations
    n_checked: int


def check_and_time(fmt: str, path: Path, files: list[Path], rc: RunController, act) -> ExportResult:
    """Compare ``act`` with our actions on ``N_CHECK`` random observations, then time it on one."""
    obs = random_observations(rc.task, np.random.default_rng(0), N_CHECK)
    err = float(np.abs(np.asarray(act(obs)) - rc.reference_actions(obs)).max())
    if not err <= TOLERANCE:
        raise RuntimeError(f"{fmt} export differs from neuroarm's actions by {err:.3g} > {TOLERANCE:g}")
    us = us_per_call(act, obs[:1])
    return ExportResult(fmt, path, tuple(files), sum(f.stat().st_size for f in files), us, err, N_CHECK)
