"""Beyond both studies: moving targets and obstacles, per-episode locked joints, sensor and actuation noise."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm, tool_position
from neuroarm.evaluate.rollout import World, initial_states, policy_trace
from neuroarm.tasks import ReachTask

ARM = get_arm("planar2")
START = (0.0, math.pi / 2)


def hold(task, state):
    """Zero joint deltas, stop value below the threshold."""
    return jnp.zeros((task.action_size,) + state.done.shape)


def test_moving_target_follows_its_path_and_the_tracking_error_averages_the_second_half():
    task = ReachTask(ARM, n_steps=6, inputs=("joints", "relative", "target_velocity"), start=START, run_full=True)
    path = np.zeros((1, 7, 3), np.float32)
    path[0, :, 0] = 0.3 + 0.01 * np.arange(7)  # 1 cm per step along x
    path[0, :, 1] = 0.4
    ep, trace = policy_trace(task, hold, jnp.asarray(path[:, 0]), world=World(target_path=jnp.asarray(path)))
    np.testing.assert_allclose(np.asarray(trace.targets[:, 0, 0]), path[0], atol=1e-6)
    tool = np.asarray(tool_position(ARM, np.asarray([START], np.float32)))[0]
    d = np.linalg.norm(path[0, 4:] - tool, axis=1)  # the distances after steps 4, 5, 6 (t > 6 // 2)
    assert float(ep.tracking_error[0, 0]) == pytest.approx(d.mean(), rel=1e-5)
    state = initial_states(task, jnp.asarray(path[:, 0]), 1, world=World(target_path=jnp.asarray(path)))
    state = task.step(state, hold(task, state))
    vel = task.observe(state)[-3:, 0, 0]  # the target moved 1 cm along x in the last step
    np.testing.assert_allclose(np.asarray(vel), [1.0, 0.0, 0.0], atol=1e-4)


def test_run_full_ignores_the_stop_value():
    task = ReachTask(ARM, n_steps=5, start=START, run_full=True)
    stop_now = lambda task, s: jnp.ones((task.action_size,) + s.done.shape)
    ep, _ = policy_trace(task, stop_now, jnp.asarray([[0.3, 0.4, 0.0]]))
    assert int(ep.steps[0, 0]) == 5 and not bool(ep.stopped[0, 0])


def _sphere_task(**kw):
    return ReachTask(ARM, n_steps=12, start=START, n_obstacles=1, run_full=True, moving_obstacles=True,
                     max_delta=math.radians(10), **kw)


def _incoming():
    """The tool of the start pose is at (-0.4, 0.5, 0); a 5 cm sphere 20 cm to its left comes at 2 cm per step."""
    tool = np.asarray(tool_position(ARM, np.asarray([START], np.float32)))[0]
    sphere = np.array([[[tool[0] - 0.20, tool[1], 0.0, 0.05]]], np.float32)
    vel = np.array([[[0.02, 0.0, 0.0]]], np.float32)
    return jnp.asarray(tool[None]), jnp.asarray(sphere), World(obstacle_vel=jnp.asarray(vel))


def test_a_moving_sphere_hits_an_arm_that_holds_still_and_the_safety_filter_avoids_it():
    target, sphere, world = _incoming()
    ep, trace = policy_trace(_sphere_task(), hold, target, sphere, world=world)
    assert bool(ep.collided[0, 0])
    moved = np.asarray(trace.obstacles[:, 0, 0, 0, 0])
    assert moved[1] - moved[0] == pytest.approx(0.02, abs=1e-6)  # the sphere moved while the arm held still
    ep, _ = policy_trace(_sphere_task(safety_margin=0.01), hold, target, sphere, world=world)
    assert not bool(ep.collided[0, 0]) and int(ep.held[0, 0]) == 0
    away = World(obstacle_vel=-world.obstacle_vel)
    ep, _ = policy_trace(_sphere_task(), hold, target, sphere, world=away)
    assert not bool(ep.collided[0, 0])


def test_a_joint_locked_for_one_episode_keeps_its_start_angle_and_reads_unhealthy():
    task = ReachTask(ARM, n_steps=4, inputs=("joints", "joint_health"), start=START)
    push = lambda task, s: jnp.concatenate([jnp.full((2,) + s.done.shape, 0.05), jnp.zeros((1,) + s.done.shape)])
    free = jnp.asarray([[True, True], [False, True]])
    targets = jnp.asarray([[0.3, 0.4, 0.0], [0.3, 0.4, 0.0]])
    _, trace = policy_trace(task, push, targets, world=World(free=free))
    q = np.asarray(trace.qs[-1, 0])
    np.testing.assert_allclose(q[0], np.asarray(START) + 0.2, atol=1e-6)
    np.testing.assert_allclose(q[1], [START[0], START[1] + 0.2], atol=1e-6)
    state = initial_states(task, targets, 1, world=World(free=free))
    np.testing.assert_array_equal(np.asarray(task.observe(state)[2:, 0]), [[1, 0], [1, 1]])


def test_sensor_noise_has_its_std_and_is_shared_along_the_population():
    task = ReachTask(ARM, n_steps=3, start=START, sensor_noise=0.01)
    targets = jnp.asarray(np.tile([[0.3, 0.4, 0.0]], (4000, 1)))
    state = initial_states(task, targets, 2)
    seen = task.sense(state, jax.random.PRNGKey(0))
    err = np.asarray(seen.target - state.target)
    assert err[:, 0].std() == pytest.approx(0.01, rel=0.05)
    np.testing.assert_array_equal(err[:, 0], err[:, 1])  # both networks read the same noise
    dq = np.asarray(seen.q - state.q)
    assert dq[:, 0].std() == pytest.approx(0.01 / ARM.reach(), rel=0.05)


def test_actuation_noise_perturbs_executed_deltas_and_needs_a_key():
    task = ReachTask(ARM, n_steps=3, start=START, actuation_noise=0.002)
    targets = jnp.asarray(np.tile([[0.3, 0.4, 0.0]], (4000, 1)))
    state = initial_states(task, targets, 1)
    after = task.step(state, hold(task, state), key=jax.random.PRNGKey(1))
    assert float(jnp.std(after.q - state.q)) == pytest.approx(0.002, rel=0.05)
    with pytest.raises(ValueError, match="key"):
        task.step(state, hold(task, state))
    with pytest.raises(ValueError, match="noise"):
        ReachTask(ARM, sensor_noise=-1.0)


def test_among_moving_spheres_a_flagged_step_escapes_instead_of_holding(monkeypatch):
    """With the barrier made a no-op, holding still in front of an incoming sphere is flagged; the
    filter steps away from the sphere (counted as a held step) and the arm is never hit."""
    from neuroarm.tasks import safety

    monkeypatch.setattr(safety, "safe_delta", lambda task, params, seen, delta, bar=None: delta)
    target, sphere, world = _incoming()
    task = _sphere_task(safety_margin=0.01, collision_substeps=3)  # a task not compiled before (jit caches by task)
    ep, _ = policy_trace(task, hold, target, sphere, world=world)
    assert not bool(ep.collided[0, 0]) and int(ep.held[0, 0]) > 0


def test_an_episode_that_stops_early_scores_its_final_distance_over_the_second_half():
    task = ReachTask(ARM, n_steps=6, start=START)
    stop_now = lambda task, s: jnp.ones((task.action_size,) + s.done.shape)  # noqa: E731
    ep, _ = policy_trace(task, stop_now, jnp.asarray([[0.3, 0.4, 0.0]]))
    assert int(ep.steps[0, 0]) == 0 or bool(ep.stopped[0, 0])
    assert float(ep.tracking_error[0, 0]) == pytest.approx(float(ep.final_distance[0, 0]), rel=1e-6)
