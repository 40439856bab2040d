"""results.md, results.json, figures and one animation per scenario of ``reproduce beyond``."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.reproduce import beyond as B  # noqa: E402
from neuroarm.reproduce.runs import load_summary, run_dir, save_results  # noqa: E402

PARTS = ("tracking", "moving_obstacles", "noise", "failures", "other_arms", "dynamics")


def _cm(stat, digits: int = 2) -> str:
    """'mean ± std' in cm of a mean_std dict, or one value in m."""
    if isinstance(stat, dict):
        return f"{stat['mean'] * 100:.{digits}f} ± {stat['std'] * 100:.{digits}f}"
    return f"{stat * 100:.{digits}f}"


def _pct(stat) -> str:
    if isinstance(stat, dict):
        return f"{stat['mean'] * 100:.1f} ± {stat['std'] * 100:.1f} %"
    return f"{stat * 100:.1f} %"


def _table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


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
        ("two moving obstacles: >= 95 % of episodes within 2 cm without collision (networks, %)",
         m2["nets"]["reached_no_collision"]["mean"] * 100, 95.0, "ge"),
        ("two moving obstacles: networks' rate above the potential-field planner's (%)",
         m2["nets"]["reached_no_collision"]["mean"] * 100, m2["planner"]["reached_no_collision"] * 100, "ge"),
        ("sensor noise 1 cm: noise-trained networks' final distance <= 2 x their noise-free one (ratio)",
         s["noisy"][i1]["mean"] / s["noisy"][i0]["mean"], 2.0, "le"),
        (f"any one locked joint: within 1.5 x the best reachable distance (worst: joint {worst['joint']}, ratio)",
         worst["fail"]["mean"] / max(worst["best_reachable_m"], 1e-12), 1.5, "le"),
    ]
    out = []
    for goal, value, limit, how in rows:
        met = bool(value <= limit if how == "le" else value >= limit)
        out.append({"goal": goal, "measured": float(value), "limit": float(limit), "met": met})
    return out


def _budget_goal(budget: str, seconds: float) -> dict:
    return {"goal": "--budget paper <= 60 minutes on 2 cores (s: the longer of this invocation and all runs' evolution)",
            "measured": float(seconds), "limit": 3600.0, "met": bool(seconds <= 3600) if budget == "paper" else None}


def _curves_figure(path: Path, series: dict, xlabel: str, ylabel: str, title: str, x=None, log: bool = False) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, ys in series.items():
        ax.plot(np.arange(len(ys)) if x is None else x, ys, "o-" if x is not None else "-", label=label, ms=4)
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _bars(path: Path, groups: list[str], series: dict, ylabel: str, title: str) -> None:
    fig, ax = plt.subplots(figsize=(7, 4))
    w = 0.8 / len(series)
    for i, (label, ys) in enumerate(series.items()):
        ax.bar(np.arange(len(groups)) + (i - (len(series) - 1) / 2) * w, ys, w, label=label)
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set(ylabel=ylabel, title=title)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def make_figures(out: Path, res: dict) -> list[str]:
    d = out / "figures"
    d.mkdir(exist_ok=True)
    t = res["tracking"]
    _curves_figure(d / "tracking_error_over_time.png", {"network (run 0)": np.array(t["curve_net"]) * 100,
                                                         "IK re-solving every step": np.array(t["curve_ik"]) * 100},
                   "step (0.1 s)", "mean tool-target distance (cm)", "target moving at 10 cm/s", log=True)
    mo = res["moving_obstacles"]
    _bars(d / "moving_obstacles.png", ["1-3 spheres, some moving", "two moving spheres"],
          {"networks": [mo[k]["nets"]["reached_no_collision"]["mean"] * 100 for k in ("mixed", "two_moving")],
           "potential-field planner": [mo[k]["planner"]["reached_no_collision"] * 100 for k in ("mixed", "two_moving")]},
          "episodes within 2 cm, no collision (%)", "moving obstacles")
    for kind, unit in (("sensor", "cm"), ("actuation", "deg per step")):
        c = res["noise"][kind]
        _curves_figure(d / f"noise_{kind}.png", {
            "evolved with noise": [r["mean"] * 100 for r in c["noisy"]],
            "evolved without noise": [r["mean"] * 100 for r in c["clean"]],
            "analytical IK": np.array(c["ik"]) * 100, "potential field": np.array(c["pf"]) * 100},
            f"{kind} noise std ({unit})", "mean final distance (cm)", f"degradation under {kind} noise", x=c["levels"], log=True)
    rows = res["failures"]["rows"]
    _bars(d / "failures.png", ["none" if r["joint"] is None else f"joint {r['joint']}" for r in rows],
          {"trained with failures": [r["fail"]["mean"] * 100 for r in rows],
           "thesis-style (trained intact)": [r["thesis"]["mean"] * 100 for r in rows],
           "best reachable (numerical IK)": [r["best_reachable_m"] * 100 for r in rows]},
          "mean final distance (cm)", "one joint locked for the whole episode (thesis arm)")
    return sorted(p.name for p in d.glob("*.png"))


def _net_trace(run: Path, targets, obstacles=None, world=None, key=None, change=None):
    from neuroarm.evaluate import rollout_trace

    task, controller, params = B._net(run)
    task = dataclasses.replace(task, **(change or {}))
    ep, tr = rollout_trace(task, controller, params, jnp.asarray(targets, jnp.float32), obstacles, None, world, key)
    return task, ep, tr


def _animate(path: Path, task, ep, tr, moving: bool) -> None:
    from neuroarm.viz.animate import animate_episodes

    obstacles = None if not task.n_obstacles else np.asarray(tr.obstacles[:, 0]) if moving else np.asarray(tr.obstacles[0, 0])
    animate_episodes(task.arm, np.asarray(tr.qs[:, 0]), np.asarray(tr.tools[:, 0]),
                     np.asarray(tr.targets[:, 0]) if moving else np.asarray(tr.targets[0, 0]), path, obstacles,
                     np.asarray(ep.steps[0]))


def make_animations(out: Path, n: int = 3) -> list[str]:
    """One GIF per scenario family, ``n`` episodes each, of run 0 of its setting."""
    from neuroarm.arms import get_arm
    from neuroarm.evaluate import World
    from neuroarm.experiments.protocols import TEST_SEED, get_protocol
    from neuroarm.tasks.worlds import locked_joint

    d = out / "animations"
    d.mkdir(exist_ok=True)
    p = get_protocol("beyond-tracking")
    targets = p.test_targets()[:n]
    _, world = p.world_for(targets, TEST_SEED + 2)
    _animate(d / "tracking.gif", *_net_trace(run_dir(out, "track-0"), targets, world=world), moving=True)
    targets, obstacles, world = B.sphere_scenarios(get_protocol("beyond-moving-obstacles"), B.GOAL_SCENARIO_SEED, 2, 2)
    world = jax.tree.map(lambda a: a[:n], world)
    _animate(d / "two_moving_spheres.gif", *_net_trace(run_dir(out, "mobs-0"), targets[:n], obstacles[:n], world),
             moving=True)
    targets = get_protocol("beyond-noise").test_targets()[:n]
    _animate(d / "sensor_noise_1cm.gif", *_net_trace(run_dir(out, "noisy-0"), targets, key=jax.random.PRNGKey(TEST_SEED + 3),
                                                      change={"sensor_noise": 0.01, "actuation_noise": 0.0}), moving=True)
    pf = get_protocol("beyond-failures")
    targets = pf.test_targets()[:n]
    world = World(free=jnp.asarray(locked_joint(n, 6, 1)))
    _animate(d / "joint2_locked.gif", *_net_trace(run_dir(out, "fail-0"), targets, world=world), moving=False)
    ar = get_protocol("arm-reach")
    for setting, arm in (("puma", "puma560"), ("ur5", "ur5")):
        _animate(d / f"{arm}.gif", *_net_trace(run_dir(out, f"{setting}-0"), ar.test_targets(get_arm(arm))[:n]),
                 moving=False)
    return sorted(p.name for p in d.glob("*.gif"))


def _markdown(res: dict, info: dict, figures: list[str]) -> str:
    t, mo, fl, arms, dyn = res["tracking"], res["moving_obstacles"], res["failures"], res["other_arms"], res["dynamics"]
    md = [f"# Beyond the studies ({info['budget']} budget)", "",
          f"{info['runs']} runs per setting (MLP + CMA-ES); {info['runs_wall_s']:.0f} s of evolution in all "
          f"({info['n_runs']} runs), {info['wall_s']:.0f} s of wall time in the invocation that wrote this file. "
          "Networks: mean ± std over runs; baselines: one deterministic controller. Every controller runs through "
          "the same task step on the same scenarios. One step is 0.1 s.", "",
          f"## 1. Moving target (10 cm/s; {t['n_scenarios']} test paths, error = mean distance over steps 21-40)", ""]
    md += _table(["controller", "tracking error", "final distance"],
                 [["networks (beyond-tracking)", _cm(t["nets"]["tracking_error_m"]), _cm(t["nets"]["mean_distance_m"])],
                  ["analytical IK, re-solved every step (±5°)", _cm(t["ik"]["tracking_error_m"]), _cm(t["ik"]["mean_distance_m"])]])
    md += ["", "## 2. Moving obstacles (1-3 spheres between start and target; moving ones cross the path at 5-10 cm/s)", ""]
    rows = []
    for k, label in (("mixed", "test set: 1-3 spheres, about half moving"), ("two_moving", "two moving spheres")):
        r = mo[k]
        rows.append([label, "networks", _pct(r["nets"]["reached_no_collision"]), _pct(r["nets"]["collided"]),
                     _cm(r["nets"]["mean_distance_m"]), f"{r['nets']['held_episodes']['mean']:.1f}"])
        rows.append([label, "potential-field planner", _pct(r["planner"]["reached_no_collision"]),
                     _pct(r["planner"]["collided"]), _cm(r["planner"]["mean_distance_m"]), "—"])
    md += _table(["scenarios (1000)", "controller", "within 2 cm, no collision", "collided", "final distance",
                  "episodes held by the filter"], rows)
    md += ["", "## 3. Noise (report arm, 1000 test targets; final distance, cm)", ""]
    for kind, unit in (("sensor", "cm"), ("actuation", "deg")):
        c = res["noise"][kind]
        md += _table([f"{kind} noise ({unit})", "evolved with noise", "evolved without", "analytical IK", "potential field"],
                     [[f"{lv:g}", _cm(c["noisy"][i]), _cm(c["clean"][i]), _cm(c["ik"][i]), _cm(c["pf"][i])]
                      for i, lv in enumerate(c["levels"])]) + [""]
    md += [f"## 4. One joint locked (thesis arm, {fl['n_targets']} test targets; mean final distance, cm)", ""]
    md += _table(["locked joint", "trained with failures", "thesis-style (trained intact)", "best reachable (mean / median)",
                  "ratio to best"],
                 [["none" if r["joint"] is None else str(r["joint"]), _cm(r["fail"]), _cm(r["thesis"]),
                   f"{r['best_reachable_m'] * 100:.3f} / {r['best_reachable_median_m'] * 100:.3f}",
                   f"{r['fail']['mean'] / max(r['best_reachable_m'], 1e-12):.1f}"] for r in fl["rows"]])
    md += ["", "## 5. Dynamics: MuJoCo replay (position servos, gravity compensated; first 200 test targets, cm)", ""]
    md += _table(["controller", "kinematic simulator", "MuJoCo"],
                 [[k, _cm(v["kinematic_m"]), _cm(v["mujoco_m"])] for k, v in dyn.items()])
    md += ["", "## 6. Other arms (arm-reach: 1000 poses within ±60° of the start on every joint)", ""]
    md += _table(["arm", "networks", "within 2 cm", "re-solving IK", "IK within 2 cm", "DH source"],
                 [[a, _cm(r["nets"]["mean_distance_m"]), _pct(r["nets"]["reached_no_collision"]), _cm(r["ik"]["mean_distance_m"]),
                   _pct(r["ik"]["reached_no_collision"]), r["source"]]
                  for a, r in arms.items()])
    md += ["", "## Goals", ""] + _table(["goal", "measured", "limit", "met"],
                                        [[g["goal"], f"{g['measured']:.3g}", f"{g['limit']:.3g}",
                                          "—" if g["met"] is None else ("yes" if g["met"] else "**no**")]
                                         for g in info["goals"]])
    md += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figures if f.endswith(".png")]
    md += ["", "## Animations", ""] + [f"![{f}](animations/{f})" for f in figures if f.endswith(".gif")]
    return "\n".join(md) + "\n"


def write_results(out: Path, specs, runs: int, wall_s: float) -> dict:
    t0 = time.perf_counter()
    res = {part: B.cached(out, part, lambda part=part: getattr(B, part)(out, runs)) for part in PARTS}
    figures = make_figures(out, res) + make_animations(out)

    budget = json.loads((out / "plan.json").read_text())["budget"]
    runs_wall = sum(load_summary(out, s.name)["wall_s"] for s in specs)
    total = max(time.perf_counter() - t0 + wall_s, runs_wall)

    def all_goals(r):
        return goals(r) + [_budget_goal(budget, total)]

    return save_results(out, specs, runs, total, {}, res, figures, all_goals, _markdown)
