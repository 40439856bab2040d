"""Process-level JAX settings that must happen before ``import jax``."""

from __future__ import annotations

import os
import sys


def configure_host_devices() -> None:
    """Expose one XLA host device per CPU core (unless the user set XLA_FLAGS for it).

    XLA runs a CPU computation on about one core; the batched evaluator shards the population
    over these devices to use them all. Has no effect once JAX is imported, nor on GPU devices.
    """
    if "jax" in sys.modules:
        return
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if n > 1:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n}".strip()
