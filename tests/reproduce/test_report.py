"""The report reproduction: plan, Table 3.1's trajectory distances, and the command end to end."""

import json
import subprocess
import sys

import numpy as np
import pytest

from neuroarm.errors import UserError
from neuroarm.reproduce.report import SETTINGS, joint_distances, plan


def test_plan_runs_neat_for_400_generations_and_every_setting_five_times():
    specs = plan("paper")
    names = {s.name for s in specs}
    assert len(specs) == len(names) == 5 * len(SETTINGS)
    neat = [s for s in specs if s.config["algo"] == "neat"]
    assert neat and all(s.config["evals"] == 400 * 150 for s in neat)
    cma = [s for s in specs if s.name.startswith("cma-")]
    assert all(s.config["evals"] == 400 * 150 for s in cma)
    with pytest.raises(UserError):
        plan("slow")


def test_joint_distances_are_mean_rms_and_max_over_time_in_degrees():
    t = np.linspace(0, 1, 31)
    nn = np.zeros((31, 2, 3))
    ik = np.zeros((31, 2, 3))
    nn[:, :, 0] = np.radians(10.0) * t[:, None]  # joint 1 lags by 10 t degrees
    d = joint_distances(nn, ik)
    assert d["L1"][0] == pytest.approx(5.0, rel=1e-6)
    assert d["L2"][0] == pytest.approx(10.0 * np.sqrt(np.mean(t ** 2)), rel=1e-6)
    assert d["Linf"][0] == pytest.approx(10.0)
    assert d["L1"][1] == d["Linf"][2] == 0.0


@pytest.mark.slow  # a reproduce command end to end (50-120 s on 2 cores): `pytest -m slow`
def test_reproduce_report_end_to_end(tmp_path):
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "reproduce", "report", "--budget", "quick",
                           "--scale", "0.02", "--runs", "2", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    md = (out / "results.md").read_text()
    for heading in ("§3.1", "§3.2", "Table 3.3", "improved protocols", "## Goals", "6.97 /", "held by the safety filter"):
        assert heading in md, heading
    res = json.loads((out / "results.json").read_text())
    r = res["results"]
    assert r["baselines"]["ik"]["mean_distance_m"] < 1e-3
    # the path planner on the report's 96 scenarios, budget-independent (docs/results.md: 3.30 cm, 0 collisions, 76/96)
    planner = r["baselines"]["planner"]
    assert (planner["collisions"], planner["reached_without_collision"]) == (0, 76), planner
    assert planner["mean_distance_m"] == pytest.approx(0.0330, abs=5e-4)
    s = json.loads((out / "runs" / "neat-obst-0" / "summary.json").read_text())
    assert r["neat-obst"]["train"]["collisions"]["values"][0] == s["train"]["collisions"]
    assert r["imp-obst"]["report"]["n"] == r["fresh"]["imp-obst"]["n"] == 96  # the report's 96 and 96 fresh
    assert r["imp-reach"]["report"]["n"] == 168 and r["fresh"]["imp-obst"]["targets_seed"] is not None
    assert r["baselines"]["imp-obst-zero"]["collisions"] == 0  # the safety filter alone never hits the sphere
    assert (out / "evals" / "report-obstacles-train.csv").is_file()
    # the short faithful protocols (issue 20): NEAT runs, baselines on their own scenarios, side by side
    assert "Wide and short faithful-protocol scenarios" in md
    assert r["neat-obst-short"]["train"]["runs"] == ["neat-obst-short-0", "neat-obst-short-1"]
    assert 0.2794 <= r["baselines"]["pf-short"]["mean_path_length_m"] <= 0.3414  # the calibration
    assert r["baselines"]["pf-short"]["mean_start_distance_m"] < 0.25 < r["baselines"]["pf"]["mean_start_distance_m"]
    assert {g["goal"] for g in res["goals"]} >= {"short: path planner within 50 % of 2.83 cm",
                                                 "wide, obstacles: best NEAT network's fitness >= 0.70"}
    for fig in ("fig3_3_fitness_reach.png", "fig3_10_fitness_map_obstacles.png", "fig3_11_paths_nn_vs_path_planner.png"):
        assert (out / "figures" / fig).stat().st_size > 1000
