"""Frames of a reaching episode for the environments' ``render_mode`` (issue 18 part 4).

Two orthographic views side by side, top (x-y) and side (x-z), each centred on the arm's base
and spanning its reach: the arm as the polyline of :func:`neuroarm.arms.kinematics.chain_points`
(the points collisions are checked along), the tool, the target, and each obstacle sphere as a
circle of its radius. ``"rgb_array"`` draws on a matplotlib Agg canvas (no display, no pyplot);
``"human"`` shows the same frame in a pyplot window and needs a display and an interactive
backend (:func:`human_problem` says why not, and the environment refuses the mode then).
"""

from __future__ import annotations

import os
import sys
from functools import partial

import jax
import jax.numpy as jnp
import matplotlib.pyplot as plt  # only for the "human" window; the backend is chosen when one opens
import numpy as np
from matplotlib.backends import BackendFilter, backend_registry
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from neuroarm.arms import Arm
from neuroarm.arms.kinematics import chain_points

SIZE_PX = (480, 256)  # frame width, height
DPI = 64
VIEWS = (("top (x-y)", 0, 1, "y (m)"), ("side (x-z)", 0, 2, "z (m)"))


@partial(jax.jit, static_argnums=0)
def arm_points(arm: Arm, q: jax.Array) -> jax.Array:
    """The arm's polyline (tool_frame+2, 3) m at pose ``q`` (J,) rad."""
    return chain_points(arm, q)


def human_problem() -> str | None:
    """Why a ``"human"`` window cannot open here (no display), or ``None``."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    return None


def render_modes() -> list[str]:
    """The modes this machine can render: ``rgb_array`` always, ``human`` where a display exists."""
    return ["rgb_array"] + ([] if human_problem() else ["human"])


class ArmRenderer:
    """Draws frames of one arm with ``n_obstacles`` spheres. The axes, ticks and labels are drawn
    once and kept as a background bitmap; a frame restores it and draws only the moving artists
    (blitting: a full redraw, text included, took 0.3 s per frame on a loaded 2-core machine)."""

    def __init__(self, arm: Arm, n_obstacles: int = 0) -> None:
        self.arm = arm
        self.fig = Figure(figsize=(SIZE_PX[0] / DPI, SIZE_PX[1] / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        centre, half = np.asarray(arm.base_xyz, float), 1.05 * arm.reach()
        self.lines, self.tools, self.targets, self.circles = [], [], [], []
        for k, (title, i, j, ylabel) in enumerate(VIEWS):
            ax = self.fig.add_subplot(1, 2, k + 1)
            ax.set(xlim=(centre[i] - half, centre[i] + half), ylim=(centre[j] - half, centre[j] + half),
                   aspect="equal", title=title, xlabel="x (m)", ylabel=ylabel)
            ax.title.set_fontsize(8)
            ax.tick_params(labelsize=6)
            ax.xaxis.label.set_fontsize(7)
            ax.yaxis.label.set_fontsize(7)
            circles = [Circle((0, 0), 0, color="tab:orange", alpha=0.5, animated=True) for _ in range(n_obstacles)]
            for c in circles:
                ax.add_patch(c)
            self.circles.append(circles)
            self.lines.append(ax.plot([], [], "o-", color="0.2", lw=2.5, ms=3, animated=True)[0])
            self.tools.append(ax.plot([], [], "o", color="tab:blue", ms=4, animated=True)[0])
            self.targets.append(ax.plot([], [], "x", color="tab:red", ms=8, mew=2, animated=True)[0])
        self.fig.tight_layout(pad=0.4)
        self.canvas.draw()  # animated artists are left out: this is the background
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def frame(self, q: np.ndarray, target: np.ndarray, obstacles: np.ndarray | None = None) -> np.ndarray:
        """The (H, W, 3) uint8 frame of pose ``q`` (J,) rad, ``target`` (3,) m and spheres (K, 4) m."""
        pts = np.asarray(arm_points(self.arm, jnp.asarray(q, jnp.float32)))
        spheres = np.zeros((0, 4)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 4)
        self.canvas.restore_region(self.background)
        for k, (_, i, j, _) in enumerate(VIEWS):
            self.lines[k].set_data(pts[:, i], pts[:, j])
            self.tools[k].set_data(pts[-1:, i], pts[-1:, j])
            self.targets[k].set_data([target[i]], [target[j]])
            for c, s in zip(self.circles[k], spheres):
                c.set_center((s[i], s[j]))
                c.set_radius(s[3])
            for artist in (*self.circles[k], self.lines[k], self.tools[k], self.targets[k]):
                artist.axes.draw_artist(artist)
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.fig.clear()


class HumanWindow:
    """A pyplot window showing the frames (``render_mode="human"``); ValueError where none can open."""

    def __init__(self, fps: float) -> None:
        problem = human_problem()
        if problem is None:
            backend = plt.get_backend()
            if backend.lower() not in backend_registry.list_builtin(BackendFilter.INTERACTIVE):
                problem = f"matplotlib's backend {backend!r} is not interactive (set MPLBACKEND, e.g. tkagg)"
        if problem is not None:
            raise ValueError(f"render_mode='human' needs a display window: {problem}; use render_mode='rgb_array'")
        self.pause = 1.0 / fps
        self.fig = plt.figure("neuroarm", figsize=(SIZE_PX[0] / DPI, SIZE_PX[1] / DPI), dpi=DPI)
        self.ax = self.fig.add_axes((0, 0, 1, 1))
        self.ax.set_axis_off()
        self.image = None

    def show(self, frame: np.ndarray) -> None:
        if self.image is None:
            self.image = self.ax.imshow(frame)
        else:
            self.image.set_data(frame)
        plt.pause(self.pause)

    def close(self) -> None:
        plt.close(self.fig)
