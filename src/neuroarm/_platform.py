"""Process-level JAX settings that must happen before ``import jax``."""

from __future__ import annotations

import math
import os
import sys


def usable_cores(cgroup: str = "/sys/fs/cgroup") -> int:
    """The CPU cores this process may run on: its affinity where the OS says, else the count, and no
    more than a container's CPU quota allows (cgroup v2 ``cpu.max`` or v1 ``cpu.cfs_quota_us``,
    rounded up): a container limited to 2 CPUs on a 64-core host gets 2 workers, not 64."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    quota = cpu_quota(cgroup)
    return max(1, min(n, math.ceil(quota))) if quota is not None else n


def cpu_quota(cgroup: str = "/sys/fs/cgroup") -> float | None:
    """CPUs the cgroup quota allows (quota / period); None without a quota ("max", -1) or a readable file."""
    v2 = _read(os.path.join(cgroup, "cpu.max"))
    if v2 is not None:
        fields = v2.split()
    else:
        fields = [_read(os.path.join(cgroup, "cpu", f"cpu.cfs_{k}_us")) for k in ("quota", "period")]
    try:
        quota, period = float(fields[0]), float(fields[1])
    except (TypeError, ValueError, IndexError):
        return None
    return quota / period if quota > 0 and period > 0 else None


def _read(path: str) -> str | None:
    try:
        with open(path) as fh:
            return fh.read()
    except OSError:
        return None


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
    n = usable_cores()
    if n > 1:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={n}".strip()


def enable_compilation_cache() -> None:
    """Keep compiled XLA programs on disk (``$NEUROARM_JAX_CACHE``, default
    ``~/.cache/neuroarm/jax``; ``NEUROARM_JAX_CACHE=off`` disables it).

    Runs of one protocol differ only in their seed, which is data, so a reproduction's second
    and later runs of a setting load their program instead of compiling it (measured: 3.4 s ->
    0.3 s per short run). Every program is kept, however quickly it compiles: a CLI command's
    eager array operations are some 40 programs of 10-90 ms each, which a warm ``neuroarm evolve
    --protocol toy-reach --evals 300`` compiled again every time (4.3-5.2 s with a 0.2 s floor,
    3.5-3.8 s without). Stale entries are harmless: the key is a hash of the program. Nothing
    evicts them: the directory grows by each distinct program (a toy-reach evolve: 41 entries,
    348 KB) and may be deleted at any time.
    """
    path = os.environ.get("NEUROARM_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "neuroarm", "jax"))
    if path.lower() == "off":
        return
    import jax

    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return  # a read-only home: compile every time
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
