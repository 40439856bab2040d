"""A NumPy twin of the reach task's step (:meth:`neuroarm.tasks.reach.ReachTask.step`) for exported
controllers: observation blocks, the action adapter, the clip to +-max_delta, the safety filter
(:mod:`neuroarm.tasks.safety`: barrier step, hold, escape), the joint limits, the collision check
along each move, moving targets and spheres, locked joints.

The same float32 operations in the same order as the simulator; the tool Jacobian and the barrier's
gradient, JVPs in the simulator, are forward-mode Duals with JAX's tangent rules here
(:mod:`neuroarm.arms.numpy_dual`). ``task``: anything with the
:class:`~neuroarm.tasks.ReachTask` fields. Layout: batch first, features last: ``q`` (..., J),
points (..., 3), spheres (..., K, 4) x, y, z, radius m, sphere velocities (..., K, 3) m per step,
a moving target's path (..., M, 3). No sensor or actuation noise: on a robot that is the world's.
A scene (:mod:`neuroarm.tasks.scene`: primitives of ``scene_slots``, the floor ``floor_z``,
self-collision; :mod:`neuroarm.tasks.scene_numpy`): every clearance, the barrier and the check
cover it, a colliding move is not taken and ``hit_kind`` records what it hit; ``reset`` takes the
episode's primitives (``scene``: a list of scenario-file rows, or :func:`~neuroarm.tasks.scene_numpy.scene_arrays`).
NumPy only (copied into exports, beside the modules it imports).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from neuroarm.arms.numpy_fk import chain_points, tool_position
from neuroarm.arms.numpy_jacobian import chain_point_duals, tangents
from neuroarm.tasks.scene_numpy import active as has_scene
from neuroarm.tasks.scene_numpy import barrier as scene_barrier
from neuroarm.tasks.scene_numpy import has_surfaces, hit_kind, link_barrier_rows, move_hit, nearest_surface, scene_arrays
from neuroarm.tasks.scene_numpy import sensor_readings as scene_sensor_readings
from neuroarm.tasks.actions_numpy import deltas, f32, norm, scaled_to_limit
from neuroarm.tasks.spheres_numpy import clearance, collides, sensor_readings

SAFETY_RATE = 0.5  # neuroarm.tasks.safety.SAFETY_RATE: one step closes at most this share of the gap
ROW_GRADIENT_FLOOR = 1e-8  # neuroarm.tasks.safety.ROW_GRADIENT_FLOOR


@dataclasses.dataclass
class State:
    """Episodes in progress (batch shape ``B``): the fields of :class:`~neuroarm.tasks.reach.ReachState`."""

    q: np.ndarray  # (B, J) rad
    tool: np.ndarray  # (B, 3) m
    target: np.ndarray  # (B, 3) m
    spheres: np.ndarray  # (B, K, 4) m
    velocity: np.ndarray  # (B, K, 3) m per step (zeros: fixed spheres)
    path: np.ndarray  # (B, M, 3) the target at steps 0..M-1; M = 0: fixed target
    free: np.ndarray  # (B, J) bool, joints that move
    t: np.ndarray  # (B,) steps taken
    done: np.ndarray
    stopped: np.ndarray
    collided: np.ndarray
    held: np.ndarray  # steps the safety filter held
    path_length: np.ndarray  # m of tool travel
    clock: np.ndarray  # steps the world has taken
    track_sum: np.ndarray  # sum of distances over the second half
    track_n: np.ndarray
    scene: dict = dataclasses.field(default_factory=dict)  # the padded primitives (scene_numpy.scene_arrays)
    hit_kind: np.ndarray | None = None  # (B,) int32 what a collision hit (scene_numpy.KIND_CODES); None without a scene


def reset(task, q0, target, spheres=None, velocity=None, path=None, free=None, scene=None) -> State:
    """Episodes from pose ``q0`` (..., J) rad to ``target`` (..., 3) m (a ``path`` (..., M, 3):
    the target at each step) among ``spheres`` (..., K, 4) and the primitives ``scene`` (module
    docstring); a start inside anything is a collision."""
    arm = task.arm
    target = f32(target) if path is None else f32(path)[..., 0, :]
    batch = target.shape[:-1]
    q = np.broadcast_to(f32(q0), batch + (arm.n_joints,)).copy()
    k = 0 if spheres is None else np.shape(spheres)[-2]
    spheres = np.broadcast_to(f32(np.zeros((0, 4)) if spheres is None else spheres), batch + (k, 4)).copy()
    velocity = np.broadcast_to(f32(np.zeros((k, 3)) if velocity is None else velocity), batch + (k, 3)).copy()
    path = np.zeros(batch + (0, 3), np.float32) if path is None else np.broadcast_to(f32(path), batch + np.shape(path)[-2:])
    unlocked = np.array([j not in task.locked for j in range(arm.n_joints)])
    free = np.broadcast_to(unlocked if free is None else unlocked & np.asarray(free, bool), q.shape).copy()
    kind = None
    if has_scene(task):
        scene = scene_arrays(task, [] if scene is None else scene) if not isinstance(scene, dict) else scene
        kind = np.broadcast_to(hit_kind(task, q, spheres, scene), batch).copy()
        hit = kind > 0
    else:
        if scene is not None and len(scene):  # ignoring it would run the controller blind to the primitives
            raise ValueError("scene=: this controller's task has no scene slots (it was trained without "
                             "primitives); only spheres= reach its collision check and sensors")
        scene = {}
        hit = collides(chain_points(arm, q), spheres, task.link_radius) if k else np.zeros(batch, bool)
    zero, izero = np.zeros(batch, np.float32), np.zeros(batch, np.int32)
    return State(q, tool_position(arm, q), target, spheres, velocity, path, free, t=izero, done=hit.copy(),
                 stopped=np.zeros(batch, bool), collided=hit, held=izero, path_length=zero, clock=izero,
                 track_sum=zero, track_n=izero, scene=scene, hit_kind=kind)


def _path_at(path: np.ndarray, t: np.ndarray, default: np.ndarray) -> np.ndarray:
    if path.shape[-2] == 0:
        return default
    idx = np.clip(t, 0, path.shape[-2] - 1)
    return np.take_along_axis(path, idx[..., None, None], axis=-2)[..., 0, :]


def _after(task, state: State) -> np.ndarray:
    """The spheres after this step (moved by their velocity among moving spheres)."""
    if not task.moving_obstacles:
        return state.spheres
    return np.concatenate([state.spheres[..., :3] + state.velocity, state.spheres[..., 3:]], axis=-1)


SOURCES = {  # how an export's observe() reads each block source (io.json "observation"; tasks.inputs.BLOCKS)
    "joints": lambda task, s: s.q[..., list(task.arm.active_indices)],
    "tool": lambda task, s: s.tool,
    "target": lambda task, s: s.target,
    "target_xy": lambda task, s: s.target[..., :2],
    "target_polar": lambda task, s: np.stack([norm(s.target[..., :2]), np.arctan2(s.target[..., 1], s.target[..., 0])], -1),
    "relative": lambda task, s: s.target - s.tool,
    "target_motion": lambda task, s: s.target - _path_at(s.path, s.t - 1, s.target),
    "health": lambda task, s: s.free[..., list(task.arm.active_indices)].astype(np.float32),
    "obstacle_relative": lambda task, s: _obstacle_relative(task, s),
    "obstacle_sensors": lambda task, s: scene_sensor_readings(task, chain_points(task.arm, s.q), s.spheres, s.scene)
    if has_surfaces(task) else sensor_readings(chain_points(task.arm, s.q), s.spheres, task.sensor_range,
                                                           task.sensor_points),
    "obstacle_velocity": lambda task, s: s.velocity.reshape(s.tool.shape[:-1] + (-1,)),
}


def _obstacle_relative(task, s: State) -> np.ndarray:
    """The spheres' centre - tool and radius, then with a scene its nearest surface point (inputs.py)."""
    rows = np.concatenate([s.spheres[..., :3] - s.tool[..., None, :], s.spheres[..., 3:]], -1)
    rows = rows.reshape(s.tool.shape[:-1] + (-1,))
    if has_surfaces(task):
        rows = np.concatenate([rows, nearest_surface(task, s.tool, s.scene)], -1)
    return rows


def observe(task, state: State, blocks: list[dict]) -> np.ndarray:
    """The observation (..., obs_size): each block (``{"source", "divide_by"}``, io.json) in order."""
    parts = []
    for b in blocks:
        value = SOURCES[b["source"]](task, state)
        parts.append(value if b["divide_by"] == 1.0 else value / np.float32(b["divide_by"]))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def expand(task, active: np.ndarray) -> np.ndarray:
    """Active-joint values (..., n_active) placed into a full joint array (..., J), zeros elsewhere."""
    full = np.zeros(active.shape[:-1] + (task.arm.n_joints,), active.dtype)
    full[..., list(task.arm.active_indices)] = active
    return full


def barrier(task, state: State):
    """``(c, c', g)``: the clearance now, after the step, and g = dc'/dq (..., n_active) (safety.barrier)."""
    after, idx = _after(task, state), list(task.arm.active_indices)
    if has_scene(task):  # every kind: spheres, primitives, floor, the arm's other links
        c, c_after, g = scene_barrier(task, state.q, state.spheres, after, state.scene, task.moving_obstacles)
        return c, c_after, g * state.free[..., idx]
    points = chain_points(task.arm, state.q)
    c = clearance(points, state.spheres, task.link_radius)
    c_after = clearance(points, after, task.link_radius) if task.moving_obstacles else c
    # the simulator's jacobian_columns: a forward-mode pass seeded with each active joint
    g = tangents(clearance(chain_point_duals(task.arm, state.q, idx), after, task.link_radius), c, len(idx))
    return c, c_after, g * state.free[..., idx]


def command(task, state: State, action: np.ndarray, bar=None) -> np.ndarray:
    """The active-joint deltas (..., n_active) of a delta or cartesian action: the adapter, the clip,
    the safety filter (``ReachTask.command``)."""
    md = np.float32(task.max_delta)
    delta = np.clip(deltas(task, state.q, state.tool, state.target, state.free, action, state.spheres, state.scene), -md, md)
    if task.safety_margin:
        c, c_after, g = barrier(task, state) if bar is None else bar
        short = c - SAFETY_RATE * (c - np.float32(task.safety_margin)) - c_after - (g * delta).sum(axis=-1)
        step = np.maximum(short, 0.0) / np.maximum((g * g).sum(axis=-1), np.float32(1e-12))
        out = delta + g * step[..., None]
        cap = getattr(task, "filter_slide", 0.0)  # a kit exported before filter_slide has none
        if cap:
            out = slid(delta, out, g, cap)
        delta = scaled_to_limit(out, task.max_delta)
        sweeps = getattr(task, "filter_links", 0)  # a kit exported before filter_links has none
        if sweeps:
            delta = scaled_to_limit(link_barrier(task, state, delta, sweeps), task.max_delta)
    return delta


def link_barrier(task, state: State, delta: np.ndarray, sweeps: int) -> np.ndarray:
    """``delta`` (..., n_active) moved least so that every link's barrier condition holds to first order
    (safety.link_barrier): Hildreth's method, ``sweeps`` sweeps (safety.hildreth)."""
    c, g = link_barrier_rows(task, state.q, state.spheres, state.scene)
    g = g * state.free[..., None, list(task.arm.active_indices)]
    return hildreth(delta, g, -SAFETY_RATE * (c - np.float32(task.safety_margin)), sweeps, ROW_GRADIENT_FLOOR)


def hildreth(x: np.ndarray, g: np.ndarray, b: np.ndarray, sweeps: int, floor: float) -> np.ndarray:
    """safety.hildreth on joint-last arrays: x (..., n), g (..., M, n), b (..., M)."""
    floor = np.float32(floor)
    gg = (g * g).sum(axis=-1)
    on = gg >= floor
    gg = np.maximum(gg, floor)
    dual = [np.zeros(b.shape[:-1], np.float32) for _ in range(b.shape[-1])]
    for _ in range(sweeps):
        for m in range(b.shape[-1]):
            new = np.where(on[..., m], np.maximum(dual[m] + (b[..., m] - (g[..., m, :] * x).sum(axis=-1)) / gg[..., m],
                                                  np.float32(0.0)), np.float32(0.0))
            x = x + g[..., m, :] * (new - dual[m])[..., None]
            dual[m] = new
    return x


def slid(delta: np.ndarray, out: np.ndarray, g: np.ndarray, cap: float) -> np.ndarray:
    """The barrier's step ``out`` with ``filter_slide`` = ``cap`` (safety.slid): where the barrier cut
    ``delta`` (..., n_active), its part orthogonal to ``g`` is scaled by k = min(cap, max|delta| /
    max|out|, each joint's room to max|delta|), at least 1; an uncut step is returned as it is."""
    tiny, cap = np.float32(1e-12), np.float32(cap)
    gg = np.maximum((g * g).sum(axis=-1), tiny)
    along = g * ((g * out).sum(axis=-1) / gg)[..., None]
    orth = out - along
    pace = np.max(np.abs(delta), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(np.abs(orth) > tiny, (pace[..., None] - np.sign(orth) * along) / np.maximum(np.abs(orth), tiny), cap)
    k = np.clip(np.minimum(pace / np.maximum(np.max(np.abs(out), axis=-1), tiny), np.min(room, axis=-1)),
                np.float32(1.0), cap)
    return np.where((k > 1.0)[..., None], along + k[..., None] * orth, out)


def hit_at(task, q: np.ndarray, spheres: np.ndarray) -> np.ndarray:
    """Whether pose ``q`` touches a sphere (a task without a scene)."""
    return collides(chain_points(task.arm, q), spheres, task.link_radius)


def collides_move(task, q_from, q_to, obs_from, obs_to) -> np.ndarray:
    """Whether the move touches a sphere at ``collision_substeps`` poses along it (safety.collides_move)."""
    hit = np.zeros(q_to.shape[:-1], bool)
    if not task.n_obstacles:
        return hit
    for k in range(1, task.collision_substeps + 1):
        s = k / task.collision_substeps
        spheres = obs_to if obs_to is obs_from or s == 1 else obs_from + (obs_to - obs_from) * np.float32(s)
        hit = hit | hit_at(task, q_from + (q_to - q_from) * np.float32(s), spheres)
    return hit


def _checker(task, state: State, after):
    """``(q_from, q_to) -> (hit, kind)`` of a move from ``state`` (safety._checker): kind None without a scene."""
    if has_scene(task):
        return lambda a, b: move_hit(task, a, b, state.spheres, after, state.scene)
    return lambda a, b: (collides_move(task, a, b, state.spheres, after), None)


def _pick(c, a, b):
    return None if a is None else np.where(c, a, b)


def _filtered(task, state: State, q_new, move, bar, lower, upper):
    """``(q_new, move, hit, held, kind)`` of the move (safety.filtered): hit, or held / escaped by the filter."""
    after = _after(task, state)
    check = _checker(task, state, after)
    flagged, kind = check(state.q, q_new)
    flagged = move & flagged
    if task.safety_margin and task.filter_retries and not task.moving_obstacles:
        ok, chosen = ~flagged, q_new  # the longest halving of a flagged step the check passes (safety.filtered)
        for k in range(1, task.filter_retries + 1):
            q_k = state.q + (q_new - state.q) * np.float32(0.5 ** k)
            take = ~ok & ~check(state.q, q_k)[0]
            chosen, ok = np.where(take[..., None], q_k, chosen), ok | take
        q_new, flagged = chosen, move & ~ok
    if task.safety_margin:
        held = state.held + flagged
        if task.moving_obstacles:  # a step straight up the clearance gradient instead of holding
            g = bar[2]
            step = g * (np.float32(task.max_delta) / np.maximum(np.max(np.abs(g), axis=-1), np.float32(1e-12)))[..., None]
            q_esc = np.where(state.free, np.clip(state.q + expand(task, step), lower, upper), state.q)
            esc_hit, esc_kind = check(state.q, q_esc)
            q_new = np.where(flagged[..., None], q_esc, q_new)
            kind = _pick(flagged, esc_kind, kind)
            flagged = flagged & esc_hit
        move, hit = move & ~flagged, np.zeros_like(flagged)
    else:
        held, hit = state.held, flagged
    if task.moving_obstacles and kind is None:  # a moving sphere can run into an arm that holds still
        hit = hit | (~state.done & ~move & collides_move(task, state.q, state.q, state.spheres, after))
    elif task.moving_obstacles:
        still_hit, still_kind = check(state.q, state.q)
        still_hit = ~state.done & ~move & still_hit
        kind = _pick(hit, kind, still_kind)
        hit = hit | still_hit
    return q_new, move, hit, held, kind


def step(task, state: State, action: np.ndarray) -> State:
    """The state after ``action`` (..., action_size) in the task's units (``ReachTask.step``)."""
    arm = task.arm
    lower, upper = f32(arm.lower), f32(arm.upper)
    action = f32(action)
    bar = None
    if task.mode == "absolute":
        stop = np.zeros(state.done.shape, bool)
        q_new = np.where(np.asarray(arm.active, bool), expand(task, action), state.q)
    else:
        stop = (action[..., -1] > np.float32(task.stop_threshold)) & (not task.run_full)
        bar = barrier(task, state) if task.safety_margin else None
        q_new = state.q + expand(task, command(task, state, action, bar))
    q_new = np.where(state.free, np.clip(q_new, lower, upper), state.q)
    q_new, move, hit, held, kind = _filtered(task, state, q_new, ~state.done & ~stop, bar, lower, upper)
    if kind is not None:  # a task with a scene: the colliding move is not taken
        move = move & ~hit
        kind = np.where(~state.collided & hit, kind, state.hit_kind)
    q = np.where(move[..., None], q_new, state.q)
    tool = tool_position(arm, q)
    t = state.t + np.where(state.done, 0, 1).astype(np.int32)
    target = _path_at(state.path, t, state.target)
    clock = state.clock + 1
    scored = clock > task.n_steps // 2
    d = norm(tool - target)
    return dataclasses.replace(
        state, q=q, tool=tool, target=target, t=t, done=state.done | stop | hit | (t >= task.n_steps),
        stopped=state.stopped | (~state.done & stop), collided=state.collided | hit, held=held,
        path_length=state.path_length + norm(tool - state.tool),
        spheres=np.where(state.done[..., None, None], state.spheres, _after(task, state)), clock=clock,
        track_sum=state.track_sum + np.where(scored, d, np.float32(0.0)), track_n=state.track_n + scored,
        hit_kind=kind)
