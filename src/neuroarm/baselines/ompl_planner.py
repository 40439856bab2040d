"""OMPL's RRT-Connect in joint space against a scene, executed in the task's steps (issue 17 part 8a).

    python -m neuroarm.baselines.ompl_planner SCENARIOS --arm ur5 [--time-limit 5] [--budget 30] [--json F]

One query per scenario of a scenario file (``neuroarm targets --scene``): the state space is the
arm's active joints within their limits (inactive joints stay at the start pose), the start is the
arm's start pose and the goal the scenario's ``ik_pose_rad``, the collision-free IK pose that
admitted the target (the fair, simple choice: the planner gets the same goal configuration the
scenario generator proved reachable, and its goal tree can grow from it; no IK time is counted).

Validity is our check (:mod:`neuroarm.scenes.collision`, :mod:`neuroarm.arms.links`): every link
capsule against every primitive of the scenario, floor included, and against the arm's other
links (self-collision), signed distance >= 0 (touching is allowed). Motions
are validated by :class:`StepMotionValidator` at the resolution the path is executed at: a motion
q0 -> q1 is cut into ``n = ceil(max_j |q1_j - q0_j| / max_delta)`` equal steps (no joint moves more
than ``max_delta``, the task's 5 degrees, per step) and every step's pose is checked, in one batched
call. :func:`execute` cuts the simplified path the same way, so the executed poses are exactly the
poses the planner checked; :func:`run_query` checks them once more afterwards all the same.

RRT-Connect (default range), then OMPL's ``PathSimplifier`` through ``SimpleSetup.simplifySolution``
(reduce vertices, shortcuts, B-spline smoothing, each motion validated as above). Planning time is
the wall time of ``solve`` plus that of ``simplifySolution`` per query; the time spent inside our
(Python, JAX) check is reported beside it, since a C++ checker (FCL in MoveIt) would cost less.
OMPL's random numbers are seeded per query (``ompl.util.RNG.setSeed(seed + 1 + i)`` before the
planner is built), so query i plans the same path whatever ran before it in the process.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import math
import sys
import time
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms import Arm, get_arm
from neuroarm.arms.kinematics import chain_points_jf
from neuroarm.scenes.collision import device_obstacles, link_clearance_arrays
from neuroarm.scenes.scenarios import ObstacleSet, Primitives, Scenario, as_arrays, read_scenario_file

MAX_DELTA = math.radians(5.0)  # rad per joint per step, the reach task's default
STEP_BUDGET = 30  # the scene protocols' episode length, steps
SUCCESS_M = 0.01  # within 1 cm of the target, no collision
_BUCKETS = (1, 16, 64, 256)  # batch sizes the check is compiled for (padded up; larger: chunks)


def _ompl():
    from ompl import base as ob, geometric as og, util as ou  # a baseline extra: pip install ompl

    return ob, og, ou


@partial(jax.jit, static_argnums=0)
def _clearance(arm: Arm, q: jax.Array, radius, obstacles: dict) -> jax.Array:
    """Smallest signed distance (N,) m of poses ``q`` (J, N): any link capsule (the arm's own radii
    and extensions, else ``radius``) to any obstacle of one scenario (``obstacles``:
    ``device_obstacles`` of a one-episode set, broadcast over N) or to another link of the arm
    (self-collision, :func:`neuroarm.arms.links.self_clearance`)."""
    per_kind = link_clearance_arrays(arm, q, radius, obstacles)  # kind -> (C, N) per capsule, self -> (1, N): the generator's check
    return jnp.min(jnp.stack([d.min(axis=0) for d in per_kind.values()]), axis=0)


def uniform_links(arm: Arm) -> Arm:
    """``arm`` with its own link capsules dropped (every ``link_*`` geometry field None: radii,
    extensions, offsets; no extra capsules), so each link is the capsule of a caller's single radius
    around its DH segment, as :mod:`neuroarm.scenes.generate` admits scenarios; the self-collision
    exclusions between links stay."""
    return dataclasses.replace(arm, **{f.name: None for f in dataclasses.fields(arm) if f.name.startswith("link_")},
                               extra_capsules=(), self_exclude=tuple(p for p in arm.self_exclude if p[1] < arm.n_links))


def scenario_obstacles(obstacles: ObstacleSet, i: int) -> ObstacleSet:
    """Scenario ``i`` of ``obstacles`` alone (one episode, the file's slot counts kept, so every
    scenario of a file shares one compiled check)."""
    return ObstacleSet({k: Primitives({n: a[i:i + 1] for n, a in p.params.items()}, p.mask[i:i + 1])
                        for k, p in obstacles.kinds.items()})


class SceneChecker:
    """Our collision check for one scenario, on poses of the active joints (N, A) rad.

    Counts the poses it checked (``checks``) and the wall time spent checking (``seconds``)."""

    def __init__(self, arm: Arm, obstacles: ObstacleSet, link_radius: float):
        self.arm, self.radius = arm, jnp.float32(link_radius)
        self.obstacles = device_obstacles(obstacles)
        self.active = np.asarray(arm.active_indices)
        self.base = np.asarray(arm.start_pose, np.float64)
        self.checks, self.seconds = 0, 0.0

    def full(self, qa: np.ndarray) -> np.ndarray:
        """Whole poses (N, J): the start pose with the active joints set to ``qa`` (N, A)."""
        q = np.tile(self.base, (len(qa), 1))
        q[:, self.active] = qa
        return q

    def clearance(self, qa: np.ndarray) -> np.ndarray:
        """Smallest signed distance (N,) m of poses ``qa`` (N, A) to the scenario's primitives and
    between the arm's links."""
        t0 = time.perf_counter()
        q = self.full(np.asarray(qa, np.float64).reshape(-1, len(self.active)))
        out = []
        for lo in range(0, len(q), _BUCKETS[-1]):
            chunk = q[lo:lo + _BUCKETS[-1]]
            size = next(b for b in _BUCKETS if b >= len(chunk))
            padded = np.concatenate([chunk, np.repeat(chunk[:1], size - len(chunk), 0)])
            d = _clearance(self.arm, jnp.asarray(padded.T, jnp.float32), self.radius, self.obstacles)
            out.append(np.asarray(d, np.float64)[:len(chunk)])
        self.checks += len(q)
        self.seconds += time.perf_counter() - t0
        return np.concatenate(out)

    def warm_up(self) -> None:
        """Compile the check for every batch size before anything is timed."""
        for b in _BUCKETS:
            self.clearance(np.tile(self.base[self.active], (b, 1)))
        self.checks, self.seconds = 0, 0.0


def substeps(q0: np.ndarray, q1: np.ndarray, max_delta: float = MAX_DELTA) -> np.ndarray:
    """The poses (n, A) after each of the n = ceil(max |q1 - q0| / max_delta) equal steps from
    ``q0`` to ``q1`` (q1 last; q0 not included); no joint moves more than ``max_delta``."""
    q0, q1 = np.asarray(q0, np.float64), np.asarray(q1, np.float64)
    span = float(np.max(np.abs(q1 - q0), initial=0.0))
    n = max(1, math.ceil(span / max_delta - 1e-9))
    k = np.arange(1, n + 1)[:, None] / n
    return q0 + k * (q1 - q0)


def execute(vertices: np.ndarray, max_delta: float = MAX_DELTA) -> np.ndarray:
    """Executed poses (S + 1, A) of a path through ``vertices`` (V, A), the first pose included:
    each segment cut by :func:`substeps`."""
    out = [np.asarray(vertices[:1], np.float64)]
    for a, b in zip(vertices[:-1], vertices[1:]):
        out.append(substeps(a, b, max_delta))
    return np.concatenate(out)


def _state_values(state, n: int) -> np.ndarray:
    return np.array([state[j] for j in range(n)], np.float64)


def _motion_validator_class():
    ob, _, _ = _ompl()

    class StepMotionValidator(ob.MotionValidator):
        """A motion is valid when every pose of its :func:`substeps` is (the start is assumed valid,
        as OMPL's own validators assume)."""

        def __init__(self, si, checker: SceneChecker, max_delta: float):
            super().__init__(si)
            self.checker, self.max_delta, self.n = checker, max_delta, len(checker.active)

        def checkMotion(self, s1, s2, *rest):  # noqa: N802 (OMPL's name)
            q = substeps(_state_values(s1, self.n), _state_values(s2, self.n), self.max_delta)
            return bool(np.all(self.checker.clearance(q) >= 0.0))

    return StepMotionValidator


@dataclasses.dataclass(frozen=True)
class Plan:
    """One query's outcome: ``vertices`` (V, A) rad of the simplified path (empty when unsolved)."""

    solved: bool
    vertices: np.ndarray
    raw_vertices: int
    solve_s: float
    simplify_s: float
    checks: int
    check_s: float

    @property
    def planning_s(self) -> float:
        return self.solve_s + self.simplify_s


def plan(checker: SceneChecker, start: np.ndarray, goal: np.ndarray, time_limit: float, seed: int,
         max_delta: float = MAX_DELTA) -> Plan:
    """RRT-Connect from ``start`` to ``goal`` (A,) rad within ``time_limit`` s, simplified (module
    docstring); OMPL's RNG seeded with ``seed`` (> 0) first."""
    ob, og, ou = _ompl()
    ou.setLogLevel(ou.LOG_NONE)  # setSeed after the first query logs an error; reseeding still works
    ou.RNG.setSeed(int(seed))
    arm, idx = checker.arm, checker.active
    space = ob.RealVectorStateSpace(len(idx))
    bounds = ob.RealVectorBounds(len(idx))
    for k, j in enumerate(idx):
        bounds.setLow(k, float(arm.lower[j]))
        bounds.setHigh(k, float(arm.upper[j]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    n = len(idx)
    ss.setStateValidityChecker(lambda s: bool(checker.clearance(_state_values(s, n)[None])[0] >= 0.0))
    si = ss.getSpaceInformation()
    validator = _motion_validator_class()(si, checker, max_delta)
    si.setMotionValidator(validator)
    a, b = space.allocState(), space.allocState()
    for k in range(n):
        a[k], b[k] = float(start[k]), float(goal[k])
    ss.setStartAndGoalStates(a, b)
    ss.setPlanner(og.RRTConnect(si))
    checker.checks, checker.seconds = 0, 0.0
    t0 = time.perf_counter()
    ss.solve(float(time_limit))
    t1 = time.perf_counter()
    solved = bool(ss.haveExactSolutionPath())
    raw, vertices = 0, np.zeros((0, n))
    if solved:
        raw = ss.getSolutionPath().getStateCount()
        ss.simplifySolution()
        path = ss.getSolutionPath()
        vertices = np.array([_state_values(path.getState(i), n) for i in range(path.getStateCount())])
    t2 = time.perf_counter()
    out = Plan(solved, vertices, raw, t1 - t0, t2 - t1 if solved else 0.0, checker.checks, checker.seconds)
    del ss, si, validator, space, a, b
    gc.collect()  # free OMPL's objects now (nanobind reports the ones alive at exit as leaks)
    return out


def tool_points(arm: Arm, q: np.ndarray) -> np.ndarray:
    """Tool points (N, 3) m of whole poses ``q`` (N, J)."""
    pts = chain_points_jf(arm, jnp.asarray(np.asarray(q).T, jnp.float32))
    return np.asarray(pts[-1], np.float64).T


def measure(arm: Arm, checker: SceneChecker, poses_a: np.ndarray, target: np.ndarray) -> dict:
    """Final distance, tool and joint path lengths, steps and the re-checked clearance of the
    executed active-joint poses ``poses_a`` (S + 1, A)."""
    tool = tool_points(arm, checker.full(poses_a))
    gaps = checker.clearance(poses_a)
    return {"final_distance_m": float(np.linalg.norm(tool[-1] - target)),
            "tool_path_m": float(np.linalg.norm(np.diff(tool, axis=0), axis=1).sum()),
            "joint_path_rad": float(np.linalg.norm(np.diff(poses_a, axis=0), axis=1).sum()),
            "steps": len(poses_a) - 1, "min_clearance_m": float(gaps.min()), "collided": bool(gaps.min() < 0.0)}


def run_query(arm: Arm, checker: SceneChecker, scenario: Scenario, time_limit: float, seed: int,
              budget: int = STEP_BUDGET, max_delta: float = MAX_DELTA) -> dict:
    """Plan, execute and measure one scenario: the whole executed path (``unlimited``) and its
    first ``budget`` steps (``budget``), each with ``success`` (within 1 cm, no collision)."""
    idx = checker.active
    lo, hi = np.asarray(arm.lower)[idx], np.asarray(arm.upper)[idx]
    start = np.asarray(arm.start_pose, np.float64)[idx]
    # the file's IK pose is float32 rounded: -pi can read as -3.1415927410, just outside the limit
    goal = np.clip(np.asarray(scenario.ik_pose_rad, np.float64)[idx], lo, hi)
    target = np.asarray(scenario.target, np.float64)
    ends = checker.clearance(np.stack([start, goal]))
    p = plan(checker, start, goal, time_limit, seed, max_delta)
    row = {"solved": p.solved, "start_clearance_m": float(ends[0]), "goal_clearance_m": float(ends[1]), "planning_s": p.planning_s, "solve_s": p.solve_s, "simplify_s": p.simplify_s,
           "checks": p.checks, "check_s": p.check_s, "raw_vertices": p.raw_vertices, "vertices": len(p.vertices)}
    poses = execute(p.vertices, max_delta) if p.solved else start[None]
    for name, part in (("unlimited", poses), ("budget", poses[:budget + 1])):
        m = measure(arm, checker, part, target)
        row[name] = {**m, "success": bool(m["final_distance_m"] < SUCCESS_M and not m["collided"])}
    row["goal_tool_error_m"] = float(np.linalg.norm(tool_points(arm, checker.full(poses[-1:]))[0]
                                                    - tool_points(arm, checker.full(goal[None]))[0]))
    row["max_step_rad"] = float(np.abs(np.diff(poses, axis=0)).max(initial=0.0))
    return row


def plan_scenarios(path, arm: Arm | None = None, time_limit: float = 5.0, seed: int = 0, budget: int = STEP_BUDGET,
                   limit: int | None = None, max_delta: float = MAX_DELTA,
                   uniform_radius: bool = False) -> tuple[list[dict], dict]:
    """One query per scenario of the scenario file ``path`` (the first ``limit``): the rows of
    :func:`run_query` and their :func:`summary`. ``uniform_radius``: every link a capsule of the
    file's ``link_radius`` (as the scenario generator checks), not the arm's own capsules."""
    header, scenarios = read_scenario_file(path)
    arm = arm if arm is not None else get_arm(header.arm)
    if uniform_radius:
        arm = uniform_links(arm)
    scenarios = scenarios[:limit] if limit else scenarios
    _, obstacles = as_arrays(scenarios)
    rows = []
    for i, sc in enumerate(scenarios):
        checker = SceneChecker(arm, scenario_obstacles(obstacles, i), header.link_radius)
        if i == 0:
            checker.warm_up()
        rows.append(run_query(arm, checker, sc, time_limit, seed + 1 + i, budget, max_delta))
    return rows, summary(rows, budget)


def summary(rows: list[dict], budget: int = STEP_BUDGET) -> dict:
    """Rates and means over queries: success (unlimited and within ``budget`` steps), planning
    time per query, tool/joint path lengths and steps of the solved queries."""
    solved = [r for r in rows if r["solved"]]
    mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
    t = np.array([r["planning_s"] for r in rows])
    return {"n": len(rows), "solved": len(solved), "budget_steps": budget,
            "start_invalid": sum(r["start_clearance_m"] < 0 for r in rows),
            "goal_invalid": sum(r["goal_clearance_m"] < 0 for r in rows),
            "success_rate": mean([r["unlimited"]["success"] for r in rows]),
            "success_rate_budget": mean([r["budget"]["success"] for r in rows]),
            "fits_budget": mean([r["unlimited"]["steps"] <= budget for r in solved]),
            "collisions": int(sum(r["unlimited"]["collided"] for r in rows)),
            "planning_s_mean": float(t.mean()), "planning_s_median": float(np.median(t)),
            "planning_s_max": float(t.max()), "check_share": float(sum(r["check_s"] for r in rows) / max(t.sum(), 1e-12)),
            "tool_path_m_mean": mean([r["unlimited"]["tool_path_m"] for r in solved]),
            "joint_path_rad_mean": mean([r["unlimited"]["joint_path_rad"] for r in solved]),
            "steps_mean": mean([r["unlimited"]["steps"] for r in solved]),
            "steps_max": int(max([r["unlimited"]["steps"] for r in solved], default=0)),
            "final_distance_m_median": float(np.median([r["unlimited"]["final_distance_m"] for r in rows]))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m neuroarm.baselines.ompl_planner", description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", help="scenario file (neuroarm targets --scene ... --out F)")
    ap.add_argument("--arm", default=None, help="arm preset or file (default: the file's arm)")
    ap.add_argument("--time-limit", type=float, default=5.0, help="seconds per query for RRT-Connect")
    ap.add_argument("--seed", type=int, default=0, help="OMPL seed base (query i uses seed + 1 + i)")
    ap.add_argument("--budget", type=int, default=STEP_BUDGET, help="steps an episode may take")
    ap.add_argument("--n", type=int, default=None, help="only the first N scenarios")
    ap.add_argument("--json", default=None, help="write rows and summary to this file")
    ap.add_argument("--uniform-radius", action="store_true",
                    help="every link a capsule of the file's link_radius (as the generator checks), not the arm's own")
    args = ap.parse_args(argv)
    rows, summ = plan_scenarios(args.scenarios, get_arm(args.arm) if args.arm else None, args.time_limit,
                                args.seed, args.budget, args.n, uniform_radius=args.uniform_radius)
    print(json.dumps(summ, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"summary": summ, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
