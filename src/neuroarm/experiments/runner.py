"""The generation loop: jitted chunks of ask -> rollout -> tell, checkpoints, metrics, outputs.

Run directory: ``config.yaml``, ``metrics.jsonl`` (one line per generation), ``checkpoint.pkl``,
``controller.npz`` + ``controller.json`` (best network), ``evaluation.npz`` (per-target test
results) and ``summary.json``. The chunk schedule depends on the config only, so a resumed run
replays exactly the computation of an uninterrupted one.
"""

from __future__ import annotations

import inspect
import io
import json
import math
import shutil
import time
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from neuroarm.errors import UserError
from neuroarm.evaluate import episode_metrics, rollout
from neuroarm.experiments.checkpoint import atomic_write_bytes, load_checkpoint, save_checkpoint
from neuroarm.experiments.config import UNBOUNDED_EVALS, EvolveConfig
from neuroarm.experiments.controller_io import save_controller
from neuroarm.experiments.minimize import generation_step
from neuroarm.experiments.objectives import make_objective
from neuroarm.experiments.progress import RunProgress, unit_for
from neuroarm.experiments.setup import Setup, build

CHECKPOINT = "checkpoint.pkl"


def _make_chunk(setup: Setup, total_gens: int):
    """Jitted ``(carry, first_gen, length) -> (carry, per-generation metrics)``.

    Generations at or past ``total_gens`` are skipped, so every chunk has the same length and
    compiles once (the last, partial chunk included).
    """
    opt, params = setup.optimizer, setup.opt_params
    objective, extras = make_objective(setup, opt.popsize)
    generation = generation_step(opt, params, objective, extras)  # cost: mean final distance (m), or the imitation MSE

    def skip(carry):
        _, shapes = jax.eval_shape(generation, carry)
        return carry, jax.tree.map(lambda s: jnp.full(s.shape, jnp.nan, s.dtype), shapes)

    def maybe_generation(carry, g):
        carry, stats = jax.lax.cond(g < total_gens, generation, skip, carry)
        return carry, {**stats, "best_so_far": carry[3]}

    @partial(jax.jit, static_argnums=2)
    def chunk(carry, first_gen, length: int):
        return jax.lax.scan(maybe_generation, carry, first_gen + jnp.arange(length))

    return chunk


def _initial_carry(setup: Setup, seed: int):
    key = jax.random.PRNGKey(seed)
    key, k_init = jax.random.split(key)
    opt = setup.optimizer
    if setup.x0 is None:
        state = opt.init(k_init, setup.opt_params)
    elif "inject" in inspect.signature(opt.init).parameters:  # seeded CMA-ES: mean + injection
        state = opt.init(k_init, setup.opt_params, x0=jnp.asarray(setup.x0), inject=True)
    else:
        state = opt.init(k_init, setup.opt_params, x0=jnp.asarray(setup.x0))
    x0 = opt.mean(state)
    return (key, state, x0, jnp.asarray(jnp.inf, jnp.float32))


def _resolved(setup: Setup) -> dict:
    """What the protocol defaults resolved to, recorded beside the config for readers."""
    if setup.optimizer is None:  # NEAT: topology evolves
        net = {"network": "neat", "n_inputs": setup.task.obs_size, "n_outputs": setup.task.action_size}
    else:
        net = {"network_sizes": list(setup.mlp.sizes), "n_params": setup.mlp.n_params, "popsize": setup.optimizer.popsize}
    return {"arm": setup.arm.name, **net, "n_steps": setup.task.n_steps, "inputs": list(setup.task.inputs),
            "n_train_targets": len(setup.train_targets), "n_test_targets": len(setup.test_targets)}


def _prepare_dir(out: Path, config: EvolveConfig, setup: Setup, resume: bool, overwrite: bool) -> dict | None:
    """Create/validate the run directory; returns the checkpoint to resume from, if any."""
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a directory")
    ckpt_path = out / CHECKPOINT
    if resume and ckpt_path.exists():
        ckpt = load_checkpoint(ckpt_path)
        saved, now = saved_config(ckpt), config.model_dump(mode="json")
        if saved != now:
            diff = [k for k in now if saved.get(k) != now[k]]
            raise UserError(f"{out}: --resume with a different config (field {diff[0]!r}: "
                            f"{saved.get(diff[0])!r} in the run, {getattr(config, diff[0])!r} now)")
        check_resolved_unchanged(out, _resolved(setup))
        return ckpt
    if out.exists() and any(out.iterdir()) and not (resume or overwrite):
        raise UserError(f"{out}: run directory exists; pass --resume to continue it or --overwrite to replace it")
    if overwrite and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump({**config.model_dump(mode="json"), "resolved": _resolved(setup)},
                                                    sort_keys=False))
    (out / "metrics.jsonl").write_text("")
    return None


def check_resolved_unchanged(out: Path, now: dict) -> None:
    """Refuse to resume a run whose protocol now resolves differently (e.g. its inputs changed units
    in a later version): the checkpointed search would continue on other observations."""
    path = out / "config.yaml"
    saved = (yaml.safe_load(path.read_text()) or {}).get("resolved") if path.is_file() else None
    if not saved:
        return
    diff = [k for k in now if k in saved and saved[k] != now[k]]
    if diff:
        raise UserError(f"{out}: --resume, but the protocol now resolves differently ({diff[0]!r}: {saved[diff[0]]!r} "
                        f"in the run, {now[diff[0]]!r} now); start a new run directory")


def saved_config(ckpt: dict) -> dict:
    """A checkpoint's config, with the defaults of fields added since it was written (``minutes``)."""
    defaults = {k: f.get_default(call_default_factory=True) for k, f in EvolveConfig.model_fields.items()
                if not f.is_required()}
    return {**defaults, **ckpt["config"]}


def time_budget_s(config: EvolveConfig) -> float | None:
    """The run's wall-clock budget in seconds (``--minutes``), or ``None``."""
    return None if config.minutes is None else 60.0 * config.minutes


def progress_total(config: EvolveConfig, total_evals: int) -> int | None:
    """The progress bar's total: ``None`` (no bar length, no ETA) for a run limited by time alone."""
    return None if config.evals == UNBOUNDED_EVALS else total_evals


def _truncate_metrics(path: Path, generations: int) -> None:
    """Drop metric lines written after the checkpoint we resume from (a killed chunk)."""
    lines = path.read_text().splitlines()[:generations] if path.exists() else []
    path.write_text("".join(line + "\n" for line in lines))


def run_evolution(config: EvolveConfig, out: str | Path, resume: bool = False, overwrite: bool = False,
                  progress: bool = True) -> dict:
    """Run (or resume) one evolution; returns the summary written to ``summary.json``."""
    if config.algo == "neat":
        from neuroarm.experiments.neat_runner import run_neat

        return run_neat(config, out, resume=resume, overwrite=overwrite, progress=progress)
    t0 = time.perf_counter()  # wall_s covers everything: setup, compilation, loop, final evaluation
    out = Path(out)
    setup = build(config)
    ckpt = _prepare_dir(out, config, setup, resume, overwrite)
    total_gens = math.ceil(config.evals / setup.optimizer.popsize)
    if ckpt:
        treedef = jax.tree.structure(_initial_carry(setup, config.seed))
        carry = jax.tree.unflatten(treedef, [jnp.asarray(x) for x in jax.tree.leaves(ckpt["carry"])])
        state = (ckpt["generation"], carry)
        wall_before = ckpt["wall_s"]
        _truncate_metrics(out / "metrics.jsonl", ckpt["generation"])
    else:
        state, wall_before = (0, _initial_carry(setup, config.seed)), 0.0
    gen, carry = _loop(setup, config, out, state, total_gens, progress, lambda: wall_before + time.perf_counter() - t0)
    return _finish(setup, config, out, carry, gen * setup.optimizer.popsize, lambda: wall_before + time.perf_counter() - t0)


def _loop(setup: Setup, config: EvolveConfig, out: Path, state, total_gens: int, progress: bool, wall):
    """Run chunks from ``state = (generation, carry)`` to ``total_gens``, or until ``wall()`` reaches
    the time budget (checked after each chunk, so at least one runs); checkpoint every few seconds,
    at the end, and on KeyboardInterrupt (SIGTERM is mapped to it by the CLI)."""
    lam = setup.optimizer.popsize
    chunk_gens = max(1, config.chunk_evals // lam)
    chunk = _make_chunk(setup, total_gens)
    cfg = config.model_dump(mode="json")

    def checkpoint(committed):
        save_checkpoint(out / CHECKPOINT, generation=committed[0], carry=committed[1], wall_s=wall(), config=cfg)

    last_ckpt = time.perf_counter()
    unit = unit_for(setup.protocol.objective)
    budget = time_budget_s(config)
    with RunProgress(progress_total(config, total_gens * lam), state[0] * lam, enabled=progress,
                     label=f"{config.protocol} {config.algo}", unit=unit) as bar, \
            (out / "metrics.jsonl").open("a") as metrics_fh:
        try:
            # a resumed run whose time was already spent stops at once: its checkpoint is this state
            out_of_time = budget is not None and state[0] > 0 and wall() >= budget
            while state[0] < total_gens and not out_of_time:
                gen = state[0]
                length = min(chunk_gens, total_gens - gen)
                wall_start = wall()
                new_carry, stats = chunk(state[1], jnp.int32(gen), chunk_gens)
                stats = {k: np.asarray(v) for k, v in stats.items()}
                wall_end = wall()
                for k in range(length):
                    line = {"generation": gen + k + 1, "evals": (gen + k + 1) * lam,
                            **{name: float(v[k]) for name, v in stats.items()},
                            "wall_s": round(wall_start + (wall_end - wall_start) * (k + 1) / length, 4)}
                    metrics_fh.write(json.dumps(line) + "\n")
                metrics_fh.flush()
                state = (gen + length, new_carry)  # one store: generation and carry stay consistent
                bar.update(state[0] * lam, float(stats["best_so_far"][length - 1]))
                out_of_time = budget is not None and wall() >= budget
                if time.perf_counter() - last_ckpt >= config.checkpoint_every_s or state[0] == total_gens or out_of_time:
                    checkpoint(state)
                    last_ckpt = time.perf_counter()
        except KeyboardInterrupt:
            metrics_fh.flush()
            checkpoint(state)
            raise RunInterrupted(out, state[0]) from None
    return state


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped; its checkpoint holds every finished generation."""

    def __init__(self, out: Path, generation: int) -> None:
        super().__init__(f"interrupted at generation {generation}; continue with --resume --out {out}")


def _finish(setup: Setup, config: EvolveConfig, out: Path, carry, evals: int, wall) -> dict:
    """Evaluate the best network on the training and test sets; write controller and summary."""
    best_x, best_cost = np.asarray(carry[2]), float(carry[3])
    save_controller(out, setup, best_x)
    lam = setup.optimizer.popsize
    return write_summary(setup, config, out, setup.mlp, jnp.asarray(best_x)[None], best_cost, wall,
                         {"evals": int(evals), "generations": int(evals // lam), "popsize": lam,
                          "n_params": setup.mlp.n_params, **budget_fields(config, evals)})


def budget_fields(config: EvolveConfig, evals: int) -> dict:
    """Summary fields of the budget: ``minutes`` (or null) and what ended the run (``evals`` or ``minutes``)."""
    return {"minutes": config.minutes, "stopped_by": "evals" if evals >= config.evals else "minutes"}


def write_summary(setup: Setup, config: EvolveConfig, out: Path, controller, params, best_cost: float, wall,
                  extra: dict) -> dict:
    """Roll the best controller (``params`` with a population axis of 1) out on the training and
    test sets; write ``evaluation.npz`` and ``summary.json``."""
    train = rollout(setup.task, controller, params, jnp.asarray(setup.train_targets, jnp.float32), **setup.split("train"))
    test = rollout(setup.task, controller, params, jnp.asarray(setup.test_targets, jnp.float32), **setup.split("test"))
    test_d = np.asarray(test.final_distance[0])
    buf = io.BytesIO()
    np.savez(buf, test_targets=setup.test_targets, test_final_distance=test_d,
             test_path_length=np.asarray(test.path_length[0]), test_steps=np.asarray(test.steps[0]),
             test_collided=np.asarray(test.collided[0]), train_final_distance=np.asarray(train.final_distance[0]),
             **({"test_obstacles": setup.test_obstacles} if setup.test_obstacles is not None else {}),
             **({"test_starts": setup.test_starts} if setup.test_starts is not None else {}))
    atomic_write_bytes(out / "evaluation.npz", buf.getvalue())
    train_m, test_m = episode_metrics(train), episode_metrics(test)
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
