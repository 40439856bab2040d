"""Checkpoints hold data, not code: no pickle is read anywhere, and one planted in a run directory
is never executed by any command."""

import io
import json
import pickle
import re
from pathlib import Path

import numpy as np
import pytest
from cli_probe import run_in_process

from neuroarm.experiments.checkpoint import FORMAT_VERSION, load_checkpoint, save_checkpoint

SRC = Path(__file__).resolve().parents[2] / "src"
FORBIDDEN = re.compile(r"pickle\.loads?\(|allow_pickle\s*=\s*True|cloudpickle\.loads?\(|import dill")


def test_no_source_file_loads_a_pickle():
    hits = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py")
            for i, line in enumerate(p.read_text().splitlines(), 1) if FORBIDDEN.search(line)]
    assert hits == []


def test_checkpoint_is_an_npz_of_arrays_and_json_meta(tmp_path):
    path = tmp_path / "checkpoint.npz"
    carry = (np.arange(2, dtype=np.uint32), {"m": np.ones((3, 2), np.float32)}, np.float32(0.5))
    save_checkpoint(path, generation=7, carry=carry, wall_s=1.5, config={"seed": 3})
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(z["meta"].tobytes())
        assert meta["format_version"] == FORMAT_VERSION == 2 and meta["n_leaves"] == 3
        assert all(z[k].dtype != object for k in z.files)
    ck = load_checkpoint(path)
    assert ck["generation"] == 7 and ck["wall_s"] == 1.5 and ck["config"] == {"seed": 3}
    np.testing.assert_array_equal(ck["carry"][1], np.ones((3, 2), np.float32))
    with pytest.raises(TypeError):
        save_checkpoint(path, generation=1, carry=[np.array([object()])], wall_s=0.0, config={})


class _Payload:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):  # unpickling calls open(marker, "w"), creating the file
        return (open, (self.marker, "w"))


def _cli(*args):
    return run_in_process(*args)  # a planted pickle run in this process would leave its marker all the same


@pytest.mark.parametrize("algo", ["cmaes", "neat"])
def test_planted_pickles_are_never_executed(tmp_path, algo):
    run, marker = tmp_path / "run", tmp_path / "EXECUTED"
    evolve = ["evolve", "--protocol", "toy-reach", "--algo", algo, "--evals", "300", "--popsize", "15" if algo == "cmaes"
              else "30", "--out", run, "--no-progress", "--no-report"]
    assert _cli(*evolve).returncode == 0
    payload = pickle.dumps(_Payload(marker))
    (run / "checkpoint.pkl").write_bytes(payload)
    for name in ("vecnormalize.pkl", "model.pkl", "population.pkl"):
        (run / name).write_bytes(payload)
    for args in (evolve + ["--resume"], ["evaluate", run], ["report", run]):
        proc = _cli(*args)
        assert proc.returncode == 0, (args, proc.stderr)
        assert not marker.exists(), args


def test_a_checkpoint_holding_a_pickled_object_array_is_refused_not_run(tmp_path):
    marker = tmp_path / "EXECUTED"
    bad = tmp_path / "bad"
    evolve_bad = ["evolve", "--protocol", "toy-reach", "--evals", "300", "--popsize", "15", "--out", bad,
                  "--no-progress", "--no-report"]
    assert _cli(*evolve_bad).returncode == 0
    with np.load(bad / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["carry_0000"] = np.array([_Payload(marker)], dtype=object)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    (bad / "checkpoint.npz").write_bytes(buf.getvalue())
    proc = _cli(*evolve_bad, "--resume")
    assert proc.returncode == 2 and "checkpoint.npz" in proc.stderr and proc.stderr.strip().count("\n") == 0, proc.stderr
    assert not marker.exists()
