"""Measurements of ``reproduce scenes``: per (arm, scene), the networks and every baseline of issue
17 part 8 on the identical test scenarios, each row named by what does the work (:data:`ROWS`).

Every controller but OMPL runs through the same task step (the scene-reach task of the run: the
arm's own collision capsules, the scenario's primitives, floor and self-collision) on the same
:class:`~neuroarm.evaluate.World`; OMPL RRT-Connect (:mod:`neuroarm.baselines.ompl_planner`) plans
with the same arm's capsules against the same primitives, its simplified path executed in the same
±5° steps, on the first ``ompl_n`` test scenarios. Each (arm, scene)'s figures are cached in
``DIR/evals/<arm>-<scene>.json`` (:func:`cached`), so a killed reproduction redoes nothing finished.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from neuroarm.arms import Arm
from neuroarm.atomic import atomic_write_bytes
from neuroarm.baselines.controllers import PotentialField
from neuroarm.baselines.ompl_planner import plan_scenarios
from neuroarm.baselines.resolving_ik import ResolvingIK
from neuroarm.evaluate import policy_trace, rollout_trace
from neuroarm.evaluate.clearance import trace_clearances
from neuroarm.evaluate.metrics import episode_metrics
from neuroarm.experiments.protocol_table import PROTOCOL_SPECS
from neuroarm.experiments.scene_setup import SceneSplit, file_split
from neuroarm.reproduce.beyond.measure import ZeroNetwork, filtered_planner_task, load_net
from neuroarm.reproduce.scenes.plan import get_budget, pairs, run_name, scenario_file
from neuroarm.reproduce.spec import run_dir
from neuroarm.reproduce.stats import mean_std

SUCCESS_M = 0.01  # within 1 cm of the target and no collision of any kind
# the rows of every (arm, scene) table: key -> what does the work (the base step is scene-reach's own)
BASE_STEP = PROTOCOL_SPECS["scene-reach"].residual_base
ROWS = {"network": f"network + {BASE_STEP} base step + safety filter",
        "zeroed": f"{BASE_STEP} base step + safety filter (network zeroed)",
        "resolving_ik": "re-solving IK + safety filter",
        "potential_field": "attractive potential (Jacobian transpose, no repulsion) + safety filter",
        "ompl": "OMPL RRT-Connect (simplified path, ±5° steps)"}


def cached(out: Path, key: str, compute) -> dict:
    """``compute()`` once per reproduction directory: ``DIR/evals/<key>.json``."""
    path = Path(out) / "evals" / f"{key}.json"
    if path.is_file():
        return json.loads(path.read_text())
    if sys.stderr.isatty():
        print(f"scenes: measuring {key} ...", file=sys.stderr, flush=True)
    res = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, (json.dumps(res, indent=2) + "\n").encode())
    return res


def test_split(path: Path, task) -> SceneSplit:
    """The test scenarios of ``path`` as the episodes of the run's ``task``, padded to its primitive
    slots (those of every scenario its scene can hold): the task the run was trained and tested with,
    so its compiled rollout is reused."""
    return file_split(path, task.arm, task.scene_slots)


def figures(task, ep, trace, world) -> dict:
    """One row's figures: success (within 1 cm, no collision of any kind), the distances, collisions
    by kind, the smallest clearance, the path length, and the per-episode success and path lengths."""
    m = episode_metrics(ep, clearance=trace_clearances(task, trace, world))
    d, hit = np.asarray(ep.final_distance[0]), np.asarray(ep.collided[0])
    ok = (d <= SUCCESS_M) & ~hit
    return {"n": int(d.size), "success": float(ok.mean()), "median_distance_m": m["median_distance_m"],
            "mean_distance_m": m["mean_distance_m"], "success_1cm": m["success_1cm"], "collisions": m["collisions"],
            "collisions_by_kind": m["collisions_by_kind"], "min_clearance_m": m.get("min_clearance_m"),
            "mean_path_length_m": float(np.asarray(ep.path_length[0]).mean()), "held_episodes": m["held_episodes"],
            "per_episode": {"success": ok.astype(int).tolist(),
                            "path_length_m": np.round(np.asarray(ep.path_length[0], np.float64), 6).tolist()}}


def network_figures(run: Path, split: SceneSplit, keep: int = 0) -> dict:
    """:func:`figures` of a run's network; with ``keep``, also its first ``keep`` episodes (joint
    paths (T+1, keep, J) rad, tool paths (T+1, keep, 3) m, steps) for the figures and animations,
    so drawing them needs no rollout of another shape."""
    task, controller, params = load_net(run)
    ep, tr = rollout_trace(task, controller, params, jnp.asarray(split.targets, jnp.float32), None, None, split.world)
    out = figures(task, ep, tr, split.world)
    if keep:
        r6 = lambda a: np.round(np.asarray(a, np.float64), 6).tolist()  # noqa: E731
        out["episodes"] = {"qs": r6(tr.qs[:, 0, :keep]), "tools": r6(tr.tools[:, 0, :keep]),
                           "steps": np.asarray(ep.steps[0, :keep]).astype(int).tolist()}
    return out


def policy_figures(task, policy, split: SceneSplit) -> dict:
    ep, tr = policy_trace(task, policy, jnp.asarray(split.targets, jnp.float32), None, None, split.world)
    return figures(task, ep, tr, split.world)


def ompl_figures(arm: Arm, path: Path, n: int, time_limit: float, seed: int = 0) -> dict:
    """OMPL on the first ``n`` scenarios of ``path`` with ``arm``'s own capsules: :func:`summary` of
    its queries, success (within 1 cm, no collision, the whole executed path) per scenario and the
    executed tool path length per solved one."""
    rows, s = plan_scenarios(path, arm, time_limit, seed, limit=n)
    hit = {"obstacle": None, "floor": None, "self": None}  # OMPL's check does not tell the kinds apart
    return {"n": len(rows), "success": s["success_rate"], "success_30_steps": s["success_rate_budget"],
            "median_distance_m": s["final_distance_m_median"], "collisions": s["collisions"], "collisions_by_kind": hit,
            "min_clearance_m": float(min(r["unlimited"]["min_clearance_m"] for r in rows)),
            "mean_path_length_m": _finite(s["tool_path_m_mean"]), "planning_s_mean": s["planning_s_mean"],
            "planning_s_median": s["planning_s_median"], "check_share": s["check_share"], "solved": s["solved"],
            "steps_mean": s["steps_mean"], "time_limit_s": time_limit,
            "per_episode": {"success": [int(r["unlimited"]["success"]) for r in rows],
                            "solved": [int(r["solved"]) for r in rows],
                            "path_length_m": [round(r["unlimited"]["tool_path_m"], 6) for r in rows]}}


def _finite(x: float) -> float | None:
    """``x``, or None where it is not finite (no solved query: no path), as JSON can hold it."""
    return float(x) if np.isfinite(x) else None


def success_on_ompl_scenarios(r: dict) -> float:
    """Run 0's network's success on the scenarios OMPL planned (the first ``ompl.n`` test scenarios)."""
    return float(np.mean(r["network"]["per_episode"]["success"][:r["ompl"]["n"]]))


def path_ratio(net: dict, ompl: dict) -> float | None:
    """Mean tool path of the network over mean OMPL simplified path, over the OMPL scenarios both
    ended successfully (None where there is none)."""
    n = ompl["n"]
    both = [i for i in range(n) if net["per_episode"]["success"][i] and ompl["per_episode"]["success"][i]]
    if not both:
        return None
    a = np.mean([net["per_episode"]["path_length_m"][i] for i in both])
    b = np.mean([ompl["per_episode"]["path_length_m"][i] for i in both])
    return float(a / max(b, 1e-12))


def measure_pair(out: Path, budget: str, arm_name: str, scene: str, runs: int) -> dict:
    """Every row of :data:`ROWS` for one (arm, scene); networks: run 0 in full, success and median
    distance as mean ± std over ``runs``."""
    b = get_budget(budget)
    test = scenario_file(out, arm_name, scene, "test")
    task, _, _ = load_net(run_dir(out, run_name(arm_name, scene, 0)))
    split = test_split(test, task)
    nets = [network_figures(run_dir(out, run_name(arm_name, scene, k)), split, b.animate if k == 0 else 0)
            for k in range(runs)]
    res = {"names": dict(ROWS), "n_test": len(split.targets), "test_seed": split.seed, "arm": arm_name, "scene": scene,
           "network": nets[0], "network_over_runs": {k: mean_std([r[k] for r in nets]) for k in
                                                     ("success", "median_distance_m", "mean_path_length_m")},
           "zeroed": policy_figures(task, ZeroNetwork(), split),
           "resolving_ik": policy_figures(filtered_planner_task(task), ResolvingIK(), split),
           "potential_field": policy_figures(filtered_planner_task(task), PotentialField(), split)}
    res["ompl"] = ompl_figures(task.arm, test, min(b.ompl_n, len(split.targets)), b.ompl_time_limit_s)
    res["path_ratio_to_ompl"] = path_ratio(nets[0], res["ompl"])
    return res


def measure_all(out: Path, budget: str, runs: int) -> dict:
    """:func:`measure_pair` of every (arm, scene) of ``budget``, cached."""
    return {f"{a}-{s}": cached(out, f"{a}-{s}", lambda a=a, s=s: measure_pair(out, budget, a, s, runs))
            for a, s in pairs(budget)}
