"""The changing-world protocols through the ordinary run pipeline: evolve, summary, evaluate, controller.json."""

import dataclasses
import json

import numpy as np
import pytest

from neuroarm.experiments.config import make_config
from neuroarm.experiments.evaluation import controller_from_run, evaluate_run
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.runner import run_evolution


@pytest.mark.parametrize("name", ["beyond-tracking", "beyond-noise", "beyond-failures"])
def test_a_short_run_records_its_world_and_evaluate_reproduces_its_test_figures(tmp_path, name):
    summary = run_evolution(make_config({"protocol": name, "evals": 200, "seed": 0}), tmp_path / "run", progress=False)
    meta, task, _, _ = controller_from_run(tmp_path / "run")
    protocol = get_protocol(name)
    expected = protocol.make_task()  # run_full, residual_fade, noise ... come back from controller.json
    assert dataclasses.replace(task, arm=expected.arm) == expected and task.arm.d == expected.arm.d
    again = evaluate_run(tmp_path / "run")
    for key in ("mean_distance_m", "mean_tracking_error_m"):
        assert again[key] == pytest.approx(summary["test"][key], rel=1e-5)
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["test"]["mean_tracking_error_m"] > 0


def test_tracking_cost_is_the_second_half_error():
    from neuroarm.experiments.objectives import episode_cost
    from neuroarm.evaluate import Episodes

    z = np.zeros((1, 2), np.float32)
    ep = Episodes(final_distance=z + 9, path_length=z, steps=z, stopped=z.astype(bool), d_start=z,
                  collided=np.array([[False, True]]), held=z, tracking_error=np.array([[0.01, 0.03]], np.float32))
    assert float(episode_cost("tracking", ep)[0]) == pytest.approx((0.01 + 0.03 + 1.0) / 2)


def test_arm_reach_targets_are_the_chosen_arms_own():
    p = get_protocol("arm-reach")
    from neuroarm.arms import get_arm

    for arm in ("puma560", "ur5"):
        a = get_arm(arm)
        t = p.test_targets(a)
        assert np.linalg.norm(t, axis=1).max() <= a.reach()
        assert not np.allclose(t, p.test_targets(get_arm("ur5" if arm == "puma560" else "puma560")))
