"""PUMA 560 and UR5 presets against forward kinematics stated in, or derived by hand from, their sources."""

import importlib.resources
import math

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm, load_arm_file, tool_position
from neuroarm.arms.presets import PRESETS


def flange(name: str, q_deg) -> np.ndarray:
    return np.asarray(tool_position(get_arm(name), jnp.radians(jnp.asarray(q_deg, jnp.float32))))


def test_puma560_qz_and_qn_match_corke():
    # Corke, Robotics, Vision and Control (2011) §7.1.2: p560.fkine(qz) and p560.fkine(qn) translations
    np.testing.assert_allclose(flange("puma560", [0, 0, 0, 0, 0, 0]), [0.4521, -0.15005, 0.4318], atol=1e-5)
    np.testing.assert_allclose(flange("puma560", [0, 45, 180, 0, 45, 0]), [0.5963, -0.15005, -0.01435], atol=1e-4)


def test_puma560_start_pose_is_the_toolbox_qn():
    arm = get_arm("puma560")
    # joint 3 at -180 deg: the toolbox's +180 lies outside the [-225, 45] deg limit, same pose
    np.testing.assert_allclose(np.degrees(arm.start_pose), [0, 45, -180, 0, 45, 0], atol=1e-9)
    np.testing.assert_allclose(np.asarray(tool_position(arm, jnp.asarray(arm.start_pose, jnp.float32))),
                               flange("puma560", [0, 45, 180, 0, 45, 0]), atol=1e-6)
    np.testing.assert_allclose(np.degrees(arm.lower), [-160, -45, -225, -110, -100, -266], atol=1e-9)
    np.testing.assert_allclose(np.degrees(arm.upper), [160, 225, 45, 170, 100, 266], atol=1e-9)


def test_ur5_zero_pose_is_stretched_along_minus_x():
    # UR DH at q = 0: x = a2 + a3, y = -(d4 + d6), z = d1 - d5
    np.testing.assert_allclose(flange("ur5", [0] * 6), [-(0.425 + 0.39225), -(0.10915 + 0.0823), 0.089159 - 0.09465],
                               atol=1e-6)


def test_ur5_start_pose_by_hand():
    # (0, -90, 90, -90, -90, 0) deg: upper arm straight up (d1 + 0.425), forearm back along -x
    # (0.39225), wrist 1 offset d4 along -y, wrist 2 offset d5 along -x, flange d6 straight down
    np.testing.assert_allclose(flange("ur5", [0, -90, 90, -90, -90, 0]),
                               [-(0.39225 + 0.09465), -0.10915, 0.089159 + 0.425 - 0.0823], atol=1e-6)
    np.testing.assert_allclose(np.degrees(get_arm("ur5").start_pose), [0, -90, 90, -90, -90, 0], atol=1e-9)


@pytest.mark.parametrize("name, cites", [("puma560", "Corke"), ("ur5", "Universal Robots")])
def test_presets_load_the_packaged_files_and_name_their_source(name, cites):
    path = importlib.resources.files("neuroarm.arms") / "data" / f"{name}.yaml"
    assert path.is_file()
    arm = get_arm(name)
    assert arm == load_arm_file(path) and arm.name == name and name in PRESETS  # MuJoCo FK test covers PRESETS
    assert cites in arm.source
    assert arm.n_joints == 6 and arm.tool_frame == 6 and arm.tool_offset == (0.0, 0.0, 0.0)
    assert all(math.isclose(v, 0.0, abs_tol=1e-12) for v in arm.theta_offset)
