"""Arms: DH chain specs, presets, batched forward kinematics.

Public contract: ``get_arm(name)`` returns an :class:`Arm`; ``frame_positions(arm, q)`` maps
``q`` (N, J) radians to frame origins (N, J+1, 3) metres, standard DH, frame 0 at the base.
"""

from __future__ import annotations

from pathlib import Path

from neuroarm.arms.presets import PRESETS
from neuroarm.arms.spec import Arm, Gripper, arm_from_dict, load_arm_file
from neuroarm.errors import UserError

__all__ = [
    "Arm", "Gripper", "arm_from_dict", "chain_points", "frame_positions", "frames",
    "get_arm", "list_arms", "load_arm_file", "tool_position",
]


_KINEMATICS = ("chain_points", "frame_positions", "frames", "tool_position")


def __getattr__(name: str):
    """The kinematics (JAX) load on first use, so ``neuroarm arms`` lists the presets without JAX."""
    if name in _KINEMATICS:
        from neuroarm.arms import kinematics

        return getattr(kinematics, name)
    raise AttributeError(f"module 'neuroarm.arms' has no attribute {name!r}")


def get_arm(name: str) -> Arm:
    """Return a preset arm by name, or load one from a ``.yaml``/``.yml``/``.toml`` file path.

    >>> get_arm("thesis6").n_joints
    6
    """
    if name in PRESETS:
        return PRESETS[name]
    if Path(name).suffix.lower() in (".yaml", ".yml", ".toml"):
        return load_arm_file(name)
    raise UserError(f"unknown arm {name!r}; presets: {', '.join(sorted(PRESETS))} (or a .yaml/.toml DH file)")


def list_arms() -> list[Arm]:
    return [PRESETS[k] for k in sorted(PRESETS)]
