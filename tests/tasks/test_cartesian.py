"""Cartesian actions: damped least squares on the tool Jacobian, the joint-speed limit, the residual form."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.tasks import ReachTask
from neuroarm.arms.jacobian import dls_step, scaled_to_limit
from neuroarm.arms.jacobian import solve3
from neuroarm.tasks.actions import cylindrical_step

ARM = get_arm("oscar6-wrist")
START = tuple(math.radians(v) for v in (10, -45, -60, 0, 0, 0))  # away from the stretched start pose (singular in x, z)


def _task(**kw):
    return ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), START, mode="cartesian", **kw)


def test_solve3_matches_numpy():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(3, 3))
    a = m @ m.T + 0.1 * np.eye(3)
    b = rng.normal(size=3)
    y = solve3([[jnp.asarray(a[r, c]) for c in range(3)] for r in range(3)], jnp.asarray(b))
    np.testing.assert_allclose(np.array([float(v) for v in y]), np.linalg.solve(a, b), rtol=1e-4)


def test_small_displacement_moves_the_tool_by_it():
    task = _task()
    s = task.reset(None, jnp.asarray([[0.6], [0.2], [0.5]], jnp.float32))
    dx = np.array([0.004, -0.003, 0.002])
    s2 = task.step(s, jnp.asarray(np.r_[dx, 0.0][:, None], jnp.float32))
    moved = np.asarray(s2.tool - s.tool)[:, 0]
    np.testing.assert_allclose(moved, dx, atol=2e-4)  # first order, damped: within 5 % of 5 mm


def test_joint_speed_limit_keeps_the_direction():
    task = _task()
    s = task.reset(None, jnp.asarray([[0.6], [0.2], [0.5]], jnp.float32))
    big = scaled_to_limit(dls_step(task.arm, s.q, jnp.asarray([[0.5], [0.0], [0.0]], jnp.float32)), task.max_delta)
    small = scaled_to_limit(dls_step(task.arm, s.q, jnp.asarray([[0.005], [0.0], [0.0]], jnp.float32)), task.max_delta)
    assert float(jnp.max(jnp.abs(big))) == pytest.approx(math.radians(5), rel=1e-5)
    np.testing.assert_allclose(np.asarray(big / jnp.linalg.norm(big)), np.asarray(small / jnp.linalg.norm(small)),
                               atol=1e-4)


def test_residual_with_zero_output_reaches_a_free_target():
    task = _task(residual=True)
    s = task.reset(None, jnp.asarray([[0.55], [0.25], [0.45]], jnp.float32))
    zero = jnp.asarray([[0.0], [0.0], [0.0], [0.0]], jnp.float32)  # no correction, no stop
    step = jax.jit(task.step)
    for _ in range(30):
        s = step(s, zero)
    assert float(jnp.linalg.norm(s.tool - s.target)) < 1e-3
    assert task.action_size == 4


def test_cylindrical_step_keeps_azimuth_radius_and_height_in_proportion():
    task = _task(residual=True, residual_base="cylindrical", max_cartesian=0.10)
    tool = np.array([0.8, 0.0, 0.9])
    target = np.array([0.0, 0.6, 0.1])  # a quarter turn, 20 cm closer to the axis, 80 cm lower
    step = np.asarray(cylindrical_step(jnp.asarray(tool[:, None]), jnp.asarray(target[:, None]), task.max_cartesian))[:, 0]
    way = tool + step
    length = math.sqrt((0.7 * math.pi / 2) ** 2 + 0.2 ** 2 + 0.8 ** 2)  # mean radius 0.7 m
    s = 0.10 / length
    np.testing.assert_allclose(math.atan2(way[1], way[0]), s * math.pi / 2, rtol=1e-5)
    np.testing.assert_allclose(math.hypot(way[0], way[1]), 0.8 - s * 0.2, rtol=1e-5)
    np.testing.assert_allclose(way[2], 0.9 - s * 0.8, rtol=1e-5)
    near = target + np.array([0.03, -0.02, 0.01])
    last = np.asarray(cylindrical_step(jnp.asarray(near[:, None]), jnp.asarray(target[:, None]), task.max_cartesian))[:, 0]
    np.testing.assert_allclose(last, target - near, atol=1e-7)  # the last step lands on the target


def test_cylindrical_residual_with_zero_output_reaches_report_targets_the_straight_one_misses():
    """Targets a quarter turn away and low: the straight chord folds and unfolds the elbow and runs
    out of 5-degree steps; the cylindrical path reaches them within 30 steps (docs/protocols.md)."""
    from neuroarm.experiments.protocols import REPORT_START

    targets = jnp.asarray(np.array([[0.04, 0.70, -0.12], [0.15, -0.69, -0.13], [0.04, 0.97, 0.20]]).T, jnp.float32)
    zero = jnp.zeros((4, 3), jnp.float32)
    final = {}
    for base in ("straight", "cylindrical"):
        task = ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), REPORT_START, mode="cartesian",
                         residual=True, max_cartesian=0.10, residual_base=base)
        s = task.reset(None, targets)
        step = jax.jit(task.step)
        for _ in range(30):
            s = step(s, zero)
        final[base] = np.asarray(jnp.linalg.norm(s.tool - s.target, axis=0))
    assert np.all(final["straight"] > 0.10)
    assert np.all(final["cylindrical"] < 1e-3)


def test_ik_residual_base_with_zero_output_follows_the_ik_controller():
    """The ``ik`` base alone is the IK controller's joint step: same joint path, same final pose."""
    from neuroarm.baselines.controllers import IKController
    from neuroarm.experiments.protocols import REPORT_START

    targets = jnp.asarray(np.array([[0.04, 0.70, -0.12], [0.60, 0.30, 0.50], [0.80, -0.20, 0.90]]).T, jnp.float32)
    task = ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), REPORT_START, mode="cartesian",
                     residual=True, max_cartesian=0.10, residual_base="ik")
    ik_task = ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), REPORT_START)
    s, r = task.reset(None, targets), ik_task.reset(None, targets)
    step = jax.jit(lambda x: task.step(x, jnp.zeros((4, 3), jnp.float32)))
    ik_step = jax.jit(lambda x: ik_task.step(x, IKController()(ik_task, x)))
    for _ in range(30):
        s, r = step(s), ik_step(r)
    np.testing.assert_allclose(np.asarray(s.q), np.asarray(r.q), atol=2e-5)
    assert float(jnp.max(jnp.linalg.norm(s.tool - s.target, axis=0))) < 1e-3


def test_resolving_ik_residual_base_with_zero_output_is_the_resolving_ik_controllers_step():
    """The ``resolving-ik`` base alone (any arm: thesis6 here) moves as the re-solving IK baseline does."""
    from neuroarm.baselines.resolving_ik import ResolvingIK

    arm = get_arm("thesis6")
    rng = np.random.default_rng(2)
    targets = jnp.asarray(rng.uniform([0.25, -0.3, 0.05], [0.5, 0.3, 0.4], (16, 3)).T, jnp.float32)
    task = ReachTask(arm, 30, math.radians(5), ("joints", "relative_scaled"), mode="cartesian", residual=True,
                     max_cartesian=0.10, residual_base="resolving-ik")
    ik_task = ReachTask(arm, 30, math.radians(5), ("joints", "relative_scaled"))
    step = jax.jit(lambda s: task.step(s, jnp.zeros((4, 16), jnp.float32)))
    ik_step = jax.jit(lambda r: ik_task.step(r, ResolvingIK(stop=False)(ik_task, r)))
    s, r = task.reset(None, targets), ik_task.reset(None, targets)
    for _ in range(30):
        s, r = step(s), ik_step(r)
    np.testing.assert_allclose(np.asarray(s.q), np.asarray(r.q), atol=2e-5)
    assert float(jnp.median(jnp.linalg.norm(s.tool - s.target, axis=0))) < 1e-3


def test_unknown_residual_base_is_refused():
    with pytest.raises(ValueError, match="residual_base"):
        _task(residual=True, residual_base="spiral")
    with pytest.raises(ValueError, match="oscar6-wrist"):
        ReachTask(get_arm("thesis6"), mode="cartesian", residual=True, residual_base="ik")


def test_straight_clear_moves_the_links_away_in_the_tools_null_space():
    """thesis6 (three redundant joints for a tool point), a sphere beside its forearm at 2-12 cm: with
    the network's output zero, ``straight-clear`` adds a link motion that climbs the links' clearance
    field wherever a ball along a link is within its reach (checked by finite differences of the field's
    potential), by a part in the tool's null space (it moves the tool by under 1 % of what the same
    joint motion unprojected would); beyond the reach of every ball both bases give the same step."""
    from neuroarm.arms.jacobian import dls_from_columns, tool_columns
    from neuroarm.arms.kinematics import chain_points_jf
    from neuroarm.tasks import scene as scene_core
    from neuroarm.tasks.actions import ACTIONS, RESIDUAL_BASES

    arm, e = get_arm("thesis6"), 64
    rng = np.random.default_rng(5)
    q = jnp.asarray(np.stack([rng.uniform(lo * 0.6, hi * 0.6, e) for lo, hi in zip(arm.lower, arm.upper)]), jnp.float32)
    kw = dict(mode="cartesian", residual=True, max_cartesian=0.01, safety_margin=0.01, n_obstacles=1)
    straight = ReachTask(arm, 30, math.radians(5), ("joints", "relative_scaled"), **kw)
    clear = ReachTask(arm, 30, math.radians(5), ("joints", "relative_scaled"), residual_base="straight-clear", **kw)
    base = RESIDUAL_BASES["straight-clear"]
    pts = np.asarray(chain_points_jf(arm, q))  # (P, 3, E); segment 3-4 is the 25 cm forearm
    side = np.cross((pts[4] - pts[3]).T, rng.normal(size=(e, 3))).T
    centre = 0.5 * (pts[3] + pts[4]) + side / np.linalg.norm(side, axis=0) * (0.03 + 0.05 + rng.uniform(0.02, 0.12, e))
    spheres = jnp.asarray(np.concatenate([centre, np.full((1, e), 0.05)])[None], jnp.float32)  # (K, 4, E)
    targets = jnp.asarray(rng.uniform([0.2, -0.4, 0.1], [0.5, 0.4, 0.4], (e, 3)).T, jnp.float32)
    seen = clear.reset(None, targets, spheres, q)
    action = ACTIONS["cartesian"].from_unit(clear, clear.params, jnp.full((4, e), 0.5, jnp.float32))  # zero output
    d_straight = ACTIONS["cartesian"].deltas(straight, straight.params, seen, action)
    d_clear = ACTIONS["cartesian"].deltas(clear, clear.params, seen, action)
    gaps = lambda x: np.asarray(scene_core.link_point_gaps(clear, clear.params, x, spheres, seen.scene), np.float64)  # noqa: E731
    near = gaps(seen.q).min(0) < base.reach
    assert 10 <= near.sum() <= e - 10  # both cases occur
    np.testing.assert_array_equal(np.asarray(d_clear)[:, ~near], np.asarray(d_straight)[:, ~near])
    cols = tool_columns(arm, seen.q, seen.free)
    moves = lambda d: sum(cj * dj for cj, dj in zip(cols, d))  # noqa: E731  (the tool's first-order motion)
    away = base.null_motion(clear, clear.params, seen)
    projected = away - dls_from_columns(cols, moves(away))  # the part the step adds
    tool = lambda d: np.linalg.norm(np.asarray(moves(d)), axis=0)  # noqa: E731
    assert (tool(projected)[near] < 0.01 * tool(away)[near]).all()
    # the field's potential: sum of -(reach - gap)^2 / 2 over the balls within reach (its gradient is the
    # field wherever every gap is above the margin, as here); a small move along the added part raises it
    potential = lambda x: -0.5 * (np.clip(base.reach - gaps(x), 0.0, None) ** 2).sum(0)  # noqa: E731
    h = 0.05 * clear.max_delta / np.maximum(np.abs(np.asarray(projected)).max(0), 1e-9)
    step = lambda sign: seen.q + clear.expand(jnp.asarray(sign * h, jnp.float32) * projected)  # noqa: E731
    assert (gaps(seen.q).min(0)[near] > clear.safety_margin).all()
    assert ((potential(step(1.0)) - potential(step(-1.0)))[near] > 0).all()
    # the step is the straight one's DLS step plus that projected part, scaled to 5 degrees as a whole
    from neuroarm.tasks.actions import Straight
    dx = Straight().displacement(clear, clear.params, seen)
    np.testing.assert_allclose(np.asarray(d_clear), np.asarray(scaled_to_limit(
        dls_from_columns(cols, dx) + projected, clear.max_delta)), rtol=0, atol=1e-6)
    for margin in (0.0, 0.08):
        with pytest.raises(ValueError, match="safety_margin"):
            ReachTask(arm, 30, mode="cartesian", residual=True, residual_base="straight-clear", n_obstacles=1,
                      safety_margin=margin)
