"""The ``neuroarm_kit`` package of an export: neuroarm's own NumPy modules, copied, not rewritten.

An exported controller steps the arm with the simulator's maths: the DH walk and its float32
sin/cos (:mod:`neuroarm.arms.dh_chain`, :mod:`neuroarm.arms.numpy_fk`, bit-equal to the JAX FK),
the Jacobians by JAX's own tangent rules (:mod:`neuroarm.arms.numpy_dual`,
:mod:`neuroarm.arms.numpy_jacobian`), the sphere checks and the clearance gradient (:mod:`neuroarm.tasks.spheres_numpy`), the action adapters and the task step with its
safety filter (:mod:`neuroarm.tasks.actions_numpy`, :mod:`neuroarm.tasks.reach_numpy`) and the
networks' forward passes (:mod:`neuroarm.controllers.numpy_nets`). :data:`MODULES` lists them;
each file is copied with its ``from neuroarm.<package>.<module> import`` lines turned into
relative imports, and refused if it imports anything but NumPy, the standard library and its
siblings. ``spec.py`` holds the arm and task classes that read ``io.json``
(:mod:`neuroarm.export.kit_spec`) plus :func:`neuroarm.arms.spec.rpy_matrix`.

A scene (issue 17: primitives, the floor, self-collision) steps with the NumPy twins of the
simulator's geometry and scene (:mod:`neuroarm.geometry.numpy_primitives`,
:mod:`neuroarm.tasks.scene_numpy`). Extension point: a new task field needs its twin here; add the
module to :data:`MODULES`, a source to ``reach_numpy.SOURCES`` for any block that reads it, and the
field to :data:`neuroarm.export.layout.TWIN_FIELDS`.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import sys
from pathlib import Path

from neuroarm.arms import spec as arm_spec
from neuroarm.export import kit_spec

PACKAGE = "neuroarm_kit"
MODULES = ("neuroarm.arms.dh_chain", "neuroarm.arms.numpy_fk", "neuroarm.arms.numpy_dual", "neuroarm.arms.numpy_jacobian",
           "neuroarm.tasks.spheres_numpy", "neuroarm.geometry.numpy_primitives", "neuroarm.tasks.scene_numpy",
           "neuroarm.tasks.actions_numpy", "neuroarm.tasks.reach_numpy",
           "neuroarm.controllers.numpy_nets")
_IMPORT = re.compile(r"^from neuroarm\.(?:\w+\.)*(\w+) import", re.MULTILINE)

INIT = '''"""neuroarm's NumPy kinematics, task step and networks, copied from neuroarm for this export."""

from . import numpy_fk, numpy_jacobian, numpy_nets, reach_numpy, spec  # noqa: F401


def settings(layout: dict):
    """The arm and task of an export's ``io.json``, as the copied modules read them."""
    return spec.Task(spec.Arm(layout["arm_model"]), layout["task"])
'''


def _relative(source: str) -> str:
    return _IMPORT.sub(lambda m: f"from .{'spec' if m.group(1) == 'kit_spec' else m.group(1)} import", source)


def _check_imports(name: str, source: str) -> None:
    allowed = set(sys.stdlib_module_names) | {"numpy"}
    for node in ast.walk(ast.parse(source)):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
        bad = [n for n in names if n.partition(".")[0] not in allowed]
        if bad:
            raise RuntimeError(f"{name}: the export cannot carry a module importing {bad[0]}")


def kit_files() -> dict[str, bytes]:
    """``{relative path: bytes}`` of the kit package."""
    files = {f"{PACKAGE}/__init__.py": INIT}
    for name in MODULES:
        files[f"{PACKAGE}/{name.rpartition('.')[2]}.py"] = _relative(inspect.getsource(importlib.import_module(name)))
    spec = inspect.getsource(kit_spec).rstrip("\n")
    files[f"{PACKAGE}/spec.py"] = f"{spec}\n\n\nimport numpy as np  # noqa: E402\n\n\n{inspect.getsource(arm_spec.rpy_matrix)}"
    for path, text in files.items():
        _check_imports(path, text)
    return {path: text.encode() for path, text in files.items()}


def write_kit(directory: Path, write) -> list[Path]:
    """Write the kit under ``directory`` with ``write(path, bytes)``; returns the paths."""
    (directory / PACKAGE).mkdir(parents=True, exist_ok=True)
    out = []
    for rel, data in kit_files().items():
        write(directory / rel, data)
        out.append(directory / rel)
    return out
