"""The generation-breakdown workload (issue 21): every part timed, in the units and ratios it states."""

import math

from neuroarm.bench_generation import PARTS, breakdown, format_rows


# ~20 s of CPU, nearly all compilation: the workload jits five programs (rollout, two scans, the
# chunk) and runs a real evolution; without it the workload would be checked only by hand
def test_breakdown_times_every_part_of_a_small_run_against_its_rollout():
    rows = breakdown("toy-reach", loop_chunks=1, repeats=1, chunk_evals=200)
    assert [r["part"] for r in rows] == list(PARTS)
    by_part = {r["part"]: r for r in rows}
    ref = by_part["rollout alone"]["ms_per_generation"]
    for r in rows:
        assert r["protocol"] == "toy-reach" and r["shape"].startswith("19 x 10 x 10, 10 generations per chunk")
        assert math.isfinite(r["ms_per_generation"]) and r["ms_per_generation"] >= 0
        assert math.isclose(r["x_rollout"], r["ms_per_generation"] / ref)
    # a generation of the run loop does at least the rollout, and a checkpoint spread over the
    # generations between two checkpoints costs at most one checkpoint per chunk
    assert by_part["run loop"]["ms_per_generation"] > 0
    assert by_part["checkpoint (spread)"]["ms_per_generation"] <= by_part["checkpoint (each)"]["ms_per_generation"] / 10
    table = format_rows(rows)
    assert table.splitlines()[0] == "toy-reach (19 x 10 x 10, 10 generations per chunk)"
    assert all(part in table for part in PARTS)
