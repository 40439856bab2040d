"""Summary metrics of a set of episodes (thesis and report reporting)."""

from __future__ import annotations

import numpy as np

SUCCESS_RADII_M = (0.01, 0.02, 0.05)


def distance_metrics(final_distance, path_length=None) -> dict[str, float | int]:
    """Mean / median / p95 final distance (m), success within 1, 2, 5 cm, mean path length (m).

    >>> m = distance_metrics(np.array([0.005, 0.015, 0.03, 0.2]))
    >>> m["success_1cm"], m["success_5cm"]
    (0.25, 0.75)
    """
    d = np.asarray(final_distance, dtype=np.float64).ravel()
    out: dict[str, float | int] = {
        "n_targets": int(d.size),
        "mean_distance_m": float(d.mean()),
        "median_distance_m": float(np.median(d)),
        "p95_distance_m": float(np.percentile(d, 95)),
        "max_distance_m": float(d.max()),
    }
    for r in SUCCESS_RADII_M:
        out[f"success_{round(r * 100)}cm"] = float((d <= r).mean())
    if path_length is not None:
        out["mean_path_length_m"] = float(np.asarray(path_length, dtype=np.float64).mean())
    return out
