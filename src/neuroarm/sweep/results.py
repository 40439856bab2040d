"""The sweep's table: one row per cell with mean ± std over its seeds, and the chosen rank-sum tests.

Writes ``DIR/results.csv`` (numbers), ``DIR/results.md`` (the same, readable) and
``DIR/results.json`` (rows with every run's value, and the tests).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.reproduce.spec import load_summary
from neuroarm.reproduce.stats import describe, mean_std, rank_sum
from neuroarm.sweep.spec import Cell, Comparison, format_value

# column -> (label, value from a run's summary.json); distances in cm, rates in %
METRICS = {
    "test_cm": ("test mean distance (cm)", lambda s: 100 * s["test_mean_distance_m"]),
    "train_cm": ("train mean distance (cm)", lambda s: 100 * s["train_mean_distance_m"]),
    "test_median_cm": ("test median distance (cm)", lambda s: 100 * s["test"]["median_distance_m"]),
    "test_p95_cm": ("test p95 distance (cm)", lambda s: 100 * s["test"]["p95_distance_m"]),
    "test_success_5cm": ("test within 5 cm (%)", lambda s: 100 * s["test"]["success_5cm"]),
    "wall_s": ("run wall time (s)", lambda s: s["wall_s"]),
}
TESTED = "test_cm"  # what `compare` tests


def cell_rows(out: Path, cells: list[Cell], seeds: list[int]) -> list[dict]:
    rows = []
    for cell in cells:
        sums = [load_summary(out, f"{cell.name}/{seed}") for seed in seeds]
        rows.append({"cell": cell.name, "values": cell.values, "n": len(sums),
                     **{m: mean_std([get(s) for s in sums]) for m, (_, get) in METRICS.items()}})
    return rows


def tests(rows: list[dict], pairs: list[tuple[Cell, Cell, Comparison]]) -> list[dict]:
    by_name = {r["cell"]: r for r in rows}
    out = []
    for a, b, c in pairs:
        xa, xb = by_name[a.name][TESTED]["values"], by_name[b.name][TESTED]["values"]
        out.append({"a": a.name, "b": b.name, "metric": TESTED, **rank_sum(xa, xb, c.alternative, c.alpha)})
    return out


def _csv(rows: list[dict], fields: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["cell", *fields, "n", *(f"{m}_{k}" for m in METRICS for k in ("mean", "std"))])
    for r in rows:
        writer.writerow([r["cell"], *(format_value(r["values"][f]) for f in fields), r["n"],
                         *(f"{r[m][k]:.6g}" for m in METRICS for k in ("mean", "std"))])
    return buf.getvalue()


def _markdown(rows: list[dict], fields: list[str], tested: list[dict], info: dict) -> str:
    cols = ["cell", *fields, "n", *(label for label, _ in METRICS.values())]
    lines = [f"# Sweep {info['sweep']}", "",
             f"{info['n_runs']} runs ({info['ran']} run by this call, the others finished before) in "
             f"{info['wall_s']:.0f} s of wall time; mean ± std over seeds {info['seeds']}.", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        stats = (f"{r[m]['mean']:.2f} ± {r[m]['std']:.2f}" for m in METRICS)
        lines.append("| " + " | ".join([f"`{r['cell']}`", *(format_value(r["values"][f]) for f in fields),
                                        str(r["n"]), *stats]) + " |")
    best = min(rows, key=lambda r: r[TESTED]["mean"])
    lines += ["", f"Lowest test mean distance: `{best['cell']}` ({best[TESTED]['mean']:.2f} cm)."]
    if tested:
        lines += ["", "## Wilcoxon rank-sum tests (test mean distance, exact)", "",
                  "| a | b | alternative | U | p | result |", "|---|---|---|---|---|---|"]
        lines += [f"| `{t['a']}` | `{t['b']}` | {t['alternative']} | {t['U']:g} | {t['p']:.4g} | {describe(t)} |"
                  for t in tested]
    return "\n".join(lines) + "\n"


def write_results(out: Path, cells: list[Cell], seeds: list[int], pairs: list[tuple[Cell, Cell, Comparison]],
                  info: dict) -> dict:
    """``info``: sweep (file), n_runs, ran (runs this call did), wall_s. Returns what results.json holds."""
    rows = cell_rows(out, cells, seeds)
    fields = list(cells[0].values)
    tested = tests(rows, pairs)
    info = {**info, "seeds": seeds}
    atomic_write_bytes(out / "results.csv", _csv(rows, fields).encode())
    atomic_write_bytes(out / "results.md", _markdown(rows, fields, tested, info).encode())
    results = {**info, "fields": fields, "cells": rows, "comparisons": tested}
    atomic_write_bytes(out / "results.json", (json.dumps(results, indent=2) + "\n").encode())
    return results
