"""Measure a scene-reach run's baselines on its own test scenarios and pair its paths with OMPL's
(docs/results.md, the scene-reach sections). Not a test: run it by hand.

    python tests/data/scene_baselines.py RUN TEST.jsonl OUT.json zeroed,resolving_ik,potential_field
    python tests/data/scene_baselines.py RUN TEST.jsonl OUT.json none          # OMPL and the pairing only
    python tests/data/scene_baselines.py --zeroed-ik ARM TEST.jsonl           # scene-reach-ik with the output zero
    python tests/data/scene_baselines.py --zeroed-base ARM SCENE TEST.jsonl straight:0,straight:3,straight-clear:3
        # scene-reach's network zeroed on another residual base and filter_retries (BASE:RETRIES), and
        # filter_links (BASE:RETRIES:LINKS, e.g. straight-clear:3:3; default the protocol's)

Rows through :func:`neuroarm.reproduce.scenes.measure.policy_figures` (the same task, filter and
scenarios as the run), OMPL on the first 100 scenarios (5 s a query), and the network's per-episode
paths from the run's ``evaluation.npz`` paired with OMPL's on the scenarios both end successfully.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path


def _policy_rows(task, split, rows: list[str]) -> dict:
    from neuroarm.baselines.controllers import PotentialField
    from neuroarm.baselines.resolving_ik import ResolvingIK
    from neuroarm.reproduce.beyond.measure import ZeroNetwork, filtered_planner_task
    from neuroarm.reproduce.scenes.measure import policy_figures

    out = {}
    for name, t, pol in [("zeroed", task, ZeroNetwork()), ("resolving_ik", filtered_planner_task(task), ResolvingIK()),
                         ("potential_field", filtered_planner_task(task), PotentialField())]:
        if name in rows:
            t0 = time.perf_counter()
            r = policy_figures(t, pol, split)
            r.pop("per_episode")
            r["wall_s"] = time.perf_counter() - t0
            out[name] = r
            print(name, json.dumps(r), flush=True)
    return out


def measure(run: Path, test: Path, rows: list[str]) -> dict:
    import numpy as np

    from neuroarm.reproduce.beyond.measure import load_net
    from neuroarm.reproduce.scenes.measure import SUCCESS_M, ompl_figures, test_split

    task, _, _ = load_net(run)
    ev = np.load(run / "evaluation.npz")
    success = (ev["test_final_distance"] <= SUCCESS_M) & ~ev["test_collided"]  # as reproduce.scenes.measure.figures
    out = {"network": {"success": float(success.mean())}, **_policy_rows(task, test_split(test, task), rows)}
    r = ompl_figures(task.arm, test, 100, 5.0)
    pe = r.pop("per_episode")
    both = [i for i in range(r["n"]) if success[i] and pe["success"][i]]
    a, b = float(np.mean(ev["test_path_length"][both])), float(np.mean(np.asarray(pe["path_length_m"])[both]))
    r["paired"] = {"n_both": len(both), "network_mean_path_m": a, "ompl_mean_path_m": b, "ratio": a / b,
                   "network_success_first_n": float(success[:r["n"]].mean())}
    out["ompl"] = r
    print("ompl", json.dumps(r), flush=True)
    return out


def zeroed_ik(arm_name: str, test: Path) -> dict:
    from neuroarm.arms import get_arm
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.reproduce.scenes.measure import test_split
    from neuroarm.scenes.schema import read_scene

    task = PROTOCOLS["scene-reach-ik"].make_task(get_arm(arm_name), scene=read_scene("examples/scenes/table-boxes.yaml"))
    return _policy_rows(task, test_split(test, task), ["zeroed"])


def zeroed_bases(arm_name: str, scene_name: str, test: Path, bases: list[str]) -> dict:
    """scene-reach's task with its network zeroed, on each ``BASE:RETRIES[:LINKS]`` (residual base, filter_retries,
    filter_links: the protocol's where not given)."""
    import dataclasses

    from neuroarm.arms import get_arm
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.reproduce.beyond.measure import ZeroNetwork
    from neuroarm.reproduce.scenes.measure import policy_figures, test_split
    from neuroarm.scenes.schema import read_scene

    task = PROTOCOLS["scene-reach"].make_task(get_arm(arm_name), scene=read_scene(f"examples/scenes/{scene_name}.yaml"))
    split, out = test_split(test, task), {}
    for spec in bases:
        base, _, rest = spec.partition(":")
        retries, _, links = rest.partition(":")
        t0 = time.perf_counter()
        turn = task.approach if base == "straight-clear" else None  # only straight-clear follows a scene's approach
        r = policy_figures(dataclasses.replace(task, residual_base=base, filter_retries=int(retries or 0), approach=turn,
                                               filter_links=int(links) if links else task.filter_links),
                           ZeroNetwork(), split)
        r.pop("per_episode")
        r["wall_s"] = time.perf_counter() - t0
        out[spec] = r
        print(spec, json.dumps(r), flush=True)
    return out


if __name__ == "__main__":
    if sys.argv[1] == "--zeroed-ik":
        zeroed_ik(sys.argv[2], Path(sys.argv[3]))
    elif sys.argv[1] == "--zeroed-base":
        zeroed_bases(sys.argv[2], sys.argv[3], Path(sys.argv[4]), sys.argv[5].split(","))
    else:
        result = measure(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[4].split(","))
        Path(sys.argv[3]).write_text(json.dumps(result, indent=1, default=str))
