"""Changing worlds beyond both studies: moving targets, moving spheres, failed joints.

Each generator takes a ``numpy.random.Generator`` and returns per-episode arrays, episode axis
first, that :class:`neuroarm.evaluate.rollout.World` carries into the task's reset. Time is in
steps of ``STEP_S`` seconds (docs/protocols.md, "Beyond the studies").

- :func:`tracking_paths`: a target moving at constant speed on a random smooth path: each step
  its heading turns by up to ``max_turn`` about a random axis perpendicular to it (a bounded
  turn rate), and where the next point would leave the workspace shell it turns toward the
  shell's centre instead (by up to twice ``max_turn``).
- :func:`moving_spheres`: 1 to ``k`` spheres placed at random between the start tool position and
  the target (D'Silva & Miikkulainen 2009 evolve controllers among moving obstacles); a moving one
  crosses the start-target line on a straight path, passing it at mid-episode. Empty slots repeat
  sphere 0, so every episode has ``k`` spheres and the extra ones change nothing.
- :func:`failed_joints`: one active joint locked for the whole episode (the thesis's future work),
  none in a share of episodes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from neuroarm.tasks.actions_numpy import f32
# the placement rules' distances: the NumPy twin of the task's, in its float32, with no JAX dispatch
# (and XLA compile) for every redraw's new shape
from neuroarm.tasks.obstacles_numpy import link_distances

STEP_S = 0.1  # s per step: a 5-degree joint step in 0.1 s is 50 deg/s, within industrial arms' joint speeds


@dataclasses.dataclass(frozen=True)
class Shell:
    """The workspace a moving target stays in: distance from ``centre_of_reach`` within
    [r_min, r_max] (m), height within [z_min, z_max] (m), x >= x_min (in front of the base);
    ``home`` is the point a target turns toward when it would leave."""

    centre_of_reach: tuple[float, float, float] = (0.0, 0.0, 0.46)  # OSCAR-6's shoulder (reach 1.01 m from it)
    r_min: float = 0.35
    r_max: float = 1.00
    z_min: float = -0.25
    z_max: float = 1.40
    x_min: float = 0.05
    home: tuple[float, float, float] = (0.55, 0.0, 0.60)

    def contains(self, p: np.ndarray) -> np.ndarray:
        """Whether points (..., 3) lie in the shell."""
        r = np.linalg.norm(p - np.asarray(self.centre_of_reach), axis=-1)
        return (r >= self.r_min) & (r <= self.r_max) & (p[..., 2] >= self.z_min) & (p[..., 2] <= self.z_max) & \
            (p[..., 0] >= self.x_min)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _rotate(v: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: ``v`` (E, 3) rotated by ``angle`` (E,) about unit ``axis`` (E, 3) perpendicular to it."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(axis, v) * s


def _turn_toward(v: np.ndarray, goal: np.ndarray, max_angle: float) -> np.ndarray:
    """``v`` (E, 3) turned toward the direction ``goal`` (E, 3) by at most ``max_angle`` rad."""
    u, g = _unit(v), _unit(goal)
    angle = np.arccos(np.clip((u * g).sum(axis=1), -1.0, 1.0))
    axis = np.cross(u, g)
    straight = np.linalg.norm(axis, axis=1) < 1e-9  # already aligned (or opposite: any axis does)
    axis[straight] = np.cross(u[straight], [0.0, 0.0, 1.0]) + 1e-6
    return _rotate(v, _unit(axis), np.minimum(angle, max_angle))


def tracking_paths(rng: np.random.Generator, starts: np.ndarray, n_steps: int, speed: float = 0.10,
                   max_turn_deg: float = 20.0, shell: Shell = Shell()) -> np.ndarray:
    """Target paths (E, n_steps + 1, 3) m from ``starts`` (E, 3) at ``speed`` m/s (``STEP_S`` per step)."""
    e = len(starts)
    max_turn = np.radians(max_turn_deg)
    p = np.asarray(starts, np.float64).copy()
    v = _unit(rng.normal(size=(e, 3))) * speed * STEP_S
    path = [p.copy()]
    for _ in range(n_steps):
        axis = _unit(np.cross(v, rng.normal(size=(e, 3))))
        turned = _rotate(v, axis, rng.uniform(-max_turn, max_turn, e))
        out = ~shell.contains(p + turned)
        if out.any():
            turned[out] = _turn_toward(v[out], np.asarray(shell.home) - p[out], 2 * max_turn)
        v = turned
        p = p + v
        path.append(p.copy())
    return np.stack(path, axis=1)


@dataclasses.dataclass(frozen=True)
class SphereRule:
    """How :func:`moving_spheres` places spheres: radii (m), the share of the start-target line
    their (mid-episode) centres lie on, a random offset from it (m), moving speeds (m/s), the share
    of spheres that move, and the clearances (m) kept from the start pose's arm and from the target."""

    radius: tuple[float, float] = (0.05, 0.08)
    along: tuple[float, float] = (0.3, 0.7)
    offset: float = 0.08
    speed: tuple[float, float] = (0.05, 0.10)
    share_moving: float = 0.5
    start_clearance: float = 0.02
    target_clearance: float = 0.03


def _draw_spheres(rng, tool0, targets, n_steps, k, counts, moving, rule: SphereRule):
    """One draw of centres at step 0 (E, k, 3), radii (E, k) and velocities per step (E, k, 3)."""
    e = len(targets)
    line = targets - tool0
    mid = tool0 + rng.uniform(*rule.along, (e, k, 1)) * line[:, None] + \
        _unit(rng.normal(size=(e, k, 3))) * rule.offset * rng.uniform(size=(e, k, 1)) ** (1 / 3)
    radius = rng.uniform(*rule.radius, (e, k))
    across = _unit(np.cross(line[:, None], rng.normal(size=(e, k, 3))))  # perpendicular to the line
    vel = across * rng.uniform(*rule.speed, (e, k, 1)) * STEP_S * moving[..., None]
    centre0 = mid - vel * (n_steps / 2)  # a moving sphere passes its mid point at mid-episode
    slot = np.arange(k)[None, :] < counts[:, None]  # empty slots repeat sphere 0
    for a in (centre0, vel):
        a[~slot] = np.broadcast_to(a[:, :1], a.shape)[~slot]
    radius[~slot] = np.broadcast_to(radius[:, :1], radius.shape)[~slot]
    return centre0, radius, vel


def moving_spheres(rng: np.random.Generator, chain0: np.ndarray, tool0: np.ndarray, targets: np.ndarray, n_steps: int,
                   k: int = 3, n_spheres: int | None = None, n_moving: int | None = None,
                   rule: SphereRule = SphereRule(), link_radius: float = 0.03,
                   n_fixed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Spheres (E, k, 4) at step 0 (x, y, z, radius, m) and their velocities (E, k, 3) m per step.

    ``chain0`` (M, 3): the arm's chain points in the start pose, ``tool0`` (3,) its tool;
    ``n_spheres``: spheres per episode (default uniform 1..k); ``n_moving``: how many of them move
    (default each with ``rule.share_moving``). An episode is drawn again until no sphere touches
    the start pose's arm (within ``start_clearance``), none comes within ``target_clearance``
    of a link's reach of the target during the episode, and none ever runs into the links that no
    joint moves (the first ``n_fixed`` chain points: the base column of OSCAR-6), which nothing can dodge."""
    e = len(targets)
    counts = np.full(e, n_spheres) if n_spheres else rng.integers(1, k + 1, e)
    if n_moving is None:
        moving = rng.random((e, k)) < rule.share_moving
    else:
        moving = np.arange(k)[None, :] < np.full((e, 1), n_moving)
    out_c, out_r, out_v = np.zeros((e, k, 3)), np.zeros((e, k)), np.zeros((e, k, 3))
    todo = np.arange(e)
    for _ in range(200):
        c, r, v = _draw_spheres(rng, tool0, targets[todo], n_steps, k, counts[todo], moving[todo], rule)
        gaps = link_distances(f32(chain0[:, :, None]), f32(np.concatenate([c, r[..., None]], -1).transpose(1, 2, 0)))
        clear_start = (np.asarray(gaps) - link_radius - r.T[None] >= rule.start_clearance).all(axis=(0, 1))
        t = np.arange(n_steps + 1)[None, None, :, None]
        centres = c[:, :, None] + v[:, :, None] * t  # (E', k, T+1, 3)
        dist = np.linalg.norm(centres - targets[todo][:, None, None], axis=-1).min(axis=2)
        clear_goal = (dist - r - link_radius >= rule.target_clearance).all(axis=1)
        ok = clear_start & clear_goal & _clear_of_fixed_links(chain0[:n_fixed], centres, r, link_radius + rule.start_clearance)
        out_c[todo[ok]], out_r[todo[ok]], out_v[todo[ok]] = c[ok], r[ok], v[ok]
        todo = todo[~ok]
        if not todo.size:
            break
    else:
        raise ValueError(f"could not place spheres for {todo.size} targets: the targets are too close to the start")
    return np.concatenate([out_c, out_r[..., None]], axis=-1), out_v


def _clear_of_fixed_links(points: np.ndarray, centres: np.ndarray, radius: np.ndarray, margin: float) -> np.ndarray:
    """Whether spheres moving through ``centres`` (E, k, T, 3) with ``radius`` (E, k) stay more than
    ``margin`` clear of the segments between ``points`` (M, 3) at every step; (E,) bool."""
    if len(points) < 2:
        return np.ones(len(centres), bool)
    e, k, t, _ = centres.shape
    spheres = np.concatenate([centres.reshape(e, k * t, 3), np.repeat(radius, t, axis=1)[..., None]], -1)
    gaps = link_distances(f32(points[:, :, None]), f32(spheres.transpose(1, 2, 0))) - spheres[..., 3].T[None]
    return (gaps > margin).all(axis=(0, 1))


def failed_joints(rng: np.random.Generator, n: int, active: tuple[bool, ...], share_intact: float) -> np.ndarray:
    """Per-episode joint masks (n, J) bool: one uniformly chosen active joint locked (False) for
    the whole episode, or none in a ``share_intact`` of episodes."""
    idx = np.flatnonzero(active)
    free = np.ones((n, len(active)), bool)
    broken = rng.random(n) >= share_intact
    free[np.flatnonzero(broken), rng.choice(idx, broken.sum())] = False
    return free


def locked_joint(n: int, n_joints: int, joint: int) -> np.ndarray:
    """Masks (n, J) with the 0-based ``joint`` locked in every episode."""
    free = np.ones((n, n_joints), bool)
    free[:, joint] = False
    return free
