"""``reproduce beyond``: its plan, its goals against a hand-made result, and the command end to end."""

import json
import subprocess
import sys

import pytest

from neuroarm.errors import UserError
from neuroarm.reproduce.beyond import SETTINGS, plan
from neuroarm.reproduce.beyond.results import goals


def test_plan_has_every_setting_per_run_at_the_protocols_budgets():
    from neuroarm.experiments.protocols import get_protocol

    specs = plan("paper", runs=3)
    assert len(specs) == len({s.name for s in specs}) == 3 * len(SETTINGS)
    for s in specs:
        assert s.config["evals"] == get_protocol(s.config["protocol"]).default_evals
    assert {s.config.get("arm") for s in specs if s.config["protocol"] == "arm-reach"} == {"puma560", "ur5"}
    with pytest.raises(UserError):
        plan("slow")


def _stat(v):
    return {"mean": v, "std": 0.0, "values": [v]}


def test_goals_read_the_figures_they_name():
    res = {
        "tracking": {"nets": {"tracking_error_m": _stat(0.004)}, "ik": {"tracking_error_m": 0.0125}},
        "moving_obstacles": {"two_moving": {"nets": {"reached_no_collision": _stat(0.96)},
                                            "planner": {"reached_no_collision": 0.64}}},
        "noise": {"sensor": {"levels": [0.0, 0.5, 1.0], "noisy": [_stat(0.010), _stat(0.012), _stat(0.025)]}},
        "failures": {"rows": [{"joint": None, "fail": _stat(0.01), "best_reachable_m": 0.0},
                              {"joint": 1, "fail": _stat(0.09), "best_reachable_m": 0.08},
                              {"joint": 2, "fail": _stat(0.20), "best_reachable_m": 0.10}]},
    }
    g = {row["goal"].split(":")[0]: row for row in goals(res)}
    assert g["tracking at 10 cm/s"]["met"] and g["tracking"]["met"]
    assert g["two moving obstacles"]["measured"] == pytest.approx(96.0)
    noise = next(row for row in goals(res) if row["goal"].startswith("sensor noise"))
    assert noise["measured"] == pytest.approx(2.5) and not noise["met"]
    locked = next(row for row in goals(res) if row["goal"].startswith("any one locked joint"))
    assert "joint 2" in locked["goal"] and locked["measured"] == pytest.approx(2.0) and not locked["met"]


@pytest.mark.slow
def test_reproduce_beyond_end_to_end(tmp_path):
    out = tmp_path / "beyond"
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "reproduce", "beyond", "--budget", "quick",
                           "--scale", "0.02", "--runs", "2", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    md = (out / "results.md").read_text()
    for heading in ("1. Moving target", "2. Moving obstacles", "3. Noise", "4. One joint locked", "5. Dynamics",
                    "6. Other arms", "## Goals"):
        assert heading in md, heading
    r = json.loads((out / "results.json").read_text())["results"]
    assert r["tracking"]["ik"]["tracking_error_m"] > 0.005  # a re-solving IK lags a 1 cm/step target
    assert r["moving_obstacles"]["two_moving"]["n_scenarios"] == 1000
    assert r["noise"]["sensor"]["ik"][0] < 1e-3 < r["noise"]["sensor"]["ik"][-1]  # exact without noise, not with
    assert len(r["failures"]["rows"]) == 7
    for gif in ("tracking.gif", "two_moving_spheres.gif", "sensor_noise_1cm.gif", "joint2_locked.gif", "puma560.gif",
                "ur5.gif"):
        assert (out / "animations" / gif).stat().st_size > 1000
    assert (out / "evals" / "dynamics.json").is_file()
