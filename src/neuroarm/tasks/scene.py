"""Scene primitives, the floor and self-collision inside the task core (issue 17 parts 4, 5).

A task with a scene (``ReachTask.scene_slots``, ``floor_z`` or ``self_collision``; see
:func:`active`) checks every move against every primitive of its episode, the floor and the
arm's own links, besides the spheres of ``ReachState.obstacles``. A spheres-only task never
reaches this module: the task, the collision check and the safety filter branch at trace time,
so their compiled programs stay as they were (tests/data/program_hashes.py).

Static structure (``ReachTask``): ``scene_slots`` ``((kind, K), ...)``, the primitive kinds of
:data:`neuroarm.scenes.scenarios.KINDS` with K padded slots each; ``floor_z`` (m, the solid
half-space z <= floor_z, or ``None``); ``floor_link_radius`` (m: the radius the links have
against the floor, ``None``: their capsule radii); ``self_collision``.

Per-episode data (``ReachState.scene``): kind -> {parameter: (K, feature..., batch...)} with a
``mask`` (K, batch...) (False: a padding slot, ignored). Parameters as in the scenario file, but
a box carries its ``rotation`` (K, 3, 3, ...) instead of the quaternion. Padding slots hold a
harmless unit primitive (:func:`padded`), so their distances and gradients stay finite.

Clearances are signed distances, metres, negative = penetration, by kind (:data:`KIND_CODES`):
``obstacle`` (spheres and every primitive), ``floor`` (every link but the first, which stands on
the floor: a capsule is above a half-space z >= floor_z iff both of its end points are at least
its radius above it), ``self`` (link pairs, :func:`neuroarm.arms.links.self_clearance`). Each kind
is unrolled per link and slot on coordinate arrays, as :mod:`neuroarm.tasks.obstacles` does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm import geometry
from neuroarm.arms.links import link_capsules, self_clearance
from neuroarm.geometry.kinds import kind_distance, point_distance
from neuroarm.scenes.scenarios import KINDS, obstacle_set
from neuroarm.tasks.obstacles import _point_coordinates
from neuroarm.tasks.sizes import has_surfaces  # noqa: F401  (the task core's name for it)

KIND_CODES = {"obstacle": 1, "floor": 2, "self": 3}  # ReachState.hit_kind; 0: no collision
PRIMITIVE_KINDS = ("halfspace", "sphere", "capsule", "box", "cylinder")  # neuroarm.scenes.scenarios.KINDS
# a padding slot's parameters: a unit primitive (finite distances and gradients; masked out)
_PAD = {"point": (0.0, 0.0, -1e3), "normal": (0.0, 0.0, 1.0), "centre": (0.0, 0.0, 1e3), "radius": 1.0,
        "p0": (0.0, 0.0, 1e3), "p1": (0.0, 0.0, 1e3 + 1.0), "half_extents": (1.0, 1.0, 1.0),
        "axis": (0.0, 0.0, 1.0), "half_length": 1.0}


def active(task) -> bool:
    """Whether ``task`` has anything beyond spheres to collide with (a trace-time switch)."""
    return bool(task.scene_slots) or task.floor_z is not None or task.self_collision


def check_slots(slots) -> None:
    """ValueError for an unknown kind, a repeated kind or a slot count below 1 in ``scene_slots``."""
    kinds = [k for k, _ in slots]
    bad = [k for k in kinds if k not in PRIMITIVE_KINDS]
    if bad or len(set(kinds)) != len(kinds) or any(int(n) < 1 for _, n in slots):
        raise ValueError(f"scene_slots must name each of {PRIMITIVE_KINDS} at most once with >= 1 slots, got {slots!r}")


def padded(kind: str, params: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """Episode-first parameters ``params[name]`` (E, K, ...) of one kind with padding slots
    (``mask`` (E, K) False) replaced by the unit primitive, a box's ``quat_wxyz`` turned into its
    ``rotation`` (E, K, 3, 3); float32, plus ``mask``."""
    out = {}
    for name, a in params.items():
        a = np.asarray(a, np.float64)
        if name == "quat_wxyz":
            q = np.where(mask[..., None], a, [1.0, 0.0, 0.0, 0.0])
            q = q / np.linalg.norm(q, axis=-1, keepdims=True)
            w, x, y, z = np.moveaxis(q, -1, 0)
            out["rotation"] = np.stack([
                np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)
        else:
            m = mask.reshape(mask.shape + (1,) * (a.ndim - 2))
            out[name] = np.where(m, a, np.broadcast_to(np.asarray(_PAD[name]), a.shape))
    out = {k: v.astype(np.float32) for k, v in out.items()}
    out["mask"] = np.asarray(mask, bool)
    return out


def from_obstacle_set(obstacles, slots=None) -> dict[str, dict[str, np.ndarray]]:
    """The episode-first scene (kind -> :func:`padded` arrays) of a
    :class:`neuroarm.scenes.scenarios.ObstacleSet`, keeping the kinds with slots (or, with
    ``slots`` ``((kind, K), ...)``, exactly those kinds, each padded or refused to K slots)."""
    want = dict(slots) if slots is not None else {k: p.mask.shape[1] for k, p in obstacles.kinds.items()}
    out = {}
    for kind in PRIMITIVE_KINDS:
        if not want.get(kind):
            if kind in obstacles.kinds and obstacles.kinds[kind].mask.any():
                raise ValueError(f"the scenarios have {kind} obstacles; the task has no {kind} slots")
            continue
        prim = obstacles.kinds[kind]
        k, have = want[kind], prim.mask.shape[1]
        if prim.mask[:, k:].any():
            raise ValueError(f"a scenario has more than {k} {kind} obstacles (the task's slots)")
        params = {n: _resize(a, k) for n, a in prim.params.items()}
        out[kind] = padded(kind, params, _resize(prim.mask, k) if have != k else prim.mask)
    return out


def empty_scene(slots, n_episodes: int = 1) -> dict[str, dict[str, np.ndarray]]:
    """The episode-first scene of ``n_episodes`` episodes with the ``scene_slots`` ``slots`` and
    only padding slots (an episode without primitives; the shapes a run's scenes have)."""
    want = dict(slots)
    return from_obstacle_set(obstacle_set([[]] * n_episodes, {k: want.get(k, 0) for k in KINDS}), slots)


def _resize(a: np.ndarray, k: int) -> np.ndarray:
    a = np.asarray(a)
    if a.shape[1] >= k:
        return a[:, :k]
    return np.concatenate([a, np.zeros((a.shape[0], k - a.shape[1]) + a.shape[2:], a.dtype)], axis=1)


def slots_of(scene: dict) -> tuple[tuple[str, int], ...]:
    """The ``scene_slots`` of an episode-first scene (:func:`from_obstacle_set`)."""
    return tuple((k, int(scene[k]["mask"].shape[1])) for k in PRIMITIVE_KINDS if k in scene)


def _kind_distance(kind: str, o: dict, p0, p1, radius) -> jax.Array:
    """Smallest signed distance (...) of the links p0-p1 (3, C, ...) of radii ``radius`` (C,) to the
    slots of ``kind`` (``o``: (K, feature..., ...)): one geometry call on (L, K, ...) arrays,
    coordinates unpacked inside (no (..., 3) axis is ever materialised; padding slots +inf)."""
    batch = p0.ndim - 2
    g = {n: _feature_first(a, n, batch) for n, a in o.items() if n != "mask"}
    p0, p1 = p0[:, :, None], p1[:, :, None]  # (3, C, 1, ...)
    radius = jnp.reshape(radius, (-1, 1) + (1,) * batch)
    # the cylinder without its penetration-depth search (a tenth of the cost; same verdict)
    return _masked_min(kind_distance(kind, p0, p1, radius, g, exact_depth=False), o["mask"])


def _masked_min(d: jax.Array, mask: jax.Array) -> jax.Array:
    """(L, K, ...) distances -> (...) their least over links and the slots ``mask`` (K, ...) keeps."""
    return jnp.min(jnp.where(mask[None], d, jnp.inf), axis=(0, 1))


def _feature_first(a: jax.Array, name: str, batch: int) -> jax.Array:
    """A slot-first parameter (K, feature..., batch...) as (feature..., 1, K, batch...)."""
    n_feat = a.ndim - 1 - batch
    a = jnp.moveaxis(a, 0, n_feat)  # (feature..., K, batch...)
    return jnp.expand_dims(a, n_feat)


def _min(a, b):
    return b if a is None else jnp.minimum(a, b)


def clearances(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> dict[str, jax.Array]:
    """Per kind of :data:`KIND_CODES` the task has, the smallest signed distance (...) m of pose
    ``q`` (J, ...) to that kind: ``spheres`` (K, 4, ...) and the primitives of ``scene`` for
    ``obstacle``, the floor, the arm's other links; differentiable in ``q`` almost everywhere."""
    out = {}
    p0s, p1s, radii = link_capsules(task.arm, q, params.link_radius)  # (3, C, ...), (3, C, ...), (C,): C capsules
    obstacle = None
    if task.n_obstacles:  # the spheres as a primitive kind, every slot real
        balls = {"centre": jnp.moveaxis(spheres[:, :3], 0, 1)[:, None], "radius": spheres[None, :, 3]}
        c = geometry.capsule_sphere(p0s[:, :, None], p1s[:, :, None], _per_link(radii, q), balls["centre"],
                                    balls["radius"])
        obstacle = jnp.min(c.distance, axis=(0, 1))
    for kind, _ in task.scene_slots:
        obstacle = _min(obstacle, _kind_distance(kind, scene[kind], p0s, p1s, radii))
    if obstacle is not None:
        out["obstacle"] = obstacle
    if task.floor_z is not None:
        out["floor"] = _floor(task, params, q)
    if task.self_collision:
        out["self"] = self_clearance(task.arm, q, params.link_radius)
    batch = q.shape[1:]
    return {k: jnp.broadcast_to(v, batch) for k, v in out.items()}


ROW_FAR = 10.0  # m: link_rows' cap where a link has nothing to hit (its constraint never binds)


def link_rows(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> jax.Array:
    """The safety filter's constraints per link (``filter_links``, :func:`neuroarm.tasks.safety.link_barrier`):
    (M, ...) m, each link's least signed distance to every sphere and primitive slot (C rows: the links, then any extra capsules; links
    with nothing to hit at :data:`ROW_FAR`), then the floor's and the self-collision's least clearance
    (one row each, where the task has them). Their least is :func:`clearance` wherever that is below
    ROW_FAR."""
    p0s, p1s, radii = link_capsules(task.arm, q, params.link_radius)  # (3, C, ...), (3, C, ...), (C,)
    batch = p0s.ndim - 2
    per_link = None
    if task.n_obstacles:
        balls = {"centre": jnp.moveaxis(spheres[:, :3], 0, 1)[:, None], "radius": spheres[None, :, 3]}
        per_link = jnp.min(geometry.capsule_sphere(p0s[:, :, None], p1s[:, :, None], _per_link(radii, q),
                                                   balls["centre"], balls["radius"]).distance, axis=1)
    for kind, _ in task.scene_slots:
        o = scene[kind]
        g = {n: _feature_first(a, n, batch) for n, a in o.items() if n != "mask"}
        d = kind_distance(kind, p0s[:, :, None], p1s[:, :, None], jnp.reshape(radii, (-1, 1) + (1,) * batch), g,
                          exact_depth=False)
        per_link = _min(per_link, jnp.min(jnp.where(o["mask"][None], d, jnp.inf), axis=1))  # (L, ...)
    rows = [] if per_link is None else [per_link]
    if task.floor_z is not None:
        rows.append(_floor(task, params, q)[None])
    if task.self_collision:
        rows.append(self_clearance(task.arm, q, params.link_radius)[None])
    rows = [jnp.broadcast_to(r, (r.shape[0],) + q.shape[1:]) for r in rows]
    return jnp.minimum(jnp.concatenate(rows, axis=0), ROW_FAR)


def _per_link(radii: jax.Array, q: jax.Array) -> jax.Array:
    return jnp.reshape(radii, (-1, 1) + (1,) * (q.ndim - 1))


def _floor(task, params, q: jax.Array) -> jax.Array:
    """Floor clearance (...) of every link but the first (it stands on the floor): the lower end
    point's height above ``floor_z`` less the link's radius, unrolled on the chain's coordinates
    (an arm with link extensions, offsets or extra capsules takes its capsules' end points; every
    extra capsule is checked)."""
    arm = task.arm
    if arm.link_extensions is None and arm.link_offsets is None and not arm.extra_capsules:
        pts = _point_coordinates(arm, q)
        ends = [(pts[i][2], pts[i + 1][2]) for i in range(arm.n_links)]
    else:
        p0s, p1s, _ = link_capsules(arm, q, params.link_radius)
        ends = [(p0s[2, i], p1s[2, i]) for i in range(arm.n_capsules)]
    floor = None
    for i, (z0, z1) in enumerate(ends[1:], start=1):
        r = task.floor_link_radius if task.floor_link_radius is not None else \
            arm.extra_capsules[i - arm.n_links][3] if i >= arm.n_links else \
            arm.link_radii[i] if arm.link_radii is not None else params.link_radius
        floor = _min(floor, jnp.minimum(z0, z1) - task.floor_z - r)
    return floor


def clearance(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> jax.Array:
    """The smallest clearance (...) over every kind (:func:`clearances`); +inf with nothing to hit."""
    gap = None
    for v in clearances(task, params, q, spheres, scene).values():
        gap = _min(gap, v)
    return jnp.full(q.shape[1:], jnp.inf, q.dtype) if gap is None else gap


FIELD_POINTS = (0.0, 0.25, 0.5, 0.75, 1.0)  # where along each link capsule link_point_gaps samples it


def link_point_gaps(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> jax.Array | None:
    """Signed distances (N, ...) m of balls of each link's radius at :data:`FIELD_POINTS` along its
    capsule to every sphere, every primitive slot (padding slots +inf) and the floor (links but the
    first); ``None`` with nothing to hit. Each is smooth in ``q`` while the ball is outside (a convex
    body's distance is C1 outside it), unlike the least clearance, whose gradient jumps where two
    links, two slots or a capsule's two ends tie (a link parallel to a table top)."""
    p0s, p1s, radii = link_capsules(task.arm, q, params.link_radius)  # (3, C, ...), (C,)
    pts = jnp.concatenate([p0s + t * (p1s - p0s) for t in FIELD_POINTS], axis=1)  # (3, S L, ...)
    rad = jnp.tile(radii, len(FIELD_POINTS))
    batch = q.shape[1:]
    gaps = []
    if task.n_obstacles:
        balls = {"centre": jnp.moveaxis(spheres[:, :3], 0, 1)[:, None], "radius": spheres[None, :, 3]}
        gaps.append(geometry.capsule_sphere(pts[:, :, None], pts[:, :, None], _per_link(rad, q), balls["centre"],
                                            balls["radius"]).distance)
    for kind, _ in task.scene_slots:
        o = scene[kind]
        g = {n: _feature_first(a, n, len(batch)) for n, a in o.items() if n != "mask"}
        d = point_distance(kind, pts[:, :, None], _per_link(rad, q), g)
        gaps.append(jnp.where(o["mask"][None], d, jnp.inf))
    if task.floor_z is not None:
        r = jnp.full_like(radii, task.floor_link_radius) if task.floor_link_radius is not None else radii
        z = jnp.reshape(pts[2], (len(FIELD_POINTS), -1) + batch)[:, 1:]  # (S, L - 1, ...): not the first link
        gaps.append(z - task.floor_z - jnp.reshape(r[1:], (1, -1) + (1,) * len(batch)))
    if not gaps:
        return None
    return jnp.concatenate([jnp.reshape(jnp.broadcast_to(x, x.shape[:x.ndim - len(batch)] + batch), (-1,) + batch)
                            for x in gaps])


def hit_kind(task, params, q: jax.Array, spheres: jax.Array, scene: dict) -> jax.Array:
    """The kind code (...) int32 of a collision at pose ``q``: 0 none, else the first of
    ``obstacle``, ``floor``, ``self`` (:data:`KIND_CODES`) whose clearance is negative."""
    kind = jnp.zeros(q.shape[1:], jnp.int32)
    for name, gap in reversed(list(clearances(task, params, q, spheres, scene).items())):
        kind = jnp.where(gap < 0.0, KIND_CODES[name], kind)
    return kind


def move_hit(task, params, q_from: jax.Array, q_to: jax.Array, obs_from: jax.Array, obs_to: jax.Array,
             scene: dict) -> tuple[jax.Array, jax.Array]:
    """``(hit, kind)`` (...) of the move from ``q_from`` to ``q_to`` (J, ...), checked at
    ``collision_substeps`` poses along it (the spheres moving from ``obs_from`` to ``obs_to``):
    the kind of the first flagged pose (:func:`hit_kind`). The poses are the iterations of one loop:
    unrolled, XLA on CPU copied the check (every pose's forward kinematics) into each of the step's
    three consumers of the outcome (done, pose, tool) (measured: a thesis-multistep rollout 3-4x slower)."""
    n = task.collision_substeps

    def check(k, kind):
        s = (k + 1).astype(q_to.dtype) / n  # k/n exactly as the Python float (both correctly rounded)
        obstacles = obs_to if obs_to is obs_from else \
            jnp.where(k == n - 1, obs_to, obs_from + (obs_to - obs_from) * s)
        return jnp.where(kind > 0, kind, hit_kind(task, params, q_from + (q_to - q_from) * s, obstacles, scene))

    kind = jax.lax.fori_loop(0, n, check, jnp.zeros(q_to.shape[1:], jnp.int32))
    return kind > 0, kind
