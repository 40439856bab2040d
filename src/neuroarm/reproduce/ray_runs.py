"""Run a list of evolution runs as Ray tasks, one CPU each, gathering results as they finish.

The driver connects to a running cluster (``ray start --head`` there; ``auto`` finds one on this
machine) and ships its own ``neuroarm`` package to the workers (``py_modules``), so they run the
driver's code; JAX, NumPy and the other dependencies must be installed on every node. Each task
sees one XLA host device: the cluster schedules a task per CPU, so the batched evaluator's
sharding over all the node's cores (neuroarm._platform) would oversubscribe them.

Every run writes its own directory exactly as in a local run, so finished runs are kept and a
partial one resumes from its checkpoint whichever way the list is run next. Stopping the driver
(Ctrl-C, SIGTERM) cancels the tasks, which checkpoint like an interrupted ``neuroarm evolve``.
"""

from __future__ import annotations

import logging
import signal
import socket
import threading
from pathlib import Path

import neuroarm
from neuroarm._platform import enable_compilation_cache
from neuroarm.errors import UserError
from neuroarm.reproduce.progress import Tracker
from neuroarm.reproduce.spec import RunSpec, execute

ONE_DEVICE = "--xla_force_host_platform_device_count=1"
CANCEL_WAIT_S = 30.0  # how long cancelled tasks get to write their checkpoints


def _task(spec: RunSpec, root: str) -> tuple[dict, float, bool]:
    enable_compilation_cache()  # runs of a cell differ in their seed only: later ones load the program
    return execute(spec, Path(root))


def check_address(address: str):
    """``ray``, once it imports and something listens at ``address`` (ray.init retries a wrong one for minutes)."""
    try:
        import ray
    except ImportError:
        raise UserError("--ray: needs the ray package (pip install 'neuroarm[ray]')") from None
    if address != "auto" and not ray.is_initialized():
        _check_listening(address)
    return ray


def _check_listening(address: str) -> None:
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        raise UserError(f"--ray {address!r}: expected auto or HOST:PORT of the cluster's head "
                        f"(ray start --head --port)")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise UserError(f"--ray {address}: nothing answers there ({exc}); start a head with "
                        f"`ray start --head --port {port}`") from None


def connect(address: str):
    """``(ray, owned)``: ray connected to the cluster at ``address`` (``auto``: the one running on this
    machine); ``owned`` when this call made the connection (and should close it)."""
    ray = check_address(address)
    if ray.is_initialized():
        return ray, False
    on_term = signal.getsignal(signal.SIGTERM)
    try:
        ray.init(address=address, runtime_env={"py_modules": [neuroarm], "excludes": ["__pycache__"]},
                 log_to_driver=False, logging_level=logging.WARNING)
    except (ConnectionError, getattr(ray.exceptions, "AuthenticationError", ConnectionError)) as exc:
        first = str(exc).splitlines()[0]
        if "auth" in first.lower():  # Ray >= 2.52: the cluster uses token authentication
            raise UserError(f"--ray {address}: the cluster refused this machine's authentication token ({first.split('.')[0]}); "
                            f"copy the head's token (`ray get-auth-token` there) to ~/.ray/auth_token or set "
                            f"RAY_AUTH_TOKEN") from None
        raise UserError(f"--ray {address}: cannot connect to a Ray cluster ({first}); "
                        f"start one with `ray start --head` or give its ADDRESS") from None
    if callable(on_term) and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_term)  # ray.init installs its own, which exits without cancelling
    return ray, True


def run_on_ray(todo: list[RunSpec], root: Path, address: str, tracker: Tracker) -> dict[str, dict]:
    """Run ``todo`` on the cluster; returns ``{name: summary}``. A run whose ``seed_from`` names
    another run of ``todo`` is submitted when that one has finished."""
    ray, owned = connect(address)
    root = Path(root).resolve()  # workers do not share the driver's working directory
    tracker.parallel = max(1, int(ray.cluster_resources().get("CPU", 1)))
    remote = ray.remote(num_cpus=1, runtime_env={"env_vars": {"XLA_FLAGS": ONE_DEVICE}})(_task)
    waiting, pending, summaries = list(todo), {}, {}
    names = {s.name for s in todo}

    def submit_ready() -> None:
        for spec in list(waiting):
            dep = spec.config.get("seed_from")
            if dep in names and dep not in summaries:
                continue
            pending[remote.remote(spec, str(root))] = spec
            waiting.remove(spec)
            tracker.started(spec)

    try:
        submit_ready()
        while pending:
            [ref], _ = ray.wait(list(pending), num_returns=1)
            spec = pending.pop(ref)
            try:
                summary, seconds, resumed = ray.get(ref)
            except ray.exceptions.RayTaskError as exc:
                if isinstance(exc.cause, UserError):
                    raise UserError(f"run {spec.name}: {exc.cause}") from None
                raise
            summaries[spec.name] = summary
            tracker.finished(spec, seconds, resumed)
            submit_ready()
    except BaseException:
        for ref in pending:
            ray.cancel(ref)  # a running task gets KeyboardInterrupt and checkpoints
        if pending:
            ray.wait(list(pending), num_returns=len(pending), timeout=CANCEL_WAIT_S)
        raise
    finally:
        if owned:
            ray.shutdown()
    return summaries
