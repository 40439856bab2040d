"""Figures and animations of ``reproduce beyond``: tracking error over time, moving obstacles,
noise curves, locked joints, and one GIF per scenario family of run 0 of its setting."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.arms import get_arm  # noqa: E402
from neuroarm.evaluate import World, rollout_trace  # noqa: E402
from neuroarm.experiments.protocols import TEST_SEED, get_protocol  # noqa: E402
from neuroarm.reproduce.beyond.measure import MOVING_OBSTACLE_ROWS, load_net, sphere_scenarios  # noqa: E402
from neuroarm.reproduce.beyond.plan import GOAL_SCENARIO_SEED  # noqa: E402
from neuroarm.reproduce.spec import run_dir  # noqa: E402
from neuroarm.tasks.worlds import locked_joint  # noqa: E402
from neuroarm.viz.animate import animate_episodes  # noqa: E402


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


def _mean(stat) -> float:
    """The mean of a mean_std dict (the networks, over runs), or a baseline's one value."""
    return stat["mean"] if isinstance(stat, dict) else stat


def make_figures(out: Path, res: dict) -> list[str]:
    d = out / "figures"
    d.mkdir(exist_ok=True)
    t = res["tracking"]
    _curves_figure(d / "tracking_error_over_time.png", {"network (run 0)": np.array(t["curve_net"]) * 100,
                                                         "IK re-solving every step": np.array(t["curve_ik"]) * 100},
                   "step (0.1 s)", "mean tool-target distance (cm)", "target moving at 10 cm/s", log=True)
    mo = res["moving_obstacles"]
    _bars(d / "moving_obstacles.png", ["1-3 spheres, some moving", "two moving spheres"],
          {name: [_mean(mo[k][key]["reached_no_collision"]) * 100 for k in ("mixed", "two_moving")]
           for key, name in MOVING_OBSTACLE_ROWS.items()},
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
    task, controller, params = load_net(run)
    task = dataclasses.replace(task, **(change or {}))
    ep, tr = rollout_trace(task, controller, params, jnp.asarray(targets, jnp.float32), obstacles, None, world, key)
    return task, ep, tr


def _animate(path: Path, task, ep, tr, moving: bool) -> None:
    obstacles = None if not task.n_obstacles else np.asarray(tr.obstacles[:, 0]) if moving else np.asarray(tr.obstacles[0, 0])
    animate_episodes(task.arm, np.asarray(tr.qs[:, 0]), np.asarray(tr.tools[:, 0]),
                     np.asarray(tr.targets[:, 0]) if moving else np.asarray(tr.targets[0, 0]), path, obstacles,
                     np.asarray(ep.steps[0]))


def animation_files(out: Path) -> list[str]:
    """The GIFs of ``DIR/animations``, sorted by name."""
    return sorted(p.name for p in (out / "animations").glob("*.gif"))


def make_animations(out: str | Path, n: int = 3) -> list[str]:
    """One GIF per scenario family, ``n`` episodes each, of run 0 of its setting."""
    out = Path(out)
    d = out / "animations"
    d.mkdir(exist_ok=True)
    p = get_protocol("beyond-tracking")
    targets = p.test_targets()[:n]
    _, world = p.world_for(targets, TEST_SEED + 2)
    _animate(d / "tracking.gif", *_net_trace(run_dir(out, "track-0"), targets, world=world), moving=True)
    targets, obstacles, world = sphere_scenarios(get_protocol("beyond-moving-obstacles"), GOAL_SCENARIO_SEED, 2, 2)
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
    return animation_files(out)
