"""Run directories are safe to point at: only marked runs are resumed or replaced, a replaced run
survives a failing new one, one writer at a time, older pickled checkpoints are refused."""

import os
import subprocess
import sys

import pytest
from cli_probe import run_in_process

from neuroarm.errors import UserError
from neuroarm.experiments.claim import LOCK, MARKER, claim, start_time
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.runner import run_evolution
from neuroarm.experiments.search import Search

TOY = dict(protocol="toy-reach", evals=300, seed=0, popsize=15, sigma0=0.3, chunk_evals=300)


def _cli(*args):
    return run_in_process(*args)  # the CLI's own exit codes and messages, without a fresh interpreter's JAX import


def _files(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def test_overwrite_of_a_directory_that_is_not_a_run_changes_nothing(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    for flag in ("--overwrite", "--resume"):
        proc = _cli("evolve", "--protocol", "toy-reach", "--evals", "300", "--out", tmp_path, flag, "--no-progress")
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().count("\n") == 0 and str(tmp_path) in proc.stderr and "not a neuroarm run" in proc.stderr
        assert _files(tmp_path) == ["notes.txt"] and (tmp_path / "notes.txt").read_text() == "mine"


def test_overwrite_replaces_a_run_and_leaves_no_sibling(tmp_path):
    run = tmp_path / "run"
    run_evolution(EvolveConfig(**TOY), run, progress=False)
    (run / "extra.txt").write_text("old run's file")
    summary = run_evolution(EvolveConfig(**{**TOY, "seed": 1}), run, overwrite=True, progress=False)
    assert summary["seed"] == 1 and not (run / "extra.txt").exists() and (run / MARKER).is_file()
    assert not (run / LOCK).exists() and _files(tmp_path) == [p for p in _files(tmp_path) if p.startswith("run")]


def test_overwrite_whose_new_run_fails_leaves_the_old_run_intact(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run_evolution(EvolveConfig(**TOY), run, progress=False)
    before = {p: (run / p).read_bytes() for p in _files(run) if (run / p).is_file()}

    def fail(self, *args):  # advance(generation, n): fails wherever the new run first steps
        raise UserError("--set: a bad option found after setup")

    for family in Search.__subclasses__():
        monkeypatch.setattr(family, "advance", fail)
    with pytest.raises(UserError, match="bad option"):
        run_evolution(EvolveConfig(**{**TOY, "seed": 1}), run, overwrite=True, progress=False)
    assert {p: (run / p).read_bytes() for p in _files(run) if (run / p).is_file()} == before
    assert _files(tmp_path) == [p for p in _files(tmp_path) if p.startswith("run")]  # no staging left


def test_resume_of_a_non_run_directory_writes_nothing(tmp_path):
    (tmp_path / "config.yaml").write_text("mine: 1\n")
    (tmp_path / "metrics.jsonl").write_text("mine\n")
    with pytest.raises(UserError, match="not a neuroarm run"):
        run_evolution(EvolveConfig(**TOY), tmp_path, resume=True, progress=False)
    assert _files(tmp_path) == ["config.yaml", "metrics.jsonl"]
    assert (tmp_path / "config.yaml").read_text() == "mine: 1\n" and (tmp_path / "metrics.jsonl").read_text() == "mine\n"


def test_second_writer_is_refused_naming_the_holder(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        run = tmp_path / "run"
        run_evolution(EvolveConfig(**TOY), run, progress=False)
        (run / LOCK).write_text(f"{holder.pid}\n")
        proc = _cli("evolve", "--protocol", "toy-reach", "--evals", "300", "--popsize", "15", "--sigma0", "0.3",
                    "--out", run, "--resume", "--no-progress")
        assert proc.returncode == 2 and f"in use by process {holder.pid}" in proc.stderr and str(run) in proc.stderr
        assert proc.stderr.strip().count("\n") == 0
        assert (run / LOCK).read_text() == f"{holder.pid}\n"
    finally:
        holder.kill()
        holder.wait()


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    run = tmp_path / "run"
    run_evolution(EvolveConfig(**TOY), run, progress=False)
    (run / LOCK).write_text(f"{dead.pid}\n")
    assert run_evolution(EvolveConfig(**TOY), run, resume=True, progress=False)["evals"] == 300
    assert not (run / LOCK).exists()


def test_lock_is_held_while_claimed(tmp_path):
    with claim(tmp_path / "d", "evolve", resume=False, overwrite=False) as run:
        assert (run.path / LOCK).read_text().split() == [str(os.getpid()), str(start_time(os.getpid()))]
        with pytest.raises(UserError, match=f"in use by process {os.getpid()}"):
            claim(tmp_path / "d", "evolve", resume=True, overwrite=False)
    assert not (tmp_path / "d" / LOCK).exists()


def test_old_pickled_checkpoint_is_refused_on_resume_and_replaced_by_overwrite(tmp_path):
    marker = tmp_path / "executed"
    run = tmp_path / "old"
    run.mkdir()
    (run / "checkpoint.pkl").write_bytes(_payload(marker))
    proc = _cli("evolve", "--protocol", "toy-reach", "--evals", "300", "--out", run, "--resume", "--no-progress")
    assert proc.returncode == 2 and "checkpoint.pkl" in proc.stderr and "--overwrite" in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and str(run) in proc.stderr
    assert not marker.exists() and _files(run) == ["checkpoint.pkl"]
    proc = _cli("evolve", "--protocol", "toy-reach", "--evals", "300", "--popsize", "15", "--out", run, "--overwrite",
                "--no-progress", "--no-report")
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists() and not (run / "checkpoint.pkl").exists() and (run / "checkpoint.npz").is_file()


def _payload(marker) -> bytes:
    """A pickle whose loading creates ``marker`` (what a planted checkpoint could do)."""
    import pickle

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    return pickle.dumps(Payload())


def test_pick_place_and_rl_refuse_a_non_run_directory(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    proc = _cli("evolve", "--protocol", "thesis-pickplace", "--out", tmp_path, "--overwrite", "--no-progress")
    assert proc.returncode == 2 and "not a neuroarm run" in proc.stderr, proc.stderr
    assert _files(tmp_path) == ["notes.txt"]


def test_out_dot_overwrite_in_a_working_directory(tmp_path, monkeypatch):
    args = ["evolve", "--protocol", "toy-reach", "--evals", "300", "--out", ".", "--overwrite", "--no-progress"]
    (tmp_path / "work.py").write_text("print('mine')\n")
    monkeypatch.chdir(tmp_path)
    proc = _cli(*args)
    assert proc.returncode == 2 and "not a neuroarm run" in proc.stderr and _files(tmp_path) == ["work.py"]
    run = tmp_path / "run"
    run.mkdir()
    monkeypatch.chdir(run)
    assert _cli(*args[:-2], "--no-progress", "--no-report").returncode == 0
    proc = _cli(*args, "--seed", "4")
    assert proc.returncode == 0, proc.stderr
    assert (run / "report.html").is_file() and '"seed": 4' in (run / "summary.json").read_text()


def test_overwrite_killed_before_its_first_checkpoint_keeps_the_old_run(tmp_path):
    import signal
    import time

    run = tmp_path / "run"
    run_evolution(EvolveConfig(**TOY), run, progress=False)
    before = (run / "summary.json").read_bytes()
    proc = subprocess.Popen([sys.executable, "-m", "neuroarm.cli", "evolve", "--protocol", "toy-reach", "--evals",
                             "100000", "--popsize", "10", "--checkpoint-every", "1000", "--out", str(run), "--overwrite",
                             "--no-progress", "--no-report"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not any(len(m.read_text().splitlines()) > 50
                                             for m in tmp_path.glob(".run.new-*/metrics.jsonl")):
        time.sleep(0.05)
    assert proc.poll() is None, "finished before the kill"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (run / "summary.json").read_bytes() == before and list(tmp_path.glob(".run.new-*"))
    run_evolution(EvolveConfig(**{**TOY, "seed": 5}), run, overwrite=True, progress=False)  # takes the stale lock over
    assert '"seed": 5' in (run / "summary.json").read_text() and not list(tmp_path.glob(".run.*"))
