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

from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.export.layout import ExportResult, load_run
from neuroarm.export.numpy_export import export_numpy
from neuroarm.export.onnx_export import export_onnx

__all__ = ["FORMATS", "ExportResult", "export_run"]

FORMATS = ("numpy", "onnx")


def export_run(run_dir: str | Path, fmt: str, out: str | Path) -> ExportResult:
    """Export the controller of ``run_dir`` as ``fmt`` to ``out``; returns files, bytes, microseconds per step."""
    if fmt not in FORMATS:
        raise UserError(f"--format: unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    rc = load_run(run_dir)
    if fmt == "numpy":
        return export_numpy(rc, Path(out))
    return export_onnx(rc, Path(out))
