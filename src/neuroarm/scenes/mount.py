"""Where the arm stands: a scene in the base frame of the arm it is drawn for.

A scene file is written in its own frame. Its ``bases`` key places an arm (by its name, as
``neuroarm arms`` lists it) in that frame: the origin of the arm's base frame at ``xyz`` (m),
turned ``yaw_deg`` about the scene's z axis, as a URDF's fixed joint from the world to the base
would (a floor stays a floor). An arm the key does not name stands at the scene's origin,
unturned. The task and the scenario files work in the arm's base frame, so before drawing,
:func:`in_arm_frame` moves every part of the scene into it: x_base = Rz(yaw)^T (x_scene - xyz) for
points, Rz(yaw)^T for directions and orientations, and the random boxes' yaw span by -yaw
(the random obstacles are placed along the start-tool -> target segment, which needs no change).
"""

from __future__ import annotations

import math

import numpy as np

from neuroarm.errors import UserError
from neuroarm.scenes.schema import Scene, rpy_to_quat

_POINTS = ("point", "centre", "p0", "p1")  # the fields that are positions, in any part
_DIRECTIONS = ("normal", "axis", "approach")  # approach: the target spec's, optional


def _quat_mul(a, b) -> tuple[float, ...]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _moved(part, rot: np.ndarray, origin: np.ndarray, turn: tuple[float, ...], yaw_deg: float):
    """``part`` (a primitive, region, random rule or the target spec) in the base frame: positions, directions,
    orientations and a random box's yaw span (``rot`` = Rz(yaw), ``turn`` its inverse as a quaternion)."""
    update = {}
    for name in _POINTS:
        if hasattr(part, name):
            update[name] = tuple(float(x) for x in rot.T @ (np.asarray(getattr(part, name), np.float64) - origin))
    for name in _DIRECTIONS:
        if getattr(part, name, None) is not None:
            update[name] = tuple(float(x) for x in rot.T @ np.asarray(getattr(part, name), np.float64))
    if hasattr(part, "quat_wxyz"):  # a box or a region: its orientation, as a quaternion
        update.update(quat_wxyz=_quat_mul(turn, part.quaternion()), rpy_deg=None, rpy_rad=None)
    if hasattr(part, "yaw_deg"):  # a random box rule: the span of its turn about z
        update["yaw_deg"] = (part.yaw_deg[0] - yaw_deg, part.yaw_deg[1] - yaw_deg)
    return part.model_copy(update=update)


def in_arm_frame(scene: Scene, arm_name: str) -> Scene:
    """``scene`` in the base frame of the arm ``arm_name`` (module docstring), with ``bases``
    emptied; the scene itself where the arm stands at the origin, unturned."""
    base = scene.bases.get(arm_name)
    near = [k for k in scene.bases if k != arm_name and k.lower() == arm_name.lower()]
    if base is None and near:
        raise UserError(f"{scene.name}: bases names {near[0]!r}, not the arm {arm_name!r} (names are case-sensitive)")
    if base is None or (not any(base.xyz) and base.yaw_deg == 0.0):
        return scene
    yaw = math.radians(base.yaw_deg)
    rot = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    turn = rpy_to_quat((0.0, 0.0, -yaw))  # Rz(-yaw): scene orientations seen from the base
    origin = np.asarray(base.xyz, np.float64)
    move = lambda parts: [_moved(p, rot, origin, turn, base.yaw_deg) for p in parts]  # noqa: E731
    target = _moved(scene.target, rot, origin, turn, base.yaw_deg)  # its approach direction
    target = target.model_copy(update={"regions": move(scene.target.regions)})
    return scene.model_copy(update={"static": move(scene.static), "random": move(scene.random), "bases": {},
                                    "target": target})
