import math

import jax.numpy as jnp
import numpy as np
import pytest
from dh_reference import dh_tool_point

from neuroarm.arms import get_arm
from neuroarm.tasks import FloorSector, ReachTask, distance, read_targets_csv, write_targets_csv
from neuroarm.errors import UserError

DEG = math.pi / 180


def make_task(**kw):
    return ReachTask(get_arm("thesis6"), n_steps=kw.pop("n_steps", 20), start=tuple(np.array([0, 20, 70, 0, 60, 0]) * DEG), **kw)


def test_step_clips_deltas_to_5_degrees_and_to_joint_limits():
    task = make_task()
    s = task.reset(None, jnp.array([0.3, 0.0, 0.0]))
    s2 = task.step(s, jnp.array([1.0, -1.0, 0.01, 0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(np.asarray(s2.q - s.q), [5 * DEG, -5 * DEG, 0.01, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(np.asarray(s2.tool), dh_tool_point(task.arm, np.asarray(s2.q, np.float64)), atol=1e-6)
    assert math.isclose(float(s2.path_length), float(jnp.linalg.norm(s2.tool - s.tool)), rel_tol=1e-5)
    for _ in range(30):  # joint 2 lower limit is 0 deg
        s2 = task.step(s2, jnp.array([0.0, -1.0, 0, 0, 0, 0, 0.0]))
    assert float(s2.q[1]) >= 0.0


def test_stop_signal_ends_episode_without_moving_and_freezes_state():
    task = make_task()
    s = task.reset(None, jnp.array([0.3, 0.1, 0.0]))
    s1 = task.step(s, jnp.array([0.05] * 6 + [0.9]))
    assert bool(s1.done) and bool(s1.stopped) and int(s1.t) == 1
    np.testing.assert_allclose(np.asarray(s1.q), np.asarray(s.q))
    s2 = task.step(s1, jnp.array([0.05] * 6 + [0.0]))
    np.testing.assert_allclose(np.asarray(s2.q), np.asarray(s1.q))
    assert int(s2.t) == 1


def test_step_limit_and_batched_broadcast():
    task = make_task(n_steps=3)
    targets = jnp.zeros((3, 4, 5))  # feature axis first, then batch axes
    s = task.reset(None, targets)
    assert s.q.shape == (6, 4, 5) and s.done.shape == (4, 5)
    for _ in range(3):
        s = task.step(s, jnp.zeros((7, 4, 5)))
    assert bool(s.done.all()) and not bool(s.stopped.any())
    assert distance(s).shape == (4, 5)


def test_observation_layout_thesis_11_inputs():
    task = make_task()
    target = jnp.array([0.3, -0.1, 0.0])
    s = task.reset(None, target)
    obs = np.asarray(task.observe(s))
    assert obs.shape == (11,)
    np.testing.assert_allclose(obs[:6], np.asarray(task.start_pose), atol=1e-7)
    np.testing.assert_allclose(obs[6:8], [0.3, -0.1])
    np.testing.assert_allclose(obs[8:], np.asarray(target - s.tool), atol=1e-7)


def test_stratified_targets_one_per_equal_area_cell():
    sector = FloorSector()
    pts = sector.stratified(np.random.default_rng(3))
    assert pts.shape == (50, 3) and sector.contains(pts).all()
    r2 = np.hypot(pts[:, 0], pts[:, 1]) ** 2
    ring = np.floor((r2 - sector.r_min**2) / ((sector.r_max**2 - sector.r_min**2) / 5)).astype(int)
    phi = np.arctan2(pts[:, 1], pts[:, 0])
    sector_idx = np.floor((phi - sector.phi_min) / ((sector.phi_max - sector.phi_min) / 10)).astype(int)
    assert len(set(zip(ring, sector_idx))) == 50


def test_csv_roundtrip_and_errors(tmp_path):
    pts = FloorSector().uniform(np.random.default_rng(0), 5)
    f = tmp_path / "t.csv"
    write_targets_csv(f, pts)
    np.testing.assert_allclose(read_targets_csv(f), pts, atol=1e-6)
    cases = {"x,y\n1,2\n": "row 1: expected header", "x,y,z\n1,2\n": "row 2: expected 3 columns",
             "x,y,z\n1,2,3\n1,a,3\n": "row 3: not a number", "x,y,z\n1,inf,3\n": "row 2: non-finite"}
    for text, match in cases.items():
        f.write_text(text)
        with pytest.raises(UserError, match=match):
            read_targets_csv(f)


def test_absolute_mode_sets_angles_within_limits_and_has_no_stop_output():
    task = make_task(n_steps=1, mode="absolute", inputs=("target_xy",))
    assert task.action_size == 6 and task.obs_size == 2
    lo, hi = np.array(task.arm.lower), np.array(task.arm.upper)
    a = task.action_from_unit(jnp.array([0.0, 1.0, 0.5, 0.25, 1.0, 0.0]))
    np.testing.assert_allclose(np.asarray(a), lo + np.array([0, 1, 0.5, 0.25, 1, 0]) * (hi - lo), atol=1e-6)
    s = task.step(task.reset(None, jnp.array([0.3, 0.0, 0.0])), a)
    np.testing.assert_allclose(np.asarray(s.q), np.asarray(a), atol=1e-6)
    assert bool(s.done) and not bool(s.stopped)
    s = task.step(task.reset(None, jnp.array([0.3, 0.0, 0.0])), jnp.asarray(hi + 1.0))
    np.testing.assert_allclose(np.asarray(s.q), hi, atol=1e-6)


def test_locked_joint_keeps_start_angle_in_both_modes():
    for mode, action in (("delta", jnp.array([1.0] * 6 + [0.0])), ("absolute", jnp.array([0.5] * 6))):
        task = make_task(mode=mode, locked=(1, 5), inputs=("target_xy",))
        s0 = task.reset(None, jnp.array([0.3, 0.0, 0.0]))
        s = task.step(s0, action)
        q, q0 = np.asarray(s.q), np.asarray(s0.q)
        np.testing.assert_allclose(q[[1, 5]], q0[[1, 5]])
        assert np.all(np.abs(q[[0, 2, 3, 4]] - q0[[0, 2, 3, 4]]) > 1e-3)
    with pytest.raises(ValueError, match="locked joint"):
        make_task(locked=(6,))
    with pytest.raises(ValueError, match="mode"):
        make_task(mode="torque")


def test_polar_target_input_is_horizontal_distance_and_azimuth():
    task = make_task(inputs=("target_polar", "target_xy"))
    obs = np.asarray(task.observe(task.reset(None, jnp.array([[0.3, -0.2], [0.4, 0.1], [0.0, 0.0]]))))
    np.testing.assert_allclose(obs[0], np.hypot([0.3, -0.2], [0.4, 0.1]), rtol=1e-6)
    np.testing.assert_allclose(obs[1], np.arctan2([0.4, 0.1], [0.3, -0.2]), rtol=1e-6)


def test_relative_inputs_in_metres_10cm_and_cm_from_an_independent_fk():
    task = make_task(inputs=("relative", "relative_scaled", "relative_cm", "tool_xyz"))
    target = np.array([0.3, -0.1, 0.0])
    obs = np.asarray(task.observe(task.reset(None, jnp.asarray(target))), np.float64)
    tool = dh_tool_point(get_arm("thesis6"), np.array([0, 20, 70, 0, 60, 0]) * DEG)  # NumPy 4x4 DH product
    np.testing.assert_allclose(obs[9:], tool, atol=1e-6)
    np.testing.assert_allclose(obs[:3], target - tool, atol=1e-6)
    np.testing.assert_allclose(obs[3:6], (target - tool) * 10, atol=1e-5)
    np.testing.assert_allclose(obs[6:9], (target - tool) * 100, atol=1e-4)
