"""Run report: ``report.md`` with a convergence curve, a final-distance histogram and 3D tool paths.

Drawn from what the run recorded (``metrics.jsonl``, ``evaluation.npz``'s test episodes and arm
polylines), so this module imports no JAX and simulates nothing: ``neuroarm report`` of a
finished run takes a few seconds. Only a run without recorded paths (an older neuroarm's) needs
its episodes rolled out again, by the ``simulate`` its caller passes."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.errors import UserError  # noqa: E402
from neuroarm.experiments.protocol_table import PROTOCOL_SPECS  # noqa: E402
from neuroarm.viz.episodes import draw_episodes  # noqa: E402
from neuroarm.viz.compare import config_rows  # noqa: E402
from neuroarm.viz.html import paths_figure, write_html  # noqa: E402


def _read_metrics(path: Path) -> dict[str, np.ndarray]:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not rows:
        raise UserError(f"{path}: no metrics yet")
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def plot_convergence(metrics: dict[str, np.ndarray], path: Path, objective: str = "distance") -> None:
    """Cost per generation: distance in cm (log scale), the report's fitness (= -cost), or the imitation MSE."""
    sign, scale, label = {"distance": (1, 100, "training cost: mean final distance (cm)"),
                          "report": (-1, 1, "training fitness: mean 0.6 TDR + 0.4 PLR"),
                          "imitation": (1, 1, "training cost: imitation MSE (rad²)"),
                          "report-improved": (1, 100, "training cost: distance + path excess + collisions (cm)"),
                          "tracking": (1, 100, "training cost: mean distance, second half (cm)"),
                          "scene": (1, 100, "training cost: distance + 10 cm a miss + path excess + collisions (cm)")}[objective]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(metrics["evals"], sign * metrics["best_so_far"] * scale, label="best so far")
    ax.plot(metrics["evals"], sign * metrics["best"] * scale, alpha=0.5, lw=0.8, label="best of generation")
    ax.plot(metrics["evals"], sign * metrics["mean"] * scale, alpha=0.5, lw=0.8, label="mean of generation")
    if sign > 0:
        ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel(label)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_histogram(distances_m: np.ndarray, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    d = distances_m * 100
    ax.hist(d, bins=40, color="tab:blue", alpha=0.8)
    ax.axvline(d.mean(), color="k", ls="--", label=f"mean {d.mean():.2f} cm")
    ax.axvline(np.median(d), color="tab:red", ls=":", label=f"median {np.median(d):.2f} cm")
    ax.set_xlabel("final tool-target distance on the test set (cm)")
    ax.set_ylabel("targets")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_paths(arms: np.ndarray, tools: np.ndarray, targets: np.ndarray, path: Path) -> None:
    """Tool paths (T+1, E, 3) m with the arm at its start and final poses (``arms`` (2, E, points, 3) m)."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    start = arms[0, 0]
    ax.plot(*start.T, "o-", color="0.5", lw=3, label="arm at start")
    for e in range(tools.shape[1]):
        (line,) = ax.plot(*tools[:, e].T, lw=1.5)
        ax.scatter(*targets[e], color=line.get_color(), marker="x", s=40)
        ax.plot(*arms[1, e].T, "-", color=line.get_color(), alpha=0.35, lw=2)
    pts = np.concatenate([start, tools.reshape(-1, 3), targets])
    lo, hi = pts.min(0), pts.max(0)
    ax.set_box_aspect(np.maximum(hi - lo, 1e-3))  # equal scale on all axes: the arm keeps its shape
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("tool paths (x: targets, faint: final arm pose)")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def recorded_episodes(ev, pick: np.ndarray):
    """Tool paths (T+1, n, 3) m, arm polylines (T+1, n, points, 3) m and steps (n,) of the test
    episodes ``pick`` as the run recorded them in ``evaluation.npz`` (``test_tools``,
    ``test_chains`` of the episodes ``test_chain_index``): the very episodes the histogram counts.
    ``None`` where it holds no such record (an older neuroarm's run, or other episodes asked for)."""
    if not {"test_tools", "test_chains", "test_chain_index"} <= set(ev.files):
        return None
    tools, arms = ev["test_tools"], ev["test_chains"]
    if not np.array_equal(ev["test_chain_index"], pick) or tools.shape[1] != len(ev["test_targets"]) \
            or arms.shape[:2] != (tools.shape[0], len(pick)):
        return None
    return tools[:, pick], arms, ev["test_steps"][pick]


def summary_table(summary: dict) -> tuple[list[str], list[list[str]]]:
    """Header and rows (train, test) of the run's headline numbers, formatted."""
    header = ["set", "targets", "mean (cm)", "median (cm)", "p95 (cm)", "within 1 cm", "within 5 cm", "mean path (cm)"]
    rows = [[name, str(m["n_targets"]), f"{m['mean_distance_m'] * 100:.2f}", f"{m['median_distance_m'] * 100:.2f}",
             f"{m['p95_distance_m'] * 100:.2f}", f"{m['success_1cm']:.1%}", f"{m['success_5cm']:.1%}",
             f"{m['mean_path_length_m'] * 100:.1f}"] for name, m in (("train", summary["train"]), ("test", summary["test"]))]
    return header, rows


def write_report(run_dir: str | Path, n_paths: int = 6, n_animated: int = 3, phase=lambda name: None,
                 simulate=None) -> Path:
    """Write ``report.md``, ``report.html`` (self-contained) and ``figures/*`` (PNG, and a GIF of
    ``n_animated`` of the ``n_paths`` plotted test episodes) for a finished run; returns report.md's path.
    ``phase(name)`` is told each step as it starts ("paths", "animation", "html"; progress display).
    ``simulate(run_dir, targets (n, 3), obstacles (n, K, 4) or None) -> (tools, arms, steps)`` rolls
    the plotted episodes out where the run recorded none (:func:`neuroarm.viz.animate.simulated_paths`);
    without it such a run is a UserError."""
    run_dir = Path(run_dir)
    summary_path = run_dir / "summary.json"
    if not summary_path.is_file():
        raise UserError(f"{run_dir}: no summary.json (the run has not finished)")
    summary = json.loads(summary_path.read_text())
    figs = run_dir / "figures"
    figs.mkdir(exist_ok=True)
    proto = PROTOCOL_SPECS.get(summary["protocol"])
    plot_convergence(_read_metrics(run_dir / "metrics.jsonl"), figs / "convergence.png",
                     proto.objective if proto else "distance")
    with np.load(run_dir / "evaluation.npz") as ev:
        test_d, test_targets = ev["test_final_distance"], ev["test_targets"]
        test_obstacles = ev["test_obstacles"] if "test_obstacles" in ev.files else None
        pick = np.linspace(0, len(test_targets) - 1, min(n_paths, len(test_targets))).astype(int)
        # a changing world's spheres are drawn again with their motion for the plotted targets
        obstacles = None if test_obstacles is None or (proto and proto.world) else test_obstacles[pick]
        phase("paths")
        recorded = recorded_episodes(ev, pick)
    if recorded is None and simulate is None:
        raise UserError(f"{run_dir / 'evaluation.npz'}: no recorded test paths (a run of an older neuroarm); "
                        "pass simulate=neuroarm.viz.animate.simulated_paths to roll them out again")
    tools, arms, steps = recorded if recorded is not None else simulate(run_dir, test_targets[pick], obstacles)
    plot_histogram(test_d, figs / "distance_hist.png")
    plot_paths(arms[[0, -1]], tools, test_targets[pick], figs / "paths3d.png")
    k = min(n_animated, len(pick))
    phase("animation")
    draw_episodes(arms[:, :k], tools[:, :k], test_targets[pick][:k], figs / "episodes.gif",
                  None if obstacles is None else obstacles[:k], steps[:k])
    title = f"Run report: {summary['protocol']}, {summary['algo']}, seed {summary['seed']}"
    intro = (f"{summary['evals']} evaluations ({summary['generations']} generations of {summary['popsize']}) in "
             f"{summary['wall_s']:.1f} s on {summary['n_devices']} {summary['device']} device(s); "
             f"network with {summary['n_params']} parameters.")
    header, rows = summary_table(summary)
    phase("html")
    config = config_rows(run_dir)  # what the run was asked to do (config.yaml), and what that resolved to
    write_html(run_dir / "report.html", title, intro, (header, rows),
               [("convergence", figs / "convergence.png"), ("final tool-target distances", figs / "distance_hist.png"),
                ("tool paths", figs / "paths3d.png")],
               paths_figure(arms[[0, -1]], tools, test_targets[pick], obstacles), figs / "episodes.gif",
               (["key", "value"], config) if config else None)
    out = run_dir / "report.md"
    out.write_text(markdown(title, intro, (header, rows), config))
    return out


def markdown(title: str, intro: str, table: tuple[list[str], list[list[str]]], config: list) -> str:
    """``report.md``: the summary table, the figures (files under ``figures/``) and the configuration."""
    header, rows = table
    lines = [f"# {title}", "", intro, "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", "![convergence](figures/convergence.png)", "", "![final distances](figures/distance_hist.png)", "",
              "![tool paths](figures/paths3d.png)", "", "![episodes](figures/episodes.gif)", "",
              "Interactive version: [report.html](report.html).", ""]
    if config:
        lines += ["## Configuration", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in config] + [""]
    return "\n".join(lines)
