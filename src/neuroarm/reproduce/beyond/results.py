"""results.md and results.json of ``reproduce beyond`` (figures and animations:
:mod:`neuroarm.reproduce.beyond.figures`)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from neuroarm.reproduce.beyond.figures import animation_files, make_figures
from neuroarm.reproduce.beyond.measure import MOVING_OBSTACLE_ROWS, PARTS, is_cached, measure_part
from neuroarm.reproduce.markdown import goals_and_figures, table
from neuroarm.reproduce.parallel import run_calls
from neuroarm.reproduce.runs import save_results
from neuroarm.reproduce.spec import load_summary


def _cm(stat, digits: int = 2) -> str:
    """'mean ± std' in cm of a mean_std dict, or one value in m."""
    if isinstance(stat, dict):
        return f"{stat['mean'] * 100:.{digits}f} ± {stat['std'] * 100:.{digits}f}"
    return f"{stat * 100:.{digits}f}"


def _pct(stat) -> str:
    if isinstance(stat, dict):
        return f"{stat['mean'] * 100:.1f} ± {stat['std'] * 100:.1f} %"
    return f"{stat * 100:.1f} %"


def goals(res: dict) -> list[dict]:
    t, m2 = res["tracking"], res["moving_obstacles"]["two_moving"]
    s = res["noise"]["sensor"]
    i1, i0 = s["levels"].index(1.0), s["levels"].index(0.0)
    fails = [r for r in res["failures"]["rows"] if r["joint"] is not None]
    worst = max(fails, key=lambda r: r["fail"]["mean"] / max(r["best_reachable_m"], 1e-12))
    rows = [
        ("tracking at 10 cm/s: mean error over the second half <= 1.0 cm (networks, cm)",
         t["nets"]["tracking_error_m"]["mean"] * 100, 1.0, "le"),
        ("tracking: networks' error below the re-solving IK controller's (cm)",
         t["nets"]["tracking_error_m"]["mean"] * 100, t["ik"]["tracking_error_m"] * 100, "le"),
        ("two moving obstacles: >= 95 % of episodes within 2 cm without collision (network + base step + filter, %)",
         m2["nets"]["reached_no_collision"]["mean"] * 100, 95.0, "ge"),
        ("two moving obstacles: network + base step + filter above planner + filter (%)",
         m2["nets"]["reached_no_collision"]["mean"] * 100, m2["planner_filter"]["reached_no_collision"] * 100, "ge"),
        ("two moving obstacles: network + base step + filter above base step + filter, network zeroed (%)",
         m2["nets"]["reached_no_collision"]["mean"] * 100, m2["base_filter"]["reached_no_collision"] * 100, "gt"),
        ("sensor noise 1 cm: noise-trained networks' final distance <= 2 x their noise-free one (ratio)",
         s["noisy"][i1]["mean"] / s["noisy"][i0]["mean"], 2.0, "le"),
        (f"any one locked joint: within 1.5 x the best reachable distance (worst: joint {worst['joint']}, ratio)",
         worst["fail"]["mean"] / max(worst["best_reachable_m"], 1e-12), 1.5, "le"),
    ]
    out = []
    for goal, value, limit, how in rows:
        met = bool({"le": value <= limit, "ge": value >= limit, "gt": value > limit}[how])
        out.append({"goal": goal, "measured": float(value), "limit": float(limit), "met": met})
    return out


def _budget_goal(budget: str, seconds: float) -> dict:
    return {"goal": "--budget paper <= 60 minutes on 2 cores (s: the longer of this invocation and all runs' evolution)",
            "measured": float(seconds), "limit": 3600.0, "met": bool(seconds <= 3600) if budget == "paper" else None}


def _moving_rows(mo: dict) -> list[list[str]]:
    """Part 2's table rows: every controller of :data:`MOVING_OBSTACLE_ROWS` on both scenario sets."""
    rows = []
    for k, label in (("mixed", "test set: 1-3 spheres, about half moving"), ("two_moving", "two moving spheres")):
        for key, name in MOVING_OBSTACLE_ROWS.items():
            r = mo[k][key]
            held = r["held_episodes"]
            rows.append([label, name, _pct(r["reached_no_collision"]), _pct(r["collided"]), _cm(r["mean_distance_m"]),
                         "—" if key == "planner" else f"{held['mean']:.1f}" if isinstance(held, dict) else str(held)])
    return rows


def _markdown(res: dict, info: dict, figures: list[str]) -> str:
    t, mo, fl, arms, dyn = res["tracking"], res["moving_obstacles"], res["failures"], res["other_arms"], res["dynamics"]
    md = [f"# Beyond the studies ({info['budget']} budget)", "",
          f"{info['runs']} runs per setting (MLP + CMA-ES); {info['runs_wall_s']:.0f} s of evolution in all "
          f"({info['n_runs']} runs), {info['wall_s']:.0f} s of wall time in the invocation that wrote this file. "
          "Networks: mean ± std over runs; baselines: one deterministic controller. Every controller runs through "
          "the same task step on the same scenarios. One step is 0.1 s.", "",
          f"## 1. Moving target (10 cm/s; {t['n_scenarios']} test paths, error = mean distance over steps 21-40)", ""]
    md += table(["controller", "tracking error", "final distance"],
                 [["networks (beyond-tracking)", _cm(t["nets"]["tracking_error_m"]), _cm(t["nets"]["mean_distance_m"])],
                  ["analytical IK, re-solved every step (±5°)", _cm(t["ik"]["tracking_error_m"]), _cm(t["ik"]["mean_distance_m"])]])
    md += ["", "## 2. Moving obstacles (1-3 spheres between start and target; moving ones cross the path at 5-10 cm/s)", ""]
    md += ["Networks act as a residual on the cylindrical base step, behind a safety filter that knows where "
           "the spheres will be after the step; each row is named by what does the work. The planner is the "
           "report's potential-field path planner, re-planning every step, with and without that filter.", ""]
    md += table(["scenarios (1000)", "controller", "within 2 cm, no collision", "collided", "final distance",
                  "episodes held by the filter"], _moving_rows(mo))
    md += ["", "## 3. Noise (report arm, 1000 test targets; final distance, cm)", ""]
    for kind, unit in (("sensor", "cm"), ("actuation", "deg")):
        c = res["noise"][kind]
        md += table([f"{kind} noise ({unit})", "evolved with noise", "evolved without", "analytical IK", "potential field"],
                     [[f"{lv:g}", _cm(c["noisy"][i]), _cm(c["clean"][i]), _cm(c["ik"][i]), _cm(c["pf"][i])]
                      for i, lv in enumerate(c["levels"])]) + [""]
    md += [f"## 4. One joint locked (thesis arm, {fl['n_targets']} test targets; mean final distance, cm)", ""]
    md += table(["locked joint", "trained with failures", "thesis-style (trained intact)", "best reachable (mean / median)",
                  "ratio to best"],
                 [["none" if r["joint"] is None else str(r["joint"]), _cm(r["fail"]), _cm(r["thesis"]),
                   f"{r['best_reachable_m'] * 100:.3f} / {r['best_reachable_median_m'] * 100:.3f}",
                   f"{r['fail']['mean'] / max(r['best_reachable_m'], 1e-12):.1f}"] for r in fl["rows"]])
    md += ["", "## 5. Dynamics: MuJoCo replay (position servos, gravity compensated; first 200 test targets, cm)", ""]
    md += table(["controller", "kinematic simulator", "MuJoCo"],
                 [[k, _cm(v["kinematic_m"]), _cm(v["mujoco_m"])] for k, v in dyn.items()])
    md += ["", "## 6. Other arms (arm-reach: 1000 poses within ±60° of the start on every joint)", ""]
    md += table(["arm", "networks", "within 2 cm", "re-solving IK", "IK within 2 cm", "DH source"],
                 [[a, _cm(r["nets"]["mean_distance_m"]), _pct(r["nets"]["reached_no_collision"]), _cm(r["ik"]["mean_distance_m"]),
                   _pct(r["ik"]["reached_no_collision"]), r["source"]]
                  for a, r in arms.items()])
    md += [""] + goals_and_figures(info["goals"], figures)
    return "\n".join(md) + "\n"


# seconds each job took alone on the quick runs (2 cores, cold cache; the parts in one sequential
# probe, the animations on their own): the order the worker processes take them in
LONGEST_FIRST = {"moving_obstacles": 58, "dynamics": 45, "failures": 40, "noise": 37, "animations": 32, "tracking": 6,
                 "other_arms": 6}
ANIMATIONS = "neuroarm.reproduce.beyond.figures:make_animations"
MEASURE = "neuroarm.reproduce.beyond.measure:measure_part"


def measurement_calls(out: Path, runs: int) -> list[tuple[str, list]]:
    """The jobs of :func:`write_results` for :func:`neuroarm.reproduce.parallel.run_calls`, longest
    first: every part not yet cached in ``DIR/evals``, and the animations."""
    jobs = [p for p in PARTS if not is_cached(out, p)] + ["animations"]
    jobs.sort(key=lambda j: -LONGEST_FIRST.get(j, 0))
    return [(ANIMATIONS, [str(out)]) if j == "animations" else (MEASURE, [str(out), j, runs]) for j in jobs]


def write_results(out: Path, specs, runs: int, wall_s: float) -> dict:
    t0 = time.perf_counter()
    run_calls(measurement_calls(out, runs))
    res = {part: measure_part(out, part, runs) for part in PARTS}  # each read back from DIR/evals
    figures = make_figures(out, res) + animation_files(out)

    budget = json.loads((out / "plan.json").read_text())["budget"]
    runs_wall = sum(load_summary(out, s.name)["wall_s"] for s in specs)
    total = max(time.perf_counter() - t0 + wall_s, runs_wall)

    def all_goals(r):
        return goals(r) + [_budget_goal(budget, total)]

    return save_results(out, specs, runs, total, {}, res, figures, all_goals, _markdown)
