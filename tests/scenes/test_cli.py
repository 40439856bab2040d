"""``neuroarm targets --scene``: exit 0 and the file; exit 2 with one line on a bad scene or option;
``neuroarm evaluate --targets`` refuses a scenario file by name."""

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from neuroarm.arms import get_arm
from neuroarm.cli import app
from neuroarm.scenes.generate import GENERATOR, generate_scenarios
from neuroarm.scenes.scenarios import read_scenario_file, scene_digest, write_scenarios
from neuroarm.scenes.schema import read_scene

SCENE = Path(__file__).parents[2] / "examples" / "scenes" / "table-boxes.yaml"
N = 6  # as tests/scenes/test_generate.py: one compiled shape


def _run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_targets_scene_writes_the_library_s_scenarios(tmp_path):
    out = tmp_path / "s.jsonl"
    res = _run("targets", "--scene", SCENE, "--arm", "ur5", "--n", N, "--seed", 4, "--out", out)
    assert res.exit_code == 0, (res.stdout, res.stderr)
    assert re.match(rf"wrote {N} scenarios of scene 'table-boxes' for arm 'ur5' to .*s.jsonl \(\d+ draws", res.stdout)
    header, scenarios = read_scenario_file(out)
    assert (header.scene, header.arm, header.seed, header.n) == ("table-boxes", "ur5", 4, N)
    assert header.scene_sha256 == scene_digest(read_scene(SCENE))  # what a resumed reproduction checks
    mine, _ = generate_scenarios(read_scene(SCENE), get_arm("ur5"), N, 4)
    write_scenarios(tmp_path / "lib.jsonl", {"scene": "table-boxes", "arm": "ur5", "seed": 4, "link_radius": 0.03,
                                             "scene_sha256": header.scene_sha256, "generator": GENERATOR}, mine)
    assert out.read_bytes() == (tmp_path / "lib.jsonl").read_bytes()
    again = _run("targets", "--scene", SCENE, "--arm", "ur5", "--n", N, "--seed", 4, "--out", out, "--overwrite")
    assert again.exit_code == 0 and out.read_bytes() == (tmp_path / "lib.jsonl").read_bytes()


@pytest.mark.parametrize("scene_text, args, match", [
    ("target: {regions: [{centre: [0, 0, 0], size: [1, 1, 1]}]}\ncolour: red\n", [], r"field 'colour': unknown key"),
    ("target: {regions: [{centre: [0, 0, 0]}]}\n", [], r"field 'target.regions\[0\]'"),
    ("static: [{kind: box, centre: [0, 0, 0], size: [1, 1, 1], rpy: [0, 0, 0]}]\n", [], r"field 'static\[0\].rpy'"),
    ("target: {regions: [{centre: [0, 0, 0], size: [1, 1, 1]}]}\n", ["--arm", "nope"], r"unknown arm 'nope'"),
    ("target: {regions: [{centre: [0, 0, 0], size: [1, 1, 1]}]}\n", ["--arm", None], r"--arm: required with --scene"),
    ("target: {regions: [{centre: [0, 0, 0], size: [1, 1, 1]}]}\n", ["--protocol", "thesis"], r"--scene: goes with"),
])
def test_bad_scene_or_option_exits_2_with_one_line(tmp_path, scene_text, args, match):
    (tmp_path / "bad.yaml").write_text(scene_text)
    opts = {"--arm": "ur5", **dict(zip(args[::2], args[1::2]))}
    flat = [x for k, v in opts.items() if v is not None for x in (k, v)]
    res = _run("targets", "--scene", tmp_path / "bad.yaml", *flat, "--n", 2, "--out", tmp_path / "o.jsonl")
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (res.exit_code, res.stderr)
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o.jsonl").exists()


def test_out_is_never_a_foreign_file(tmp_path):
    other = tmp_path / "mine.csv"
    other.write_text("x,y,z\n0,0,0\n")
    for extra in ([], ["--overwrite"]):
        res = _run("targets", "--scene", SCENE, "--arm", "ur5", "--n", 2, "--out", other, *extra)
        assert res.exit_code == 2 and "mine.csv" in res.stderr
    assert other.read_text() == "x,y,z\n0,0,0\n"


def test_evaluate_refuses_a_scenario_file(toy_run, tmp_path):
    out = tmp_path / "s.jsonl"
    mine, _ = generate_scenarios(read_scene(SCENE), get_arm("ur5"), N, 0)
    write_scenarios(out, {"scene": "table-boxes", "arm": "ur5", "seed": 0, "link_radius": 0.03}, mine)
    res = _run("evaluate", toy_run, "--targets", out)
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1, (res.exit_code, res.stderr)
    assert "a scene scenario file" in lines[0] and "scene-reach run" in lines[0]
