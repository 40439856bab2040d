"""An independent NumPy float64 reference for scene tests: the DH chain of dh_reference.py and
the dense signed distance functions of neuroarm.geometry.dense, on scenario-file obstacles."""

import numpy as np

from dh_reference import dh_frame_origins, dh_tool_point
from neuroarm.geometry import dense


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix of the unit quaternion (w, x, y, z), written out again here."""
    w, x, y, z = q
    return np.array([[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]])


def chain(arm, q) -> np.ndarray:
    """Chain points (frame origins 0..tool_frame, then the tool point), NumPy float64."""
    return np.vstack([dh_frame_origins(arm, q)[:arm.tool_frame + 1], dh_tool_point(arm, q)])


def ref(o: dict) -> tuple[str, dict]:
    """An obstacle in neuroarm.geometry.dense's batch-first form (one pair)."""
    a = lambda v: np.asarray(v, float)[None]  # noqa: E731
    if o["kind"] == "halfspace":
        n = a(o["normal"]) / np.linalg.norm(o["normal"])
        return "halfspace", {"point": a(o["point"]), "normal": n}
    if o["kind"] == "sphere":
        return "sphere", {"centre": a(o["centre"]), "radius_b": a(o["radius"])}
    if o["kind"] == "capsule":
        return "capsule", {"q0": a(o["p0"]), "q1": a(o["p1"]), "radius_b": a(o["radius"])}
    if o["kind"] == "box":
        q = np.asarray(o["quat_wxyz"], float)
        return "box", {"centre": a(o["centre"]), "rotation": quat_matrix(q / np.linalg.norm(q))[None],
                       "half": a(o["half_extents"])}
    return "cylinder", {"centre": a(o["centre"]), "axis": a(o["axis"]), "radius_b": a(o["radius"]),
                        "half": a(o["half_length"])}


def sdf(o: dict, points: np.ndarray) -> np.ndarray:
    kind, b = ref(o)
    return dense.sdf(kind, b, points[None])[0]


def link_clearance(arm, q, obstacles, link_radius, k: int = 257) -> float:
    """Smallest sampled signed distance between the links of pose q and the obstacles (an upper
    bound of the true one, exact to the sampling)."""
    pts = chain(arm, q)
    t = np.linspace(0.0, 1.0, k)[:, None]
    samples = np.concatenate([p0 + t * (p1 - p0) for p0, p1 in zip(pts[:-1], pts[1:])])
    return min(sdf(o, samples).min() for o in obstacles) - link_radius
