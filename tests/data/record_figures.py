"""Record (or check) the deterministic small-run figures of every protocol (issue 16).

Each protocol of ``neuroarm protocols`` runs CMA-ES, seed 0, 3000 evaluations; NEAT runs on
``report-reach`` for 10 generations. ``best_train_cost``, ``test_mean_distance_m`` and, for
obstacle protocols, the test ``collisions`` are kept in ``tests/data/recorded_figures.json``.
A restructuring must leave every figure equal (relative difference <= 1e-6) or name the bug fix.

    python tests/data/record_figures.py --write      # record (before a change)
    python tests/data/record_figures.py              # compare with the recorded file
    python tests/data/record_figures.py toy-reach    # only some runs
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

FILE = Path(__file__).with_name("recorded_figures.json")
EVALS, NEAT_GENERATIONS = 3000, 10
TOLERANCE = 1e-6


def runs() -> dict[str, dict]:
    """Run name -> EvolveConfig fields."""
    from neuroarm.experiments.protocols import PROTOCOLS

    out = {name: {"protocol": name, "algo": "cmaes", "evals": EVALS, "seed": 0} for name in PROTOCOLS}
    out["report-reach/neat"] = {"protocol": "report-reach", "algo": "neat", "evals": 150 * NEAT_GENERATIONS, "seed": 0}
    return out


def figures(fields: dict) -> dict:
    from neuroarm.experiments.config import make_config
    from neuroarm.experiments.protocols import get_protocol
    from neuroarm.experiments.runner import run_evolution

    with tempfile.TemporaryDirectory() as tmp:
        s = run_evolution(make_config(fields), Path(tmp) / "run", progress=False)
    out = {"best_train_cost": s["best_train_cost"], "test_mean_distance_m": s["test_mean_distance_m"]}
    if get_protocol(fields["protocol"]).n_obstacles:
        out["collisions"] = s["test"]["collisions"]
    return out


def compare(recorded: dict, now: dict) -> list[str]:
    """Lines naming each figure whose relative difference exceeds TOLERANCE."""
    bad = []
    for key, want in recorded.items():
        got = now.get(key)
        if got is None or abs(got - want) > TOLERANCE * max(abs(want), 1e-12):
            bad.append(f"{key}: recorded {want!r}, now {got!r}")
    return bad


def main(argv: list[str]) -> int:
    write = "--write" in argv
    names = [a for a in argv if not a.startswith("--")]
    plan = runs()
    recorded = json.loads(FILE.read_text()) if FILE.exists() else {}
    failed = 0
    for name in names or plan:
        if not write and name not in recorded:  # a protocol added after the recording: nothing to compare
            print(name, "new (not recorded; record it with --write", name + ")", flush=True)
            continue
        now = figures(plan[name])
        if write:
            recorded[name] = now
            print(name, now, flush=True)
            FILE.write_text(json.dumps(recorded, indent=1, sort_keys=True) + "\n")
            continue
        bad = compare(recorded[name], now)
        failed += bool(bad)
        print(name, "ok" if not bad else "CHANGED: " + "; ".join(bad), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
