"""The scene file format: every documented key accepted, refusals naming the field."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from neuroarm.errors import UserError
from neuroarm.scenes.generate import quat_matrix
from neuroarm.scenes.schema import canonical, parse_scene, read_scene, rpy_to_quat

EXAMPLES = Path(__file__).parents[2] / "examples" / "scenes"
DOCS = Path(__file__).parents[2] / "docs" / "scenes.md"
REGION = {"centre": [-0.6, 0.0, 0.2], "size": [0.2, 0.2, 0.2]}

# a scene that writes every key docs/scenes.md documents, at least once
EVERY_KEY = {
    "name": "all", "description": "every key", "link_radius": 0.02, "target_clearance": 0.0, "start_clearance": 0.01,
    "max_tries": 5, "ik_restarts": 4,
    "static": [
        {"kind": "halfspace", "point": [0, 0, -1], "normal": [0, 0, 2]},
        {"kind": "box", "centre": [1, 1, 1], "size": [0.2, 0.4, 0.6], "rpy_deg": [0, 0, 90]},
        {"kind": "box", "centre": [1, 1, 1], "half_extents": [0.1, 0.2, 0.3], "rpy_rad": [0, 0, 1.0]},
        {"kind": "box", "centre": [1, 1, 1], "half_extents": [0.1, 0.2, 0.3], "quat_wxyz": [2, 0, 0, 0]},
        {"kind": "capsule", "p0": [1, 0, 0], "p1": [1, 0, 1], "radius": 0.1},
        {"kind": "cylinder", "centre": [1, 0, 0], "axis": [0, 0, 3], "radius": 0.1, "length": 0.4},
        {"kind": "cylinder", "centre": [1, 0, 0], "axis": [0, 1, 0], "radius": 0.1, "half_length": 0.2},
        {"kind": "sphere", "centre": [1, 0, 0], "radius": 0.1},
    ],
    "target": {"regions": [{**REGION, "rpy_deg": [0, 0, 10]}, {"centre": [0, 0, 0], "half_extents": [0.1, 0.1, 0.1]}],
               "approach": [-1, 0, 0]},
    "random": [
        {"kind": "box", "count": [1, 3], "size_min": [0.04] * 3, "size_max": [0.1] * 3, "along": [0.3, 0.7],
         "lateral": 0.05, "yaw_deg": [-45, 45]},
        {"kind": "sphere", "count": [0, 1], "radius": [0.02, 0.05]},
        {"kind": "cylinder", "count": [0, 1], "radius": [0.02, 0.05], "length": [0.1, 0.2], "axis": [0, 0, 1]},
        {"kind": "capsule", "count": [0, 1], "radius": [0.02, 0.05], "length": [0.1, 0.2]},
    ],
    "bases": {"panda": {"xyz": [0.1, 0.0, 0.0], "yaw_deg": 90}, "ur5": {}},
}


def _keys(obj, prefix=""):
    """Every key name written in ``obj`` (lists flattened; under ``bases`` the arm names are values, not keys)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k
            yield from (_keys(list(v.values())) if k == "bases" else _keys(v))
    elif isinstance(obj, list):
        for v in obj:
            yield from _keys(v)


def test_every_documented_key_is_accepted_and_documented():
    scene = parse_scene(EVERY_KEY, "all.yaml")
    assert scene.link_radius == 0.02 and len(scene.static) == 8 and len(scene.random) == 4
    text = DOCS.read_text()
    section = text[text.index("## The scene file"):text.index("## The scenario file")]
    documented = set(re.findall(r"^\| `([a-z_0-9]+)`", section, re.M))
    assert set(_keys(EVERY_KEY)) <= documented, set(_keys(EVERY_KEY)) - documented
    assert documented <= set(_keys(EVERY_KEY)), documented - set(_keys(EVERY_KEY))


def test_canonical_forms():
    scene = parse_scene(EVERY_KEY, "all.yaml")
    c = [canonical(p) for p in scene.static]
    assert c[0] == {"kind": "halfspace", "point": [0.0, 0.0, -1.0], "normal": [0.0, 0.0, 1.0]}
    assert c[1]["half_extents"] == [0.1, 0.2, 0.3]
    # rpy_deg [0, 0, 90] is a quarter turn about z: the box's x axis along the world's y
    np.testing.assert_allclose(quat_matrix(c[1]["quat_wxyz"]) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(c[2]["quat_wxyz"], rpy_to_quat((0, 0, 1.0)))
    assert c[3]["quat_wxyz"] == [1.0, 0.0, 0.0, 0.0]
    assert c[5]["half_length"] == 0.2 and c[5]["axis"] == [0.0, 0.0, 1.0]


def test_rpy_matches_fixed_axis_rotations():
    rng = np.random.default_rng(0)
    for rpy in rng.uniform(-math.pi, math.pi, (20, 3)):
        rx = np.array([[1, 0, 0], [0, math.cos(rpy[0]), -math.sin(rpy[0])], [0, math.sin(rpy[0]), math.cos(rpy[0])]])
        ry = np.array([[math.cos(rpy[1]), 0, math.sin(rpy[1])], [0, 1, 0], [-math.sin(rpy[1]), 0, math.cos(rpy[1])]])
        rz = np.array([[math.cos(rpy[2]), -math.sin(rpy[2]), 0], [math.sin(rpy[2]), math.cos(rpy[2]), 0], [0, 0, 1]])
        np.testing.assert_allclose(quat_matrix(rpy_to_quat(rpy)), rz @ ry @ rx, atol=1e-12)


def _with(path, value):
    """EVERY_KEY with the key at ``path`` (a tuple of keys and indices) set to ``value``
    (``...``: deleted)."""
    data = yaml.safe_load(yaml.safe_dump(EVERY_KEY))
    node = data
    for p in path[:-1]:
        node = node[p]
    if value is ...:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize("path, value, match", [
    (("colour",), "red", r"field 'colour': unknown key"),
    (("static", 1, "colour"), "red", r"field 'static\[1\]\.colour': unknown key"),
    (("static", 0, "kind"), "cone", r"field 'static\[0\]'.*'cone'"),
    (("static", 1, "half_extents"), [0.1, 0.1, 0.1], r"field 'static\[1\]'.*exactly one of half_extents or size"),
    (("static", 1, "rpy_rad"), [0, 0, 0], r"field 'static\[1\]'.*one orientation, not rpy_deg and rpy_rad"),
    (("static", 1, "rpy"), [0, 0, 0], r"field 'static\[1\]\.rpy': unknown key"),
    (("static", 1, "size"), [0.2, -0.4, 0.6], r"field 'static\[1\]\.size\[1\]'.*greater than 0"),
    (("static", 0, "normal"), [0, 0, 0], r"field 'static\[0\]'.*non-zero"),
    (("static", 3, "quat_wxyz"), [0, 0, 0, 0], r"field 'static\[3\]'.*non-zero"),
    (("static", 4, "radius"), "big", r"field 'static\[4\]\.radius'.*number"),
    (("static", 4, "p1"), [1, 0], r"field 'static\[4\]\.p1'.*3 numbers"),
    (("static", 5, "half_length"), 0.2, r"field 'static\[5\]'.*exactly one of half_length or length"),
    (("static", 7, "centre"), [0, 0, float("nan")], r"field 'static\[7\]\.centre\[2\]'.*non-finite"),
    (("link_radius",), 0, r"field 'link_radius'.*greater than 0"),
    (("max_tries",), 0, r"field 'max_tries'"),
    (("target",), ..., r"field 'target'.*required"),
    (("target", "regions"), [], r"field 'target\.regions'"),
    (("target", "approach"), [0, 0, 0], r"field 'target\.approach'.*non-zero"),
    (("target", "regions", 0, "size"), ..., r"field 'target\.regions\[0\]'.*exactly one"),
    (("random", 0, "count"), [3, 1], r"field 'random\[0\]'.*count: low 3 above high 1"),
    (("random", 0, "count"), [1, 9], r"field 'random\[0\]\.count\[1\]'"),
    (("random", 0, "along"), [0.5, 1.5], r"field 'random\[0\]'.*along"),
    (("random", 0, "size_min"), [0.2, 0.2, 0.2], r"field 'random\[0\]'.*size_min"),
    (("random", 1, "radius"), [0.1, 0.05], r"field 'random\[1\]'.*radius"),
    (("random", 2, "length"), [0.0, 0.1], r"field 'random\[2\]'.*length"),
    (("random", 1, "size_min"), [0.1] * 3, r"field 'random\[1\]\.size_min': unknown key"),
])
def test_refusals_name_the_field(path, value, match):
    with pytest.raises(UserError, match=match) as err:
        parse_scene(_with(path, value), "s.yaml")
    assert str(err.value).startswith("s.yaml: ") and "\n" not in str(err.value)


def test_file_errors(tmp_path):
    (tmp_path / "dup.yaml").write_text("target: {regions: []}\ntarget: {regions: []}\n")
    with pytest.raises(UserError, match=r"dup.yaml: .*duplicate key 'target'"):
        read_scene(tmp_path / "dup.yaml")
    (tmp_path / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(UserError, match=r"latin1.yaml: not UTF-8"):
        read_scene(tmp_path / "latin1.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(UserError, match=r"list.yaml: expected a mapping"):
        read_scene(tmp_path / "list.yaml")
    with pytest.raises(UserError, match=r"no such scene file"):
        read_scene(tmp_path / "missing.yaml")


def test_byte_order_mark_and_default_name(tmp_path):
    text = yaml.safe_dump({"target": {"regions": [REGION]}})
    (tmp_path / "bom.yaml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert read_scene(tmp_path / "bom.yaml").name == "bom"


@pytest.mark.parametrize("name", ["table-boxes", "shelf"])
def test_examples_parse(name):
    scene = read_scene(EXAMPLES / f"{name}.yaml")
    assert scene.name == name and scene.static


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300),
                 st.sampled_from(sorted(EXAMPLES.glob("*.yaml"))).flatmap(
                     lambda p: st.tuples(st.just(p.read_bytes()), st.integers(0, 2000), st.integers(0, 255)))))
def test_random_or_damaged_bytes_give_a_user_error_or_a_scene(tmp_path, data):
    """Random bytes, or an example scene with one byte changed: a one-line UserError or a Scene."""
    if isinstance(data, tuple):
        raw, i, b = data
        data = raw[:i % len(raw)] + bytes([b]) + raw[i % len(raw) + 1:]
    (tmp_path / "r.yaml").write_bytes(data)
    try:
        read_scene(tmp_path / "r.yaml")
    except UserError as exc:
        assert "\n" not in str(exc) and "r.yaml" in str(exc)
