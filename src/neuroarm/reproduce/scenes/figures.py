"""Figures and animations of ``reproduce scenes``: per (arm, scene) one test scenario drawn with its
primitives and the network's episode, a success map of the test targets over the scene's fixed
primitives, bars of every row's success, and one GIF of a few network episodes among the primitives."""

from __future__ import annotations

from pathlib import Path

import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.evaluate import rollout_trace  # noqa: E402
from neuroarm.experiments.scene_setup import split_of  # noqa: E402
from neuroarm.reproduce.beyond.measure import load_net  # noqa: E402
from neuroarm.reproduce.scenes.measure import ROWS  # noqa: E402
from neuroarm.reproduce.scenes.plan import pairs, run_name, scenario_file  # noqa: E402
from neuroarm.reproduce.spec import run_dir  # noqa: E402
from neuroarm.scenes.scenarios import read_scenario_file  # noqa: E402
from neuroarm.viz.animate import chains  # noqa: E402
from neuroarm.viz.frames import FrameSink  # noqa: E402
from neuroarm.viz.scenes import draw_primitive, draw_scenario, save_scenario_figure  # noqa: E402


def _limits(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A cube around the arm and the targets (points (N, 3) m), 5 cm margin."""
    lo, hi = points.min(axis=0) - 0.05, points.max(axis=0) + 0.05
    c, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    return c - half, c + half


def network_episodes(out: Path, arm: str, scene: str, n: int):
    """Run 0's network on the first ``n`` test scenarios: (scenario dicts, arm polylines (T+1, n, M, 3),
    tool paths (T+1, n, 3), steps (n,))."""
    task, controller, params = load_net(run_dir(out, run_name(arm, scene, 0)))
    header, scenarios = read_scenario_file(scenario_file(out, arm, scene, "test"))
    split = split_of(scenarios[:n], task.scene_slots, "test", header.seed)
    ep, tr = rollout_trace(task, controller, params, jnp.asarray(split.targets, jnp.float32), None, None, split.world)
    return ([s.model_dump(exclude_none=True) for s in scenarios[:n]], chains(task.arm, np.asarray(tr.qs[:, 0])),
            np.asarray(tr.tools[:, 0]), np.asarray(ep.steps[0]))


def kept_episodes(out: Path, arm: str, scene: str, net: dict, scenarios: list[dict], n: int):
    """:func:`network_episodes` from the episodes the measurement kept (``net["episodes"]``), else rolled out."""
    if "episodes" not in net:
        return network_episodes(out, arm, scene, n)
    kept = net["episodes"]
    task, _, _ = load_net(run_dir(out, run_name(arm, scene, 0)))
    qs = np.asarray(kept["qs"])
    return scenarios[:qs.shape[1]], chains(task.arm, qs), np.asarray(kept["tools"]), np.asarray(kept["steps"])


def _fixed(scenarios: list[dict]) -> list[dict]:
    """The primitives every one of ``scenarios`` holds (the scene's static ones)."""
    return [o for o in scenarios[0]["obstacles"] if all(o in s["obstacles"] for s in scenarios)]


def success_map(path: Path, scenarios: list[dict], success: list[int], title: str) -> None:
    """Test targets (green: success, red: not) over the scene's fixed primitives."""
    targets = np.array([s["target"] for s in scenarios])
    ok = np.asarray(success, bool)
    lo, hi = _limits(np.vstack([targets, np.zeros((1, 3))]))
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for o in _fixed(scenarios):
        draw_primitive(ax, o, (lo + hi) / 2, plane_size=float(np.max(hi - lo)))
    ax.scatter(*targets[ok].T, color="#2ca02c", s=6, depthshade=False, label=f"success ({ok.sum()})")
    ax.scatter(*targets[~ok].T, color="#d62728", s=10, depthshade=False, label=f"failure ({(~ok).sum()})")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title=title)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def success_bars(path: Path, res: dict) -> None:
    """Every row's success (%) per (arm, scene)."""
    groups = list(res)
    fig, ax = plt.subplots(figsize=(8, 4))
    w = 0.8 / len(ROWS)
    for i, (key, name) in enumerate(ROWS.items()):
        ax.bar(np.arange(len(groups)) + (i - (len(ROWS) - 1) / 2) * w, [res[g][key]["success"] * 100 for g in groups],
               w, label=name)
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set(ylabel="within 1 cm, no collision (%)", title="scene-reach: identical test scenarios per arm and scene")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def make_figures(out: Path, budget: str, res: dict, n_animate: int) -> list[str]:
    """Per (arm, scene): the success map, test scenario 0 with run 0's network episode and a GIF of
    its first ``n_animate`` episodes (``figures/*.png``, ``animations/*.gif``); then the success bars.
    Returns the file names."""
    d, a = Path(out) / "figures", Path(out) / "animations"
    d.mkdir(exist_ok=True)
    a.mkdir(exist_ok=True)
    for arm, scene in pairs(budget):
        key = f"{arm}-{scene}"
        _, scenarios = read_scenario_file(scenario_file(out, arm, scene, "test"))
        rows = [s.model_dump(exclude_none=True) for s in scenarios]
        success_map(d / f"{key}-success-map.png", rows, res[key]["network"]["per_episode"]["success"],
                    f"{arm} on {scene}: network, {len(rows)} test targets")
        sc, arms, tools, steps = kept_episodes(out, arm, scene, res[key]["network"], rows, n_animate)
        s = int(steps[0])
        lo, hi = _limits(np.vstack([arms[: s + 1, 0].reshape(-1, 3), [sc[0]["target"]]]))
        save_scenario_figure(d / f"{key}-scenario-0.png", sc[0], arms[: s + 1, 0][:: max(1, s // 6)], tools[: s + 1, 0],
                             f"{arm} on {scene}: test scenario 0, network episode", (lo, hi))
        if not (a / f"{key}.gif").is_file():  # drawn once per reproduction
            animate(a / f"{key}.gif", sc, arms, tools, steps, f"{arm} / {scene}")
    success_bars(d / "success.png", res)
    return sorted(p.name for p in d.glob("*.png")) + sorted(p.name for p in a.glob("*.gif"))


def animate(path: Path, scenarios: list[dict], arms: np.ndarray, tools: np.ndarray, steps: np.ndarray,
            title: str, fps: int = 6) -> int:
    """A GIF of episodes one after another among their primitives (every frame drawn in full); frames."""
    lo, hi = _limits(np.vstack([arms.reshape(-1, 3), [s["target"] for s in scenarios]]))
    with FrameSink(path, fps) as sink:
        fig = plt.figure(figsize=(5, 4.2))
        ax = fig.add_subplot(projection="3d")
        for e, sc in enumerate(scenarios):
            n = int(steps[e])
            for t in list(range(n + 1)) + [n] * 3:
                ax.cla()
                draw_scenario(ax, sc, arms[t: t + 1, e], tools[: t + 1, e], (lo, hi))
                d = np.linalg.norm(tools[t, e] - np.asarray(sc["target"])) * 100
                ax.set_title(f"{title}: episode {e + 1}/{len(scenarios)} step {t}/{n} distance {d:.1f} cm", fontsize=8)
                fig.canvas.draw()
                sink.add(np.asarray(fig.canvas.buffer_rgba()).copy())
        plt.close(fig)
    return sink.n
