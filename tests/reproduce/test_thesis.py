"""The thesis reproduction: its plan, its statistics, and the command end to end on a tiny budget."""

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from neuroarm.errors import UserError
from neuroarm.reproduce.stats import mean_std, rank_sum
from neuroarm.reproduce.thesis import plan


def cli(*args, code=0):
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", *map(str, args)], capture_output=True, text=True)
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    return proc


def test_rank_sum_exact_p_values_for_five_runs_each():
    low, high = [1, 2, 3, 4, 5], [6, 7, 8, 9, 10]
    assert rank_sum(low, high)["p"] == pytest.approx(1 / 252)  # one ordering of C(10, 5)
    assert rank_sum(low, high)["significant"]
    assert rank_sum(high, low)["p"] == pytest.approx(1.0)
    a, b = [1, 3, 5, 7, 9], [2, 4, 6, 8, 10]
    two = rank_sum(a, b, alternative="two-sided")
    assert not two["significant"] and two["p"] > 0.5
    # same direction as the normal-approximation rank-sum test
    assert np.sign(stats.ranksums(low, high).statistic) == -1
    assert mean_std([1.0, 3.0])["std"] == pytest.approx(np.std([1.0, 3.0], ddof=1))


def test_plan_has_every_experiment_five_times_and_seeds_first():
    specs = plan("paper")
    names = [s.name for s in specs]
    assert len(names) == len(set(names)) == 5 * 13
    for prefix in ("ss-cmaes", "ss-de", "ss-pso", "ms", "msnorel", "im", "ssseed", "ss-noj6", "ms-noj6",
                   "final-ss", "final-ms", "ssimp", "msimp"):
        assert all(f"{prefix}-{k}" in names for k in range(5)), prefix
    for s in specs:
        if "seed_from" in s.config:
            assert names.index(s.config["seed_from"]) < names.index(s.name)
    evals = {s.name: s.config["evals"] for s in specs}
    assert evals["ss-cmaes-0"] == 100_000 and evals["final-ms-0"] == 500_000
    assert all(v < 100_000 for k, v in {s.name: s.config["evals"] for s in plan("quick")}.items() if k.startswith("ms-"))
    with pytest.raises(UserError, match="--budget"):
        plan("huge")


@pytest.mark.slow  # a reproduce command end to end, 13 experiments x 2 runs (90-140 s): `pytest -m slow`
def test_reproduce_thesis_end_to_end_and_resume(tmp_path):
    out = tmp_path / "thesis"
    proc = cli("reproduce", "thesis", "--budget", "quick", "--scale", "0.01", "--runs", "2", "--out", out, "--no-progress")
    assert "goals met" in proc.stdout
    md = (out / "results.md").read_text()
    for heading in ("§5.1", "§5.2", "§5.3", "§5.4", "§5.5", "improved protocols", "## Goals"):
        assert heading in md, heading
    res = json.loads((out / "results.json").read_text())
    r = res["results"]
    assert r["singlestep"]["cmaes"]["test"]["n"] == 2 and len(res["goals"]) == 9
    s0 = json.loads((out / "runs" / "ms-0" / "summary.json").read_text())
    assert r["multistep"]["test"]["values"][0] == pytest.approx(s0["test_mean_distance_m"])
    assert f"{r['multistep']['test']['mean'] * 100:.2f}" in md
    for fig in ("fig5_1_singlestep_algorithms.png", "fig5_6_imitation.png", "fig5_11_joint6_multistep.png"):
        assert (out / "figures" / fig).stat().st_size > 1000
    stamp = (out / "runs" / "ss-cmaes-0" / "summary.json").stat().st_mtime_ns
    cli("reproduce", "thesis", "--budget", "quick", "--scale", "0.01", "--runs", "2", "--out", out, "--no-progress")
    assert (out / "runs" / "ss-cmaes-0" / "summary.json").stat().st_mtime_ns == stamp  # finished runs are kept
    err = cli("reproduce", "thesis", "--budget", "paper", "--runs", "2", "--out", out, code=2).stderr
    assert "budget" in err and "another --out" in err
    assert "unknown study" in cli("reproduce", "nope", "--out", out, code=2).stderr
