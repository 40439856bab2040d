import math

import numpy as np
import pytest

from neuroarm.arms import frame_positions, get_arm, load_arm_file
from neuroarm.errors import UserError

YAML = """
name: two-link
angles: degrees
joints:
  - {d: 0.0, a: 0.5, alpha: 0, lower: -90, upper: 90}
  - {d: 0.0, a: 0.4, alpha: 0, lower: -120, upper: 120}
"""


def test_yaml_and_toml_arm_files(tmp_path):
    y = tmp_path / "arm.yaml"
    y.write_text(YAML)
    arm = get_arm(str(y))
    assert arm.name == "two-link" and arm.n_joints == 2
    assert math.isclose(arm.upper[1], math.radians(120))
    t = tmp_path / "arm.toml"
    t.write_text('name = "t"\n[[joints]]\na = 0.3\n[[joints]]\na = 0.2\n[tool]\noffset = [0.0, 0.0, 0.1]\n')
    arm2 = load_arm_file(t)
    p = np.asarray(frame_positions(arm2, np.zeros((1, 2))))[0]
    np.testing.assert_allclose(p[-1], [0.5, 0, 0], atol=1e-6)


@pytest.mark.parametrize("text, match", [
    ("joints: []", "at least 1 item"),
    ("joints:\n  - {a: x}", "expected a number"),
    ("angles: radians\njoints:\n  - {a: 0.1, lower: 1, upper: 0}", "lower limit"),
    ("joints:\n  - {a: .nan}", "non-finite"),
    ("joints: [", "cannot parse"),
])
def test_bad_arm_files_name_the_problem(tmp_path, text, match):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(UserError, match=match):
        load_arm_file(f)


def test_unknown_arm():
    with pytest.raises(UserError, match="unknown arm"):
        get_arm("nope")


def test_base_pose_in_arm_file_moves_frame_0(tmp_path):
    f = tmp_path / "based.yaml"
    f.write_text("angles: degrees\nbase: {xyz: [1, 2, 3], rpy: [0, 0, 90]}\njoints:\n  - {a: 0.5}\n")
    arm = load_arm_file(f)
    assert arm.base_xyz == (1.0, 2.0, 3.0) and math.isclose(arm.base_rpy[2], math.pi / 2)
    p = np.asarray(frame_positions(arm, np.zeros((1, 1))))[0]
    np.testing.assert_allclose(p, [[1, 2, 3], [1, 2.5, 3]], atol=1e-6)  # x of frame 0 is world y
    assert math.isclose(arm.reach(), 0.5 + math.sqrt(14))
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: {xyz: [1, 2]}\njoints:\n  - {a: 0.5}\n")
    with pytest.raises(UserError, match="'base.xyz': expected 3 numbers"):
        load_arm_file(bad)
