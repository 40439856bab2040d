"""The arm and task settings of an exported controller, read from its ``io.json`` (NumPy only).

Copied into every export as ``neuroarm_kit/spec.py`` (with :func:`neuroarm.arms.spec.rpy_matrix`
appended): the copied kinematics read an :class:`Arm` (the DH table of ``io.json["arm_model"]``)
and the copied task step a :class:`Task` (``io.json["task"]``: every field of the run's
:class:`~neuroarm.tasks.ReachTask`), each with the attributes of the simulator's classes.
"""

from __future__ import annotations


class Arm:
    """A serial DH chain: ``d``, ``a``, ``alpha``, ``theta_offset`` per joint (m, rad), joint limits
    ``lower``/``upper`` (rad), ``active`` joints, ``fixed`` angles, ``tool_frame``, ``tool_offset`` (m),
    ``base_xyz`` (m) and ``base_rpy`` (rad), ``start`` (rad or None)."""

    def __init__(self, model: dict) -> None:
        for key, value in model.items():
            setattr(self, key, tuple(value) if isinstance(value, list) else value)
        self.active = tuple(bool(v) for v in self.active)

    @property
    def n_joints(self) -> int:
        return len(self.d)

    @property
    def active_indices(self) -> tuple[int, ...]:
        return tuple(i for i, on in enumerate(self.active) if on)

    @property
    def n_active(self) -> int:
        return len(self.active_indices)

    @property
    def start_pose(self) -> tuple[float, ...]:
        return self.fixed if self.start is None else self.start


class Task:
    """The reach task's settings (``io.json["task"]``) on ``arm``: ``n_steps``, ``max_delta`` (rad),
    ``inputs``, ``mode``, ``stop_threshold``, ``locked`` (0-based joints), ``n_obstacles``,
    ``link_radius`` (m), ``sensor_range`` (m), ``sensor_points``, ``collision_substeps``,
    ``max_cartesian`` (m), ``residual``, ``residual_base``, ``residual_fade``, ``safety_margin`` (m),
    ``run_full``, ``moving_obstacles``, ``filter_retries``, ``filter_slide`` (0 in a kit exported before it),
    ``filter_links`` (0 in a kit exported before it),
    ``approach`` (None, or the unit direction the straight-clear base turns the tool toward; absent in a kit
    exported before it)."""

    def __init__(self, arm: Arm, fields: dict) -> None:
        self.arm = arm
        for key, value in fields.items():
            setattr(self, key, tuple(value) if isinstance(value, list) else value)
        self.locked = tuple(int(j) for j in self.locked)

    @property
    def start_pose(self) -> tuple[float, ...]:
        return self.arm.start_pose if self.start is None else self.start
