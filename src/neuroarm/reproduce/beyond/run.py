"""``neuroarm reproduce beyond``: run (or resume) every run of the plan, then measure and write the results."""

from __future__ import annotations

from pathlib import Path

from neuroarm.reproduce.beyond.plan import plan
from neuroarm.reproduce.beyond.results import write_results
from neuroarm.reproduce.runs import reproduce_study


def reproduce_beyond(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                     progress: bool = True) -> dict:
    """Run (or resume) every experiment into ``out``; writes results.md/json, figures and animations."""
    return reproduce_study("beyond", plan(budget, runs, scale), out, budget, runs, scale, progress, write_results)
