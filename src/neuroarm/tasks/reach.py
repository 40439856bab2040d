"""Multi-step reaching (thesis §3.2.3, report §3.1), one episode = one target.

A pure ``reset(key, target) -> State`` / ``step(state, action) -> State`` pair; the batched
rollout, the Gymnasium environment and the baselines all call these two functions.

Layout: every state leaf puts its feature axis (joint, xyz) first and any batch axes after it,
so one episode is ``q`` (J,) and a population x targets batch is ``q`` (J, P, E). The functions
broadcast over the trailing batch axes; keeping the episode axis contiguous makes the batched
CPU rollout about 4x faster than ``vmap`` over a joint-last layout.

Two modes. ``delta`` (multi-step, thesis §3.2.3): the action is ``n_active`` joint deltas in
radians (clipped to +-``max_delta``) followed by a stop value; the episode ends when
stop > ``stop_threshold`` (that step's deltas are not applied), or at ``n_steps``.
``absolute`` (single-step, thesis §3.2.2): the action is the ``n_active`` joint angles themselves
(clipped to the joint limits), no stop value; one step is the usual horizon. ``cartesian``
(beyond both studies): the action is a tool displacement (x, y, z, m, each within
+-``max_cartesian``) and the stop value; the task turns it into joint deltas by damped least
squares on the tool Jacobian, scaled down as a whole so no joint moves more than ``max_delta``
(the direction is kept), then steps as ``delta``. A finished
episode's state is frozen. ``locked`` joints (thesis §5.4, disabled joints) keep their start
angle whatever the controller outputs for them.

Beyond both studies (issue "beyond"): a moving target (``reset(target_path=...)``: one position per
step, the target moves during each step, so a controller reading the target lags it by one
step), moving obstacles (``obstacle_vel``: a displacement per step, collisions checked against
the moving spheres even while the arm holds still), a joint locked for one episode (``free``),
episodes that ignore the stop value (``run_full``: the world goes on after the arm would stop)
and noise: :meth:`ReachTask.sense` is what the sensors read (Gaussian noise on the target,
obstacle and joint readings) and ``step(..., seen=, key=)`` turns the action into joint deltas
from that reading and executes them, with Gaussian noise, on the true state.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neuroarm.arms import Arm
from neuroarm.arms.kinematics import tool_position_jf
from neuroarm.tasks.obstacles import (
    clearance_chain,
    collides_chain,
    sensor_readings_chain,
)

RELATIVE_SCALE = 0.1  # m: ``relative_scaled`` reads target - tool in units of 10 cm
RELATIVE_CM = 0.01  # m: ``relative_cm`` reads target - tool in centimetres
INPUT_SIZES = {"joints": None, "tool_xyz": 3, "target_xy": 2, "target_xyz": 3, "target_polar": 2, "relative": 3, "relative_scaled": 3,
               "relative_cm": 3,
               "obstacle_relative": None,
               "obstacle_sensors": None, "obstacle_velocity": None, "target_velocity": 3, "joint_health": None}
MODES = ("delta", "absolute", "cartesian")
RESIDUAL_BASES = ("straight", "cylindrical", "ik")
DLS_DAMPING = 0.02  # m: damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 dx (Wampler 1986)
SAFETY_RATE = 0.5  # safety filter: one step may close at most this share of the gap above the margin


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


def _column(values, like: jax.Array) -> jax.Array:
    """Constants (F,) shaped (F, 1, ..., 1) to broadcast against ``like`` (F, ...)."""
    return jnp.asarray(values, like.dtype).reshape((-1,) + (1,) * (like.ndim - 1))


@dataclasses.dataclass(frozen=True)
class ReachTask:
    """Shape-fixing settings of the reach task (hashable: a static argument of jitted code).

    Attributes:
        arm: the chain; only ``arm.active`` joints move.
        n_steps: step limit (thesis 20, report 30).
        max_delta: largest joint change per step, radians (5 degrees in both studies).
        inputs: observation blocks, in order: ``joints`` (active joint angles, rad),
            ``tool_xyz`` (the tool point, m),
            ``target_xy`` / ``target_xyz`` (target, m), ``target_polar`` (target's horizontal
            distance from the base, m, and azimuth, rad), ``relative`` (target - tool, m),
            ``relative_scaled`` (the same in units of 10 cm: larger signals near the target),
            ``relative_cm`` (the same in centimetres: sub-millimetre errors still move the net),
            ``obstacle_relative`` (each obstacle's centre - tool and radius, in units of 10 cm),
            ``obstacle_velocity`` (each sphere's displacement per step, cm), ``target_velocity``
            (the target's displacement over the last step, cm: what two camera frames give),
            ``joint_health`` (1 for each working active joint, 0 for a locked one).
        start: start pose, radians, length J (``None``: the arm's fixed values).
        stop_threshold: the stop output ends the episode above this value.
        mode: ``"delta"`` (joint changes + stop) or ``"absolute"`` (joint angles, no stop).
        locked: 0-based indices of joints that cannot move (a disabled joint); the controller
            still outputs a value for each active joint.
        n_obstacles: spheres per episode (given to ``reset``); a link capsule (radius
            ``link_radius``, m) touching one ends the episode as a collision (report §3.2).
        sensor_range, sensor_points: the ``obstacle_sensors`` input block, three readings per
            chain point (indices into ``chain_points``: joint 2, joint 3 and the tool by default).
        max_cartesian, residual: ``cartesian`` mode: the largest tool displacement per axis and
            step (m), and whether the action corrects a straight step toward the target
            (:meth:`_displacement`) instead of being the whole displacement.
        residual_base: the step the residual corrects: ``straight`` (along the line to the target)
            or ``cylindrical`` (along the line in cylindrical coordinates about the z axis:
            azimuth, horizontal distance and height change in proportion, so the tool swings
            around the base instead of cutting the chord, and the elbow folds only once), or ``ik``
            (the joint-space step toward the analytical IK solution nearest to the current pose,
            at most ``max_delta`` per joint: OSCAR-6 joints 1-3 with the tool at the wrist centre).
        collision_substeps: poses checked for collisions per step, evenly along the joint-space
            move (2: halfway and at the end; a 5-degree step moves the tool up to ~9 cm, so an
            end-only check could let a link pass through the edge of a sphere).
        safety_margin: > 0 (m) turns on a safety filter between the controller and the arm
            (obstacle tasks, ``delta`` and ``cartesian`` modes): a discrete control-barrier-function
            step (:meth:`_safe_delta`) keeps the linearised clearance above the margin, and a step
            the collision check would still flag is not taken (the arm holds its pose, as the path
            planner's look-ahead does); 0: off, a hit ends the episode.
        residual_fade: the residual fades out within ``max_cartesian`` of the target (where the
            base step finishes exactly); False keeps it whole (tracking: the network must lead a
            moving target even when the tool is on it).
        run_full: the stop value is ignored and every episode runs ``n_steps`` (moving targets
            or obstacles: the arm must hold on while the world goes on).
        moving_obstacles: the spheres move (``obstacle_vel``): collisions are checked along the
            spheres' motion too, also while the arm holds still, and the safety filter's barrier
            uses where each sphere will be after the step.
        sensor_noise: std (m) of the Gaussian noise on the target and obstacle position readings;
            joint readings get std ``sensor_noise / arm.reach()`` rad (the same tool error at full
            reach). Only :meth:`sense` applies it.
        actuation_noise: std (rad) of the Gaussian noise added to every executed active-joint delta
            (needs ``step(..., key=)``).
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
    sensor_points: tuple[int, ...] = (1, 2, -1)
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

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.residual_base not in RESIDUAL_BASES:
            raise ValueError(f"residual_base must be one of {RESIDUAL_BASES}, got {self.residual_base!r}")
        if self.residual_base == "ik":
            from neuroarm.baselines.oscar_ik import (
                check_oscar_wrist,  # baselines import tasks
            )

            check_oscar_wrist(self.arm)
        if self.safety_margin < 0 or (self.safety_margin and (not self.n_obstacles or self.mode == "absolute")):
            raise ValueError(f"safety_margin must be >= 0 and needs obstacles and a delta or cartesian mode, "
                             f"got {self.safety_margin} (n_obstacles {self.n_obstacles}, mode {self.mode!r})")
        if not self.n_obstacles and {"obstacle_sensors", "obstacle_relative", "obstacle_velocity"} & set(self.inputs):
            raise ValueError("obstacle inputs need n_obstacles > 0")
        bad = [j for j in self.locked if not 0 <= j < self.arm.n_joints]
        if bad:
            raise ValueError(f"locked joint index {bad[0]} outside 0..{self.arm.n_joints - 1}")
        unknown = [k for k in self.inputs if k not in INPUT_SIZES]
        if unknown:
            raise ValueError(f"unknown input block(s) {unknown}; choose from {sorted(INPUT_SIZES)}")
        if self.sensor_noise < 0 or self.actuation_noise < 0:
            raise ValueError(f"noise levels must be >= 0, got sensor {self.sensor_noise}, actuation {self.actuation_noise}")
        if self.actuation_noise and self.mode == "absolute":
            raise ValueError("actuation_noise needs a delta or cartesian mode (it perturbs joint deltas)")
        if self.moving_obstacles and not self.n_obstacles:
            raise ValueError("moving_obstacles needs n_obstacles > 0")
        if self.n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {self.n_steps}")
        if self.start is not None and len(self.start) != self.arm.n_joints:
            raise ValueError(f"start pose has {len(self.start)} angles, arm has {self.arm.n_joints} joints")

    @property
    def obs_size(self) -> int:
        sizes = {"joints": self.arm.n_active, "obstacle_sensors": 3 * len(self.sensor_points),
                 "obstacle_relative": 4 * self.n_obstacles, "obstacle_velocity": 3 * self.n_obstacles,
                 "joint_health": self.arm.n_active}
        return sum(sizes.get(k) or INPUT_SIZES[k] for k in self.inputs)

    @property
    def action_size(self) -> int:
        return 4 if self.mode == "cartesian" else self.arm.n_active + (self.mode == "delta")

    def action_from_unit(self, y: jax.Array) -> jax.Array:
        """Map network outputs in (0, 1), (action_size, ...), to an action: deltas in
        [-max_delta, max_delta] rad and the stop value as is (``delta``), or angles between the
        active joints' limits (``absolute``; thesis §4: "scaled to [minimum, maximum] joint angle")."""
        if self.mode == "absolute":
            idx = list(self.arm.active_indices)
            lo, hi = _column([self.arm.lower[i] for i in idx], y), _column([self.arm.upper[i] for i in idx], y)
            return lo + y * (hi - lo)
        scale = self.max_cartesian if self.mode == "cartesian" else self.max_delta
        return jnp.concatenate([(2.0 * y[:-1] - 1.0) * scale, y[-1:]])

    @property
    def start_pose(self) -> tuple[float, ...]:
        return self.arm.fixed if self.start is None else self.start

    def reset(self, key: jax.Array | None, target: jax.Array, obstacles: jax.Array | None = None,
              q0: jax.Array | None = None, target_path: jax.Array | None = None,
              obstacle_vel: jax.Array | None = None, free: jax.Array | None = None) -> ReachState:
        """Start episodes at the start pose, or at ``q0`` (J, ...) radians, one pose per episode;
        ``target`` (3, ...) metres, ``obstacles`` (K, 4, ...) (required when ``n_obstacles`` > 0).
        Moving worlds: ``target_path`` (3, M, ...) the target at steps 0..M-1 (it stays at the last
        one after M-1 steps; ``target`` is then ignored), ``obstacle_vel`` (K, 3, ...) m per step;
        ``free`` (J, ...) bool, False for a joint locked in that episode (on top of ``locked``).
        ``key`` is unused (deterministic reset)."""
        del key
        if target_path is not None:
            target = jnp.asarray(target_path)[:, 0]
        target = jnp.asarray(target)
        batch = target.shape[1:]
        if obstacles is None:
            if self.n_obstacles:
                raise ValueError(f"this task has {self.n_obstacles} obstacle(s) per episode; pass obstacles to reset")
            obstacles = jnp.zeros((0, 4) + batch, target.dtype)
        elif obstacles.shape[:2] != (self.n_obstacles, 4):
            raise ValueError(f"obstacles must be ({self.n_obstacles}, 4, ...), got {tuple(obstacles.shape)}")
        if q0 is None:
            q0 = _column(self.start_pose, target)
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
        unlocked = _column([j not in self.locked for j in range(self.arm.n_joints)], q.astype(jnp.int32)) > 0
        free = unlocked if free is None else unlocked & jnp.asarray(free, bool)
        # a start pose already inside an obstacle is a collision at once (a scenario file's or q0's)
        start_hit = collides_chain(self.arm, q, obstacles, self.link_radius) if self.n_obstacles \
            else jnp.zeros(batch, bool)
        return ReachState(
            q=q, tool=tool, target=target, t=jnp.zeros(batch, jnp.int32), done=start_hit,
            stopped=jnp.zeros(batch, bool), path_length=zero, d_start=_norm(target - tool),
            obstacles=obstacles, collided=start_hit, held=jnp.zeros(batch, jnp.int32),
            target_path=path, obstacle_vel=vel, free=jnp.broadcast_to(free, q.shape), track_sum=zero,
            track_n=jnp.zeros(batch, jnp.int32), clock=jnp.zeros(batch, jnp.int32),
        )

    def sense(self, state: ReachState, key: jax.Array) -> ReachState:
        """What the sensors read (``sensor_noise``): the state with Gaussian noise on the target,
        the obstacle centres and the joint angles (the tool recomputed from the read angles).
        Controllers act on this reading; the world steps on the true state."""
        if not self.sensor_noise:
            return state
        kt, ko, kq = jax.random.split(key, 3)
        noise = lambda k, x: self.sensor_noise * episode_noise(k, x, state.done.ndim)
        q = state.q + noise(kq, state.q) / self.arm.reach() * state.free
        obstacles = _moved(state.obstacles, noise(ko, state.obstacles[:, :3]))
        return dataclasses.replace(state, q=q, tool=tool_position_jf(self.arm, q),
                                   target=state.target + noise(kt, state.target), obstacles=obstacles)

    def observe(self, state: ReachState) -> jax.Array:
        """Observation (obs_size, ...) in the order of ``inputs``."""
        blocks = {
            "joints": lambda: state.q[jnp.asarray(self.arm.active_indices)] if self.arm.n_active < self.arm.n_joints else state.q,
            "tool_xyz": lambda: state.tool,
            "target_xy": lambda: state.target[:2],
            "target_xyz": lambda: state.target,
            "target_polar": lambda: jnp.stack([_norm(state.target[:2]), jnp.arctan2(state.target[1], state.target[0])]),
            "relative": lambda: state.target - state.tool,
            "relative_scaled": lambda: (state.target - state.tool) / RELATIVE_SCALE,
            "relative_cm": lambda: (state.target - state.tool) / RELATIVE_CM,
            "obstacle_sensors": lambda: self._sensors(state),
            "obstacle_relative": lambda: jnp.concatenate(
                [state.obstacles[:, :3] - state.tool[None], state.obstacles[:, 3:]], axis=1).reshape(
                (-1,) + state.tool.shape[1:]) / RELATIVE_SCALE,
            "obstacle_velocity": lambda: state.obstacle_vel.reshape((-1,) + state.tool.shape[1:]) / RELATIVE_CM,
            "target_velocity": lambda: (state.target - _path_at(state.target_path, state.t - 1, state.target)) / RELATIVE_CM,
            "joint_health": lambda: state.free[jnp.asarray(self.arm.active_indices)].astype(state.q.dtype),
        }
        return jnp.concatenate([blocks[k]() for k in self.inputs])

    def expand(self, delta: jax.Array) -> jax.Array:
        """Place active-joint values (n_active, ...) into a full joint array (J, ...), zeros elsewhere."""
        if self.arm.n_active == self.arm.n_joints:
            return delta
        rows, k = [], 0
        for on in self.arm.active:
            rows.append(delta[k] if on else jnp.zeros_like(delta[0]))
            k += int(on)
        return jnp.stack(rows)

    def _sensors(self, state: ReachState) -> jax.Array:
        if not self.n_obstacles:
            raise ValueError("the obstacle_sensors input needs n_obstacles > 0")
        return sensor_readings_chain(self.arm, state.q, state.obstacles, self.sensor_range, self.sensor_points)

    def step(self, state: ReachState, action: jax.Array, seen: ReachState | None = None,
             key: jax.Array | None = None) -> ReachState:
        """Apply ``action`` (action_size, ...): active-joint deltas (rad) then the stop value,
        or (``absolute``) active-joint angles (rad). ``seen``: the reading the controller acted on
        (:meth:`sense`; default the true state), from which ``cartesian`` deltas and the safety
        filter are computed; ``key``: for the actuation noise (``actuation_noise`` > 0)."""
        lower, upper = _column(self.arm.lower, state.q), _column(self.arm.upper, state.q)
        if self.mode == "absolute":
            stop = jnp.zeros(state.done.shape, bool)
            full = self.expand(action)
            q_new = jnp.where(_column(self.arm.active, state.q.astype(jnp.int32)) > 0, full, state.q)
        else:
            stop = (action[-1] > self.stop_threshold) & (not self.run_full)
            view = state if seen is None else seen
            barrier = self._barrier(view) if self.safety_margin else None
            delta = self._command(view, action, barrier)
            if self.actuation_noise:
                if key is None:
                    raise ValueError("this task has actuation noise; pass a key to step")
                delta = delta + self.actuation_noise * episode_noise(key, delta, state.done.ndim)
            q_new = state.q + self.expand(delta)
        q_new = jnp.where(state.free, jnp.clip(q_new, lower, upper), state.q)
        move = ~state.done & ~stop
        after = _moved(state.obstacles, state.obstacle_vel) if self.moving_obstacles else state.obstacles
        flagged = move & self._collides(state.q, q_new, state.obstacles, after)
        if self.safety_margin:  # the filter holds the pose instead of taking a step the check flags
            held = state.held + flagged
            if self.moving_obstacles:  # ... or, as a sphere may run into a still arm, steps straight away from it
                # the escape is checked on its own, not after the select: XLA on CPU ran the check of
                # where(flagged, q_esc, q_new) 12x slower (measured: 32 ms against 2.7 ms a step)
                q_esc = self._escape(state.q, barrier[2], state.free, lower, upper)
                esc_hit = self._collides(state.q, q_esc, state.obstacles, after)
                q_new = jnp.where(flagged, q_esc, q_new)
                flagged = flagged & esc_hit
            move, hit = move & ~flagged, jnp.zeros_like(flagged)
        else:
            held = state.held
            hit = flagged  # the trial stops where the arm hit
        if self.moving_obstacles:  # a moving sphere can run into an arm that holds still
            hit = hit | (~state.done & ~move & self._collides(state.q, state.q, state.obstacles, after))
        q = jnp.where(move, q_new, state.q)
        tool = tool_position_jf(self.arm, q)
        t = state.t + jnp.where(state.done, 0, 1)
        target = _path_at(state.target_path, t, state.target)  # the target moved during the step
        clock = state.clock + 1
        scored = clock > self.n_steps // 2
        d = _norm(tool - target)
        return ReachState(
            q=q, tool=tool, target=target, t=t,
            done=state.done | stop | hit | (t >= self.n_steps),
            stopped=state.stopped | (~state.done & stop),
            path_length=state.path_length + _norm(tool - state.tool),
            d_start=state.d_start, obstacles=jnp.where(state.done, state.obstacles, after), collided=state.collided | hit,
            held=held, target_path=state.target_path, obstacle_vel=state.obstacle_vel, free=state.free,
            track_sum=state.track_sum + jnp.where(scored, d, 0.0), track_n=state.track_n + scored, clock=clock,
        )

    def _command(self, seen: ReachState, action: jax.Array, barrier=None) -> jax.Array:
        """The active-joint deltas (n_active, ...) a ``delta`` or ``cartesian`` action asks for,
        computed from the reading ``seen``: the Cartesian step's damped least squares, the clip to
        +-``max_delta`` and the safety filter."""
        delta = self._joint_step(seen.q, self._displacement(seen, action[:-1]), self._base_joint_step(seen), seen.free) \
            if self.mode == "cartesian" else action[:-1]
        delta = jnp.clip(delta, -self.max_delta, self.max_delta)
        if self.safety_margin:
            delta = self._safe_delta(seen, delta, barrier)
        return delta

    def _displacement(self, state: ReachState, dx: jax.Array) -> jax.Array:
        """The tool displacement of a ``cartesian`` action: the action itself, or with ``residual``
        the action added to a straight step toward the target (at most ``max_cartesian`` long), so
        that a network outputting zero (all outputs 0.5) already reaches every free target."""
        if not self.residual:
            return dx
        e = state.target - state.tool
        d = _norm(e)
        # the residual fades within max_cartesian of the target, where the base step finishes exactly
        fade = jnp.minimum(1.0, d / self.max_cartesian) if self.residual_fade else 1.0
        if self.residual_base == "straight":
            return dx * fade + e * jnp.minimum(1.0, self.max_cartesian / jnp.maximum(d, 1e-12))
        if self.residual_base == "ik":
            return dx * fade  # the base is a joint step (_base_joint_step)
        return dx * fade + self._cylindrical_step(state.tool, state.target)

    def _base_joint_step(self, state: ReachState) -> jax.Array | None:
        """``ik`` residual base: active-joint deltas toward the nearest analytical IK solution,
        each within ``max_delta``; ``None`` for the other bases (they are tool displacements)."""
        if not (self.residual and self.residual_base == "ik"):
            return None
        from neuroarm.baselines.oscar_ik import (
            delta_to_nearest,  # baselines import tasks
        )

        return jnp.clip(delta_to_nearest(self.arm, state.target, state.q[:3]), -self.max_delta, self.max_delta)

    def _cylindrical_step(self, tool: jax.Array, target: jax.Array) -> jax.Array:
        """The displacement (3, ...) to the point ``max_cartesian`` along the path from ``tool`` to
        ``target`` that is straight in (azimuth, horizontal distance, height), its length measured
        with the mean horizontal distance; the whole way (= target - tool) when the target is closer."""
        rho, rho_t = _norm(tool[:2]), _norm(target[:2])
        phi = jnp.arctan2(tool[1], tool[0])
        dphi = jnp.mod(jnp.arctan2(target[1], target[0]) - phi + jnp.pi, 2 * jnp.pi) - jnp.pi
        drho, dz = rho_t - rho, target[2] - tool[2]
        length = jnp.sqrt((0.5 * (rho + rho_t) * dphi) ** 2 + drho ** 2 + dz ** 2)
        s = jnp.minimum(1.0, self.max_cartesian / jnp.maximum(length, 1e-12))
        r, a = rho + s * drho, phi + s * dphi
        way = jnp.stack([r * jnp.cos(a), r * jnp.sin(a), tool[2] + s * dz])
        return jnp.where(s >= 1.0, target - tool, way - tool)

    def _joint_step(self, q: jax.Array, dx: jax.Array, base: jax.Array | None = None,
                    free: jax.Array | None = None) -> jax.Array:
        """Active-joint deltas (n_active, ...) moving the tool by ``dx`` (3, ...) m to first order:
        damped least squares on the tool Jacobian (one JVP per active joint; a locked joint's
        column is zero when ``free`` (J, ...) says so, so the working joints make up for it), plus
        ``base`` joint deltas if given, then scaled so the largest joint change is at most ``max_delta``."""
        cols = self._active_jvps(lambda x: tool_position_jf(self.arm, x), q)  # d tool / d q_j, (3, ...) each
        if free is not None:
            cols = [c * free[j] for c, j in zip(cols, self.arm.active_indices)]
        a = [[sum(c[r] * c[k] for c in cols) + (DLS_DAMPING ** 2 if r == k else 0.0) for k in range(3)]
             for r in range(3)]
        y = _solve3(a, dx)
        dq = jnp.stack([sum(c[r] * y[r] for r in range(3)) for c in cols])
        if base is not None:
            dq = dq + base
        return self._scaled_to_limit(dq)

    def _active_jvps(self, f, q: jax.Array) -> list[jax.Array]:
        """df/dq_j at joint-first ``q`` for every active joint j, one forward-mode JVP each (the
        batch stays in the trailing axes)."""
        return [jax.jvp(f, (q,), (jnp.zeros_like(q).at[j].set(1.0),))[1] for j in self.arm.active_indices]

    def _scaled_to_limit(self, dq: jax.Array) -> jax.Array:
        """Joint deltas (n_active, ...) scaled as a whole so that no joint moves more than
        ``max_delta`` (the direction is kept)."""
        biggest = jnp.max(jnp.abs(dq), axis=0)
        return dq * jnp.minimum(1.0, self.max_delta / jnp.maximum(biggest, 1e-12))

    def _barrier(self, seen: ReachState) -> tuple[jax.Array, jax.Array, jax.Array]:
        """``(c, c', g)``: the clearance now (:func:`clearance_chain`), the clearance with the
        spheres where they will be after the step (c' = c for fixed ones), each (...), and
        g = dc'/dq (n_active, ...) by one JVP per active joint, zero for locked joints."""
        c = clearance_chain(self.arm, seen.q, seen.obstacles, self.link_radius)
        after = _moved(seen.obstacles, seen.obstacle_vel) if self.moving_obstacles else seen.obstacles
        clear = lambda x: clearance_chain(self.arm, x, after, self.link_radius)  # noqa: E731
        c_after = clear(seen.q) if self.moving_obstacles else c
        # a locked joint's share of the step is dropped later: the projection may not use it
        g = jnp.stack(self._active_jvps(clear, seen.q)) * seen.free[jnp.asarray(self.arm.active_indices)]
        return c, c_after, g

    def _safe_delta(self, seen: ReachState, delta: jax.Array, barrier=None) -> jax.Array:
        """Active-joint deltas (n_active, ...) changed as little as possible (least squares) so that
        the clearance, to first order, keeps c' + g . delta >= c - SAFETY_RATE (c - safety_margin)
        (:meth:`_barrier`; a discrete control barrier function, Ames et al. 2019): far from a
        sphere nothing changes, near it the step slides along the surface; then scaled to at
        most ``max_delta``. Locked joints take no part (their rows of g are zero)."""
        c, c_after, g = self._barrier(seen) if barrier is None else barrier
        short = c - SAFETY_RATE * (c - self.safety_margin) - c_after - (g * delta).sum(axis=0)  # > 0: closes too fast
        return self._scaled_to_limit(delta + g * (jnp.maximum(short, 0.0) / jnp.maximum((g * g).sum(axis=0), 1e-12)))

    def _escape(self, q: jax.Array, g: jax.Array, free: jax.Array, lower: jax.Array, upper: jax.Array) -> jax.Array:
        """The pose (J, ...) one step from ``q`` straight up the clearance gradient ``g``
        (:meth:`_barrier`), each joint within ``max_delta``: where the safety filter goes when the
        collision check flags a step among moving spheres (holding still may be hit)."""
        step = g * (self.max_delta / jnp.maximum(jnp.max(jnp.abs(g), axis=0), 1e-12))
        return jnp.where(free, jnp.clip(q + self.expand(step), lower, upper), q)

    def _collides(self, q_from: jax.Array, q_to: jax.Array, obs_from: jax.Array, obs_to: jax.Array) -> jax.Array:
        """Whether the move from ``q_from`` to ``q_to`` touches a sphere, checked at
        ``collision_substeps`` poses along it, the spheres moving from ``obs_from`` to ``obs_to``."""
        if not self.n_obstacles:
            return jnp.zeros(q_to.shape[1:], bool)
        hit = jnp.zeros(q_to.shape[1:], bool)
        for k in range(1, self.collision_substeps + 1):
            s = k / self.collision_substeps
            obstacles = obs_to if obs_to is obs_from or s == 1 else obs_from + (obs_to - obs_from) * s
            hit = hit | collides_chain(self.arm, q_from + (q_to - q_from) * s, obstacles, self.link_radius)
        return hit


def _moved(obstacles: jax.Array, vel: jax.Array) -> jax.Array:
    """Spheres (K, 4, ...) one step on: centres + ``vel`` (K, 3, ...), radii kept (a concatenation:
    XLA on CPU runs it far faster than a scatter-add)."""
    return jnp.concatenate([obstacles[:, :3] + vel, obstacles[:, 3:]], axis=1)


def episode_noise(key: jax.Array, like: jax.Array, n_batch: int) -> jax.Array:
    """Standard normal noise shaped like ``like`` (features..., batch...) with ``n_batch`` trailing
    batch axes: drawn per episode (the last batch axis) and shared along the other batch axes,
    so every network of a population sees the same noise (common random numbers)."""
    feat = like.shape[:like.ndim - n_batch]
    shape = feat + (1,) * max(n_batch - 1, 0) + like.shape[like.ndim - 1:] if n_batch else feat
    return jnp.broadcast_to(jax.random.normal(key, shape, like.dtype), like.shape)


def _path_at(path: jax.Array, t: jax.Array, default: jax.Array) -> jax.Array:
    """The target (3, ...) at step ``t`` (...) of ``path`` (3, M, ...), held at its last point past
    M-1 and at its first before 0; ``default`` when the path is empty (a fixed target)."""
    if path.shape[1] == 0:
        return default
    idx = jnp.clip(t, 0, path.shape[1] - 1)
    return jnp.take_along_axis(path, jnp.broadcast_to(idx, (3,) + idx.shape)[:, None], axis=1)[:, 0]


def _solve3(a: list[list[jax.Array]], b: jax.Array) -> list[jax.Array]:
    """Solve the symmetric positive definite 3x3 systems ``a y = b`` elementwise over batch axes
    (Cramer's rule: faster than a batched ``linalg.solve`` on these tiny systems)."""
    def det(m):
        return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))

    d = det(a)
    out = []
    for k in range(3):
        m = [[b[r] if c == k else a[r][c] for c in range(3)] for r in range(3)]
        out.append(det(m) / d)
    return out


def _norm(v: jax.Array) -> jax.Array:
    return jnp.sqrt((v * v).sum(axis=0))


def distance(state: ReachState) -> jax.Array:
    """Tool-target distance, metres (the thesis cost of one episode), shape (...)."""
    return _norm(state.tool - state.target)
