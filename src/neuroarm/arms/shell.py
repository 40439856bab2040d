"""The reach shell of a revolute chain: the radii a tool point can never leave, and targets outside them.

A revolute joint k turns everything after it rigidly about its axis (``z_{k-1}`` through the
frame origin ``O_{k-1}``), so the distance between the axis points of two consecutive active
joints, and from the last one to the tool point, never changes: the chain is a polyline of
fixed segment lengths ``L_1 .. L_m`` hinged at those points. Measured from a point ``c`` that
no joint moves (the base origin, or an axis point that lies on every earlier active axis, like
the shoulder of OSCAR-6 on the joint-1 axis), the tool is, by the triangle inequality, between

    inner = max(0, max_j L_j - (sum_j L_j - max_j L_j))   and   outer = sum_j L_j

(for a planar two-link arm exactly ``|l1 - l2| .. l1 + l2``). Joint limits only shrink the
reachable set, so a target outside any of these shells is certainly out of reach; one inside may
still be unreachable (the check is necessary, not sufficient).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from neuroarm.arms.spec import Arm, rpy_matrix
from neuroarm.errors import UserError

TOL = 1e-6  # metres: targets on the boundary (a stretched arm) are reachable
_FIXED_TOL = 1e-9  # metres: an axis point that moves less than this over random poses is fixed


@dataclasses.dataclass(frozen=True)
class Shell:
    """Tool distances from ``centre`` (world, metres) lie within ``[inner, outer]``."""

    centre: tuple[float, float, float]
    inner: float
    outer: float


def _points(arm: Arm, q: np.ndarray) -> np.ndarray:
    """World positions (J + 2, 3): DH frame origins O_0 .. O_J, then the tool point; float64.
    Frame i from i-1: ``Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, frame 0 at the base pose."""
    rot, pos = rpy_matrix(arm.base_rpy), np.asarray(arm.base_xyz, float)
    origins, rots = [pos], [rot]
    for i, qi in enumerate(q):
        th, ca, sa = qi + arm.theta_offset[i], np.cos(arm.alpha[i]), np.sin(arm.alpha[i])
        ct, st = np.cos(th), np.sin(th)
        pos = pos + rot @ np.array([arm.a[i] * ct, arm.a[i] * st, arm.d[i]])
        rot = rot @ np.array([[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0.0, sa, ca]])  # Rz(th) Rx(alpha)
        origins.append(pos)
        rots.append(rot)
    tool = origins[arm.tool_frame] + rots[arm.tool_frame] @ np.asarray(arm.tool_offset, float)
    return np.array(origins + [tool])


def tool_point(arm: Arm, q) -> np.ndarray:
    """The tool point (3,) in the world for one configuration ``q`` (J,) rad, metres, float64."""
    return _points(arm, np.asarray(q, float))[-1]


def _poses(arm: Arm, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random configurations within the limits, inactive joints at their fixed value, (n, J)."""
    lo, hi = np.asarray(arm.lower, float), np.asarray(arm.upper, float)
    q = rng.uniform(lo, hi, (n, len(lo)))
    return np.where(np.asarray(arm.active), q, np.asarray(arm.fixed, float))


def reach_shells(arm: Arm, n_poses: int = 8) -> list[Shell]:
    """One shell about every point of the chain no joint moves (base origin, fixed axis points).

    The hinge points are the axis points ``O_{k-1}`` of the active joints ``k <= tool_frame``;
    a hinge is fixed when random poses (``n_poses``, a fixed seed) leave it where it is.
    """
    hinges = [k - 1 for k in range(1, arm.tool_frame + 1) if arm.active[k - 1]]
    pts = np.stack([_points(arm, q) for q in _poses(arm, n_poses, np.random.default_rng(0))])  # (n, J + 2, 3)
    chain = [0] + hinges + [pts.shape[1] - 1]  # base origin, hinges, tool
    seg = np.linalg.norm(np.diff(pts[0, chain], axis=0), axis=1)
    shells = []
    for j, idx in enumerate(chain[:-1]):
        if np.ptp(pts[:, idx], axis=0).max() > _FIXED_TOL:
            continue  # this hinge moves with an earlier joint: not a centre
        rest = seg[j:]
        outer = float(rest.sum())
        shell = Shell(tuple(float(v) for v in pts[0, idx]), max(0.0, float(2 * rest.max() - outer)), outer)
        if shell not in shells:  # a hinge at the base origin gives the base's shell again
            shells.append(shell)
    return shells


def check_in_shell(arm: Arm, targets: np.ndarray, source: str, rows: bool = True) -> None:
    """Refuse the first target (rows 1-based after a header line, as in a targets CSV; ``rows``
    False: one target, no row) outside a reach shell of ``arm``, naming it, its distance and the shell."""
    targets = np.asarray(targets, float)
    for shell in reach_shells(arm):
        dist = np.linalg.norm(targets - np.asarray(shell.centre), axis=1)
        bad = np.nonzero((dist > shell.outer + TOL) | (dist < shell.inner - TOL))[0]
        if bad.size:
            i = int(bad[0])
            x, y, z = targets[i]
            where = "the base" if not any(shell.centre) else "({:.3f}, {:.3f}, {:.3f})".format(*shell.centre)
            row = f"row {i + 2}: " if rows else ""
            raise UserError(f"{source}: {row}target ({x:.3f}, {y:.3f}, {z:.3f}) m is {dist[i]:.3f} m from "
                            f"{where}, outside the reach of arm {arm.name!r} (a shell of {shell.inner:.3f} to "
                            f"{shell.outer:.3f} m about it)")
