"""``neuroarm compare RUN... --out DIR``: several runs' convergence on one figure, their summaries as one table.

Reads only what each run wrote (``metrics.jsonl``, ``summary.json``, ``config.yaml``), so runs of
any protocol, algorithm or neuroarm version that wrote these files can be compared. Writes
``DIR/convergence.png`` (best cost so far against evaluations, one line per run),
``DIR/compare.csv`` and ``DIR/compare.md`` (one row per run, the columns of :data:`COLUMNS`).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from neuroarm.atomic import atomic_write_text  # noqa: E402
from neuroarm.errors import UserError  # noqa: E402
from neuroarm.readers import read_yaml  # noqa: E402

OUTPUTS = ("convergence.png", "compare.csv", "compare.md")
COLUMNS = ("run", "protocol", "algo", "seed", "evals", "generations", "popsize", "wall_s", "stopped_by",
           "best_train_cost", "train_mean_distance_cm", "test_mean_distance_cm", "test_median_distance_cm",
           "test_p95_distance_cm", "test_success_1cm", "test_success_5cm", "test_collisions")


def read_run(run_dir: Path) -> dict:
    """``{"metrics": [lines], "summary": {...}, "config": {...}}`` of a finished run; a
    :class:`UserError` naming the missing file otherwise."""
    if not run_dir.is_dir():
        raise UserError(f"{run_dir}: no such run directory")
    for name in ("summary.json", "metrics.jsonl"):
        if not (run_dir / name).is_file():
            raise UserError(f"{run_dir}: no {name} (not a finished neuroarm run)")
    try:
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        metrics = [json.loads(x) for x in (run_dir / "metrics.jsonl").read_text(encoding="utf-8").splitlines() if x.strip()]
    except (ValueError, UnicodeDecodeError) as exc:
        raise UserError(f"{run_dir}: unreadable summary.json or metrics.jsonl: {str(exc).splitlines()[0]}") from None
    config_path = run_dir / "config.yaml"
    config = read_yaml(config_path, "run config") if config_path.is_file() else {}
    return {"metrics": metrics, "summary": summary, "config": config or {}}


def summary_row(name: str, run: dict) -> dict:
    """One row of the comparison table (distances in cm) from a run's ``summary.json``."""
    s = run["summary"]
    train, test = s.get("train", {}), s.get("test", {})
    cm = lambda m, k: round(m[k] * 100, 3) if k in m else ""  # noqa: E731
    return {"run": name, "protocol": s.get("protocol", ""), "algo": s.get("algo", ""), "seed": s.get("seed", ""),
            "evals": s.get("evals", ""), "generations": s.get("generations", ""), "popsize": s.get("popsize", ""),
            "wall_s": s.get("wall_s", ""), "stopped_by": s.get("stopped_by", ""),
            "best_train_cost": s.get("best_train_cost", ""), "train_mean_distance_cm": cm(train, "mean_distance_m"),
            "test_mean_distance_cm": cm(test, "mean_distance_m"), "test_median_distance_cm": cm(test, "median_distance_m"),
            "test_p95_distance_cm": cm(test, "p95_distance_m"), "test_success_1cm": test.get("success_1cm", ""),
            "test_success_5cm": test.get("success_5cm", ""), "test_collisions": test.get("collisions", "")}


def run_names(runs: list[Path]) -> list[str]:
    """Each run's directory name, or its path where two runs share a name."""
    names = [r.name for r in runs]
    return [str(r) if names.count(r.name) > 1 else r.name for r in runs]


def plot_runs(names: list[str], runs: list[dict], path: Path) -> list[str]:
    """Best training cost so far against evaluations, one line per run (log scale where every cost
    is positive); returns the legend's labels."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    positive = True
    for name, run in zip(names, runs):
        lines = run["metrics"]
        evals = [ln["evals"] for ln in lines]
        best = [ln.get("best_so_far", ln.get("best")) for ln in lines]
        positive &= all(b is not None and b > 0 for b in best)
        s = run["summary"]
        ax.plot(evals, best, label=f"{name} ({s.get('protocol', '?')}, {s.get('algo', '?')}, seed {s.get('seed', '?')})")
    if positive:
        ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("training cost, best so far")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    labels = [line.get_label() for line in ax.get_lines()]
    plt.close(fig)
    return labels


def markdown_table(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _cell(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def compare_runs(run_dirs: list[Path], out: Path, overwrite: bool = False) -> list[Path]:
    """Write :data:`OUTPUTS` for ``run_dirs`` into ``out`` (created if missing; existing outputs
    need ``overwrite``); returns the written paths."""
    if len(run_dirs) < 1:
        raise UserError("compare: give at least one run directory")
    runs = [read_run(Path(r)) for r in run_dirs]
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    present = [n for n in OUTPUTS if (out / n).exists()]
    if present and not overwrite:
        raise UserError(f"--out {out}: {present[0]} exists; pass --overwrite to replace it")
    if not out.parent.is_dir():
        raise UserError(f"--out {out}: no directory {out.parent}")
    out.mkdir(exist_ok=True)
    names = run_names([Path(r) for r in run_dirs])
    rows = [summary_row(n, r) for n, r in zip(names, runs)]
    plot_runs(names, runs, out / "convergence.png")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(out / "compare.csv", buf.getvalue())
    md = f"# Comparison of {len(rows)} runs\n\n![convergence](convergence.png)\n\n" + markdown_table(rows)
    atomic_write_text(out / "compare.md", md)
    return [out / n for n in OUTPUTS]


def config_rows(run_dir: Path) -> list[list[str]]:
    """``[key, value]`` rows of a run's ``config.yaml`` (what the user chose, then what the protocol
    resolved it to, as ``resolved.KEY``), for the run's report."""
    path = run_dir / "config.yaml"
    if not path.is_file():
        return []
    config = read_yaml(path, "run config") or {}
    resolved = config.pop("resolved", {}) or {}
    rows = [[k, _value(v)] for k, v in config.items()]
    return rows + [[f"resolved.{k}", _value(v)] for k, v in resolved.items()]


def _value(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_value(x)}" for k, x in v.items()) + "}" if v else "{}"
    return "–" if v is None else _cell(v)
