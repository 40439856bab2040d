"""Independent measurement jobs of a reproduction, run side by side in fresh interpreters.

A reproduction's measurements after its runs (``reproduce beyond``: six parts and the
animations) are independent and mostly single-threaded: tracing and XLA compilation hold one
core, and tracing holds Python's GIL, so threads barely overlap them (measured on the quick beyond
runs, 2 cores: 193 s one after another, 169 s in two threads, 137 s in two processes). Each job is
``module:function`` called with JSON arguments in its own ``python -m neuroarm.reproduce.parallel``
process, which inherits the parent's environment (XLA flags, compilation cache) and its stderr.
A job hands its result back through the files it writes (a part's ``evals/<part>.json``), so
nothing crosses between the processes but JSON and exit codes. The results are the same as one
after another: every job is deterministic and shares no state with the others.

Workers run in their own session, so a Ctrl-C at the terminal reaches the parent alone; on a
stop request (:mod:`neuroarm.interrupts`) or an error the parent terminates them and waits for
them. A failed job lets the running ones finish (their files are kept for the next attempt),
starts no other, and raises. On a GPU everything runs in this process: each JAX process would
reserve most of the device's memory (nothing here has been measured on a GPU).
"""

from __future__ import annotations

import importlib
import json
import signal
import subprocess
import sys
import time

from neuroarm import interrupts
from neuroarm._platform import configure_host_devices, enable_compilation_cache, usable_cores


def _resolve(target: str):
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)


def _call(target: str, args: list, worker: bool = False) -> None:
    fn = _resolve(target)
    if worker and "jax" in sys.modules:  # as the CLI does; jobs without JAX do not pay its import
        enable_compilation_cache()
    fn(*args)


def _on_cpu() -> bool:
    jax = sys.modules.get("jax")  # not imported: nothing here has chosen a device yet
    return jax is None or jax.default_backend() == "cpu"


def _failure(target: str, code: int) -> str:
    if code < 0:
        return f"{target} was killed by {signal.Signals(-code).name}"
    return f"{target} failed (exit code {code}; its error is above)"


def run_calls(calls: list[tuple[str, list]], workers: int | None = None) -> None:
    """Call each ``"module:function"`` with its JSON-serialisable positional arguments, up to
    ``workers`` at a time (default: the usable cores), each in a fresh interpreter, in the order
    given (list the longest first: the next call starts when one ends). With one worker, one call
    or a GPU they run here, one after another. RuntimeError naming every call that failed."""
    n = min(len(calls), usable_cores() if workers is None else workers)
    if n <= 1 or not _on_cpu():
        for target, args in calls:
            _call(target, args)
        return
    pending, running, failed = list(calls), [], []
    try:
        while running or (pending and not failed):
            while pending and not failed and len(running) < n:
                target, args = pending.pop(0)
                cmd = [sys.executable, "-m", "neuroarm.reproduce.parallel", target, json.dumps(args)]
                running.append((target, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, start_new_session=True)))
            for job in [j for j in running if j[1].poll() is not None]:
                running.remove(job)
                if job[1].returncode:
                    failed.append(_failure(job[0], job[1].returncode))
            interrupts.check()
            time.sleep(0.05)
    finally:
        for _, proc in running:  # a stop request or an error here: the workers stop too
            proc.terminate()
        for _, proc in running:
            proc.wait()
    if failed:
        raise RuntimeError("; ".join(failed))


def _worker(argv: list[str]) -> None:
    """A worker: ``python -m neuroarm.reproduce.parallel module:function '[args...]'``."""
    configure_host_devices()  # a no-op under a parent that set XLA_FLAGS (they are inherited)
    _call(argv[0], json.loads(argv[1]), worker=True)


if __name__ == "__main__":
    _worker(sys.argv[1:])
