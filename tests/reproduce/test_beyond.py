"""``reproduce beyond``: its plan, its goals against a hand-made result, and the command end to end."""

import json
import subprocess
import sys

import pytest

from neuroarm.errors import UserError
from neuroarm.reproduce.beyond import SETTINGS, plan
from neuroarm.reproduce.beyond.results import goals


def test_plan_has_every_setting_per_run_at_the_protocols_budgets():
    from neuroarm.experiments.protocols import get_protocol

    specs = plan("paper", runs=3)
    assert len(specs) == len({s.name for s in specs}) == 3 * len(SETTINGS)
    for s in specs:
        assert s.config["evals"] == get_protocol(s.config["protocol"]).default_evals
    assert {s.config.get("arm") for s in specs if s.config["protocol"] == "arm-reach"} == {"puma560", "ur5"}
    with pytest.raises(UserError):
        plan("slow")


def _stat(v):
    return {"mean": v, "std": 0.0, "values": [v]}


def test_goals_read_the_figures_they_name():
    res = {
        "tracking": {"nets": {"tracking_error_m": _stat(0.004)}, "ik": {"tracking_error_m": 0.0125}},
        "moving_obstacles": {"two_moving": {"nets": {"reached_no_collision": _stat(0.96)},
                                            "base_filter": {"reached_no_collision": 0.97},
                                            "planner_filter": {"reached_no_collision": 0.90},
                                            "planner": {"reached_no_collision": 0.64}}},
        "noise": {"sensor": {"levels": [0.0, 0.5, 1.0], "noisy": [_stat(0.010), _stat(0.012), _stat(0.025)]}},
        "failures": {"rows": [{"joint": None, "fail": _stat(0.01), "best_reachable_m": 0.0},
                              {"joint": 1, "fail": _stat(0.09), "best_reachable_m": 0.08},
                              {"joint": 2, "fail": _stat(0.20), "best_reachable_m": 0.10}]},
    }
    g = {row["goal"].split(":")[0]: row for row in goals(res)}
    assert g["tracking at 10 cm/s"]["met"] and g["tracking"]["met"]
    assert g["two moving obstacles"]["measured"] == pytest.approx(96.0)
    fair = {row["goal"]: row for row in goals(res) if row["goal"].startswith("two moving obstacles: network")}
    vs_planner = fair["two moving obstacles: network + base step + filter above planner + filter (%)"]
    assert vs_planner["limit"] == pytest.approx(90.0) and vs_planner["met"]  # the planner with the filter, not without
    vs_zeroed = fair["two moving obstacles: network + base step + filter above base step + filter, network zeroed (%)"]
    assert vs_zeroed["limit"] == pytest.approx(97.0) and not vs_zeroed["met"]
    noise = next(row for row in goals(res) if row["goal"].startswith("sensor noise"))
    assert noise["measured"] == pytest.approx(2.5) and not noise["met"]
    locked = next(row for row in goals(res) if row["goal"].startswith("any one locked joint"))
    assert "joint 2" in locked["goal"] and locked["measured"] == pytest.approx(2.0) and not locked["met"]


@pytest.mark.slow
def test_reproduce_beyond_end_to_end(tmp_path):
    out = tmp_path / "beyond"
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "reproduce", "beyond", "--budget", "quick",
                           "--scale", "0.02", "--runs", "2", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    md = (out / "results.md").read_text()
    for heading in ("1. Moving target", "2. Moving obstacles", "3. Noise", "4. One joint locked", "5. Dynamics",
                    "6. Other arms", "## Goals"):
        assert heading in md, heading
    r = json.loads((out / "results.json").read_text())["results"]
    assert r["tracking"]["ik"]["tracking_error_m"] > 0.005  # a re-solving IK lags a 1 cm/step target
    assert r["moving_obstacles"]["two_moving"]["n_scenarios"] == 1000
    assert r["noise"]["sensor"]["ik"][0] < 1e-3 < r["noise"]["sensor"]["ik"][-1]  # exact without noise, not with
    assert len(r["failures"]["rows"]) == 7
    for gif in ("tracking.gif", "two_moving_spheres.gif", "sensor_noise_1cm.gif", "joint2_locked.gif", "puma560.gif",
                "ur5.gif"):
        assert (out / "animations" / gif).stat().st_size > 1000
    assert (out / "evals" / "dynamics.json").is_file()


def _rates(v):
    return {"reached_no_collision": v, "collided": 0.01, "mean_distance_m": 0.02, "held_episodes": 3}


def test_moving_obstacle_rows_are_named_by_what_does_the_work():
    from neuroarm.reproduce.beyond.results import _moving_rows

    nets = {k: _stat(v) for k, v in _rates(0.9).items()}
    mo = {k: {"nets": nets, "base_filter": _rates(0.8), "planner_filter": _rates(0.7), "planner": _rates(0.6)}
          for k in ("mixed", "two_moving")}
    rows = _moving_rows(mo)
    names = ["network + base step + filter", "base step + filter (network zeroed)", "planner + filter", "planner alone"]
    assert [r[1] for r in rows] == names * 2
    assert [r[2] for r in rows[:4]] == ["90.0 ± 0.0 %", "80.0 %", "70.0 %", "60.0 %"]
    assert [r[5] for r in rows[:4]] == ["3.0", "3", "3", "—"]  # the planner alone has no filter to hold it


def _goal_scenarios(n: int):
    """The beyond-moving-obstacles task, its MLP and ``n`` scenarios of two moving spheres (the goal's kind)."""
    import jax.numpy as jnp
    import numpy as np

    from neuroarm.arms import get_arm
    from neuroarm.experiments.protocols import WORLDS, get_protocol

    p = get_protocol("beyond-moving-obstacles")
    targets = p.test_targets()[:n]
    obstacles, world = WORLDS["moving-spheres"](p, np.random.default_rng(4040), targets, get_arm(p.arm), p.start,
                                                n_spheres=2, n_moving=2)
    task = p.make_task()
    return task, p.make_mlp(task), jnp.asarray(targets, jnp.float32), jnp.asarray(obstacles, jnp.float32), world


def test_zeroed_network_steps_as_the_network_with_zero_weights_and_the_planner_gets_the_filter():
    import jax.numpy as jnp
    import numpy as np

    from neuroarm.evaluate.rollout import initial_states, network_policy
    from neuroarm.reproduce.beyond import ZeroNetwork, delta_task, filtered_planner_task

    task, mlp, targets, obstacles, world = _goal_scenarios(6)
    zero_net = network_policy(task, mlp, jnp.zeros((1, mlp.n_params)))
    s = initial_states(task, targets, 1, obstacles, None, world)
    # eager: one step of the real task (base step, filter, moving spheres), cheaper than compiling a rollout of
    # this task; the full rollouts are the slow test below
    a, b = task.step(s, ZeroNetwork()(task, s)), task.step(s, zero_net(s))
    for field in ("q", "tool", "held", "collided", "done", "obstacles"):
        np.testing.assert_array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field)), err_msg=field)
    assert float(jnp.abs(b.q - s.q).max()) > 0.01  # the base step moves the arm: not a still-standing comparison
    filtered, plain = filtered_planner_task(task), delta_task(task)
    assert filtered.mode == plain.mode == "delta" and not filtered.residual
    assert filtered.safety_margin == task.safety_margin > 0 == plain.safety_margin


@pytest.mark.slow  # three rollouts of the moving-obstacle task, two programs to compile
def test_zeroed_network_row_equals_a_rollout_with_zero_weights():
    import jax.numpy as jnp
    import numpy as np

    from neuroarm.evaluate import policy_trace, rollout
    from neuroarm.reproduce.beyond import ZeroNetwork

    task, mlp, targets, obstacles, world = _goal_scenarios(24)
    zero = rollout(task, mlp, jnp.zeros((1, mlp.n_params)), targets, obstacles, None, world)
    zeroed, _ = policy_trace(task, ZeroNetwork(), targets, obstacles, None, world)
    for field in ("final_distance", "path_length", "collided", "held", "steps"):
        np.testing.assert_array_equal(np.asarray(getattr(zeroed, field)), np.asarray(getattr(zero, field)), err_msg=field)
    assert float(np.asarray(zero.path_length).min()) > 0.05  # the base step moves the arm
    other = rollout(task, mlp, jnp.full((1, mlp.n_params), 0.3), targets, obstacles, None, world)
    assert not np.allclose(np.asarray(other.final_distance), np.asarray(zero.final_distance))  # a network matters


def test_noise_levels_share_one_compilation_and_keep_the_static_tasks_figures(tmp_path):
    """Part 3's network rows: the noise levels of one kind reuse one compiled rollout (the task's
    numbers traced), and give the static task's mean distance to float32 round-off."""
    import dataclasses

    import jax
    import jax.numpy as jnp
    import numpy as np
    from random_runs import random_run_dir

    from neuroarm.evaluate import rollout
    from neuroarm.experiments.protocols import get_protocol
    from neuroarm.reproduce.beyond.measure import evaluate_net, load_net

    random_run_dir(tmp_path / "run", "beyond-noise")
    targets = get_protocol("beyond-noise").test_targets()[:64]
    key = jax.random.PRNGKey(3)
    task, controller, params = load_net(tmp_path / "run")
    got = {}
    for level in (0.005, 0.02):
        got[level] = evaluate_net(tmp_path / "run", targets, key=key, task_change={"sensor_noise": level})
        if level == 0.005:
            size = rollout._cache_size()
    assert rollout._cache_size() == size  # the second level compiled nothing
    for level, r in got.items():
        static = dataclasses.replace(task, sensor_noise=level)
        want = rollout(static, controller, params, jnp.asarray(targets, jnp.float32), None, None, None, key)
        assert abs(r["mean_distance_m"] - float(np.asarray(want.final_distance).mean())) <= 1e-6
    assert got[0.005]["mean_distance_m"] != got[0.02]["mean_distance_m"]  # the level reaches the rollout
