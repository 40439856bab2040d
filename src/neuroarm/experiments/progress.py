"""Rich progress bar for long runs: evaluations, evaluations/s, best cost, ETA."""

from __future__ import annotations

import sys
import time

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


class RunProgress:
    """Context manager; ``update(done, best)`` after every chunk. Writes to stderr. ``total=None``
    (a run limited by time alone) shows the count without a bar length or ETA."""

    def __init__(self, total: int | None, done: int = 0, enabled: bool = True, label: str = "evolve",
                 unit: str = "cm") -> None:
        self.enabled, self.unit = enabled, unit
        self.total, self.start_done, self.t0 = total, done, time.perf_counter()
        self.progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]} evals/s"), TextColumn("best {task.fields[best]}"),
            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
            console=Console(file=sys.stderr), disable=not enabled, transient=False,
        )
        self.task = self.progress.add_task(label, total=total, completed=done, rate="-", best="-")

    def __enter__(self) -> "RunProgress":
        self.progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.__exit__(*exc)

    def update(self, done: int, best: float) -> None:
        elapsed = max(time.perf_counter() - self.t0, 1e-9)
        rate = (done - self.start_done) / elapsed
        best_text = {"cm": f"{best * 100:.2f} cm", "fitness": f"fitness {-best:.3f}"}.get(self.unit, f"{best:.3g} {self.unit}")
        self.progress.update(self.task, completed=done, rate=f"{rate:,.0f}", best=best_text)


def unit_for(objective: str) -> str:
    """How a run's cost is shown: cm (distance costs), fitness (the report's, = -cost) or rad² (imitation)."""
    return {"distance": "cm", "report-improved": "cm", "tracking": "cm", "report": "fitness"}.get(objective, "rad²")
