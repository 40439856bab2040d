"""Run a list of evolution runs under ``DIR/runs/<name>``, resumably, with one progress bar and
an ETA for the whole list.

A run with a ``summary.json`` is finished and never redone; one with a ``checkpoint.pkl`` is
resumed; anything else in its directory is a run killed before its first checkpoint and is
started again. The ETA prices each remaining run at the seconds per evaluation measured so far
on runs of its protocol (until one has finished: the mean of all finished runs, scaled by the
ratio of step counts).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from neuroarm.errors import UserError
from neuroarm.experiments.config import make_config
from neuroarm.reproduce.stats import mean_std


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run: ``name`` (its directory), ``experiment`` (shown in progress), ``config`` (EvolveConfig
    fields; ``seed_from`` names another run of the same list, which must come earlier)."""

    name: str
    experiment: str
    config: dict


def run_dir(root: Path, name: str) -> Path:
    return Path(root) / "runs" / name


def load_summary(root: Path, name: str) -> dict | None:
    path = run_dir(root, name) / "summary.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _steps(spec: RunSpec) -> int:
    from neuroarm.experiments.protocols import get_protocol

    return get_protocol(spec.config["protocol"]).n_steps


class _Eta:
    def __init__(self) -> None:
        self.rates: dict[str, list[float]] = {}  # protocol -> s/eval of finished runs
        self.per_step: list[float] = []  # s/eval/step of every finished run

    def add(self, spec: RunSpec, seconds: float) -> None:
        rate = seconds / spec.config["evals"]
        self.rates.setdefault(spec.config["protocol"], []).append(rate)
        self.per_step.append(rate / _steps(spec))

    def seconds(self, specs: list[RunSpec]) -> float | None:
        if not self.per_step:
            return None
        fallback = sum(self.per_step) / len(self.per_step)
        total = 0.0
        for s in specs:
            rs = self.rates.get(s.config["protocol"])
            total += s.config["evals"] * (sum(rs) / len(rs) if rs else fallback * _steps(s))
        return total


def _fmt(seconds: float | None) -> str:
    if seconds is None:
        return "ETA -"
    m, s = divmod(int(seconds + 0.5), 60)
    return f"ETA {m}:{s:02d}"


def run_all(specs: list[RunSpec], root: Path, progress: bool = True) -> dict[str, dict]:
    """Run every spec not yet finished; returns ``{name: summary}`` for all of them."""
    from neuroarm.experiments.runner import run_evolution

    root = Path(root)
    summaries = {s.name: load_summary(root, s.name) for s in specs}
    todo = [s for s in specs if summaries[s.name] is None]
    eta = _Eta()
    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} runs"),
                   TimeElapsedColumn(), TextColumn("{task.fields[eta]}"), console=Console(file=sys.stderr),
                   disable=not progress)
    with bar:
        task = bar.add_task("reproduce", total=len(specs), completed=len(specs) - len(todo), eta=_fmt(None))
        for k, spec in enumerate(todo):
            bar.update(task, description=f"{spec.experiment}: {spec.name}", eta=_fmt(eta.seconds(todo[k:])))
            cfg = dict(spec.config)
            if cfg.get("seed_from"):
                cfg["seed_from"] = str(run_dir(root.resolve(), cfg["seed_from"]))  # the same however --out is spelled
            out = run_dir(root, spec.name)
            resume = (out / "checkpoint.pkl").is_file()
            t0 = time.perf_counter()
            summaries[spec.name] = run_evolution(make_config(cfg), out, resume=resume, overwrite=not resume,
                                                 progress=False)
            if not resume:  # a resumed run's time covers only its remaining part
                eta.add(spec, time.perf_counter() - t0)
            bar.update(task, advance=1, eta=_fmt(eta.seconds(todo[k + 1:])))
    return summaries


def check_plan(out: Path, plan_info: dict) -> None:
    """A directory holds one reproduction: refuse to mix budgets (finished runs would be reused)."""
    path = out / "plan.json"
    if path.is_file():
        saved = json.loads(path.read_text())
        if saved != plan_info:
            diff = next(k for k in plan_info if saved.get(k) != plan_info[k])
            raise UserError(f"{out}: holds a reproduction with {diff}={saved.get(diff)!r}, not {plan_info[diff]!r}; "
                            f"use another --out")
        return
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(plan_info, indent=2) + "\n")


def train_test_distances(out: Path, names: list[str]) -> tuple[list[float], list[float]]:
    """Train and test mean distances (m) of finished runs."""
    sums = [load_summary(out, n) for n in names]
    return [s["train_mean_distance_m"] for s in sums], [s["test_mean_distance_m"] for s in sums]


def setting(out: Path, names: list[str]) -> dict:
    train, test = train_test_distances(out, names)
    return {"runs": names, "train": mean_std(train), "test": mean_std(test)}


def reproduce_study(study: str, specs: list[RunSpec], out: str | Path, budget: str, runs: int, scale: float,
                    progress: bool, write_results) -> dict:
    """Check the directory's plan, run (or resume) every spec, then ``write_results(out, specs, runs, wall_s)``."""
    out = Path(out)
    check_plan(out, {"study": study, "budget": budget, "runs": runs, "scale": scale})
    t0 = time.perf_counter()
    run_all(specs, out, progress=progress)
    return write_results(out, specs, runs, wall_s=time.perf_counter() - t0)


def save_results(out: Path, specs: list[RunSpec], runs: int, wall_s: float, info: dict, res: dict,
                 figures: list[str], goals, markdown) -> dict:
    """Complete ``info`` (budget, run counts and times, goals) and write results.json and results.md."""
    from neuroarm.experiments.checkpoint import atomic_write_bytes

    info = {"budget": json.loads((out / "plan.json").read_text())["budget"], "runs": runs, "n_runs": len(specs),
            "runs_wall_s": sum(load_summary(out, s.name)["wall_s"] for s in specs), **info, "wall_s": wall_s}
    info["goals"] = goals(res)
    results = {**info, "results": res, "figures": figures, "run_evals": {s.name: s.config["evals"] for s in specs}}
    atomic_write_bytes(out / "results.json", (json.dumps(results, indent=2) + "\n").encode())
    atomic_write_bytes(out / "results.md", markdown(res, info, figures).encode())
    return results
