"""The NumPy capsule-sphere check equals the simulator's (float32, bit for bit), verdicts included."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from neuroarm.tasks import obstacles, obstacles_numpy


def test_link_distances_and_collides_equal_the_simulators():
    rng = np.random.default_rng(0)
    points = rng.uniform(-1, 1, (6, 3, 500)).astype(np.float32)
    points[3] = points[2]  # a zero-length link (a sphere)
    obs = np.concatenate([rng.uniform(-1, 1, (3, 3, 500)), rng.uniform(0.01, 0.4, (3, 1, 500))], axis=1).astype(np.float32)
    ours = obstacles_numpy.link_distances(points, obs)
    theirs = np.asarray(obstacles.link_distances(jnp.asarray(points), jnp.asarray(obs)))
    assert ours.dtype == np.float32 and np.array_equal(ours, theirs)
    hit = obstacles_numpy.collides(points, obs, 0.03)
    assert np.array_equal(hit, np.asarray(obstacles.collides(jnp.asarray(points), jnp.asarray(obs), 0.03)))
    assert 0 < hit.sum() < hit.size  # both verdicts occur


def test_a_sphere_on_the_link_collides_and_a_far_one_does_not():
    points = np.array([[0, 0, 0], [1, 0, 0]], np.float32)[:, :, None]  # one link along x
    near = np.array([[0.5, 0.05, 0.0, 0.03]], np.float32)[:, :, None]  # 5 cm off the axis, radius 3 cm
    far = np.array([[0.5, 0.07, 0.0, 0.03]], np.float32)[:, :, None]
    assert obstacles_numpy.collides(points, near, 0.03)[0] and not obstacles_numpy.collides(points, far, 0.03)[0]
