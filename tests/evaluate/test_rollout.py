import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.bench import numpy_rollout
from neuroarm.evaluate import distance_metrics, rollout, rollout_paths
from neuroarm.experiments.protocols import get_protocol


@pytest.mark.parametrize("name", ["thesis-multistep", "report-reach", "toy-reach"])
def test_rollout_matches_independent_numpy_simulation(name):
    proto = get_protocol(name)
    task = proto.make_task()
    mlp = proto.make_mlp(task)
    targets = proto.train_targets()[:12]
    theta = np.asarray(jax.random.normal(jax.random.PRNGKey(1), (4, mlp.n_params)) * 0.5, np.float32)
    ep = rollout(task, mlp, jnp.asarray(theta), jnp.asarray(targets, jnp.float32))
    assert ep.final_distance.shape == (4, len(targets))
    np.testing.assert_allclose(np.asarray(ep.final_distance), numpy_rollout(task, mlp, theta, targets), atol=2e-5)
    assert np.all(np.asarray(ep.steps) <= task.n_steps)


def test_paths_start_at_start_pose_and_end_at_final_state():
    proto = get_protocol("toy-reach")
    task, targets = proto.make_task(), jnp.asarray(proto.train_targets(), jnp.float32)
    mlp = proto.make_mlp(task)
    theta = jnp.ones((2, mlp.n_params)) * 0.1
    ep, tools, qs = rollout_paths(task, mlp, theta, targets)
    assert tools.shape == (task.n_steps + 1, 2, 10, 3) and qs.shape == (task.n_steps + 1, 2, 10, 2)
    np.testing.assert_allclose(np.asarray(qs[0, 0, 0]), task.start_pose, atol=1e-6)
    final = np.linalg.norm(np.asarray(tools[-1]) - np.asarray(targets)[None], axis=-1)
    np.testing.assert_allclose(final, np.asarray(ep.final_distance), atol=1e-6)
    seg = np.linalg.norm(np.diff(np.asarray(tools), axis=0), axis=-1).sum(0)
    np.testing.assert_allclose(seg, np.asarray(ep.path_length), rtol=1e-4, atol=1e-6)


def test_metrics():
    m = distance_metrics(np.array([0.004, 0.012, 0.03, 0.3]), np.array([0.1, 0.2, 0.3, 0.4]))
    assert m["n_targets"] == 4 and m["success_1cm"] == 0.25 and m["success_2cm"] == 0.5 and m["success_5cm"] == 0.75
    assert abs(m["mean_path_length_m"] - 0.25) < 1e-12 and abs(m["median_distance_m"] - 0.021) < 1e-12


SHARDED_CHECK = """
import jax, jax.numpy as jnp, numpy as np
from neuroarm.evaluate.rollout import population_evaluator, rollout
from neuroarm.experiments.protocols import get_protocol
assert jax.device_count() == 2
p = get_protocol("toy-reach"); task = p.make_task(); mlp = p.make_mlp(task)
t = jnp.asarray(p.train_targets(), jnp.float32)
theta = jax.random.normal(jax.random.PRNGKey(0), (7, mlp.n_params)) * 0.5  # odd: exercises the padding
ev = population_evaluator(task, mlp, t, 7, min_episodes_per_device=1)
sharded = np.asarray(jax.jit(lambda th: ev(th).final_distance)(theta))
single = np.asarray(rollout(task, mlp, theta, t).final_distance)
np.testing.assert_allclose(sharded, single, atol=1e-6)
print("ok", sharded.shape)
"""


def test_population_sharded_over_two_host_devices_matches_one_device():
    import os
    import subprocess
    import sys

    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    proc = subprocess.run([sys.executable, "-c", SHARDED_CHECK], env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ok (7, 10)" in proc.stdout


def test_report_fitness_by_hand():
    from neuroarm.evaluate.metrics import report_fitness

    d0, d1, path = np.array([0.5, 0.5, 0.4, 0.4]), np.array([0.25, 0.1, 0.2, 0.1]), np.array([0.5, 0.8, 0.0, 0.3])
    hit = np.array([False, False, False, True])
    f = report_fitness(d0, d1, path, hit)
    np.testing.assert_allclose(f, [0.6 * 0.5 + 0.4 * 1.0, 0.6 * 0.8 + 0.4 * 0.5 / 0.8, 0.6 * 0.5 + 0.0, 0.0])
