"""Scene primitives, the floor and self-collision in the task core (neuroarm.tasks.scene):
against the NumPy float64 DH chain and dense signed-distance sampling (tests/scene_reference.py),
and against the spheres-only code paths they must agree with."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.evaluate.metrics import collision_counts
from neuroarm.evaluate.rollout import World, policy_trace
from neuroarm.scenes.scenarios import obstacle_set
from neuroarm.tasks import ReachTask
from neuroarm.tasks import scene as sc
from neuroarm.tasks.obstacles import clearance_chain, sensor_readings_chain
from neuroarm.tasks.scene_sensing import nearest_surface, sensor_readings
from scene_reference import chain as ref_chain, sdf as ref_sdf


def _scenarios(rng, n: int = 8) -> list[list[dict]]:
    """``n`` scenarios, each with 0-2 primitives of every kind near the arm (so slots are padded)."""
    out = []
    for _ in range(n):
        obs = []
        for kind in sc.PRIMITIVE_KINDS:
            for _ in range(rng.integers(0, 3)):
                c, r, u = list(rng.uniform(-0.6, 0.6, 3)), float(rng.uniform(0.02, 0.1)), rng.normal(size=3)
                u = list(u / np.linalg.norm(u))
                obs.append({"halfspace": {"point": [0.0, 0.0, -0.3], "normal": u}, "sphere": {"centre": c, "radius": r},
                            "capsule": {"p0": c, "p1": list(np.add(c, rng.uniform(-0.2, 0.2, 3))), "radius": r},
                            "box": {"centre": c, "half_extents": list(rng.uniform(0.02, 0.1, 3)),
                                    "quat_wxyz": list(rng.normal(size=4))},
                            "cylinder": {"centre": c, "axis": u, "radius": r, "half_length": 0.1}}[kind] | {"kind": kind})
        out.append(obs)
    return out


def _slot_first(scene: dict) -> dict:
    """Episode-first (E, K, ...) -> the task layout (K, ..., E)."""
    return {k: {n: jnp.moveaxis(jnp.asarray(a), 0, -1) for n, a in v.items()} for k, v in scene.items()}


def test_obstacle_clearance_matches_dense_sampling_and_ignores_padding():
    rng = np.random.default_rng(11)
    arm = dataclasses.replace(get_arm("oscar6"), link_radii=None, link_extensions=None)  # every link: task.link_radius
    rows = _scenarios(rng)
    scene = sc.from_obstacle_set(obstacle_set(rows))
    task = ReachTask(arm, scene_slots=sc.slots_of(scene))
    q = rng.uniform(-np.pi, np.pi, (len(rows), arm.n_joints))
    run = jax.jit(lambda q, s: sc.clearances(task, task.params, q, jnp.zeros((0, 4, len(rows))), s)["obstacle"])
    got = np.asarray(run(jnp.asarray(q.T, jnp.float32), _slot_first(scene)))
    t = np.linspace(0.0, 1.0, 4097)[:, None]
    for e, obs in enumerate(rows):
        pts = ref_chain(arm, q[e])
        samples = np.concatenate([p0 + t * (p1 - p0) for p0, p1 in zip(pts[:-1], pts[1:])])
        want = min((ref_sdf(o, samples).min() for o in obs), default=np.inf) - task.link_radius
        if not np.isfinite(want):
            assert got[e] == np.inf
            continue
        assert got[e] <= want + 2e-4, (e, got[e], want)  # sampling bounds a penetration from above
        if want > 0:  # separated: exact to the sampling
            assert abs(got[e] - want) < 2e-4, (e, got[e], want)


def test_spheres_in_a_scene_task_read_as_in_a_spheres_only_task():
    rng = np.random.default_rng(3)
    arm = get_arm("oscar6")
    q = jnp.asarray(rng.uniform(-2, 2, (6, 50)), jnp.float32)
    spheres = jnp.asarray(np.concatenate([rng.uniform(-0.6, 0.6, (2, 3, 50)), rng.uniform(0.05, 0.2, (2, 1, 50))], 1),
                          jnp.float32)
    plain = ReachTask(arm, n_obstacles=2)
    floored = dataclasses.replace(plain, floor_z=-5.0)  # a floor far below: the spheres decide
    got = sc.clearances(floored, floored.params, q, spheres, {})
    np.testing.assert_allclose(got["obstacle"], clearance_chain(arm, q, spheres, plain.link_radius), atol=2e-6)
    np.testing.assert_allclose(sensor_readings(floored, floored.params, q, spheres, {}),
                               sensor_readings_chain(arm, q, spheres, plain.sensor_range, plain.sensor_points),
                               atol=2e-6)


def test_floor_clearance_is_the_lowest_link_point_above_the_floor():
    rng = np.random.default_rng(5)
    arm = get_arm("thesis6")
    q = rng.uniform(arm.lower, arm.upper, (40, 6))
    task = ReachTask(arm, floor_z=0.0, floor_link_radius=0.0)
    got = np.asarray(sc.clearances(task, task.params, jnp.asarray(q.T, jnp.float32), jnp.zeros((0, 4, 40)), {})["floor"])
    want = np.array([ref_chain(arm, qi)[1:, 2].min() for qi in q])  # every link but the base's
    np.testing.assert_allclose(got, want, atol=2e-6)
    capsules = dataclasses.replace(task, floor_link_radius=None)  # the link capsules' radius instead
    got_r = sc.clearances(capsules, capsules.params, jnp.asarray(q.T, jnp.float32), jnp.zeros((0, 4, 40)), {})["floor"]
    np.testing.assert_allclose(got_r, want - task.link_radius, atol=2e-6)


def test_floor_clearance_covers_the_extra_capsules():
    """An extra capsule (a "hand" across the tool frame) hangs below the links: the floor clearance is
    the lowest of the links' points and its ends, each less its radius; the export's NumPy twin gives the same."""
    from dh_reference import dh_transforms

    from neuroarm.tasks import scene_numpy

    rng = np.random.default_rng(6)
    hand = (6, (0.0, -0.08, 0.03), (0.0, 0.08, 0.03), 0.025)
    arm = dataclasses.replace(get_arm("thesis6"), extra_capsules=(hand,))
    q = rng.uniform(arm.lower, arm.upper, (40, 6))
    task = ReachTask(arm, floor_z=0.0)
    got = np.asarray(sc.clearances(task, task.params, jnp.asarray(q.T, jnp.float32), jnp.zeros((0, 4, 40)), {})["floor"])
    links, ends = [], []
    for qi in q:
        t = dh_transforms(arm, qi)[6]
        links.append(ref_chain(arm, qi)[1:, 2].min() - task.link_radius)
        ends.append(min((t[:3, :3] @ np.asarray(p) + t[:3, 3])[2] for p in hand[1:3]) - hand[3])
    np.testing.assert_allclose(got, np.minimum(links, ends), atol=2e-6)
    assert (np.asarray(ends) < np.asarray(links) - 1e-3).sum() >= 3  # the hand decides in some poses
    twin = scene_numpy.clearances(task, scene_numpy.capsules_of(task, q.astype(np.float32)), np.zeros((40, 0, 4)), {})
    np.testing.assert_allclose(twin["floor"], got, rtol=0, atol=1e-6)


def test_sensors_and_obstacle_relative_see_the_nearest_primitive_or_floor():
    arm = get_arm("thesis6")
    q = jnp.asarray(arm.start_pose, jnp.float32)[:, None]
    sphere = [{"kind": "sphere", "centre": [0.3, 0.0, 0.3], "radius": 0.05}]
    scene = _slot_first(sc.from_obstacle_set(obstacle_set([sphere])))
    task = ReachTask(arm, scene_slots=(("sphere", 1),), inputs=("joints", "obstacle_relative", "obstacle_sensors"),
                     sensor_range=10.0)
    as_sphere = ReachTask(arm, n_obstacles=1, sensor_range=10.0)
    ball = jnp.asarray([[[0.3], [0.0], [0.3], [0.05]]], jnp.float32)
    np.testing.assert_allclose(sensor_readings(task, task.params, q, jnp.zeros((0, 4, 1)), scene),
                               sensor_readings_chain(arm, q, ball, 10.0, task.sensor_points), atol=2e-6)
    tool = jnp.asarray([[0.3], [0.0], [0.5]], jnp.float32)  # 0.15 m above the ball's surface
    np.testing.assert_allclose(nearest_surface(task, tool, scene)[:, 0], [0.0, 0.0, -0.15, 0.15], atol=2e-6)
    floor = ReachTask(arm, floor_z=0.0)
    np.testing.assert_allclose(nearest_surface(floor, tool, {})[:, 0], [0.0, 0.0, -0.5, 0.5], atol=2e-6)
    assert task.obs_size == 6 + 4 + 9 and as_sphere.n_obstacles == 1


def _down(task, state):
    """A policy that drives joint 2 (the shoulder) forward at full speed: the tool sweeps down."""
    a = jnp.full((task.action_size,) + state.done.shape, 0.5)
    return a.at[1].set(1.0).at[-1].set(0.0)


@pytest.mark.parametrize("margin", [0.0, 0.02])
def test_a_move_below_the_floor_is_a_floor_collision_not_taken_or_held_by_the_filter(margin):
    arm = get_arm("thesis6")
    task = ReachTask(arm, n_steps=30, start=(0.0, 20 * np.pi / 180, 70 * np.pi / 180, 0.0, 60 * np.pi / 180, 0.0),
                     floor_z=0.0, floor_link_radius=0.0, safety_margin=margin)
    targets = jnp.asarray([[0.4, 0.0, 0.0], [0.5, 0.1, 0.0]], jnp.float32)
    ep, trace = policy_trace(task, _down, targets)
    pts = np.stack([[ref_chain(arm, qi) for qi in step] for step in np.asarray(trace.qs[:, 0], np.float64)])
    assert pts[..., 1:, 2].min() >= -1e-6  # no pose ever below the floor
    if margin:  # the barrier keeps the links about the margin clear; nothing is hit
        assert not np.asarray(ep.collided).any() and (np.asarray(ep.held) >= 0).all()
        assert pts[..., 1:, 2].min() > 0.0
    else:
        assert np.asarray(ep.collided).all() and (np.asarray(ep.hit_kind) == sc.KIND_CODES["floor"]).all()
        no_floor = dataclasses.replace(task, floor_z=None, floor_link_radius=None)
        _, free = policy_trace(no_floor, _down, targets)
        steps = np.asarray(ep.steps[0])
        for e, s in enumerate(steps):  # step s hit: the poses before it are the floorless arm's, it is not taken
            np.testing.assert_array_equal(trace.qs[:s, 0, e], free.qs[:s, 0, e])
            np.testing.assert_array_equal(trace.qs[s:, 0, e], np.broadcast_to(free.qs[s - 1, 0, e], trace.qs[s:, 0, e].shape))
            assert ref_chain(arm, np.asarray(free.qs[s, 0, e], float))[1:, 2].min() < 0.0  # where it would have gone


def test_a_box_on_the_path_is_an_obstacle_hit_and_padding_hits_nothing():
    arm = get_arm("thesis6")
    task = ReachTask(arm, n_steps=30, floor_z=0.0, floor_link_radius=0.0,
                     start=(0.0, 20 * np.pi / 180, 70 * np.pi / 180, 0.0, 60 * np.pi / 180, 0.0))
    box = {"kind": "box", "centre": [0.45, 0.0, 0.1], "half_extents": [0.1, 0.2, 0.1], "quat_wxyz": [1, 0, 0, 0]}
    scene = sc.from_obstacle_set(obstacle_set([[box], []]))
    task = dataclasses.replace(task, scene_slots=sc.slots_of(scene))
    targets = jnp.asarray([[0.4, 0.0, 0.0], [0.4, 0.0, 0.0]], jnp.float32)
    ep, _ = policy_trace(task, _down, targets, world=World(scene=scene))
    assert np.asarray(ep.hit_kind[0]).tolist() == [sc.KIND_CODES["obstacle"], sc.KIND_CODES["floor"]]
    assert collision_counts(ep.collided[0], ep.hit_kind[0]) == {"obstacle": 1, "floor": 1, "self": 0}


def test_self_collision_of_a_folded_planar_arm():
    arm = dataclasses.replace(get_arm("planar2"), tool_offset=(0.0, 0.0, 0.0))
    task = ReachTask(arm, self_collision=True, link_radius=0.02)
    q = jnp.asarray([[0.0, 0.0], [0.0, 3.1]], jnp.float32)  # (J, 2): straight; forearm folded back over the upper arm
    # planar2 has links 0 (0.5 m), 1 (0.4 m) and a zero-length tool link: the pair (0, 2) is checked
    kinds = sc.hit_kind(task, task.params, q, jnp.zeros((0, 4, 2)), {})
    assert np.asarray(kinds).tolist() == [0, sc.KIND_CODES["self"]]


def test_scene_tasks_refuse_bad_structure():
    arm = get_arm("thesis6")
    with pytest.raises(ValueError, match="scene_slots"):
        ReachTask(arm, scene_slots=(("table", 1),))
    with pytest.raises(ValueError, match="floor_link_radius"):
        ReachTask(arm, floor_link_radius=0.0)
    with pytest.raises(ValueError, match="scene="):
        ReachTask(arm, scene_slots=(("box", 1),)).reset(None, jnp.zeros((3, 1)))
    ReachTask(arm, floor_z=0.0, safety_margin=0.01)  # a floor alone is something to keep clear of
    jax.block_until_ready(ReachTask(arm, floor_z=0.0).reset(None, jnp.zeros((3, 1))).q)
