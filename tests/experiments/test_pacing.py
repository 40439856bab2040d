"""Steps sized by measured time (issue 21 parts 3 and 4): the pacer's choices, steps of any length
computing the same generations, progress at 80 columns, and the timings file."""

from __future__ import annotations

import io
import json

import jax
import numpy as np
from rich.console import Console

from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.pacing import Pacer, Timings, record_report, report_reserve
from neuroarm.experiments.progress import RunProgress
from neuroarm.experiments.setup import build
from neuroarm.experiments.vector_search import VectorSearch


def test_first_steps_are_one_generation_then_sized_to_the_interval():
    pace = Pacer(max_gens=1000, interval_s=0.5)
    assert pace.next(0.0, 500) == 1
    pace.record(1, 20.0)  # the first step compiles: not a measure of a generation
    assert pace.per_gen is None and pace.next(20.0, 499) == 1
    pace.record(1, 0.01)  # 10 ms a generation -> 50 fit in 0.5 s, but at most 4x the last step
    assert pace.next(20.01, 498) == 4
    for n in (4, 16, 50):
        assert pace.next(0.0, 1000) == n
        pace.record(n, 0.01 * n)
    assert pace.next(0.0, 1000) == 50
    assert pace.next(0.0, 7) == 7  # never past the evaluation budget
    assert Pacer(max_gens=3).next(0.0, 10) == 1 and Pacer(max_gens=0).max_gens == 1


def test_a_slower_step_slows_the_estimate_at_once():
    pace = Pacer(max_gens=1000, interval_s=1.0)
    pace.record(1, 5.0)
    pace.record(1, 0.01)
    pace.record(4, 0.4)  # 0.1 s a generation now: the estimate takes the slower figure
    assert pace.per_gen == 0.1 and pace.next(0.0, 1000) == 10


def test_the_deadline_less_the_reserve_bounds_the_steps():
    pace = Pacer(max_gens=1000, interval_s=10.0, deadline=30.0)
    assert pace.next(0.0, 1000) == 1
    pace.record(1, 8.0)
    pace.record(1, 1.0)  # 1 s a generation
    pace.reserve = 5.0
    assert pace.next(20.0, 1000) == 4  # 30 - 5 - 20 = 5 s: at most 4x the last step
    pace.record(4, 4.0)
    assert pace.next(22.5, 1000) == 2  # 2.5 s left
    assert pace.next(24.2, 1000) == 0  # 0.8 s left: no room for a generation
    assert pace.eta(22.5, 1000) == 2.5 and pace.eta(40.0, 1000) == 0.0
    assert Pacer(10, deadline=-1.0).next(0.0, 5) == 1  # the very first step always runs


def test_steps_of_any_length_compute_the_same_generations():
    cfg = EvolveConfig(protocol="toy-reach", evals=200, seed=3, popsize=10, sigma0=0.3, chunk_evals=80)
    setup = build(cfg)
    whole, paced = VectorSearch(setup, cfg), VectorSearch(setup, cfg)
    lines_whole, g = [], 0
    while g < whole.generations:
        lines_whole += whole.advance(g)
        g = len(lines_whole)
    lines_paced, g = [], 0
    for n in (1, 1, 3, 8, 2, 5, 100):  # 8 generations per chunk; 20 in all
        if g < paced.generations:
            lines_paced += paced.advance(g, n)
            g = len(lines_paced)
    assert len(lines_whole) == len(lines_paced) == 20
    for a, b in zip(jax.tree.leaves(whole.carry), jax.tree.leaves(paced.carry)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert [x["best"] for x in lines_whole] == [x["best"] for x in lines_paced]


def test_a_step_runs_at_most_n_generations():
    cfg = EvolveConfig(protocol="toy-reach", evals=200, seed=0, popsize=10, chunk_evals=80)
    search = VectorSearch(build(cfg), cfg)
    assert len(search.advance(0, 3)) == 3 and len(search.advance(3, 100)) == 8 and len(search.advance(11)) == 8
    assert len(search.advance(19, 5)) == 1  # the budget's last generation


def _render(monkeypatch, unit: str, best: float) -> list[str]:
    monkeypatch.setenv("COLUMNS", "80")
    buf = io.StringIO()
    console = Console(file=buf)  # its width from COLUMNS, as in a terminal of 80 columns
    assert console.width == 80
    with RunProgress(300000, 0, label="beyond-moving-obstacles cmaes", unit=unit, console=console) as bar:
        bar.update(299981, best, eta_s=3725.0)
    return buf.getvalue().splitlines()


def test_the_progress_line_fits_80_columns(monkeypatch):
    for unit, best in (("cm", 1.2345), ("fitness", -12.3456), ("rad²", 0.0123)):
        lines = _render(monkeypatch, unit, best)
        assert lines[0] == "beyond-moving-obstacles cmaes"
        (line,) = lines[1:]
        assert len(line) <= 80 and "…" not in line
        assert "299981/300000" in line and "ETA 1:02:05" in line and line.startswith("evolving")


def test_timings_round_trip_and_reserve(tmp_path):
    t = Timings(tmp_path / "cache" / "phase_timings.json")
    assert t.get("report_s", "toy-reach") is None
    assert report_reserve(t, "toy-reach", 2.0) == 11.0  # no record: three final evaluations + 5 s
    t.put("report_s", "toy-reach", 4.25)
    assert t.get("report_s", "toy-reach") == 4.25
    assert json.loads((tmp_path / "cache" / "phase_timings.json").read_text()) == {"report_s": {"toy-reach": 4.25}}
    # a report of 12 s after a final evaluation that compiled in 4 s: 3 final evaluations' worth, so a
    # run on a machine twice as fast (2 s) keeps 6 s, not the 12 s measured while it was slow
    t.put("final_eval_s", "toy-reach", 4.0)
    record_report(t, "toy-reach", 12.0)
    assert t.get("report_per_eval", "toy-reach") == 3.0 and report_reserve(t, "toy-reach", 2.0) == 6.0
    (tmp_path / "cache" / "phase_timings.json").write_text("not json")
    assert t.get("report_s", "toy-reach") is None  # unreadable: estimated as on a first run
    off = Timings(None)
    off.put("report_s", "x", 1.0)
    assert off.get("report_s", "x") is None
