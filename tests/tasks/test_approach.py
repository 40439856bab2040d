"""The straight-clear base's turn toward a scene's approach direction (tasks/actions.py:approach_motion,
its NumPy twin, the task field and the scene key ``target.approach``)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.arms.kinematics import tool_pose
from neuroarm.errors import UserError
from neuroarm.tasks import ReachTask, actions_numpy
from neuroarm.tasks.actions import approach_motion, approach_alignment

E = 64


def _task(arm, approach, **kw):
    return ReachTask(arm=arm, n_obstacles=1, mode="cartesian", residual=True, residual_base="straight-clear",
                     safety_margin=0.01, approach=approach, **kw)


def _poses(arm, rng):
    return np.stack([rng.uniform(lo * 0.7, hi * 0.7, E) for lo, hi in zip(arm.lower, arm.upper)], -1).astype(np.float32)


def _unit(v):
    v = np.asarray(v, np.float64)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def test_the_turn_raises_the_alignment_at_the_asked_pace_and_its_twin_is_the_simulators():
    """Panda, random poses and one random direction, joint 3 locked: a small step along the motion
    raises z . a wherever the tool is not aligned; the motion's largest joint is gain x max_delta x
    min(1, 1 - c); the locked joint takes no part; the NumPy twin agrees to 1e-6 rad."""
    arm, rng = get_arm("panda"), np.random.default_rng(5)
    task = _task(arm, _unit(rng.normal(size=3)), locked=(2,))
    q = _poses(arm, rng)
    free = np.ones((E, arm.n_joints), np.float32)
    free[:, 2] = 0.0
    motion = jax.jit(lambda x, f: approach_motion(task, task.params, x, f))
    v = np.asarray(motion(jnp.asarray(q.T), jnp.asarray(free.T))).T  # (E, n_active)
    c = np.asarray(approach_alignment(task, jnp.asarray(q.T)))
    assert np.all(v[:, 2] == 0.0) and (c < 0.9).sum() >= E // 2
    gain, _ = actions_numpy.APPROACH
    np.testing.assert_allclose(np.abs(v).max(-1), gain * task.max_delta * np.clip(1 - c, 0, 1), rtol=1e-5, atol=1e-7)
    stepped = q.copy()
    stepped[:, list(arm.active_indices)] += 1e-3 * v / np.maximum(np.abs(v).max(-1, keepdims=True), 1e-12)
    c2 = np.asarray(approach_alignment(task, jnp.asarray(stepped.T)))
    assert np.all(c2[c < 0.999] > c[c < 0.999])
    twin = actions_numpy.approach_motion(task, q, free)
    np.testing.assert_allclose(twin, v, rtol=0, atol=1e-6)


def test_aligned_tool_does_not_turn():
    """Where the tool already points along the direction the motion is nil (to float32 rounding)."""
    arm, rng = get_arm("ur5"), np.random.default_rng(6)
    q = _poses(arm, rng)[:1]
    _, rot = tool_pose(arm, jnp.asarray(q[0]))
    task = _task(arm, _unit(np.asarray(rot)[:, 2]))
    v = np.asarray(approach_motion(task, task.params, jnp.asarray(q.T), jnp.ones((arm.n_joints, 1))))
    assert np.abs(v).max() <= 1e-6


@pytest.mark.parametrize("fields", [dict(approach=(1.0, 1.0, 0.0)), dict(approach=(1.0, 0.0)),
                                    dict(approach=(1.0, 0.0, 0.0), residual_base="straight"),
                                    dict(approach=(1.0, 0.0, 0.0), residual=False, mode="delta", safety_margin=0.0)])
def test_a_task_refuses_an_approach_it_cannot_follow(fields):
    arm = get_arm("ur5")
    base = dict(n_obstacles=1, mode="cartesian", residual=True, residual_base="straight-clear", safety_margin=0.01)
    with pytest.raises(ValueError, match="approach"):
        ReachTask(arm=arm, **{**base, **fields})


def _shelf(approach):
    """shelf.yaml with ``target.approach`` set (the shipped file sets none), through the scene schema."""
    import yaml

    from neuroarm.scenes.schema import parse_scene

    data = yaml.safe_load(open("examples/scenes/shelf.yaml"))
    data["target"]["approach"] = list(approach)
    return parse_scene(data, "shelf with an approach")


def test_the_shelf_scene_gives_each_arm_its_direction_in_its_own_base_frame():
    """shelf.yaml with approach [-1, 0, 0] (into the compartments): the UR5 stands unturned, the Panda is
    turned 180 degrees (its ``bases`` entry), so its direction is +x; the re-solving IK variant of the
    protocol has no straight-clear base to follow it; a scene without the key (the shipped files) gives none."""
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.scenes.schema import read_scene

    shelf = _shelf((-1.0, 0.0, 0.0))
    ur5 = PROTOCOLS["scene-reach"].make_task(get_arm("ur5"), scene=shelf)
    panda = PROTOCOLS["scene-reach"].make_task(get_arm("panda"), scene=shelf)
    np.testing.assert_allclose(ur5.approach, (-1.0, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(panda.approach, (1.0, 0.0, 0.0), atol=1e-12)
    assert PROTOCOLS["scene-reach-ik"].make_task(get_arm("ur5"), scene=shelf).approach is None
    for name in ("table-boxes", "shelf"):
        shipped = read_scene(f"examples/scenes/{name}.yaml")
        assert PROTOCOLS["scene-reach"].make_task(get_arm("ur5"), scene=shipped).approach is None


def test_a_zero_approach_is_refused_naming_the_key():
    from neuroarm.scenes.schema import parse_scene

    with pytest.raises(UserError, match=r"field 'target\.approach': must be a non-zero vector"):
        parse_scene({"target": {"regions": [{"centre": [0.4, 0, 0.3], "size": [0.1, 0.1, 0.1]}],
                                "approach": [0.0, 0.0, 0.0]}}, "scene")


def test_a_scene_without_approach_keeps_its_digest():
    """Scenario files record the digest of their scene; the shipped scenes' are the ones recorded before the
    key existed (by the tree before it), so their kept scenario files stay valid."""
    from neuroarm.scenes.scenarios import scene_digest
    from neuroarm.scenes.schema import read_scene

    tb = read_scene("examples/scenes/table-boxes.yaml")
    assert scene_digest(tb) == "32f2180b1f20c2cd18440e9f251437d33f8cea2cd3d87bdad9ac1f56a6d92130"
    assert scene_digest(read_scene("examples/scenes/shelf.yaml")) == \
        "521d10e06612005226c3e573bc6b14c3d420ccfb8dd3c89a90b1af604f543e05"
    turned = tb.model_copy(update={"target": tb.target.model_copy(update={"approach": (0.0, 0.0, -1.0)})})
    assert scene_digest(turned) != scene_digest(tb)


@pytest.mark.slow  # 54 s in make test (2026-12-18); the kit's turn runs in make test's export --check of a scene-reach run
def test_the_cartesian_step_with_the_turn_equals_its_twin_and_keeps_the_tools_step():
    """The whole residual Cartesian step (damped least squares, the clearance field of a sphere near
    the links, the turn, its null-space projection, the scaling to max_delta) in the simulator and the
    NumPy twin, Panda with a random direction: equal to 1e-5 rad; with the network's output zero the turn
    moves the joints but, in the null space, keeps the direction of the tool's first-order motion (median
    cosine against the base without it > 0.99)."""
    from neuroarm.arms.kinematics import chain_points_jf
    from neuroarm.tasks.actions import ACTIONS

    arm, rng = get_arm("panda"), np.random.default_rng(8)
    task = _task(arm, _unit(rng.normal(size=3)))
    q = _poses(arm, rng)
    pts = np.asarray(chain_points_jf(arm, jnp.asarray(q.T)))  # (P, 3, E)
    near = pts[rng.integers(2, pts.shape[0], E), :, np.arange(E)]  # a chain point per episode
    off = rng.normal(size=(E, 3))
    centre = near + off / np.linalg.norm(off, axis=-1, keepdims=True) * 0.2
    spheres = np.concatenate([centre, np.full((E, 1), 0.05)], -1).astype(np.float32)[:, None, :]  # (E, 1, 4)
    target = (np.asarray(pts[-1]).T + rng.uniform(-0.2, 0.2, (E, 3))).astype(np.float32)
    state = task.reset(None, jnp.asarray(target.T), jnp.asarray(spheres.transpose(1, 2, 0)), jnp.asarray(q.T))
    action = np.zeros((E, 4), np.float32)
    step = jax.jit(lambda t, s, a: ACTIONS["cartesian"].deltas(t, t.params, s, a), static_argnums=0)
    want = np.asarray(step(task, state, jnp.asarray(action.T))).T
    got = actions_numpy.deltas(task, q, np.asarray(state.tool).T, target, np.asarray(state.free).T, action,
                               spheres, {})
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    # the step without the turn from the twin (its field and step are checked against the simulator's in
    # tests/test_export_scene.py), not from a second compilation of the Panda's whole step (about 45 s of make test)
    plain = actions_numpy.deltas(dataclasses.replace(task, approach=None), q, np.asarray(state.tool).T, target,
                                 np.asarray(state.free).T, action, spheres, {})
    assert np.abs(want - plain).max() > 1e-3  # the turn moves the joints
    from neuroarm.arms.numpy_jacobian import tool_columns
    cols = tool_columns(arm, q, arm.active_indices)
    moved = lambda dq: sum(c * dq[:, k, None] for k, c in enumerate(cols))  # noqa: E731
    # both steps are scaled to max_delta: compare directions of the tool's motion
    a, b = moved(want), moved(plain)
    cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    assert np.median(cos) > 0.99


def test_the_baselines_tasks_drop_the_turn_and_an_opposite_direction_is_refused():
    """The re-solving IK and potential-field rows take a shelf task in joint-delta mode behind its filter: without the residual base
    they cannot follow the direction, so their tasks carry none (before, building them raised). A
    direction opposite to the tool's axis in the start pose (both arms start pointing down) gives the
    turn no gradient: make_task says so instead of training an arm that never turns."""
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.reproduce.beyond.measure import filtered_planner_task

    task = PROTOCOLS["scene-reach"].make_task(get_arm("ur5"), scene=_shelf((-1.0, 0.0, 0.0)))
    assert task.approach is not None and filtered_planner_task(task).approach is None  # the scene tables' planner rows (reproduce/scenes/measure.py)
    up = _shelf((0.0, 0.0, 1.0))
    for arm in ("ur5", "panda"):
        with pytest.raises(UserError, match="opposite to the tool's axis"):
            PROTOCOLS["scene-reach"].make_task(get_arm(arm), scene=up)
    tilted = _shelf((0.05, 0.0, 1.0))
    assert PROTOCOLS["scene-reach"].make_task(get_arm("ur5"), scene=tilted).approach is not None
