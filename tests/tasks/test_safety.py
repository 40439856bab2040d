"""The safety filter between controller and arm: clearance, the barrier step, holding a flagged pose."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.arms.jacobian import scaled_to_limit
from neuroarm.arms.kinematics import chain_points_jf
from neuroarm.experiments.protocols import REPORT_START, get_protocol
from neuroarm.tasks import ReachTask, safety
from neuroarm.tasks.obstacles import clearance_chain, collides_chain, link_distances

ARM = get_arm("oscar6-wrist")


def _random_poses_and_spheres(seed: int, p: int = 4, e: int = 50):
    rng = np.random.default_rng(seed)
    q = jnp.asarray(rng.uniform(-2, 2, (6, p, e)), jnp.float32)
    obs = jnp.asarray(np.concatenate([rng.uniform(-0.9, 0.9, (2, 3, p, e)), rng.uniform(0.02, 0.3, (2, 1, p, e))], 1),
                      jnp.float32)
    return q, obs


def test_clearance_is_the_smallest_capsule_gap_and_agrees_with_the_collision_check():
    q, obs = _random_poses_and_spheres(7)
    gaps = link_distances(chain_points_jf(ARM, q), obs) - 0.03 - obs[None, :, 3]  # (links, K, P, E)
    ref = np.asarray(gaps.min(axis=(0, 1)))
    got = np.asarray(clearance_chain(ARM, q, obs, 0.03))
    np.testing.assert_allclose(got, ref, atol=2e-6)
    hit = np.asarray(collides_chain(ARM, q, obs, 0.03))
    assert np.array_equal(hit, got < 0) and 0 < hit.sum() < hit.size


def test_clearance_gradient_matches_finite_differences():
    q = jnp.asarray(np.radians([20.0, -40.0, -70.0, 0, 0, 0]), jnp.float32)[:, None]
    obs = jnp.asarray([[0.55, 0.25, 0.75, 0.08]], jnp.float32)[:, :, None]
    f = lambda x: clearance_chain(ARM, x, obs, 0.03)[0]  # noqa: E731
    g = np.asarray(jax.grad(f)(q))[:3, 0]
    h = 1e-3
    fd = [(float(f(q.at[j].add(h))) - float(f(q.at[j].add(-h)))) / (2 * h) for j in range(3)]
    np.testing.assert_allclose(g, fd, atol=2e-3)
    assert np.abs(g).max() > 0.05


def _obstacle_task(**kw):
    return ReachTask(ARM, 30, math.radians(5), ("joints", "relative_scaled"), REPORT_START, n_obstacles=1, **kw)


def _push_at_sphere():
    """A sphere on the forearm's path from the start pose, a target, and joint 2 at full speed toward it."""
    sphere = jnp.asarray([[0.8, 0.0, 0.46, 0.05]], jnp.float32)[:, :, None]
    target = jnp.asarray([[0.6], [0.0], [0.3]], jnp.float32)
    push = jnp.asarray([[0.0], [1.0], [0.0], [0.0]], jnp.float32) * math.radians(5)
    return sphere, target, push


def test_far_from_the_sphere_the_filter_leaves_the_step_alone():
    task = _obstacle_task(safety_margin=0.01)
    q = jnp.asarray(REPORT_START, jnp.float32)[:, None]
    far = jnp.asarray([[-0.8, 0.0, 0.3, 0.05]], jnp.float32)[:, :, None]  # behind the base
    delta = jnp.asarray([[0.05], [-0.03], [0.08]], jnp.float32)
    seen = task.reset(None, jnp.asarray([[0.6], [0.0], [0.3]], jnp.float32), far, q)
    np.testing.assert_allclose(np.asarray(safety.safe_delta(task, task.params, seen, delta)), np.asarray(delta), atol=1e-7)


def test_the_filter_slows_an_approach_to_the_margin_and_never_lets_the_arm_hit():
    """Joint 2 driven straight at a sphere on the forearm's path: without the filter the episode ends
    in a collision; with it the gap closes by at most half its excess over the margin per step
    (to first order), the arm stops short of the sphere, and the episode runs its 30 steps."""
    sphere, target, push = _push_at_sphere()
    for margin in (0.0, 0.01):
        task = _obstacle_task(safety_margin=margin)
        s = task.reset(None, target, sphere)
        gaps = []
        step = jax.jit(task.step)
        for _ in range(30):
            s = step(s, push)
            gaps.append(float(clearance_chain(ARM, s.q, s.obstacles, task.link_radius)[0]))
        if margin == 0.0:
            assert bool(s.collided[0]) and int(s.t[0]) < 30
        else:
            assert not bool(s.collided[0]) and int(s.t[0]) == 30
            assert min(gaps) > 0.0 and gaps[-1] == pytest.approx(0.01, abs=2e-3)


def test_a_step_the_collision_check_flags_is_not_taken():
    """A blocked move holds the pose; the dense check along the executed joint path finds no hit."""
    task = _obstacle_task(safety_margin=0.01)
    rng = np.random.default_rng(3)
    targets = jnp.asarray(get_protocol("report-obstacles").train_targets()[:40].T, jnp.float32)
    obs = get_protocol("report-obstacles").obstacles_for(np.asarray(targets.T))
    o = jnp.asarray(np.transpose(obs, (1, 2, 0)), jnp.float32)
    s = task.reset(None, targets, o)
    dense = dataclasses.replace(task, collision_substeps=16, safety_margin=0.0)
    step = jax.jit(task.step)
    dense_hits = jax.jit(lambda a, b: safety.collides_move(dense, dense.params, a, b, o, o))
    for _ in range(30):
        a = jnp.asarray(rng.uniform(-1, 1, (4, 40)) * np.array([[math.radians(5)]] * 3 + [[0.0]]), jnp.float32)
        s2 = step(s, a)
        assert not bool(dense_hits(s.q, s2.q).any())
        s = s2
    assert not bool(s.collided.any())


def test_with_the_barrier_bypassed_the_hold_keeps_the_pose_and_counts_the_step(monkeypatch):
    """The hold on its own: with the barrier step made a no-op, a push into the sphere is flagged;
    the filtered task keeps the pose and counts a held step, the unfiltered one ends in a collision."""
    sphere, target, push = _push_at_sphere()
    monkeypatch.setattr(safety, "safe_delta", lambda task, params, seen, delta, bar=None: delta)
    free, safe = _obstacle_task(), _obstacle_task(safety_margin=0.01)
    s_free, s_safe = free.reset(None, target, sphere), safe.reset(None, target, sphere)
    step_free, step_safe = jax.jit(free.step), jax.jit(safe.step)
    for _ in range(30):
        before = s_safe.q
        s_free, s_safe = step_free(s_free, push), step_safe(s_safe, push)
        if bool(s_free.collided[0]):
            break
    assert bool(s_free.collided[0]) and int(s_safe.held[0]) == 1 and not bool(s_safe.collided[0])
    np.testing.assert_array_equal(np.asarray(s_safe.q), np.asarray(before))  # the flagged step was not taken
    assert int(s_safe.t[0]) == int(s_free.t[0])  # a held step still counts against the 30


def test_with_retries_a_flagged_step_is_shortened_to_the_longest_halving_the_check_passes(monkeypatch):
    """With the barrier bypassed, the push that filter_retries = 0 holds (test above) is halved instead:
    each step the arm takes is the push times 1, 1/2, 1/4 or 1/8, the one it takes when the full push is
    flagged is the longest that passes, the dense check finds no hit, and a step no halving passes is held."""
    sphere, target, push = _push_at_sphere()
    monkeypatch.setattr(safety, "safe_delta", lambda task, params, seen, delta, bar=None: delta)
    task = _obstacle_task(safety_margin=0.01, filter_retries=3)
    dense = dataclasses.replace(task, collision_substeps=16, safety_margin=0.0, filter_retries=0)
    # compiled once each (op by op, the 30 steps and their checks took most of a minute)
    hits = jax.jit(lambda t, a, b: safety.collides_move(t, t.params, a, b, sphere, sphere)[0], static_argnums=0)
    check = lambda a, b: bool(hits(task, a, b))  # noqa: E731
    step = jax.jit(task.step)
    s = task.reset(None, target, sphere)
    shortened = held = 0
    for _ in range(30):
        before = s.q
        s = step(s, push)
        moved = float((s.q - before)[1, 0] / push[1, 0])
        full = before + task.expand(push[:3])
        passing = [f for f in (1.0, 0.5, 0.25, 0.125) if not check(before, before + (full - before) * f)]
        assert moved == pytest.approx(passing[0] if passing else 0.0, abs=1e-5)
        shortened += 0.0 < moved < 1.0
        held += moved == 0.0
        assert not bool(hits(dense, before, s.q))
    assert shortened >= 1 and int(s.held[0]) == held and not bool(s.collided[0])


def test_filter_retries_need_the_filter_among_fixed_obstacles():
    with pytest.raises(ValueError, match="filter_retries"):
        _obstacle_task(filter_retries=2)
    with pytest.raises(ValueError, match="filter_retries"):
        _obstacle_task(safety_margin=0.01, filter_retries=-1)
    with pytest.raises(ValueError, match="filter_retries"):
        _obstacle_task(safety_margin=0.01, filter_retries=2, moving_obstacles=True)


def test_a_start_pose_inside_an_obstacle_is_a_collision_at_once():
    on_shoulder = jnp.asarray([[0.0, 0.0, 0.46, 0.05]], jnp.float32)[:, :, None]  # on the base-shoulder link
    target = jnp.asarray([[0.6], [0.0], [0.3]], jnp.float32)
    for margin in (0.0, 0.01):
        s = _obstacle_task(safety_margin=margin).reset(None, target, on_shoulder)
        assert bool(s.collided[0]) and bool(s.done[0]) and int(s.t[0]) == 0


def test_with_a_locked_joint_the_barrier_holds_with_the_free_joints_alone():
    """The projection uses only joints that move: to first order the free joints' step keeps the
    clearance's fall within safety.SAFETY_RATE of its excess over the margin."""
    task = _obstacle_task(safety_margin=0.01, locked=(1,))  # joint 2, the one nearest the sphere's gradient, locked
    q = jnp.asarray(REPORT_START, jnp.float32)[:, None]
    sphere = jnp.asarray([[0.8, 0.0, 0.46, 0.34]], jnp.float32)[:, :, None]  # 3 cm clear of the arm
    clear = lambda x: clearance_chain(ARM, x, sphere, task.link_radius)[0]  # noqa: E731
    c, g = float(clear(q)), np.asarray(jax.grad(clear)(q))[:3, 0]
    delta = jnp.asarray([[0.0], [1.0], [1.0]], jnp.float32) * math.radians(5)
    assert float(g @ np.asarray(delta)[:, 0]) < -safety.SAFETY_RATE * (c - 0.01)  # unfiltered, the push closes too fast
    seen = task.reset(None, jnp.asarray([[0.6], [0.0], [0.3]], jnp.float32), sphere, q)
    d = np.asarray(safety.safe_delta(task, task.params, seen, delta))[:, 0]
    free = [0, 2]  # joint 2's share is dropped by the lock
    assert float(g[free] @ d[free]) >= -safety.SAFETY_RATE * (c - 0.01) - 1e-5


def test_safety_margin_needs_obstacles_and_a_stepping_mode():
    with pytest.raises(ValueError, match="safety_margin"):
        ReachTask(ARM, 30, inputs=("joints", "relative"), safety_margin=0.01)
    with pytest.raises(ValueError, match="safety_margin"):
        _obstacle_task(safety_margin=-0.01)


def test_improved_obstacle_controller_without_its_network_reaches_most_report_scenarios():
    """The base step (cylindrical path) and the safety filter alone, on the report's 96 scenarios:
    no collision, and most scenarios reached within 5 cm (docs/protocols.md has the figures)."""
    from neuroarm.reproduce.report import zero_residual

    proto = get_protocol("report-obstacles-improved")
    task = proto.make_task()
    pts = get_protocol("report-obstacles").train_targets()
    o = jnp.asarray(np.transpose(proto.obstacles_for(pts), (1, 2, 0)), jnp.float32)
    s = task.reset(None, jnp.asarray(pts.T, jnp.float32), o)
    step = jax.jit(lambda st: task.step(st, zero_residual(task, st)))
    for _ in range(30):
        s = step(s)
    d = np.asarray(jnp.linalg.norm(s.tool - s.target, axis=0))
    assert not bool(s.collided.any())
    assert (d < 0.05).sum() >= 85


def test_the_exported_filter_shortens_a_flagged_step_as_the_simulator():
    """reach_numpy's filter (the exported kit's) against safety.filtered, filter_retries = 3: random
    poses, a random 5-degree step each, a sphere near where the step ends; the same pose taken, the
    same held steps, and every halving (1, 1/2, 1/4, 1/8, none) occurs."""
    from neuroarm.arms.kinematics import tool_position
    from neuroarm.tasks import reach_numpy

    task = _obstacle_task(safety_margin=0.01, filter_retries=3)
    rng = np.random.default_rng(11)
    e = 400
    q0 = np.zeros((e, 6), np.float32)
    q0[:, :3] = rng.uniform(np.radians([-90, -60, -120]), np.radians([90, 30, -30]), (e, 3))
    step = np.zeros_like(q0)
    step[:, :3] = rng.choice([-1.0, 1.0], (e, 3)) * np.radians(5)
    q1 = (q0 + step).astype(np.float32)
    end = np.asarray(tool_position(ARM, jnp.asarray(q1)))
    spheres = np.concatenate([end + rng.uniform(-0.06, 0.06, (e, 3)), rng.uniform(0.01, 0.04, (e, 1))], 1)
    spheres = spheres[:, None, :].astype(np.float32)  # (E, K = 1, 4)
    target = np.full((e, 3), [0.6, 0.0, 0.3], np.float32)
    state = task.reset(None, jnp.asarray(target.T), jnp.asarray(np.transpose(spheres, (1, 2, 0))), jnp.asarray(q0.T))
    ours = reach_numpy.reset(task, q0, target, spheres)
    lower, upper = np.float32(ARM.lower), np.float32(ARM.upper)
    moving = ~np.asarray(state.done)
    q_jax, move_jax, _, held_jax, _ = safety.filtered(task, task.params, state, jnp.asarray(q1.T), jnp.asarray(moving),
                                                      None, jnp.asarray(lower)[:, None], jnp.asarray(upper)[:, None])
    q_np, move_np, _, held_np, _ = reach_numpy._filtered(task, ours, q1, moving, None, lower, upper)
    q_jax = np.where(np.asarray(move_jax)[:, None], np.asarray(q_jax).T, q0)  # the pose the step takes
    q_np = np.where(move_np[:, None], q_np, q0)
    np.testing.assert_allclose(q_np, q_jax, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(held_np, np.asarray(held_jax))
    taken = np.round((q_np - q0)[:, 0] / step[:, 0], 4)[moving]
    assert set(taken) == {1.0, 0.5, 0.25, 0.125, 0.0}, sorted(set(taken))


def test_slide_keeps_the_barriers_part_along_g_and_restores_the_pace_along_the_surface():
    """``safety.slid``: where the barrier cuts a step (short > 0) the result keeps the corrected
    step's part along g and scales its part orthogonal to g by k = min(cap, max|delta| /
    max|corrected|, each joint's room to max|delta|) (at least 1), against a float64 reference; no
    joint then moves past the asked step's largest, so the final scaling to max_delta leaves the
    linear condition g . dq = g . delta + short as it was; where it does not cut, the step is delta
    bit for bit."""
    rng = np.random.default_rng(3)
    md = float(np.deg2rad(5.0))
    g = jnp.asarray(rng.normal(size=(6, 2000)), jnp.float32)
    delta = jnp.asarray(rng.uniform(-md, md, (6, 2000)), jnp.float32)
    short = jnp.asarray(rng.uniform(-0.05, 0.05, 2000), jnp.float32)
    cap = 3.0
    corrected32 = delta + g * (jnp.maximum(short, 0.0) / jnp.maximum((g * g).sum(axis=0), 1e-12))  # safe_delta's
    out32 = safety.slid(delta, corrected32, g, cap)
    out, final = np.asarray(out32), np.asarray(scaled_to_limit(out32, md))
    gn, dn, sn = np.asarray(g, np.float64), np.asarray(delta, np.float64), np.asarray(short, np.float64)
    gg = (gn * gn).sum(0)
    corrected = dn + gn * (np.maximum(sn, 0.0) / gg)
    along = gn * ((gn * corrected).sum(0) / gg)
    orth, pace = corrected - along, np.abs(dn).max(0)
    room, ratio = ((pace - np.sign(orth) * along) / np.abs(orth)).min(0), pace / np.abs(corrected).max(0)
    k = np.clip(np.minimum(ratio, room), 1.0, cap)
    cut, slides = sn > 0, k > 1.0 + 1e-4
    assert cut.sum() > 500 and (~cut).sum() > 500 and slides.sum() > 200 and (slides & (room < ratio)).sum() > 50
    np.testing.assert_allclose(out[:, cut] - along[:, cut], k[cut] * orth[:, cut], rtol=0, atol=1e-5)
    assert (np.abs(out[:, slides]).max(0) <= pace[slides] + 1e-6).all()
    np.testing.assert_allclose((gn * final).sum(0)[slides], (gn * dn).sum(0)[slides] + sn[slides], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(out[:, ~cut], np.asarray(delta)[:, ~cut])
    # a smaller cap binds (k = cap on many of these steps; 3 never does)
    small = np.clip(np.minimum(ratio, room), 1.0, 1.05)
    capped = cut & (small >= 1.05)
    assert capped.sum() > 50, capped.sum()
    out_small = np.asarray(safety.slid(delta, corrected32, g, 1.05))
    np.testing.assert_allclose(out_small[:, cut] - along[:, cut], small[cut] * orth[:, cut], rtol=0, atol=1e-5)


def test_filter_slide_needs_the_filter_and_a_factor_of_at_least_one():
    with pytest.raises(ValueError, match="filter_slide"):
        _obstacle_task(filter_slide=3.0)
    with pytest.raises(ValueError, match="filter_slide"):
        _obstacle_task(safety_margin=0.01, filter_slide=0.5)
    with pytest.raises(ValueError, match="filter_slide"):
        _obstacle_task(safety_margin=0.01, filter_slide=float("nan"))
    assert _obstacle_task(safety_margin=0.01, filter_slide=3.0).filter_slide == 3.0


def test_scene_reach_slides_and_its_twin_follows():
    """scene-reach's filter slides (``filter_slide`` 3, scene-reach-ik's not); the exported twin's
    ``reach_numpy.command`` equals ``ReachTask.command`` with the slide on, random poses with a sphere
    near the tool and random 5-degree steps, and the slide changes a fair share of those steps."""
    from neuroarm.arms.kinematics import tool_position
    from neuroarm.tasks import reach_numpy

    assert get_protocol("scene-reach").make_task().filter_slide == 3.0
    assert get_protocol("scene-reach-ik").make_task().filter_slide == 0.0  # its figures were measured without it
    rng = np.random.default_rng(4)
    e = 300
    q0 = np.zeros((e, 6), np.float32)
    q0[:, :3] = rng.uniform(np.radians([-90, -60, -120]), np.radians([90, 30, -30]), (e, 3))
    end = np.asarray(tool_position(ARM, jnp.asarray(q0)))
    spheres = np.concatenate([end + rng.uniform(-0.08, 0.08, (e, 3)), rng.uniform(0.01, 0.04, (e, 1))], 1)
    spheres = spheres[:, None, :].astype(np.float32)
    target = np.full((e, 3), [0.6, 0.0, 0.3], np.float32)
    n = ARM.n_active
    action = np.concatenate([rng.uniform(-1, 1, (e, n)) * np.radians(5), np.zeros((e, 1))], 1).astype(np.float32)
    steps = {}
    for cap in (0.0, 3.0):
        task = _obstacle_task(safety_margin=0.01, filter_slide=cap)
        state = task.reset(None, jnp.asarray(target.T), jnp.asarray(np.transpose(spheres, (1, 2, 0))), jnp.asarray(q0.T))
        ours = reach_numpy.reset(task, q0, target, spheres)
        jax_step = np.asarray(task.command(state, jnp.asarray(action.T))).T
        np.testing.assert_allclose(reach_numpy.command(task, ours, action), jax_step, rtol=0, atol=1e-6)
        steps[cap] = jax_step
    changed = np.abs(steps[3.0] - steps[0.0]).max(axis=1) > 1e-4
    assert 30 <= changed.sum() < e


def test_hildreth_is_the_projection_onto_the_half_spaces():
    """One constraint: one sweep is the closed-form projection; four in R^6: after enough sweeps, the
    quadratic programme's solution (scipy's SLSQP on the same problem), 12 random problems at once
    (the batch axis)."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(3)
    t, n, m = 12, 6, 4
    x, g, b = rng.normal(size=(n, t)), rng.normal(size=(n, m, t)), rng.normal(size=(m, t)) * 0.5
    one = np.asarray(safety.hildreth(jnp.asarray(x, jnp.float32), jnp.asarray(g[:, :1], jnp.float32),
                                     jnp.asarray(b[:1], jnp.float32), 1))
    short = np.maximum(b[0] - (g[:, 0] * x).sum(0), 0.0) / (g[:, 0] ** 2).sum(0)
    np.testing.assert_allclose(one, x + g[:, 0] * short, rtol=0, atol=1e-5)
    got = np.asarray(safety.hildreth(jnp.asarray(x, jnp.float32), jnp.asarray(g, jnp.float32),
                                     jnp.asarray(b, jnp.float32), 300))
    for k in range(t):
        ref = minimize(lambda y: 0.5 * np.sum((y - x[:, k]) ** 2), x[:, k], jac=lambda y: y - x[:, k], method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda y: g[:, :, k].T @ y - b[:, k],
                                     "jac": lambda y: g[:, :, k].T}], options={"ftol": 1e-14, "maxiter": 500})
        assert ref.success
        np.testing.assert_allclose(got[:, k], ref.x, rtol=0, atol=1e-3)
    assert np.all(np.einsum("nmt,nt->mt", g, got) >= b - 1e-4)  # every half-space holds


@pytest.mark.slow  # 38 s in make test (2026-12-18); filter_links is off in every protocol, Hildreth's sweeps stay tested
def test_every_links_barrier_holds_and_the_twin_follows():
    """``filter_links``: thesis6 in random scenes (a half-space, spheres, self-collision), each asked step 15 degrees
    toward its nearest obstacle. The rows' least is the least clearance; the twin's rows and their
    gradients are the simulator's (``scene.link_rows`` and its JVPs); the exported twin's
    ``reach_numpy.link_barrier`` equals the simulator's ``safety.link_barrier``; with enough sweeps every
    link's linearised condition holds (rows at or above the margin), where the asked step broke it."""
    from test_export_scene import _setup

    from neuroarm.arms.jacobian import jacobian_columns
    from neuroarm.tasks import reach_numpy, scene_numpy
    from neuroarm.tasks import scene as scene_core

    # sphere primitives, not boxes: the same per-link rows, compiled in a fraction of the time (make test)
    task, scenes, _, jax_scene, q = _setup("thesis6", seed=5, slots=(("halfspace", 1), ("sphere", 2)), safety_margin=0.01,
                                           filter_links=3)
    e = q.shape[0]
    ours = reach_numpy.reset(task, q, np.zeros((e, 3), np.float32), scene=scenes)
    c, g = scene_numpy.link_barrier_rows(task, q, ours.spheres, ours.scene)  # (E, M), (E, M, n)
    assert c.shape[1] == task.arm.n_capsules + 1  # a row per capsule (the half-space is a primitive), self-collision
    np.testing.assert_allclose(c.min(axis=1), scene_numpy.clearance(task, scene_numpy.capsules_of(task, q), ours.spheres,
                                                                    ours.scene), rtol=0, atol=1e-6)
    near = g[np.arange(e), c.argmin(axis=1)]
    # 15 degrees (the barrier takes any asked step; the filter scales its result to 5): more rows to break
    delta = (-3 * task.max_delta * near / np.maximum(np.abs(near).max(axis=1, keepdims=True), 1e-9)).astype(np.float32)
    state = task.reset(None, jnp.zeros((3, e)), q0=jnp.asarray(q.T), scene=jax_scene)

    def simulator(s, d):  # the rows, their gradients and the filter's step, one compilation
        rows = lambda x: scene_core.link_rows(task, task.params, x, s.obstacles, s.scene)  # noqa: E731
        return rows(s.q), jnp.stack(jacobian_columns(rows, s.q, task.arm.active_indices)), \
            safety.link_barrier(task, task.params, s, d)

    c_j, g_j, want = (np.asarray(x) for x in jax.jit(simulator)(state, jnp.asarray(delta.T)))
    np.testing.assert_allclose(c, c_j.T, rtol=0, atol=1e-6)
    np.testing.assert_allclose(g, np.transpose(g_j, (2, 1, 0)), rtol=0, atol=1e-5)
    want = want.T
    np.testing.assert_allclose(reach_numpy.link_barrier(task, ours, delta, 3), want, rtol=0, atol=1e-5)
    out = reach_numpy.link_barrier(task, ours, delta, 60)
    b, above = -0.5 * (c - 0.01), c >= 0.01
    before = (np.einsum("emn,en->em", g, delta) < b - 1e-5) & above  # rows the asked step breaks
    assert before.any(axis=1).sum() >= 8
    assert not ((np.einsum("emn,en->em", g, out) < b - 1e-5) & above).any()


def test_filter_links_needs_the_filter_in_a_scene():
    with pytest.raises(ValueError, match="filter_links"):
        ReachTask(ARM, n_obstacles=1, safety_margin=0.01, filter_links=3)  # spheres only: not a scene
    with pytest.raises(ValueError, match="filter_links"):
        ReachTask(ARM, self_collision=True, safety_margin=0.01, filter_links=-1)
    with pytest.raises(ValueError, match="filter_links"):
        ReachTask(ARM, self_collision=True, filter_links=3)  # no safety margin
    assert ReachTask(ARM, self_collision=True, safety_margin=0.01, filter_links=3).filter_links == 3
    assert get_protocol("scene-reach").make_task().filter_links == 0  # not the protocol's yet: its networks are not trained with it
