"""Episode animations: the arm's links, the tool path so far, the target and the obstacle spheres,
one frame per step, written as GIF (Pillow) or MP4 (ffmpeg) (:mod:`neuroarm.viz.frames`).

The frames are drawn from the joint paths of :func:`neuroarm.evaluate.rollout_paths` (via
:func:`neuroarm.experiments.evaluation.paths_for`) and the arm's own
:func:`neuroarm.arms.chain_points`, so an animation shows exactly the simulated episode.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms import Arm, chain_points
from neuroarm.arms.shell import check_in_shell
from neuroarm.errors import UserError
from neuroarm.experiments.evaluation import controller_from_run, paths_for
from neuroarm.experiments.protocols import get_protocol
from neuroarm.viz.episodes import draw_episodes, scene_bounds, sphere_mesh  # noqa: F401 (re-exported)
from neuroarm.viz.frames import movie_writer  # (also pick_place's)


# jitted: one compilation per shape instead of one per primitive (eager mode cost ~3 s per new
# shape); one wrapper for the process, so a report's calls of one shape share their compilation
_chain_points = jax.jit(chain_points, static_argnums=0)


def chains(arm: Arm, qs: np.ndarray) -> np.ndarray:
    """Arm polylines (T+1, E, n_points, 3) m for joint paths ``qs`` (T+1, E, J) rad."""
    return np.asarray(_chain_points(arm, jnp.asarray(qs, jnp.float32)))


def animate_episodes(arm: Arm, qs: np.ndarray, tools: np.ndarray, targets: np.ndarray, path: str | Path,
                     obstacles: np.ndarray | None = None, steps: np.ndarray | None = None, fps: int = 8,
                     hold: int = 4, size: tuple[float, float] = (5.0, 4.2), dpi: int = 80) -> int:
    """:func:`~neuroarm.viz.episodes.draw_episodes` of the arm's polylines for joint paths ``qs``
    (T+1, E, J) rad (:func:`chains`); the other arguments and the result as there."""
    return draw_episodes(chains(arm, qs), tools, targets, path, obstacles, steps, fps, hold, size, dpi)


def simulated_paths(run_dir: str | Path, points: np.ndarray, obstacles: np.ndarray | None):
    """Tool paths (T+1, E, 3) m, arm polylines (T+1, E, n_points, 3) m and steps (E,) of the run's
    controller on ``points`` (E, 3), simulated again (:func:`paths_for`): the report of a run whose
    ``evaluation.npz`` has no recorded paths (an older neuroarm's)."""
    task, ep, tools, qs = paths_for(run_dir, points, obstacles)
    return tools, chains(task.arm, qs), np.asarray(ep.steps)[0]


def parse_numbers(text: str, names: str, option: str) -> np.ndarray:
    """``"0.5,0.2,0"`` -> array of len(names.split(",")) finite floats, else a one-line UserError."""
    want = names.split(",")
    parts = [p.strip() for p in text.split(",")]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        values = None
    if values is None or len(values) != len(want) or not np.isfinite(values).all():
        raise UserError(f"{option} {text!r}: expected {len(want)} finite numbers {names} (metres), comma-separated")
    return values


def view_episode(run_dir: str | Path, target: str, obstacle: str | None = None, out: str | Path | None = None,
                 fps: int = 8) -> tuple[Path, int, dict]:
    """Animate the run's controller reaching ``target`` ("x,y,z" m), optionally among one sphere
    ``obstacle`` ("x,y,z,r" m; default: the protocol's own obstacle, if it has one). Returns the
    animation's path (default RUN/view.gif), its frame count and the episode's outcome."""
    run_dir = Path(run_dir)
    out = run_dir / "view.gif" if out is None else Path(out)
    movie_writer(out, fps)  # a bad suffix or a missing ffmpeg fails before the rollout
    point = parse_numbers(target, "x,y,z", "--target")
    obstacles = None
    if obstacle is not None:
        sphere = parse_numbers(obstacle, "x,y,z,r", "--obstacle")
        if sphere[3] <= 0:
            raise UserError(f"--obstacle {obstacle!r}: radius must be > 0 m")
        obstacles = sphere[None, None].astype(np.float32)
    meta, task, _, _ = controller_from_run(run_dir)
    arm = task.arm
    check_in_shell(arm, point[None], f"--target {target!r}", rows=False)
    if obstacles is None:  # the protocol's own sphere (between start and target), if it has one
        obstacles = get_protocol(meta["protocol"]).obstacles_for(point[None], arm, task.start_pose)
    task, ep, tools, qs = paths_for(run_dir, point[None].astype(np.float32), obstacles)
    steps = np.asarray(ep.steps)[0]
    frames = animate_episodes(task.arm, qs, tools, point[None], out, obstacles, steps, fps=fps)
    outcome = {"final_distance_m": float(np.asarray(ep.final_distance)[0, 0]), "steps": int(steps[0]),
               "collided": bool(np.asarray(ep.collided)[0, 0])}
    return out, frames, outcome
