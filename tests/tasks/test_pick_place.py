"""Pick-and-place routines: grasp tolerance, carrying, release, outcome attribution."""

import dataclasses
import math

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm, tool_position
from neuroarm.baselines import expert_demonstrations
from neuroarm.experiments.protocols import THESIS_START
from neuroarm.tasks.pick_place import (GRASP_TOLERANCE, OBJECT_SIZE, OUTCOMES, PickPlace, contact_angle, outcomes,
                                       scripted)

ARM = get_arm("thesis6")
FLOOR_POINT = np.array([[0.33, 0.08, 0.0]])


def stay(q0, goal):
    """A move routine that does not move."""
    return q0


@pytest.fixture(scope="module")
def floor_pose():
    """A pose with the tool on the floor at FLOOR_POINT (IK)."""
    q = expert_demonstrations(ARM, FLOOR_POINT, THESIS_START)["q"][0]
    assert np.linalg.norm(np.asarray(tool_position(ARM, q[None].astype(np.float32)))[0] - FLOOR_POINT[0]) < 1e-3
    return tuple(float(v) for v in q)


def _state(pp, obj_xy, target_xy):
    return pp.reset(jnp.asarray(obj_xy, jnp.float32).reshape(2, 1), jnp.asarray(target_xy, jnp.float32).reshape(2, 1))


def test_contact_angle_puts_fingertips_on_the_cube_faces():
    phi = contact_angle(0.06)
    assert 0.06 * math.cos(phi) == pytest.approx(OBJECT_SIZE / 2)
    assert 0 < phi < math.pi / 2


@pytest.mark.parametrize("offset, caught", [(0.9 * GRASP_TOLERANCE, True), (1.1 * GRASP_TOLERANCE, False)])
def test_grasp_holds_only_within_the_tolerance(floor_pose, offset, caught):
    pp = PickPlace(ARM, floor_pose, stay, return_to_start=False)
    s = pp.apply(_state(pp, FLOOR_POINT[0, :2] + [offset, 0.0], [0.3, -0.2]), jnp.asarray([1]))
    assert bool(s.held[0]) is caught and bool(s.grasp_failed[0]) is (not caught)
    expected = pp.contact if caught else ARM.gripper.upper
    np.testing.assert_allclose(np.asarray(s.fingers[:, 0]), expected, rtol=1e-6)


def test_held_object_travels_with_the_tool_and_drops_below_it(floor_pose):
    pp = PickPlace(ARM, THESIS_START, stay, return_to_start=True)
    # start where the object is (a floor pose), then return to THESIS_START after the grasp
    s = pp.reset(jnp.asarray(FLOOR_POINT[0, :2], jnp.float32).reshape(2, 1), jnp.asarray([[0.3], [-0.2]], jnp.float32))
    s = dataclasses.replace(s, q=jnp.asarray(floor_pose, jnp.float32).reshape(-1, 1))
    s = pp.apply(s, jnp.asarray([1]))
    np.testing.assert_allclose(np.asarray(s.q[:, 0]), THESIS_START, atol=1e-6)
    start_tool = np.asarray(tool_position(ARM, np.asarray([THESIS_START], np.float32)))[0]
    assert bool(s.held[0])
    np.testing.assert_allclose(np.asarray(s.obj[:, 0]), start_tool[:2], atol=1e-6)
    s = pp.apply(s, jnp.asarray([3]))
    assert not bool(s.held[0]) and float(s.fingers[0, 0]) == 0.0
    np.testing.assert_allclose(np.asarray(s.obj[:, 0]), start_tool[:2], atol=1e-6)


def test_outcomes_are_counted_once_in_order(floor_pose):
    """stay + start over the object: grasp works, the object drops where it was -> inaccurate release;
    stay from the thesis start pose: the grasp misses; a supervisor that always grasps: wrong sub-task."""
    obj, target = FLOOR_POINT[0, :2].reshape(2, 1), np.array([[0.3], [-0.2]])
    obj, target = jnp.asarray(obj, jnp.float32), jnp.asarray(target, jnp.float32)
    over = PickPlace(ARM, floor_pose, stay, return_to_start=False)
    state, x, choices = over.run(obj, target, scripted)
    assert x.shape == (4, 12, 1) and choices[:, 0].tolist() == [0, 1, 2, 3]
    assert OUTCOMES[int(outcomes(over, state, choices)[0])] == "inaccurate_release"
    start = PickPlace(ARM, THESIS_START, stay)
    state, _, choices = start.run(obj, target, scripted)
    assert OUTCOMES[int(outcomes(start, state, choices)[0])] == "failed_grasp"
    state, _, choices = start.run(obj, target, lambda k, x: jnp.ones(x.shape[1:], jnp.int32))
    assert OUTCOMES[int(outcomes(start, state, choices)[0])] == "wrong_subtask"


def test_observation_layout(floor_pose):
    pp = PickPlace(ARM, floor_pose, stay)
    x = pp.observe(_state(pp, [0.3, 0.1], [0.35, -0.1]))
    np.testing.assert_allclose(np.asarray(x[:, 0]), [0.3, 0.1, 0.35, -0.1, *floor_pose, 0.0, 0.0], atol=1e-6)


def test_world_needs_a_gripper():
    with pytest.raises(ValueError, match="gripper"):
        PickPlace(get_arm("oscar6"), (0.0,) * 6, stay)
