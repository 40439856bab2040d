"""``neuroarm export``: the NumPy module in a clean interpreter and the ONNX model in onnxruntime
against our rollout's actions; the CLI's figures and errors."""

import ast
import json
import re
import subprocess
import sys

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

import neuroarm.envs  # noqa: F401 - registers the ids
from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import initial_states, outputs_to_action, rollout
from neuroarm.experiments.config import make_config
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.runner import run_evolution
from neuroarm.export import export_run
from neuroarm.tasks import distance

# Runs the export with nothing but the standard library and NumPy importable.
CLEAN_SCRIPT = r"""
import importlib.abc, sys
ALLOWED = set(sys.stdlib_module_names) | {"numpy", "controller"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] not in ALLOWED:
            raise ImportError(f"blocked import of {name}")
sys.meta_path.insert(0, Block())
export_dir, obs_file, out_file = sys.argv[1:]
sys.path.insert(0, export_dir)
import numpy as np
import controller
policy = controller.load(export_dir)
np.save(out_file, policy.act(np.load(obs_file)))
print(policy.observation_size, policy.action_size, sorted(m for m in sys.modules if m.startswith(("jax", "neuroarm"))))
"""


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "run"
    cfg = make_config({"protocol": "toy-reach", "evals": 300, "popsize": 10, "sigma0": 0.5, "seed": 0, "chunk_evals": 300})
    run_evolution(cfg, out, progress=False)
    return out


@pytest.fixture(scope="module")
def loop(toy_run):
    """Observations and actions (T*E, F) of the run's controller stepping the task on 20 test
    targets, the targets (E, 3) and the final distances (E,), checked against ``rollout``."""
    meta, task, mlp, theta = controller_from_run(toy_run)
    targets = jnp.asarray(get_protocol(meta["protocol"]).test_targets()[:20], jnp.float32)

    def body(state, _):
        obs = task.observe(state)  # (F, 1, E)
        action = outputs_to_action(task, mlp.apply(theta, obs))
        return task.step(state, action), (obs[:, 0].T, action[:, 0].T)

    state, (obs, actions) = jax.jit(lambda s: jax.lax.scan(body, s, None, length=task.n_steps))(
        initial_states(task, targets, 1))
    final = np.asarray(distance(state)[0])
    np.testing.assert_allclose(final, np.asarray(rollout(task, mlp, theta, targets).final_distance[0]), atol=1e-6)
    flat = lambda a: np.asarray(a).reshape(-1, a.shape[-1])
    return flat(obs), flat(actions), np.asarray(targets), final


def test_numpy_export_in_clean_python_matches_rollout_actions(toy_run, loop, tmp_path):
    result = export_run(toy_run, "numpy", tmp_path / "np")
    source = (tmp_path / "np" / "controller.py").read_text()
    imported = {a.name.partition(".")[0] for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.partition(".")[0] for n in ast.walk(ast.parse(source)) if isinstance(n, ast.ImportFrom)}
    assert imported - set(sys.stdlib_module_names) == {"numpy"}
    obs, actions, _, _ = loop
    np.save(tmp_path / "obs.npy", obs)
    proc = subprocess.run([sys.executable, "-I", "-c", CLEAN_SCRIPT, str(tmp_path / "np"), str(tmp_path / "obs.npy"),
                           str(tmp_path / "act.npy")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["5", "3", "[]"]  # sizes of the toy net, no jax/neuroarm module loaded
    np.testing.assert_allclose(np.load(tmp_path / "act.npy"), actions, atol=1e-5, rtol=0)
    assert result.max_abs_error <= 1e-5 and result.n_bytes == sum(f.stat().st_size for f in result.files)
    assert "policy.act(" in (tmp_path / "np" / "README.md").read_text()


def test_numpy_export_drives_the_gym_env_to_the_rollout_distances(toy_run, loop, tmp_path):
    export_run(toy_run, "numpy", tmp_path / "np")
    from neuroarm.export.numpy_export import load_exported

    policy = load_exported(tmp_path / "np")
    _, _, targets, final = loop
    env = gym.make("neuroarm/Reach-v0", protocol="toy-reach", max_episode_steps=10, terminate_on_success=False)
    for target, expected in zip(targets[:5], final[:5]):
        obs, info = env.reset(options={"target": target})
        for _ in range(10):
            action = policy.act(obs)
            if action[-1] > policy.stop_threshold:
                break
            obs, _, _, truncated, info = env.step(action[:-1] / policy.layout["max_delta_rad"])
        assert info["distance"] == pytest.approx(expected, abs=1e-5)


def test_onnx_export_matches_jax_actions_on_1000_random_observations(toy_run, tmp_path):
    import onnx
    import onnxruntime as ort

    path = tmp_path / "c.onnx"
    result = export_run(toy_run, "onnx", path)
    assert result.n_bytes == path.stat().st_size > 0
    model = onnx.load(str(path))
    assert {n.op_type for n in model.graph.node} == {"MatMul", "Add", "Relu", "Sigmoid", "Mul"}
    assert json.loads({p.key: p.value for p in model.metadata_props}["neuroarm_io"])["action_size"] == 3
    _, task, mlp, theta = controller_from_run(toy_run)
    obs = np.random.default_rng(123).uniform(-2, 2, (1000, task.obs_size)).astype(np.float32)
    ours = outputs_to_action(task, mlp.apply(theta, jnp.asarray(obs.T)[:, None, :]))[:, 0].T
    theirs = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {"observation": obs})[0]
    np.testing.assert_allclose(theirs, np.asarray(ours), atol=1e-5, rtol=0)


@pytest.mark.parametrize("fmt, out", [("numpy", "np"), ("onnx", "c.onnx")])
def test_cli_prints_bytes_and_microseconds_per_step(toy_run, tmp_path, fmt, out):
    res = CliRunner().invoke(app, ["export", str(toy_run), "--format", fmt, "--out", str(tmp_path / out)])
    assert res.exit_code == 0, res.output
    n_bytes = int(re.search(r"(\d+) bytes", res.stdout).group(1))
    us = float(re.search(r"([\d.]+) microseconds per control step", res.stdout).group(1))
    assert n_bytes > 0 and us > 0


@pytest.mark.parametrize("args, match", [
    (["{tmp}/missing", "--format", "numpy"], "no controller.json"),
    (["{run}", "--format", "tflite"], "unknown format 'tflite'; choose from numpy, onnx"),
])
def test_cli_user_errors_exit_2(toy_run, tmp_path, args, match):
    args = [a.format(tmp=tmp_path, run=toy_run) for a in args]
    res = CliRunner().invoke(app, ["export", *args, "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and match in res.stderr and "Traceback" not in res.output


def test_neat_controllers_are_not_supported_yet(toy_run, tmp_path):
    meta = json.loads((toy_run / "controller.json").read_text())
    (tmp_path / "controller.json").write_text(json.dumps({**meta, "kind": "neat"}))
    (tmp_path / "controller.npz").write_bytes((toy_run / "controller.npz").read_bytes())
    with pytest.raises(UserError, match="'neat' controllers is not supported yet"):
        export_run(tmp_path, "numpy", tmp_path / "out")


def test_standalone_observe_assembles_every_exportable_block_as_the_task_does():
    """Each input block the NumPy export can read, against ``ReachTask.observe`` on the same pose."""
    from neuroarm.arms import get_arm
    from neuroarm.export.standalone import Controller
    from neuroarm.tasks import ReachTask
    from neuroarm.tasks.inputs import BLOCKS, export_layout

    blocks = tuple(k for k, b in BLOCKS.items() if b.export is not None)
    assert len(blocks) == 10  # every block but the three obstacle ones
    q = np.radians([10.0, 25.0, 60.0, -5.0, 50.0, 15.0])
    task = ReachTask(get_arm("thesis6"), inputs=blocks, start=tuple(q))
    target = np.array([0.3, -0.12, 0.02], np.float32)
    state = task.reset(None, jnp.asarray(target))
    ours = np.asarray(task.observe(state))
    layout = {"observation_size": task.obs_size, "action_size": 1, "action_scale": [1.0], "action_offset": [0.0],
              "observation": export_layout(task)}
    policy = Controller([], layout)
    theirs = policy.observe(joints=np.asarray(q, np.float32), target=target, tool=np.asarray(state.tool))
    np.testing.assert_allclose(theirs, ours, rtol=1e-5, atol=1e-5)


def test_obstacle_input_controllers_are_refused(tmp_path):
    out = tmp_path / "obst"
    cfg = make_config({"protocol": "report-obstacles", "evals": 40, "popsize": 20, "seed": 0, "chunk_evals": 40})
    run_evolution(cfg, out, progress=False)
    with pytest.raises(UserError, match="obstacle_sensors"):
        export_run(out, "numpy", tmp_path / "x")


def _listing(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


@pytest.mark.parametrize("fmt, out", [("numpy", "np"), ("onnx", "deep/er/c.onnx"), ("onnx", "dir")])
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
    assert run("numpy", tmp_path / "np").exit_code == 0  # an earlier export: replaced whole
    assert (tmp_path / "np" / "weights.npz").read_bytes() != b"stale"
    assert sorted(p.name for p in (tmp_path / "np").iterdir()) == ["README.md", "controller.py", "io.json", "weights.npz"]
    assert run("onnx", tmp_path / "c.onnx").exit_code == 0 and run("onnx", tmp_path / "c.onnx").exit_code == 0
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    (tmp_path / "model.onnx").write_bytes(b"my own model")
    (tmp_path / "file").write_text("mine")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for fmt, out, says in [("numpy", tmp_path / "mine", "not a neuroarm export"), ("numpy", tmp_path / "file", "is a file"),
                           ("onnx", tmp_path / "model.onnx", "not a model neuroarm exported"),
                           ("onnx", tmp_path / "file", "is a file")]:
        res = run(fmt, out)
        assert res.exit_code == 2 and says in res.stderr and res.stderr.strip().count("\n") == 0, res.output
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not [p for p in tmp_path.iterdir() if ".export-" in p.name]
