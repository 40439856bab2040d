"""``neuroarm sweep --ray`` against a local Ray head (127.0.0.1, 2 CPUs) started by the test."""

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

pytest.importorskip("ray", reason="ray is not installed (pip install 'neuroarm[ray]'); the Ray sweep test needs it")

from sweep_checks import kill_and_resume, sweep_cmd  # noqa: E402  (tests/sweep_checks.py)

PORTS = ("port", "node-manager-port", "object-manager-port", "dashboard-agent-listen-port",
         "dashboard-agent-grpc-port", "runtime-env-agent-port", "metrics-export-port")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_token():
    """A fresh RAY_AUTH_TOKEN for the head and every sweep this module starts: Ray >= 2.52 may
    require one (local clusters do by default from 2.5x on)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))
        yield


@pytest.fixture(scope="module")
def ray_head(ray_token):
    """``ray start --head --block`` on free ports with its own temp dir, so it neither meets nor stops
    another Ray on this machine (``ray stop`` would stop them all); SIGTERM ends it and its processes."""
    ports = {name: _free_port() for name in PORTS}
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
    log = Path(temp) / "head.log"
    cmd = [str(Path(sys.executable).parent / "ray"), "start", "--head", "--block", "--node-ip-address=127.0.0.1",
           "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp}",
           *(f"--{name}={port}" for name, port in ports.items())]
    # stop at once (default: 30 s drain); workers at the tests' own priority: at Ray's default nice 15 they
    # starve behind make test's other worker (measured beside two busy processes: the first test below
    # took 239 s with nice-15 workers, 26 s with nice-0 ones and its local run in this process)
    env = {**os.environ, "RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S": "0", "RAY_worker_niceness": "0"}
    with log.open("w") as fh:
        head = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + 60
    while "Ray runtime started" not in log.read_text():
        assert head.poll() is None, log.read_text()[-2000:]
        assert time.monotonic() < deadline, "ray head did not start in 60 s"
        time.sleep(0.2)
    yield f"127.0.0.1:{ports['port']}"
    head.send_signal(signal.SIGTERM)
    try:
        head.wait(timeout=30)
    except subprocess.TimeoutExpired:
        head.kill()
        head.wait()
    shutil.rmtree(temp, ignore_errors=True)


def _one_run_sweep(tmp_path) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text("base: {protocol: toy-reach, evals: 100}\nruns: 1\n")
    return path


def test_ray_sweep_runs_what_the_local_sweep_runs(ray_head, tmp_path):
    """A run dispatched to the cluster writes the summary the same run writes locally (the fast
    check of the Ray path in make test; the kill-and-resume logic it shares with the local sweep is
    checked by tests/sweep/test_run.py::test_local_sweep_resumes_after_a_kill). The local sweep runs
    in this process (``run_sweep``, what ``neuroarm sweep`` without --ray calls): one interpreter
    fewer to start; the command line is the Ray sweep's."""
    from neuroarm.sweep import run_sweep

    path = _one_run_sweep(tmp_path)
    ray = subprocess.run(sweep_cmd(path, "--out", tmp_path / "ray", "--ray", ray_head), capture_output=True,
                         text=True, timeout=300)
    assert ray.returncode == 0, ray.stderr[-2000:]
    assert "1 run now" in ray.stdout and "[1/1]" in ray.stderr
    assert run_sweep(path, tmp_path / "local", progress=False)["ran"] == 1
    ours, ref = (json.loads(next((tmp_path / d / "runs").glob("*/*/summary.json")).read_text()) for d in ("ray", "local"))
    for key in ("best_train_cost", "train_mean_distance_m", "test_mean_distance_m", "evals"):
        assert ours[key] == ref[key], key


@pytest.mark.slow  # Ray starts its workers twice (25 s alone on 2 cores); see the test above for make test's check
def test_ray_sweep_resumes_after_a_kill(ray_head, tmp_path):
    rerun = kill_and_resume(tmp_path, "--ray", ray_head)
    assert "[4/4]" in rerun.stderr


def test_ray_bad_address_is_one_line_error(tmp_path):
    path = _one_run_sweep(tmp_path)
    proc = subprocess.run(sweep_cmd(path, "--out", tmp_path / "o", "--ray", f"127.0.0.1:{_free_port()}"),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: --ray 127.0.0.1:") and "nothing answers there" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_ray_without_the_heads_token_is_one_line_error(ray_head, tmp_path):
    path = _one_run_sweep(tmp_path)
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(32), "RAY_AUTH_MODE": "token"}  # not the head's
    proc = subprocess.run(sweep_cmd(path, "--out", tmp_path / "o", "--ray", ray_head),
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]  # (Ray's own C++ log line may come before it)
    assert last.startswith(f"error: --ray {ray_head}: the cluster refused") and "RAY_AUTH_TOKEN" in last, last
