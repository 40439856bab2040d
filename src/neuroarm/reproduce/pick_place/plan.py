"""``neuroarm reproduce pick-place``: the thesis's supervisor and pick-and-place (§3.3, §5.6), then beyond.

Movement networks (reach runs under ``DIR/runs``): ``mv-thesis`` (thesis-multistep, 500k, the §5.5
network), ``mv-improved`` (thesis-multistep-improved) and ``mv-anystart`` (from random start poses).
Pipelines (``DIR/pipelines/<setting>``, experiments.pickplace), one system per setting as in the
thesis, each scored on the same 1000 episodes:

- ``thesis``: mv-thesis, return to the start pose after grasping, supervisor fitted to 20,000
  scripted pairs by CMA-ES (400k evaluations), accuracy on 4000 unseen pairs;
- ``improved``: the same with mv-improved;
- ``anystart`` (issue part 5a): mv-anystart, no return to the start pose;
- ``success`` (part 5b): mv-improved, the supervisor evolved on episode success, no labels.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from neuroarm.reproduce.runs import RunSpec, check_budget, check_plan, load_summary, run_all, run_dir
from neuroarm.tasks.pick_place import OUTCOMES

BUDGETS = ("paper", "quick")
MOVEMENT = {  # run name: protocol, paper evaluations, quick evaluations
    "mv-thesis": ("thesis-multistep", 500_000, 30_000),
    "mv-improved": ("thesis-multistep-improved", 300_000, 30_000),
    "mv-anystart": ("thesis-multistep-anystart", 300_000, 30_000),
}
SETTINGS = {  # name: description, movement run, pipeline fields, (paper, quick) supervisor evaluations
    "thesis": ("thesis §5.6: multi-step network (500k), back to the start pose after grasping, "
               "supervisor fitted to 20,000 labelled pairs", "mv-thesis",
               {"pipeline": "thesis-pickplace"}, (400_000, 10_000)),
    "improved": ("improved movement network (thesis-multistep-improved), labelled supervisor", "mv-improved",
                 {"pipeline": "thesis-pickplace"}, (50_000, 10_000)),
    "anystart": ("movement from random start poses, no return to the start pose (part 5a)", "mv-anystart",
                 {"pipeline": "thesis-pickplace-anystart"}, (50_000, 10_000)),
    "success": ("supervisor evolved on episode success (500 episodes per evaluation; quick 200), no labels (part 5b)",
                "mv-improved", {"pipeline": "thesis-pickplace", "supervisor": "success"}, (50_000, 20_000)),
}
QUICK_EPISODES = {"n_dataset_episodes": 1000, "n_success_episodes": 200}
PUBLISHED = {"accuracy": 0.995, "success": 927, "wrong_subtask": 33, "failed_grasp": 51, "n_episodes": 1000}
LIMIT_S = {"paper": 3600, "quick": 300}


def plan(budget: str, scale: float = 1.0) -> tuple[list[RunSpec], dict]:
    """Movement runs and pipeline configs (field dicts of PickPlaceConfig) of one budget."""
    check_budget(BUDGETS, budget)
    from neuroarm.experiments.pickplace import PIPELINES

    b = BUDGETS.index(budget)
    specs = [RunSpec(name, f"movement: {protocol}", {"protocol": protocol, "evals": max(200, int(ev[b] * scale)),
                                                     "seed": 0})
             for name, (protocol, *ev) in MOVEMENT.items()]
    pipelines = {}
    for name, (_, movement, fields, sup_evals) in SETTINGS.items():
        base = {k: v for k, v in PIPELINES[fields["pipeline"]].items() if k != "description"}
        pipelines[name] = {**base, **fields, "movement_evals": None, "supervisor_evals": max(100, int(sup_evals[b] * scale)),
                           **(QUICK_EPISODES if budget == "quick" else {}), "movement_protocol": MOVEMENT[movement][0]}
    return specs, pipelines


def reproduce_pick_place(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                         progress: bool = True) -> dict:
    """Run (or resume) every movement run and pipeline into ``out``; writes results.md/json, figures."""
    from neuroarm.experiments.pickplace import PickPlaceConfig, run_pick_place

    out = Path(out)
    check_plan(out, {"study": "pick-place", "budget": budget, "scale": scale})
    t0 = time.perf_counter()
    specs, pipelines = plan(budget, scale)
    run_all(specs, out, progress=progress)
    summaries = {}
    for name, fields in pipelines.items():
        if progress:
            print(f"pick-and-place setting {name!r}: {SETTINGS[name][0]}", flush=True)
        cfg = PickPlaceConfig(**fields, movement_run=str(run_dir(out, SETTINGS[name][1])))
        summaries[name] = run_pick_place(cfg, out / "pipelines" / name, progress=progress)
    return write_results(out, budget, specs, summaries, t0)


def _row(name: str, s: dict, movement: dict) -> dict:
    ev, sup = s["evaluation"], s["supervisor"]
    return {"setting": name, "description": SETTINGS[name][0], "movement_protocol": movement["protocol"],
            "movement_evals": movement["evals"], "movement_test_mean_cm": 100 * movement["test_mean_distance_m"],
            "movement_test_max_cm": 100 * movement["test"]["max_distance_m"],
            "supervisor_objective": sup["objective"], "supervisor_evals": sup["evals"],
            "supervisor_test_accuracy": sup["test_accuracy"], "supervisor_wall_s": sup["wall_s"],
            **{k: ev[k] for k in ("n_episodes", "success", "wrong_subtask", "failed_grasp", "inaccurate_release")},
            "wrong_choices_per_decision": ev["wrong_choices_per_decision"],
            "scripted_success": s["scripted_success"], "scripted_episodes": s["scripted_episodes"]}


def goals(rows: dict, wall_s: float, budget: str) -> list[dict]:
    t = rows["thesis"]
    counted = [sum(r[k] for k in OUTCOMES) for r in rows.values()]
    episodes = [r["n_episodes"] for r in rows.values()]
    return [{"goal": "supervisor accuracy >= 99.9% on the unseen pairs (thesis 99.5%)",
            "measured": t["supervisor_test_accuracy"], "limit": 0.999, "met": t["supervisor_test_accuracy"] >= 0.999},
           {"goal": "pick-and-place >= 990/1000 successful episodes (thesis 927)", "measured": t["success"],
            "limit": 990, "met": t["success"] >= 990 * t["n_episodes"] / 1000},
           {"goal": "every setting's outcomes add up to its episodes",
            "measured": counted, "limit": episodes, "met": counted == episodes},
           {"goal": f"--budget {budget} within {LIMIT_S[budget] // 60} minutes on 2 cores", "measured": round(wall_s),
            "limit": LIMIT_S[budget], "met": wall_s <= LIMIT_S[budget]}]


def write_results(out: Path, budget: str, specs: list[RunSpec], summaries: dict, t0: float) -> dict:
    """results.json, results.md and figures; the wall time counts from ``t0`` (perf_counter) to the
    last figure."""
    from neuroarm.experiments.checkpoint import atomic_write_bytes
    from neuroarm.reproduce.pick_place_figures import make_figures

    rows = {name: _row(name, s, {**load_summary(out, SETTINGS[name][1]), "evals": next(
        sp.config["evals"] for sp in specs if sp.name == SETTINGS[name][1])}) for name, s in summaries.items()}
    figures = make_figures(out, summaries, animate=("thesis", "anystart") if budget == "paper" else ("thesis",))
    wall_s = time.perf_counter() - t0
    runs_wall = sum(load_summary(out, sp.name)["wall_s"] for sp in specs) + sum(
        s["supervisor"]["wall_s"] for s in summaries.values())
    results = {"study": "pick-place", "budget": budget, "wall_s": wall_s, "runs_wall_s": runs_wall,
               "published": PUBLISHED, "results": rows, "figures": figures}
    results["goals"] = goals(rows, wall_s, budget)
    atomic_write_bytes(out / "results.json", (json.dumps(results, indent=2) + "\n").encode())
    atomic_write_bytes(out / "results.md", _markdown(results).encode())
    return results


def _markdown(res: dict) -> str:
    rows = res["results"]
    md = [f"# Pick-and-place reproduction ({res['budget']} budget)", "",
          "Thesis §3.3 and §5.6: a 12-20-4 supervisor (softmax) picks one of four sub-tasks at four decision points; "
          "multi-step networks do the moving, scripted routines grasp and release (tasks/pick_place.py, "
          "docs/protocols.md). Every setting is scored on the same 1000 episodes (object and target uniform "
          "on the floor sector, at least 5 cm apart); each failed episode is counted once: a wrong sub-task "
          "first, then a grasp that closed on nothing, then a release too far from the target.", "",
          "| setting | movement network | movement test mean / max (cm) | supervisor | test accuracy | "
          "success | wrong sub-task | failed grasp | inaccurate release |", "|" + "---|" * 9,
          f"| thesis (published) | multi-step, 500k | 1.5 / - | labels, 400k | {PUBLISHED['accuracy'] * 100:.1f}% | "
          f"{PUBLISHED['success']} | {PUBLISHED['wrong_subtask']} | {PUBLISHED['failed_grasp']} | - (sum "
          f"{PUBLISHED['success'] + PUBLISHED['wrong_subtask'] + PUBLISHED['failed_grasp']}) |"]
    for name, r in rows.items():
        md.append(f"| {name} | {r['movement_protocol']}, {r['movement_evals'] // 1000}k | {r['movement_test_mean_cm']:.2f} / "
                  f"{r['movement_test_max_cm']:.2f} | {r['supervisor_objective']}, {r['supervisor_evals'] // 1000}k | "
                  f"{r['supervisor_test_accuracy'] * 100:.2f}% | {r['success']} | {r['wrong_subtask']} | "
                  f"{r['failed_grasp']} | {r['inaccurate_release']} |")
    md += ["", "Settings:", ""] + [f"- **{n}**: {SETTINGS[n][0]}." for n in rows] + [
        "", "The supervisor's test accuracy is on the unseen pairs of 1000 scripted episodes (4000 pairs; "
        "for `success`, fitted without labels, it is measured on the same pairs). Scripted episodes "
        "(correct order, no supervisor) that succeed: " + ", ".join(
            f"{n} {r['scripted_success']}/{r['scripted_episodes']}" for n, r in rows.items()) + ".", "",
        "## Goals", ""]
    md += [f"- {'met' if g['met'] else 'NOT met'}: {g['goal']} (measured {g['measured']})" for g in res["goals"]]
    md += ["", f"Wall time {res['wall_s']:.0f} s (runs and supervisors: {res['runs_wall_s']:.0f} s).", "", "## Figures", ""]
    md += [f"![{Path(f).stem}]({f})" for f in res["figures"]]
    return "\n".join(md) + "\n"
