"""Every bad input of issue 19 parts 4 and 5, one row each: a command line that must exit 2 with one
line on stderr naming the option, field or file, and write nothing.

The commands run in-process (typer's runner, the CLI's own error handler), so JAX is imported once
for the whole table. Input files are made in a fresh directory per row; the row passes only if
that directory holds exactly the same files, with the same bytes, after the command.
"""

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dh_reference import dh_tool_point
from neuroarm.arms import get_arm
from neuroarm.cli import app

LATIN1 = "protocol: toy-reach\n# caf\xe9\n".encode("latin-1")  # 0xe9 alone is not UTF-8
PLANAR = get_arm("planar2")  # toy-reach's arm
START_TOOL = dh_tool_point(PLANAR, (0.0, math.pi / 2))  # toy-reach's start pose (0, 90 deg)


def _inputs(d: Path, run: Path) -> None:
    files = {
        "evals_true.yaml": b"protocol: toy-reach\nevals: true\n",
        "sigma_inf.yaml": b"protocol: toy-reach\nsigma0: .inf\n",
        "dup.yaml": b"protocol: toy-reach\nevals: 600\nevals: 900\n",
        "latin1.yaml": LATIN1,
        "hidden.yaml": b"protocol: toy-reach\nhidden: [100000]\n",
        "far.csv": b"x,y,z\n0.5,0,0\n2,0,0\n",
        "inner.csv": b"x,y,z\n0.5,0,0\n0.02,0.01,0\n",  # planar2 (0.5 + 0.4 m): nothing closer than 0.1 m
        "latin1.csv": b"x,y,z\n0.5,0,0 # \xe9\n",
        "holds_target.csv": b"x,y,z,ox,oy,oz,radius\n0.6,0.2,0,0.6,0.25,0,0.1\n",
        "holds_start.csv": ("x,y,z,ox,oy,oz,radius\n0.6,-0.2,0,%f,%f,0,0.05\n" % tuple(START_TOOL[:2])).encode(),
        "arm_latin1.yaml": "name: caf\xe9\n".encode("latin-1"),
        "arm_dup.yaml": b"name: a\nname: b\n",
        "robot.urdf": '<robot name="caf\xe9"><link name="a"/></robot>'.encode("latin-1"),
        "sweep_dup.yaml": b"base: {protocol: toy-reach}\nruns: 1\nruns: 2\n",
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    bad_run = d / "run_latin1"
    shutil.copytree(run, bad_run)
    meta = (bad_run / "controller.json").read_bytes()
    (bad_run / "controller.json").write_bytes(b'{"note": "\xe9", ' + meta.lstrip()[1:])


EVOLVE = ["evolve", "--protocol", "toy-reach", "--evals", "40", "--out", "{d}/out", "--no-progress", "--no-report"]
ROWS = [  # (id, command line, what the one line must name)
    ("sigma0-inf", EVOLVE + ["--sigma0", "inf"], r"'sigma0': Input should be a finite number"),
    ("sigma0-nan", EVOLVE + ["--sigma0", "nan"], r"'sigma0'"),
    ("minutes-inf", EVOLVE + ["--minutes", "inf"], r"'minutes': Input should be a finite number"),
    ("minutes-huge", EVOLVE + ["--minutes", "1e300"], r"'minutes': .*less than or equal to 1000000"),
    ("checkpoint-inf", EVOLVE + ["--checkpoint-every", "inf"], r"'checkpoint_every_s'"),
    ("set-sigma0-negative", EVOLVE + ["--set", "cmaes.sigma0=-1"], r"--set cmaes.sigma0=-1: must be > 0"),
    ("set-sigma0-inf", EVOLVE + ["--set", "cmaes.sigma0=.inf"], r"'algo_params': .*sigma0: expected a finite number"),
    ("set-sigma0-bool", EVOLVE + ["--set", "cmaes.sigma0=true"], r"cmaes.sigma0=true: expected a number"),
    ("yaml-evals-true", ["evolve", "--config", "{d}/evals_true.yaml", "--out", "{d}/out"], r"field 'evals': .*expected a number"),
    ("yaml-sigma0-inf", ["evolve", "--config", "{d}/sigma_inf.yaml", "--out", "{d}/out"], r"field 'sigma0': .*finite"),
    ("yaml-duplicate-key", ["evolve", "--config", "{d}/dup.yaml", "--out", "{d}/out"], r"dup.yaml: .*line 3: duplicate key 'evals'"),
    ("yaml-not-utf8", ["evolve", "--config", "{d}/latin1.yaml", "--out", "{d}/out"], r"latin1.yaml: not UTF-8"),
    ("yaml-hidden-too-wide", ["evolve", "--config", "{d}/hidden.yaml", "--out", "{d}/out"], r"field 'hidden': .*at most"),
    ("hidden-too-many", EVOLVE + ["--hidden", ",".join(["4"] * 17)], r"'hidden': .*at most 16 hidden layers"),
    ("evals-beyond-int32", EVOLVE[:3] + ["--evals", "99999999999999999999"] + EVOLVE[5:], r"'evals': .*less than or equal"),
    ("popsize-beyond-memory", EVOLVE + ["--popsize", "1000000000"], r"population 1000000000 x 100 targets x 10 steps .*GiB \(estimate\)"),
    ("targets-beyond-reach", EVOLVE + ["--train-targets", "{d}/far.csv"], r"far.csv: row 3: .*outside the reach"),
    ("targets-inside-inner-shell", EVOLVE + ["--train-targets", "{d}/inner.csv"], r"inner.csv: row 3: .*shell of 0.100"),
    ("targets-not-utf8", EVOLVE + ["--train-targets", "{d}/latin1.csv"], r"latin1.csv: not UTF-8"),
    ("evaluate-obstacle-holds-target", ["evaluate", "{run}", "--targets", "{d}/holds_target.csv"], r"row 2: .*holds the target"),
    ("evaluate-obstacle-holds-start", ["evaluate", "{run}", "--targets", "{d}/holds_start.csv"], r"row 2: .*holds the start tool"),
    ("arm-not-utf8", EVOLVE + ["--arm", "{d}/arm_latin1.yaml"], r"arm_latin1.yaml: not UTF-8"),
    ("arm-duplicate-key", EVOLVE + ["--arm", "{d}/arm_dup.yaml"], r"arm_dup.yaml: .*duplicate key 'name'"),
    ("urdf-not-utf8", ["arms", "--import", "{d}/robot.urdf"], r"robot.urdf: not valid XML \(not UTF-8"),
    ("controller-json-not-utf8", ["evaluate", "{d}/run_latin1"], r"controller.json: not UTF-8"),
    ("sweep-duplicate-key", ["sweep", "{d}/sweep_dup.yaml", "--out", "{d}/out"], r"sweep_dup.yaml: .*duplicate key 'runs'"),
    ("rl-minutes-inf", ["rl-baseline", "--algo", "ppo", "--minutes", "inf", "--out", "{d}/out"], r"'minutes'"),
    ("targets-out-under-a-file", ["targets", "--protocol", "toy-reach", "--n", "5", "--out", "{d}/far.csv/t.csv"],
     r"cannot write .*t.csv: .*far.csv is not a directory"),
    ("targets-out-unwritable", ["targets", "--protocol", "toy-reach", "--n", "5", "--out", "/proc/neuroarm-t.csv"],
     r"cannot write /proc/neuroarm-t.csv"),
    ("evaluate-out-under-a-file", ["evaluate", "{run}", "--out", "{d}/far.csv/r.csv"], r"--out .*far.csv/r.csv: no directory"),
]


def _tree(d: Path) -> dict:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None) for p in sorted(d.rglob("*"))}


@pytest.mark.parametrize("args, match", [r[1:] for r in ROWS], ids=[r[0] for r in ROWS])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(toy_run, tmp_path, args, match):
    _inputs(tmp_path, toy_run)
    before = _tree(tmp_path)
    result = CliRunner().invoke(app, [a.format(d=tmp_path, run=toy_run) for a in args])
    lines = result.stderr.strip().splitlines()
    assert result.exit_code == 2, (result.exit_code, result.stdout, result.stderr, result.exception)
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert re.search(match, lines[0]), lines[0]
    assert _tree(tmp_path) == before


def test_a_byte_order_mark_is_accepted(tmp_path):
    """Part 5: the same files with a UTF-8 byte-order mark read as without it."""
    from neuroarm.arms.spec import load_arm_file, write_arm_file
    from neuroarm.experiments.config import config_from_yaml
    from neuroarm.tasks import read_scenarios_csv

    bom = b"\xef\xbb\xbf"
    (tmp_path / "c.yaml").write_bytes(bom + b"protocol: toy-reach\nevals: 600\n")
    assert config_from_yaml(tmp_path / "c.yaml").evals == 600
    (tmp_path / "t.csv").write_bytes(bom + b"x,y,z,ox,oy,oz,radius\n0.5,0,0,0.3,0.3,0,0.05\n")
    targets, obstacles = read_scenarios_csv(tmp_path / "t.csv")
    np.testing.assert_array_equal(targets, [[0.5, 0, 0]])
    np.testing.assert_array_equal(obstacles, [[[0.3, 0.3, 0, 0.05]]])
    write_arm_file(PLANAR, tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_bytes(bom + (tmp_path / "a.yaml").read_bytes())
    assert load_arm_file(tmp_path / "b.yaml").a == load_arm_file(tmp_path / "a.yaml").a == PLANAR.a


def test_obstacles_are_checked_against_each_episodes_start_pose():
    """One start pose per episode (a protocol that draws them): row 3's sphere holds its own start's
    tool point (NumPy DH reference), row 2's does not."""
    from neuroarm.errors import UserError
    from neuroarm.experiments.setup import check_clear

    starts = np.array([[0.0, 0.0], [0.0, math.pi / 2]])
    tool = dh_tool_point(PLANAR, starts[1])
    targets = np.array([[0.0, 0.6, 0.0], [0.0, 0.6, 0.0]])
    obstacles = np.array([[[*tool, 0.05]], [[*tool, 0.05]]])
    with pytest.raises(UserError, match=r"s.csv: row 3: .*holds the start tool position"):
        check_clear(PLANAR, targets, obstacles, starts, "s.csv")
    check_clear(PLANAR, targets[:1], obstacles[:1], starts[:1], "s.csv")
