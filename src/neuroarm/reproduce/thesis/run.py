"""``neuroarm reproduce thesis``: run (or resume) every run of the plan, then write the results."""

from __future__ import annotations

from pathlib import Path

from neuroarm.reproduce.runs import reproduce_study
from neuroarm.reproduce.thesis.plan import plan
from neuroarm.reproduce.thesis.results import write_results


def reproduce_thesis(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                     progress: bool = True) -> dict:
    """Run (or resume) the whole reproduction into ``out``; writes results.md/json and figures."""
    return reproduce_study("thesis", plan(budget, runs, scale), out, budget, runs, scale, progress, write_results)
