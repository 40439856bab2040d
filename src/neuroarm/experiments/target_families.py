"""The target families: how each protocol draws its targets (docs/protocols.md), in NumPy.

``thesis``: uniform on the thesis floor sector; ``report``: uniform in joint space of OSCAR-6's
joints 1-3 (wrist centre); ``report-obstacles``: report targets that leave room for the midpoint
sphere; ``report-short`` / ``report-obstacles-short``: the same within a distance band of the start
tool position; ``toy``: a planar sector; ``arm-poses``: any arm's reach around its start pose.

The forward kinematics and the sphere check are the NumPy twins of the simulator's
(:mod:`neuroarm.arms.numpy_fk`, :mod:`neuroarm.tasks.obstacles_numpy`), equal to the bit, so the
sets are those the JAX code drew, and ``neuroarm targets`` draws them without JAX.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from neuroarm.arms import Arm, get_arm
from neuroarm.arms.numpy_fk import chain_points, frames, tool_position
from neuroarm.errors import UserError
from neuroarm.experiments.protocol_table import DEG, REPORT_START, ProtocolSpec
from neuroarm.tasks.obstacles_numpy import collides
from neuroarm.tasks.targets import FloorSector

THESIS_SECTOR = FloorSector()


def thesis_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform targets on the thesis floor sector, (n, 3) metres."""
    return THESIS_SECTOR.uniform(rng, n)


def report_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Targets uniform in joint space of oscar6 joints 1-3 (joint 1 within a 180 deg sweep), wrist centre, (n, 3) m.

    Joint 2 in [-60, 30] deg and joint 3 in [-150, -30] deg keep the wrist in front of and
    around shoulder height (docs/protocols.md).
    """
    arm = get_arm("oscar6-wrist")
    q = np.zeros((n, 6))
    q[:, 0] = rng.uniform(-90, 90, n) * DEG
    q[:, 1] = rng.uniform(-60, 30, n) * DEG
    q[:, 2] = rng.uniform(-150, -30, n) * DEG
    return np.asarray(frames(arm, q.astype(np.float32), upto=4)[:, 4], dtype=np.float64)


OBSTACLE_RADIUS = 0.08  # m, report §3.2 gives none (docs/protocols.md)
MIN_OBSTACLE_START_DISTANCE = 0.30  # m: closer targets leave no room for a sphere between tool and target


def midpoint_obstacles(arm: Arm, start, targets: np.ndarray, radius: float = OBSTACLE_RADIUS) -> np.ndarray:
    """One sphere per target at the midpoint between the start tool position and the target, (E, 1, 4)."""
    tool = np.asarray(tool_position(arm, np.asarray(start, np.float32)[None])[0], np.float64)
    centre = 0.5 * (tool + np.asarray(targets, np.float64))
    return np.concatenate([centre, np.full((len(centre), 1), radius)], axis=1)[:, None, :]


# Short faithful protocols (issue 20, docs/protocols.md): report targets whose distance from the start
# tool position lies in a band. The reach band makes the potential field's mean path on the 168
# training targets 31.8 cm (report Table 3.2: 31.04 cm); the obstacle band is the narrowest of the same
# width that leaves room for the midpoint sphere (MIN_OBSTACLE_START_DISTANCE).
REPORT_SHORT_BAND = (0.10, 0.25)  # m
REPORT_OBSTACLES_SHORT_BAND = (0.30, 0.45)  # m


def report_band_targets(rng: np.random.Generator, n: int, band: tuple[float, float] = REPORT_SHORT_BAND) -> np.ndarray:
    """Report targets (n, 3) m whose distance from the start tool position lies in ``band`` (rejection
    sampling: still uniform in the report's joint-space reach space within the band)."""
    tool = np.asarray(tool_position(get_arm("oscar6-wrist"), np.asarray(REPORT_START, np.float32)[None])[0], np.float64)
    keep: list[np.ndarray] = []
    while sum(len(k) for k in keep) < n:
        cand = report_targets(rng, 4 * n)
        d = np.linalg.norm(cand - tool, axis=1)
        keep.append(cand[(d >= band[0]) & (d <= band[1])])
    return np.concatenate(keep)[:n]


def report_obstacle_targets(rng: np.random.Generator, n: int, band: tuple[float, float] | None = None) -> np.ndarray:
    """Report targets (n, 3) that leave room for the midpoint obstacle: at least 0.30 m from the
    start tool position, and the sphere clear of the arm in its start pose (rejection sampling);
    ``band``: only targets at such a distance from the start tool position (short protocol)."""
    arm = get_arm("oscar6-wrist")
    points = np.moveaxis(chain_points(arm, np.asarray(REPORT_START, np.float32)[None]), 0, -1)  # (M, 3, 1)
    keep: list[np.ndarray] = []
    while sum(len(k) for k in keep) < n:
        cand = report_targets(rng, 2 * n) if band is None else report_band_targets(rng, 2 * n, band)
        obs = midpoint_obstacles(arm, REPORT_START, cand)
        far = 2 * np.linalg.norm(obs[:, 0, :3] - cand, axis=1) >= MIN_OBSTACLE_START_DISTANCE
        free = ~np.asarray(collides(np.broadcast_to(np.asarray(points), points.shape[:2] + (len(cand),)),
                                    np.transpose(obs, (1, 2, 0)).astype(np.float32), 0.03))
        keep.append(cand[far & free])
    return np.concatenate(keep)[:n]


def toy_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Planar targets at radius 0.3-0.8 m, azimuth -90..90 deg, z = 0."""
    return FloorSector(0.3, 0.8, -math.pi / 2, math.pi / 2).uniform(rng, n)


ARM_SWEEP = 60 * DEG  # arm-poses targets: every active joint uniform within +-60 deg of the start pose


def arm_pose_targets(rng: np.random.Generator, n: int, arm: Arm, start) -> np.ndarray:
    """Tool positions (n, 3) m of poses uniform within ``ARM_SWEEP`` of ``start`` on every active joint
    (clipped to the limits): the reach space around the start pose of any arm, as the report's
    targets are for OSCAR-6."""
    q = np.tile(np.asarray(start, np.float64), (n, 1))
    idx = list(arm.active_indices)
    q[:, idx] += rng.uniform(-ARM_SWEEP, ARM_SWEEP, (n, len(idx)))
    q = np.clip(q, arm.lower, arm.upper)
    return np.asarray(tool_position(arm, q.astype(np.float32)), np.float64)


ARM_TARGET_FAMILIES = {"arm-poses": arm_pose_targets}

TARGET_FAMILIES: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "thesis": thesis_targets, "report": report_targets, "report-obstacles": report_obstacle_targets,
    "report-short": report_band_targets,
    "report-obstacles-short": functools.partial(report_obstacle_targets, band=REPORT_OBSTACLES_SHORT_BAND),
    "toy": toy_targets,
}


def draw_targets(protocol: ProtocolSpec, rng: np.random.Generator, n: int, arm: Arm | None = None) -> np.ndarray:
    """``n`` targets (n, 3) m of ``protocol``'s family drawn with ``rng`` (``arm``: the arm-poses family's arm,
    default the protocol's); :meth:`neuroarm.experiments.protocols.Protocol.draw_targets`."""
    if protocol.targets == "scene":
        raise UserError(f"protocol {protocol.name!r} draws scenarios of a scene (targets with their obstacles): "
                        f"neuroarm targets --scene FILE --arm ARM --n N --seed S --out F")
    if protocol.targets in ARM_TARGET_FAMILIES:  # the arm's own reach space (arm-reach --arm ...)
        arm = arm or get_arm(protocol.arm)
        return ARM_TARGET_FAMILIES[protocol.targets](rng, n, arm, protocol.start_for(arm))
    return TARGET_FAMILIES[protocol.targets](rng, n)


def protocol_obstacles(protocol: ProtocolSpec, targets: np.ndarray, arm: Arm | None = None,
                       start=None) -> np.ndarray | None:
    """``protocol``'s obstacles for ``targets`` (E, 1, 4), or ``None`` without obstacles (``start``: the start
    pose actually used, default the protocol's); :meth:`neuroarm.experiments.protocols.Protocol.obstacles_for`."""
    if not protocol.n_obstacles:
        return None
    return midpoint_obstacles(arm or get_arm(protocol.arm), protocol.start if start is None else start, targets)
