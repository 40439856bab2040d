"""Rich progress line for long runs: phase, evaluations, evaluations/s, best cost, elapsed, ETA.

The line names its phase ("compiling" until the first step is done, then "evolving", then the
phases after the loop: "test set", and the CLI's "report" and "animation") and redraws ten times
a second, so the elapsed time moves while a step or a compilation runs. Its columns fit 80
characters (the run's name goes on a line of its own above it). Issue 21 part 4.
"""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.progress import BarColumn, Progress, ProgressColumn, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.text import Text


def _clock(seconds: float | None) -> str:
    if seconds is None or seconds != seconds:  # unknown, or NaN
        return "-:--:--"
    s = int(max(0.0, seconds) + 0.5)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _compact(x: float) -> str:
    """1234 -> '1234', 123456 -> '123k', 10883475 -> '10.9M' (an evals/s rate in few characters)."""
    for scale, suffix in ((1e9, "G"), (1e6, "M"), (1e4, "k")):
        if x >= scale:
            v = x / scale
            return f"{v:.3g}{suffix}" if v < 100 else f"{v:.0f}{suffix}"
    return f"{x:.0f}"


class EtaColumn(ProgressColumn):
    """The ETA the runner computed (``eta_at``: the perf_counter time the work should end), counted down."""

    def render(self, task) -> Text:
        at = task.fields.get("eta_at")
        return Text("ETA " + _clock(None if at is None else at - time.perf_counter()))


class RunProgress:
    """Context manager; ``update(done, best)`` after every step; :meth:`phase` names what runs.
    Writes to stderr. ``total=None`` (a run limited by time alone) shows the count without a bar
    length; its ETA comes from ``update(..., eta_s=)`` (the budget's end)."""

    def __init__(self, total: int | None, done: int = 0, enabled: bool = True, label: str = "evolve",
                 unit: str = "cm", console: Console | None = None) -> None:
        self.enabled, self.unit = enabled, unit
        self.total, self.start_done, self.t0 = total, done, time.perf_counter()
        self.console = console or Console(file=sys.stderr)
        self.label, self.base = label, None
        self.progress = Progress(
            TextColumn("[bold]{task.description:<9}"), BarColumn(bar_width=8),
            TextColumn("{task.completed:.0f}/{task.fields[total_text]}"), TextColumn("{task.fields[rate]}/s"),
            TextColumn("best {task.fields[best]}"), TimeElapsedColumn(), EtaColumn(),
            console=self.console, disable=not enabled, transient=False, refresh_per_second=10,
        )
        self.task = self.progress.add_task("compiling", total=total, completed=done, rate="-", best="-",
                                           total_text="?" if total is None else str(total), eta_at=None)

    def __enter__(self) -> "RunProgress":
        if self.enabled:
            self.console.print(self.label, style="bold", highlight=False)
        self.progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.__exit__(*exc)

    def phase(self, name: str, eta_s: float | None = None) -> None:
        """Show ``name`` as the phase ("evolving", "test set", ...); ``eta_s``: seconds it should still take."""
        self.progress.update(self.task, description=name,
                             eta_at=None if eta_s is None else time.perf_counter() + eta_s)

    def update(self, done: int, best: float, eta_s: float | None = None) -> None:
        """``done`` evaluations so far, ``best`` cost; ``eta_s``: seconds until the work ends (by
        default from the rate and the total)."""
        now = time.perf_counter()
        if self.base is None:  # the rate counts from the first update: compilation is not evaluating
            self.base, rate = (now, done), (done - self.start_done) / max(now - self.t0, 1e-9)
        else:
            rate = (done - self.base[1]) / max(now - self.base[0], 1e-9)
        if eta_s is None and self.total is not None and rate > 0:
            eta_s = (self.total - done) / rate
        best_text = {"cm": f"{best * 100:.2f} cm", "fitness": f"{-best:.3f} fit"}.get(self.unit, f"{best:.3g} {self.unit}")
        self.progress.update(self.task, description="evolving", completed=done, rate=_compact(rate), best=best_text,
                             eta_at=None if eta_s is None else time.perf_counter() + eta_s)


class Phases:
    """A spinner line naming the phase that runs (``report``, ``animation``) with its elapsed time:
    what follows the run loop is not silent. Context manager; :meth:`__call__` names the next phase."""

    def __init__(self, first: str, enabled: bool = True, console: Console | None = None) -> None:
        self.progress = Progress(SpinnerColumn(), TextColumn("[bold]{task.description:<9}"), TimeElapsedColumn(),
                                 console=console or Console(file=sys.stderr), disable=not enabled,
                                 refresh_per_second=10)
        self.task = self.progress.add_task(first, total=None)

    def __enter__(self) -> "Phases":
        self.progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.__exit__(*exc)

    def __call__(self, name: str) -> None:
        self.progress.update(self.task, description=name)


def unit_for(objective: str) -> str:
    """How a run's cost is shown: cm (distance costs), fitness (the report's, = -cost) or rad² (imitation)."""
    return {"distance": "cm", "report-improved": "cm", "tracking": "cm", "scene": "cm", "report": "fitness"}.get(objective, "rad²")
