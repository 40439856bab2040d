"""``neuroarm report`` draws the test episodes the run recorded (evaluation.npz's paths and arm
polylines) instead of simulating them again, without importing JAX; those recordings are the
run's own test episodes; a run without them (an older neuroarm's) is rolled out again."""

import shutil

import numpy as np
import pytest

from cli_probe import probe
from neuroarm.errors import UserError
from neuroarm.experiments.evaluation import controller_from_run, paths_for
from neuroarm.viz.animate import chains, simulated_paths
from neuroarm.viz.report import recorded_episodes, write_report


@pytest.fixture
def run(toy_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(toy_run, out)
    return out


def _strip_paths(run):
    with np.load(run / "evaluation.npz") as ev:
        kept = {k: ev[k] for k in ev.files if not k.startswith(("test_tools", "test_qs", "test_chain"))}
    np.savez(run / "evaluation.npz", **kept)


def _refuse(*args, **kwargs):
    raise AssertionError("the report simulated episodes the run had recorded")


def test_report_reuses_the_recorded_test_episodes(run):
    md = write_report(run, simulate=_refuse)
    assert md.is_file() and (run / "report.html").is_file() and (run / "figures" / "episodes.gif").is_file()


def test_recorded_paths_are_the_runs_test_episodes(run):
    """The tool paths end at the recorded final distances, the polylines are the arm's FK of the
    joint paths and end at the tool, and all equal a fresh rollout of the same targets (toy-reach:
    no noise, no start family)."""
    _, task, _, _ = controller_from_run(run)
    with np.load(run / "evaluation.npz") as ev:
        tools, qs, targets = ev["test_tools"], ev["test_qs"], ev["test_targets"]
        d, steps, pick = ev["test_final_distance"], ev["test_steps"], ev["test_chain_index"]
        p_tools, p_arms, p_steps = recorded_episodes(ev, pick)
        assert recorded_episodes(ev, pick[:-1]) is None  # other episodes than those recorded: not these
    n_steps = qs.shape[0] - 1
    assert pick.tolist() == np.linspace(0, len(targets) - 1, 6).astype(int).tolist()
    assert tools.shape == (n_steps + 1, len(targets), 3) and qs.shape == (n_steps + 1, len(targets), task.arm.n_joints)
    np.testing.assert_allclose(np.linalg.norm(tools[-1] - targets, axis=-1), d, atol=1e-5)
    np.testing.assert_allclose(p_arms, chains(task.arm, qs[:, pick]), atol=1e-6)
    np.testing.assert_allclose(p_arms[..., -1, :], p_tools, atol=1e-5)
    _, ep, fresh_tools, fresh_qs = paths_for(run, targets[pick])
    np.testing.assert_allclose(p_tools, fresh_tools, atol=1e-6)
    np.testing.assert_allclose(qs[:, pick], fresh_qs, atol=1e-6)
    assert p_steps.tolist() == np.asarray(ep.steps)[0].tolist() == steps[pick].tolist()


def test_a_run_without_recorded_paths_is_simulated_again(run):
    _strip_paths(run)
    with pytest.raises(UserError, match="no recorded test paths"):
        write_report(run)
    calls = []

    def spy(*args):
        calls.append(args)
        return simulated_paths(*args)

    write_report(run, simulate=spy)
    assert len(calls) == 1 and (run / "figures" / "episodes.gif").is_file()


def _report_in_a_fresh_interpreter(run) -> dict:
    r = probe("report", str(run), timeout=300)
    return {"code": r["code"], "jax": r["jax"]}


def test_cli_report_of_a_recorded_run_does_not_import_jax(run, tmp_path):
    """Two fresh interpreters (about 10 s under load): only a new process shows which modules loaded."""
    assert _report_in_a_fresh_interpreter(run) == {"code": 0, "jax": False}
    old = tmp_path / "old"
    shutil.copytree(run, old)
    _strip_paths(old)
    assert _report_in_a_fresh_interpreter(old) == {"code": 0, "jax": True}  # rolled out again, through JAX
    assert (old / "figures" / "episodes.gif").is_file()
