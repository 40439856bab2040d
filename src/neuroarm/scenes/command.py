"""``neuroarm targets --scene FILE --arm ARM``: draw scenarios of a scene and write their file."""

from __future__ import annotations

from pathlib import Path

from neuroarm.arms import get_arm
from neuroarm.errors import UserError
from neuroarm.scenes.generate import drawn_header, generate_scenarios
from neuroarm.scenes.scenarios import is_scenario_file, write_scenarios
from neuroarm.scenes.schema import read_scene


def scene_targets(scene_path: Path, arm_name: str | None, n: int, seed: int, out: Path, overwrite: bool) -> str:
    """Generate ``n`` scenarios of the scene file for the arm (preset or DH file) from ``seed``,
    write them to ``out`` (a scenario file, docs/scenes.md) and return the line to print.

    ``--overwrite`` replaces only a scenario file (one neuroarm wrote), never another file."""
    if arm_name is None:
        raise UserError("--arm: required with --scene (the arm whose start pose, reach and links the scenarios are for)")
    if out.is_dir():
        raise UserError(f"--out {out}: is a directory")
    if out.exists() and not overwrite:
        raise UserError(f"--out {out}: exists; pass --overwrite to replace it")
    if out.exists() and not is_scenario_file(out):
        raise UserError(f"--out {out}: exists and is not a scenario file; --overwrite replaces only a file that "
                        f"`neuroarm targets --scene` wrote")
    if not out.parent.is_dir():
        raise UserError(f"--out {out}: no such directory {out.parent}")
    scene = read_scene(scene_path)
    arm = get_arm(arm_name)
    scenarios, draws = generate_scenarios(scene, arm, n, seed)
    write_scenarios(out, drawn_header(scene, arm, seed), scenarios)
    return (f"wrote {n} scenarios of scene {scene.name!r} for arm {arm.name!r} to {out} "
            f"({draws} draws, {draws - n} rejected: start pose hit, target inside a primitive or no collision-free IK pose)")
