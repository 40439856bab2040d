"""End to end on the toy task: threshold, files on disk, exact resume after SIGKILL."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from cli_probe import run_in_process

from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import load_checkpoint, save_checkpoint
from neuroarm.experiments.config import UNBOUNDED_EVALS, EvolveConfig
from neuroarm.experiments.runner import run_evolution

TOY = dict(protocol="toy-reach", evals=3000, seed=0, popsize=15, sigma0=0.3, chunk_evals=300)


def test_toy_run_learns_and_writes_run_directory(tmp_path):
    summary = run_evolution(EvolveConfig(**TOY), tmp_path / "run", progress=False)
    run = tmp_path / "run"
    for name in ("config.yaml", "metrics.jsonl", "checkpoint.npz", "controller.npz", "controller.json",
                 "summary.json", "evaluation.npz"):
        assert (run / name).is_file(), name
    assert summary["evals"] == 3000 and summary["generations"] == 200
    lines = [json.loads(l) for l in (run / "metrics.jsonl").read_text().splitlines()]
    # measured over seeds 0-3: first generation's mean ~0.5 m, best after 3000 evals 0.13-0.15 m
    assert summary["best_train_cost"] < 0.2
    assert summary["best_train_cost"] < 0.5 * lines[0]["mean"]
    assert summary["test_mean_distance_m"] < 0.25
    assert [l["generation"] for l in lines] == list(range(1, 201))
    assert {"generation", "evals", "best", "mean", "wall_s"} <= set(lines[0])
    assert lines[-1]["best_so_far"] == pytest.approx(summary["best_train_cost"])
    assert yaml.safe_load((run / "config.yaml").read_text())["protocol"] == "toy-reach"
    meta = json.loads((run / "controller.json").read_text())
    assert meta["network"]["sizes"] == [5, 8, 3] and meta["arm"]["name"] == "planar2"
    assert load_checkpoint(run / "checkpoint.npz")["generation"] == 200


def test_existing_directory_needs_resume_or_overwrite(tmp_path):
    run_evolution(EvolveConfig(**{**TOY, "evals": 200}), tmp_path, progress=False)
    with pytest.raises(UserError, match="--resume"):
        run_evolution(EvolveConfig(**{**TOY, "evals": 200}), tmp_path, progress=False)
    with pytest.raises(UserError, match="field 'seed'"):
        run_evolution(EvolveConfig(**{**TOY, "evals": 200, "seed": 1}), tmp_path, resume=True, progress=False)


CLI = [sys.executable, "-m", "neuroarm.cli"]


def _evolve_cmd(out: Path, evals: int) -> list[str]:
    return [*CLI, "evolve", "--protocol", "toy-reach", "--evals", str(evals),
            "--seed", "3", "--popsize", "10", "--sigma0", "0.5", "--checkpoint-every", "0", "--out", str(out),
            "--no-progress", "--no-report"]


def _evolve_here(cmd: list[str]) -> None:
    """The command of ``_evolve_cmd`` in this interpreter (tests/cli_probe.py), which runs one host
    device as the subprocesses do (tests/conftest.py): one JAX import fewer. Only the run that is
    killed needs a process of its own."""
    assert cmd[:len(CLI)] == CLI, cmd
    proc = run_in_process(*cmd[len(CLI):])
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_resume_after_sigkill_gives_identical_result(tmp_path):
    evals = 24000  # 2400 toy generations (12 chunks of 200): seconds of work, so the kill (after generation 400) lands mid-run
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=1"}
    _evolve_here(_evolve_cmd(tmp_path / "full", evals))
    proc = subprocess.Popen(_evolve_cmd(tmp_path / "killed", evals), env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ckpt = tmp_path / "killed" / "checkpoint.npz"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if ckpt.exists() and load_checkpoint(ckpt)["generation"] >= 400:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "run finished before it could be killed; raise evals"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    gen_at_kill = load_checkpoint(ckpt)["generation"]
    assert 0 < gen_at_kill < evals // 10
    assert not (tmp_path / "killed" / "summary.json").exists()
    _evolve_here(_evolve_cmd(tmp_path / "killed", evals) + ["--resume"])
    full = json.loads((tmp_path / "full" / "summary.json").read_text())
    resumed = json.loads((tmp_path / "killed" / "summary.json").read_text())
    for key in ("best_train_cost", "train_mean_distance_m", "test_mean_distance_m", "evals"):
        assert full[key] == resumed[key], key
    a, b = np.load(tmp_path / "full" / "controller.npz"), np.load(tmp_path / "killed" / "controller.npz")
    np.testing.assert_array_equal(a["theta"], b["theta"])
    m_full = [json.loads(l)["best"] for l in (tmp_path / "full" / "metrics.jsonl").read_text().splitlines()]
    m_res = [json.loads(l)["best"] for l in (tmp_path / "killed" / "metrics.jsonl").read_text().splitlines()]
    assert m_full == m_res


def test_sigterm_checkpoints_and_resume_finishes(tmp_path):
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=1"}
    cmd = _evolve_cmd(tmp_path / "run", 30000)  # 3000 generations, 15 chunks of 200: SIGTERM lands after chunk 2
    cmd[cmd.index("--checkpoint-every") + 1] = "1000"  # only the SIGTERM handler may write one
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    metrics = tmp_path / "run" / "metrics.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (metrics.exists() and len(metrics.read_text().splitlines()) > 300):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume" in err
    gen = load_checkpoint(tmp_path / "run" / "checkpoint.npz")["generation"]
    # the handler stores the last generation boundary: a signal that lands after a chunk's lines
    # are written but before the chunk is committed leaves the checkpoint one chunk behind them,
    # and the resume truncates metrics.jsonl back to it (the line count below)
    assert 0 < gen <= len(metrics.read_text().splitlines()) and gen < 3000
    _evolve_here(cmd + ["--resume"])
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["generations"] == 3000
    assert len(metrics.read_text().splitlines()) == 3000


@pytest.mark.slow  # 50 s, the longest test: make test keeps the CMA-ES SIGTERM and SIGKILL resumes and NEAT's exact dump/load
def test_neat_run_resumes_exactly_after_sigterm(tmp_path):
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=1"}

    def cmd(out):
        return [sys.executable, "-m", "neuroarm.cli", "evolve", "--protocol", "toy-reach", "--algo", "neat",
                "--evals", "15000", "--popsize", "30", "--seed", "2", "--checkpoint-every", "1000", "--out", str(out),
                "--no-progress", "--no-report"]

    subprocess.run(cmd(tmp_path / "full"), check=True, env=env, capture_output=True)
    proc = subprocess.Popen(cmd(tmp_path / "cut"), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    metrics = tmp_path / "cut" / "metrics.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline and not (metrics.exists() and len(metrics.read_text().splitlines()) >= 10):
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    # cut mid-run (500 generations: with 200 a clean-clone CI run finished before the signal came);
    # the checkpoint may trail the metrics by the generation being written when the signal came
    assert 9 <= load_checkpoint(tmp_path / "cut" / "checkpoint.npz")["generation"] < 500
    subprocess.run(cmd(tmp_path / "cut") + ["--resume"], check=True, env=env, capture_output=True)
    full = json.loads((tmp_path / "full" / "summary.json").read_text())
    cut = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert full["best_train_cost"] == cut["best_train_cost"] and full["generations"] == cut["generations"] == 500
    best = [[json.loads(l)["best"] for l in (tmp_path / d / "metrics.jsonl").read_text().splitlines()] for d in ("full", "cut")]
    assert best[0] == best[1]
    meta = json.loads((tmp_path / "full" / "controller.json").read_text())
    assert meta["kind"] == "neat" and meta["genome"]["connections"]


@pytest.mark.parametrize("algo, popsize", [("cmaes", 15), ("neat", 30)])
def test_minutes_budget_stops_the_run_by_wall_clock(tmp_path, algo, popsize):
    # no evals given: time alone limits the run (toy generations take about a millisecond)
    cfg = EvolveConfig(protocol="toy-reach", algo=algo, minutes=0.05, popsize=popsize, sigma0=0.3, chunk_evals=300)
    assert cfg.evals == UNBOUNDED_EVALS
    summary = run_evolution(cfg, tmp_path / "run", progress=False)
    assert summary["stopped_by"] == "minutes" and summary["minutes"] == 0.05
    lines = [json.loads(l) for l in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert summary["generations"] == len(lines) > 0
    assert abs(summary["wall_s"] - 3.0) <= 10.0  # the final evaluation included: within max(5 %, 10 s) of the budget
    assert load_checkpoint(tmp_path / "run" / "checkpoint.npz")["generation"] == summary["generations"]
    assert np.isfinite(summary["test_mean_distance_m"])
    # resuming a run whose time is spent runs no further generation
    again = run_evolution(cfg, tmp_path / "run", resume=True, progress=False)
    assert again["generations"] == summary["generations"]


def test_evals_budget_ends_a_run_before_its_minutes(tmp_path):
    summary = run_evolution(EvolveConfig(**{**TOY, "evals": 300, "minutes": 10}), tmp_path / "run", progress=False)
    assert summary["evals"] == 300 and summary["stopped_by"] == "evals"


def test_checkpoints_from_before_the_minutes_field_resume(tmp_path):
    run = tmp_path / "run"
    run_evolution(EvolveConfig(**{**TOY, "evals": 300}), run, progress=False)
    ckpt = load_checkpoint(run / "checkpoint.npz")
    del ckpt["config"]["minutes"]  # as written before --minutes existed
    save_checkpoint(run / "checkpoint.npz", **{k: ckpt[k] for k in ("generation", "carry", "wall_s", "config")})
    assert run_evolution(EvolveConfig(**{**TOY, "evals": 300}), run, resume=True, progress=False)["evals"] == 300


def test_resume_refuses_a_run_whose_protocol_now_resolves_to_other_inputs(tmp_path):
    """A run checkpointed when its protocol read other inputs (the report protocols' relative target
    went from metres to 10 cm units) must not continue on the new observations."""
    run = tmp_path / "run"
    run_evolution(EvolveConfig(**{**TOY, "evals": 300}), run, progress=False)
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg["resolved"]["inputs"] = ["joints", "relative_scaled"]
    (run / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    with pytest.raises(UserError, match="resolves differently \\('inputs'"):
        run_evolution(EvolveConfig(**{**TOY, "evals": 300}), run, resume=True, progress=False)


def test_seed_from_a_network_reading_other_inputs_of_the_same_size_is_refused(tmp_path):
    seed = tmp_path / "seed"
    run_evolution(EvolveConfig(**{**TOY, "evals": 300}), seed, progress=False)
    meta = json.loads((seed / "controller.json").read_text())
    meta["inputs"] = [{"block": "joints", "units": "rad"}, {"block": "relative_cm", "units": "0.01 m"}]
    meta["task"]["inputs"] = ["joints", "relative_cm"]  # the task it trained, as such a run records it
    (seed / "controller.json").write_text(json.dumps(meta))
    with pytest.raises(UserError, match="reads joints, relative_cm"):
        run_evolution(EvolveConfig(**{**TOY, "evals": 300, "seed_from": str(seed)}), tmp_path / "r", progress=False)
