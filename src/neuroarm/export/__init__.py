"""``neuroarm export RUN --format numpy|onnx --out DIR [--check]``: a run's controller outside neuroarm
(issue 8 part 4, issue 18 parts 1-2).

Every controller kind: MLP and NEAT (a compiled genome); joint deltas, single-step angles,
Cartesian damped least squares and its residual (straight, straight-clear, cylindrical and re-solving IK bases); sphere obstacles
read as relative positions, range sensors or velocities; the safety filter; moving targets and
spheres; locked joints; scenes (primitives of every kind, the floor, self-collision with the arm's own
link capsules). The export is a directory:

- ``controller.py``: ``load(dir)`` returns a controller with ``observe(q, target, obstacles)``,
  ``act(obs)``, ``step(q, action, target, obstacles)`` (adapter, clip, safety filter, joint limits,
  as the simulator's task step) and ``episode(q0, target, obstacles)``, each with ``scene=`` (the
  episode's primitives as a scenario file row's ``obstacles``) for a scene controller; NumPy only
  (and onnxruntime for ``--format onnx``);
- the network: ``weights.npz`` (never a pickle) or ``controller.onnx``;
- ``neuroarm_kit/``: neuroarm's NumPy forward kinematics (bit-equal to the simulator's), the
  geometric Jacobian, the action adapters, the sphere checks and the clearance gradient, the task
  step, copied from the package (:mod:`neuroarm.export.kit`);
- ``io.json``: every input block's layout and units, the actions, the arm, the task's settings;
- ``README.md``: a worked example, the run's first test episode in the arm's own workspace.

Each export is checked against neuroarm's actions on 1000 random observations (max difference
<= 1e-5) before it is moved into place; ``--check`` also replays the run's first 1000 test
episodes through the exported files and through the simulator (:mod:`neuroarm.export.replay`:
final distances within 1e-5 m, the same collision verdicts; exit 2 otherwise) and times a control
step; a scene run's test episodes are the scenarios its directory keeps (``scenarios-test.jsonl``).
A task field without a NumPy twin is refused in one line (:mod:`neuroarm.export.kit`).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.experiments.claim import make_temp_dir
from neuroarm.export.layout import ExportResult, load_run
from neuroarm.export.numpy_export import is_export, load_exported, write_export
from neuroarm.export.onnx_export import import_onnx
from neuroarm.export.replay import example_episode, replay_check

__all__ = ["FORMATS", "ExportResult", "export_run"]

FORMATS = ("numpy", "onnx")


def export_run(run_dir: str | Path, fmt: str, out: str | Path, check: bool = False,
               n_check: int = 1000) -> ExportResult:
    """Export the controller of ``run_dir`` as ``fmt`` to the directory ``out``; returns files,
    bytes, microseconds per network call and, with ``check``, the first ``n_check`` test episodes replayed.

    The export is written under a temporary name beside ``out`` and moved into place only once its
    checks passed: a failing export leaves nothing at ``out``. An earlier export there is replaced;
    anything else at ``out`` is refused untouched."""
    if fmt not in FORMATS:
        raise UserError(f"--format: unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    if fmt == "onnx":
        import_onnx()
    rc = load_run(run_dir)
    dest = Path(out)
    _check_destination(dest)
    anchor = next(p for p in [dest.parent, *dest.parent.parents] if p.is_dir())  # where the temporary name can live
    try:
        staging = make_temp_dir(anchor, f".{dest.name}.export-")
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    try:
        built = staging / dest.name
        result = write_export(rc, fmt, built, dest, example_episode(rc))
        if check:
            result = dataclasses.replace(result, replay=replay_check(rc, load_exported(built), n_check))
        dest.parent.mkdir(parents=True, exist_ok=True)
        if dest.exists():  # an earlier export (checked above): aside first, so dest is never half old, half new
            os.replace(dest, staging / ".old")
        os.replace(built, dest)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    files = tuple(dest / f.relative_to(built) for f in result.files)
    return dataclasses.replace(result, path=dest, files=files)


def _check_destination(dest: Path) -> None:
    """Refuse, changing nothing, a destination holding something other than an earlier export."""
    if dest.suffix == ".onnx":
        raise UserError(f"--out {dest}: an export is a directory (it holds controller.onnx); give a directory name")
    if dest.exists() and not dest.is_dir():
        raise UserError(f"--out {dest}: exists and is a file; an export is a directory")
    if dest.is_dir() and any(dest.iterdir()) and not is_export(dest):
        raise UserError(f"--out {dest}: a directory that is not a neuroarm export; nothing was changed, "
                        f"choose another directory")
