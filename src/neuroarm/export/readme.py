"""The README of an export: what the files are, the inputs and outputs with their units, and a worked
example in the arm's own workspace (the run's first test episode, with the distance it reaches)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

HEAD = """# neuroarm controller: {protocol} ({kind} {net}, arm {arm}, {mode} actions)

Needs Python 3 and NumPy{onnx}. Files: `controller.py` (load it; its docstring lists the methods),
{network_file}, `io.json` (every input block and action with its units, the arm's DH table, the task's
settings), `neuroarm_kit/` (neuroarm's own NumPy forward kinematics, Jacobian, action adapter, sphere
checks{safety} and task step, copied from neuroarm). Units: metres and radians, in the arm's base
frame; `q` is the full joint vector ({n_joints} joints, the controller moves joints {active}).

## Worked example: the run's first test episode

```python
import sys
import numpy as np

sys.path.insert(0, "{directory}")  # this directory
import controller

policy = controller.load("{directory}")
{inputs}
result = policy.episode(q0, target{args})
print(f"{{float(result['distance']):.6f}} m after {{int(result['steps'])}} steps")  # prints {distance:.6f} m after {steps} steps
```

On a robot, one step at a time (read `q`{read} from your sensors, command the returned angles):

```python
q = q0
for _ in range(policy.n_steps):
    action = policy.act(policy.observe(q, target{obs_args}))
{stop}    q = policy.step(q, action, target{step_args})  # adapter, clip, {filter}joint limits
```
{moving}{scene}
## Inputs (`policy.observe`, {n_obs} numbers)

| block | size | units | read as |
|---|---|---|---|
{obs_rows}

## Outputs (`policy.act`, {n_act} numbers)

| entry | size | units | meaning |
|---|---|---|---|
{act_rows}
"""


def _array(value) -> str:
    """A NumPy literal that reads back as the same float32 numbers (the float64 repr of each)."""
    arr = np.asarray(value)
    if arr.dtype == bool:
        return f"np.array({arr.tolist()})"
    return f"np.array({np.asarray(arr, np.float32).astype(np.float64).tolist()}, np.float32)"


def _inputs(example: dict) -> tuple[str, str]:
    lines = [f"q0 = {_array(example['q0'][0])}  # start pose, rad",
             f"target = {_array(example['target'][0])}  # m"]
    args = ""
    named = [("obstacles", "spheres: x, y, z, radius, m"), ("velocity", "each sphere's displacement per step, m"),
             ("path", "the target at each step, m"), ("free", "False: a locked joint")]
    for key, comment in named:
        if example.get(key) is not None:
            lines.append(f"{key} = {_array(example[key][0])}  # {comment}")
            args += f", {key}={key}"
    if example.get("scene_rows") is not None:  # the primitives, as a scenario file row's "obstacles"
        lines.append(f"scene = {json.dumps(example['scene_rows'][0])}  # primitives, m (io.json \"scene\")")
        args += ", scene=scene"
    return "\n".join(lines), args


SCENE = """
## The scene (io.json `scene`)

Every method takes `scene=`: the episode's primitives, a list of dicts as a scenario file row's
`obstacles` (`neuroarm targets --scene`), metres in the arm's base frame: {kinds}. At most
{slots} of them. A collision (with a primitive{floor}{self}) ends the episode; `episode()` returns its
`hit_kind` (1 obstacle, 2 floor, 3 self; 0 none).
"""


def _scene_text(layout: dict) -> str:
    sc = layout.get("scene")
    if not sc:
        return ""
    kinds = "; ".join(f"`{k}` ({', '.join(p)})" for k, p in sc["parameters"].items()) or "none"
    slots = ", ".join(f"{n} {k}" for k, n in sc["slots"].items()) or "no primitives"
    return SCENE.format(kinds=kinds, slots=slots, floor=f", the floor z = {sc['floor_z_m']} m" if sc["floor_z_m"] is not None
                        else "", self=", the arm's other links" if sc["self_collision"] else "")


def readme(layout: dict, directory: Path, policy, example: dict | None) -> str:
    """The README text of an export at ``directory`` (``policy``: its loaded controller)."""
    task = layout["task"]
    net = layout["network"]
    inputs, args = _inputs(example)
    one = {k: None if v is None or isinstance(v, dict) else v[0] for k, v in example.items()}
    scene = {} if one.get("scene_rows") is None else {"scene": one["scene_rows"]}
    result = policy.episode(one["q0"], one["target"], one["obstacles"], one["velocity"], one["path"], one["free"], **scene)
    has_obstacles = example.get("obstacles") is not None
    extra = ", scene=scene" if scene else ""
    moving = example.get("velocity") is not None or example.get("path") is not None
    stop = "" if task["mode"] == "absolute" or task["run_full"] else \
        "    if action[-1] > policy.stop_threshold:  # the stop value: done\n        break\n"
    return HEAD.format(
        protocol=layout["protocol"], kind=layout["kind"].upper(), arm=layout["arm"], mode=layout["mode"],
        net="-".join(map(str, net["sizes"])) if layout["kind"] == "mlp" else f"genome, {net['max_nodes']} node slots",
        onnx=" with onnxruntime" if layout["format"] == "onnx" else "",
        network_file="`controller.onnx` (the network and its action map)" if layout["format"] == "onnx"
        else "`weights.npz` (the network's arrays)",
        safety=", safety filter" if layout["safety_filter"] else "", n_joints=len(layout["start_pose_rad"]),
        active=", ".join(map(str, layout["active_joints"])), directory=directory.as_posix(), inputs=inputs, args=args,
        distance=float(result["distance"]), steps=int(result["steps"]),
        read=", the target and the spheres" if has_obstacles else ", the target and the scene" if scene else " and the target",
        obs_args=(", obstacles" if has_obstacles else "") + extra, step_args=(", obstacles" if has_obstacles else "") + extra,
        scene=_scene_text(layout),
        stop=stop, filter="safety filter, " if layout["safety_filter"] else "",
        moving="\nIn a changing world (moving spheres, a moving target) the one-step loop needs the world's "
               "state: use `state = policy.reset(...)` and `state = policy.step_state(state, action)`.\n"
        if moving else "",
        n_obs=layout["observation_size"], n_act=layout["action_size"],
        obs_rows="\n".join(f"| {b['block']} | {b['size']} | {b['units']} | {b['source']}"
                           + ("" if b["divide_by"] == 1.0 else f" / {b['divide_by']}") + " |"
                           for b in layout["observation"]),
        act_rows="\n".join(f"| {a['name']} | {a['size']} | {a['units']} | {a['meaning']} |" for a in layout["action"]))
