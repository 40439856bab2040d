"""What every export format shares: the run's network (MLP or compiled NEAT genome), its I/O
layout (``io.json``), our reference actions, timing."""

from __future__ import annotations

import dataclasses
import time
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import outputs_to_action
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.controller_io import arm_dict, controller_meta
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.tasks import ReachTask
from neuroarm.tasks.actions_numpy import BASES, RESOLVING_IK, STRAIGHT_CLEAR
from neuroarm.tasks.inputs import export_layout, random_observations, unexportable
from neuroarm.tasks.safety import SAFETY_RATE
from neuroarm.tasks.scene_numpy import PARAMETERS, active as has_scene
from neuroarm.tasks.serialize import task_to_dict

N_CHECK = 1000  # random observations each export is checked on
TOLERANCE = 1e-5  # largest allowed |exported action - neuroarm action|, in the action's units
KINDS = ("mlp", "neat")
# the ReachTask fields the NumPy twin (tasks/reach_numpy.py, its scene tasks/scene_numpy.py) implements;
# a task that sets any other field is refused until its twin exists
TWIN_FIELDS = frozenset({
    "n_steps", "max_delta", "inputs", "start", "stop_threshold", "mode", "locked", "n_obstacles", "link_radius",
    "sensor_range", "sensor_points", "collision_substeps", "max_cartesian", "residual", "residual_base",
    "safety_margin", "residual_fade", "run_full", "moving_obstacles", "sensor_noise", "actuation_noise",
    "floor_z", "floor_link_radius", "scene_slots", "self_collision", "filter_retries",
    "filter_slide", "approach", "filter_links"})


@dataclasses.dataclass(frozen=True)
class RunController:
    """A run's controller: ``network`` an :class:`MLP` (``params`` its weights (1, n_params)) or a
    compiled NEAT net (``params`` its padded arrays, population axis of 1), as the rollout takes them."""

    meta: dict
    task: ReachTask
    network: object
    params: object
    run_dir: Path | None = None  # where the run lies (a scene run's test scenarios are there)

    @property
    def kind(self) -> str:
        return "mlp" if isinstance(self.network, MLP) else "neat"

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """MLP: [(W (n_in, n_out), b (n_out,)), ...] float32: ``h @ W + b`` per layer."""
        return [(np.asarray(w[0], np.float32), np.asarray(b[0], np.float32))
                for w, b in self.network.unflatten(np.asarray(self.params))]

    def arrays(self) -> dict[str, np.ndarray]:
        """The network's arrays as the export stores them (``weights.npz``): MLP ``W0, b0, W1, ...``;
        NEAT ``W`` (nodes, slots), ``bias``, ``response``, ``act`` (nodes,), ``out_onehot`` (n_out, slots)."""
        if self.kind == "mlp":
            return {f"{name}{k}": a for k, layer in enumerate(self.layers()) for name, a in zip("Wb", layer)}
        return {k: np.asarray(v[0]) for k, v in self.params.items()}

    def network_info(self) -> dict:
        if self.kind == "mlp":
            return {"kind": "mlp", "sizes": list(self.network.sizes), "hidden_activation": "relu",
                    "output_activation": "sigmoid"}
        n = self.network
        return {"kind": "neat", "n_in": n.n_in, "n_out": n.n_out, "max_nodes": n.max_nodes,
                "activations": "act codes: 0 identity, 1 sigmoid(5 z), 2 tanh(2.5 z), 3 relu (neat-python's)"}

    def reference_actions(self, observations: np.ndarray) -> np.ndarray:
        """Our actions for observations (B, obs_size): the rollout's own network and output map, (B, action_size)."""
        x = jnp.asarray(observations, jnp.float32).T[:, None, :]  # (obs_size, P=1, E=B)
        return np.asarray(_actions(self.task, self.network, self.params, x)[:, 0, :].T)


@partial(jax.jit, static_argnums=(0, 1))
def _actions(task, network, params, x):
    return outputs_to_action(task, network.apply(params, x))


def load_run(run_dir: str | Path) -> RunController:
    """The run's controller; a clear one-line error for what the export cannot carry."""
    kind = controller_meta(run_dir).get("kind", "mlp")
    if kind not in KINDS:
        raise UserError(f"{run_dir}: exporting {kind!r} controllers is not supported (MLP and NEAT controllers only)")
    meta, task, network, params = controller_from_run(run_dir)
    if isinstance(network, MLP) and network.output != "sigmoid":
        raise UserError(f"{run_dir}: an MLP with {network.output!r} outputs cannot be exported (sigmoid outputs only)")
    if task.mode == "cartesian" and task.residual and task.residual_base not in BASES:
        raise UserError(f"{run_dir}: a residual on the {task.residual_base!r} base (protocol {meta.get('protocol')!r}) "
                        f"cannot be exported: the export has the {' and '.join(BASES)} bases only")
    untwinned = [f.name for f in dataclasses.fields(task) if f.name != "arm" and f.name not in TWIN_FIELDS
                 and getattr(task, f.name) != f.default]
    if untwinned:
        raise UserError(f"{run_dir}: a task with {', '.join(untwinned)} set (protocol {meta.get('protocol')!r}) cannot be "
                        "exported yet: the export's task step has no NumPy twin of it (scenes: see neuroarm.export.kit)")
    if task.safety_margin and "cylinder" in dict(task.scene_slots):
        raise UserError(f"{run_dir}: a safety filter among cylinders (protocol {meta.get('protocol')!r}) cannot be "
                        "exported yet: the cylinder's clearance ends a golden-section search whose flat minimum "
                        "rounding moves, so the NumPy twin's barrier gradient is not the simulator's")
    blocks = unexportable(task.inputs)
    if blocks:  # an input the standalone observe() cannot assemble (tasks.inputs: export = None)
        raise UserError(f"{run_dir}: a controller reading {', '.join(blocks)} (protocol {meta.get('protocol')!r}) "
                        "cannot be exported: the export has no source for that input")
    return RunController(meta, task, network, params, Path(run_dir))


def write_file(path: Path, data: bytes) -> None:
    """Atomic write, with the mode of any file the user creates (0666 less the umask)."""
    atomic_write_bytes(path, data)


def action_map(task: ReachTask) -> dict[str, list[float]]:
    """``a, b, c, d`` (each (action_size,)): the rollout's output map is ``((y a) - b) c + d`` with
    these float32 numbers, operation for operation (``ActionAdapter.from_unit``): ``(2 y - 1) max``
    for deltas and displacements, ``y`` for the stop value, ``y (upper - lower) + lower`` for angles."""
    n = task.action_size
    if task.mode == "absolute":
        idx = list(task.arm.active_indices)
        lo = np.asarray([task.arm.lower[i] for i in idx], np.float32)
        hi = np.asarray([task.arm.upper[i] for i in idx], np.float32)
        a, b, c, d = np.ones(n), np.zeros(n), hi - lo, lo
    else:
        scale = task.max_delta if task.mode == "delta" else task.max_cartesian
        a, b, c, d = [2.0] * (n - 1) + [1.0], [1.0] * (n - 1) + [0.0], [scale] * (n - 1) + [1.0], np.zeros(n)
    return {k: np.asarray(v, np.float32).tolist() for k, v in zip("abcd", (a, b, c, d))}


def _action_blocks(task: ReachTask) -> list[dict]:
    n = task.arm.n_active
    stop = {"name": "stop", "size": 1, "units": "1",
            "meaning": f"in (0, 1): end the episode when > {task.stop_threshold} (that step is not applied)"
                       + ("; ignored: every episode runs all its steps" if task.run_full else "")}
    if task.mode == "absolute":
        return [{"name": "angles", "size": n, "units": "rad", "meaning": "active joint angles, within the limits"}]
    if task.mode == "cartesian":
        if task.residual and task.residual_base == "resolving-ik":
            meaning = (f"tool x, y, z, each within +-{task.max_cartesian:.6g} m; turned into a joint step by damped "
                       f"least squares on the tool Jacobian and added to the re-solving IK's joint step ({RESOLVING_IK.iters} damped-"
                       f"least-squares iterations from the current pose toward the target, the move to that solution "
                       f"within +-{task.max_delta:.6g} rad a joint); the sum scaled to at most {task.max_delta:.6g} rad "
                       f"a joint")
        else:
            base = (f"; added to a {task.residual_base} step of at most {task.max_cartesian:.6g} m toward the target"
                    if task.residual else "")
            if task.residual and task.residual_base == "straight-clear":
                reach, gain, _ = STRAIGHT_CLEAR
                base += (f", and in the tool Jacobian's null space a link motion up the links' clearance field (balls "
                         f"along each link within {reach:.6g} m of a surface, up to {gain:.6g} x {task.max_delta:.6g} rad "
                         f"at the safety margin)")
            meaning = (f"tool x, y, z, each within +-{task.max_cartesian:.6g} m{base}; joint step by damped least "
                       f"squares on the tool Jacobian, scaled to at most {task.max_delta:.6g} rad a joint")
        return [{"name": "displacement", "size": 3, "units": "m", "meaning": meaning}, stop]
    return [{"name": "deltas", "size": n, "units": "rad",
             "meaning": f"change of each active joint, within +-{task.max_delta:.6g} rad; add, then clip to the limits"},
            stop]


def io_layout(rc: RunController) -> dict:
    """The ``io.json`` of an export: sizes, blocks with units, action map, arm, task, safety filter."""
    task, meta = rc.task, rc.meta
    idx = list(task.arm.active_indices)
    return {
        "protocol": meta.get("protocol"), "arm": task.arm.name, "mode": task.mode, "kind": rc.kind,
        "network": rc.network_info(),
        "observation_size": task.obs_size, "action_size": task.action_size,
        "observation": export_layout(task),
        "action": _action_blocks(task), "action_map": action_map(task),
        "stop_threshold": None if task.mode == "absolute" else task.stop_threshold,
        "max_delta_rad": task.max_delta, "n_steps": task.n_steps,
        "active_joints": [i + 1 for i in idx],
        "joint_lower_rad": [task.arm.lower[i] for i in idx], "joint_upper_rad": [task.arm.upper[i] for i in idx],
        "start_pose_rad": list(task.start_pose),
        "scene": scene_layout(task),
        "obstacles": {"count": task.n_obstacles, "layout": "spheres (K, 4): x, y, z, radius, m, in the arm's base "
                      "frame" + ("; each moves by a velocity (K, 3) m per step" if task.moving_obstacles else ""),
                      "link_radius_m": task.link_radius},
        "safety_filter": None if not task.safety_margin else {
            "margin_m": task.safety_margin, "rate": SAFETY_RATE, "collision_substeps": task.collision_substeps,
            "retries": task.filter_retries, "slide": task.filter_slide, "links": task.filter_links,
            "meaning": "the step changes least so that the linearised clearance keeps c' + g.dq >= c - rate (c - "
                       "margin); with `slide` > 0 a step so cut (dq != asked) has its part orthogonal to g scaled by k = "
                       "min(`slide`, max|asked| / max|dq|, min_j (max|asked| - sign(o_j) a_j) / |o_j|), at least 1 "
                       "(a: the part along g, kept; o: the part orthogonal to g; no joint then passes the asked "
                       "step's largest joint); with `links` > 0 the step (scaled to max_delta) is then moved toward the least "
                       "change for which every link's own constraint g_m.dq >= -rate (c_m - margin) holds (one per "
                       "link's least clearance, the floor, self-collision; rows with |g_m|^2 < 1e-8 skipped), by "
                       "`links` sweeps of Hildreth's method, and scaled to max_delta again; a step the collision check still flags is "
                       "halved up to `retries` times, and the longest part it passes is taken; one it never passes is "
                       "held"},
        "units": {"length": "m", "angle": "rad"},
        "arm_model": arm_dict(task.arm),
        "task": task_to_dict(task),
    }


def scene_layout(task: ReachTask) -> dict | None:
    """io.json ``scene``: what a controller of a task with a scene takes besides the spheres (None: nothing)."""
    if not has_scene(task):
        return None
    slots = dict(task.scene_slots)
    return {"slots": slots, "floor_z_m": task.floor_z, "self_collision": bool(task.self_collision),
            "format": "a list of primitives per episode, each {\"kind\": KIND, parameters}, as a scenario file row's "
                      "\"obstacles\" (neuroarm targets --scene): metres in the arm's base frame; at most the slots' "
                      "count of each kind",
            "parameters": {k: list(PARAMETERS[k]) for k in slots},
            "collision_kinds": {"1": "obstacle (a sphere or primitive)", "2": "floor", "3": "self (two links)"},
            "links": "capsules: link_radii, link_extensions, link_offsets, extra_capsules and self_exclude of arm_model, "
                     "else link_radius"}


def us_per_call(fn, *args, seconds: float = 0.2, repeats: int = 5) -> float:
    """Microseconds per ``fn(*args)``: the best of ``repeats`` means over as many calls as fit in
    ``seconds`` (at least 3 calls each)."""
    fn(*args)  # warm-up (lazy initialisation, caches)
    best = float("inf")
    for _ in range(repeats):
        calls, t0 = 0, time.perf_counter()
        while calls < 3 or time.perf_counter() - t0 < seconds:
            fn(*args)
            calls += 1
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


@dataclasses.dataclass(frozen=True)
class ExportResult:
    """What ``neuroarm export`` wrote and measured."""

    format: str
    path: Path  # the export directory
    files: tuple[Path, ...]  # the files a deployment needs
    n_bytes: int  # their total size
    us_per_step: float  # microseconds per network call: one observation in, one action out, CPU
    max_abs_error: float  # largest |action - neuroarm action| on the check observations
    n_checked: int
    replay: object | None = None  # --check: the episodes replayed (neuroarm.export.replay.Replay)


def check_and_time(fmt: str, path: Path, files: list[Path], rc: RunController, act) -> ExportResult:
    """Compare ``act`` with our actions on ``N_CHECK`` random observations, then time it on one."""
    obs = random_observations(rc.task, np.random.default_rng(0), N_CHECK)
    err = float(np.abs(np.asarray(act(obs)) - rc.reference_actions(obs)).max())
    if not err <= TOLERANCE:
        raise RuntimeError(f"{fmt} export differs from neuroarm's actions by {err:.3g} > {TOLERANCE:g}")
    us = us_per_call(act, obs[:1])
    return ExportResult(fmt, path, tuple(files), sum(f.stat().st_size for f in files), us, err, N_CHECK)
