"""Run a sweep file into ``DIR``: every cell x seed as one evolution run under ``DIR/runs/<cell>/<seed>``
(resumable, locally in sequence or as Ray tasks; neuroarm.reproduce.runs), then the results table."""

from __future__ import annotations

import time
from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import atomic_write_bytes
from neuroarm.experiments.claim import claim
from neuroarm.experiments.config import make_config
from neuroarm.readers import read_yaml
from neuroarm.reproduce.ray_runs import check_address
from neuroarm.reproduce.runs import run_all
from neuroarm.reproduce.spec import RunSpec, load_summary, run_dir
from neuroarm.sweep.results import write_results
from neuroarm.sweep.spec import comparisons, expand, load_sweep, run_specs


def check_finished(specs: list[RunSpec], out: Path) -> None:
    """A finished run is reused only if it ran this config (a changed sweep file must not mix settings)."""
    for spec in specs:
        path = run_dir(out, spec.name) / "config.yaml"
        if load_summary(out, spec.name) is None or not path.is_file():
            continue
        saved = read_yaml(path, "config")
        saved.pop("resolved", None)
        now = make_config(spec.config).model_dump(mode="json")
        diff = next((k for k in now if saved.get(k) != now[k]), None)
        if diff is not None:
            raise UserError(f"{path.parent}: finished with {diff}={saved.get(diff)!r}, the sweep now has "
                            f"{now[diff]!r}; use another --out")


def run_sweep(path: str | Path, out: str | Path, ray: str | None = None, progress: bool = True) -> dict:
    """Run (or resume) the sweep in ``path`` into ``out``; returns what ``DIR/results.json`` holds."""
    path, out = Path(path), Path(out)
    sweep = load_sweep(path)
    cells = expand(sweep, str(path), path.resolve().parent)
    pairs = comparisons(sweep, cells, str(path))
    specs = run_specs(cells, sweep.seed_list)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a directory")
    if ray is not None:
        check_address(ray)  # before DIR is made
    check_finished(specs, out)
    with claim(out, "sweep", resume=True, overwrite=False, legacy=("sweep.yaml",)):  # a new dir or a sweep; locked
        atomic_write_bytes(out / "sweep.yaml", path.read_bytes())  # what the table was made from
        before = sum(load_summary(out, s.name) is not None for s in specs)
        t0 = time.perf_counter()
        try:
            run_all(specs, out, progress=progress, ray=ray, label="sweep")
        except KeyboardInterrupt:
            raise KeyboardInterrupt("interrupted; finished runs are kept and the same command resumes the sweep") from None
        info = {"sweep": path.name, "n_runs": len(specs), "ran": len(specs) - before, "wall_s": time.perf_counter() - t0}
        return write_results(out, cells, sweep.seed_list, pairs, info)
