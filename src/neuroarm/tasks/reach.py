"""Multi-step reaching (thesis §3.2.3, report §3.1), one episode = one target: the task core.

A pure ``reset(key, target) -> State`` / ``step(state, action) -> State`` pair with ``observe``;
the batched rollout, the Gymnasium environments, the baselines and the plots all call these.
Each concern around the core is a module of its own, usable alone:

- :mod:`neuroarm.tasks.actions`: what an action means (joint deltas, single-step angles,
  Cartesian damped least squares and its residual bases);
- :mod:`neuroarm.tasks.safety`: the collision check along each move and the safety filter;
- :mod:`neuroarm.tasks.changing`: moving targets and spheres; :mod:`neuroarm.tasks.noise`:
  sensor and actuation noise; :mod:`neuroarm.tasks.inputs`: the observation blocks;
- :mod:`neuroarm.tasks.params`: the numbers that may change without recompiling.

Layout: every state leaf puts its feature axis (joint, xyz) first and any batch axes after it,
so one episode is ``q`` (J,) and a population x targets batch is ``q`` (J, P, E). The functions
broadcast over the trailing batch axes; keeping the episode axis contiguous makes the batched
CPU rollout about 4x faster than ``vmap`` over a joint-last layout. A finished episode's state
is frozen. ``locked`` joints (thesis §5.4, disabled joints) keep their start angle whatever the
controller outputs for them; ``free`` (per episode) locks a joint for one episode (a failure).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neuroarm.arms import Arm
from neuroarm.arms.jacobian import column, norm
from neuroarm.arms.kinematics import tool_position_jf
from neuroarm.tasks import inputs as input_blocks
from neuroarm.tasks import noise, safety
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.actions import ACTIONS, RESIDUAL_BASES
from neuroarm.tasks.changing import path_at, spheres_after
from neuroarm.tasks.obstacles import collides_chain
from neuroarm.tasks.params import SWITCH_ON, SWITCHES, TUNABLE, TaskParams
from neuroarm.tasks.sizes import SENSOR_POINTS

MODES = tuple(ACTIONS)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ReachState:
    """Episode state; shapes shown for one episode, batch axes follow the feature axis."""

    q: jax.Array  # (J, ...) joint angles, radians
    tool: jax.Array  # (3, ...) tool point, metres
    target: jax.Array  # (3, ...) metres
    t: jax.Array  # (...) steps taken
    done: jax.Array  # (...) bool
    stopped: jax.Array  # (...) bool, ended by the stop signal
    path_length: jax.Array  # (...) tool path travelled, metres
    d_start: jax.Array  # (...) tool-target distance at reset, metres
    obstacles: jax.Array  # (K, 4, ...) spheres x, y, z, radius (m); K = task.n_obstacles, may be 0
    collided: jax.Array  # (...) bool, ended by a collision (or started in one)
    held: jax.Array  # (...) int32, steps the collision check flagged, which the safety filter held (or, among
    # moving spheres, replaced by a step away from them)
    target_path: jax.Array  # (3, M, ...) the target at steps 0..M-1 (a moving target), M = 0: a fixed target
    obstacle_vel: jax.Array  # (K, 3, ...) each sphere's displacement per step, metres (0: fixed)
    free: jax.Array  # (J, ...) bool, joints that move in this episode (False: locked, a failed joint)
    track_sum: jax.Array  # (...) sum of the tool-target distances after the steps of the episode's second half
    # (an episode that ended earlier adds its final distance: the world's clock runs on)
    track_n: jax.Array  # (...) int32, how many steps that sum has
    clock: jax.Array  # (...) int32, steps the world has taken, also after the episode ended
    scene: dict  # kind -> {parameter: (K, feature..., ...)} and mask (K, ...): the episode's primitives
    # (:mod:`neuroarm.tasks.scene`); {} in a task without them
    hit_kind: jax.Array | None  # (...) int32, what ended the episode (scene.KIND_CODES; 0 none); None in a
    # spheres-only task (every collision there is an obstacle)


@dataclasses.dataclass(frozen=True)
class ReachTask:
    """Settings of the reach task (hashable: a static argument of jitted code).

    Structure: ``arm`` (only ``arm.active`` joints move), ``n_steps`` (thesis 20, report 30),
    ``inputs`` (observation blocks in order, :data:`neuroarm.tasks.inputs.BLOCKS`), ``start``
    (start pose, rad, length J; ``None``: the arm's fixed values), ``mode`` (an action adapter,
    :data:`neuroarm.tasks.actions.ACTIONS`), ``locked`` (0-based joints that cannot move; the
    controller still outputs a value for each active joint), ``n_obstacles`` (spheres per episode,
    given to ``reset``: a link capsule touching one ends the episode, report §3.2),
    ``sensor_points`` (chain points of the ``obstacle_sensors``), ``collision_substeps`` (poses
    checked per move, :mod:`~neuroarm.tasks.safety`), ``residual`` / ``residual_base`` /
    ``residual_fade`` (``cartesian`` mode: the action corrects a base step, which fades within
    ``max_cartesian`` of the target unless tracking), ``run_full`` (the stop value is ignored:
    the world goes on), ``moving_obstacles`` (spheres move by ``obstacle_vel``); a scene
    (:mod:`~neuroarm.tasks.scene`): ``scene_slots`` (primitive kinds and padded slots per episode,
    given to ``reset``), ``floor_z`` (m, the floor; None: none), ``floor_link_radius`` (m, the links'
    radius against the floor; None: their capsule radii), ``self_collision``; ``filter_retries`` (the
    safety filter among fixed obstacles halves a step its collision check flags up to this many
    times and takes the longest part that passes, :func:`~neuroarm.tasks.safety.filtered`; 0: it
    holds the pose), ``filter_slide`` (0: off; else >= 1, the most a step the barrier cuts has its part
    along the surface scaled back up, :func:`~neuroarm.tasks.safety.slid`), ``filter_links`` (0: off; else
    the sweeps with which the filter then keeps the barrier condition for every link at once among fixed
    obstacles in a scene, :func:`~neuroarm.tasks.safety.link_barrier`), ``approach`` (None, or the
    unit direction, base frame, the straight-clear base turns the tool's approach axis toward in its
    null space, :func:`~neuroarm.tasks.actions.approach_motion`; a scene's ``target.approach``). In a task with a scene
    a move that collides with anything is not taken: the episode ends at the pose before it.

    Numbers (:class:`~neuroarm.tasks.params.TaskParams`, ``task.params``): ``max_delta`` (rad, 5
    degrees in both studies), ``stop_threshold``, ``max_cartesian`` (m), ``safety_margin`` (m;
    > 0 puts the safety filter between controller and arm), ``sensor_noise`` (m) and
    ``actuation_noise`` (rad), ``link_radius`` and ``sensor_range`` (m).
    """

    arm: Arm
    n_steps: int = 20
    max_delta: float = math.radians(5.0)
    inputs: tuple[str, ...] = ("joints", "target_xy", "relative")
    start: tuple[float, ...] | None = None
    stop_threshold: float = 0.5
    mode: str = "delta"
    locked: tuple[int, ...] = ()
    n_obstacles: int = 0
    link_radius: float = 0.03
    sensor_range: float = 0.10
    sensor_points: tuple[int, ...] = SENSOR_POINTS
    collision_substeps: int = 2
    max_cartesian: float = 0.05
    residual: bool = False
    residual_base: str = "straight"
    safety_margin: float = 0.0
    residual_fade: bool = True
    run_full: bool = False
    moving_obstacles: bool = False
    sensor_noise: float = 0.0
    actuation_noise: float = 0.0
    scene_slots: tuple[tuple[str, int], ...] = ()
    floor_z: float | None = None
    floor_link_radius: float | None = None
    self_collision: bool = False
    filter_retries: int = 0
    filter_slide: float = 0.0
    approach: tuple[float, ...] | None = None
    filter_links: int = 0

    def __post_init__(self) -> None:
        if self.mode not in ACTIONS:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.residual_base not in RESIDUAL_BASES:
            raise ValueError(f"residual_base must be one of {tuple(RESIDUAL_BASES)}, got {self.residual_base!r}")
        base = RESIDUAL_BASES[self.residual_base]
        base.check(self.arm)
        if base.needs_filter and self.mode == "cartesian" and self.residual \
                and not 0 < self.safety_margin < base.reach:
            raise ValueError(f"residual_base {self.residual_base!r} weighs its clearance field from the safety margin: it needs "
                             f"0 < safety_margin < its reach {base.reach} m, got {self.safety_margin}")
        scene_core.check_slots(self.scene_slots)
        hittable = self.n_obstacles or scene_core.active(self)
        if self.safety_margin < 0 or (self.safety_margin and (not hittable or self.mode == "absolute")):
            raise ValueError(f"safety_margin must be >= 0 and needs obstacles and a delta or cartesian mode, "
                             f"got {self.safety_margin} (n_obstacles {self.n_obstacles}, mode {self.mode!r})")
        input_blocks.check_inputs(self.inputs, self.n_obstacles + int(scene_core.has_surfaces(self)))
        if self.floor_link_radius is not None and (self.floor_z is None or self.floor_link_radius < 0):
            raise ValueError(f"floor_link_radius needs a floor_z and must be >= 0, got {self.floor_link_radius}")
        bad = [j for j in self.locked if not 0 <= j < self.arm.n_joints]
        if bad:
            raise ValueError(f"locked joint index {bad[0]} outside 0..{self.arm.n_joints - 1}")
        if self.sensor_noise < 0 or self.actuation_noise < 0:
            raise ValueError(f"noise levels must be >= 0, got sensor {self.sensor_noise}, actuation {self.actuation_noise}")
        if self.actuation_noise and self.mode == "absolute":
            raise ValueError("actuation_noise needs a delta or cartesian mode (it perturbs joint deltas)")
        if self.filter_retries < 0 or (self.filter_retries and (not self.safety_margin or self.moving_obstacles)):
            raise ValueError(f"filter_retries must be >= 0 and needs the safety filter (safety_margin > 0) among "
                             f"fixed obstacles, got {self.filter_retries}")
        if self.filter_links < 0 or (self.filter_links and (not self.safety_margin or self.moving_obstacles
                                                            or not scene_core.active(self))):
            raise ValueError(f"filter_links must be >= 0 and needs the safety filter (safety_margin > 0) in a scene "
                             f"among fixed obstacles, got {self.filter_links}")
        if self.approach is not None and (len(self.approach) != 3 or not abs(math.hypot(*self.approach) - 1.0) <= 1e-6
                                          or self.residual_base != "straight-clear" or not self.residual):
            raise ValueError(f"approach must be a unit 3-vector and needs the residual straight-clear base (it turns "
                             f"the tool in that base's null space), got {self.approach} with residual_base "
                             f"{self.residual_base!r}, residual {self.residual}")
        if self.filter_slide and (not self.filter_slide >= 1 or not self.safety_margin):  # NaN fails too
            raise ValueError(f"filter_slide must be 0 or >= 1 and needs the safety filter (safety_margin > 0), "
                             f"got {self.filter_slide}")
        if self.moving_obstacles and not self.n_obstacles:
            raise ValueError("moving_obstacles needs n_obstacles > 0")
        if self.n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {self.n_steps}")
        if self.start is not None and len(self.start) != self.arm.n_joints:
            raise ValueError(f"start pose has {len(self.start)} angles, arm has {self.arm.n_joints} joints")

    @property
    def params(self) -> TaskParams:
        """This task's numbers as a pytree (Python floats)."""
        return TaskParams(**{k: getattr(self, k) for k in TUNABLE})

    def split(self) -> tuple[ReachTask, TaskParams]:
        """``(structure, params)``: the task with its numbers replaced by placeholders (the switches
        kept as 0 or :data:`~neuroarm.tasks.params.SWITCH_ON`) and the numbers themselves. Tasks that differ only in their numbers share
        one structure, so a jitted function taking ``params`` as an argument compiles once for them."""
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        canon = {k: ((SWITCH_ON[k] if getattr(self, k) else 0.0) if k in SWITCHES else defaults[k]) for k in TUNABLE}
        return dataclasses.replace(self, **canon), self.params

    @property
    def obs_size(self) -> int:
        return input_blocks.observation_size(self)

    @property
    def action_size(self) -> int:
        return ACTIONS[self.mode].size(self)

    def action_from_unit(self, y: jax.Array, params: TaskParams | None = None) -> jax.Array:
        """Map network outputs in (0, 1), (action_size, ...), to an action (:mod:`neuroarm.tasks.actions`)."""
        return ACTIONS[self.mode].from_unit(self, self.params if params is None else params, y)

    @property
    def start_pose(self) -> tuple[float, ...]:
        return self.arm.start_pose if self.start is None else self.start

    def reset(self, key: jax.Array | None, target: jax.Array, obstacles: jax.Array | None = None,
              q0: jax.Array | None = None, target_path: jax.Array | None = None,
              obstacle_vel: jax.Array | None = None, free: jax.Array | None = None,
              params: TaskParams | None = None, scene: dict | None = None) -> ReachState:
        """Start episodes at the start pose, or at ``q0`` (J, ...) radians, one pose per episode;
        ``target`` (3, ...) metres, ``obstacles`` (K, 4, ...) (required when ``n_obstacles`` > 0).
        Moving worlds: ``target_path`` (3, M, ...) the target at steps 0..M-1 (it stays at the last
        one after M-1 steps; ``target`` is then ignored), ``obstacle_vel`` (K, 3, ...) m per step;
        ``free`` (J, ...) bool, False for a joint locked in that episode (on top of ``locked``);
        ``scene``: the episode's primitives (:mod:`neuroarm.tasks.scene`; required with ``scene_slots``).
        ``key`` is unused (deterministic reset). A start inside an obstacle is a collision at once."""
        del key
        p = self.params if params is None else params
        target = jnp.asarray(target if target_path is None else jnp.asarray(target_path)[:, 0])
        batch = target.shape[1:]
        obstacles = self._reset_obstacles(obstacles, target)
        if q0 is None:
            q0 = column(self.start_pose, target)
        elif q0.shape[0] != self.arm.n_joints:
            raise ValueError(f"q0 must be ({self.arm.n_joints}, ...), got {tuple(q0.shape)}")
        q = jnp.broadcast_to(jnp.asarray(q0, target.dtype), (self.arm.n_joints,) + batch)
        tool = tool_position_jf(self.arm, q)
        zero = jnp.zeros(batch, target.dtype)
        obstacles = jnp.broadcast_to(obstacles, (self.n_obstacles, 4) + batch)
        path = jnp.zeros((3, 0) + batch, target.dtype) if target_path is None else \
            jnp.broadcast_to(jnp.asarray(target_path, target.dtype), (3, target_path.shape[1]) + batch)
        vel = jnp.zeros((self.n_obstacles, 3) + batch, target.dtype) if obstacle_vel is None else \
            jnp.broadcast_to(jnp.asarray(obstacle_vel, target.dtype), (self.n_obstacles, 3) + batch)
        unlocked = column([j not in self.locked for j in range(self.arm.n_joints)], q.astype(jnp.int32)) > 0
        free = unlocked if free is None else unlocked & jnp.asarray(free, bool)
        scene = self._reset_scene(scene, batch)
        kind = scene_core.hit_kind(self, p, q, obstacles, scene) if scene_core.active(self) else None
        start_hit = kind > 0 if kind is not None else collides_chain(self.arm, q, obstacles, p.link_radius) \
            if self.n_obstacles else jnp.zeros(batch, bool)
        return ReachState(
            q=q, tool=tool, target=target, t=jnp.zeros(batch, jnp.int32), done=start_hit,
            stopped=jnp.zeros(batch, bool), path_length=zero, d_start=norm(target - tool),
            obstacles=obstacles, collided=start_hit, held=jnp.zeros(batch, jnp.int32),
            target_path=path, obstacle_vel=vel, free=jnp.broadcast_to(free, q.shape), track_sum=zero,
            track_n=jnp.zeros(batch, jnp.int32), clock=jnp.zeros(batch, jnp.int32), scene=scene, hit_kind=kind,
        )

    def _reset_scene(self, scene: dict | None, batch: tuple[int, ...]) -> dict:
        if not self.scene_slots:
            return {}
        if scene is None or set(scene) != {k for k, _ in self.scene_slots}:
            raise ValueError(f"this task has scene slots {self.scene_slots}; pass scene= with exactly those kinds")
        out = {}
        for kind, n in self.scene_slots:
            if scene[kind]["mask"].shape[0] != n:
                raise ValueError(f"scene[{kind!r}] must have {n} slots, got {scene[kind]['mask'].shape[0]}")
            m = jnp.asarray(scene[kind]["mask"], bool)
            out[kind] = {name: jnp.broadcast_to(a, a.shape[:a.ndim - m.ndim + 1] + batch) if name != "mask"
                         else jnp.broadcast_to(m, (n,) + batch) for name, a in scene[kind].items()}
        return out

    def _reset_obstacles(self, obstacles: jax.Array | None, target: jax.Array) -> jax.Array:
        if obstacles is None:
            if self.n_obstacles:
                raise ValueError(f"this task has {self.n_obstacles} obstacle(s) per episode; pass obstacles to reset")
            return jnp.zeros((0, 4) + target.shape[1:], target.dtype)
        if obstacles.shape[:2] != (self.n_obstacles, 4):
            raise ValueError(f"obstacles must be ({self.n_obstacles}, 4, ...), got {tuple(obstacles.shape)}")
        return obstacles

    def sense(self, state: ReachState, key: jax.Array, params: TaskParams | None = None) -> ReachState:
        """What the sensors read (:func:`neuroarm.tasks.noise.sense`): controllers act on this
        reading; the world steps on the true state."""
        return noise.sense(self, self.params if params is None else params, state, key)

    def observe(self, state: ReachState, params: TaskParams | None = None) -> jax.Array:
        """Observation (obs_size, ...) in the order of ``inputs`` (:mod:`neuroarm.tasks.inputs`)."""
        p = self.params if params is None else params
        return jnp.concatenate([input_blocks.BLOCKS[k].read(self, p, state) for k in self.inputs])

    def expand(self, delta: jax.Array) -> jax.Array:
        """Place active-joint values (n_active, ...) into a full joint array (J, ...), zeros elsewhere."""
        if self.arm.n_active == self.arm.n_joints:
            return delta
        rows, k = [], 0
        for on in self.arm.active:
            rows.append(delta[k] if on else jnp.zeros_like(delta[0]))
            k += int(on)
        return jnp.stack(rows)

    def command(self, seen: ReachState, action: jax.Array, params: TaskParams | None = None, bar=None) -> jax.Array:
        """The active-joint deltas (n_active, ...) a ``delta`` or ``cartesian`` action asks for, from
        the reading ``seen``: the adapter's deltas, the clip to +-``max_delta`` and the safety filter
        (``bar``: its :func:`~neuroarm.tasks.safety.barrier`, if already computed)."""
        p = self.params if params is None else params
        delta = jnp.clip(ACTIONS[self.mode].deltas(self, p, seen, action), -p.max_delta, p.max_delta)
        if self.safety_margin:
            delta = safety.safe_delta(self, p, seen, delta, bar)
        return delta

    def step(self, state: ReachState, action: jax.Array, seen: ReachState | None = None,
             key: jax.Array | None = None, params: TaskParams | None = None) -> ReachState:
        """Apply ``action`` (action_size, ...) (:mod:`neuroarm.tasks.actions`). ``seen``: the reading
        the controller acted on (:meth:`sense`; default the true state), from which joint steps and
        the safety filter are computed; ``key``: the actuation noise's (``actuation_noise`` > 0);
        ``params``: the task's numbers (default ``self.params``)."""
        p = self.params if params is None else params
        lower, upper = column(self.arm.lower, state.q), column(self.arm.upper, state.q)
        adapter, bar = ACTIONS[self.mode], None
        if adapter.kind == "pose":
            stop = jnp.zeros(state.done.shape, bool)
            q_new = adapter.pose(self, state, action)
        else:
            stop = (action[-1] > p.stop_threshold) & (not self.run_full)
            view = state if seen is None else seen
            bar = safety.barrier(self, p, view) if self.safety_margin else None
            delta = noise.actuation(self, p, self.command(view, action, p, bar), key, state.done.ndim)
            q_new = state.q + self.expand(delta)
        q_new = jnp.where(state.free, jnp.clip(q_new, lower, upper), state.q)
        q_new, move, hit, held, kind = safety.filtered(self, p, state, q_new, ~state.done & ~stop, bar, lower, upper)
        tool = None
        if kind is not None:  # a scene: the colliding move is not taken
            move = move & ~hit
            # the tool of q_new: its own kinematics (the check's poses are the iterations of a loop, scene.move_hit)
            tool = jnp.where(move, tool_position_jf(self.arm, q_new), state.tool)
        return self._advance(state, jnp.where(move, q_new, state.q), stop, hit, held, kind, tool)

    def _advance(self, state: ReachState, q: jax.Array, stop: jax.Array, hit: jax.Array, held: jax.Array,
                 kind: jax.Array | None = None, tool: jax.Array | None = None) -> ReachState:
        """The state after a step to pose ``q``: tool, clock, the moving world, episode bookkeeping."""
        tool = tool_position_jf(self.arm, q) if tool is None else tool
        t = state.t + jnp.where(state.done, 0, 1)
        target = path_at(state.target_path, t, state.target)  # the target moved during the step
        clock = state.clock + 1
        scored = clock > self.n_steps // 2
        d = norm(tool - target)
        after = spheres_after(self, state.obstacles, state.obstacle_vel)
        return ReachState(
            q=q, tool=tool, target=target, t=t,
            done=state.done | stop | hit | (t >= self.n_steps),
            stopped=state.stopped | (~state.done & stop),
            path_length=state.path_length + norm(tool - state.tool),
            d_start=state.d_start, obstacles=jnp.where(state.done, state.obstacles, after), collided=state.collided | hit,
            held=held, target_path=state.target_path, obstacle_vel=state.obstacle_vel, free=state.free,
            track_sum=state.track_sum + jnp.where(scored, d, 0.0), track_n=state.track_n + scored, clock=clock,
            scene=state.scene, hit_kind=None if kind is None else jnp.where(~state.collided & hit, kind, state.hit_kind),
        )


def distance(state: ReachState) -> jax.Array:
    """Tool-target distance, metres (the thesis cost of one episode), shape (...)."""
    return norm(state.tool - state.target)
