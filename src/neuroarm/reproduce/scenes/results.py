"""results.md / results.json of ``reproduce scenes``: one table per (arm, scene), every row named by
what does the work, and the goals of issue 17 for the pairs this budget ran."""

from __future__ import annotations

import json
import time
from pathlib import Path

from neuroarm.reproduce.markdown import goals_and_figures, table
from neuroarm.reproduce.runs import save_results
from neuroarm.reproduce.scenes.figures import make_figures
from neuroarm.reproduce.scenes.measure import ROWS, measure_all, success_on_ompl_scenarios
from neuroarm.reproduce.scenes.plan import get_budget
from neuroarm.reproduce.spec import load_summary

TIME_LIMITS_S = {"quick": 300.0, "paper": 3600.0}  # the goals for the whole reproduction


def _pct(x) -> str:
    return "—" if x is None else f"{x * 100:.1f} %"


def _mm(x) -> str:
    return "—" if x is None else f"{x * 1000:.1f}"


def _kinds(r: dict) -> str:
    k = r["collisions_by_kind"]
    if all(v is None for v in k.values()):
        return f"{r['collisions']} (kinds not told apart)"
    return f"{r['collisions']} ({k.get('obstacle', 0)} / {k.get('floor', 0)} / {k.get('self', 0)})"


def pair_rows(r: dict) -> list[list[str]]:
    """The table of one (arm, scene)."""
    rows = []
    for key, name in ROWS.items():
        x = r[key]
        extra = ""
        if key == "network":
            ratio = r["path_ratio_to_ompl"]
            extra = "—" if ratio is None else f"{ratio:.2f}"
        if key == "ompl":
            extra = (f"planning {x['planning_s_mean'] * 1e3:.0f} / {x['planning_s_median'] * 1e3:.0f} ms "
                     f"(mean / median), {x['solved']}/{x['n']} solved, within 30 steps {_pct(x['success_30_steps'])}")
        rows.append([name, str(x["n"]), _pct(x["success"]), _mm(x["median_distance_m"]), _kinds(x),
                     _mm(x["min_clearance_m"]), "—" if x["mean_path_length_m"] is None else f"{x['mean_path_length_m'] * 100:.1f}",
                     extra])
    return rows


def goals(res: dict) -> list[dict]:
    out = []

    def add(goal, value, limit, how):
        met = None if value is None else bool(value <= limit if how == "le" else value >= limit)
        out.append({"goal": goal, "measured": None if value is None else float(value), "limit": float(limit), "met": met})

    for key, r in res.items():
        net = r["network"]["success"] * 100
        if r["scene"] == "table-boxes":
            add(f"{key}: >= 99 % within 1 cm, no collision of any kind (network, %)", net, 99.0, "ge")
            add(f"{key}: median distance <= 2 mm (network, mm)", r["network"]["median_distance_m"] * 1000, 2.0, "le")
            best = max(r[k]["success"] for k in ROWS if k not in ("network", "ompl")) * 100
            add(f"{key}: success >= every task-step baseline's, same {r['network']['n']} scenarios (network, %; "
                f"best {best:.1f} %)", net, best, "ge")
            sub = success_on_ompl_scenarios(r) * 100
            add(f"{key}: success >= OMPL's, on OMPL's {r['ompl']['n']} scenarios (network, %)", sub,
                r["ompl"]["success"] * 100, "ge")
            ratio = r["path_ratio_to_ompl"]
            add(f"{key}: mean path <= 1.2 x OMPL's simplified path (both successful, ratio)", ratio, 1.2, "le")
        elif r["scene"] == "shelf":
            add(f"{key}: >= 95 % within 1 cm, no collision of any kind (network, %)", net, 95.0, "ge")
    return out


def _budget_goal(budget: str, seconds: float) -> dict:
    limit = TIME_LIMITS_S.get(budget)
    return {"goal": f"--budget {budget} <= {limit:.0f} s on 2 cores (the longer of this invocation and all runs' evolution)"
            if limit else f"--budget {budget}: wall time (s)", "measured": float(seconds), "limit": float(limit or 0.0),
            "met": bool(seconds <= limit) if limit else None}


def _markdown(res: dict, info: dict, figures: list[str]) -> str:
    b = get_budget(info["budget"])
    md = [f"# Scenes: scene-reach against the baselines ({info['budget']} budget)", "",
          f"{info['runs']} run(s) per arm and scene (MLP + CMA-ES, {b.n_train} training scenarios each); "
          f"{info['runs_wall_s']:.0f} s of evolution in all ({info['n_runs']} runs), {info['wall_s']:.0f} s in the "
          "invocation that wrote this file. Every controller runs on the identical test scenarios (a seed no "
          "training set uses) with the arm's own collision capsules, the scenario's primitives, the floor and "
          "self-collision; all but OMPL through the same task step, 30 steps of at most 5° per joint. Success: "
          "within 1 cm of the target and no collision of any kind. Network row: run 0 (mean ± std over runs below "
          "each table). OMPL: the first test scenarios only (n), with the same capsules and primitives.", ""]
    head = ["controller (what does the work)", "n", "success", "median distance (mm)",
            "collisions (obstacle / floor / self)", "min clearance (mm)", "mean path (cm)", "path / OMPL's; OMPL"]
    for key, r in res.items():
        md += [f"## {r['arm']} on {r['scene']} ({r['n_test']} test scenarios, seed {r['test_seed']})", ""]
        md += table(head, pair_rows(r))
        o = r["network_over_runs"]
        md += ["", f"Networks over runs: success {o['success']['mean'] * 100:.1f} ± {o['success']['std'] * 100:.1f} %, "
                   f"median {o['median_distance_m']['mean'] * 1000:.1f} ± {o['median_distance_m']['std'] * 1000:.1f} mm. "
                   f"Run 0's network on OMPL's {r['ompl']['n']} scenarios: success "
                   f"{success_on_ompl_scenarios(r) * 100:.1f} %. "
                   f"Path / OMPL's: the network's mean tool path over OMPL's executed simplified path, over the "
                   f"OMPL scenarios both ended successfully.", ""]
    md += goals_and_figures(info["goals"], figures)
    return "\n".join(md) + "\n"


def write_results(out: Path, specs, runs: int, wall_s: float) -> dict:
    t0 = time.perf_counter()
    budget = json.loads((out / "plan.json").read_text())["budget"]
    res = measure_all(out, budget, runs)
    figures = make_figures(out, budget, res, get_budget(budget).animate)
    runs_wall = sum(load_summary(out, s.name)["wall_s"] for s in specs)
    total = max(time.perf_counter() - t0 + wall_s, runs_wall)
    return save_results(out, specs, runs, total, {}, res, figures, lambda r: goals(r) + [_budget_goal(budget, total)],
                        _markdown)
