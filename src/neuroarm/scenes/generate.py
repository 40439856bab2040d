"""Drawing scenarios from a scene: seeded, with the rejection rules of docs/scenes.md.

Each scenario draws its target uniformly in one of the scene's target regions (each region
equally likely) and the obstacles of every ``random`` rule along the segment from the start
pose's tool point to that target. A draw is admitted when

1. no link of the arm's start pose comes within ``start_clearance`` of any primitive (a
   primitive that swallows the start pose would end every episode at step 0);
2. the target lies at least ``target_clearance`` outside every primitive;
3. the numerical IK (:func:`neuroarm.baselines.ik.ik_restarts`, damped least squares on the tool
   position from the start pose and ``ik_restarts - 1`` random poses) finds a pose within ``POS_TOL`` of the target
   whose links all have non-negative signed distance to every primitive and to each other (the
   one nearest the start pose is kept as ``ik_pose_rad``).

Links are the arm's own collision capsules, or capsules of the scene's ``link_radius`` for an arm
without them (:mod:`neuroarm.scenes.collision`): the task's link model.

A rejected scenario is drawn again, up to ``max_tries`` times. Scenario i draws from its own
``numpy.random.default_rng([seed, i])``: its target, its obstacles and its IK's random restart
poses, new ones with every draw (so a scenario does not depend on n or on the other scenarios'
rejections, and the mix rule 3 admits is the same for every seed, up to sampling noise: until
2026-12-17 one set of restart poses drawn from ``seed`` served every candidate, and the admitted mix
moved with the seed, e.g. 54 % against 44 % of the UR5's table-boxes test scenarios with a single
random box for seeds 2000 and 7919; :data:`GENERATOR` 1). The float32 solve is deterministic: the
same scene, arm, n and seed give the same scenarios (byte-identical files, headed by
:func:`drawn_header`).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from neuroarm.arms import Arm
from neuroarm.arms.kinematics import tool_position
from neuroarm.baselines.ik import POS_TOL, ik_restarts
from neuroarm.errors import UserError
from neuroarm.scenes.collision import link_clearances, point_clearance, pose_clearance
from neuroarm.scenes.mount import in_arm_frame
from neuroarm.scenes.scenarios import KINDS, Scenario, obstacle_set, scene_digest
from neuroarm.scenes.schema import Scene, canonical, rpy_to_quat

CHUNK = 256  # scenarios per IK batch: one compiled shape for every round
# the admission rules' version, written into scenario headers: 2 since each draw has its own IK
# restarts (a file without it was drawn with one shared set: a seed-dependent mix)
GENERATOR = 2


def drawn_header(scene: Scene, arm: Arm, seed: int) -> dict:
    """The scenario-file header of what :func:`generate_scenarios` draws from ``scene`` for ``arm``
    with ``seed`` (:func:`neuroarm.scenes.scenarios.write_scenarios` adds the format and n)."""
    return {"scene": scene.name, "arm": arm.name, "seed": seed, "link_radius": scene.link_radius,
            "scene_sha256": scene_digest(scene), "generator": GENERATOR}


def chunk_size(n: int) -> int:
    """Candidates per IK batch for ``n`` scenarios: a power of two from 8 to CHUNK, so that runs of
    similar size share compiled programs."""
    return min(CHUNK, max(8, 1 << max(n - 1, 0).bit_length()))


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def draw_target(rng: np.random.Generator, scene: Scene) -> np.ndarray:
    """A point (3,) uniform in one of the scene's target regions (chosen uniformly)."""
    region = scene.target.regions[int(rng.integers(len(scene.target.regions)))]
    local = rng.uniform(-1.0, 1.0, 3) * np.asarray(region.halves())
    return np.asarray(region.centre) + quat_matrix(region.quaternion()) @ local


def _across(rng: np.random.Generator, line: np.ndarray, lateral: float) -> np.ndarray:
    """An offset uniform in the disc of radius ``lateral`` perpendicular to ``line``."""
    u = line / max(np.linalg.norm(line), 1e-12)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    phi, rad = rng.uniform(0.0, 2 * math.pi), lateral * math.sqrt(rng.uniform())
    return rad * (math.cos(phi) * e1 + math.sin(phi) * e2)


def draw_obstacles(rng: np.random.Generator, scene: Scene, tool0: np.ndarray, target: np.ndarray) -> list[dict]:
    """The random obstacles of one scenario (canonical parameters), rule by rule."""
    out = []
    line = target - tool0
    f = lambda v: [float(x) for x in v]  # noqa: E731
    for rule in scene.random:
        for _ in range(int(rng.integers(rule.count[0], rule.count[1] + 1))):
            centre = tool0 + rng.uniform(*rule.along) * line + _across(rng, line, rule.lateral)
            if rule.kind == "box":
                half = rng.uniform(rule.size_min, rule.size_max) / 2
                yaw = math.radians(rng.uniform(*rule.yaw_deg))
                out.append({"kind": "box", "centre": f(centre), "half_extents": f(half),
                            "quat_wxyz": f(rpy_to_quat((0.0, 0.0, yaw)))})
            elif rule.kind == "sphere":
                out.append({"kind": "sphere", "centre": f(centre), "radius": float(rng.uniform(*rule.radius))})
            else:
                radius, length = float(rng.uniform(*rule.radius)), float(rng.uniform(*rule.length))
                axis = np.asarray(rule.axis) / np.linalg.norm(rule.axis)
                if rule.kind == "cylinder":
                    out.append({"kind": "cylinder", "centre": f(centre), "axis": f(axis), "radius": radius,
                                "half_length": length / 2})
                else:
                    out.append({"kind": "capsule", "p0": f(centre - axis * length / 2),
                                "p1": f(centre + axis * length / 2), "radius": radius})
    return out


def slots(scene: Scene) -> dict[str, int]:
    """The most obstacles of each kind a scenario of ``scene`` can have (static + random)."""
    out = {k: sum(p.kind == k for p in scene.static) for k in KINDS}
    for rule in scene.random:
        out[rule.kind] += rule.count[1]
    return out


def check_static(scene: Scene, arm: Arm, chunk: int = 1) -> None:
    """A UserError naming the first static primitive within ``start_clearance`` of the start pose
    (each primitive alone in one episode, padded to the shape :func:`admit` compiles)."""
    if not scene.static:
        return
    rows = [[canonical(p)] for p in scene.static]
    e = chunk * (scene.ik_restarts + 1)
    q = np.tile(np.asarray(arm.start_pose, np.float64), (max(e, len(rows)), 1))
    gaps = pose_clearance(arm, q, obstacle_set(rows + [[]] * (len(q) - len(rows)), slots(scene)), scene.link_radius,
                          with_self=False)
    for i, p in enumerate(scene.static):
        if gaps[i] < scene.start_clearance:
            raise UserError(f"{scene.name}: static[{i}] ({p.kind}) is {gaps[i]:.4f} m from the start pose of arm "
                            f"{arm.name!r} (link radius {scene.link_radius} m), needs >= {scene.start_clearance} m: "
                            f"it swallows the start pose")


def admit(scene: Scene, arm: Arm, targets: np.ndarray, obstacles: list[list[dict]], ik_starts: np.ndarray,
          chunk: int = CHUNK):
    """Rules 1-3 of the module docstring for up to ``chunk`` candidates, padded to ``chunk`` (one
    compiled shape), each with its own IK restart poses ``ik_starts`` (E, ik_restarts, J): (why (E,)
    int: 0 admitted, else the first rule it fails (1, 2, 3), IK poses (E, J) rad)."""
    e, size, r = len(targets), slots(scene), scene.ik_restarts
    pad = chunk - e
    targets = np.concatenate([targets, np.repeat(targets[:1], pad, 0)])
    ik_starts = np.concatenate([ik_starts, np.repeat(ik_starts[:1], pad, 0)])
    obstacles = obstacles + [obstacles[0]] * pad
    target_ok = point_clearance(targets, obstacle_set(obstacles, size)) >= scene.target_clearance
    start = np.asarray(arm.start_pose, np.float64)
    # rule 3 asks for a position only: the position-only residual is 1.7x (UR5) to 8x (Panda) faster
    qs, pe, _ = ik_restarts(arm, targets, q0=start, restarts=r, position_only=True, starts=ik_starts)
    # one clearance call: each candidate's start pose, then its r IK poses
    poses = np.concatenate([np.tile(start, (chunk, 1)), qs.reshape(-1, arm.n_joints)])
    reps = obstacle_set(obstacles + [o for o in obstacles for _ in range(r)], size)
    per_kind = link_clearances(arm, poses, reps, scene.link_radius)
    gaps = np.min(np.stack([v.min(axis=0) for k, v in per_kind.items() if k != "self"]), axis=0)
    start_ok = gaps[:chunk] >= scene.start_clearance  # rule 1 is about primitives
    clear = np.minimum(gaps, per_kind["self"][0])[chunk:].reshape(chunk, r)
    free = (pe < POS_TOL) & (clear >= 0.0)
    near = np.where(free, np.linalg.norm(qs - start, axis=-1), np.inf)
    pick = np.argmin(near, axis=1)
    why = np.select([~start_ok, ~target_ok, ~free.any(axis=1)], [1, 2, 3], 0)
    return why[:e], qs[np.arange(chunk), pick][:e]


def generate_scenarios(scene: Scene, arm: Arm, n: int, seed: int) -> tuple[list[Scenario], int]:
    """``n`` admitted scenarios of ``scene`` for ``arm`` from ``seed`` (module docstring), and
    how many draws that took (``n`` where none was rejected). The scenarios are in the arm's base
    frame: a scene that places the arm elsewhere (``bases``) is moved into it first
    (:func:`neuroarm.scenes.mount.in_arm_frame`)."""
    scene = in_arm_frame(scene, arm.name)
    chunk = chunk_size(n)
    check_static(scene, arm, chunk)
    rngs = [np.random.default_rng([seed, i]) for i in range(n)]  # scenario i's draws: its own stream
    static = [canonical(p) for p in scene.static]
    tool0 = np.asarray(tool_position(arm, jnp.asarray(arm.start_pose, jnp.float32)), np.float64)
    found: list[Scenario | None] = [None] * n
    todo, draws, failed = list(range(n)), 0, np.zeros(4, int)
    for _ in range(scene.max_tries):
        still, draws = [], draws + len(todo)
        for lo in range(0, len(todo), chunk):
            idx = todo[lo:lo + chunk]
            targets = np.array([draw_target(rngs[i], scene) for i in idx])
            extra = [draw_obstacles(rngs[i], scene, tool0, t) for i, t in zip(idx, targets)]
            starts = np.array([rngs[i].uniform(arm.lower, arm.upper, (scene.ik_restarts, arm.n_joints)) for i in idx])
            why, poses = admit(scene, arm, targets, [static + x for x in extra], starts, chunk)
            failed += np.bincount(why, minlength=4)
            for j, i in enumerate(idx):
                if why[j] == 0:
                    found[i] = Scenario.model_validate({"target": [float(x) for x in targets[j]],
                                                        "obstacles": static + extra[j],
                                                        "ik_pose_rad": [float(x) for x in poses[j]]})
                else:
                    still.append(i)
        todo = still
        if not todo:
            return found, draws  # type: ignore[return-value]
    raise UserError(f"{scene.name}: {len(todo)} of {n} scenarios found no kept draw for arm {arm.name!r} in max_tries = "
                    f"{scene.max_tries}; of {failed[1:].sum()} rejected draws {failed[1]} hit the start pose, {failed[2]} had "
                    f"the target inside a primitive, {failed[3]} had no collision-free IK pose (out of reach or blocked); "
                    f"move the target regions or shrink the random obstacles")

