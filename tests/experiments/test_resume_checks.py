"""Resume trusts only what it recorded, and every bad --out or checkpoint is one line and exit 2
(issue 19 parts 3 and 5): input-file hashes, the seed range, corrupt checkpoints, unwritable
--out, pid reuse, pick-and-place --resume, file modes under the umask."""

import hashlib
import io
import json
import os
import shutil
import stat
import subprocess
import sys

import jax
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.claim import LOCK, claim, make_temp_dir, start_time
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.runner import run_evolution
from neuroarm.seeds import MAX_SEED

TOY = ["evolve", "--protocol", "toy-reach", "--evals", "300", "--popsize", "15", "--no-progress", "--no-report"]
TOY_CFG = dict(protocol="toy-reach", evals=300, popsize=15)  # the config TOY gives


def _invoke(*args):
    res = CliRunner().invoke(app, [str(a) for a in args])
    return res.exit_code, res.stderr.strip()


def _one_line_error(code, err, *parts):
    assert code == 2, err
    assert err.count("\n") == 0 and err.startswith("error: "), err
    for part in parts:
        assert str(part) in err, (part, err)


def _snapshot(path):
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished toy run (CMA-ES, one chunk) to copy and damage."""
    out = tmp_path_factory.mktemp("finished") / "run"
    run_evolution(EvolveConfig(**TOY_CFG), out, progress=False)
    return out


def test_resume_refuses_a_changed_or_missing_input_file(tmp_path):
    targets, config = tmp_path / "train.csv", tmp_path / "exp.yaml"
    targets.write_text("x,y,z\n0.5,0.2,0.0\n0.3,-0.4,0.0\n0.6,0.1,0.0\n")
    config.write_text("protocol: toy-reach\nevals: 300\npopsize: 15\nchunk_evals: 300\n")
    run = tmp_path / "run"
    args = ["evolve", "--config", config, "--train-targets", targets, "--out", run, "--no-progress", "--no-report"]
    code, err = _invoke(*args)
    assert code == 0, err
    files = yaml.safe_load((run / "config.yaml").read_text())["resolved"]["files"]
    assert files["train_targets"] == {"path": str(targets), "sha256": hashlib.sha256(targets.read_bytes()).hexdigest()}
    assert files["config"]["sha256"] == hashlib.sha256(config.read_bytes()).hexdigest()
    assert _invoke(*args, "--resume")[0] == 0  # nothing changed: the finished run resumes

    before = _snapshot(run)
    original = targets.read_text()
    targets.write_text(original.replace("0.6,0.1", "0.6,0.2"))  # still a valid file, other targets
    _one_line_error(*_invoke(*args, "--resume"), targets, "train_targets file changed since the run started")
    targets.write_text(original)
    config.write_text(config.read_text() + "# edited\n")  # the same fields, another file
    _one_line_error(*_invoke(*args, "--resume"), config, "config file changed")
    config.write_text(config.read_text().replace("# edited\n", ""))
    targets.unlink()
    _one_line_error(*_invoke(*args, "--resume"), targets)
    assert _snapshot(run) == before  # every refusal left the run as it was


def test_seeds_beyond_32_bits_are_refused_because_jax_would_fold_them(tmp_path):
    # what a larger seed would do: PRNGKey keeps the low 32 bits (no 64-bit mode), so 2**32 is seed 0
    key = lambda s: np.asarray(jax.random.key_data(jax.random.PRNGKey(s))).tolist()
    assert key(MAX_SEED + 1) == key(0) and len({str(key(s)) for s in (0, 1, MAX_SEED)}) == 3
    for cmd in (TOY, ["evolve", "--protocol", "thesis-pickplace", "--no-progress"],
                ["rl-baseline", "--algo", "sac", "--minutes", "1"]):
        _one_line_error(*_invoke(*cmd, "--seed", MAX_SEED + 1, "--out", tmp_path / "r"), "--seed", MAX_SEED)
    (tmp_path / "exp.yaml").write_text(f"protocol: toy-reach\nseed: {MAX_SEED + 1}\n")
    _one_line_error(*_invoke("evolve", "--config", tmp_path / "exp.yaml", "--out", tmp_path / "r"), "'seed'")
    assert not (tmp_path / "r").exists()
    assert EvolveConfig(seed=MAX_SEED).seed == MAX_SEED


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _with_meta(ckpt: bytes, **changes) -> bytes:
    with np.load(io.BytesIO(ckpt)) as z:
        arrays = {k: z[k] for k in z.files}
    meta = {**json.loads(arrays["meta"].tobytes()), **changes}
    return _npz(**{**arrays, "meta": np.frombuffer(json.dumps(meta).encode(), np.uint8)})


def _with_leaf(ckpt: bytes, leaf) -> bytes:
    with np.load(io.BytesIO(ckpt)) as z:
        arrays = {k: z[k] for k in z.files}
    return _npz(**{**arrays, "carry_0000": leaf})


DAMAGE = {  # name: (what the checkpoint becomes, part of the reason)
    "empty": (lambda b: b"", "empty"),
    "truncated": (lambda b: b[: len(b) // 2], "BadZipFile"),
    "foreign npz": (lambda b: _npz(x=np.arange(3)), "no 'meta' entry"),
    "text": (lambda b: b"not a checkpoint\n", ""),
    "npy array": (lambda b: (lambda buf: (np.save(buf, np.arange(3)), buf.getvalue())[1])(io.BytesIO()), ".npy"),
    "meta not json": (lambda b: _npz(meta=np.frombuffer(b"{oops", np.uint8)), "JSONDecodeError"),
    "leaf missing": (lambda b: _with_meta(b, n_leaves=99), "(99 carry leaves announced)"),
    "format": (lambda b: _with_meta(b, format_version=7), "format 7"),
    "generation": (lambda b: _with_meta(b, generation=-3), "'generation'"),
    "wall time": (lambda b: _with_meta(b, wall_s=float("nan")), "'wall_s'"),
    "leaf shape": (lambda b: _with_leaf(b, np.zeros((5, 5), np.float32)), "carry leaf 0"),
}


@pytest.mark.parametrize("name", list(DAMAGE))
def test_a_corrupt_checkpoint_is_refused_in_one_line(finished, tmp_path, name):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    damage, reason = DAMAGE[name]
    ckpt = run / "checkpoint.npz"
    ckpt.write_bytes(damage(ckpt.read_bytes()))
    before = _snapshot(run)
    code, err = _invoke(*TOY, "--out", run, "--resume")
    _one_line_error(code, err, f"checkpoint {ckpt} is corrupt: ", reason, "; start again with --overwrite")
    assert _snapshot(run) == before


def test_a_corrupt_checkpoint_is_replaced_by_overwrite(finished, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    (run / "checkpoint.npz").write_bytes(b"")
    code, err = _invoke(*TOY, "--out", run, "--overwrite", "--seed", "3")
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["seed"] == 3 and (run / "checkpoint.npz").stat().st_size > 0


def _unwritable(tmp_path):
    cases = {"a file": (tmp_path / "file.txt", "exists and is not a directory"),
             "under a file": (tmp_path / "file.txt" / "run", "Not a directory"),
             "name too long": (tmp_path / ("x" * 300) / "run", "File name too long")}
    if os.geteuid() != 0:  # root writes into read-only directories
        cases["read-only"] = (tmp_path / "ro" / "run", "Permission denied")
    if os.path.isdir("/sys/kernel"):
        cases["sysfs"] = (type(tmp_path)("/sys/kernel/neuroarm-test-run"), "cannot write the run directory")
    return cases


def test_an_unwritable_out_is_one_line_and_writes_nothing(tmp_path):
    (tmp_path / "file.txt").write_text("mine")
    (tmp_path / "ro").mkdir(mode=0o555)
    for name, (out, reason) in _unwritable(tmp_path).items():
        _one_line_error(*_invoke(*TOY, "--out", out), out, reason)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "ro"], name
        assert (tmp_path / "file.txt").read_text() == "mine" and not any((tmp_path / "ro").iterdir())
    assert not os.path.exists("/sys/kernel/neuroarm-test-run")


def test_a_lock_whose_pid_was_reused_is_stale(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        with claim(tmp_path / "run", "evolve", resume=False, overwrite=False):
            pass
        started = start_time(holder.pid)
        assert started is not None and started == start_time(holder.pid)
        (tmp_path / "run" / LOCK).write_text(f"{holder.pid} {started}\n")  # that very process: in use
        with pytest.raises(UserError, match=f"in use by process {holder.pid}"):
            claim(tmp_path / "run", "evolve", resume=True, overwrite=False)
        (tmp_path / "run" / LOCK).write_text(f"{holder.pid} {started - 1}\n")  # an earlier process with that pid
        with claim(tmp_path / "run", "evolve", resume=True, overwrite=False) as run:
            assert (run.path / LOCK).read_text().split() == [str(os.getpid()), str(start_time(os.getpid()))]
        assert not (tmp_path / "run" / LOCK).exists()
    finally:
        holder.kill()
        holder.wait()


def test_pick_place_needs_resume_to_continue(tmp_path):
    with claim(tmp_path / "pp", "pick-place", resume=False, overwrite=False):
        pass
    before = _snapshot(tmp_path / "pp")
    code, err = _invoke("evolve", "--protocol", "thesis-pickplace", "--out", tmp_path / "pp", "--no-progress")
    _one_line_error(code, err, tmp_path / "pp", "pass --resume to continue it")
    assert _snapshot(tmp_path / "pp") == before
    (tmp_path / "pp" / "config.json").write_text("{oops")  # a damaged stage file: refused, not a crash
    code, err = _invoke("evolve", "--protocol", "thesis-pickplace", "--out", tmp_path / "pp", "--resume", "--no-progress")
    _one_line_error(code, err, tmp_path / "pp" / "config.json", "is corrupt: JSONDecodeError", "--overwrite")


def test_written_files_and_directories_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write_bytes(tmp_path / "atomic.json", b"{}")
        (tmp_path / "plain.txt").write_text("x")
        staged = make_temp_dir(tmp_path, ".staging-")
        (tmp_path / "plain").mkdir()
    finally:
        os.umask(old)
    mode = lambda p: stat.S_IMODE(p.stat().st_mode)
    assert mode(tmp_path / "atomic.json") == mode(tmp_path / "plain.txt") == 0o640
    assert mode(staged) == mode(tmp_path / "plain") == 0o750
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".atomic")] == []  # no temporary file left
