"""The pick-and-place reproduction: plan budgets and the command end to end on a tiny budget."""

import json
import subprocess
import sys

import pytest
from PIL import Image

from neuroarm.errors import UserError
from neuroarm.reproduce.pick_place import MOVEMENT, PUBLISHED, SETTINGS, plan
from neuroarm.tasks.pick_place import OUTCOMES


def test_paper_plan_uses_the_thesis_budgets():
    specs, pipelines = plan("paper")
    assert {s.name: s.config["evals"] for s in specs}["mv-thesis"] == 500_000
    assert pipelines["thesis"]["supervisor_evals"] == 400_000 and "n_dataset_episodes" not in pipelines["thesis"]  # 5000
    assert pipelines["thesis"]["return_to_start"] and not pipelines["anystart"]["return_to_start"]
    assert pipelines["success"]["supervisor"] == "success"
    assert set(pipelines) == set(SETTINGS) and len(specs) == len(MOVEMENT)
    with pytest.raises(UserError):
        plan("slow")


@pytest.mark.slow  # a reproduce command end to end (100-160 s on 2 cores): `pytest -m slow`
def test_reproduce_pick_place_end_to_end(tmp_path):
    out = tmp_path / "pp"
    cmd = [sys.executable, "-m", "neuroarm.cli", "reproduce", "pick-place", "--budget", "quick", "--scale", "0.01",
           "--out", str(out), "--no-progress"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "pick-place reproduction (quick)" in proc.stdout
    res = json.loads((out / "results.json").read_text())
    for name, row in res["results"].items():
        assert sum(row[k] for k in OUTCOMES) == row["n_episodes"] == 1000, name
        assert 0.0 <= row["supervisor_test_accuracy"] <= 1.0
    assert [g["met"] for g in res["goals"]][2] is True  # the breakdown adds up
    md = (out / "results.md").read_text()
    assert f"| {PUBLISHED['success']} | {PUBLISHED['wrong_subtask']} | {PUBLISHED['failed_grasp']} |" in md
    for f in res["figures"]:
        assert (out / f).stat().st_size > 0, f
    gif = Image.open(out / "figures" / "pick_place_thesis.gif")
    assert gif.n_frames > 10
    again = subprocess.run(cmd, capture_output=True, text=True)  # everything finished: results only
    assert again.returncode == 0, again.stderr
    other = subprocess.run([a if a != "0.01" else "0.02" for a in cmd], capture_output=True, text=True)  # another scale
    assert other.returncode == 2 and "scale" in other.stderr
