"""Tasks (reset/step pairs) and target sets.

The names load on first use, so the JAX-free parts (``tasks.sizes``, ``tasks.targets``) can be
imported by ``neuroarm protocols`` and ``neuroarm targets`` without the simulator (JAX).
"""

_LAZY = {"ReachState": "reach", "ReachTask": "reach", "distance": "reach", "FloorSector": "targets",
         "read_scenarios_csv": "targets", "read_targets_csv": "targets", "write_scenarios_csv": "targets",
         "write_targets_csv": "targets"}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        from neuroarm.tasks import reach, targets

        return getattr({"reach": reach, "targets": targets}[_LAZY[name]], name)
    raise AttributeError(f"module 'neuroarm.tasks' has no attribute {name!r}")
