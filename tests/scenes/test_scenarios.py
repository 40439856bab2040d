"""The scenario file: exact round trip (Hypothesis), padded arrays, refusals naming line and field."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from neuroarm.errors import UserError
from neuroarm.scenes.scenarios import (KINDS, Scenario, as_arrays, is_scenario_file, read_scenario_file,
                                       read_scenarios, write_scenarios)

HEADER = {"scene": "s", "arm": "ur5", "seed": 3, "link_radius": 0.03}
finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
positive = st.floats(1e-6, 5.0, allow_nan=False, allow_infinity=False)
vec3 = st.lists(finite, min_size=3, max_size=3)
nonzero3 = vec3.filter(lambda v: sum(x * x for x in v) > 1e-12)


def _primitive(kind):
    fields = {"halfspace": {"point": vec3, "normal": nonzero3},
              "sphere": {"centre": vec3, "radius": positive},
              "capsule": {"p0": vec3, "p1": vec3, "radius": positive},
              "box": {"centre": vec3, "half_extents": st.lists(positive, min_size=3, max_size=3),
                      "quat_wxyz": st.lists(finite, min_size=4, max_size=4).filter(lambda q: sum(x * x for x in q) > 1e-12)},
              "cylinder": {"centre": vec3, "axis": nonzero3, "radius": positive, "half_length": positive}}[kind]
    return st.fixed_dictionaries({"kind": st.just(kind), **fields})


primitive = st.sampled_from(list(KINDS)).flatmap(_primitive)
scenario = st.fixed_dictionaries({"target": vec3, "obstacles": st.lists(primitive, max_size=6)},
                                 optional={"ik_pose_rad": st.lists(finite, min_size=1, max_size=7)})


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(scenario, min_size=1, max_size=5))
def test_random_scenario_sets_round_trip_exactly(tmp_path, raw):
    scenarios = [Scenario.model_validate(r) for r in raw]
    path = tmp_path / "s.jsonl"
    write_scenarios(path, HEADER, scenarios)
    header, back = read_scenario_file(path)
    assert back == scenarios and header.n == len(scenarios) and header.seed == 3
    for s, r in zip(back, raw):  # every float bit for bit
        assert list(s.target) == r["target"]
        for o, ro in zip(s.obstacles, r["obstacles"]):
            assert {k: list(v) if isinstance(v, tuple) else v for k, v in o.model_dump().items()} == ro
    first = path.read_bytes()
    write_scenarios(path, HEADER, back)
    assert path.read_bytes() == first
    targets, obs = read_scenarios(path)
    np.testing.assert_array_equal(targets, np.array([r["target"] for r in raw]))
    for kind, fields in KINDS.items():
        prim = obs.kinds[kind]
        for i, r in enumerate(raw):
            mine = [o for o in r["obstacles"] if o["kind"] == kind]
            assert prim.mask[i].sum() == len(mine) and prim.mask[i, :len(mine)].all()
            for j, o in enumerate(mine):
                for name, _ in fields:
                    want = np.asarray(o[name], float)
                    if name == "quat_wxyz":
                        want = want / np.linalg.norm(want)
                    np.testing.assert_array_equal(prim.params[name][i, j], want)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400))
def test_random_bytes_give_a_user_error_or_a_result(tmp_path, data):
    path = tmp_path / "b.jsonl"
    path.write_bytes(data)
    try:
        read_scenarios(path)
    except UserError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_damaged_valid_files_give_a_user_error_or_a_result(tmp_path, data):
    """A valid file with one byte changed, or a line cut: a one-line UserError or scenarios."""
    path = tmp_path / "d.jsonl"
    write_scenarios(path, HEADER, [Scenario.model_validate(data.draw(scenario)) for _ in range(2)])
    raw = bytearray(path.read_bytes())
    i = data.draw(st.integers(0, len(raw) - 1))
    raw[i] = data.draw(st.integers(0, 255))
    path.write_bytes(bytes(raw[:data.draw(st.integers(i, len(raw)))]))
    try:
        read_scenarios(path)
    except UserError as exc:
        assert "\n" not in str(exc)


def _lines(tmp_path, *objs):
    path = tmp_path / "x.jsonl"
    path.write_text("\n".join(o if isinstance(o, str) else json.dumps(o) for o in objs) + "\n")
    return path


HEAD = {"format": "neuroarm-scenarios", "version": 1, "n": 1, **HEADER}
ROW = {"target": [0, 0, 0], "obstacles": [{"kind": "sphere", "centre": [1, 0, 0], "radius": 0.1}]}


@pytest.mark.parametrize("objs, match", [
    ([], r"empty scenario file"),
    (["x,y,z", "0,0,0"], r"line 1: not a JSON object"),
    ([{"x": 1}], r"line 1: not a scenario file header"),
    ([{**HEAD, "version": 2}, ROW], r"line 1: field 'version'"),
    ([{**HEAD, "extra": 1}, ROW], r"line 1: field 'extra'"),
    ([HEAD, {**ROW, "target": [0, 0]}], r"line 2: field 'target'"),
    ([HEAD, '{"target": [0, 0, NaN], "obstacles": []}'], r"line 2: not a JSON object: NaN"),
    ([HEAD, {**ROW, "obstacles": [{"kind": "cone"}]}], r"line 2: field 'obstacles\[0\]'"),
    ([HEAD, {**ROW, "obstacles": [{"kind": "sphere", "centre": [0, 0, 0], "radius": -1}]}],
     r"line 2: field 'obstacles\[0\]\.radius'"),
    ([HEAD, {**ROW, "obstacles": [{"kind": "box", "centre": [0, 0, 0], "half_extents": [1, 1, 1],
                                   "quat_wxyz": [0, 0, 0, 0]}]}], r"line 2: field 'obstacles\[0\]\.quat_wxyz'.*non-zero"),
    ([HEAD, {**ROW, "colour": 1}], r"line 2: field 'colour'"),
    ([HEAD, ROW, ROW], r"header says n = 1, the file has 2"),
])
def test_refusals_name_line_and_field(tmp_path, objs, match):
    with pytest.raises(UserError, match=match):
        read_scenarios(_lines(tmp_path, *objs))


def test_is_scenario_file(tmp_path):
    path = tmp_path / "s.jsonl"
    write_scenarios(path, HEADER, [Scenario.model_validate(ROW)])
    assert is_scenario_file(path)
    (tmp_path / "t.csv").write_text("x,y,z\n0,0,0\n")
    assert not is_scenario_file(tmp_path / "t.csv") and not is_scenario_file(tmp_path / "none")


def test_padding_slots():
    targets, obs = as_arrays([Scenario.model_validate(ROW), Scenario.model_validate({"target": [1, 2, 3]})],
                             {k: 2 for k in KINDS})
    assert targets.shape == (2, 3) and obs.n_episodes == 2
    assert obs.kinds["sphere"].mask.tolist() == [[True, False], [False, False]]
    assert obs.kinds["box"].params["quat_wxyz"].shape == (2, 2, 4)
