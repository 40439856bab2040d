"""``neuroarm sweep`` here (no Ray): the table, resuming, refusing a changed sweep, the CLI."""

import json
import subprocess

import pytest

from neuroarm.errors import UserError
from neuroarm.sweep import run_sweep
from sweep_checks import kill_and_resume, sweep_cmd

TINY = "base: {protocol: toy-reach, evals: 100, popsize: 10}\nruns: 2\n"


def test_local_sweep_resumes_after_a_kill(tmp_path):
    kill_and_resume(tmp_path)


def test_partial_run_resumes_from_its_checkpoint_and_changed_sweep_is_refused(tmp_path):
    path, out = tmp_path / "s.yaml", tmp_path / "out"
    path.write_text(TINY)
    first = run_sweep(path, out, progress=False)
    assert first["ran"] == 2 and [c["n"] for c in first["cells"]] == [2]
    summary = out / "runs" / "base" / "1" / "summary.json"
    kept = json.loads(summary.read_text())
    summary.unlink()  # as if killed after its last checkpoint
    again = run_sweep(path, out, progress=False)
    assert again["ran"] == 1 and json.loads(summary.read_text())["test_mean_distance_m"] == kept["test_mean_distance_m"]
    assert "| `base` | 2 |" in (out / "results.md").read_text()

    path.write_text(TINY.replace("evals: 100", "evals: 200"))
    with pytest.raises(UserError, match="runs/base/0: finished with evals=100, the sweep now has 200; use another --out"):
        run_sweep(path, out, progress=False)


def test_cli_errors_are_one_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("grid: {sigma0: [0.1, -1]}\nruns: 1\n")
    proc = subprocess.run(sweep_cmd(path, "--out", tmp_path / "o"), capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr == f"error: {path}: field 'grid.sigma0[1]': Input should be greater than 0\n"
    assert not (tmp_path / "o").exists()


def test_sweep_and_reproduce_refuse_a_directory_that_is_not_theirs(tmp_path):
    from neuroarm.reproduce.runs import reproduce_study

    path, out = tmp_path / "s.yaml", tmp_path / "mine"
    path.write_text(TINY)
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(UserError, match="not a neuroarm run directory"):
        run_sweep(path, out, progress=False)
    with pytest.raises(UserError, match="not a neuroarm run directory"):
        reproduce_study("thesis", [], out, "quick", 2, 1.0, False, None)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_a_planted_pickle_in_a_sweep_run_is_refused_not_loaded(tmp_path):
    import pickle

    path, out, marker = tmp_path / "s.yaml", tmp_path / "out", tmp_path / "EXECUTED"
    path.write_text(TINY)
    run_sweep(path, out, progress=False)
    run = out / "runs" / "base" / "1"
    (run / "summary.json").unlink()
    (run / "checkpoint.npz").unlink()

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    (run / "checkpoint.pkl").write_bytes(pickle.dumps(Payload()))
    with pytest.raises(UserError, match="checkpoint.pkl is a checkpoint of an older neuroarm"):
        run_sweep(path, out, progress=False)
    assert not marker.exists()
