"""``neuroarm reproduce pick-place``: the movement runs, then one pick-and-place pipeline per
setting (experiments.pickplace), then the results."""

from __future__ import annotations

import time
from pathlib import Path

from neuroarm.experiments.pickplace import PickPlaceConfig, run_pick_place
from neuroarm.reproduce.pick_place.plan import SETTINGS, plan
from neuroarm.reproduce.pick_place.results import write_results
from neuroarm.reproduce.runs import run_all, study_dir
from neuroarm.reproduce.spec import run_dir


def reproduce_pick_place(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                         progress: bool = True) -> dict:
    """Run (or resume) every movement run and pipeline into ``out``; writes results.md/json, figures."""
    out = Path(out)
    with study_dir(out, {"study": "pick-place", "budget": budget, "scale": scale}):
        t0 = time.perf_counter()
        specs, pipelines = plan(budget, scale)
        run_all(specs, out, progress=progress)
        summaries = {}
        for name, fields in pipelines.items():
            if progress:
                print(f"pick-and-place setting {name!r}: {SETTINGS[name][0]}", flush=True)
            cfg = PickPlaceConfig(**fields, movement_run=str(run_dir(out, SETTINGS[name][1])))
            summaries[name] = run_pick_place(cfg, out / "pipelines" / name, progress=progress, resume=True)
        return write_results(out, budget, specs, summaries, t0)
