"""Run a list of evolution runs under ``DIR/runs/<name>``, resumably, with one progress bar and
an ETA for the whole list.

A run with a ``summary.json`` is finished and never redone; one with a ``checkpoint.pkl`` is
resumed; anything else in its directory is a run killed before its first checkpoint and is
started again. The ETA prices each remaining run at the seconds per evaluation measured so far
on runs of its protocol (until one has finished: the mean of all finished runs, scaled by the
ratio of step counts), divided by the runs going at once (Ray).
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
    """One run: ``name`` (its directory under ``DIR/runs``), ``experiment`` (shown in progress), ``config``
    (EvolveConfig fields; a relative ``seed_from`` names another run of the same list, which must come
    earlier; an absolute one is a run directory outside it)."""

    name: str
    experiment: str
    config: dict


def check_budget(budgets, budget: str) -> None:
    """``--budget`` must name one of ``budgets`` (a mapping or a sequence of names)."""
    if budget not in budgets:
        raise UserError(f"--budget must be one of {', '.join(budgets)}, got {budget!r}")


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


def execute(spec: RunSpec, root: Path) -> tuple[dict, float, bool]:
    """Run (or resume, from its checkpoint) one spec under ``root``; returns ``(summary, seconds, resumed)``."""
    from neuroarm.experiments.runner import run_evolution

    cfg = dict(spec.config)
    if cfg.get("seed_from") and not Path(cfg["seed_from"]).is_absolute():
        cfg["seed_from"] = str(run_dir(Path(root).resolve(), cfg["seed_from"]))  # the same however --out is spelled
    out = run_dir(root, spec.name)
    resume = (out / "checkpoint.pkl").is_file()
    t0 = time.perf_counter()
    summary = run_evolution(make_config(cfg), out, resume=resume, overwrite=not resume, progress=False)
    return summary, time.perf_counter() - t0, resume


class Tracker:
    """Done/total and the ETA of a run list: a progress bar on a terminal, else one line per finished run
    (stderr). ``parallel`` runs at once divide the ETA."""

    def __init__(self, specs: list[RunSpec], todo: list[RunSpec], progress: bool, label: str) -> None:
        self.todo, self.label, self.parallel = list(todo), label, 1
        self.total, self.done, self.eta = len(specs), len(specs) - len(todo), _Eta()
        console = Console(file=sys.stderr)
        self.lines = progress and not console.is_terminal
        self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                            TextColumn("{task.completed}/{task.total} runs"), TimeElapsedColumn(),
                            TextColumn("{task.fields[eta]}"), console=console, disable=not progress or self.lines)
        self.task = self.bar.add_task(label, total=self.total, completed=self.done, eta=_fmt(None))

    def __enter__(self) -> "Tracker":
        self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.__exit__(*exc)

    def _eta(self) -> str:
        seconds = self.eta.seconds(self.todo)
        return _fmt(None if seconds is None else seconds / max(1, min(self.parallel, len(self.todo))))

    def started(self, spec: RunSpec) -> None:
        self.bar.update(self.task, description=f"{spec.experiment}: {spec.name}", eta=self._eta())

    def finished(self, spec: RunSpec, seconds: float, resumed: bool) -> None:
        if not resumed:  # a resumed run's time covers only its remaining part
            self.eta.add(spec, seconds)
        self.todo.remove(spec)
        self.done += 1
        self.bar.update(self.task, description=self.label, advance=1, eta=self._eta())
        if self.lines:
            how = "resumed and finished" if resumed else "finished"
            print(f"[{self.done}/{self.total}] {spec.name} {how} in {seconds:.1f} s; {self._eta()}", file=sys.stderr,
                  flush=True)


def run_all(specs: list[RunSpec], root: Path, progress: bool = True, ray: str | None = None,
            label: str = "reproduce") -> dict[str, dict]:
    """Run every spec not yet finished; returns ``{name: summary}`` for all of them.

    ``ray``: None runs them here in sequence; a Ray address (or ``auto``) runs each as a Ray task
    (neuroarm.reproduce.ray_runs), a ``seed_from`` run only after the run it names.
    """
    root = Path(root)
    summaries = {s.name: load_summary(root, s.name) for s in specs}
    todo = [s for s in specs if summaries[s.name] is None]
    with Tracker(specs, todo, progress, label) as tracker:
        if ray is not None:
            from neuroarm.reproduce.ray_runs import run_on_ray

            summaries.update(run_on_ray(todo, root, ray, tracker))
            return summaries
        for spec in todo:
            tracker.started(spec)
            summaries[spec.name], seconds, resumed = execute(spec, root)
            tracker.finished(spec, seconds, resumed)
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
