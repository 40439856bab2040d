"""results.md and results.json of the pick-and-place reproduction (thesis §5.6 beside ours), with
its goals (figures: :mod:`neuroarm.reproduce.pick_place.figures`)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.reproduce.pick_place.figures import make_figures
from neuroarm.reproduce.pick_place.plan import LIMIT_S, PUBLISHED, SETTINGS
from neuroarm.reproduce.spec import RunSpec, load_summary
from neuroarm.tasks.pick_place import OUTCOMES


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
