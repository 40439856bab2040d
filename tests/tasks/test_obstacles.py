"""Capsule collisions and obstacle sensors against brute-force geometry; scenario files."""

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import chain_points, get_arm
from neuroarm.errors import UserError
from neuroarm.tasks import ReachTask, read_scenarios_csv, write_scenarios_csv
from neuroarm.tasks.obstacles import collides, link_distances, sensor_readings


def _brute_distance(points, centre, n=4001):
    """Minimum distance from the polyline ``points`` (M, 3) to ``centre`` by dense sampling."""
    t = np.linspace(0, 1, n)[:, None]
    best = []
    for a, b in zip(points[:-1], points[1:]):
        best.append(np.linalg.norm(a + t * (b - a) - centre, axis=1).min())
    return np.array(best)


def test_link_distances_match_dense_sampling_along_the_arm():
    arm = get_arm("oscar6-wrist")
    rng = np.random.default_rng(0)
    q = np.zeros((20, 6), np.float32)
    q[:, :3] = rng.uniform(-2, 2, (20, 3))
    pts = np.asarray(chain_points(arm, jnp.asarray(q)))  # (20, M, 3)
    centres = rng.uniform(-0.8, 0.8, (20, 3))
    centres[:10] = pts[:10, 2] + rng.normal(0, 0.03, (10, 3))  # near the elbow: most of these hit
    obs = np.concatenate([centres, np.full((20, 1), 0.05)], axis=1)  # (20, 4)
    got = np.asarray(link_distances(jnp.asarray(np.transpose(pts, (1, 2, 0))), jnp.asarray(obs.T[None])))  # (M-1, 1, 20)
    for e in range(20):
        np.testing.assert_allclose(got[:, 0, e], _brute_distance(pts[e], centres[e]), atol=2e-4)
    hit = np.asarray(collides(jnp.asarray(np.transpose(pts, (1, 2, 0))), jnp.asarray(obs.T[None]), 0.03))
    ref = np.array([_brute_distance(pts[e], centres[e]).min() < 0.08 for e in range(20)])
    assert np.array_equal(hit, ref) and 0 < ref.sum() < 20


def test_sensor_reads_offset_to_surface_within_range_and_ones_outside():
    sensors = jnp.asarray(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]).T[None].transpose(0, 1, 2))  # (1, 3, 2)
    obs = jnp.asarray(np.array([[[0.12, 0.0, 0.0, 0.05]], [[0.3, 0.3, 0.0, 0.05]]]).transpose(1, 2, 0))  # (1, 4, 2)
    r = np.asarray(sensor_readings(sensors, obs, 0.10))  # (3, 2)
    np.testing.assert_allclose(r[:, 0], [0.5 + 0.5 * 0.07 / 0.10, 0.5, 0.5], atol=1e-6)
    np.testing.assert_allclose(r[:, 1], [1.0, 1.0, 1.0])


def test_episode_ends_on_collision_and_is_flagged():
    arm = get_arm("oscar6-wrist")
    task = ReachTask(arm, n_steps=30, inputs=("joints", "relative", "obstacle_sensors"),
                     start=tuple(np.radians([0, -30, -90, 0, 0, 0])), n_obstacles=1)
    assert task.obs_size == 3 + 3 + 9
    target = jnp.array([0.6, 0.0, 0.3])
    with pytest.raises(ValueError, match="pass obstacles"):
        task.reset(None, target)
    s = task.reset(None, target, jnp.array([[0.8, 0.0, 0.46, 0.05]]))  # on the forearm once joint 2 reaches 0
    for _ in range(30):
        s = task.step(s, jnp.array([0.0, 1.0, 0.0, 0.0]) * np.radians(5))
        if bool(s.done):
            break
    assert bool(s.collided) and bool(s.done) and int(s.t) < 30
    assert task.observe(s).shape == (15,)


def test_scenario_csv_round_trip_and_row_errors(tmp_path):
    t = np.array([[0.5, 0.1, 0.2], [0.4, -0.2, 0.3]])
    o = np.array([[[0.3, 0.0, 0.5, 0.08]], [[0.2, -0.1, 0.6, 0.08]]])
    f = tmp_path / "s.csv"
    write_scenarios_csv(f, t, o)
    t2, o2 = read_scenarios_csv(f)
    np.testing.assert_allclose(t2, t, atol=1e-6)
    np.testing.assert_allclose(o2, o, atol=1e-6)
    f.write_text(f.read_text() + "0.1,0.1,0.1,0.2,0.2,0.2,-1\n")
    with pytest.raises(UserError, match="row 4: obstacle radius"):
        read_scenarios_csv(f)


def test_obstacle_relative_and_scaled_relative_inputs():
    arm = get_arm("oscar6-wrist")
    task = ReachTask(arm, inputs=("relative_scaled", "obstacle_relative"), start=tuple(np.radians([0, -30, -90, 0, 0, 0])),
                     n_obstacles=1)
    target, sphere = np.array([0.5, 0.2, 0.3]), np.array([0.6, 0.1, 0.7, 0.08])
    s = task.reset(None, jnp.asarray(target), jnp.asarray(sphere[None]))
    obs = np.asarray(task.observe(s))
    tool = np.asarray(s.tool)
    np.testing.assert_allclose(obs[:3], (target - tool) / 0.1, rtol=1e-5)
    np.testing.assert_allclose(obs[3:6], (sphere[:3] - tool) / 0.1, rtol=1e-5)
    assert obs[6] == pytest.approx(0.8)


def test_collision_is_checked_halfway_through_a_step():
    arm = get_arm("oscar6-wrist")
    start = np.radians([0, -30, -90, 0, 0, 0])
    mid = start.copy()
    mid[0] += np.radians(2.5)
    centre = np.asarray(chain_points(arm, jnp.asarray(mid[None], jnp.float32)))[0, -1]
    sphere = jnp.asarray(np.r_[centre, 0.005][None], jnp.float32)  # on the wrist's arc, half a step away
    action = jnp.array([np.radians(5), 0.0, 0.0, 0.0])
    for substeps, expected in ((1, False), (2, True)):
        task = ReachTask(arm, n_steps=30, inputs=("joints", "relative"), start=tuple(start), n_obstacles=1,
                         collision_substeps=substeps)
        s = task.step(task.reset(None, jnp.array([0.5, 0.5, 0.5]), sphere), action)
        assert bool(s.collided) is expected, substeps


def test_unrolled_collision_check_matches_the_array_version():
    from neuroarm.arms.kinematics import chain_points_jf
    from neuroarm.tasks.obstacles import collides_chain

    arm = get_arm("oscar6-wrist")
    rng = np.random.default_rng(5)
    q = jnp.asarray(rng.uniform(-2, 2, (6, 4, 50)), jnp.float32)  # (J, P, E)
    obs = jnp.asarray(np.concatenate([rng.uniform(-0.9, 0.9, (2, 3, 4, 50)), rng.uniform(0.02, 0.3, (2, 1, 4, 50))], 1),
                      jnp.float32)  # (K, 4, P, E)
    ref = np.asarray(collides(chain_points_jf(arm, q), obs, 0.03))
    got = np.asarray(collides_chain(arm, q, obs, 0.03))
    assert np.array_equal(got, ref) and 0 < ref.sum() < ref.size


def test_unrolled_sensors_match_the_array_version():
    from neuroarm.arms.kinematics import chain_points_jf
    from neuroarm.tasks.obstacles import sensor_readings_chain

    arm = get_arm("oscar6-wrist")
    rng = np.random.default_rng(6)
    q = jnp.asarray(rng.uniform(-2, 2, (6, 3, 40)), jnp.float32)
    obs = jnp.asarray(np.concatenate([rng.uniform(-0.9, 0.9, (2, 3, 3, 40)), rng.uniform(0.02, 0.3, (2, 1, 3, 40))], 1),
                      jnp.float32)
    ref = np.asarray(sensor_readings(chain_points_jf(arm, q)[jnp.asarray([1, 2, -1])], obs, 0.10))
    got = np.asarray(sensor_readings_chain(arm, q, obs, 0.10, (1, 2, -1)))
    np.testing.assert_allclose(got, ref, atol=1e-5)
    assert (ref < 1).any() and (ref == 1).any()
