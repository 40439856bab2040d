"""Pick-and-place pipeline (thesis §3.3, §5.6): movement network -> data set -> supervisor -> 1000 episodes.

``neuroarm evolve --protocol thesis-pickplace --out DIR`` runs the stages one by one, each
written to DIR as it finishes, so a killed pipeline continues (``--resume``) at the stage it was in:

- ``movement/``: a reach run of the movement protocol (or ``movement_run``, an existing one);
- ``dataset.npz``: (state, sub-task) pairs of scripted episodes, training and unseen test pairs;
- ``supervisor/``: ``supervisor.npz`` (weights), ``metrics.jsonl``, ``summary.json``;
- ``evaluation.json`` / ``summary.json``: the pick-and-place episodes and their outcomes.

``thesis-pickplace-anystart`` (beyond the thesis) moves with a network evolved from random start
poses and does not return to the start pose after grasping; ``supervisor: success`` evolves the
supervisor on whole episodes instead of labelled pairs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import time
import zipfile
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from neuroarm.arms import PRESETS
from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.claim import claim
from neuroarm.experiments.config import make_config
from neuroarm.experiments.minimize import minimize
from neuroarm.experiments.protocol_table import PIPELINES
from neuroarm.experiments.runner import run_evolution
from neuroarm.experiments.supervisor import (SUPERVISOR, accuracy, evaluate_supervisor, label_cost, mover_from_run,
                                             sample_episodes, scripted_dataset, success_cost)
from neuroarm.seeds import MAX_SEED
from neuroarm.tasks.pick_place import PickPlace


class PickPlaceConfig(BaseModel):
    """One pick-and-place pipeline; every field is written to ``config.json``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    pipeline: str = Field("thesis-pickplace", description="thesis-pickplace | thesis-pickplace-anystart")
    movement_protocol: str = Field("thesis-multistep", description="reach protocol of the movement network")
    movement_evals: int | None = Field(500_000, ge=1, description="movement budget (None: the protocol's default)")
    movement_run: str | None = Field(None, description="existing movement run directory (skips training it)")
    return_to_start: bool = Field(True, description="the arm returns to the start pose after grasping (thesis)")
    supervisor: Literal["labels", "success"] = Field("labels", description="fit to scripted pairs, or on episode success")
    supervisor_evals: int = Field(400_000, ge=1, description="supervisor budget (thesis 400k)")
    n_dataset_episodes: int = Field(5000, ge=1, description="scripted training episodes (4 pairs each)")
    n_test_episodes: int = Field(1000, ge=1, description="scripted episodes of unseen test pairs")
    n_success_episodes: int = Field(500, ge=1, description="episodes scoring each supervisor (supervisor: success)")
    n_eval_episodes: int = Field(1000, ge=1, description="pick-and-place episodes of the final evaluation")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="seed of every stage (episodes use fixed offsets of it)")

    @classmethod
    def for_pipeline(cls, name: str, **fields) -> "PickPlaceConfig":
        if name not in PIPELINES:
            raise UserError(f"unknown pick-and-place protocol {name!r}; available: {', '.join(PIPELINES)}")
        base = {k: v for k, v in PIPELINES[name].items() if k != "description"}
        try:
            return cls(pipeline=name, **{**base, **{k: v for k, v in fields.items() if v is not None}})
        except ValidationError as exc:
            err = exc.errors()[0]
            raise UserError(f"field {'.'.join(map(str, err['loc']))!r}: {err['msg']}") from None


@contextlib.contextmanager
def _stage_file(path: Path):
    """Read a stage's file of a resumed pipeline: damage is a user error naming it, not a crash."""
    try:
        yield
    except UserError:
        raise
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise UserError(f"{path} is corrupt: {type(exc).__name__}: {exc}; start again with --overwrite") from None


def _write_json(path: Path, data: dict) -> None:
    atomic_write_bytes(path, (json.dumps(data, indent=2) + "\n").encode())


def _movement(cfg: PickPlaceConfig, out: Path, progress: bool) -> Path:
    """Stage 1: the movement network's run directory (trained here unless given)."""
    if cfg.movement_run:
        return Path(cfg.movement_run)
    run = out / "movement"
    if (run / "summary.json").exists():
        return run
    fields = {"protocol": cfg.movement_protocol, "seed": cfg.seed}
    if cfg.movement_evals is not None:
        fields["evals"] = cfg.movement_evals
    run_evolution(make_config(fields), run, resume=run.exists(), progress=progress)
    return run


def world(cfg: PickPlaceConfig, movement_run: Path):
    """The :class:`PickPlace` world with the movement run's network as its move routine."""
    mover = mover_from_run(movement_run)
    arm = mover.task.arm
    if arm.gripper is None:  # controller.json records the chain only: the gripper comes from the preset
        arm = dataclasses.replace(arm, gripper=getattr(PRESETS.get(arm.name), "gripper", None))
        if arm.gripper is None:
            raise UserError(f"{movement_run}: arm {arm.name!r} has no gripper (pick-and-place needs thesis6's)")
    return PickPlace(arm, mover.task.start_pose, mover, return_to_start=cfg.return_to_start)


def _dataset(cfg: PickPlaceConfig, pp, out: Path) -> dict[str, np.ndarray]:
    """Stage 2: scripted training and unseen test pairs (thesis: 20,000 and 4000)."""
    path = out / "dataset.npz"
    if path.exists():
        with _stage_file(path):
            with np.load(path, allow_pickle=False) as d:
                return {k: d[k] for k in d.files}
    train = scripted_dataset(pp, cfg.n_dataset_episodes, cfg.seed + 10)
    test = scripted_dataset(pp, cfg.n_test_episodes, cfg.seed + 20)
    data = {"train_x": train["x"], "train_y": train["y"], "train_outcome": train["outcome"],
            "test_x": test["x"], "test_y": test["y"], "test_outcome": test["outcome"]}
    buf = io.BytesIO()
    np.savez(buf, **data)
    atomic_write_bytes(path, buf.getvalue())
    return data


def _supervisor(cfg: PickPlaceConfig, pp, data: dict, out: Path, progress: bool) -> tuple[np.ndarray, dict]:
    """Stage 3: evolve the supervisor by CMA-ES (on the labelled pairs, or on episode success)."""
    run = out / "supervisor"
    if (run / "summary.json").exists():
        with _stage_file(run / "supervisor.npz"):
            with np.load(run / "supervisor.npz", allow_pickle=False) as d:
                return d["theta"], json.loads((run / "summary.json").read_text())
    if cfg.supervisor == "labels":
        cost, unit = label_cost(SUPERVISOR, data["train_x"], data["train_y"]), "MSE"
    else:
        obj, target = sample_episodes(np.random.default_rng(cfg.seed + 30), cfg.n_success_episodes)
        cost, unit = success_cost(pp, SUPERVISOR, obj, target), "failure rate"
    res = minimize(cost, SUPERVISOR.n_params, cfg.supervisor_evals, cfg.seed, progress=progress,
                   label=f"supervisor ({cfg.supervisor})", unit=unit)
    run.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, theta=res.best_x, sizes=np.asarray(SUPERVISOR.sizes))
    atomic_write_bytes(run / "supervisor.npz", buf.getvalue())
    atomic_write_bytes(run / "metrics.jsonl", "".join(json.dumps(h) + "\n" for h in res.history).encode())
    summary = {"objective": cfg.supervisor, "cost_unit": unit, "best_cost": res.best_cost, "evals": res.evals,
               "network_sizes": list(SUPERVISOR.sizes), "output_activation": "softmax", "wall_s": round(res.wall_s, 2),
               "train_accuracy": accuracy(SUPERVISOR, res.best_x, data["train_x"], data["train_y"]),
               "test_accuracy": accuracy(SUPERVISOR, res.best_x, data["test_x"], data["test_y"]),
               "n_train_pairs": int(len(data["train_y"])), "n_test_pairs": int(len(data["test_y"]))}
    _write_json(run / "summary.json", summary)
    return res.best_x, summary


def run_pick_place(cfg: PickPlaceConfig, out: str | Path, overwrite: bool = False, progress: bool = True,
                   resume: bool = False) -> dict:
    """Run the pipeline, or continue it at the stage it stopped in (``resume``: an existing
    pipeline directory is refused without it, as ``evolve`` refuses a run); returns the summary
    written to ``summary.json``."""
    t0 = time.perf_counter()
    now = cfg.model_dump(mode="json")
    with claim(out, "pick-place", resume=resume, overwrite=overwrite) as run:
        saved = run.path / "config.json"
        with _stage_file(saved):
            differs = run.existing and saved.exists() and json.loads(saved.read_text()) != now
        if differs:
            raise UserError(f"{out}: holds a pick-and-place run with another config; pass --overwrite to replace it")
        _write_json(saved, now)
        if (run.path / "summary.json").exists() and (run.path / "episodes.npz").exists():  # finished: every stage is on disk
            return json.loads((run.path / "summary.json").read_text())
        _movement(cfg, run.path, progress)
        run.commit()  # the first stage is on disk: only now does it replace an old pipeline (--overwrite)
        movement = Path(cfg.movement_run) if cfg.movement_run else run.path / "movement"
        return _stages(cfg, run.path, movement, progress, t0)


def _stages(cfg: PickPlaceConfig, out: Path, movement: Path, progress: bool, t0: float) -> dict:
    """Stages 2-4 after the movement network: data set, supervisor, the evaluation episodes."""
    pp = world(cfg, movement)
    data = _dataset(cfg, pp, out)
    theta, sup = _supervisor(cfg, pp, data, out, progress)
    ev = evaluate_supervisor(pp, theta, cfg.n_eval_episodes, cfg.seed + 40)
    episodes = ev.pop("episodes")
    buf = io.BytesIO()
    np.savez(buf, **episodes)
    atomic_write_bytes(out / "episodes.npz", buf.getvalue())
    move = json.loads((movement / "summary.json").read_text())
    summary = {"pipeline": cfg.pipeline, "movement_run": str(movement),
               "movement_test_mean_distance_m": move["test_mean_distance_m"],
               "scripted_success": int((data["test_outcome"] == 0).sum()), "scripted_episodes": int(len(data["test_outcome"])),
               "supervisor": sup, "evaluation": ev, "wall_s": round(time.perf_counter() - t0, 2)}
    _write_json(out / "summary.json", summary)
    return summary
