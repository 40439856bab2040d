"""Episode animations without the simulator: the arm's links, the tool path so far, the target
and the obstacle spheres, one frame per step, from paths already computed (a run's recorded test
episodes, or :func:`neuroarm.viz.animate.animate_episodes`'s rollout), written as GIF or MP4
(:mod:`neuroarm.viz.frames`). Imports no JAX: ``neuroarm report`` of a finished run needs none."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from neuroarm.viz.frames import FrameSink  # noqa: E402


def scene_bounds(points: np.ndarray, obstacles: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Axis limits (lo, hi), each (3,) m, around ``points`` (..., 3) and spheres (E, K, 4), padded by
    5 % of the largest span so a flat (planar) scene still gets a visible depth."""
    pts = points.reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    if obstacles is not None and obstacles.size:
        sph = obstacles.reshape(-1, 4)
        lo = np.minimum(lo, (sph[:, :3] - sph[:, 3:]).min(0))
        hi = np.maximum(hi, (sph[:, :3] + sph[:, 3:]).max(0))
    pad = 0.05 * max(float((hi - lo).max()), 0.1)
    return lo - pad, hi + pad


def sphere_mesh(centre, radius: float, n: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, z grids (n, n) of a sphere's surface, metres."""
    u, v = np.meshgrid(np.linspace(0, 2 * math.pi, n), np.linspace(0, math.pi, n))
    return (centre[0] + radius * np.cos(u) * np.sin(v), centre[1] + radius * np.sin(u) * np.sin(v),
            centre[2] + radius * np.cos(v))


def _spheres(ax, obstacles: np.ndarray, animated: bool = False) -> list:
    return [ax.plot_surface(*sphere_mesh(o[:3], o[3]), color="tab:orange", alpha=0.35, linewidth=0, animated=animated)
            for o in obstacles]


def _scene(arms, tools, goals, obstacles, size, dpi):
    """The figure of an animation: fixed axes, legend, and the artists a frame changes (animated:
    left out of the background, drawn onto it per frame)."""
    lo, hi = scene_bounds(np.concatenate([arms.reshape(-1, 3), tools.reshape(-1, 3), goals.reshape(-1, 3)]),
                          None if obstacles is None else obstacles.reshape((-1,) + obstacles.shape[-2:]))
    fig = plt.figure(figsize=size, dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set_box_aspect(hi - lo)  # equal scale on all axes: the arm keeps its shape
    for axis, span in zip((ax.xaxis, ax.yaxis, ax.zaxis), (hi - lo) / (hi - lo).max()):
        axis.set_major_locator(MaxNLocator(max(1, round(5 * span))))  # a flat axis gets few ticks, not a smear
    (link,) = ax.plot([], [], [], "o-", color="0.25", lw=3, ms=4, label="arm", animated=True)
    (trail,) = ax.plot([], [], [], "-", color="tab:blue", lw=1.5, label="tool path", animated=True)
    (goal,) = ax.plot([], [], [], "x", color="tab:red", ms=9, mew=2, label="target", animated=True)
    (goal_trail,) = ax.plot([], [], [], ":", color="tab:red", lw=1, animated=True)
    ax.legend(loc="upper left", fontsize=7)
    ax.title.set_animated(True)
    ax.title.set_fontsize(9)
    return fig, ax, (link, trail, goal, goal_trail)


def draw_episodes(arms: np.ndarray, tools: np.ndarray, targets: np.ndarray, path: str | Path,
                  obstacles: np.ndarray | None = None, steps: np.ndarray | None = None, fps: int = 8,
                  hold: int = 4, size: tuple[float, float] = (5.0, 4.2), dpi: int = 80) -> int:
    """Write an animation of episodes one after another; returns the number of frames.

    ``arms`` (T+1, E, n_points, 3) m are the arm's polylines at each step
    (:func:`neuroarm.viz.animate.chains` of the joint paths), ``tools`` (T+1, E, 3) m the tool
    paths, ``targets`` (E, 3),
    or (T+1, E, 3) for moving targets (their path is drawn too), ``obstacles`` (E, K, 4) spheres,
    (T+1, E, K, 4) for moving ones, or ``None``, ``steps`` (E,) the steps each episode took (frames
    after it are dropped: a finished episode is frozen); each episode's last frame is held ``hold``
    extra frames. ``path`` ends in .gif or .mp4 (needs ffmpeg).

    The axes, ticks, legend and an episode's fixed spheres are drawn once per episode; a frame
    restores that background and draws only the arm, the paths, the target and the title on it
    (blitting: about 20x fewer pixels rendered than redrawing the figure per frame)."""
    n_steps, n_ep = arms.shape[0] - 1, arms.shape[1]
    steps = np.full(n_ep, n_steps) if steps is None else np.minimum(np.asarray(steps, int), n_steps)
    goals = np.broadcast_to(targets, (n_steps + 1,) + targets.shape[-2:]) if targets.ndim == 2 else targets
    moving = obstacles is not None and obstacles.ndim == 4
    with FrameSink(path, fps) as sink:  # checks the format before anything is drawn
        fig, ax, (link, trail, goal, goal_trail) = _scene(arms, tools, goals, obstacles, size, dpi)
        canvas = fig.canvas
        for e in range(n_ep):
            fixed = [] if obstacles is None or moving else _spheres(ax, obstacles[e])
            canvas.draw()  # the background: everything not animated
            background = canvas.copy_from_bbox(fig.bbox)
            for t in list(range(steps[e] + 1)) + [steps[e]] * hold:
                canvas.restore_region(background)
                spheres = _spheres(ax, obstacles[t, e], animated=True) if moving else []
                for sph in spheres:
                    sph.do_3d_projection()  # what Axes3D.draw does for its collections before drawing them
                    ax.draw_artist(sph)
                    sph.remove()
                link.set_data_3d(*arms[t, e].T)
                trail.set_data_3d(*tools[: t + 1, e].T)
                goal.set_data_3d(*goals[t, e, :, None])
                goal_trail.set_data_3d(*(goals[: t + 1, e].T if targets.ndim == 3 else ([], [], [])))
                d = np.linalg.norm(tools[t, e] - goals[t, e]) * 100
                ax.title.set_text(f"episode {e + 1}/{n_ep}   step {t}/{n_steps}   distance {d:.1f} cm")
                for artist in (link, trail, goal, goal_trail, ax.title):  # the order a full draw has
                    ax.draw_artist(artist)
                sink.add(np.asarray(canvas.buffer_rgba()).copy())
            for sph in fixed:
                sph.remove()
        plt.close(fig)
    return sink.n
