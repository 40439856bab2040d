"""The run directory every evolution writes, whatever its algorithm.

``neuroarm-run.json`` (the marker, :mod:`neuroarm.experiments.claim`), ``config.yaml`` (the config
and what its protocol resolved to), ``metrics.jsonl`` (one line per generation), ``checkpoint.npz``
(generation, wall time, config and the search's carry; :mod:`neuroarm.experiments.checkpoint`),
``controller.npz`` + ``controller.json`` (written by the search), ``evaluation.npz`` (per-target
test results and the test episodes' paths) and ``summary.json``. A resumed run checks that its config and protocol still
resolve as they did, and drops the metric lines written after its checkpoint. A directory of an
older neuroarm (``checkpoint.pkl``, a pickle) is recognised as a run but its checkpoint is never
loaded.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from neuroarm.arms import PRESETS, chain_points
from neuroarm.errors import UserError
from neuroarm.evaluate import episode_metrics, rollout, rollout_trace
from neuroarm.evaluate.clearance import trace_clearances
from neuroarm.experiments.claim import RunDir
from neuroarm.experiments.checkpoint import CorruptCheckpoint, atomic_write_bytes, load_checkpoint, save_checkpoint
from neuroarm.experiments.config import UNBOUNDED_EVALS, EvolveConfig
from neuroarm.experiments.setup import Setup
from neuroarm.readers import read_yaml

CHECKPOINT = "checkpoint.npz"
LEGACY_CHECKPOINT = "checkpoint.pkl"  # format 1, a pickle: recognised, never loaded
METRICS = "metrics.jsonl"
REPORT_EPISODES = 6  # test episodes whose arm polylines evaluation.npz keeps: those `neuroarm report` draws
_chain_points = jax.jit(chain_points, static_argnums=0)  # one compilation, not one per primitive
LEGACY_FILES = (LEGACY_CHECKPOINT,)  # what marks a run of an older neuroarm (config.yaml alone is too common)


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped; its checkpoint holds every finished generation."""

    def __init__(self, out: Path, generation: int) -> None:
        super().__init__(f"interrupted at generation {generation}; continue with --resume --out {out}")


def resolved(setup: Setup, network: dict) -> dict:
    """What the protocol defaults resolved to (``network``: the search's own description), recorded
    beside the config for readers and checked on resume."""
    out = {"arm": setup.arm.name, **network, "n_steps": setup.task.n_steps, "inputs": list(setup.task.inputs),
           "n_train_targets": len(setup.train_targets), "n_test_targets": len(setup.test_targets)}
    if setup.scene is not None:  # a scene run's episodes: drawn again on resume, so they must be the same
        out.update(scene_slots=[list(k) for k in setup.task.scene_slots], scenarios_sha256=setup.scene.digest())
    return out


def prepare_dir(run: RunDir, config: EvolveConfig, now_resolved: dict, config_file: str | Path | None = None) -> dict | None:
    """Validate a continued run, or start the files of a new one; returns the checkpoint to resume from, if any.
    The content hash of every file the run read (:func:`input_files`; ``config_file``: the
    experiment file the config came from) is recorded in ``config.yaml`` (``resolved.files``)
    and checked on resume."""
    out = run.out
    now_resolved = {**now_resolved, "files": input_files(config, config_file)}
    if run.existing:
        if (run.path / CHECKPOINT).is_file():
            try:
                ckpt = load_checkpoint(run.path / CHECKPOINT)
            except CorruptCheckpoint as exc:  # object arrays are refused, not unpickled
                raise UserError(f"checkpoint {run.path / CHECKPOINT} is corrupt: {exc}; start again with --overwrite") from None
            check_same_config(out, saved_config(ckpt["config"]), config)
            check_resolved_unchanged(out, now_resolved)
            return ckpt
        if (run.path / LEGACY_CHECKPOINT).exists():
            raise UserError(f"{out}: {LEGACY_CHECKPOINT} is a checkpoint of an older neuroarm (the format changed and "
                            f"it is not loaded); start again with --overwrite")
        saved = read_yaml(run.path / "config.yaml", "config") if (run.path / "config.yaml").is_file() else None
        if saved:  # stopped before its first checkpoint: start again, with the same config only
            saved.pop("resolved", None)
            check_same_config(out, saved_config(saved), config)
    (run.path / "config.yaml").write_text(yaml.safe_dump({**config.model_dump(mode="json"), "resolved": now_resolved},
                                                         sort_keys=False))
    (run.path / METRICS).write_text("")
    return None


def check_same_config(out: Path, saved: dict, config: EvolveConfig) -> None:
    now = config.model_dump(mode="json")
    if saved != now:
        diff = [k for k in now if saved.get(k) != now[k]]
        raise UserError(f"{out}: --resume with a different config (field {diff[0]!r}: "
                        f"{saved.get(diff[0])!r} in the run, {getattr(config, diff[0])!r} now)")


def check_resolved_unchanged(out: Path, now: dict) -> None:
    """Refuse to resume a run whose protocol now resolves differently (e.g. its inputs changed units
    in a later version): the checkpointed search would continue on other observations."""
    path = out / "config.yaml"
    saved = (read_yaml(path, "config") or {}).get("resolved") if path.is_file() else None
    if not saved:
        return
    check_files_unchanged(saved.get("files", {}), now.get("files", {}))
    diff = [k for k in now if k != "files" and k in saved and saved[k] != now[k]]
    if diff:
        raise UserError(f"{out}: --resume, but the protocol now resolves differently ({diff[0]!r}: {saved[diff[0]]!r} "
                        f"in the run, {now[diff[0]]!r} now); start a new run directory")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def input_files(config: EvolveConfig, config_file: str | Path | None = None) -> dict[str, dict]:
    """``{role: {"path", "sha256"}}`` of every file a run reads: its targets or scenario files, its scene file, an
    arm file, the controller of ``seed_from`` and the experiment file (``config_file``)."""
    paths = {"train_targets": config.train_targets, "test_targets": config.test_targets, "scene": config.scene,
             "arm": config.arm if config.arm and config.arm not in PRESETS else None,
             "config": config_file}
    if config.seed_from:
        paths.update({f"seed_from/{name}": Path(config.seed_from) / name for name in ("controller.json", "controller.npz")})
    return {role: {"path": str(p), "sha256": _sha256(Path(p))} for role, p in paths.items()
            if p is not None and Path(p).is_file()}


def check_files_unchanged(saved: dict, now: dict) -> None:
    """Refuse to resume when a file the run read has changed since it started, or is gone."""
    for role, rec in saved.items():
        if role not in now and role == "config":
            continue  # resumed without --config: its fields are compared as the config
        cur = now.get(role)
        if cur is None:
            raise UserError(f"{rec['path']}: the {role} file of this run is gone; --resume needs the files it "
                            f"started with (or start a new run directory)")
        if cur["sha256"] != rec["sha256"]:
            raise UserError(f"{cur['path']}: the {role} file changed since the run started (sha256 "
                            f"{rec['sha256'][:12]}... then, {cur['sha256'][:12]}... now); restore it or start a new run directory")


def restore(search, ckpt: dict, path: Path) -> None:
    """Put the checkpoint's carry into ``search``, refusing leaves that do not fit its own state
    (count, dtype and shape; a 1-D uint8 leaf is a serialised blob of any length, NEAT's)."""
    now = [np.asarray(x) for x in jax.tree.leaves(search.snapshot())]
    saved = ckpt["carry"]

    def corrupt(reason: str) -> UserError:
        return UserError(f"checkpoint {path} is corrupt: {reason}; start again with --overwrite")

    if len(saved) != len(now):
        raise corrupt(f"{len(saved)} carry leaves, this run's search has {len(now)}")
    for i, (a, b) in enumerate(zip(saved, now)):
        blob = b.dtype == np.uint8 and b.ndim == 1 and a.ndim == 1
        if a.dtype != b.dtype or not (blob or a.shape == b.shape):
            raise corrupt(f"carry leaf {i} is {a.dtype}{list(a.shape)}, this run's search needs {b.dtype}{list(b.shape)}")
    try:
        search.restore(saved)
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
        raise corrupt(f"{type(exc).__name__}: {exc}") from None


def saved_config(saved: dict) -> dict:
    """A saved config, with the defaults of fields added since it was written (``minutes``)."""
    defaults = {k: f.get_default(call_default_factory=True) for k, f in EvolveConfig.model_fields.items()
                if not f.is_required()}
    return {**defaults, **saved}


def truncate_metrics(path: Path, generations: int) -> None:
    """Drop metric lines written after the checkpoint we resume from (a killed chunk)."""
    lines = path.read_text().splitlines()[:generations] if path.exists() else []
    path.write_text("".join(line + "\n" for line in lines))


def write_checkpoint(out: Path, generation: int, carry: Any, wall_s: float, config: EvolveConfig) -> None:
    """``checkpoint.npz`` of the state after ``generation`` generations (``carry``: the search's)."""
    save_checkpoint(out / CHECKPOINT, generation=generation, carry=carry, wall_s=wall_s,
                    config=config.model_dump(mode="json"))


def time_budget_s(config: EvolveConfig) -> float | None:
    """The run's wall-clock budget in seconds (``--minutes``), or ``None``."""
    return None if config.minutes is None else 60.0 * config.minutes


def progress_total(config: EvolveConfig, total_evals: int) -> int | None:
    """The progress bar's total: ``None`` (no bar length, no ETA) for a run limited by time alone."""
    return None if config.evals == UNBOUNDED_EVALS else total_evals


def budget_fields(config: EvolveConfig, evals: int) -> dict:
    """Summary fields of the budget: ``minutes`` (or null) and what ended the run (``evals`` or ``minutes``)."""
    return {"minutes": config.minutes, "stopped_by": "evals" if evals >= config.evals else "minutes"}


def report_index(n_test: int) -> np.ndarray:
    """The test episodes whose arm polylines a run records: the ones ``neuroarm report`` draws."""
    return np.linspace(0, n_test - 1, min(REPORT_EPISODES, n_test)).astype(int)


def final_rollouts(setup: Setup, controller, params):
    """``(train, test, test_trace, chains)``: episodes of one controller (``params`` with a
    population axis of 1), the test episodes' :class:`~neuroarm.evaluate.rollout.Trace` and the
    arm's polylines (T+1, n, points, 3) m of the test episodes :func:`report_index`: the summary's
    evaluation (also run once early under a time budget, to compile and time it). The test set is
    rolled out once, traced: its paths are what ``neuroarm report`` draws, without simulating again."""
    params = jax.tree.map(jnp.asarray, params)
    train = rollout(setup.task, controller, params, jnp.asarray(setup.train_targets, jnp.float32), **setup.split("train"))
    test, trace = rollout_trace(setup.task, controller, params, jnp.asarray(setup.test_targets, jnp.float32),
                                **setup.split("test"))
    chains = _chain_points(setup.task.arm, trace.qs[:, 0, report_index(len(setup.test_targets))])
    return train, test, trace, chains


def write_summary(setup: Setup, config: EvolveConfig, out: Path, controller, params, best_cost: float,
                  wall: Callable[[], float], extra: dict) -> dict:
    """Roll the best controller (``params`` with a population axis of 1) out on the training and
    test sets; write ``evaluation.npz`` and ``summary.json`` (``extra``: fields after the seed).
    ``evaluation.npz`` also holds the test episodes' tool paths ``test_tools`` (T+1, E, 3) m and
    joint paths ``test_qs`` (T+1, E, J) rad, and the arm's polylines ``test_chains`` (T+1, n, points,
    3) m of the n = 6 episodes ``test_chain_index`` (:func:`report_index`), all float32: what the
    report draws, without simulating again or loading the simulator."""
    train, test, trace, chains = final_rollouts(setup, controller, params)
    test_d = np.asarray(test.final_distance[0])
    buf = io.BytesIO()
    np.savez(buf, test_targets=setup.test_targets, test_final_distance=test_d,
             test_path_length=np.asarray(test.path_length[0]), test_steps=np.asarray(test.steps[0]),
             test_collided=np.asarray(test.collided[0]), train_final_distance=np.asarray(train.final_distance[0]),
             test_tools=np.asarray(trace.tools[:, 0]), test_qs=np.asarray(trace.qs[:, 0]), test_chain_index=report_index(len(test_d)),
             test_chains=np.asarray(chains),
             **({"test_obstacles": setup.test_obstacles} if setup.test_obstacles is not None else {}),
             **({"test_starts": setup.test_starts} if setup.test_starts is not None else {}))
    atomic_write_bytes(out / "evaluation.npz", buf.getvalue())
    train_m, test_m = episode_metrics(train), episode_metrics(test, clearance=trace_clearances(setup.task, trace, setup.test_world))
    summary = {
        "protocol": config.protocol, "algo": config.algo, "seed": config.seed, **extra,
        "best_train_cost": best_cost,
        "train_mean_distance_m": train_m["mean_distance_m"],
        "test_mean_distance_m": test_m["mean_distance_m"],
        "train": train_m, "test": test_m,
        "device": jax.devices()[0].platform, "n_devices": jax.device_count(),
    }
    summary["wall_s"] = round(wall(), 3)
    atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
    return summary
