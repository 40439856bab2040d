"""NumPy export: a directory with ``controller.py`` (NumPy + standard library only), ``weights.npz``,
``io.json`` and a README with an example control loop."""

from __future__ import annotations

import importlib.util
import io
import json
import string
from pathlib import Path

import numpy as np

from neuroarm.export.layout import ExportResult, RunController, check_and_time, io_layout, write_file

STANDALONE = Path(__file__).with_name("standalone.py")
FILES = ("controller.py", "weights.npz", "io.json", "README.md")  # what an export directory holds

README = string.Template('''# neuroarm controller: $protocol ($sizes MLP, arm $arm)

Needs only Python 3 and NumPy. `io.json` lists the observation blocks and action entries with
their units (metres, radians); `controller.py` documents the network and the action map.

```python
import numpy as np
import controller  # this directory on sys.path

policy = controller.load("$directory")
lower, upper = np.array(policy.layout["joint_lower_rad"]), np.array(policy.layout["joint_upper_rad"])
joints = np.array(policy.layout["start_pose_rad"])[np.array(policy.layout["active_joints"]) - 1]
target = np.array([0.35, 0.10, 0.0])  # metres, in the arm's base frame
for step in range(policy.layout["n_steps"]):
    tool = read_tool_position()  # yours: the tool point in metres (sensors, or forward kinematics)
    action = policy.act(policy.observe(joints=joints, target=target, tool=tool))
$loop_body
    send_joint_angles(joints)  # yours: command the robot (radians)
```

`policy.observation_size` = $n_obs, `policy.action_size` = $n_act; `act` also takes a batch (B, $n_obs).
''')

_DELTA_BODY = '''    if action[-1] > policy.stop_threshold:  # the stop value: done, this step's deltas are not applied
        break
    joints = np.clip(joints + action[:-1], lower, upper)  # deltas in radians'''
_ABSOLUTE_BODY = '''    joints = action  # joint angles in radians, already within the limits'''


def _npz_bytes(layers) -> bytes:
    arrays = {}
    for k, (w, b) in enumerate(layers):
        arrays[f"W{k}"], arrays[f"b{k}"] = w, b
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _readme(layout: dict, directory: Path) -> str:
    return README.substitute(
        protocol=layout["protocol"], sizes="-".join(map(str, layout["network"]["sizes"])), arm=layout["arm"],
        directory=directory.as_posix(), n_obs=layout["observation_size"], n_act=layout["action_size"],
        loop_body=_ABSOLUTE_BODY if layout["mode"] == "absolute" else _DELTA_BODY)


def load_exported(directory: Path):
    """Import the exported ``controller.py`` from ``directory`` (not the package copy) and ``load`` it."""
    spec = importlib.util.spec_from_file_location(f"neuroarm_export_{abs(hash(str(directory)))}", directory / "controller.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.load(directory)


def export_numpy(rc: RunController, out: Path, final: Path | None = None) -> ExportResult:
    """Write the directory ``out`` and check the written code against our actions (``final``: where
    the directory will be moved once checked, named in its README; default ``out``)."""
    out.mkdir(parents=True, exist_ok=True)
    layout = io_layout(rc)
    files = [out / name for name in FILES[:3]]
    write_file(files[0], STANDALONE.read_bytes())
    write_file(files[1], _npz_bytes(rc.layers()))
    write_file(files[2], (json.dumps(layout, indent=2) + "\n").encode())
    write_file(out / FILES[3], _readme(layout, final or out).encode())
    return check_and_time("numpy", out, files, rc, load_exported(out).act)
