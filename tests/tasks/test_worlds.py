"""Scenario generators of the changing worlds: speeds, turn bounds, sphere placement rules, failures."""

import numpy as np
import pytest

from neuroarm.arms import get_arm, tool_position
from neuroarm.arms.kinematics import chain_points_jf
from neuroarm.experiments.protocols import REPORT_START, get_protocol
from neuroarm.tasks.obstacles import link_distances
from neuroarm.tasks.worlds import STEP_S, Shell, SphereRule, failed_joints, moving_spheres, tracking_paths


def _angles(v):
    u = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((u[:, 1:] * u[:, :-1]).sum(-1), -1, 1)))


def test_tracking_paths_keep_their_speed_and_bounded_turns_and_stay_in_the_shell():
    rng = np.random.default_rng(0)
    starts = get_protocol("report-reach").test_targets()[:300]
    paths = tracking_paths(rng, starts, 40, speed=0.10, max_turn_deg=20.0)
    steps = np.diff(paths, axis=1)
    np.testing.assert_allclose(np.linalg.norm(steps, axis=-1), 0.10 * STEP_S, rtol=1e-9)
    turns = _angles(steps)
    assert turns.max() <= 40.0 + 1e-6  # 20 deg a step, twice that when steering back into the shell
    assert (turns <= 20.0 + 1e-6).mean() > 0.9
    inside = Shell().contains(paths[:, 1:])
    assert inside.mean() > 0.97  # a path that leaves turns back within a few steps
    np.testing.assert_allclose(paths[:, 0], starts)


def _start_arm():
    arm = get_arm("oscar6-wrist")
    q0 = np.asarray(REPORT_START, np.float32)
    return arm, np.asarray(chain_points_jf(arm, q0[:, None]))[:, :, 0], np.asarray(tool_position(arm, q0[None]))[0]


def test_moving_spheres_follow_the_placement_rules():
    arm, chain0, tool0 = _start_arm()
    targets = get_protocol("report-obstacles").test_targets()[:200]
    rule = SphereRule()
    obs, vel = moving_spheres(np.random.default_rng(1), chain0, tool0, targets, 40, k=3, n_spheres=2, n_moving=2)
    assert obs.shape == (200, 3, 4) and vel.shape == (200, 3, 3)
    np.testing.assert_array_equal(obs[:, 2], obs[:, 0])  # the empty slot repeats sphere 0
    speed = np.linalg.norm(vel[:, :2], axis=-1) / STEP_S
    assert speed.min() >= rule.speed[0] - 1e-9 and speed.max() <= rule.speed[1] + 1e-9
    line = targets - tool0
    assert np.abs((vel[:, :2] * line[:, None]).sum(-1)).max() < 1e-9  # they cross the start-target line
    gaps = np.asarray(link_distances(chain0[:, :, None], obs.transpose(1, 2, 0))) - 0.03 - obs[:, :, 3].T[None]
    assert gaps.min() >= rule.start_clearance - 1e-6  # no sphere touches the arm at the start
    t = np.arange(41)[None, None, :, None]
    to_target = np.linalg.norm(obs[:, :, None, :3] + vel[:, :, None] * t - targets[:, None, None], axis=-1).min(2)
    assert (to_target - obs[:, :, 3] - 0.03).min() >= rule.target_clearance - 1e-6
    mid = obs[:, :2, :3] + vel[:, :2] * 20  # at mid-episode each lies within the placement region
    along = np.clip(((mid - tool0) * line[:, None]).sum(-1) / (line * line).sum(-1)[:, None], *rule.along)
    off = np.linalg.norm(mid - tool0 - along[..., None] * line[:, None], axis=-1)  # from the 30-70 % stretch of the line
    assert off.max() <= rule.offset + 1e-6


def test_some_spheres_move_and_counts_vary_without_fixed_numbers():
    _, chain0, tool0 = _start_arm()
    targets = get_protocol("report-obstacles").test_targets()[:300]
    obs, vel = moving_spheres(np.random.default_rng(2), chain0, tool0, targets, 40)
    moving = np.linalg.norm(vel, axis=-1) > 0
    assert 0.35 < moving[:, 0].mean() < 0.65  # each sphere moves with probability 0.5
    distinct = 1 + (np.abs(obs[:, 1] - obs[:, 0]).sum(-1) > 0) + (np.abs(obs[:, 2] - obs[:, 0]).sum(-1) > 0)
    assert set(np.unique(distinct)) == {1, 2, 3}


def test_failed_joints_lock_one_active_joint_or_none():
    free = failed_joints(np.random.default_rng(3), 7000, (True,) * 6, 1 / 7)
    locked = (~free).sum(axis=1)
    assert set(np.unique(locked)) == {0, 1}
    assert (locked == 0).mean() == pytest.approx(1 / 7, abs=0.02)
    per_joint = (~free).sum(axis=0) / len(free)
    np.testing.assert_allclose(per_joint, 1 / 7, atol=0.02)
    wrist = failed_joints(np.random.default_rng(4), 500, (True, True, True, False, False, False), 0.0)
    assert wrist[:, 3:].all() and ((~wrist).sum(axis=1) == 1).all()  # only active joints fail
