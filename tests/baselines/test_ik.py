"""Numerical IK against forward kinematics: solutions must place the tool exactly, within limits."""

import math

import numpy as np
import pytest

from neuroarm.arms import frame_positions, get_arm
from neuroarm.baselines import expert_demonstrations, solve_ik
from neuroarm.baselines.ik import POS_TOL, ik_restarts
from neuroarm.arms.kinematics import tool_position
from neuroarm.experiments.protocols import THESIS_START, get_protocol


def _approach(arm, q):
    """Gripper axis from the last two frame origins (thesis6: frame 6 = frame 5 + d6 * z5, z6 = z5)."""
    p = np.asarray(frame_positions(arm, q))
    v = p[:, 6] - p[:, 5]
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_position_ik_reaches_forward_kinematics_of_random_poses():
    arm = get_arm("thesis6")
    rng = np.random.default_rng(3)
    q_true = rng.uniform(arm.lower, arm.upper, (40, 6))
    targets = np.asarray(frame_positions(arm, q_true))[:, -1]
    q, err, _ = solve_ik(arm, targets, q0=THESIS_START)
    tool = np.asarray(frame_positions(arm, q))[:, -1]
    assert np.all(np.linalg.norm(tool - targets, axis=1) < 2e-4)
    assert np.all(err < 2e-4)
    assert np.all((q >= np.asarray(arm.lower) - 1e-6) & (q <= np.asarray(arm.upper) + 1e-6))


def test_position_only_ik_solves_what_the_full_residual_solves():
    """The scene generator's IK (position_only): each restart's solution places the tool where its
    position error says, and about as many targets get a solution as with the full residual."""
    import jax.numpy as jnp

    arm = get_arm("thesis6")
    rng = np.random.default_rng(5)
    targets = np.asarray(tool_position(arm, jnp.asarray(rng.uniform(arm.lower, arm.upper, (48, 6)), jnp.float32)))
    full = ik_restarts(arm, targets, q0=THESIS_START, restarts=4)
    fast = ik_restarts(arm, targets, q0=THESIS_START, restarts=4, position_only=True)
    tool = np.asarray(tool_position(arm, jnp.asarray(fast[0].reshape(-1, 6), jnp.float32))).reshape(48, 4, 3)
    np.testing.assert_allclose(np.linalg.norm(tool - targets[:, None], axis=-1), fast[1], atol=2e-6)
    assert not fast[2].any()
    solved = [int((r[1] < POS_TOL).any(axis=1).sum()) for r in (full, fast)]
    assert solved[1] >= 44 and abs(solved[0] - solved[1]) <= 2, solved
    with pytest.raises(ValueError, match="no approach"):
        ik_restarts(arm, targets, approach=np.tile([0.0, 0.0, -1.0], (48, 1)), position_only=True)


def test_locked_joint_keeps_its_start_value():
    arm = get_arm("thesis6")
    targets = get_protocol("thesis-multistep").train_targets()[:10]
    q, _, _ = solve_ik(arm, targets, q0=THESIS_START, locked=(5,))
    np.testing.assert_allclose(q[:, 5], THESIS_START[5], atol=1e-7)


def test_expert_demonstrations_approach_training_targets_from_directly_above():
    arm = get_arm("thesis6")
    targets = get_protocol("thesis-multistep").train_targets()
    demo = expert_demonstrations(arm, targets, THESIS_START)
    tool = np.asarray(frame_positions(arm, demo["q"]))[:, -1]
    assert np.all(np.linalg.norm(tool - targets, axis=1) < 1e-4)
    np.testing.assert_allclose(demo["pitch"], 0.0)
    np.testing.assert_allclose(_approach(arm, demo["q"]), np.tile([0, 0, -1.0], (50, 1)), atol=2e-3)


def test_pitch_changes_step_by_step_where_straight_down_has_no_solution():
    arm = get_arm("thesis6")
    # Wrist 0.1 m above a floor point 0.52 m away is 0.53 m from the shoulder: beyond upper arm + forearm (0.5 m).
    targets = np.array([[0.52, 0.0, 0.0], [0.3, 0.1, 0.0]])
    demo = expert_demonstrations(arm, targets, THESIS_START)
    assert demo["pitch"][0] > 0 and demo["pitch"][1] == 0
    assert math.isclose(math.degrees(demo["pitch"][0]) % 5, 0, abs_tol=1e-9)
    tool = np.asarray(frame_positions(arm, demo["q"]))[:, -1]
    assert np.all(np.linalg.norm(tool - targets, axis=1) < 1e-4)
    a = _approach(arm, demo["q"][:1])[0]
    assert math.isclose(math.acos(-a[2]), demo["pitch"][0], abs_tol=3e-3)
