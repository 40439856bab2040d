"""The generation loop of every run: setup -> search -> run directory.

One loop for every algorithm: the optimizer's family picks the search
(:mod:`neuroarm.experiments.search`): jitted ask/tell chunks for vector optimizers, neat-python
generations for NEAT. The loop writes one ``metrics.jsonl`` line per generation, checkpoints
every ``checkpoint_every_s`` seconds, at the end and on KeyboardInterrupt (SIGTERM is mapped to
it by the CLI), stops at the evaluation or the time budget, and summarises the best network
(:mod:`neuroarm.experiments.rundir`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from neuroarm import interrupts
from neuroarm.experiments.claim import RunDir, claim
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.neat_search import GenomeSearch
from neuroarm.experiments.pacing import Pacer, Timings, report_reserve
from neuroarm.experiments.progress import RunProgress, unit_for
from neuroarm.experiments.rundir import (CHECKPOINT, LEGACY_FILES, METRICS, RunInterrupted, budget_fields, prepare_dir,
                                         final_rollouts, progress_total, resolved, restore, time_budget_s,
                                         truncate_metrics, write_checkpoint, write_summary)
from neuroarm.experiments.search import Search
from neuroarm.experiments.setup import build
from neuroarm.experiments.tblog import EventLog
from neuroarm.experiments.vector_search import VectorSearch

SEARCHES: dict[str, type[Search]] = {"vector": VectorSearch, "genome": GenomeSearch}  # by optimizer family


def run_evolution(config: EvolveConfig, out: str | Path, resume: bool = False, overwrite: bool = False,
                  progress: bool = True, config_file: str | Path | None = None, started: float | None = None,
                  report_after: bool = False) -> dict:
    """Run (or resume) one evolution; returns the summary written to ``summary.json``.
    ``config_file``: the experiment file ``config`` was read from (its hash is recorded and checked on resume).
    A ``--minutes`` budget covers the whole command: ``started`` is its ``time.perf_counter()`` at
    start (default: now), ``report_after`` that a report follows, whose time is kept free too."""
    t0 = time.perf_counter()  # wall_s covers everything: setup, compilation, loop, final evaluation
    lead = 0.0 if started is None else max(0.0, t0 - started)  # the command's time before this call
    out = Path(out)
    setup = build(config)
    search = SEARCHES[setup.optimizer.family](setup, config)
    with claim(out, "evolve", resume=resume, overwrite=overwrite, legacy=LEGACY_FILES) as run:
        ckpt = prepare_dir(run, config, resolved(setup, search.network()), config_file)
        if setup.scene is not None and not ckpt:  # a new run: the scene and its scenarios beside it (evaluate
            setup.scene.write(run.path, setup.arm)  # reads them); a resumed one has them (resolved: the same digest)
        generation, wall_before = 0, 0.0
        if ckpt:
            restore(search, ckpt, run.path / CHECKPOINT)
            generation, wall_before = ckpt["generation"], ckpt["wall_s"]
            truncate_metrics(run.path / METRICS, generation)

        def wall() -> float:
            return wall_before + time.perf_counter() - t0

        with RunProgress(progress_total(config, search.generations * search.popsize), generation * search.popsize,
                         enabled=progress, label=f"{config.protocol} {config.algo}",
                         unit=unit_for(setup.protocol.objective)) as bar:
            pace = Pacer(getattr(search, "chunk_gens", 1),
                         deadline=None if time_budget_s(config) is None else time_budget_s(config) - lead)
            generation = _loop(search, config, run, generation, bar, pace, wall, report_after)
            bar.phase("test set", pace.reserve_eval if pace.deadline is not None else None)
            return _finish(search, config, run.path, generation * search.popsize, wall)


def _loop(search: Search, config: EvolveConfig, run: RunDir, generation: int, bar: RunProgress, pace: Pacer,
          wall: Callable[[], float], report_after: bool) -> int:
    """Advance ``search`` from ``generation`` to its budget, or while the time budget (``pace``'s
    deadline less what follows the loop) holds another generation (the first step always runs);
    returns the generations done. Each checkpoint commits ``run`` (an ``--overwrite`` replaces
    the old run at the first)."""
    lam, total = search.popsize, search.generations
    committed = (generation, search.snapshot())  # the state at the last generation boundary
    last_ckpt = time.perf_counter()
    with (run.path / METRICS).open("a") as metrics_fh, \
            EventLog(run.path, generation) as events:  # the same files once ``run`` commits
        try:
            # a resumed run whose time was already spent stops at once: its checkpoint is this state
            out_of_time = pace.deadline is not None and generation > 0 and (wall() >= pace.deadline
                                                                         or _ended_by_budget(run.path, generation))
            n = pace.next(wall(), total - generation)
            while generation < total and n > 0 and not out_of_time:
                wall_start = wall()
                lines = search.advance(generation, n)
                wall_end = wall()
                interrupts.check()  # a stop whose KeyboardInterrupt was swallowed (neuroarm.interrupts)
                pace.record(len(lines), wall_end - wall_start)
                for k, stats in enumerate(lines):  # a chunk's wall time is spread evenly over its generations
                    line = {"generation": generation + k + 1, "evals": (generation + k + 1) * lam, **stats,
                            "wall_s": round(wall_start + (wall_end - wall_start) * (k + 1) / len(lines), 4)}
                    metrics_fh.write(json.dumps(line) + "\n")
                    events.write(line)  # TensorBoard's scalars of the same line (experiments/tblog.py)
                metrics_fh.flush()
                events.flush()
                generation += len(lines)
                committed = (generation, search.snapshot())  # one store: generation and carry stay consistent
                if pace.steps == 1 and pace.deadline is not None:
                    bar.phase("test set")  # compiled and timed now, so the budget keeps exactly its time free
                    _reserve(search, pace, report_after)
                n = pace.next(wall(), total - generation)
                eta = pace.eta(wall(), total - generation)
                bar.update(generation * lam, lines[-1]["best_so_far"], None if eta is None else eta + pace.reserve)
                out_of_time = n == 0 and generation < total
                if time.perf_counter() - last_ckpt >= config.checkpoint_every_s or generation == total or out_of_time:
                    write_checkpoint(run.path, *committed, wall(), config)
                    run.commit()
                    last_ckpt = time.perf_counter()
        except KeyboardInterrupt:
            interrupts.clear()
            metrics_fh.flush()
            write_checkpoint(run.path, *committed, wall(), config)
            run.commit()
            raise RunInterrupted(run.out, committed[0]) from None
    return generation


def _ended_by_budget(path: Path, generation: int) -> bool:
    """Whether the run's last session stopped for time at ``generation`` (its summary says so): it
    kept its reserve for the final evaluation, so its checkpoint's wall time is below the budget."""
    try:
        summary = json.loads((path / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and summary.get("stopped_by") == "minutes" and summary.get("generations") == generation


def _reserve(search: Search, pace: Pacer, report_after: bool) -> None:
    """Set ``pace.reserve``: the final evaluation (run once now on the best network so far: the
    first run compiles it, the second is its time) and, with ``report_after``, the report."""
    best = search.best()
    t = time.perf_counter()
    final_rollouts(search.setup, best.controller, best.params)[1].final_distance.block_until_ready()
    compiled = time.perf_counter() - t
    t = time.perf_counter()
    final_rollouts(search.setup, best.controller, best.params)[1].final_distance.block_until_ready()
    pace.reserve_eval = 1.5 * (time.perf_counter() - t) + 0.5  # + controller files, evaluation.npz, summary.json
    timings = Timings.default()
    report = report_reserve(timings, search.setup.protocol.name, compiled) if report_after else 0.0
    if report_after:
        timings.put("final_eval_s", search.setup.protocol.name, compiled)  # the report's time is kept relative to it
    pace.reserve = pace.reserve_eval + report


def _finish(search: Search, config: EvolveConfig, out: Path, evals: int, wall: Callable[[], float]) -> dict:
    """Write the best network's controller files, evaluate it on the training and test sets, summarise."""
    search.save_controller(out)
    best = search.best()
    lam = search.popsize
    return write_summary(search.setup, config, out, best.controller, best.params, best.cost, wall,
                         {"evals": int(evals), "generations": int(evals // lam), "popsize": lam, **best.fields,
                          **budget_fields(config, evals)})
