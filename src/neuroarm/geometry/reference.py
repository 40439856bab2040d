"""neuroarm.geometry against MuJoCo's ``mj_geomDistance`` and coal (FCL) on random pairs (issue 17 part 2).

    python -m neuroarm.geometry.reference --pairs 100000 [--seed 0] [--float64] [--json FILE]

For each primitive kind it draws ``--pairs`` random capsule-primitive pairs (:func:`sample`:
sizes of links and scene objects, about a third penetrating, one in ten with the capsule along an
axis of the primitive, one in twenty of zero length), computes the signed distance with
neuroarm (float32 unless ``--float64``) and with both references in float64, and reports per
kind and reference: the largest |distance error|, how many errors exceed 1e-5 m, and verdict
disagreements (collides vs not) where the reference's |distance| exceeds 1e-5 m. Where the two
references disagree by more than 1e-5 m, the dense-sampling bounds
(:mod:`neuroarm.geometry.dense`, :func:`dense_bounds`) say which is right (which lie within them).

Reference settings: MuJoCo with ``distmax`` 10 m (farther pairs would read distmax) and
``ccd_tolerance`` 1e-10, ``ccd_iterations`` 1000; coal with its default GJK/EPA tolerances
(1e-6). A zero-length capsule is given to both as one of half-length 1e-9 m.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import coal
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from neuroarm import geometry
from neuroarm.geometry import dense
from neuroarm.geometry.dense import KINDS

TOL = 1e-5
XML = """<mujoco><option><flag nativeccd="enable"/></option><worldbody>
<geom name="a" type="capsule" size="0.1 0.1"/><geom name="halfspace" type="plane" size="0 0 1"/>
<geom name="sphere" type="sphere" size="0.1"/><geom name="capsule" type="capsule" size="0.1 0.1"/>
<geom name="box" type="box" size="0.1 0.1 0.1"/><geom name="cylinder" type="cylinder" size="0.1 0.1"/>
</worldbody></mujoco>"""


def _units(rng: np.random.Generator, n: int) -> np.ndarray:
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _segment(rng, n, centre_range):
    centre = rng.uniform(-centre_range, centre_range, (n, 3))
    half = rng.uniform(0.0, 0.3, n) * (rng.random(n) > 0.05)
    return centre, _units(rng, n), half


def sample(kind: str, n: int, rng: np.random.Generator) -> tuple[dict, dict]:
    """(capsule A, primitive B) of n random pairs, batch-first float64 (dense module layout)."""
    centre, direction, half = _segment(rng, n, 0.35)
    b: dict = {}
    if kind == "halfspace":
        b = {"point": rng.uniform(-0.1, 0.1, (n, 3)), "normal": _units(rng, n)}
        axis = np.cross(b["normal"], _units(rng, n))  # along the plane: both endpoints deepest
    elif kind in ("sphere", "cylinder"):
        b = {"centre": rng.uniform(-0.1, 0.1, (n, 3)), "radius_b": rng.uniform(0.02, 0.3, n)}
        axis = _units(rng, n)
        if kind == "cylinder":
            b |= {"axis": axis, "half": rng.uniform(0.02, 0.3, n)}
    elif kind == "capsule":
        c, dirb, hb = _segment(rng, n, 0.1)
        b = {"q0": c - hb[:, None] * dirb, "q1": c + hb[:, None] * dirb, "radius_b": rng.uniform(0.005, 0.08, n)}
        axis = dirb
    elif kind == "box":
        rot = Rotation.random(n, random_state=rng).as_matrix()  # uniform on SO(3)
        b = {"centre": rng.uniform(-0.1, 0.1, (n, 3)), "rotation": rot, "half": rng.uniform(0.02, 0.3, (n, 3))}
        axis = rot[np.arange(n), :, rng.integers(0, 3, n)]
    else:
        raise ValueError(f"unknown primitive kind {kind!r}; known: {', '.join(KINDS)}")
    along = rng.random(n) < 0.1
    direction = np.where(along[:, None], axis / np.linalg.norm(axis, axis=1, keepdims=True), direction)
    a = {"p0": centre - half[:, None] * direction, "p1": centre + half[:, None] * direction,
         "radius": rng.uniform(0.005, 0.08, n)}
    return a, b


def ours(kind: str, a: dict, b: dict, dtype=jnp.float32) -> geometry.Contact:
    """neuroarm.geometry's contact of the pairs, fields as NumPy float64 (batch last)."""
    f = lambda x: jnp.asarray(np.moveaxis(np.asarray(x), 0, -1), dtype)  # noqa: E731
    args = [f(a["p0"]), f(a["p1"]), f(a["radius"])]
    fn, names = {"halfspace": (geometry.capsule_halfspace, ("point", "normal")),
                 "sphere": (geometry.capsule_sphere, ("centre", "radius_b")),
                 "capsule": (geometry.capsule_capsule, ("q0", "q1", "radius_b")),
                 "box": (geometry.capsule_box, ("centre", "rotation", "half")),
                 "cylinder": (geometry.capsule_cylinder, ("centre", "axis", "radius_b", "half"))}[kind]
    out = jax.jit(fn)(*args, *[f(b[k]) for k in names])
    return geometry.Contact(*(np.asarray(x, np.float64) for x in out))


def _frame(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector z."""
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _pose(p0, p1):
    d = p1 - p0
    length = np.linalg.norm(d)
    z = d / length if length > 0 else np.array([0.0, 0, 1])
    return 0.5 * (p0 + p1), _frame(z), max(0.5 * length, 1e-9)


def _b_geometry(kind: str, b: dict, i: int):
    """(centre, rotation, MuJoCo size) of pair i's primitive."""
    if kind == "halfspace":
        return b["point"][i], _frame(b["normal"][i]), [0, 0, 1]
    if kind == "sphere":
        return b["centre"][i], np.eye(3), [b["radius_b"][i], 0, 0]
    if kind == "capsule":
        c, r, hl = _pose(b["q0"][i], b["q1"][i])
        return c, r, [b["radius_b"][i], hl, 0]
    if kind == "box":
        return b["centre"][i], b["rotation"][i], list(b["half"][i])
    return b["centre"][i], _frame(b["axis"][i]), [b["radius_b"][i], b["half"][i], 0]


def mujoco_distance(kind: str, a: dict, b: dict) -> np.ndarray:
    m = mujoco.MjModel.from_xml_string(XML)
    m.opt.ccd_tolerance, m.opt.ccd_iterations = 1e-10, 1000
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ia, ib = 0, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, kind)
    out = np.empty(len(a["radius"]))
    for i in range(len(out)):
        ca, ra, hl = _pose(a["p0"][i], a["p1"][i])
        cb, rb, size = _b_geometry(kind, b, i)
        m.geom_size[ia], m.geom_size[ib] = [a["radius"][i], hl, 0], size
        m.geom_rbound[ia] = a["radius"][i] + hl
        m.geom_rbound[ib] = 0.0 if kind == "halfspace" else float(np.linalg.norm(size[:3 if kind == "box" else 2]))
        d.geom_xpos[ia], d.geom_xmat[ia] = ca, ra.ravel()
        d.geom_xpos[ib], d.geom_xmat[ib] = cb, rb.ravel()
        out[i] = mujoco.mj_geomDistance(m, d, ia, ib, 10.0, None)
    return out


def _coal_shape(kind: str, b: dict, i: int):
    if kind == "halfspace":
        n = b["normal"][i]
        return coal.Halfspace(n, float(n @ b["point"][i])), coal.Transform3s()
    c, r, size = _b_geometry(kind, b, i)
    shape = {"sphere": lambda: coal.Sphere(size[0]), "capsule": lambda: coal.Capsule(size[0], 2 * size[1]),
             "box": lambda: coal.Box(*(2 * np.asarray(size))), "cylinder": lambda: coal.Cylinder(size[0], 2 * size[1])}
    return shape[kind](), coal.Transform3s(r, c)


def coal_distance(kind: str, a: dict, b: dict) -> np.ndarray:
    req = coal.DistanceRequest()  # default GJK/EPA tolerances 1e-6: at 1e-10 EPA fails on
    # cylinders (measured: 60 of 2000 pairs wrong, some -inf; at 1e-6 none off by 1e-6 m)
    out = np.empty(len(a["radius"]))
    for i in range(len(out)):
        ca, ra, hl = _pose(a["p0"][i], a["p1"][i])
        shape, tf = _coal_shape(kind, b, i)
        res = coal.DistanceResult()
        out[i] = coal.distance(coal.Capsule(a["radius"][i], 2 * hl), coal.Transform3s(ra, ca), shape, tf, req, res)
    return out


def dense_bounds(kind: str, a: dict, b: dict) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds (n,) on the signed distance by dense sampling, both exact for
    separated pairs and for half-spaces, spheres and capsules; for a capsule in a box or cylinder,
    -(the sampled depth bound) below and the deepest point of the segment above."""
    top, _ = dense.segment_minimum(kind, a, b)
    low = top.copy()
    inside = top + a["radius"] <= 0.0
    rows = np.flatnonzero(inside) if kind in ("box", "cylinder") else []
    for start in range(0, len(rows), 100):  # 100 pairs of 20000 directions at a time
        part = rows[start:start + 100]
        sub = lambda x: {k: val[part] for k, val in x.items()}  # noqa: E731
        low[part] = -dense.depth_bound(kind, sub(a), sub(b))
    return low, top


def _stats(mine: np.ndarray, ref: np.ndarray) -> dict:
    err = np.abs(mine - ref)
    far = np.abs(ref) > TOL
    return {"max_abs_error_m": float(err.max()), "errors_above_1e-5": int((err > TOL).sum()),
            "max_abs_error_separated_m": float(err[ref > 0].max(initial=0.0)),
            "max_abs_error_penetrating_m": float(err[ref <= 0].max(initial=0.0)),
            "verdict_disagreements": int(((mine < 0) != (ref < 0))[far].sum())}


def distances(kind: str, n: int, seed: int, dtype=jnp.float32) -> tuple[dict, dict, np.ndarray, dict]:
    """(capsules, primitives, neuroarm's distances, {reference: distances}) of n random pairs."""
    a, b = sample(kind, n, np.random.default_rng([seed, KINDS.index(kind)]))
    refs = {"mujoco": mujoco_distance(kind, a, b), "coal": coal_distance(kind, a, b)}
    return a, b, ours(kind, a, b, dtype).distance, refs


def compare(kind: str, n: int, seed: int, dtype=jnp.float32) -> dict:
    """Figures of one primitive kind over n random pairs (module docstring)."""
    start = time.perf_counter()
    a, b, mine, refs = distances(kind, n, seed, dtype)
    t_all = time.perf_counter() - start
    row = {"kind": kind, "pairs": n, "penetrating": int((refs["coal"] < 0).sum()), "seconds": round(t_all, 1)}
    for name, ref in refs.items():
        row[name] = _stats(mine, ref)
    split = np.abs(refs["mujoco"] - refs["coal"]) > TOL
    row["references_disagree"] = int(split.sum())
    if split.any():  # who is right: inside the dense bounds (+- 1e-5 m)?
        sub = lambda x: {k: val[split] for k, val in x.items()}  # noqa: E731
        low, high = dense_bounds(kind, sub(a), sub(b))
        within = lambda x: (x >= low - TOL) & (x <= high + TOL)  # noqa: E731
        row["dense_sides_with"] = {name: int(within(ref[split]).sum()) for name, ref in refs.items()}
        row["dense_sides_with"]["neuroarm"] = int(within(mine[split]).sum())
        row["dense_widest_bounds_m"] = float((high - low).max())
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m neuroarm.geometry.reference", description=__doc__.split("\n")[0])
    parser.add_argument("--pairs", type=int, default=100_000, help="random pairs per primitive kind")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kinds", default=",".join(KINDS), help="comma-separated subset of " + ", ".join(KINDS))
    parser.add_argument("--float64", action="store_true", help="run neuroarm.geometry in float64")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args(argv)
    kinds = args.kinds.split(",")
    if args.pairs < 1 or not set(kinds) <= set(KINDS):
        parser.error(f"--pairs must be >= 1 and --kinds a subset of {','.join(KINDS)}")
    if args.json and os.path.exists(args.json):
        parser.error(f"--json {args.json} exists; name a new file")
    if args.float64:
        jax.config.update("jax_enable_x64", True)
    rows = []
    for kind in kinds:
        rows.append(compare(kind, args.pairs, args.seed, jnp.float64 if args.float64 else jnp.float32))
        print(json.dumps(rows[-1]), flush=True)
    if args.json:
        with open(args.json, "x") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
