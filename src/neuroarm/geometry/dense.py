"""A third reference for the geometry, by dense sampling in NumPy float64 (issue 17 part 2).

Pairs are dicts of batch-first arrays: the capsule A as ``p0``, ``p1`` (n, 3), ``radius`` (n,);
the primitive B by ``kind``: halfspace ``point``, ``normal``; sphere ``centre``, ``radius_b``;
capsule ``q0``, ``q1``, ``radius_b``; box ``centre``, ``rotation`` (n, 3, 3), ``half`` (n, 3);
cylinder ``centre``, ``axis``, ``radius_b``, ``half`` (n,).

- :func:`segment_minimum`: min over the segment of B's signed distance function, minus A's
  radius. The sdf of a convex set is convex, so along the segment it is convex in t and the
  minimiser lies within one grid step of the best grid point: refining that bracket level by
  level is exact, not a heuristic. It is the signed distance whenever the pair is separated,
  and for every pair against a half-space, a sphere or a capsule (their cores have no interior
  a segment could cross); for a box or cylinder B it bounds it from above.
- :func:`depth_bound`: a penetration depth no less than the true one, min over sampled unit
  directions u of h_B(u) - min(p0.u, p1.u) (+ A's radius): a Fibonacci sphere, then the
  neighbourhoods of the best directions refined, and the great circle u . (p1 - p0) = 0 (where
  the endpoints' terms cross) sampled and refined on its own.
"""

from __future__ import annotations

import numpy as np

KINDS = ("halfspace", "sphere", "capsule", "box", "cylinder")


def _e(x: np.ndarray) -> np.ndarray:
    return x[:, None]  # pair axis first, sample axis second


def sdf(kind: str, b: dict, x: np.ndarray) -> np.ndarray:
    """Signed distance (n, k) of points x (n, k, 3) to B of each pair."""
    if kind == "halfspace":
        return ((x - _e(b["point"])) * _e(b["normal"])).sum(-1)
    if kind == "sphere":
        return np.linalg.norm(x - _e(b["centre"]), axis=-1) - _e(b["radius_b"])
    if kind == "capsule":
        d = _e(b["q1"] - b["q0"])
        rel = x - _e(b["q0"])
        t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
        return np.linalg.norm(rel - t[..., None] * d, axis=-1) - _e(b["radius_b"])
    if kind == "box":
        local = np.einsum("nki,nij->nkj", x - _e(b["centre"]), b["rotation"])
        q = np.abs(local) - _e(b["half"])
        return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(-1), 0.0)
    if kind == "cylinder":
        rel = x - _e(b["centre"])
        z = (rel * _e(b["axis"])).sum(-1)
        rho = np.linalg.norm(rel - z[..., None] * _e(b["axis"]), axis=-1)
        dz, dr = np.abs(z) - _e(b["half"]), rho - _e(b["radius_b"])
        return np.minimum(np.maximum(dz, dr), 0.0) + np.hypot(np.maximum(dz, 0.0), np.maximum(dr, 0.0))
    raise ValueError(f"unknown primitive kind {kind!r}; known: {', '.join(KINDS)}")


def support(kind: str, b: dict, u: np.ndarray) -> np.ndarray:
    """Support function h_B(u) = max over B of x.u, (n, k) for unit u (n, k, 3); bounded B only."""
    cu = (_e(b["centre"]) * u).sum(-1) if "centre" in b else 0.0
    if kind == "sphere":
        return cu + _e(b["radius_b"])
    if kind == "capsule":
        return np.maximum((_e(b["q0"]) * u).sum(-1), (_e(b["q1"]) * u).sum(-1)) + _e(b["radius_b"])
    if kind == "box":
        local = np.einsum("nki,nij->nkj", u, b["rotation"])  # u in box axes
        return cu + (np.abs(local) * _e(b["half"])).sum(-1)
    if kind == "cylinder":
        wu = (u * _e(b["axis"])).sum(-1)
        side = np.linalg.norm(np.cross(_e(b["axis"]), u), axis=-1)  # sqrt(1 - wu^2), no cancellation
        return cu + _e(b["half"]) * np.abs(wu) + _e(b["radius_b"]) * side
    raise ValueError(f"no support function for {kind!r}")


def segment_minimum(kind: str, a: dict, b: dict, k: int = 65, levels: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """(min over t of sdf_B(p0 + t (p1 - p0)) - radius, its t), both (n,) (module docstring)."""
    n = len(a["radius"])
    lo, hi = np.zeros(n), np.ones(n)
    d = a["p1"] - a["p0"]
    for _ in range(levels):
        t = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, k)[None]
        f = sdf(kind, b, _e(a["p0"]) + t[..., None] * _e(d))
        j = f.argmin(axis=1)
        step = (hi - lo) / (k - 1)
        best = t[np.arange(n), j]
        lo, hi = np.maximum(best - step, 0.0), np.minimum(best + step, 1.0)
    return f[np.arange(n), j] - a["radius"], best


def _fibonacci(m: int) -> np.ndarray:
    i = np.arange(m) + 0.5
    z = 1.0 - 2.0 * i / m
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def _overlap(kind: str, a: dict, b: dict, u: np.ndarray) -> np.ndarray:
    low = np.minimum((_e(a["p0"]) * u).sum(-1), (_e(a["p1"]) * u).sum(-1))
    return support(kind, b, u) - low


def depth_bound(kind: str, a: dict, b: dict, m: int = 20000, keep: int = 12, levels: int = 48) -> np.ndarray:
    """Penetration depth (n,) of the capsule into a bounded B, from above (module docstring)."""
    n = len(a["radius"])
    u = np.broadcast_to(_fibonacci(m), (n, m, 3))
    h = _overlap(kind, a, b, u)
    best = np.take_along_axis(u, np.argsort(h, axis=1)[:, :keep, None], axis=1)  # (n, keep, 3)
    value = h.min(axis=1)
    radius = 2.0 * np.sqrt(4.0 * np.pi / m)
    g = np.linspace(-1.0, 1.0, 9)
    for _ in range(levels):
        e1 = np.cross(best, np.where(np.abs(best[..., :1]) < 0.9, [1.0, 0, 0], [0, 1.0, 0]))
        e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
        e2 = np.cross(best, e1)
        cand = (best[:, :, None, None] + radius * (g[:, None, None] * e1[:, :, None, None]
                                                     + g[None, :, None] * e2[:, :, None, None]))
        cand = cand.reshape(n, -1, 3)
        cand /= np.linalg.norm(cand, axis=-1, keepdims=True)
        hc = _overlap(kind, a, b, cand).reshape(n, keep, -1)
        j = hc.argmin(axis=2)
        best = np.take_along_axis(cand.reshape(n, keep, -1, 3), j[..., None, None], axis=2)[:, :, 0]
        value = np.minimum(value, hc.min(axis=(1, 2)))
        radius /= 1.6
    return np.minimum(value, _crease_minimum(kind, a, b)) + a["radius"]


def _crease_minimum(kind: str, a: dict, b: dict, m: int = 4096, keep: int = 4, levels: int = 10) -> np.ndarray:
    """min of the overlap over the great circle u . (p1 - p0) = 0, where the two endpoints'
    terms cross: a crease of h, a narrow valley a grid search on the sphere stalls in (measured:
    6e-5 m too deep on 3 of 2000 cylinder pairs). Sampled, then refined in 1-D."""
    n = len(a["radius"])
    d = a["p1"] - a["p0"]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    e1 = np.cross(d, np.where(np.abs(d[:, :1]) < 0.9, [1.0, 0, 0], [0, 1.0, 0]))
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-300)
    e2 = np.cross(d, e1)
    circle = lambda psi: np.cos(psi)[..., None] * e1[:, None] + np.sin(psi)[..., None] * e2[:, None]  # noqa: E731
    psi = np.broadcast_to(np.linspace(0.0, 2 * np.pi, m, endpoint=False), (n, m))
    h = _overlap(kind, a, b, circle(psi))
    centre = np.take_along_axis(psi, np.argsort(h, axis=1)[:, :keep], axis=1)  # (n, keep)
    value = h.min(axis=1)
    half = 2 * np.pi / m
    g = np.linspace(-1.0, 1.0, 17)
    for _ in range(levels):
        cand = (centre[..., None] + half * g).reshape(n, -1)
        hc = _overlap(kind, a, b, circle(cand)).reshape(n, keep, -1)
        centre = np.take_along_axis(cand.reshape(n, keep, -1), hc.argmin(axis=2)[..., None], axis=2)[..., 0]
        value = np.minimum(value, hc.min(axis=(1, 2)))
        half /= 4.0
    return np.where(np.linalg.norm(a["p1"] - a["p0"], axis=1) > 0.0, value, np.inf)  # no circle for a point
