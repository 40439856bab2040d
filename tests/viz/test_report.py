"""``neuroarm report`` draws the test episodes the run recorded (evaluation.npz's paths) instead of
simulating them again, and those recordings are the run's own test episodes."""

import shutil

import numpy as np
import pytest

from neuroarm.experiments.evaluation import paths_for
from neuroarm.viz import report as report_mod
from neuroarm.viz.animate import chains
from neuroarm.viz.report import recorded_episodes, write_report


@pytest.fixture
def run(toy_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(toy_run, out)
    return out


def _refuse(*args, **kwargs):
    raise AssertionError("the report simulated episodes the run had recorded")


def test_report_reuses_the_recorded_test_episodes(run, monkeypatch):
    monkeypatch.setattr(report_mod, "paths_for", _refuse)
    md = write_report(run)
    assert md.is_file() and (run / "report.html").is_file() and (run / "figures" / "episodes.gif").is_file()


def test_recorded_paths_are_the_runs_test_episodes(run):
    """The tool paths are the arm's FK of the joint paths, end at the recorded final distances, and
    equal a fresh rollout of the same targets (toy-reach: no noise, no start family)."""
    with np.load(run / "evaluation.npz") as ev:
        tools, qs, targets = ev["test_tools"], ev["test_qs"], ev["test_targets"]
        d, steps = ev["test_final_distance"], ev["test_steps"]
        pick = np.array([0, 3, len(targets) - 1])
        arm, p_tools, p_qs, p_steps = recorded_episodes(run, ev, pick, None)
    n_steps = qs.shape[0] - 1
    assert tools.shape == (n_steps + 1, len(targets), 3) and qs.shape == (n_steps + 1, len(targets), arm.n_joints)
    np.testing.assert_allclose(chains(arm, qs)[..., -1, :], tools, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(tools[-1] - targets, axis=-1), d, atol=1e-5)
    _, ep, fresh_tools, fresh_qs = paths_for(run, targets[pick])
    np.testing.assert_allclose(p_tools, fresh_tools, atol=1e-6)
    np.testing.assert_allclose(p_qs, fresh_qs, atol=1e-6)
    assert p_steps.tolist() == np.asarray(ep.steps)[0].tolist() == steps[pick].tolist()


def test_a_run_without_recorded_paths_is_simulated_again(run, monkeypatch):
    """An older neuroarm's evaluation.npz has no paths: the report rolls the plotted episodes out."""
    with np.load(run / "evaluation.npz") as ev:
        kept = {k: ev[k] for k in ev.files if k not in ("test_tools", "test_qs")}
    np.savez(run / "evaluation.npz", **kept)
    calls = []

    def spy(*args, **kwargs):
        calls.append(args)
        return paths_for(*args, **kwargs)

    monkeypatch.setattr(report_mod, "paths_for", spy)
    write_report(run)
    assert len(calls) == 1 and (run / "figures" / "episodes.gif").is_file()
