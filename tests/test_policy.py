"""neuroarm.load_policy (issue 18 part 3): episodes equal `neuroarm evaluate`'s, act equals the
network's forward pass computed from the run's files, the observation from an independent DH product."""

import csv
import json
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from dh_reference import dh_tool_point
from typer.testing import CliRunner

import neuroarm
import neuroarm.envs  # noqa: F401  (registers the ids)
from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.experiments.protocols import get_protocol
from neuroarm.tasks.inputs import random_observations

TARGETS = get_protocol("toy-reach").test_targets()[:12]


@pytest.fixture(scope="module")
def neat_run(tmp_path_factory):
    """A finished tiny NEAT toy-reach run (10 generations of 30 genomes, a few seconds)."""
    from neuroarm.experiments.config import make_config
    from neuroarm.experiments.runner import run_evolution

    out = tmp_path_factory.mktemp("neat") / "run"
    run_evolution(make_config({"protocol": "toy-reach", "algo": "neat", "evals": 300, "popsize": 30, "seed": 0}),
                  out, progress=False)
    return out


def _evaluate_rows(run, tmp_path) -> list[dict]:
    f = tmp_path / "targets.csv"
    np.savetxt(f, TARGETS, delimiter=",", header="x,y,z", comments="", fmt="%.9f")
    out = tmp_path / "results.csv"
    result = CliRunner().invoke(app, ["evaluate", str(run), "--targets", str(f), "--out", str(out)])
    assert result.exit_code == 0, result.output
    with out.open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("kind", ["mlp", "neat"])
def test_episodes_equal_neuroarm_evaluate(kind, toy_run, neat_run, tmp_path):
    run = toy_run if kind == "mlp" else neat_run
    rows = _evaluate_rows(run, tmp_path)
    policy = neuroarm.load_policy(run)
    assert policy.kind == kind
    for row, target in zip(rows, TARGETS):
        ep = policy.episode(None, target)
        assert ep.final_distance == pytest.approx(float(row["final_distance_m"]), abs=1e-6)
        assert ep.steps == int(row["steps"]) and ep.collided == (row["collided"] in ("1", "True"))
        assert ep.joints.shape == (ep.steps + 1, 2) and ep.tools.shape == (ep.steps + 1, 3)


def test_episode_paths_follow_act_and_an_independent_dh_product(toy_run):
    policy = neuroarm.load_policy(toy_run)
    arm, max_delta = policy.task.arm, policy.task.max_delta
    rng = np.random.default_rng(3)
    q0 = np.array([0.3, 1.2])
    ep = policy.episode(q0, TARGETS[0])
    np.testing.assert_allclose(ep.joints[0], q0, atol=1e-6)
    for t in range(ep.steps):
        np.testing.assert_allclose(ep.tools[t], dh_tool_point(arm, ep.joints[t]), atol=2e-6)
        action = policy.act(policy.observation(ep.joints[t], TARGETS[0]))
        stop = action[-1] > policy.task.stop_threshold  # a stop ends the episode without moving
        assert not stop or (t == ep.steps - 1 and ep.stopped)
        q_next = ep.joints[t] if stop else np.clip(ep.joints[t] + np.clip(action[:-1], -max_delta, max_delta),
                                                   arm.lower, arm.upper)
        np.testing.assert_allclose(ep.joints[t + 1], q_next, atol=2e-6)
    assert ep.final_distance == pytest.approx(np.linalg.norm(dh_tool_point(arm, ep.joints[-1]) - TARGETS[0]), abs=2e-6)
    q = rng.uniform(arm.lower, arm.upper)
    obs = policy.observation(q, TARGETS[1])  # toy-reach reads joints, then target - tool
    np.testing.assert_allclose(obs, np.concatenate([q, TARGETS[1] - dh_tool_point(arm, q)]), atol=2e-6)


def test_observation_is_the_gymnasium_envs(toy_run):
    policy = neuroarm.load_policy(toy_run)
    env = gym.make("neuroarm/Reach-v0", protocol="toy-reach")
    obs, _ = env.reset(options={"target": TARGETS[2]})
    np.testing.assert_allclose(policy.observation(policy.task.start_pose, TARGETS[2]), obs, atol=1e-7)
    action = policy.act(obs)  # radians; the env takes joint changes in units of max_delta
    obs, *_ = env.step(action[:-1] / policy.task.max_delta)
    q = np.asarray(env.unwrapped._state.q, np.float64)
    np.testing.assert_allclose(policy.observation(q, TARGETS[2]), obs, atol=1e-7)


def _mlp_forward(run, x: np.ndarray) -> np.ndarray:
    """controller.json's documented layout: W (n_in x n_out) per layer, ReLU hidden, sigmoid out."""
    npz = np.load(run / "controller.npz")
    n_layers = len(json.loads((run / "controller.json").read_text())["network"]["sizes"]) - 1
    h = x.astype(np.float64)
    for k in range(n_layers):
        h = h @ npz[f"W{k}"] + npz[f"b{k}"]
        h = np.maximum(h, 0) if k < n_layers - 1 else 1 / (1 + np.exp(-h))
    return h


def _neat_forward(run, x: np.ndarray) -> np.ndarray:
    """The genome of controller.json evaluated as neat-python does (sum, bias + response * s,
    sigmoid(5 z)), one node at a time in an order where every input is ready."""
    g = json.loads((run / "controller.json").read_text())["genome"]
    nodes = {n["key"]: n for n in g["nodes"]}
    links = [c for c in g["connections"] if c["enabled"]]
    acts = {"sigmoid": lambda z: 1 / (1 + np.exp(-np.clip(5 * z, -60, 60))), "identity": lambda z: z,
            "tanh": lambda z: np.tanh(np.clip(2.5 * z, -60, 60)), "relu": lambda z: np.maximum(z, 0)}
    values = {k: x[:, i].astype(np.float64) for i, k in enumerate(g["input_keys"])}
    pending = set(nodes)
    while pending:
        ready = [k for k in sorted(pending) if all(c["in"] in values for c in links if c["out"] == k)]
        if not ready:  # unreachable nodes (no path from the inputs) stay out, as in neat-python
            break
        for k in ready:
            n = nodes[k]
            s = sum((c["weight"] * values[c["in"]] for c in links if c["out"] == k), np.zeros(len(x)))
            values[k] = acts[n["activation"]](n["bias"] + n["response"] * s)
            pending.discard(k)
    return np.stack([values.get(k, np.zeros(len(x))) for k in g["output_keys"]], axis=1)


@pytest.mark.parametrize("kind", ["mlp", "neat"])
def test_act_is_the_networks_forward_pass_mapped_to_the_action(kind, toy_run, neat_run):
    run = toy_run if kind == "mlp" else neat_run
    policy = neuroarm.load_policy(run)
    obs = random_observations(policy.task, np.random.default_rng(0), 64)
    y = (_mlp_forward if kind == "mlp" else _neat_forward)(run, obs)
    max_delta = json.loads((run / "controller.json").read_text())["max_delta_rad"]
    expected = np.concatenate([(2 * y[:, :-1] - 1) * max_delta, y[:, -1:]], axis=1)
    np.testing.assert_allclose(policy.act(obs), expected, atol=2e-6)
    np.testing.assert_allclose(policy.act(obs[5]), expected[5], atol=2e-6)
    assert policy.act(obs).shape == (64, 3) and policy.act(obs).dtype == np.float32


def test_scene_spheres_and_bad_arguments(toy_run):
    policy = neuroarm.load_policy(toy_run)
    # planar2 starts at (0, 90 deg): its forearm runs from (0.5, 0, 0) to (0.5, 0.4, 0)
    hit = policy.episode(None, [0.6, 0.3, 0.0], scene=[[0.5, 0.2, 0.0, 0.05]])
    assert hit.collided and hit.steps == 0 and hit.joints.shape == (1, 2)
    clear = policy.episode(None, [0.6, 0.3, 0.0], scene=[[-0.8, -0.8, 0.0, 0.05]])
    free = policy.episode(None, [0.6, 0.3, 0.0])
    assert not clear.collided and clear.final_distance == pytest.approx(free.final_distance, abs=1e-7)
    for call, match in [(lambda: policy.act(np.zeros(4)), r"obs must be \(5,\)"),
                        (lambda: policy.episode(None, [0.5, 0.3]), "target must be 3"),
                        (lambda: policy.episode([0.0, math.nan], [0.5, 0.3, 0.0]), "q0 must be 2 finite"),
                        (lambda: policy.episode(None, [0.5, 0.3, 0.0], scene="room.yaml"), "scene files"),
                        (lambda: policy.observation([0, 0], [0.5, 0.3, 0.0], scene=[[0, 0, 0, -1]]), "radius > 0")]:
        with pytest.raises(ValueError, match=match):
            call()
    with pytest.raises(UserError, match="no controller.json"):
        neuroarm.load_policy(toy_run.parent)


def test_import_neuroarm_stays_free_of_jax():
    code = "import sys, neuroarm; assert 'jax' not in sys.modules; print(callable(neuroarm.load_policy))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
