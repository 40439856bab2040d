"""neuroarm: evolve neural-network controllers for robot arms on a batched kinematic simulator.

``neuroarm.load_policy(RUN)`` returns a run's controller (:class:`neuroarm.policy.Policy`); it
loads on first use, so ``import neuroarm`` (and ``neuroarm --help``) stays free of JAX.
"""

__version__ = "0.1.0"

_LAZY = ("load_policy", "Policy")  # from neuroarm.policy


def __getattr__(name: str):
    if name in _LAZY:
        from neuroarm import policy

        return getattr(policy, name)
    raise AttributeError(f"module 'neuroarm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))
