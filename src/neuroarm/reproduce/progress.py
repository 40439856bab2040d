"""Progress of a run list: one bar (or one line per finished run) and an ETA for the whole list.

The ETA prices each remaining run at the seconds per evaluation measured so far on runs of its
protocol (until one has finished: the mean of all finished runs, scaled by the ratio of step
counts), divided by the runs going at once (Ray).
"""

from __future__ import annotations

import sys

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from neuroarm.experiments.protocols import get_protocol
from neuroarm.reproduce.spec import RunSpec


def _steps(spec: RunSpec) -> int:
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
