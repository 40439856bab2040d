"""Measurements of ``reproduce beyond`` over its finished runs, one function per part: networks
and baselines on the same scenarios through the same task step (tracking, moving obstacles,
noise, locked joints, other arms, MuJoCo replay); :func:`cached` keeps each part's figures in
``DIR/evals/<part>.json``."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms import get_arm
from neuroarm.baselines.controllers import IKController, PathPlanner, PotentialField
from neuroarm.baselines.ik import solve_ik
from neuroarm.baselines.resolving_ik import ResolvingIK
from neuroarm.beyond.dynamics import replay_mujoco, replay_policy
from neuroarm.evaluate import World, policy_trace, rollout, rollout_trace
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.experiments.protocols import TEST_SEED, WORLDS, get_protocol
from neuroarm.reproduce.beyond.plan import (
    ACTUATION_LEVELS_DEG,
    GOAL_SCENARIO_SEED,
    REACHED_M,
    SENSOR_LEVELS_CM,
    names,
)
from neuroarm.reproduce.spec import run_dir
from neuroarm.reproduce.stats import mean_std
from neuroarm.tasks.worlds import locked_joint


# a part whose figures changed shape: a cache written before (without this "format") is measured again
PART_FORMATS = {"moving_obstacles": 2}


def _cache_path(out: Path, part: str) -> Path:
    return out / "evals" / f"{part}.json"


def _cache(out: Path, part: str) -> dict | None:
    """The figures ``DIR/evals/<part>.json`` holds, None if missing or of an older format."""
    path = _cache_path(out, part)
    if not path.is_file():
        return None
    res = json.loads(path.read_text())
    fmt = PART_FORMATS.get(part)
    return res if fmt is None or res.get("format") == fmt else None


def is_cached(out: Path, part: str) -> bool:
    return _cache(out, part) is not None


def cached(out: Path, part: str, compute) -> dict:
    """``compute()`` once per reproduction directory: ``DIR/evals/<part>.json``."""
    res = _cache(out, part)
    if res is not None:
        return res
    if sys.stderr.isatty():  # the evolution's progress bar has ended; say what the wait is for
        print(f"beyond: measuring {part.replace('_', ' ')} ...", file=sys.stderr, flush=True)
    fmt = PART_FORMATS.get(part)
    res = compute() if fmt is None else {"format": fmt, **compute()}
    path = _cache_path(out, part)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, (json.dumps(res, indent=2) + "\n").encode())
    return res


def delta_task(task):
    """The baselines' task: the same world in joint-delta mode (the IK and potential-field
    controllers output joint deltas), without the networks' Cartesian residual and safety filter
    (and the residual base's turn toward a scene's approach direction, which only that base follows)."""
    return dataclasses.replace(task, mode="delta", residual=False, safety_margin=0.0, approach=None)


def filtered_planner_task(task):
    """The path planner's task behind the networks' safety filter: the same world and filter
    (margin, barrier on where the spheres will be, hold or escape step) in joint-delta mode (without
    the residual base's turn toward a scene's approach direction: the planner's joint deltas are its own)."""
    return dataclasses.replace(task, mode="delta", residual=False, approach=None)


@dataclasses.dataclass(frozen=True)
class ZeroNetwork:
    """The networks' controller with the network's output zeroed: no residual displacement and
    no stop, so a Cartesian residual task executes its base step alone, behind its safety filter.
    The same as a network with every weight 0 (sigmoid outputs 0.5 are a zero displacement and a
    stop value not above the threshold)."""

    def __call__(self, task, state) -> jax.Array:
        return jnp.zeros((task.action_size,) + state.done.shape, jnp.float32)


def load_net(run: Path):
    """``(task, controller, params)`` of a finished run's network."""
    _, task, controller, params = controller_from_run(run)
    return task, controller, params


def _rates(ep) -> dict:
    """Per-episode outcome of a (1, E) Episodes: reached within 2 cm without collision, collided, distances."""
    d, hit = np.asarray(ep.final_distance[0]), np.asarray(ep.collided[0])
    return {"reached_no_collision": float(((d <= REACHED_M) & ~hit).mean()), "collided": float(hit.mean()),
            "mean_distance_m": float(d.mean()), "median_distance_m": float(np.median(d)),
            "tracking_error_m": float(np.asarray(ep.tracking_error[0]).mean()), "held_episodes": int((np.asarray(ep.held[0]) > 0).sum()),
            "path_length_m": float(np.asarray(ep.path_length[0]).mean()), "n": int(d.size)}


def evaluate_net(run: Path, targets, obstacles=None, world=None, key=None, task_change: dict | None = None) -> dict:
    """:func:`_rates` of a run's network on the given scenarios (``task_change``: task fields to override, e.g. noise).

    With ``task_change`` the task's numbers are a traced argument (:meth:`ReachTask.split`), so the
    noise levels of one kind share one compilation instead of one each (measured on the quick
    beyond runs: the noise part 65 s -> 42-48 s; mean distances within 3.7e-9 m, one float32 ulp)."""
    task, controller, params = load_net(run)
    tgt = jnp.asarray(targets, jnp.float32)
    if not task_change:
        return _rates(rollout(task, controller, params, tgt, obstacles, None, world, key))
    structure, numbers = dataclasses.replace(task, **task_change).split()
    return _rates(rollout(structure, controller, params, tgt, obstacles, None, world, key, numbers))


def evaluate_policy(task, policy, targets, obstacles=None, world=None, key=None) -> dict:
    ep, _ = policy_trace(task, policy, jnp.asarray(targets, jnp.float32), obstacles, None, world, key)
    return _rates(ep)


def over_runs(rows: list[dict]) -> dict:
    """Mean ± std over runs of every figure of :func:`_rates`."""
    return {k: mean_std([r[k] for r in rows]) for k in rows[0]}


def tracking(out: Path, runs: int) -> dict:
    """Part 1: mean distance over the second half, networks vs the analytical IK re-solving every step."""
    p = get_protocol("beyond-tracking")
    targets = p.test_targets()
    _, world = p.world_for(targets, TEST_SEED + 2)
    nets = [evaluate_net(run_dir(out, n), targets, world=world) for n in names("track", runs)]
    ik = evaluate_policy(delta_task(p.make_task()), IKController(), targets, world=world)
    task, controller, params = load_net(run_dir(out, "track-0"))
    _, tr_net = rollout_trace(task, controller, params, jnp.asarray(targets, jnp.float32), None, None, world)
    _, tr_ik = policy_trace(delta_task(p.make_task()), IKController(), jnp.asarray(targets, jnp.float32), None, None, world)
    curve = lambda tr: np.linalg.norm(np.asarray(tr.tools - tr.targets)[:, 0], axis=-1).mean(axis=1).tolist()  # noqa: E731
    return {"nets": over_runs(nets), "per_run": nets, "ik": ik, "speed_m_s": 0.10, "n_scenarios": len(targets),
            "curve_net": curve(tr_net), "curve_ik": curve(tr_ik)}


def sphere_scenarios(protocol, seed: int, n_spheres=None, n_moving=None):
    """Targets, spheres (E, K, 4) and their World for the protocol's test targets, drawn with ``seed``."""
    targets = protocol.test_targets()
    obstacles, world = WORLDS["moving-spheres"](protocol, np.random.default_rng(seed), targets, get_arm(protocol.arm),
                                                protocol.start, n_spheres=n_spheres, n_moving=n_moving)
    return targets, obstacles, world


# the controllers of part 2, named by what does the work (the networks act on a base step behind the filter)
MOVING_OBSTACLE_ROWS = {"nets": "network + base step + filter", "base_filter": "base step + filter (network zeroed)",
                        "planner_filter": "planner + filter", "planner": "planner alone"}


def moving_obstacles(out: Path, runs: int) -> dict:
    """Part 2: the protocol's test set (1-3 spheres, some moving) and two moving spheres per episode;
    the networks (residual on the cylindrical base step, behind the safety filter), the same with the
    network zeroed, and the potential-field path planner (re-planning every step) with and without
    the networks' safety filter (:data:`MOVING_OBSTACLE_ROWS`)."""
    p = get_protocol("beyond-moving-obstacles")
    task, res = p.make_task(), {}
    for label, seed, kw in (("mixed", TEST_SEED + 2, {}), ("two_moving", GOAL_SCENARIO_SEED, dict(n_spheres=2, n_moving=2))):
        targets, obstacles, world = sphere_scenarios(p, seed, **kw)
        nets = [evaluate_net(run_dir(out, n), targets, obstacles, world) for n in names("mobs", runs)]
        res[label] = {"names": dict(MOVING_OBSTACLE_ROWS), "nets": over_runs(nets), "per_run": nets,
                      "base_filter": evaluate_policy(task, ZeroNetwork(), targets, obstacles, world),
                      "planner_filter": evaluate_policy(filtered_planner_task(task), PathPlanner(), targets, obstacles, world),
                      "planner": evaluate_policy(delta_task(task), PathPlanner(), targets, obstacles, world),
                      "n_scenarios": len(targets)}
    return res


def _noise_change(kind: str, level: float) -> dict:
    return {"sensor_noise": level / 100.0, "actuation_noise": 0.0} if kind == "sensor" else \
        {"sensor_noise": 0.0, "actuation_noise": float(np.radians(level))}


def noise(out: Path, runs: int) -> dict:
    """Part 3: final distance vs noise level (sensor noise in cm, actuation noise in degrees) for
    networks evolved with and without noise, the analytical IK and the potential field."""
    p = get_protocol("beyond-noise")
    targets = p.test_targets()
    key = jax.random.PRNGKey(TEST_SEED + 3)
    curves: dict = {}
    for kind, levels in (("sensor", SENSOR_LEVELS_CM), ("actuation", ACTUATION_LEVELS_DEG)):
        rows = {"levels": list(levels), "noisy": [], "clean": [], "ik": [], "pf": []}
        for level in levels:
            change = _noise_change(kind, level)
            for setting in ("noisy", "clean"):
                per = [evaluate_net(run_dir(out, n), targets, key=key, task_change=change)["mean_distance_m"]
                       for n in names(setting, runs)]
                rows[setting].append(mean_std(per))
            base = dataclasses.replace(delta_task(p.make_task()), **change)
            rows["ik"].append(evaluate_policy(base, IKController(), targets, key=key)["mean_distance_m"])
            rows["pf"].append(evaluate_policy(base, PotentialField(), targets, key=key)["mean_distance_m"])
        curves[kind] = rows
    return curves


def failures(out: Path, runs: int) -> dict:
    """Part 4: each joint locked in turn on the thesis arm's test targets: the failure-trained
    networks (told which joint is locked), the thesis-style networks (trained intact), and the best
    distance reachable with that joint locked at its start angle (numerical IK, 16 restarts)."""
    p = get_protocol("beyond-failures")
    arm, targets = get_arm(p.arm), p.test_targets()
    rows = []
    for j in [None, *range(arm.n_joints)]:
        free = np.ones((len(targets), arm.n_joints), bool) if j is None else locked_joint(len(targets), arm.n_joints, j)
        world = World(free=jnp.asarray(free))
        fail = [evaluate_net(run_dir(out, n), targets, world=world)["mean_distance_m"] for n in names("fail", runs)]
        thesis = [evaluate_net(run_dir(out, n), targets, world=world)["mean_distance_m"] for n in names("thesis", runs)]
        _, err, _ = solve_ik(arm, targets, q0=np.asarray(p.start), locked=() if j is None else (j,))
        rows.append({"joint": None if j is None else j + 1, "fail": mean_std(fail), "thesis": mean_std(thesis),
                     "best_reachable_m": float(np.mean(err)), "best_reachable_median_m": float(np.median(err))})
    return {"rows": rows, "n_targets": len(targets)}


def other_arms(out: Path, runs: int) -> dict:
    """Part 6: arm-reach networks on PUMA 560 and UR5 beside the re-solving numerical IK."""
    p = get_protocol("arm-reach")
    res = {}
    for setting, arm_name in (("puma", "puma560"), ("ur5", "ur5")):
        arm = get_arm(arm_name)
        targets = p.test_targets(arm)
        nets = [evaluate_net(run_dir(out, n), targets) for n in names(setting, runs)]
        ik = evaluate_policy(p.make_task(arm), ResolvingIK(), targets)
        res[arm_name] = {"nets": over_runs(nets), "per_run": nets, "ik": ik, "n_targets": len(targets),
                         "source": arm.source}
    return res


def dynamics(out: Path, runs: int, n_targets: int = 200) -> dict:
    """Part 5: networks of the fixed-world settings (noise off) and the baselines replayed in MuJoCo
    (:mod:`neuroarm.beyond.dynamics`) on the first ``n_targets`` test targets of their protocol."""

    def row(r: dict) -> dict:
        return {"mujoco_m": r["mean_final_distance"], "kinematic_m": r["mean_final_distance_kinematic"]}

    reach, ar = get_protocol("beyond-noise-free"), get_protocol("arm-reach")
    sets = {"clean": reach.test_targets()[:n_targets], "noisy": reach.test_targets()[:n_targets],
            "puma": ar.test_targets(get_arm("puma560"))[:n_targets], "ur5": ar.test_targets(get_arm("ur5"))[:n_targets]}
    res = {}
    for setting, targets in sets.items():
        per = []
        for n in names(setting, runs):
            task, controller, params = load_net(run_dir(out, n))
            task = dataclasses.replace(task, sensor_noise=0.0, actuation_noise=0.0)
            per.append(row(replay_mujoco(task, controller, params, targets)))
        res[setting] = {k: mean_std([r[k] for r in per]) for k in per[0]}
    res["ik"] = row(replay_policy(delta_task(reach.make_task()), IKController(), sets["clean"]))
    for setting, arm_name in (("puma", "puma560"), ("ur5", "ur5")):
        res[f"ik-{setting}"] = row(replay_policy(ar.make_task(get_arm(arm_name)), ResolvingIK(), sets[setting]))
    return res


def measure_part(out: str | Path, part: str, runs: int) -> dict:
    """:func:`cached` figures of one part of :data:`PARTS` (a job of :mod:`neuroarm.reproduce.parallel`)."""
    out = Path(out)
    return cached(out, part, lambda: PARTS[part](out, runs))


PARTS = {"tracking": tracking, "moving_obstacles": moving_obstacles, "noise": noise, "failures": failures,
         "other_arms": other_arms, "dynamics": dynamics}  # in the order they are measured
