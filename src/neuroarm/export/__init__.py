"""``neuroarm export RUN --format numpy|onnx --out PATH``: a run's controller outside neuroarm (issue 8 part 4).

``numpy``: a directory with ``controller.py`` (imports only NumPy and the standard library),
``weights.npz``, ``io.json`` (layout and units) and a README example loop; ``controller.load(dir)``
returns an object with ``observation_size``, ``action_size`` and ``act(observation) -> action``.
``onnx``: one ``.onnx`` model (MatMul/Add/Relu/Sigmoid and the output scaling), run by onnxruntime.

Actions are in the task's physical units: for multi-step reaching, the active joints' changes in
radians (within +-5 deg) then the stop value in (0, 1). Each export is checked against neuroarm's
own actions on 1000 random observations (max difference <= 1e-5) and timed per control step.
MLP controllers only; NEAT controllers are not supported yet.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.experiments.claim import make_temp_dir
from neuroarm.export.layout import ExportResult, load_run
from neuroarm.export.numpy_export import FILES, export_numpy
from neuroarm.export.onnx_export import export_onnx, is_neuroarm_model, onnx_path

__all__ = ["FORMATS", "ExportResult", "export_run"]

FORMATS = ("numpy", "onnx")


def export_run(run_dir: str | Path, fmt: str, out: str | Path) -> ExportResult:
    """Export the controller of ``run_dir`` as ``fmt`` to ``out``; returns files, bytes, microseconds per step.

    The export is written under a temporary name beside ``out`` and moved into place only once its
    check passed: a failing export leaves nothing at ``out``. An earlier export there is replaced;
    anything else at ``out`` is refused untouched."""
    if fmt not in FORMATS:
        raise UserError(f"--format: unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    rc = load_run(run_dir)
    out = Path(out)
    dest = out if fmt == "numpy" else onnx_path(out)
    _check_destination(out, dest, fmt)
    anchor = next(p for p in [dest.parent, *dest.parent.parents] if p.is_dir())  # where the temporary name can live
    try:
        staging = make_temp_dir(anchor, f".{dest.name}.export-")
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    try:
        built = staging / dest.name
        result = export_numpy(rc, built, dest) if fmt == "numpy" else export_onnx(rc, built)
        dest.parent.mkdir(parents=True, exist_ok=True)
        if dest.exists():  # an earlier export (checked above): aside first, so dest is never half old, half new
            os.replace(dest, staging / ".old")
        os.replace(built, dest)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    files = tuple(dest / f.name if fmt == "numpy" else dest for f in result.files)
    return dataclasses.replace(result, path=dest, files=files)


def _check_destination(out: Path, dest: Path, fmt: str) -> None:
    """Refuse, changing nothing, a destination holding something other than an earlier export."""
    if fmt == "numpy":
        if dest.exists() and not dest.is_dir():
            raise UserError(f"--out {out}: exists and is a file; a numpy export is a directory")
        if dest.is_dir() and any(dest.iterdir()):
            names = {p.name for p in dest.iterdir()}
            if not ({"io.json", "controller.py"} <= names <= set(FILES)):
                raise UserError(f"--out {out}: a directory that is not a neuroarm export; nothing was changed, "
                                f"choose another directory")
        return
    if out.exists() and not out.is_dir() and out.suffix != ".onnx":
        raise UserError(f"--out {out}: exists and is a file; give a .onnx file name or a directory")
    if dest.is_dir():
        raise UserError(f"--out {out}: {dest} is a directory; give a .onnx file name")
    if dest.exists() and not is_neuroarm_model(dest):
        raise UserError(f"--out {out}: {dest} exists and is not a model neuroarm exported; nothing was changed")
