"""Independent measurement jobs of a reproduction, run side by side in fresh interpreters.

A reproduction's measurements after its runs (``reproduce beyond``: six parts and the
animations) are independent and mostly single-threaded: tracing and XLA compilation hold one
core, and tracing holds Python's GIL, so threads barely overlap them (measured on the quick beyond
runs, 2 cores: 193 s one after another, 169 s in two threads, 137 s in two processes). Each job is
``module:function`` called with JSON arguments in its own ``python -m neuroarm.reproduce.parallel``
process, which inherits the parent's environment (XLA flags, compilation cache) and its stderr.
A job hands its result back through the files it writes (a part's ``evals/<part>.json``), so
nothing crosses between the processes but JSON and exit codes; a failed job stops the others and
raises here. The results are the same as one after another: every job is deterministic and
shares no state with the others.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import time

from neuroarm._platform import usable_cores


def _call(target: str, args: list, worker: bool = False) -> None:
    module, name = target.split(":")
    fn = getattr(importlib.import_module(module), name)
    if worker and "jax" in sys.modules:  # as the CLI does; jobs without JAX do not pay its import
        from neuroarm._platform import enable_compilation_cache

        enable_compilation_cache()
    fn(*args)


def run_calls(calls: list[tuple[str, list]], workers: int | None = None) -> None:
    """Call each ``"module:function"`` with its JSON-serialisable positional arguments, up to
    ``workers`` at a time (default: the usable cores), each in a fresh interpreter, in the order
    given (list the longest first: the next call starts when one ends). With one worker or one
    call they run here, one after another. RuntimeError naming the first call that failed."""
    n = min(len(calls), usable_cores() if workers is None else workers)
    if n <= 1:
        for target, args in calls:
            _call(target, args)
        return
    pending, running = list(calls), []
    try:
        while pending or running:
            while pending and len(running) < n:
                target, args = pending.pop(0)
                cmd = [sys.executable, "-m", "neuroarm.reproduce.parallel", target, json.dumps(args)]
                running.append((target, subprocess.Popen(cmd, stdout=subprocess.DEVNULL)))
            for job in [j for j in running if j[1].poll() is not None]:
                running.remove(job)
                if job[1].returncode:
                    raise RuntimeError(f"{job[0]} failed (exit code {job[1].returncode}; its error is above)")
            time.sleep(0.05)
    finally:
        for _, proc in running:  # a failure or an interrupt: the others stop too (finished parts are on disk)
            proc.terminate()
        for _, proc in running:
            proc.wait()


if __name__ == "__main__":  # a worker: python -m neuroarm.reproduce.parallel module:function '[args...]'
    from neuroarm._platform import configure_host_devices

    configure_host_devices()  # a no-op under a parent that set XLA_FLAGS (they are inherited)
    _call(sys.argv[1], json.loads(sys.argv[2]), worker=True)
