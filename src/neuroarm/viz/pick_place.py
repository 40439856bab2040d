"""Pick-and-place animation: arm, fingers, object and target through the four sub-tasks.

The arm's moves are the movement network's own joint paths (:func:`neuroarm.evaluate.rollout_paths`
from each episode's pose); grasp and release close and open the fingers over a few frames, the
return to the start pose (an instant reset in the simulator) is drawn as a straight joint-space
move, and a released object is drawn falling to the floor.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from neuroarm.arms.kinematics import tool_pose  # noqa: E402
from neuroarm.evaluate.rollout import rollout_paths  # noqa: E402
from neuroarm.tasks.pick_place import OBJECT_SIZE, SUBTASKS  # noqa: E402
from neuroarm.viz.animate import chains, movie_writer, scene_bounds  # noqa: E402

TWEEN = 4  # frames for a grasp, a release or a return to the start pose
MOVE_STRIDE = 2  # draw every second step of a move (the last one always)


def replay(pp, obj, target, choices) -> list[dict]:
    """Frames of one episode (object, target (2,) m; choices (4,) sub-task indices): each frame holds
    ``q`` (J,), ``fingers`` (rad), ``obj`` (3,) m, ``label`` (the sub-task being run)."""
    mv = pp.move
    apply = jax.jit(pp.apply)  # one compilation for the episode's twelve calls (bound method of a hashable world)
    state = pp.reset(jnp.asarray(obj, jnp.float32).reshape(2, 1), jnp.asarray(target, jnp.float32).reshape(2, 1))
    frames = []

    def add(q, fingers, obj_xyz, label):
        frames.append({"q": np.asarray(q, np.float64), "fingers": float(fingers), "obj": np.asarray(obj_xyz), "label": label})

    def obj_xyz(s, q):
        tool = np.asarray(pp.tool(jnp.asarray(q, jnp.float32)[:, None]))[:, 0]
        return np.r_[tool[:2], tool[2] - OBJECT_SIZE / 2] if bool(s.held[0]) else np.r_[np.asarray(s.obj[:, 0]), OBJECT_SIZE / 2]

    q0 = np.asarray(state.q[:, 0])
    add(q0, 0.0, obj_xyz(state, q0), "start")
    for k, c in enumerate(int(v) for v in choices):
        label = f"decision {k + 1}: {SUBTASKS[c].replace('_', ' ')}"
        new = apply(state, jnp.asarray([c]))
        q_from, q_to = np.asarray(state.q[:, 0]), np.asarray(new.q[:, 0])
        f_from, f_to = float(state.fingers[0, 0]), float(new.fingers[0, 0])
        if c in (0, 2):
            goal = np.r_[np.asarray(state.obj if c == 0 else state.target)[:, 0], 0.0]
            _, _, qs = rollout_paths(mv.task, mv.mlp, mv.theta, jnp.asarray(goal[None], jnp.float32), None,
                                     jnp.asarray(q_from[None], jnp.float32))
            path = np.asarray(qs[:, 0, 0])
            for q in np.concatenate([path[::MOVE_STRIDE], path[-1:]]):
                add(q, f_from, obj_xyz(state, q), label)
        else:
            for a in np.linspace(0, 1, TWEEN):
                fingers = f_from + a * (f_to - f_from)
                add(q_from, fingers, obj_xyz(state if a < 1 or c == 3 else new, q_from), label)
            if c == 1 and not np.allclose(q_from, q_to):
                for a in np.linspace(0, 1, TWEEN)[1:]:
                    q = q_from + a * (q_to - q_from)
                    add(q, f_to, obj_xyz(new, q), label + " (back to start)")
            if c == 3:
                dropped = np.r_[np.asarray(new.obj[:, 0]), OBJECT_SIZE / 2]
                top = frames[-1]["obj"]
                for a in np.linspace(0, 1, TWEEN)[1:]:
                    add(q_to, f_to, top + a * (dropped - top), label)
        state = new
    return frames


def _fingers(arm, qs: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Finger segments (F, 2, 2, 3) for poses ``qs`` (F, J) and finger angles ``phi`` (F,): hinged at
    the tool, in the tool frame's x-z plane, opening away from the approach axis (drawn half length)."""
    tool, rot = jax.jit(tool_pose, static_argnums=0)(arm, jnp.asarray(qs, jnp.float32))
    tool, rot = np.asarray(tool), np.asarray(rot)
    half = 0.5 * arm.gripper.finger_length
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    tips = [tool + half * (c * side * rot[:, :, 0] + s * rot[:, :, 2]) for side in (1, -1)]
    return np.stack([np.stack([tool, t], axis=1) for t in tips], axis=1)


def animate_pick_place(pp, episodes: list[tuple], path: str | Path, fps: int = 8, dpi: int = 72) -> int:
    """Write a GIF/MP4 of ``episodes`` [(obj (2,), target (2,), choices (4,), outcome name), ...]
    played one after another; returns the number of frames."""
    path = Path(path)
    scenes = []
    for i, (obj, target, choices, outcome) in enumerate(episodes):
        frames = replay(pp, obj, target, choices)
        qs = np.stack([f["q"] for f in frames])
        pts = chains(pp.arm, qs[:, None])[:, 0]
        fingers = _fingers(pp.arm, qs, np.array([f["fingers"] for f in frames]))
        scenes += [(f, p, g, np.asarray(target), outcome, i) for f, p, g in zip(frames, pts, fingers)]
    lo, hi = scene_bounds(np.concatenate([s[1] for s in scenes]))
    fig = plt.figure(figsize=(5.5, 4.5), dpi=dpi)
    ax = fig.add_subplot(projection="3d")

    def draw(k):
        f, pts, fingers, target, outcome, i = scenes[k]
        ax.clear()
        ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(min(lo[2], 0.0), hi[2]), xlabel="x (m)",
               ylabel="y (m)", zlabel="z (m)")
        ax.set_box_aspect(hi - np.minimum(lo, [lo[0], lo[1], 0.0]))
        ax.plot(*pts.T, "-o", color="tab:blue", lw=3, ms=3)
        for seg in fingers:
            ax.plot(*seg.T, color="black", lw=2)
        ax.scatter(*f["obj"], marker="s", s=80, color="tab:orange", label="object")
        ax.scatter(target[0], target[1], 0.0, marker="X", s=80, color="tab:green", label="target")
        ax.set_title(f"episode {i + 1} ({outcome.replace('_', ' ')}): {f['label']}", fontsize=9)
        ax.legend(loc="upper left", fontsize=8)

    writer = movie_writer(path, fps)
    with writer.saving(fig, path, dpi):  # one draw per frame (FuncAnimation.save draws each twice)
        for k in range(len(scenes)):
            draw(k)
            writer.grab_frame()
    plt.close(fig)
    return len(scenes)
