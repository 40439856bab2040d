"""Cartesian actions: damped least squares on the tool Jacobian, the joint-speed limit, the residual form."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.tasks import ReachTask
from neuroarm.tasks.reach import _solve3

ARM = get_arm("oscar6-wrist")
START = tuple(math.radians(v) for v in (10, -45, -60, 0, 0, 0))  # away from the stretched start pose (singular in x, z)


def _task(**kw):
    return ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), START, mode="cartesian", **kw)


def test_solve3_matches_numpy():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(3, 3))
    a = m @ m.T + 0.1 * np.eye(3)
    b = rng.normal(size=3)
    y = _solve3([[jnp.asarray(a[r, c]) for c in range(3)] for r in range(3)], jnp.asarray(b))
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
    big = task._joint_step(s.q, jnp.asarray([[0.5], [0.0], [0.0]], jnp.float32))
    small = task._joint_step(s.q, jnp.asarray([[0.005], [0.0], [0.0]], jnp.float32))
    assert float(jnp.max(jnp.abs(big))) == pytest.approx(math.radians(5), rel=1e-5)
    np.testing.assert_allclose(np.asarray(big / jnp.linalg.norm(big)), np.asarray(small / jnp.linalg.norm(small)),
                               atol=1e-4)


def test_residual_with_zero_output_reaches_a_free_target():
    task = _task(residual=True)
    s = task.reset(None, jnp.asarray([[0.55], [0.25], [0.45]], jnp.float32))
    zero = jnp.asarray([[0.0], [0.0], [0.0], [0.0]], jnp.float32)  # no correction, no stop
    for _ in range(30):
        s = task.step(s, zero)
    assert float(jnp.linalg.norm(s.tool - s.target)) < 1e-3
    assert task.action_size == 4
