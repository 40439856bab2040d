"""``neuroarm export``: the exported directory in a clean interpreter (NumPy only) and with onnxruntime,
against the simulator's rollout (final distances) and the network's actions; NEAT; ``--check``; the CLI's
figures and errors; the move into place."""

import ast
import json
import re
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import outputs_to_action, rollout
from neuroarm.experiments.config import make_config
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.runner import run_evolution
from neuroarm.export import export_run

# Runs the export with nothing but the standard library and NumPy importable.
CLEAN_SCRIPT = r"""
import importlib.abc, sys
ALLOWED = set(sys.stdlib_module_names) | {"numpy", "controller"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] not in ALLOWED and not name.startswith("_neuroarm_kit_"):
            raise ImportError(f"blocked import of {name}")
sys.meta_path.insert(0, Block())
export_dir, targets_file, out_file = sys.argv[1:]
sys.path.insert(0, export_dir)
import numpy as np
import controller
policy = controller.load(export_dir)
result = policy.episode(None, np.load(targets_file))
np.save(out_file, result["distance"])
print(policy.observation_size, policy.action_size, sorted(m for m in sys.modules if m.startswith(("jax", "neuroarm"))))
"""


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run"
    cfg = make_config({"protocol": "toy-reach", "evals": 300, "popsize": 10, "sigma0": 0.5, "seed": 0, "chunk_evals": 300})
    run_evolution(cfg, out, progress=False)
    return out


@pytest.fixture(scope="module")
def neat_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("export-neat") / "run"
    run_evolution(make_config({"protocol": "toy-reach", "algo": "neat", "evals": 300, "popsize": 30, "seed": 0}),
                  out, progress=False)
    return out


def _simulated(run, n=20):
    """The first ``n`` test targets (n, 3) and the rollout's final distances (n,)."""
    meta, task, net, params = controller_from_run(run)
    targets = np.asarray(get_protocol(meta["protocol"]).test_targets()[:n], np.float32)
    return targets, np.asarray(rollout(task, net, params, jnp.asarray(targets)).final_distance[0])


def _imports(path):
    tree = ast.parse(path.read_text())
    names = {a.name.partition(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    return names | {n.module.partition(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and not n.level}


def test_numpy_export_in_clean_python_reaches_the_rollout_distances(toy_run, tmp_path):
    result = export_run(toy_run, "numpy", tmp_path / "np")
    for source in [tmp_path / "np" / "controller.py", *(tmp_path / "np" / "neuroarm_kit").glob("*.py")]:
        assert _imports(source) - set(sys.stdlib_module_names) <= {"numpy", "onnxruntime"}, source
    assert "onnxruntime" not in _imports(tmp_path / "np" / "neuroarm_kit" / "reach_numpy.py")
    targets, final = _simulated(toy_run)
    np.save(tmp_path / "targets.npy", targets)
    proc = subprocess.run([sys.executable, "-I", "-c", CLEAN_SCRIPT, str(tmp_path / "np"), str(tmp_path / "targets.npy"),
                           str(tmp_path / "d.npy")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["5", "3", "[]"]  # sizes of the toy net, no jax/neuroarm module loaded
    np.testing.assert_allclose(np.load(tmp_path / "d.npy"), final, atol=1e-5, rtol=0)
    assert result.max_abs_error <= 1e-5 and result.n_bytes == sum(f.stat().st_size for f in result.files)
    readme = (tmp_path / "np" / "README.md").read_text()
    assert "policy.episode(q0, target)" in readme and "| joints | 2 | rad |" in readme


def test_readme_example_prints_what_it_says(toy_run, tmp_path):
    """The README's worked example, run as written, prints the distance the README states."""
    export_run(toy_run, "numpy", tmp_path / "np")
    readme = (tmp_path / "np" / "README.md").read_text()
    code = readme.split("```python\n")[1].split("```")[0]
    said = re.search(r"# prints (\S+ m after \d+ steps)", code).group(1)
    proc = subprocess.run([sys.executable, "-I", "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == said


@pytest.mark.parametrize("kind", ["mlp", "neat"])
def test_onnx_export_matches_the_network_and_the_rollout(toy_run, neat_run, tmp_path, kind):
    import onnx
    import onnxruntime as ort

    run = toy_run if kind == "mlp" else neat_run
    result = export_run(run, "onnx", tmp_path / "ox", check=True, n_check=50)
    model = onnx.load(str(tmp_path / "ox" / "controller.onnx"))
    assert json.loads({p.key: p.value for p in model.metadata_props}["neuroarm_io"])["kind"] == kind
    _, task, net, params = controller_from_run(run)
    obs = np.random.default_rng(123).uniform(-2, 2, (500, task.obs_size)).astype(np.float32)
    ours = outputs_to_action(task, net.apply(params, jnp.asarray(obs.T)[:, None, :]))[:, 0].T
    theirs = ort.InferenceSession(str(tmp_path / "ox" / "controller.onnx"),
                                  providers=["CPUExecutionProvider"]).run(None, {"observation": obs})[0]
    np.testing.assert_allclose(theirs, np.asarray(ours), atol=1e-5, rtol=0)
    assert result.replay.n == 50 and result.replay.max_distance_error <= 1e-5


def test_neat_numpy_export_replays_the_test_set(neat_run, tmp_path):
    result = export_run(neat_run, "numpy", tmp_path / "np", check=True)
    assert json.loads((tmp_path / "np" / "io.json").read_text())["kind"] == "neat"
    assert result.replay.n == 100 and result.replay.max_distance_error <= 1e-5  # toy-reach has 100 test targets


def test_cli_prints_bytes_latency_and_the_check(toy_run, tmp_path):
    res = CliRunner().invoke(app, ["export", str(toy_run), "--format", "numpy", "--out", str(tmp_path / "np"), "--check"])
    assert res.exit_code == 0, res.output
    assert int(re.search(r"(\d+) bytes", res.stdout).group(1)) > 0
    assert float(re.search(r"([\d.]+) microseconds per network call", res.stdout).group(1)) > 0
    assert re.search(r"--check: 100 test episodes replayed: final distances within \S+ m", res.stdout)
    assert float(re.search(r"(\d+) microseconds per control step", res.stdout).group(1)) > 0


def test_check_disagreement_exits_2_in_one_line_and_leaves_nothing(toy_run, tmp_path, monkeypatch):
    import neuroarm.export.replay as replay

    exported = replay.exported

    def off_by_a_millimetre(policy, episodes):  # an export that is wrong everywhere
        out = exported(policy, episodes)
        return {**out, "distance": out["distance"] + 1e-3}

    monkeypatch.setattr(replay, "exported", off_by_a_millimetre)
    res = CliRunner().invoke(app, ["export", str(toy_run), "--format", "numpy", "--out", str(tmp_path / "np"), "--check"])
    assert res.exit_code == 2 and "disagrees with the simulator on 100 of 100" in res.stderr, res.output
    assert res.stderr.strip().count("\n") == 0 and not list(tmp_path.iterdir())


@pytest.mark.parametrize("response, match", [
    (1e-5, "on 100 of the 100 test episodes the simulator reproduces"),  # reproduced, within 10x: over the 50 % cap
    (1e-3, "too chaotic"),  # the simulator reproduces none of them: the check cannot vouch
])
def test_rounding_rule_refuses_what_its_shares_do_not_allow(toy_run, tmp_path, monkeypatch, response, match):
    import neuroarm.export.replay as replay

    exported = replay.exported

    def off_by_50_microns(policy, episodes):
        out = exported(policy, episodes)
        return {**out, "distance": out["distance"] + 5e-5}

    monkeypatch.setattr(replay, "exported", off_by_50_microns)
    monkeypatch.setattr(replay, "_nudged", lambda rc, ep, d, hit: (np.full(len(d), response), np.zeros(len(d), bool)))
    res = CliRunner().invoke(app, ["export", str(toy_run), "--format", "numpy", "--out", str(tmp_path / "np"), "--check"])
    assert res.exit_code == 2 and match in res.stderr and res.stderr.strip().count("\n") == 0, res.output


@pytest.mark.parametrize("args, match", [
    (["{tmp}/missing", "--format", "numpy"], "no controller.json"),
    (["{run}", "--format", "tflite"], "unknown format 'tflite'; choose from numpy, onnx"),
])
def test_cli_user_errors_exit_2(toy_run, tmp_path, args, match):
    args = [a.format(tmp=tmp_path, run=toy_run) for a in args]
    res = CliRunner().invoke(app, ["export", *args, "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and match in res.stderr and "Traceback" not in res.output


def test_unknown_controller_kinds_are_refused(toy_run, tmp_path):
    meta = json.loads((toy_run / "controller.json").read_text())
    (tmp_path / "controller.json").write_text(json.dumps({**meta, "kind": "lstm"}))
    (tmp_path / "controller.npz").write_bytes((toy_run / "controller.npz").read_bytes())
    with pytest.raises(UserError, match="'lstm' controllers is not supported"):
        export_run(tmp_path, "numpy", tmp_path / "out")


def _listing(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


@pytest.mark.parametrize("fmt, out", [("numpy", "np"), ("onnx", "deep/er/ox")])
def test_a_failing_export_leaves_nothing_at_out(toy_run, tmp_path, monkeypatch, fmt, out):
    """The export is checked under a temporary name; a check that fails moves nothing into place."""
    import neuroarm.export.layout as layout

    monkeypatch.setattr(layout, "TOLERANCE", -1.0)  # every export now "differs" from our actions
    res = CliRunner().invoke(app, ["export", str(toy_run), "--format", fmt, "--out", str(tmp_path / out)])
    assert res.exit_code == 1 and "differs from neuroarm's actions" in res.stderr, res.output
    assert _listing(tmp_path) == []  # no export, no temporary directory, no created parents


def test_export_replaces_an_earlier_export_and_refuses_anything_else(toy_run, tmp_path):
    run = lambda fmt, out: CliRunner().invoke(app, ["export", str(toy_run), "--format", fmt, "--out", str(out)])
    assert run("numpy", tmp_path / "np").exit_code == 0
    (tmp_path / "np" / "weights.npz").write_bytes(b"stale")
    assert run("onnx", tmp_path / "np").exit_code == 0  # an earlier export: replaced whole, whatever its format
    assert sorted(p.name for p in (tmp_path / "np").iterdir()) == ["README.md", "controller.onnx", "controller.py",
                                                                   "io.json", "neuroarm_kit"]
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    (tmp_path / "file").write_text("mine")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for out, says in [(tmp_path / "mine", "not a neuroarm export"), (tmp_path / "file", "is a file"),
                      (tmp_path / "c.onnx", "an export is a directory")]:
        res = run("numpy", out)
        assert res.exit_code == 2 and says in res.stderr and res.stderr.strip().count("\n") == 0, res.output
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not [p for p in tmp_path.iterdir() if ".export-" in p.name]
