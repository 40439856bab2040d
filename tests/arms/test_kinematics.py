import math

import jax.numpy as jnp
import mujoco
import numpy as np
import dataclasses

import pytest
from dh_reference import dh_frame_origins, dh_tool_point

from neuroarm.arms import frame_positions, get_arm, tool_position
from neuroarm.arms.mjcf import arm_to_mjcf
from neuroarm.arms.presets import PRESETS


def mujoco_frames(arm, q: np.ndarray) -> np.ndarray:
    """Frame origins from MuJoCo's own kinematics on the MJCF built from the same DH table."""
    model = mujoco.MjModel.from_xml_string(arm_to_mjcf(arm))
    data = mujoco.MjData(model)
    out = np.zeros((q.shape[0], arm.n_joints + 1, 3))
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"frame{k}") for k in range(1, arm.n_joints + 1)]
    for n, qn in enumerate(q):
        data.qpos[:] = qn
        mujoco.mj_kinematics(model, data)
        out[n, 1:] = data.xpos[ids]
    return out


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_frame_positions_match_mujoco(name):
    arm = get_arm(name)
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.lower, arm.upper, size=(64, arm.n_joints))
    ours = np.asarray(frame_positions(arm, q))
    assert ours.shape == (64, arm.n_joints + 1, 3)
    np.testing.assert_allclose(ours, mujoco_frames(arm, q), atol=2e-6)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_frames_and_tool_match_a_numpy_dh_matrix_product_with_base_pose_and_tool_offset(name):
    # the presets have an identity base and no tool offset: move both so those terms are tested too
    arm = dataclasses.replace(get_arm(name), base_xyz=(0.1, -0.2, 0.3), base_rpy=(0.2, -0.4, 0.7),
                              tool_offset=(0.02, -0.03, 0.05))
    q = np.random.default_rng(1).uniform(arm.lower, arm.upper, size=(32, arm.n_joints))
    np.testing.assert_allclose(np.asarray(frame_positions(arm, q)), [dh_frame_origins(arm, qn) for qn in q], atol=3e-6)
    np.testing.assert_allclose(np.asarray(tool_position(arm, jnp.asarray(q, jnp.float32))),
                               [dh_tool_point(arm, qn) for qn in q], atol=3e-6)


def test_frame_positions_accepts_numpy_and_jax_and_checks_shape():
    arm = get_arm("oscar6")
    q = np.zeros((3, 6))
    np.testing.assert_allclose(np.asarray(frame_positions(arm, q)), np.asarray(frame_positions(arm, jnp.asarray(q))))
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        frame_positions(arm, np.zeros((3, 5)))


def test_oscar6_wrist_centre_chain_is_46_51_50_cm():
    arm = get_arm("oscar6-wrist")
    p = np.asarray(frame_positions(arm, np.zeros((1, 6))))[0]
    assert math.isclose(np.linalg.norm(p[1] - p[0]), 0.46, abs_tol=1e-6)
    assert math.isclose(np.linalg.norm(p[2] - p[1]), 0.51, abs_tol=1e-6)
    assert math.isclose(np.linalg.norm(p[4] - p[3]), 0.50, abs_tol=1e-6)
    np.testing.assert_allclose(np.asarray(tool_position(arm, jnp.zeros(6))), p[4], atol=1e-6)


def test_thesis6_zero_pose_points_up_80_cm_and_pitch_moves_forward():
    arm = get_arm("thesis6")
    tip = np.asarray(tool_position(arm, jnp.zeros(6)))
    np.testing.assert_allclose(tip, [0, 0, 0.80], atol=1e-6)
    q = np.zeros(6)
    q[1] = math.radians(90)  # shoulder pitched forward: arm horizontal along +x
    np.testing.assert_allclose(np.asarray(tool_position(arm, jnp.asarray(q))), [0.60, 0, 0.20], atol=1e-6)
    assert arm.gripper is not None and math.isclose(arm.gripper.upper, math.pi / 2)


def test_sincos_matches_numpy_float64():
    from neuroarm.arms.kinematics import sincos

    x = np.linspace(-20, 20, 200001, dtype=np.float32)
    s, c = sincos(jnp.asarray(x))
    np.testing.assert_allclose(np.asarray(s), np.sin(x.astype(np.float64)), atol=2e-7)
    np.testing.assert_allclose(np.asarray(c), np.cos(x.astype(np.float64)), atol=2e-7)
