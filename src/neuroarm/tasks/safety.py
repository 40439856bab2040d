"""The safety filter between controller and arm, and the collision check along each move.

Collisions (report §3.2): every link is a capsule of radius ``link_radius`` around the segment
between consecutive chain points; a move is checked at ``collision_substeps`` poses evenly along
it in joint space (2: halfway and at the end; a 5-degree step moves the tool up to ~9 cm, so an
end-only check could let a link pass through the edge of a sphere), the spheres moving with it.

The filter (``safety_margin`` > 0, beyond the report): a discrete control barrier function (Ames
et al. 2019). With c the smallest link-sphere clearance now, c' the clearance with the spheres
where they will be after the step, and g = dc'/dq, the step changes as little as possible (least
squares) so that to first order

    c' + g . delta >= c - SAFETY_RATE (c - safety_margin)

(far from a sphere nothing changes; near it the step slides along the surface). A step the
collision check still flags is not taken: the arm holds its pose (as the path planner's look-ahead
does), or among moving spheres, where holding still can be hit, steps straight up the gradient.
With ``filter_retries`` = n > 0 (fixed obstacles) a flagged step is first halved up to n times and
the longest part the check passes is taken: the barrier is linear and a full step near a corner
or an edge can overshoot it, and a held step is asked for again from the same pose, so a
controller that is a function of the state would hold there for good. With ``filter_slide`` > 0
a step the barrier cuts keeps its pace along the surface (:func:`slid`). With ``filter_links`` > 0 the
step is then also moved toward the condition for every link at once (:func:`link_barrier`), not only the
nearest.

In a task with a scene (:mod:`neuroarm.tasks.scene`: primitives, a floor, self-collision) c is the
smallest clearance to anything, so the barrier covers every kind, and the check records which kind
a move hit; a spheres-only task traces exactly the code it did before.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.arms.jacobian import jacobian_columns, scaled_to_limit
from neuroarm.tasks.changing import spheres_after
from neuroarm.tasks.obstacles import clearance_chain, collides_chain
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.params import TaskParams

SAFETY_RATE = 0.5  # one step may close at most this share of the gap above the margin
ROW_GRADIENT_FLOOR = 1e-8  # (m/rad)^2: a link row whose |g|^2 is below this takes no part (link_barrier)


def barrier(task, params: TaskParams, seen) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(c, c', g)`` of the reading ``seen``: the clearance now (:func:`clearance_chain`), the
    clearance with the spheres where they will be after the step (c' = c for fixed ones), each
    (...), and g = dc'/dq (n_active, ...) by one JVP per active joint, zero for locked joints."""
    if scene_core.active(task):  # every kind: spheres, primitives, floor, the arm's other links
        c = scene_core.clearance(task, params, seen.q, seen.obstacles, seen.scene)
        after = spheres_after(task, seen.obstacles, seen.obstacle_vel)
        clear = lambda x: scene_core.clearance(task, params, x, after, seen.scene)  # noqa: E731
    else:
        c = clearance_chain(task.arm, seen.q, seen.obstacles, params.link_radius)
        after = spheres_after(task, seen.obstacles, seen.obstacle_vel)
        clear = lambda x: clearance_chain(task.arm, x, after, params.link_radius)  # noqa: E731
    c_after = clear(seen.q) if task.moving_obstacles else c
    # a locked joint's share of the step is dropped later: the projection may not use it
    g = jnp.stack(jacobian_columns(clear, seen.q, task.arm.active_indices)) * seen.free[jnp.asarray(task.arm.active_indices)]
    return c, c_after, g


def safe_delta(task, params: TaskParams, seen, delta: jax.Array, bar=None) -> jax.Array:
    """Active-joint deltas (n_active, ...) changed as little as possible so that the linearised
    clearance keeps the barrier condition (module docstring), then scaled to at most ``max_delta``.
    ``bar``: :func:`barrier` of ``seen`` if already computed. Locked joints take no part."""
    c, c_after, g = barrier(task, params, seen) if bar is None else bar
    short = c - SAFETY_RATE * (c - params.safety_margin) - c_after - (g * delta).sum(axis=0)  # > 0: closes too fast
    out = delta + g * (jnp.maximum(short, 0.0) / jnp.maximum((g * g).sum(axis=0), 1e-12))
    if task.filter_slide:
        out = slid(delta, out, g, task.filter_slide)
    out = scaled_to_limit(out, params.max_delta)
    if task.filter_links:
        out = scaled_to_limit(link_barrier(task, params, seen, out), params.max_delta)
    return out


def link_barrier(task, params: TaskParams, seen, delta: jax.Array) -> jax.Array:
    """``delta`` (n_active, ...) changed as little as possible (least squares) so that the barrier
    condition holds, to first order and as far as ``filter_links`` sweeps get (:func:`hildreth`; the
    filter then scales the step to ``max_delta``), for every link at once (fixed obstacles): one
    constraint per row of :func:`neuroarm.tasks.scene.link_rows` (each link's least clearance, the floor,
    self-collision), g_m . delta >= -SAFETY_RATE (c_m - safety_margin); a row whose gradient is below
    :data:`ROW_GRADIENT_FLOOR` takes no part. The least clearance's barrier constrains only the nearest link:
    a 5-degree step could drive another link, a few cm off, into a box, and the collision check then
    halved the step. Locked joints take no part."""
    idx = task.arm.active_indices
    rows = lambda x: scene_core.link_rows(task, params, x, seen.obstacles, seen.scene)  # noqa: E731
    c = rows(seen.q)  # (M, ...)
    g = jnp.stack(jacobian_columns(rows, seen.q, idx)) * seen.free[jnp.asarray(idx)][:, None]  # (n_active, M, ...)
    return hildreth(delta, g, -SAFETY_RATE * (c - params.safety_margin), task.filter_links, ROW_GRADIENT_FLOOR)


def hildreth(x: jax.Array, g: jax.Array, b: jax.Array, sweeps: int, floor: float = 1e-12) -> jax.Array:
    """The point nearest ``x`` (n, ...) in {y: g_m . y >= b_m for every m} (g (n, M, ...), b (M, ...)),
    approached by ``sweeps`` cyclic sweeps of Hildreth's method (each constraint in turn moves y along
    g_m by its dual variable's change, the dual kept >= 0): exact for one constraint, converging to
    the quadratic programme's solution for several (Hildreth 1957). A constraint with |g_m|^2 < ``floor``
    takes no part (a near-zero gradient would turn rounding noise into a full step)."""
    gg = (g * g).sum(axis=0)  # (M, ...)
    on = gg >= floor
    gg = jnp.maximum(gg, floor)
    dual = [jnp.zeros_like(b[0]) for _ in range(b.shape[0])]
    for _ in range(sweeps):
        for m in range(b.shape[0]):
            new = jnp.where(on[m], jnp.maximum(dual[m] + (b[m] - (g[:, m] * x).sum(axis=0)) / gg[m], 0.0), 0.0)
            x = x + g[:, m] * (new - dual[m])
            dual[m] = new
    return x


def slid(delta: jax.Array, out: jax.Array, g: jax.Array, cap: float) -> jax.Array:
    """The barrier's step ``out`` (``delta`` corrected, :func:`safe_delta`) with ``filter_slide`` =
    ``cap``: where the barrier cut ``delta``, the corrected step's part along the surface (orthogonal
    to ``g``) is scaled up by k = min(``cap``, max|delta| / max|out|, each joint's room), at least 1:
    back toward the asked step's largest joint, and no further than keeps every joint within that
    largest joint (the room), so the step's final scaling to ``max_delta`` has nothing left to shorten.
    Its part along ``g``, which the barrier set, is kept, so the linearised condition holds as without
    the slide. A link pressed on an obstacle then slides along it at about the asked pace instead of
    crawling with what the projection left (docs/protocols.md, scene-reach). A step the barrier did
    not cut (out = delta, so the ratio is 1) is returned as it is."""
    gg = jnp.maximum((g * g).sum(axis=0), 1e-12)
    along = g * ((g * out).sum(axis=0) / gg)
    orth = out - along
    pace = jnp.max(jnp.abs(delta), axis=0)
    # each joint's room: the k at which |along_j + k orth_j| reaches the pace
    room = jnp.where(jnp.abs(orth) > 1e-12, (pace - jnp.sign(orth) * along) / jnp.maximum(jnp.abs(orth), 1e-12), cap)
    k = jnp.clip(jnp.minimum(pace / jnp.maximum(jnp.max(jnp.abs(out), axis=0), 1e-12), jnp.min(room, axis=0)), 1.0, cap)
    return jnp.where(k > 1.0, along + k * orth, out)  # k = 1 where nothing was cut (out = delta)


def escape(task, params: TaskParams, q: jax.Array, g: jax.Array, free: jax.Array, lower: jax.Array,
           upper: jax.Array) -> jax.Array:
    """The pose (J, ...) one step from ``q`` straight up the clearance gradient ``g``
    (:func:`barrier`), each joint within ``max_delta``: where the filter goes when the collision
    check flags a step among moving spheres (holding still may be hit)."""
    step = g * (params.max_delta / jnp.maximum(jnp.max(jnp.abs(g), axis=0), 1e-12))
    return jnp.where(free, jnp.clip(q + task.expand(step), lower, upper), q)


def collides_move(task, params: TaskParams, q_from: jax.Array, q_to: jax.Array, obs_from: jax.Array,
                  obs_to: jax.Array) -> jax.Array:
    """Whether the move from ``q_from`` to ``q_to`` (J, ...) touches a sphere, checked at
    ``collision_substeps`` poses along it, the spheres moving from ``obs_from`` to ``obs_to``."""
    if not task.n_obstacles:
        return jnp.zeros(q_to.shape[1:], bool)
    hit = jnp.zeros(q_to.shape[1:], bool)
    for k in range(1, task.collision_substeps + 1):
        s = k / task.collision_substeps
        obstacles = obs_to if obs_to is obs_from or s == 1 else obs_from + (obs_to - obs_from) * s
        hit = hit | collides_chain(task.arm, q_from + (q_to - q_from) * s, obstacles, params.link_radius)
    return hit


def _checker(task, params: TaskParams, state, after):
    """``(q_from, q_to) -> (hit, kind)`` of a move from ``state``: :func:`collides_move` (kind None)
    in a spheres-only task, :func:`neuroarm.tasks.scene.move_hit` in a task with a scene."""
    if scene_core.active(task):
        return lambda a, b: scene_core.move_hit(task, params, a, b, state.obstacles, after, state.scene)
    return lambda a, b: (collides_move(task, params, a, b, state.obstacles, after), None)


def _pick(c, a, b):
    return None if a is None else jnp.where(c, a, b)


def filtered(task, params: TaskParams, state, q_new: jax.Array, move: jax.Array, bar, lower: jax.Array,
             upper: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array | None]:
    """The collision outcome of stepping from ``state`` to ``q_new`` where ``move`` (...): returns
    ``(q_new, move, hit, held, kind)``. Without the filter a flagged step is a hit (the trial stops where
    the arm hit); with it the step is shortened (``filter_retries``), else held (or, among moving
    spheres, replaced by the escape step)
    and counted in ``held``. Among moving spheres a sphere may also run into an arm that holds still.
    ``kind`` (...) int32: what the hit touched (:data:`neuroarm.tasks.scene.KIND_CODES`), None in a
    spheres-only task."""
    after = spheres_after(task, state.obstacles, state.obstacle_vel)
    check = _checker(task, params, state, after)
    flagged, kind = check(state.q, q_new)
    flagged = move & flagged
    if task.safety_margin and task.filter_retries and not task.moving_obstacles:
        # a flagged step is shortened (halved, up to filter_retries times) to the longest part the check passes
        ok, chosen = ~flagged, q_new
        for k in range(1, task.filter_retries + 1):
            q_k = state.q + (q_new - state.q) * (0.5 ** k)
            take = ~ok & ~check(state.q, q_k)[0]
            chosen, ok = jnp.where(take, q_k, chosen), ok | take
        q_new, flagged = chosen, move & ~ok
    if task.safety_margin:  # the filter holds the pose instead of taking a step the check flags
        held = state.held + flagged
        if task.moving_obstacles:  # ... or, as a sphere may run into a still arm, steps straight away from it
            # the escape is checked on its own, not after the select: XLA on CPU ran the check of
            # where(flagged, q_esc, q_new) 12x slower (measured: 32 ms against 2.7 ms a step)
            q_esc = escape(task, params, state.q, bar[2], state.free, lower, upper)
            esc_hit, esc_kind = check(state.q, q_esc)
            q_new = jnp.where(flagged, q_esc, q_new)
            kind = _pick(flagged, esc_kind, kind)
            flagged = flagged & esc_hit
        move, hit = move & ~flagged, jnp.zeros_like(flagged)
    else:
        held = state.held
        hit = flagged
    if task.moving_obstacles and kind is None:  # a moving sphere can run into an arm that holds still
        hit = hit | (~state.done & ~move & collides_move(task, params, state.q, state.q, state.obstacles, after))
    elif task.moving_obstacles:
        still_hit, still_kind = check(state.q, state.q)
        still_hit = ~state.done & ~move & still_hit
        kind = _pick(hit, kind, still_kind)
        hit = hit | still_hit
    return q_new, move, hit, held, kind
