"""results.md, results.json and figures of the thesis reproduction (layout of thesis chapter 5)."""

from __future__ import annotations

import time
from pathlib import Path

from neuroarm.reproduce import figures as figs
from neuroarm.reproduce.markdown import table
from neuroarm.reproduce.runs import save_results
from neuroarm.reproduce.stats import describe
from neuroarm.reproduce.thesis.measure import comparisons
from neuroarm.reproduce.thesis.plan import PUBLISHED


def _cm(stat: dict) -> str:
    return f"{stat['mean'] * 100:.2f} ± {stat['std'] * 100:.2f}"


def _pub(key: str, field: str) -> str:
    p = PUBLISHED.get(key, {})
    if field not in p:
        return "—"
    std = p.get(f"{field}_std")
    return f"{p[field] * 100:.2f}" + (f" ± {std * 100:.2f}" if std is not None else "")


def make_figures(out: Path, res: dict, runs: int) -> list[str]:
    d = out / "figures"
    d.mkdir(exist_ok=True)
    n = lambda prefix: [f"{prefix}-{k}" for k in range(runs)]  # noqa: E731
    ss = res["singlestep"]
    figs.boxplot({a.upper() if a != "cmaes" else "CMA-ES": ss[a]["test"]["values"] for a in ("de", "pso", "cmaes")},
                 d / "fig5_1_singlestep_algorithms.png", title="single-step, unseen targets")
    figs.convergence(out, {"DE": n("ss-de"), "PSO": n("ss-pso"), "CMA-ES": n("ss-cmaes")}, d / "fig5_2_singlestep_convergence.png")
    figs.convergence(out, {"single-step": n("ss-cmaes"), "multi-step (relative)": n("ms"),
                           "multi-step (no relative)": n("msnorel")}, d / "fig5_3_multistep_convergence.png")
    figs.train_vs_test({"single-step": (ss["cmaes"]["train"]["values"], ss["cmaes"]["test"]["values"]),
                        "multi-step (relative)": (res["multistep"]["train"]["values"], res["multistep"]["test"]["values"])},
                       d / "fig5_4_generalisation.png")
    figs.boxplot({"single-step": ss["cmaes"]["test"]["values"], "multi-step\n(no relative)": res["multistep-norel"]["test"]["values"],
                  "multi-step\n(relative)": res["multistep"]["test"]["values"]}, d / "fig5_5_single_vs_multi.png")
    figs.imitation(out, n("im"), d / "fig5_6_imitation.png")
    figs.imitation_vs_singlestep(out, n("im"), n("ss-cmaes"), d / "fig5_7_imitation_vs_singlestep.png")
    figs.convergence(out, {"no seed": n("ss-cmaes"), "imitation seed": n("ssseed")}, d / "fig5_8_seeded.png")
    for key, fig in (("singlestep", "fig5_9_disabled_singlestep.png"), ("multistep", "fig5_10_disabled_multistep.png")):
        dis = res["disabled"][key]
        figs.boxplot({("none" if j == "none" else f"joint {j}"): v["values"] for j, v in dis.items()}, d / fig,
                     ylabel="test mean distance (cm)", title=f"{key}: one joint disabled at test time")
    for key, fig in (("singlestep", "fig5_11_joint6_singlestep.png"), ("multistep", "fig5_11_joint6_multistep.png")):
        base = ss["cmaes"] if key == "singlestep" else res["multistep"]
        figs.boxplot({"I: all joints": base["test"]["values"], "II: joint 6\ndisabled at test": res["disabled"][key]["6"]["values"],
                      "III: trained\nwithout joint 6": res[f"{key}-noj6"]["test"]["values"]}, d / fig, title=key)
    return sorted((p.name for p in d.glob("*.png")), key=figs.figure_order)


def goals(res: dict) -> list[dict]:
    """The issue's quality goals, each with the measured figure (metres)."""
    rows = [("Table 5.2 single-step test <= 2.72 cm", res["singlestep"]["cmaes"]["test"]["mean"], 0.0272),
            ("Table 5.2 multi-step test <= 1.65 cm", res["multistep"]["test"]["mean"], 0.0165),
            ("Table 5.2 multi-step (no relative) test <= 3.94 cm", res["multistep-norel"]["test"]["mean"], 0.0394),
            ("§5.5 final single-step test <= 1.9 cm", res["final-singlestep"]["test"]["mean"], 0.019),
            ("§5.5 final multi-step test <= 1.5 cm", res["final-multistep"]["test"]["mean"], 0.015),
            ("improved single-step test <= 1.0 cm", res["singlestep-improved"]["test"]["mean"], 0.010),
            ("improved single-step, fresh targets <= 1.0 cm", res["fresh"]["singlestep-improved"]["mean"], 0.010),
            ("improved multi-step test <= 0.5 cm", res["multistep-improved"]["test"]["mean"], 0.005),
            ("improved multi-step, fresh targets <= 0.5 cm", res["fresh"]["multistep-improved"]["mean"], 0.005)]
    return [{"goal": g, "measured_m": v, "limit_m": lim, "met": bool(v <= lim)} for g, v, lim in rows]


def _markdown(res: dict, info: dict, figures: list[str]) -> str:
    ss = res["singlestep"]
    t = res["tests"]
    md = [f"# Thesis reproduction ({info['budget']} budget)", "",
          f"{info['runs']} runs per setting; {info['evals']} evaluations per run ({info['final_evals']} for §5.5); "
          f"{info['runs_wall_s']:.0f} s of evolution in all (the runs' own wall times, {info['n_runs']} runs), "
          f"{info['wall_s']:.0f} s of wall time in the invocation that wrote this file. Costs are mean tool–target "
          "distances in cm (mean ± std over runs; test = 1000 unseen targets). Published values: thesis Table 5.2 and §5.5; "
          "Table 5.1's DE / PSO figures are not in the thesis text.", "",
          "## §5.1 Single-step: CMA-ES vs DE vs PSO (Table 5.1, Figs. 5.1, 5.2)", ""]
    md += table(["algorithm", "train (ours)", "test (ours)", "test (thesis)"],
                 [[a, _cm(ss[a]["train"]), _cm(ss[a]["test"]), _pub("singlestep", "test") if a == "cmaes" else "not in text"]
                  for a in ("cmaes", "de", "pso")])
    md += ["", f"- CMA-ES < DE: {describe(t['cmaes < de (single-step test)'])}",
           f"- CMA-ES < PSO: {describe(t['cmaes < pso (single-step test)'])}", "",
           "## §5.2 Single-step vs multi-step (Table 5.2, Figs. 5.3-5.5)", ""]
    rows = [("single-step", ss["cmaes"], "singlestep"), ("multi-step (relative position)", res["multistep"], "multistep"),
            ("multi-step (no relative position)", res["multistep-norel"], "multistep-norel")]
    md += table(["approach", "train (thesis)", "train (ours)", "test (thesis)", "test (ours)"],
                 [[lab, _pub(k, "train"), _cm(s["train"]), _pub(k, "test"), _cm(s["test"])] for lab, s, k in rows])
    md += ["", f"- multi-step < single-step: {describe(t['multi-step < single-step (test)'])}",
           f"- single-step < multi-step without relative position: {describe(t['single-step < multi-step without relative (test)'])}",
           "", "## §5.3 Imitation and seeding (Figs. 5.6-5.8)", ""]
    md += table(["setting", "train (ours)", "test (ours)"],
                 [["imitation network on the single-step task", _cm(res["imitation"]["train"]), _cm(res["imitation"]["test"])],
                  ["single-step, no seed", _cm(ss["cmaes"]["train"]), _cm(ss["cmaes"]["test"])],
                  ["single-step, imitation seed", _cm(res["seeded-singlestep"]["train"]), _cm(res["seeded-singlestep"]["test"])]])
    md += ["", f"- single-step < imitation (thesis: imitation significantly worse): {describe(t['single-step < imitation (test distance)'])}",
           f"- seeded vs unseeded (thesis: no significant difference): {describe(t['seeded vs unseeded single-step (test)'])}",
           "", "## §5.4 Disabled joints (Figs. 5.9-5.11)", ""]
    dis = res["disabled"]
    md += table(["disabled at test time", "single-step test", "multi-step test"],
                 [[j, _cm(dis["singlestep"][j]), _cm(dis["multistep"][j])] for j in dis["singlestep"]])
    md += ["", "Joint 6 (Fig. 5.11):", ""]
    md += table(["network", "single-step test", "multi-step test"],
                 [["I: trained with all joints", _cm(ss["cmaes"]["test"]), _cm(res["multistep"]["test"])],
                  ["II: all joints, joint 6 disabled at test", _cm(dis["singlestep"]["6"]), _cm(dis["multistep"]["6"])],
                  ["III: trained without joint 6", _cm(res["singlestep-noj6"]["test"]), _cm(res["multistep-noj6"]["test"])]])
    md += ["", "## §5.5 Final networks", ""]
    md += table(["network", "test (thesis)", "test (ours)"],
                 [["single-step, imitation seed", _pub("final-singlestep", "test"), _cm(res["final-singlestep"]["test"])],
                  ["multi-step", _pub("final-multistep", "test"), _cm(res["final-multistep"]["test"])]])
    md += ["", "## Beyond the thesis: improved protocols", ""]
    md += table(["protocol", "train", "test", f"fresh targets (seed {res['fresh']['multistep-improved']['targets_seed']})"],
                 [[f"thesis-{k}", _cm(res[k]["train"]), _cm(res[k]["test"]), _cm(res["fresh"][k])]
                  for k in ("singlestep-improved", "multistep-improved")])
    md += ["", "## Goals", ""] + table(["goal", "measured (cm)", "met"],
                                        [[g["goal"], f"{g['measured_m'] * 100:.2f}", "yes" if g["met"] else "**no**"]
                                         for g in info["goals"]])
    md += ["", "## Figures", ""] + [f"![{f}](figures/{f})" for f in figures]
    return "\n".join(md) + "\n"


def write_results(out: Path, specs, runs: int, wall_s: float) -> dict:
    t0 = time.perf_counter()
    res = comparisons(out, runs)
    figures = make_figures(out, res, runs)
    evals = {s.name: s.config["evals"] for s in specs}
    return save_results(out, specs, runs, wall_s + time.perf_counter() - t0,
                        {"evals": evals["ss-cmaes-0"], "final_evals": evals["final-ms-0"]}, res, figures, goals, _markdown)
