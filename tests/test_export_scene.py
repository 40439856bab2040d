"""The export's NumPy scene (tasks/scene_numpy.py, geometry/numpy_primitives.py) against the simulator's
JAX scene (tasks/scene.py, scene_sensing.py, safety.py): every primitive kind, self-collision, link
extensions and offsets, extra capsules, the nearest surface point, the barrier, and whole task steps."""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.scenes.scenarios import obstacle_set
from neuroarm.tasks import ReachTask, safety
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks import scene_numpy, scene_sensing
from neuroarm.tasks import reach_numpy

SLOTS = (("halfspace", 1), ("sphere", 1), ("capsule", 1), ("box", 2), ("cylinder", 1))
E = 48


def _scene(rng) -> list[dict]:
    c = lambda: [float(x) for x in rng.uniform(-0.6, 0.6, 3)]  # noqa: E731
    out = [{"kind": "halfspace", "point": [0.0, 0.0, float(rng.uniform(-0.4, -0.2))],
            "normal": [0.0, float(rng.uniform(-0.2, 0.2)), 1.0]},
           {"kind": "sphere", "centre": c(), "radius": float(rng.uniform(0.05, 0.2))},
           {"kind": "capsule", "p0": c(), "p1": c(), "radius": float(rng.uniform(0.03, 0.1))},
           {"kind": "box", "centre": c(), "half_extents": [float(x) for x in rng.uniform(0.03, 0.15, 3)],
            "quat_wxyz": [float(x) for x in rng.normal(size=4)]},
           {"kind": "cylinder", "centre": c(), "axis": [float(x) for x in rng.normal(size=3)],
            "radius": float(rng.uniform(0.03, 0.15)), "half_length": float(rng.uniform(0.05, 0.2))}]
    return out[:3] + out[4:] if rng.uniform() < 0.3 else out  # some episodes leave box slots empty


def _arm(name: str):
    """A preset, or "thesis6-hand": thesis6 with two extra capsules (a hand across the tool frame, one
    beside link 2), with the pairs that touch in every pose excluded (neuroarm.arms.links.find_exclusions)."""
    if name != "thesis6-hand":
        return get_arm(name)
    extras = ((6, (0.0, -0.08, 0.03), (0.0, 0.08, 0.03), 0.03), (3, (0.05, 0.0, -0.1), (0.05, 0.0, 0.05), 0.04))
    arm = get_arm("thesis6")
    return dataclasses.replace(arm, extra_capsules=extras, self_exclude=arm.self_exclude + ((1, 8), (3, 8)))


def _kit_task(task):
    """``task`` on the export kit's own classes (neuroarm_kit/spec.py), from its io.json fields."""
    from neuroarm.experiments.controller_io import arm_dict
    from neuroarm.export import kit_spec
    from neuroarm.tasks.serialize import task_to_dict

    return kit_spec.Task(kit_spec.Arm(json.loads(json.dumps(arm_dict(task.arm)))), json.loads(json.dumps(task_to_dict(task))))


def _setup(arm_name: str, seed: int = 0, slots=SLOTS, **task_fields):
    rng = np.random.default_rng(seed)
    arm = _arm(arm_name)
    kinds = dict(slots)
    scenes = [[o for o in _scene(rng) if o["kind"] in kinds] for _ in range(E)]
    task = ReachTask(arm=arm, scene_slots=slots, self_collision=True, link_radius=0.04, **task_fields)
    padded = scene_core.from_obstacle_set(obstacle_set(scenes, {k: kinds.get(k, 0) for k in scene_core.PRIMITIVE_KINDS}),
                                          slots)  # episode-first
    jax_scene = {k: {n: jnp.moveaxis(jnp.asarray(a), 0, -1) for n, a in v.items()} for k, v in padded.items()}
    q = np.stack([rng.uniform(arm.lower[j], arm.upper[j], E) for j in range(arm.n_joints)], -1).astype(np.float32)
    return task, scenes, padded, jax_scene, q


# ur5: per-link radii, extensions and offsets; its JAX scene compiles slowly (30 s, loaded machine)
@pytest.fixture(scope="module", params=["thesis6-hand", pytest.param("ur5", marks=pytest.mark.slow)])
def setup(request):
    return _setup(request.param)


def test_scene_arrays_pad_as_the_simulator(setup):
    task, scenes, padded, _, _ = setup
    ours = scene_numpy.scene_arrays(task, scenes)
    assert set(ours) == set(padded)
    for kind in padded:
        for name in padded[kind]:
            assert np.array_equal(ours[kind][name], padded[kind][name]), (kind, name)


def test_clearances_hit_kinds_and_nearest_surface_equal_the_simulator(setup):
    task, scenes, _, jax_scene, q = setup
    spheres = jnp.zeros((0, 4, E))
    ours_scene = scene_numpy.scene_arrays(task, scenes)
    none = np.zeros((E, 0, 4), np.float32)
    want = jax.jit(lambda x: scene_core.clearances(task, task.params, x, spheres, jax_scene))(jnp.asarray(q.T))
    got = scene_numpy.clearances(task, scene_numpy.capsules_of(task, q), none, ours_scene)
    kit = _kit_task(task)  # the export kit's own classes, as an exported controller reads io.json
    on_kit = scene_numpy.clearances(kit, scene_numpy.capsules_of(kit, q), none, scene_numpy.scene_arrays(kit, scenes))
    assert set(got) == set(want) == set(on_kit) == {"obstacle", "self"}
    for k in want:
        np.testing.assert_allclose(got[k], np.asarray(want[k]), rtol=0, atol=1e-6)
        np.testing.assert_array_equal(on_kit[k], got[k])
    if task.arm.extra_capsules:  # the extra capsules decide some of the clearances
        bare = dataclasses.replace(task, arm=dataclasses.replace(task.arm, extra_capsules=(),
                                                                 self_exclude=get_arm("thesis6").self_exclude))
        links = scene_numpy.clearances(bare, scene_numpy.capsules_of(bare, q), none, ours_scene)
        decided = {k: int((got[k] < links[k] - 1e-3).sum()) for k in got}  # measured: 15 obstacle, 2 self of 48
        assert decided["obstacle"] >= 3 and decided["self"] >= 1, decided
    kinds = jax.jit(lambda x: scene_core.hit_kind(task, task.params, x, spheres, jax_scene))(jnp.asarray(q.T))
    ours = scene_numpy.hit_kind(task, q, none, ours_scene)
    assert np.array_equal(ours, np.asarray(kinds))
    assert {0, 1} <= set(ours.tolist())  # free poses and obstacle hits both occur
    tool = np.random.default_rng(1).uniform(-0.7, 0.7, (E, 3)).astype(np.float32)
    near = jax.jit(lambda t: scene_sensing.nearest_surface(task, t, jax_scene))(jnp.asarray(tool.T))
    np.testing.assert_allclose(scene_numpy.nearest_surface(task, tool, ours_scene), np.asarray(near).T, rtol=0, atol=1e-6)


@pytest.mark.slow  # the barrier's JVPs through every kind compile for 2-3 min (loaded machine)
def test_barrier_gradient_equals_the_simulator(setup):
    task, scenes, _, jax_scene, q = setup
    task = dataclasses.replace(task, safety_margin=0.01)
    state = task.reset(None, jnp.zeros((3, E)), q0=jnp.asarray(q.T), scene=jax_scene)
    c, _, g = jax.jit(lambda s: safety.barrier(task, task.params, s))(state)
    none = np.zeros((E, 0, 4), np.float32)
    ours = scene_numpy.scene_arrays(task, scenes)
    c_np, _, g_np = scene_numpy.barrier(task, q, none, none, ours, False)
    np.testing.assert_allclose(c_np, np.asarray(c), rtol=0, atol=1e-6)
    # where the cylinder is nearest, its golden search ends where float rounding leaves it: along a
    # segment parallel to its side the minimum is flat, any witness point is right and the gradient
    # depends on which; elsewhere the gradients agree to float32 rounding
    err = np.abs(g_np - np.asarray(g).T).max(-1)
    cyl = np.asarray(jax.jit(lambda x: scene_core._kind_distance("cylinder", jax_scene["cylinder"],
                                                                 *scene_core.link_capsules(task.arm, x, 0.04)))(
        jnp.asarray(q.T))) <= np.asarray(c) + 1e-6
    assert err[~cyl].max() <= 1e-5 and (~cyl).sum() >= E // 2
    assert np.median(err[cyl]) <= 1e-3 if cyl.any() else True


def _step_fn(task):
    return jax.jit(lambda s, a: task.step(s, a))


@pytest.mark.slow  # the scene step compiles for ~4 min (loaded machine)
@pytest.mark.parametrize("base", ["straight", "straight-clear"])
def test_task_steps_equal_the_simulator_step_by_step(base):
    """A residual Cartesian controller behind the safety filter (as scene-reach: a cut step slides up to
    3x, a flagged step is halved up to 3 times), random actions, on thesis6 in random scenes: pose, hit and hit kind after every step;
    on the straight base and on straight-clear (its links' clearance field, a second set of JVPs). No
    cylinder: its barrier gradient is equal only where its witness point is unique
    (test_barrier_gradient_equals_the_simulator)."""
    task, scenes, _, jax_scene, q = _setup("thesis6", seed=3, slots=SLOTS[:4], mode="cartesian", residual=True,
                                           residual_base=base, safety_margin=0.01, max_cartesian=0.1,
                                           n_steps=8, filter_retries=3, filter_slide=3.0)
    rng = np.random.default_rng(4)
    q0 = np.broadcast_to(np.asarray(task.start_pose, np.float32), (E, task.arm.n_joints)).copy()
    target = rng.uniform(-0.5, 0.5, (E, 3)).astype(np.float32)
    state = task.reset(None, jnp.asarray(target.T), q0=jnp.asarray(q0.T), scene=jax_scene)
    ours = reach_numpy.reset(task, q0, target, scene=scenes)
    step = _step_fn(task)
    hits = 0  # episode-steps in collision (reported, not required)
    for _ in range(task.n_steps):
        action = rng.uniform(-1.0, 1.0, (E, task.action_size)).astype(np.float32)
        action[:, -1] = 0.0  # no stop
        action[:, :3] *= np.float32(task.max_cartesian)
        # each step from the simulator's state (float32 rounding through the damped least squares step
        # grows over an episode: measured 1.2e-5 rad in one of 48 episodes after 8 steps, unsynced)
        ours = dataclasses.replace(ours, q=np.asarray(state.q).T.copy(), tool=np.asarray(state.tool).T.copy(),
                                   done=np.asarray(state.done).copy(), collided=np.asarray(state.collided).copy(),
                                   held=np.asarray(state.held).copy(), hit_kind=np.asarray(state.hit_kind).copy(),
                                   t=np.asarray(state.t).copy())
        state = step(state, jnp.asarray(action.T))
        ours = reach_numpy.step(task, ours, action)
        # straight-clear's link motion is its field over the field's largest joint (v / max |v|, at least
        # v_floor): float32 rounding of v, relative ~1e-7, grows where |v| is small (measured 5.4e-6 rad in
        # one of 288 joints; the gradient of the least clearance it replaced flipped joints by 0.17 rad)
        atol = 1e-6 if base == "straight" else 1e-5
        np.testing.assert_allclose(ours.q, np.asarray(state.q).T, rtol=0, atol=atol)
        np.testing.assert_allclose(ours.tool, np.asarray(state.tool).T, rtol=0, atol=atol)
        assert np.array_equal(ours.collided, np.asarray(state.collided))
        assert np.array_equal(ours.hit_kind, np.asarray(state.hit_kind))
        assert np.array_equal(ours.held, np.asarray(state.held))
        hits += int(np.asarray(state.collided).sum())
    # measured: no step held by the filter in these 8 steps (the hold path is checked by --check runs)


@pytest.fixture(scope="module")
def scene_run(tmp_path_factory):
    """A random-network scene-reach run (UR5 in table-boxes) with 6 test scenarios in its directory."""
    from random_runs import random_run_dir

    from neuroarm.scenes.generate import generate_scenarios
    from neuroarm.scenes.scenarios import write_scenarios
    from neuroarm.scenes.schema import read_scene

    run = tmp_path_factory.mktemp("scene-run")
    task = random_run_dir(run, "scene-reach")
    scene = read_scene("examples/scenes/table-boxes.yaml")
    scenarios, _ = generate_scenarios(scene, task.arm, 6, 7)
    write_scenarios(run / "scenarios-test.jsonl", {"scene": scene.name, "arm": task.arm.name, "seed": 7,
                                                   "link_radius": scene.link_radius}, scenarios)
    return run


@pytest.mark.slow  # the UR5 scene rollout compiles for minutes on a loaded machine
@pytest.mark.parametrize("fmt", ["numpy", "onnx"])
def test_check_passes_for_a_scene_reach_run(scene_run, tmp_path, fmt):
    from neuroarm.export import export_run

    result = export_run(scene_run, fmt, tmp_path / "out", check=True, n_check=6)
    replay = result.replay
    assert replay.n == 6 and replay.max_distance_error <= 1e-5 and replay.collision_mismatches == 0
    layout = json.loads((tmp_path / "out" / "io.json").read_text())
    assert layout["scene"]["slots"] == {"halfspace": 1, "box": 4} or set(layout["scene"]["slots"]) == {"halfspace", "box"}
    assert "scene=scene" in (tmp_path / "out" / "README.md").read_text()


SMALL_SCENE = {  # oscar6-wrist on a floor with one box between start and target: compiles in seconds, not minutes
    "name": "small", "link_radius": 0.03, "target_clearance": 0.01,
    "static": [{"kind": "halfspace", "point": [0.0, 0.0, -0.3], "normal": [0.0, 0.0, 1.0]}],
    "target": {"regions": [{"centre": [0.45, 0.3, 0.3], "size": [0.2, 0.3, 0.2]}], "approach": [1.0, 0.0, -1.0]},
    "random": [{"kind": "box", "count": [1, 1], "size_min": [0.04, 0.04, 0.04], "size_max": [0.08, 0.08, 0.08],
                "along": [0.4, 0.6], "lateral": 0.05}],
}


def test_check_passes_for_a_small_scene_reach_run(tmp_path):
    """``export --check`` on a scene-reach run in make test (issue 18): oscar6-wrist with an extra capsule (a
    "hand" across its tool frame: the kit's capsules, barrier and clearance field carry it) in a floor-and-box scene
    (its scene rollout compiles in about 18 s, thesis6's in 28 s),
    12 test scenarios, ONNX (the NumPy format shares the kit; its network is checked by the other
    families). The UR5 in table-boxes, both formats, is the slow test above."""
    from random_runs import random_run_dir

    from neuroarm.export import export_run
    from neuroarm.scenes.generate import generate_scenarios
    from neuroarm.scenes.scenarios import write_scenarios
    from neuroarm.scenes.schema import parse_scene

    scene = parse_scene(SMALL_SCENE, "small scene")
    arm = dataclasses.replace(get_arm("oscar6-wrist"), extra_capsules=((4, (0.0, -0.04, 0.02), (0.0, 0.04, 0.02), 0.02),))
    task = random_run_dir(tmp_path / "run", "scene-reach", arm, scene)
    assert dict(task.scene_slots) == {"halfspace": 1, "box": 1} and task.self_collision
    # the kit runs the turn's code path (oscar6-wrist has no null space, so little of the turn survives the
    # projection); its numbers are checked on the Panda in tests/tasks/test_approach.py
    assert task.approach is not None
    scenarios, _ = generate_scenarios(scene, task.arm, 12, 5)
    write_scenarios(tmp_path / "run" / "scenarios-test.jsonl", {"scene": scene.name, "arm": task.arm.name, "seed": 5,
                                                                "link_radius": scene.link_radius}, scenarios)
    replay = export_run(tmp_path / "run", "onnx", tmp_path / "out", check=True, n_check=12).replay
    assert replay.n == 12 and replay.max_distance_error <= 1e-5 and replay.collision_mismatches == 0


def test_a_safety_filter_among_cylinders_is_refused_in_one_line(tmp_path):
    """The cylinder's barrier gradient has no exact twin (test_barrier_gradient_equals_the_simulator)."""
    from types import SimpleNamespace

    from neuroarm.errors import UserError
    from neuroarm.experiments.controller_io import save_controller
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.export import export_run

    protocol = PROTOCOLS["scene-reach"]
    task = dataclasses.replace(protocol.make_task(), scene_slots=(("halfspace", 1), ("cylinder", 2)))
    mlp = protocol.make_mlp(task)
    save_controller(tmp_path / "run", SimpleNamespace(mlp=mlp, task=task, protocol=protocol, arm=task.arm),
                    np.zeros(mlp.n_params, np.float32))
    with pytest.raises(UserError) as err:
        export_run(tmp_path / "run", "numpy", tmp_path / "out")
    assert "\n" not in str(err.value) and "cylinders" in str(err.value) and not (tmp_path / "out").exists()


def test_a_scene_given_to_a_task_without_scene_slots_is_refused_not_ignored():
    task = ReachTask(arm=get_arm("thesis6"))
    box = {"kind": "box", "centre": [0.4, 0.0, 0.2], "half_extents": [0.1, 0.1, 0.1], "quat_wxyz": [1, 0, 0, 0]}
    with pytest.raises(ValueError, match="no scene slots"):
        reach_numpy.reset(task, np.zeros(6), np.array([0.4, 0.0, 0.3]), scene=[box])
    state = reach_numpy.reset(task, np.zeros(6), np.array([0.4, 0.0, 0.3]), scene=[])  # nothing to ignore
    assert not state.collided


def test_clearance_field_equals_the_simulator_with_spheres_a_floor_and_a_locked_joint():
    """straight-clear's link motion (its clearance field, tasks/scene.py:link_point_gaps) in the NumPy
    twin against the compiled ``StraightClear.null_motion``: thesis6 with two spheres near its links, a
    floor with its own link radius and joint 2 locked, random poses. The motion is not zero in most
    episodes, and the locked joint takes no part."""
    from neuroarm.arms.kinematics import chain_points_jf
    from neuroarm.tasks import actions_numpy
    from neuroarm.tasks.actions import RESIDUAL_BASES

    arm, rng = get_arm("thesis6"), np.random.default_rng(11)
    task = ReachTask(arm=arm, n_obstacles=2, floor_z=-0.05, floor_link_radius=0.02, locked=(1,), mode="cartesian",
                     residual=True, residual_base="straight-clear", safety_margin=0.01, link_radius=0.04)
    q = np.stack([rng.uniform(lo * 0.7, hi * 0.7, E) for lo, hi in zip(arm.lower, arm.upper)], -1).astype(np.float32)
    pts = np.asarray(chain_points_jf(arm, jnp.asarray(q.T)))  # (P, 3, E)
    near = pts[rng.integers(1, pts.shape[0], (2, E)), :, np.arange(E)]  # (2, E, 3): a chain point per sphere
    offset = rng.normal(size=(2, E, 3))
    centre = near + offset / np.linalg.norm(offset, axis=-1, keepdims=True) * rng.uniform(0.1, 0.2, (2, E, 1))
    spheres = np.concatenate([centre, np.full((2, E, 1), 0.05)], -1).astype(np.float32).transpose(1, 0, 2)  # (E, K, 4)
    state = task.reset(None, jnp.zeros((3, E)), jnp.asarray(spheres.transpose(1, 2, 0)), jnp.asarray(q.T))
    base = RESIDUAL_BASES["straight-clear"]
    want = np.asarray(jax.jit(lambda s: base.null_motion(task, task.params, s))(state)).T  # (E, n_active)
    got = actions_numpy.null_motion(task, q, np.asarray(state.free).T, spheres, {})
    moving = np.abs(want).max(-1) > 0
    assert moving.sum() >= E // 2
    assert np.all(want[:, list(arm.active_indices).index(1)] == 0.0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)


def test_field_point_distances_are_zero_length_capsules_in_the_simulator_and_the_twin(monkeypatch):
    """``link_point_gaps`` measures its balls with the closed-form point distances
    (``geometry.kinds.point_distance``: the box without its piece search, the cylinder without its
    golden section); assembled over links, slots and padding they give what the capsule distances
    give zero-length capsules, values and derivatives, on thesis6 against every kind at random poses;
    the NumPy twin's balls equal the simulator's. Centres inside a box or a cylinder:
    tests/geometry/test_properties.py (test_point_distance_is_a_zero_length_capsules_...)."""
    from neuroarm.geometry.kinds import kind_distance

    task, scenes, _, jax_scene, q = _setup("thesis6", seed=3)
    spheres, x = jnp.zeros((0, 4, E)), jnp.asarray(q.T)
    tangent = jnp.asarray(np.random.default_rng(4).normal(size=q.T.shape), jnp.float32)

    def gaps_and_slope():
        gaps = lambda y: scene_core.link_point_gaps(task, task.params, y, spheres, jax_scene)  # noqa: E731
        return [np.asarray(a) for a in jax.jit(lambda y, t: jax.jvp(gaps, (y,), (t,)))(x, tangent)]

    closed = gaps_and_slope()
    monkeypatch.setattr(scene_core, "point_distance", lambda kind, p, r, g: kind_distance(kind, p, p, r, g, exact_depth=False))
    segment = gaps_and_slope()
    finite = np.isfinite(segment[0])
    assert np.array_equal(finite, np.isfinite(closed[0])) and (segment[0][finite] < 0).sum() >= 10
    np.testing.assert_allclose(closed[0][finite], segment[0][finite], rtol=0, atol=1e-6)
    np.testing.assert_allclose(closed[1][finite], segment[1][finite], rtol=0, atol=1e-5)
    none = np.zeros((E, 0, 4), np.float32)
    twin = scene_numpy.link_point_gaps(task, scene_numpy.capsules_of(task, q), none, scene_numpy.scene_arrays(task, scenes))
    twin = np.sort(np.stack([np.broadcast_to(np.asarray(g), (E,)) for g in twin]), axis=0)  # its own order of balls
    np.testing.assert_allclose(twin, np.sort(closed[0], axis=0), rtol=0, atol=1e-6)

