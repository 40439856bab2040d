"""``neuroarm reproduce report``: run (or resume) every run of the plan, then write the results."""

from __future__ import annotations

from pathlib import Path

from neuroarm.reproduce.report.plan import plan
from neuroarm.reproduce.report.results import write_results
from neuroarm.reproduce.runs import reproduce_study


def reproduce_report(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                     progress: bool = True) -> dict:
    """Run (or resume) the whole report reproduction into ``out``; writes results.md/json and figures."""
    return reproduce_study("report", plan(budget, runs, scale), out, budget, runs, scale, progress, write_results)
