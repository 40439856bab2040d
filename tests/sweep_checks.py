"""A sweep killed mid-way and run again: shared by the local and the Ray tests."""

import csv
import json
import subprocess
import sys
import time

import numpy as np
import pytest

from cli_probe import run_in_process
from neuroarm.reproduce.stats import rank_sum

SWEEP = """
base: {protocol: toy-reach, evals: 300, popsize: 10}
grid:
  sigma0: [0.3, 0.5]
seeds: [0, 1]
compare:
  - {a: {sigma0: 0.3}, b: {sigma0: 0.5}}
"""
N_RUNS = 4


def sweep_cmd(*args) -> list[str]:
    return [sys.executable, "-m", "neuroarm.cli", "sweep", *map(str, args)]


def finished(out) -> dict[str, tuple[int, bytes]]:
    """Run name -> (mtime, bytes) of its summary.json."""
    return {str(p.parent.relative_to(out / "runs")): (p.stat().st_mtime_ns, p.read_bytes())
            for p in (out / "runs").glob("*/*/summary.json")}


def kill_and_resume(tmp_path, *extra) -> subprocess.CompletedProcess:
    """Start the sweep, SIGKILL it once a run has finished, run it again (in this process, unless
    ``extra`` is given: then a fresh driver); check that no finished run was redone and that the table
    covers every run."""
    path, out = tmp_path / "sweep.yaml", tmp_path / "out"
    path.write_text(SWEEP)
    proc = subprocess.Popen(sweep_cmd(path, "--out", out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 180
    while not (out / "runs").is_dir() or not finished(out):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no run finished in 180 s"
        time.sleep(0.05)
    proc.kill()
    proc.communicate()
    before = finished(out)
    assert 1 <= len(before) < N_RUNS, "the kill must land mid-sweep"

    if extra:  # --ray: a fresh driver, as a user's
        rerun = subprocess.run(sweep_cmd(path, "--out", out, *extra), capture_output=True, text=True, timeout=300)
    else:  # the same command in this interpreter (tests/cli_probe.py): one JAX import fewer than a fresh one
        rerun = run_in_process("sweep", path, "--out", out)
    assert rerun.returncode == 0, rerun.stderr
    after = finished(out)
    assert len(after) == N_RUNS
    assert all(after[name] == stamp for name, stamp in before.items()), "a finished run was redone"
    done_now = [line for line in rerun.stderr.splitlines() if " finished in " in line]
    assert len(done_now) == N_RUNS - len(before)
    assert not any(f"] {name} " in line for line in done_now for name in before)
    assert f"{N_RUNS - len(before)} run now" in rerun.stdout

    results = json.loads((out / "results.json").read_text())
    assert results["ran"] == N_RUNS - len(before)
    test_cm = {name: 100 * json.loads(body)["test_mean_distance_m"] for name, (_, body) in after.items()}
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [(r["cell"], r["sigma0"], r["n"]) for r in rows] == [("sigma0=0.3", "0.3", "2"), ("sigma0=0.5", "0.5", "2")]
    for row in rows:
        values = [test_cm[f"{row['cell']}/{seed}"] for seed in (0, 1)]
        assert float(row["test_cm_mean"]) == pytest.approx(np.mean(values), rel=1e-5)
        assert float(row["test_cm_std"]) == pytest.approx(np.std(values, ddof=1), rel=1e-4)
    expected = rank_sum([test_cm["sigma0=0.3/0"], test_cm["sigma0=0.3/1"]],
                        [test_cm["sigma0=0.5/0"], test_cm["sigma0=0.5/1"]], alternative="two-sided")
    assert results["comparisons"][0]["p"] == pytest.approx(expected["p"])
    assert "| `sigma0=0.3` | 0.3 | 2 |" in (out / "results.md").read_text()
    return rerun
