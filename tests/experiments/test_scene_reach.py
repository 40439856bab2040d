"""Protocol ``scene-reach`` (issue 17 part 7): a run in a scene from scenario files, what it keeps
in its directory, ``neuroarm evaluate`` on its own and on another scene's scenarios, and the
one-line refusals (a CSV, another arm's scenarios, --scene on a protocol without a scene)."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from neuroarm.arms import get_arm
from neuroarm.cli import app
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.scene_setup import SCENARIO_FILES, task_slots
from neuroarm.scenes.generate import generate_scenarios
from neuroarm.scenes.scenarios import read_scenario_file, write_scenarios
from neuroarm.scenes.schema import read_scene

SCENES = Path(__file__).parents[2] / "examples" / "scenes"
N = 6  # scenarios per set (tests/scenes: one compiled shape)


def _run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def _scenarios(path, scene, arm, seed):
    sc = read_scene(SCENES / f"{scene}.yaml")
    rows, _ = generate_scenarios(sc, get_arm(arm), N, seed)
    write_scenarios(path, {"scene": sc.name, "arm": arm, "seed": seed, "link_radius": sc.link_radius}, rows)
    return path


@pytest.fixture(scope="module")
def scene_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scene-reach")
    train, test = _scenarios(tmp / "train.jsonl", "table-boxes", "ur5", 11), _scenarios(tmp / "test.jsonl", "table-boxes", "ur5", 12)
    res = _run("evolve", "--protocol", "scene-reach", "--scene", SCENES / "table-boxes.yaml", "--train-targets", train,
               "--test-targets", test, "--evals", 40, "--popsize", 20, "--out", tmp / "run", "--no-report", "--no-progress")
    assert res.exit_code == 0, (res.stdout, res.stderr)
    return tmp


def test_the_task_has_the_scene_s_slots_self_collision_and_the_arm_s_capsules():
    p = get_protocol("scene-reach")
    scene = read_scene(SCENES / "table-boxes.yaml")
    task = p.make_task(get_arm("ur5"), scene=scene)
    # table-boxes: the floor (a half-space), the table and 1-3 random boxes
    assert task.scene_slots == task_slots(scene) == (("halfspace", 1), ("box", 4))
    assert task.self_collision and task.safety_margin == 0.01 and task.arm.link_radii is not None
    assert task.obs_size == p.net_sizes()[0] == 6 + 3 + 4  # joints, target - tool, nearest primitive point and distance


@pytest.mark.slow  # about 5 minutes on 2 cores: the UR5 scene task compiles for a run, then for evaluate
def test_a_run_keeps_its_scene_and_scenarios_and_evaluate_reproduces_its_test_figures(scene_run):
    run = scene_run / "run"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["test"]["n_targets"] == N and (run / "scene.yaml").read_bytes() == (SCENES / "table-boxes.yaml").read_bytes()
    for name in ("train", "test"):  # the files it read, as written (same scenarios, same order)
        _, kept = read_scenario_file(run / SCENARIO_FILES[name])
        _, given = read_scenario_file(scene_run / f"{name}.jsonl")
        assert kept == given
    res = _run("evaluate", run, "--json")
    assert res.exit_code == 0, res.stderr
    got = json.loads(res.stdout)
    assert got["n_targets"] == N and np.isclose(got["mean_distance_m"], summary["test_mean_distance_m"], rtol=1e-6)
    assert set(got["collisions_by_kind"]) == {"obstacle", "floor", "self"} and got["collisions"] == 0  # the filter
    assert got["min_clearance_m"] >= 0.0
    per_target = _run("evaluate", run, "--out", scene_run / "per-target.csv")  # training region from its kept scenarios
    assert per_target.exit_code == 0, per_target.stderr
    assert len((scene_run / "per-target.csv").read_text().strip().splitlines()) == N + 1


@pytest.mark.slow  # another compile for the shelf's slots
def test_evaluate_takes_another_scene_s_scenarios(scene_run):
    shelf = _scenarios(scene_run / "shelf.jsonl", "shelf", "ur5", 13)  # 8 boxes: more slots than table-boxes has
    res = _run("evaluate", scene_run / "run", "--targets", shelf, "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["n_targets"] == N


@pytest.mark.slow  # the run of the scene_run fixture
@pytest.mark.parametrize("case", ["csv", "other-arm"])
def test_bad_scene_files_exit_2_with_one_line(scene_run, tmp_path, case):
    if case == "csv":
        (tmp_path / "t.csv").write_text("x,y,z\n-0.5,0.1,0.1\n")
        args = ("evaluate", scene_run / "run", "--targets", tmp_path / "t.csv")
        match = "takes scenario files"
    elif case == "other-arm":
        text = (scene_run / "test.jsonl").read_text().replace('"arm": "ur5"', '"arm": "puma560"', 1)
        (tmp_path / "p.jsonl").write_text(text)
        args = ("evaluate", scene_run / "run", "--targets", tmp_path / "p.jsonl")
        match = "drawn for arm 'puma560'"
    res = _run(*args)
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1 and match in lines[0], (res.exit_code, res.stderr)


def test_scene_on_a_protocol_without_one_exits_2_with_one_line(tmp_path):
    res = _run("evolve", "--protocol", "toy-reach", "--scene", SCENES / "shelf.yaml", "--evals", 10, "--out", tmp_path / "r")
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1 and "has no scene" in lines[0], (res.exit_code, res.stderr)
    assert not (tmp_path / "r").exists()
