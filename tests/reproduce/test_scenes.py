"""``reproduce scenes``: its plan, its figures and goals against hand-made results, the drawing
helpers, and (slow) the command end to end on a tiny budget checked against ``neuroarm evaluate``."""

import json

import numpy as np
import pytest

from neuroarm.errors import UserError
from neuroarm.experiments.protocols import get_protocol
from neuroarm.reproduce.scenes import BUDGETS, ROWS, Budget, get_budget, pairs, plan, register_budget
from neuroarm.reproduce.progress import _Eta
from neuroarm.reproduce.scenes.figures import animate, success_map
from neuroarm.reproduce.scenes.measure import path_ratio
from neuroarm.reproduce.scenes.plan import TEST_SEED, TRAIN_SEED_BASE, scenario_file
from neuroarm.reproduce.scenes.results import goals


def test_paper_plan_covers_both_arms_and_scenes_and_tests_on_an_unseen_seed(tmp_path):
    specs = plan(tmp_path, "paper", runs=2)
    assert {(s.config["arm"], s.name.split("-", 1)[1].rsplit("-", 1)[0]) for s in specs} == \
        {(a, sc) for a in ("ur5", "panda") for sc in ("table-boxes", "shelf")}
    assert len(specs) == len({s.name for s in specs}) == 8
    assert all(s.config["evals"] == get_protocol("scene-reach").default_evals for s in specs)  # written out
    eta = _Eta()  # a paper reproduction once died here, after its first run (KeyError: 'evals')
    eta.add(specs[0], 1800.0)
    assert eta.seconds(specs[1:]) == pytest.approx(7 * 1800.0)
    assert get_budget("paper").n_test == 1000
    train_seeds = {TRAIN_SEED_BASE + k for k in range(100)}
    assert TEST_SEED not in train_seeds
    for s in specs:
        assert s.config["test_targets"] == str(scenario_file(tmp_path, s.config["arm"], s.name.split("-", 1)[1].rsplit("-", 1)[0], "test"))
        assert s.config["train_targets"] != s.config["test_targets"]
    assert len({s.config["train_targets"] for s in specs}) == 8  # each run its own training set
    with pytest.raises(UserError):
        plan(tmp_path, "slow")
    with pytest.raises(ValueError):
        register_budget("quick", BUDGETS["quick"])


def test_quick_plan_is_one_small_run():
    specs = plan("/tmp/x", "quick")
    assert len(specs) == 1 and specs[0].config["evals"] < get_protocol("scene-reach").default_evals
    assert pairs("quick") == [("ur5", "table-boxes")]


def _row(success, median=0.001, n=4):
    return {"success": success, "median_distance_m": median, "n": n}


def test_path_ratio_counts_only_scenarios_both_ended_successfully():
    net = {"per_episode": {"success": [1, 1, 0, 1], "path_length_m": [0.3, 0.5, 9.0, 0.2]}}
    ompl = {"n": 3, "per_episode": {"success": [1, 0, 1], "path_length_m": [0.2, 0.1, 0.1]}}
    assert path_ratio(net, ompl) == pytest.approx(0.3 / 0.2)  # only scenario 0 succeeded for both
    assert path_ratio(net, {"n": 1, "per_episode": {"success": [0], "path_length_m": [0.1]}}) is None


def test_goals_read_the_figures_they_name():
    base = {k: _row(0.5) for k in ROWS}
    res = {"ur5-table-boxes": {**base, "scene": "table-boxes", "network": _row(0.995, 0.0015), "path_ratio_to_ompl": 1.3},
           "ur5-shelf": {**base, "scene": "shelf", "network": _row(0.94)}}
    res["ur5-table-boxes"]["ompl"] = _row(0.996)
    res["ur5-table-boxes"]["network"]["per_episode"] = {"success": [1] * 99 + [0] + [0] * 50}
    res["ur5-table-boxes"]["ompl"]["n"] = 100  # the network's success on OMPL's 100 scenarios: 99 %
    g = {row["goal"]: row for row in goals(res)}
    assert g["ur5-table-boxes: >= 99 % within 1 cm, no collision of any kind (network, %)"]["met"]
    assert g["ur5-table-boxes: median distance <= 2 mm (network, mm)"]["measured"] == pytest.approx(1.5)
    vs = next(v for k, v in g.items() if k.startswith("ur5-table-boxes: success >= every task-step baseline"))
    assert vs["limit"] == pytest.approx(50.0) and vs["met"]
    vs = next(v for k, v in g.items() if k.startswith("ur5-table-boxes: success >= OMPL's"))
    assert vs["measured"] == pytest.approx(99.0) and vs["limit"] == pytest.approx(99.6) and not vs["met"]
    assert not next(v for k, v in g.items() if "1.2 x OMPL" in k)["met"]
    assert not g["ur5-shelf: >= 95 % within 1 cm, no collision of any kind (network, %)"]["met"]
    assert len(g) == 6


def _scenario(target, box_x):
    return {"target": target, "obstacles": [{"kind": "halfspace", "point": [0, 0, 0], "normal": [0, 0, 1]},
                                            {"kind": "box", "centre": [box_x, 0, 0.1], "half_extents": [0.05] * 3,
                                             "quat_wxyz": [1, 0, 0, 0]}]}


def test_success_map_and_animation_are_written(tmp_path):
    scenarios = [_scenario([0.4, 0.1 * i, 0.2], 0.2 + 0.01 * i) for i in range(3)]
    success_map(tmp_path / "map.png", scenarios, [1, 0, 1], "map")
    assert (tmp_path / "map.png").stat().st_size > 1000
    arms = np.zeros((3, 2, 3, 3))
    arms[:, :, 1, 2], arms[:, :, 2] = 0.3, [0.4, 0.0, 0.2]
    frames = animate(tmp_path / "a.gif", scenarios[:2], arms, arms[:, :, 2], np.array([2, 1]), "t")
    assert frames == (2 + 1 + 3) + (1 + 1 + 3)  # every step of each episode and its last one held 3 frames
    from PIL import Image
    assert Image.open(tmp_path / "a.gif").n_frames == 3 + 2  # the GIF writer merges the identical held frames


TINY = Budget(("ur5",), ("table-boxes",), n_train=4, n_test=6, evals=32, popsize=16, ompl_n=2, ompl_time_limit_s=2.0,
              animate=1)


@pytest.fixture(scope="module")
def tiny_reproduction(tmp_path_factory):
    from neuroarm.reproduce.scenes import reproduce_scenes

    register_budget("tiny-test", TINY)
    out = tmp_path_factory.mktemp("scenes")
    return out, reproduce_scenes(out, budget="tiny-test", runs=1, progress=False)


@pytest.mark.slow
def test_reproduce_scenes_end_to_end_agrees_with_neuroarm_evaluate(tiny_reproduction):
    from neuroarm.experiments.evaluation import evaluate_run

    out, results = tiny_reproduction
    r = results["results"]["ur5-table-boxes"]
    assert set(ROWS) <= set(r) and r["n_test"] == 6 and r["ompl"]["n"] == 2
    test = scenario_file(out, "ur5", "table-boxes", "test")
    ref = evaluate_run(out / "runs" / "ur5-table-boxes-0", test)  # the run's own evaluation path
    net = r["network"]
    assert net["n"] == ref["n_targets"] == 6
    assert net["collisions"] == ref["collisions"] and net["collisions_by_kind"] == ref["collisions_by_kind"]
    assert net["median_distance_m"] == pytest.approx(ref["median_distance_m"], abs=1e-7)
    assert net["min_clearance_m"] == pytest.approx(ref["min_clearance_m"], abs=1e-7)
    assert net["success"] <= ref["success_1cm"]  # success also needs no collision
    for k in ROWS:
        assert 0.0 <= r[k]["success"] <= 1.0 and len(r[k]["per_episode"]["success"]) == r[k]["n"]
    saved = json.loads((out / "results.json").read_text())
    assert saved["results"]["ur5-table-boxes"]["network"]["success"] == net["success"]
    md = (out / "results.md").read_text()
    assert all(name in md for name in ROWS.values())
    assert (out / "figures" / "ur5-table-boxes-success-map.png").is_file()
    assert (out / "animations" / "ur5-table-boxes.gif").is_file()
    # resumed: nothing is measured again (the per-pair cache is kept as it was)
    cache = out / "evals" / "ur5-table-boxes.json"
    before = cache.stat().st_mtime_ns
    from neuroarm.reproduce.scenes import reproduce_scenes
    reproduce_scenes(out, budget="tiny-test", runs=1, progress=False)
    assert cache.stat().st_mtime_ns == before


def test_a_kept_scenario_file_drawn_for_another_scene_is_refused(tmp_path):
    """A resumed reproduction keeps its scenario files; one drawn from an older scene file (here: the
    Panda's base turned back), by the older generator, for another seed or count, is refused naming
    what changed."""
    from neuroarm.errors import UserError
    from neuroarm.experiments.scene_setup import shipped_scene
    from neuroarm.reproduce.scenes.run import check_drawn_as
    from neuroarm.scenes.generate import GENERATOR
    from neuroarm.scenes.scenarios import Scenario, scene_digest, write_scenarios
    from neuroarm.scenes.schema import parse_scene, read_scene
    import yaml

    scene = read_scene(shipped_scene("table-boxes"))
    raw = yaml.safe_load(shipped_scene("table-boxes").read_text())
    assert scene_digest(parse_scene(raw, "same content, no comments")) == scene_digest(scene)
    unturned = parse_scene({k: v for k, v in raw.items() if k != "bases"}, "older")
    assert scene.bases and scene_digest(unturned) != scene_digest(scene)
    head = {"scene": scene.name, "arm": "panda", "seed": 7919, "link_radius": scene.link_radius}
    rows = [Scenario.model_validate({"target": [0.5, 0.0, 0.3], "obstacles": []})]
    path = tmp_path / "panda-table-boxes-test.jsonl"
    expected = {**head, "scene_sha256": scene_digest(scene), "generator": GENERATOR, "n": 1}
    write_scenarios(path, {**head, "scene_sha256": scene_digest(unturned), "generator": GENERATOR}, rows)
    with pytest.raises(UserError, match="drawn for another plan .the scene file's content.; .* use a new --out"):
        check_drawn_as(path, expected)
    write_scenarios(path, {**head, "scene_sha256": scene_digest(scene), "generator": GENERATOR}, rows)
    check_drawn_as(path, expected)
    with pytest.raises(UserError, match="seed 7919 -> 1; n 1 -> 2"):
        check_drawn_as(path, {**expected, "seed": 1, "n": 2})
    write_scenarios(path, {**head, "generator": GENERATOR}, rows)  # written before the digest: the rest is checked
    check_drawn_as(path, expected)
    assert "scene_sha256" not in path.read_text().splitlines()[0]
    write_scenarios(path, {**head, "scene_sha256": scene_digest(scene)}, rows)  # by the seed-dependent generator
    with pytest.raises(UserError, match=f"drawn by generator 1, this one is {GENERATOR}"):
        check_drawn_as(path, expected)


def test_the_tables_name_the_base_step_the_runs_train_on():
    """The network and zeroed rows name scene-reach's own base step (straight-clear since 582cfcd), not a
    base the runs no longer use: a table credits the work to what does it."""
    from neuroarm.experiments.protocols import PROTOCOLS

    base = PROTOCOLS["scene-reach"].make_task().residual_base
    assert base == "straight-clear"
    assert f"+ {base} base step +" in ROWS["network"] and ROWS["zeroed"].startswith(f"{base} base step")
