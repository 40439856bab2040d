"""results.md, results.json and figures of the report reproduction (layout of report chapter 3)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from neuroarm.reproduce import figures as figs
from neuroarm.reproduce.markdown import table
from neuroarm.reproduce.report.measure import comparisons
from neuroarm.reproduce.report.plan import PUBLISHED
from neuroarm.reproduce.runs import save_results
from neuroarm.reproduce.stats import describe


def _ms(stat: dict, scale: float = 100.0, digits: int = 2) -> str:
    return f"{stat['mean'] * scale:.{digits}f} ± {stat['std'] * scale:.{digits}f}"


def make_figures(out: Path, res: dict, ep: dict, runs: int) -> list[str]:
    d = out / "figures"
    d.mkdir(exist_ok=True)
    n = lambda s: [f"{s}-{k}" for k in range(runs)]  # noqa: E731
    figs.fitness_curves(out, {"NEAT": n("neat-reach"), "MLP + CMA-ES": n("cma-reach")}, d / "fig3_3_fitness_reach.png")
    figs.fitness_curves(out, {"NEAT": n("neat-obst"), "MLP + CMA-ES": n("cma-obst")}, d / "fig3_9_fitness_obstacles.png")
    figs.fitness_map(ep["nn-reach"]["targets"], ep["nn-reach"]["fitness"], d / "fig3_4_fitness_map_reach.png",
                     f"best NEAT network, no obstacles ({res['best']['neat-reach']})")
    figs.fitness_map(ep["nn-obst"]["targets"], ep["nn-obst"]["fitness"], d / "fig3_10_fitness_map_obstacles.png",
                     f"best NEAT network, obstacles ({res['best']['neat-obst']})")
    k = int(np.argsort(ep["nn-reach"]["fitness"])[len(ep["nn-reach"]["fitness"]) // 2])  # median target
    figs.joint_traces({"NN": ep["nn-reach"]["qs"][:, k], "IK": ep["ik"]["qs"][:, k]}, d / "fig3_5_joint_traces.png",
                      f"training target {k}: best NEAT network vs analytical IK")
    figs.paths_3d({"NN": ep["nn-reach"]["tools"][:, k], "potential field": ep["pf"]["tools"][:, k]},
                  ep["nn-reach"]["targets"][k], d / "fig3_6_paths_nn_vs_potential_field.png", f"training target {k}")
    k = int(np.argsort(ep["nn-obst"]["fitness"])[len(ep["nn-obst"]["fitness"]) // 2])
    figs.paths_3d({"NN": ep["nn-obst"]["tools"][:, k], "path planner": ep["planner"]["tools"][:, k]},
                  ep["nn-obst"]["targets"][k], d / "fig3_11_paths_nn_vs_path_planner.png", f"obstacle scenario {k}",
                  obstacle=ep["nn-obst"]["obstacles"][k, 0])
    for sfx, base, label in (("reach", "pf", "potential field"), ("obst", "planner", "path planner")):  # short protocols
        e = ep[f"nn-{sfx}-short"]
        k = int(np.argsort(e["fitness"])[len(e["fitness"]) // 2])
        figs.paths_3d({"NN": e["tools"][:, k], label: ep[f"{base}-short"]["tools"][:, k]}, e["targets"][k],
                      d / f"fig_short_{sfx}_paths_nn_vs_{base}.png", f"short scenario {k} (median fitness)",
                      obstacle=None if e["obstacles"] is None else e["obstacles"][k, 0])
    return sorted((p.name for p in d.glob("*.png")), key=figs.figure_order)


def goals(res: dict) -> list[dict]:
    bm, b = res["best_metrics"], res["baselines"]
    ir, io = res["imp-reach"]["test"], res["imp-obst"]["test"]  # 1000 unseen targets / scenarios
    rows = [
        ("best network, no obstacles: final distance <= 4.43 cm", bm["nn-reach"]["mean_distance_m"] * 100, 4.43, "le"),
        ("best network, obstacles: final distance <= 10.43 cm", bm["nn-obst"]["mean_distance_m"] * 100, 10.43, "le"),
        ("best network, obstacles: >= 59/96 scenarios without collision", bm["nn-obst"]["avoided"], 59, "ge"),
        ("potential field about 0.84 cm (ours, cm)", b["pf"]["mean_distance_m"] * 100, None, None),
        ("path planner about 2.83 cm (ours, cm)", b["planner"]["mean_distance_m"] * 100, None, None),
        ("improved, no obstacles (test): mean final distance <= 1.0 cm", ir["mean_distance_m"]["mean"] * 100, 1.0, "le"),
        ("improved, no obstacles (test): path within 10% of the straight line", ir["path_to_straight_ratio"]["mean"], 1.10, "le"),
        ("improved, obstacles (test): mean final distance <= 2.0 cm", io["mean_distance_m"]["mean"] * 100, 2.0, "le"),
        ("improved, obstacles (the 96 faithful-protocol scenarios): >= 94/96 reached without collision",
         res["imp-obst"]["report"]["reached_without_collision"]["mean"], 94, "ge"),
        ("improved, obstacles (the 96 faithful-protocol scenarios): mean path without collisions shorter than the path planner's (cm)",
         res["imp-obst"]["report"]["mean_path_length_no_collision_m"]["mean"] * 100,
         b["planner"]["mean_path_length_no_collision_m"] * 100, "le"),
        ("improved, fresh scenarios, no obstacles: <= 1.0 cm", res["fresh"]["imp-reach"]["mean_distance_m"]["mean"] * 100, 1.0, "le"),
        ("improved, fresh scenarios, obstacles: <= 2.0 cm", res["fresh"]["imp-obst"]["mean_distance_m"]["mean"] * 100, 2.0, "le"),
        ("improved, fresh scenarios, obstacles: >= 94/96 reached without collision",
         res["fresh"]["imp-obst"]["reached_without_collision"]["mean"], 94, "ge"),
    ]
    pf, pl = b["pf-short"], b["planner-short"]
    rows += [  # the short faithful protocols (issue 20): scenarios as long as the report's tables imply
        ("short, no obstacles: best network <= 4.43 cm", bm["nn-reach-short"]["mean_distance_m"] * 100, 4.43, "le"),
        ("short: potential field within 50 % of 0.84 cm", pf["mean_distance_m"] * 100, (0.42, 1.26), "in"),
        ("short: potential field's path within 10 % of 31.04 cm (the calibration)", pf["mean_path_length_m"] * 100,
         (27.94, 34.14), "in"),
        ("short, obstacles: best network <= 10.43 cm", bm["nn-obst-short"]["mean_distance_m"] * 100, 10.43, "le"),
        ("short, obstacles: >= 59/96 scenarios without collision", bm["nn-obst-short"]["avoided"], 59, "ge"),
        ("short: path planner within 50 % of 2.83 cm", pl["mean_distance_m"] * 100, (1.415, 4.245), "in"),
        ("short: path planner's path within 25 % of 69.45 cm", pl["mean_path_length_m"] * 100, (52.09, 86.81), "in"),
        ("wide, obstacles: best NEAT network's fitness >= 0.70", bm["nn-obst"]["mean_fitness"], 0.70, "ge"),
    ]
    out = []
    for goal, value, limit, how in rows:
        met = None if how is None else bool(
            value <= limit if how == "le" else value >= limit if how == "ge" else limit[0] <= value <= limit[1])
        out.append({"goal": goal, "measured": float(value), "limit": limit, "met": met})
    return out


def _markdown(res: dict, info: dict, figures: list[str]) -> str:
    bm, b, P = res["best_metrics"], res["baselines"], PUBLISHED
    md = [f"# Report reproduction ({info['budget']} budget)", "",
          f"{info['runs']} runs per setting; NEAT {info['neat_generations']} generations of 150 "
          f"({info['neat_evals']} evaluations), MLP + CMA-ES at the same number of evaluations; "
          f"{info['runs_wall_s']:.0f} s of evolution in all ({info['n_runs']} runs), {info['wall_s']:.0f} s of wall "
          "time in the invocation that wrote this file. Distances and paths in cm on the training "
          "scenarios of the faithful protocols (our samples of the report's protocol, as the report's comparisons "
          "use its training set), fitness = 0.6 TDR + 0.4 PLR (0 on a collision).", "",
          "## All runs (mean ± std over runs of each run's best network, faithful-protocol training scenarios)", ""]
    rows = []
    for s, label in (("neat-reach", "NEAT, no obstacles"), ("cma-reach", "MLP + CMA-ES, no obstacles"),
                     ("neat-obst", "NEAT, obstacles"), ("cma-obst", "MLP + CMA-ES, obstacles"),
                     ("neat-reach-short", "NEAT, no obstacles, short"), ("neat-obst-short", "NEAT, obstacles, short")):
        m = res[s]["train"]
        rows.append([label, _ms(m["mean_fitness"], 1, 3), _ms(m["mean_distance_m"]), _ms(m["mean_path_length_m"]),
                     _ms(m["reached_without_collision"], 1, 1), _ms(m["collisions"], 1, 1)])
    md += table(["setting", "fitness", "final distance", "path length", "reached (5 cm, no hit)", "collisions"], rows)
    md += ["", f"- CMA-ES fitness > NEAT fitness, no obstacles: {describe(res['tests']['cma-es > neat fitness (no obstacles)'])}",
           f"- CMA-ES fitness > NEAT fitness, obstacles: {describe(res['tests']['cma-es > neat fitness (obstacles)'])}",
           "", "## §3.1 No obstacles: best network vs IK and potential field (Tables 3.1, 3.2; Figs. 3.3-3.6)", ""]
    jd = res["ik_joint_distance_deg"]
    md += table(["distance (deg)", "joint 1 (report / ours)", "joint 2", "joint 3"],
                 [[k, *(f"{P['ik_joint_distance_deg'][k][j]:.2f} / {jd[k][j]:.2f}" for j in range(3))] for k in ("L1", "L2", "Linf")])
    md += [""] + table(["controller", "path (report)", "path (ours)", "final distance (report)", "final distance (ours)", "fitness (ours)"],
                        [["best network (NEAT)", f"{P['reach']['path_cm']:.2f}", f"{bm['nn-reach']['mean_path_length_m'] * 100:.2f}",
                          f"{P['reach']['distance_cm']:.2f}", f"{bm['nn-reach']['mean_distance_m'] * 100:.2f}", f"{bm['nn-reach']['mean_fitness']:.3f}"],
                         ["potential field", f"{P['potential_field']['path_cm']:.2f}", f"{b['pf']['mean_path_length_m'] * 100:.2f}",
                          f"{P['potential_field']['distance_cm']:.2f}", f"{b['pf']['mean_distance_m'] * 100:.2f}", f"{b['pf']['mean_fitness']:.3f}"],
                         ["analytical IK", "—", f"{b['ik']['mean_path_length_m'] * 100:.2f}", "—",
                          f"{b['ik']['mean_distance_m'] * 100:.2f}", f"{b['ik']['mean_fitness']:.3f}"]])
    md += ["", "## §3.2 Obstacles: best network vs path planner (Table 3.3; Figs. 3.9-3.11)", ""]
    md += table(["controller", "path (report)", "path (ours)", "final distance (report)", "final distance (ours)",
                  "without collision /96 (report / ours)", "reached without collision /96 (ours)"],
                 [["best network (NEAT)", f"{P['obstacles']['path_cm']:.2f}", f"{bm['nn-obst']['mean_path_length_m'] * 100:.2f}",
                   f"{P['obstacles']['distance_cm']:.2f}", f"{bm['nn-obst']['mean_distance_m'] * 100:.2f}",
                   f"{P['obstacles']['reached']} / {bm['nn-obst']['avoided']}", str(bm["nn-obst"]["reached_without_collision"])],
                  ["path planner", f"{P['path_planner']['path_cm']:.2f}", f"{b['planner']['mean_path_length_m'] * 100:.2f}",
                   f"{P['path_planner']['distance_cm']:.2f}", f"{b['planner']['mean_distance_m'] * 100:.2f}",
                   f"— / {b['planner']['avoided']}", str(b["planner"]["reached_without_collision"])]])
    md += ["", "## Wide and short faithful-protocol scenarios beside the report (issue 20)", "",
           "Our scenarios are samples of the report's protocol, not its published scenarios (it gives none). "
           "Wide: targets anywhere in the report's reach space (`report-reach`, `report-obstacles`); short: "
           "targets near the start, calibrated so that the potential field's path matches the report's "
           "(`report-reach-short`, `report-obstacles-short`; docs/protocols.md). Covered: the share of the "
           "start distance covered (the report's TargetDistanceRatio), mean over scenarios.", ""]
    md += table(["controller", "report: final / path (cm), fitness", "wide: start / final / path (cm)", "wide: fitness, covered",
                  "short: start / final / path (cm)", "short: fitness, covered"], [
        [label, pub, *_scale_free(res, key)] for label, pub, key in (
            ("best NEAT network, no obstacles", f"{P['reach']['distance_cm']:.2f} / {P['reach']['path_cm']:.2f}, {P['reach']['fitness']:.2f}", "nn-reach"),
            ("potential field", f"{P['potential_field']['distance_cm']:.2f} / {P['potential_field']['path_cm']:.2f}", "pf"),
            ("analytical IK", "—", "ik"),
            ("best NEAT network, obstacles", f"{P['obstacles']['distance_cm']:.2f} / {P['obstacles']['path_cm']:.2f}, {P['obstacles']['fitness']:.2f}", "nn-obst"),
            ("path planner", f"{P['path_planner']['distance_cm']:.2f} / {P['path_planner']['path_cm']:.2f}", "planner"))])
    md += ["", "## Beyond the report: improved protocols (MLP + CMA-ES, mean ± std over runs)", ""]
    md += ["Each run's network on its protocol's training set, on the faithful protocol's training scenarios "
           "(our samples of the report's protocol: 168 targets, 96 scenarios; \"faithful-protocol\") and on as many fresh ones drawn with another seed. The last row is "
           "the obstacle controller with the network's output removed: its base step and safety filter alone. "
           "With the filter a collision cannot end an episode: a step the collision check flags is held "
           "instead, and the last column counts the episodes in which that happened (the arm then waits "
           "there: the controller has no memory).", ""]
    rows = []
    for s, proto in (("imp-reach", "report-reach-improved"), ("imp-obst", "report-obstacles-improved")):
        for label, m in (("training set", res[s]["train"]), ("faithful-protocol", res[s]["report"]),
                         (f"fresh (seed {res['fresh'][s]['targets_seed']})", res["fresh"][s])):
            held = _ms(m["held_episodes"], 1, 1) if "held_episodes" in m else "—"  # (run summaries before it)
            rows.append([proto, label, _ms(m["mean_distance_m"]), _ms(m["path_to_straight_ratio"], 1, 3),
                         _ms(m["mean_path_length_m"]), _ms(m["reached_without_collision"], 1, 1), _ms(m["collisions"], 1, 1),
                         held])
    z = b["imp-obst-zero"]
    rows.append(["report-obstacles-improved, network output zeroed", "faithful-protocol", f"{z['mean_distance_m'] * 100:.2f}",
                 f"{z['path_to_straight_ratio']:.3f}", f"{z['mean_path_length_m'] * 100:.2f}",
                 str(z["reached_without_collision"]), str(z["collisions"]), str(z["held_episodes"])])
    md += table(["protocol", "scenarios", "final distance", "path / straight line", "path", "reached (5 cm, no hit)",
                  "collisions", "held by the safety filter (episodes)"], rows)
    md += ["", "## Goals", ""] + table(["goal", "measured", "met"],
                                        [[g["goal"], f"{g['measured']:.2f}", "—" if g["met"] is None else ("yes" if g["met"] else "**no**")]
                                         for g in info["goals"]])
    md += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figures]
    return "\n".join(md) + "\n"


def _scale_free(res: dict, key: str) -> list[str]:
    """Wide and short cells of one controller: start / final distance / path (cm), fitness and distance covered."""
    cells = []
    for k in (key, f"{key}-short"):
        m = res["best_metrics"].get(k) or res["baselines"][k]
        cells += [f"{m['mean_start_distance_m'] * 100:.1f} / {m['mean_distance_m'] * 100:.2f} / {m['mean_path_length_m'] * 100:.2f}",
                  f"{m['mean_fitness']:.3f}, {m['distance_covered']:.1%}"]
    return cells


def write_results(out: Path, specs, runs: int, wall_s: float) -> dict:
    t0 = time.perf_counter()
    res, ep = comparisons(out, runs)
    figures = make_figures(out, res, ep, runs)
    neat = next(s.config["evals"] for s in specs if s.name == "neat-reach-0")
    return save_results(out, specs, runs, wall_s + time.perf_counter() - t0,
                        {"neat_evals": neat, "neat_generations": neat // 150}, res, figures, goals, _markdown)
