"""The arm file format of docs/arms.md: every documented key does what the table says (FK checked
against the plain NumPy DH product of tests/dh_reference.py), and every rule refuses in one line."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from dh_reference import dh_frame_origins, dh_tool_point
from neuroarm.arms import load_arm_file
from neuroarm.arms.schema import ArmFile, BaseSection, CollisionSection, JointRow, ToolSection
from neuroarm.arms.spec import write_arm_file
from neuroarm.arms.urdf import import_urdf
from neuroarm.cli import app
from neuroarm.errors import UserError

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "arms.md"
EXAMPLES = ROOT / "examples" / "arms"


def arm_of(tmp_path, text: str, name: str = "arm.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return load_arm_file(f)


def documented_keys() -> set[str]:
    table = DOC.read_text().split("## Keys", 1)[1].split("What is refused", 1)[0]
    return {m.group(1) for m in re.finditer(r"^\| `([a-z_.\[\]]+)` \|", table, re.M)}


def schema_keys() -> set[str]:
    keys = {k for k in ArmFile.model_fields if k not in ("tool", "base", "collision")}
    keys |= {f"joints[].{k}" for k in JointRow.model_fields}
    keys |= {f"tool.{k}" for k in ToolSection.model_fields} | {f"base.{k}" for k in BaseSection.model_fields}
    keys |= {f"collision.{k}" for k in CollisionSection.model_fields}
    return keys


def test_the_documented_keys_are_the_schema_keys():
    assert documented_keys() == schema_keys()


TWO = "  - {{a: 0.5{0}}}\n  - {{a: 0.4{1}}}\n"  # a planar two-link arm; {0}, {1}: keys of each row


@pytest.mark.parametrize("key, text, check", [
    ("name", "name: my-arm\njoints:\n  - {a: 0.5}\n", lambda arm: arm.name == "my-arm"),
    ("name", "joints:\n  - {a: 0.5}\n", lambda arm: arm.name == "arm"),  # default: the file's stem
    ("source", "source: my notes\njoints:\n  - {a: 0.5}\n", lambda arm: arm.source == "my notes"),
    ("joints[].name", "joints:\n  - {name: j1, a: 0.5}\n", lambda arm: arm.n_joints == 1),
    ("joints[].d", "joints:\n  - {d: 0.3}\n  - {a: 0.2}\n", None),
    ("joints[].a", "joints:\n" + TWO.format("", ""), None),
    ("joints[].alpha", "angles: degrees\njoints:\n  - {a: 0.5, alpha: 90}\n  - {a: 0.4}\n", None),
    ("joints[].theta_offset", "angles: degrees\njoints:\n" + TWO.format(", theta_offset: 30", ""), None),
    ("joints[].lower", "angles: degrees\njoints:\n" + TWO.format(", lower: -45", ""),
     lambda arm: math.isclose(arm.lower[0], -math.pi / 4) and arm.lower[1] == -math.pi),
    ("joints[].upper", "angles: radians\njoints:\n" + TWO.format(", upper: 1.0", ""),
     lambda arm: arm.upper == (1.0, math.pi)),
    ("joints[].fixed", "angles: degrees\njoints:\n" + TWO.format(", fixed: 20", ""),
     lambda arm: math.isclose(arm.fixed[0], math.radians(20)) and arm.start_pose == arm.fixed),
    ("joints[].active", "joints:\n" + TWO.format(", active: false", ""), lambda arm: arm.active == (False, True)),
    ("start", "angles: degrees\nstart: [10, -20]\njoints:\n" + TWO.format("", ""),
     lambda arm: np.allclose(arm.start_pose, np.radians([10, -20])) and arm.fixed == (0.0, 0.0)),
    ("tool.frame", "tool: {frame: 1}\njoints:\n" + TWO.format("", ""), lambda arm: arm.tool_frame == 1),
    ("tool.offset", "tool: {offset: [0.1, 0.0, 0.2]}\njoints:\n" + TWO.format("", ""), None),
    ("base.xyz", "base: {xyz: [1, 2, 3]}\njoints:\n" + TWO.format("", ""), None),
    ("base.rpy", "angles: degrees\nbase: {rpy: [10, 20, 90]}\njoints:\n" + TWO.format("", ""), None),
    ("angles", "angles: degrees\njoints:\n  - {a: 0.5, alpha: 180}\n", lambda arm: math.isclose(arm.alpha[0], math.pi)),
    ("angles", "angles: radians\njoints:\n  - {a: 0.5, alpha: 3}\n", lambda arm: arm.alpha[0] == 3.0),
    ("collision.link_radii", "collision: {link_radii: [0.05, 0.04, 0]}\njoints:\n" + TWO.format("", ""),
     lambda arm: arm.link_radii == (0.05, 0.04, 0.0) and arm.link_extensions is None),
    ("collision.link_extensions", "collision: {link_extensions: [[0.1, 0], [0, -0.02], [0, 0]]}\njoints:\n"
     + TWO.format("", ""), lambda arm: arm.link_extensions == ((0.1, 0.0), (0.0, -0.02), (0.0, 0.0))),
    ("collision.self_exclude", "collision: {self_exclude: [[0, 2], {links: [1, 3], reason: always touch}]}\n"
     "joints:\n  - {a: 0.5}\n  - {a: 0.4}\n  - {a: 0.3}\n", lambda arm: arm.self_exclude == ((0, 2), (1, 3))),
    ("collision.link_offsets", "collision: {link_offsets: [[0, 0, 0.1], [0, 0.02, 0], [0, 0, 0]]}\njoints:\n"
     + TWO.format("", ""), lambda arm: arm.link_offsets == ((0.0, 0.0, 0.1), (0.0, 0.02, 0.0), (0.0, 0.0, 0.0))),
])
def test_each_documented_key(tmp_path, key, text, check):
    assert key in documented_keys()
    arm = arm_of(tmp_path, text)
    if check is not None:
        assert check(arm)
    # whatever the key, the simulator's FK of the read arm is the plain DH product of what the file says
    from neuroarm.arms import frame_positions

    q = np.random.default_rng(0).uniform(-1, 1, (5, arm.n_joints))
    ours = np.asarray(frame_positions(arm, q), np.float64)
    for qi, p in zip(q, ours):
        np.testing.assert_allclose(p, dh_frame_origins(arm, qi), atol=2e-6)


def test_keys_move_the_tool_as_documented(tmp_path):
    """Independent numbers for the geometric keys (not the DH product of the read arm)."""
    tool = lambda text: dh_tool_point(arm_of(tmp_path, text), np.zeros(2))  # noqa: E731
    np.testing.assert_allclose(tool("joints:\n" + TWO.format("", "")), [0.9, 0, 0], atol=1e-12)
    np.testing.assert_allclose(tool("joints:\n  - {d: 0.3}\n  - {a: 0.2}\n"), [0.2, 0, 0.3], atol=1e-12)
    np.testing.assert_allclose(tool("angles: degrees\njoints:\n" + TWO.format(", theta_offset: 90", "")),
                               [0, 0.9, 0], atol=1e-12)
    np.testing.assert_allclose(tool("tool: {frame: 1, offset: [0.1, 0.0, 0.2]}\njoints:\n" + TWO.format("", "")),
                               [0.6, 0, 0.2], atol=1e-12)
    np.testing.assert_allclose(tool("base: {xyz: [1, 2, 3]}\njoints:\n" + TWO.format("", "")), [1.9, 2, 3], atol=1e-12)
    np.testing.assert_allclose(tool("angles: degrees\nbase: {rpy: [0, 0, 90]}\njoints:\n" + TWO.format("", "")),
                               [0, 0.9, 0], atol=1e-12)  # yaw 90 deg turns frame 0's x onto the world's y


@pytest.mark.parametrize("text, match", [
    ("joints:\n  - {a: 0.5, alpha: 90}\n", r"joint 1 'alpha' is an angle but the file gives no unit; add 'angles: degrees'"),
    ("start: [0.1]\njoints:\n  - {a: 0.5}\n", r"'start' is an angle but the file gives no unit"),
    ("base: {rpy: [0, 0, 90]}\njoints:\n  - {a: 0.5}\n", r"'base.rpy' is an angle but the file gives no unit"),
    ("angles: deg\njoints:\n  - {a: 0.5}\n", r"'angles': Input should be 'degrees' or 'radians'"),
    ("angles: degrees\njoints:\n  - {a: 0.5, alhpa: 90}\n", r"unknown key 'alhpa' in joint 1 \(did you mean 'alpha'\?\)"),
    ("strat: [0]\njoints:\n  - {a: 0.5}\n", r"unknown key 'strat' \(did you mean 'start'\?\)"),
    ("joints:\n  - {a: 0.5}\ntool: {ofset: [0, 0, 0]}\n", r"unknown key 'ofset' in 'tool' \(did you mean 'offset'\?\)"),
    ("joints:\n  - {a: 0.5}\nzzz: 1\n",
     r"unknown key 'zzz' \(known keys: name, angles, source, joints, start, tool, base, collision\)"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_radius: [0.1, 0.1]}\n",
     r"unknown key 'link_radius' in 'collision' \(did you mean 'link_radii'\?\)"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_radii: [0.1]}\n", r"'link_radii' has 1 entries, expected 2"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_radii: [0.1, -0.1]}\n",
     r"'collision.link_radii.1': Input should be greater than or equal to 0"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_radii: [0.1, .nan]}\n", r"'collision.link_radii.1': non-finite"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_extensions: [[0, 0]]}\n", r"'link_extensions' has 1 entries, expected 2"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_extensions: [[0, 0], [0.1]]}\n",
     r"'collision.link_extensions.1': expected \[start, end\] in metres"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_extensions: [[-0.3, -0.3], [0, 0]]}\n",
     r"link 0 extension \[-0.3, -0.3\] shortens the link \(0.5 m\) past its other end"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_offsets: [[0, 0, 0]]}\n", r"'link_offsets' has 1 entries, expected 2"),
    ("joints:\n  - {a: 0.5}\ncollision: {extra_capsules: [{frame: 1, p0: [0, 0, 0], p1: [0, 0.1, 0], radiu: 0.1}]}\n",
     r"unknown key 'radiu' in 'collision.extra_capsules.0' \(did you mean 'radius'\?\)"),
    ("joints:\n  - {a: 0.5}\ncollision: {extra_capsules: [{frame: 2, p0: [0, 0, 0], p1: [0, 0.1, 0], radius: 0.1}]}\n",
     r"extra capsule 0 frame 2 must be a DH frame 1..1"),
    ("joints:\n  - {a: 0.5}\ncollision: {extra_capsules: [{frame: 1, p0: [0, 0], p1: [0, 0.1, 0], radius: 0.1}]}\n",
     r"'collision.extra_capsules.0.p0': expected 3 numbers"),
    ("joints:\n  - {a: 0.5}\ncollision: {link_offsets: [[0, 0, 0], [0, 0]]}\n",
     r"'collision.link_offsets.1': expected 3 numbers"),
    ("joints:\n  - {a: 0.5}\n  - {a: 0.4}\ncollision: {self_exclude: [[0, 3]]}\n",
     r"self_exclude pair \[0, 3\] needs 0 <= i < j <= 2"),
    ("joints:\n  - {a: 0.5}\n  - {a: 0.4}\ncollision: {self_exclude: [[2, 0]]}\n", r"self_exclude pair \[2, 0\] needs"),
    ("joints:\n  - {a: 0.5}\n  - {a: 0.4}\ncollision: {self_exclude: [[0, 2], [0, 2]]}\n", r"listed twice"),
    ("joints:\n  - {a: 0.5}\n  - {a: 0.4}\ncollision: {self_exclude: [[0, 1.5]]}\n",
     r"'collision.self_exclude.0': expected 2 capsule indices"),
    ("joints:\n  - {a: 0.5}\n  - {a: 0.4}\ncollision: {self_exclude: [{links: [0, 2], why: x}]}\n",
     r"'collision.self_exclude.0': expected \[i, j\] or"),
    ("angles: degrees\nstart: [0, 0]\njoints:\n  - {a: 0.5}\n", r"'start' has 2 angles, the arm has 1 joints"),
    ("angles: degrees\nstart: [100]\njoints:\n  - {a: 0.5, lower: -90, upper: 90}\n", r"joint 1 start .* outside"),
    ("angles: degrees\njoints:\n  - {a: 0.5, fixed: 100, upper: 90}\n", r"joint 1 fixed value .* outside"),
    ("joints:\n  - {a: '0.5'}\n", r"joint 1 'a': expected a number, got '0.5'"),
    ("joints:\n  - {a: true}\n", r"joint 1 'a': expected a number, got True"),
    ("joints:\n  - {d: .inf}\n", r"joint 1 'd': non-finite number"),
    ("joints:\n  - {a: 0.5, active: 1}\n", r"joint 1 'active': Input should be a valid boolean"),
    ("joints:\n  - {a: 0.5}\ntool: {frame: 2}\n", r"tool_frame 2 outside 0..1"),
    ("joints:\n  - {a: 0.5}\ntool: {frame: 1.5}\n", r"'tool.frame': Input should be a valid integer"),
    ("joints: 3\n", r"'joints': Input should be a valid list"),
    ("- 1\n", r"expected a mapping"),
    ("name: x\n", r"missing key 'joints'"),
    ("joints:\n  - {}\n  - {}\n", r"degenerate arm: the tool point does not move"),
    ("joints:\n  - {d: 0.5}\n", r"degenerate arm"),  # reach 0.5 m along the joint axis, but the tool never moves
    ("joints:\n  - {a: 0.5, active: false}\n", r"degenerate arm"),
])
def test_refused_in_one_line(tmp_path, text, match):
    with pytest.raises(UserError, match=match) as err:
        arm_of(tmp_path, text)
    assert "\n" not in str(err.value)


def test_degree_file_without_unit_exits_2_with_one_line(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("joints:\n  - {a: 0.5, alpha: 90, lower: -90, upper: 90}\n  - {a: 0.4}\n")
    res = CliRunner().invoke(app, ["targets", "--arm", str(f), "--n", "5", "--out", str(tmp_path / "t.csv")])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "mine.yaml: joint 1 'alpha' is an angle but the file gives no unit" in lines[0]


def test_written_file_reads_back_with_its_start(tmp_path):
    arm = load_arm_file(EXAMPLES / "three-joint.yaml")
    out = tmp_path / "copy.yaml"
    write_arm_file(arm, out)
    assert load_arm_file(out) == arm
    np.testing.assert_allclose(np.degrees(arm.start_pose), [0, 45, -90], atol=1e-12)


def test_worked_examples(tmp_path):
    """docs/arms.md: the 3-joint file's tool point at q = 0, and the URDF import of the same arm puts
    the tool point where the hand-written DH file does, pose for pose."""
    doc = DOC.read_text()
    yaml_block = doc.split("```yaml\n", 1)[1].split("```", 1)[0]
    arm = arm_of(tmp_path, yaml_block, "three-joint.yaml")
    assert arm == load_arm_file(EXAMPLES / "three-joint.yaml").__class__(
        **{**load_arm_file(EXAMPLES / "three-joint.yaml").__dict__, "source": arm.source})
    np.testing.assert_allclose(dh_tool_point(arm, np.zeros(3)), [0.75, 0, 0.25], atol=1e-12)
    imported = import_urdf(EXAMPLES / "three_joint.urdf").arm
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(arm.lower, arm.upper)
        np.testing.assert_allclose(dh_tool_point(imported, q), dh_tool_point(arm, q), atol=1e-9)
    written = tmp_path / "three_joint.yaml"
    write_arm_file(imported, written, ("yaw", "shoulder", "elbow"))
    assert load_arm_file(written) == imported


@pytest.mark.parametrize("path", sorted((ROOT / "src" / "neuroarm" / "arms" / "data").glob("*.yaml"))
                         + sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_arm_files_follow_the_rules(path):
    arm = load_arm_file(path)
    text = path.read_text()
    assert re.search(r"^angles: (degrees|radians)$", text, re.M) and re.search(r"^start: \[", text, re.M)
    assert arm.start is not None and arm.reach() > 0.1
