"""Figures of the pick-and-place reproduction: supervisor training, outcomes, episode map, animations."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.experiments.pickplace import PickPlaceConfig, world  # noqa: E402
from neuroarm.tasks.pick_place import OUTCOMES  # noqa: E402
from neuroarm.viz.pick_place import animate_pick_place  # noqa: E402

COLOURS = {"success": "tab:green", "wrong_subtask": "tab:red", "failed_grasp": "tab:orange",
           "inaccurate_release": "tab:purple"}
N_ANIMATED = 3


def _history(pipeline: Path) -> tuple[np.ndarray, np.ndarray]:
    lines = [json.loads(x) for x in (pipeline / "supervisor" / "metrics.jsonl").read_text().splitlines()]
    return np.array([h["evals"] for h in lines]), np.array([h["best_so_far"] for h in lines])


def supervisor_curves(out: Path, summaries: dict, path: Path) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, s in summaries.items():
        ax = axes[0] if s["supervisor"]["objective"] == "labels" else axes[1]
        ev, best = _history(out / "pipelines" / name)
        ax.plot(ev, best, label=name)
    axes[0].set(xlabel="evaluations", ylabel="best MSE on the labelled pairs", yscale="log",
                title="supervisor fitted to scripted pairs")
    axes[1].set(xlabel="evaluations", ylabel="best failure rate (training episodes)",
                title="supervisor evolved on episode success")
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def outcome_bars(summaries: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.6))
    names = list(summaries)
    left = np.zeros(len(names))
    for outcome in OUTCOMES:
        v = np.array([summaries[n]["evaluation"][outcome] for n in names], float)
        ax.barh(names, v, left=left, color=COLOURS[outcome], label=outcome.replace("_", " "))
        left += v
    ax.set(xlabel="episodes (of 1000)", title="pick-and-place outcomes, each episode counted once")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def episode_map(pipeline: Path, path: Path, title: str) -> None:
    with np.load(pipeline / "episodes.npz") as d:
        obj, target, outcome = d["object_xy"], d["target_xy"], d["outcome"]
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for i, name in enumerate(OUTCOMES):
        m = outcome == i
        if m.any():
            ax.quiver(obj[m, 0], obj[m, 1], *(target[m] - obj[m]).T, angles="xy", scale_units="xy", scale=1,
                      color=COLOURS[name], alpha=0.35 if name == "success" else 0.9, width=0.003,
                      label=f"{name.replace('_', ' ')} ({int(m.sum())})")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=title, aspect="equal")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animation(pipeline: Path, summary: dict, path: Path) -> int:
    """GIF of the first episodes (a failed one among them when there is one)."""
    cfg = PickPlaceConfig(**json.loads((pipeline / "config.json").read_text()))
    pp = world(cfg, Path(summary["movement_run"]))
    with np.load(pipeline / "episodes.npz") as d:
        obj, target, outcome, choices = d["object_xy"], d["target_xy"], d["outcome"], d["choices"]
    pick = list(range(N_ANIMATED))
    failed = np.nonzero(outcome != 0)[0]
    if failed.size and not (outcome[pick] != 0).any():
        pick[-1] = int(failed[0])
    return animate_pick_place(pp, [(obj[i], target[i], choices[i], OUTCOMES[int(outcome[i])]) for i in pick], path)


def make_figures(out: Path, summaries: dict, animate: tuple[str, ...] = ("thesis", "anystart")) -> list[str]:
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    supervisor_curves(out, summaries, fig_dir / "supervisor_training.png")
    outcome_bars(summaries, fig_dir / "outcomes.png")
    names = ["figures/supervisor_training.png", "figures/outcomes.png"]
    for setting in ("thesis", "anystart"):
        if setting in summaries:
            episode_map(out / "pipelines" / setting, fig_dir / f"episodes_{setting}.png",
                        f"{setting}: object -> target, by outcome")
            names.append(f"figures/episodes_{setting}.png")
        if setting in summaries and setting in animate:
            animation(out / "pipelines" / setting, summaries[setting], fig_dir / f"pick_place_{setting}.gif")
            names.append(f"figures/pick_place_{setting}.gif")
    return names
