"""Figures of the reproductions (thesis Figs. 5.1-5.11, report Figs. 3.3-3.11), from run directories."""

from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.reproduce.spec import run_dir  # noqa: E402


def figure_order(name: str) -> tuple:
    """Sort ``fig5_10_x.png`` after ``fig5_9_y.png``: by chapter and figure number, then the name."""
    return tuple(int(n) for n in re.findall(r"\d+", name)[:2]), name


def curves(out: Path, names: list[str], key: str = "best_so_far") -> tuple[np.ndarray, np.ndarray]:
    """Evaluations (G,) and ``key`` per generation (runs, G), truncated to the shortest run."""
    rows = []
    evals = None
    for name in names:
        lines = [json.loads(x) for x in (run_dir(out, name) / "metrics.jsonl").read_text().splitlines() if x.strip()]
        rows.append(np.array([r[key] for r in lines], np.float64))
        e = np.array([r["evals"] for r in lines])
        evals = e if evals is None or len(e) < len(evals) else evals
    g = min(len(r) for r in rows)
    return evals[:g], np.stack([r[:g] for r in rows])


def _band(ax, out: Path, names: list[str], label: str, key: str = "best_so_far", scale: float = 100.0) -> None:
    """Mean over runs with the min/max band (the thesis's convergence plots)."""
    evals, y = curves(out, names, key)
    y = y * scale
    line, = ax.plot(evals, y.mean(axis=0), label=label, lw=1.3)
    ax.fill_between(evals, y.min(axis=0), y.max(axis=0), color=line.get_color(), alpha=0.2, lw=0)


def _finish(fig, ax, path: Path, ylabel: str, log: bool = True, xlabel: str = "evaluations") -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def convergence(out: Path, groups: dict[str, list[str]], path: Path, ylabel: str = "training cost (cm)") -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, names in groups.items():
        _band(ax, out, names, label)
    _finish(fig, ax, path, ylabel)


def boxplot(groups: dict[str, list[float]], path: Path, ylabel: str = "test cost: mean distance (cm)",
            title: str | None = None) -> None:
    fig, ax = plt.subplots(figsize=(max(4.5, 1.1 * len(groups) + 2), 4))
    ax.boxplot([np.asarray(v) * 100 for v in groups.values()], tick_labels=list(groups))
    for i, v in enumerate(groups.values(), start=1):
        ax.scatter(np.full(len(v), i), np.asarray(v) * 100, s=12, color="k", zorder=3)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def train_vs_test(pairs: dict[str, tuple[list[float], list[float]]], path: Path) -> None:
    """Fig. 5.4: one line per run from its train cost to its test cost."""
    fig, axes = plt.subplots(len(pairs), 1, figsize=(6, 2.2 * len(pairs)), sharex=True)
    for ax, (label, (train, test)) in zip(np.atleast_1d(axes), pairs.items()):
        for a, b in zip(train, test):
            ax.plot([a * 100, b * 100], [1, 0], marker="o")
        ax.set_yticks([0, 1], ["test", "train"])
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("cost: mean distance (cm)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def imitation(out: Path, im: list[str], path: Path) -> None:
    """Fig. 5.6: each generation's best on the single-step task (top) and on imitation (bottom)."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    _band(top, out, im, "single-step cost of the imitation best", key="task_cost")
    top.set_ylabel("single-step cost (cm)")
    top.set_yscale("log")
    top.grid(alpha=0.3)
    top.legend()
    _band(bottom, out, im, "imitation cost, training demonstrations", key="best", scale=1.0)
    _band(bottom, out, im, "imitation cost, held-out demonstrations", key="imitation_test", scale=1.0)
    _finish(fig, bottom, path, "imitation cost: MSE (rad²)")


def imitation_vs_singlestep(out: Path, im: list[str], ss: list[str], path: Path) -> None:
    """Fig. 5.7: single-step cost at equal evaluations, learnt from demonstrations or from the task."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    _band(ax, out, ss, "single-step (environment cost)")
    _band(ax, out, im, "imitation (expert demonstrations)", key="task_cost")
    _finish(fig, ax, path, "single-step training cost (cm)")


def fitness_curves(out: Path, groups: dict[str, list[str]], path: Path, ylabel: str = "best fitness (0.6 TDR + 0.4 PLR)") -> None:
    """Report Figs. 3.3 / 3.9: best fitness so far (= minus the cost), mean over runs with min/max."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for label, names in groups.items():
        _band(ax, out, names, label, scale=-1.0)
    _finish(fig, ax, path, ylabel, log=False)


def fitness_map(targets: np.ndarray, fitness: np.ndarray, path: Path, title: str) -> None:
    """Report Figs. 3.4 / 3.10: training targets in 3D coloured red (< 0.2) to yellow (> 0.8)."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    sc = ax.scatter(*targets.T, c=np.clip(fitness, 0.2, 0.8), cmap="autumn", vmin=0.2, vmax=0.8, s=18)
    fig.colorbar(sc, ax=ax, shrink=0.7, label="fitness (red < 0.2, yellow > 0.8)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def joint_traces(qs: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Report Fig. 3.5: joint angles 1-3 over time for one target, one line style per controller."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for (label, q), style in zip(qs.items(), ("-", "--", ":")):
        for j in range(3):
            ax.plot(np.degrees(q[:, j]), style, color=f"C{j}", label=f"{label} joint {j + 1}")
    ax.set_title(title, fontsize=10)
    _finish(fig, ax, path, "joint angle (deg)", log=False, xlabel="time step")


def paths_3d(paths: dict[str, np.ndarray], target: np.ndarray, path: Path, title: str, obstacle=None) -> None:
    """Report Figs. 3.6 / 3.11: tool paths (T+1, 3) of several controllers to one target, with the sphere."""
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for label, p in paths.items():
        ax.plot(*p.T, marker=".", ms=3, label=label)
    ax.scatter(*target, color="r", s=40, label="target")
    if obstacle is not None:
        u, v = np.mgrid[0:2 * np.pi:20j, 0:np.pi:10j]
        c, r = obstacle[:3], obstacle[3]
        ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v),
                          color="gray", alpha=0.4, lw=0.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
