"""ONNX export of an MLP controller, built node by node with ``onnx.helper`` and checked with onnxruntime.

Graph: ``observation`` (batch, n_in) -> [MatMul W_k, Add b_k, Relu] per hidden layer -> MatMul,
Add, Sigmoid -> Mul scale, Add offset -> ``action`` (batch, n_out), in the task's units (see the
model's ``neuroarm_io`` metadata, the same layout as the NumPy export's ``io.json``).
Opset 13 and IR version 7 keep the file loadable by older runtimes on small computers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from neuroarm.errors import UserError
from neuroarm.export.layout import ExportResult, RunController, action_affine, check_and_time, io_layout, write_file

OPSET, IR_VERSION = 13, 7


def _import_onnx():
    try:
        import onnx
        import onnxruntime
    except ImportError:
        raise UserError("--format onnx needs the onnx and onnxruntime packages: pip install 'neuroarm[envs]'") from None
    return onnx, onnxruntime


def build_model(rc: RunController):
    """The ``onnx.ModelProto`` of the run's MLP and output map."""
    onnx, _ = _import_onnx()
    from onnx import TensorProto, helper, numpy_helper

    layers = rc.layers()
    inits, nodes, h = [], [], "observation"
    for k, (w, b) in enumerate(layers):
        inits += [numpy_helper.from_array(w, f"W{k}"), numpy_helper.from_array(b, f"b{k}")]
        act = "Relu" if k < len(layers) - 1 else "Sigmoid"
        nodes += [helper.make_node("MatMul", [h, f"W{k}"], [f"z{k}"]),
                  helper.make_node("Add", [f"z{k}", f"b{k}"], [f"a{k}"]),
                  helper.make_node(act, [f"a{k}"], [f"h{k}"])]
        h = f"h{k}"
    scale, offset = action_affine(rc.task)
    inits += [numpy_helper.from_array(scale, "scale"), numpy_helper.from_array(offset, "offset")]
    nodes += [helper.make_node("Mul", [h, "scale"], ["scaled"]),  # action = offset + scale * y
              helper.make_node("Add", ["scaled", "offset"], ["action"])]
    graph = helper.make_graph(
        nodes, "neuroarm_mlp",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", rc.task.obs_size])],
        [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["batch", rc.task.action_size])],
        initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="neuroarm",
                              doc_string="neuroarm MLP controller; I/O layout and units in metadata 'neuroarm_io'")
    model.ir_version = IR_VERSION
    helper.set_model_props(model, {"neuroarm_io": json.dumps(io_layout(rc))})
    onnx.checker.check_model(model)
    return model


def onnx_path(out: Path) -> Path:
    """The model file of ``--out``: ``out`` itself if it ends in ``.onnx``, else ``out/controller.onnx``."""
    return out if out.suffix == ".onnx" else out / "controller.onnx"


def is_neuroarm_model(path: Path) -> bool:
    """Whether the file ``path`` is an ONNX model neuroarm wrote (its producer name; protobuf holds no code)."""
    onnx, _ = _import_onnx()
    try:
        return onnx.load(str(path), load_external_data=False).producer_name == "neuroarm"
    except Exception:  # noqa: BLE001 - any file that does not parse as a model is not ours
        return False


def export_onnx(rc: RunController, path: Path) -> ExportResult:
    """Write the model file ``path`` and check it with onnxruntime."""
    _, ort = _import_onnx()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_file(path, build_model(rc).SerializeToString())
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1  # one control loop on one core: threads only add latency here
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    act = lambda obs: session.run(["action"], {"observation": np.asarray(obs, np.float32)})[0]
    return check_and_time("onnx", path, [path], rc, act)
