"""``neuroarm arms | protocols | targets | algos``: what there is to run."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer

from neuroarm.errors import UserError


def arms(
    import_: Optional[Path] = typer.Option(None, "--import", help="URDF file: import its serial chain of revolute joints"),
    tip: Optional[str] = typer.Option(None, help="with --import: the chain's last link (default: the end of an unbranched tree)"),
    out: Optional[Path] = typer.Option(None, help="with --import: write the DH arm file (.yaml) for `evolve --arm`"),
    link_radius: float = typer.Option(0.03, min=0.0, help="with --import: metres, the radius of links without collision geometry"),
    poses: int = typer.Option(1000, min=1, help="with --import: random poses that find the link pairs always in contact"),
) -> None:
    """List arm presets with joints, limits and reach, or import a URDF chain as a DH arm (--import)."""
    from rich.console import Console
    from rich.table import Table

    console = Console(width=200)
    if import_ is not None:  # print the DH table fitted to the URDF chain and write it to --out
        from neuroarm.arms.spec import write_arm_file
        from neuroarm.arms.urdf import import_urdf
        from neuroarm.arms.urdf_collision import import_collision

        imp = import_urdf(import_, tip)
        _print_import(console, Table(title=f"{imp.arm.name}: DH table from {import_} ({imp.chain.root} -> "
                                           f"{imp.chain.tip}; metres, degrees)"), imp)
        col = import_collision(imp.arm, imp.chain, import_, link_radius, poses)
        _print_collision(console, Table(title="link capsules (metres; link k joins chain points k and k+1)"), col,
                         link_radius, poses)
        if out is not None:
            write_arm_file(col.arm, out, imp.joint_names, comment=f"DH arm imported by `neuroarm arms --import "
                           f"{import_}` (chain {imp.chain.root} -> {imp.chain.tip}); radians and metres\n"
                           + _capsule_comment(col), exclude_reasons=col.exclude_reasons)
            console.print(f"wrote {out} (use: neuroarm evolve --arm {out} ...)", highlight=False)
        return
    if tip is not None or out is not None:
        raise UserError("--tip and --out go with --import ROBOT.urdf")  # (--link-radius, --poses: defaults unused)
    from neuroarm.arms import list_arms

    table = Table(title="arm presets (angles in degrees, lengths in metres)")
    for col in ("name", "joints", "active", "limits (deg)", "reach (m)", "tool", "link radii (m)", "source"):
        table.add_column(col)
    for arm in list_arms():
        limits = " ".join(f"[{math.degrees(lo):.0f},{math.degrees(hi):.0f}]" for lo, hi in zip(arm.lower, arm.upper))
        active = "".join("1" if a else "0" for a in arm.active)
        grip = " + gripper" if arm.gripper else ""
        radii = "task's" if arm.link_radii is None else f"{min(arm.link_radii):.3f}-{max(arm.link_radii):.3f}"
        n_extra = len(arm.extra_capsules)
        radii += f" + {n_extra} extra capsule{'s' if n_extra > 1 else ''}" if n_extra else ""
        table.add_row(arm.name, f"{arm.n_joints}{grip}", active, limits, f"{arm.reach():.2f}",
                      f"frame {arm.tool_frame}", f"{radii}, {len(arm.self_exclude)} pairs excluded", arm.source)
    console.print(table)


def _print_import(console, table, imp) -> None:
    """``arms --import``: the DH rows of the imported chain in ``table``, its base and tool point,
    and how closely the DH arm reproduces the URDF's kinematics."""
    arm, deg = imp.arm, math.degrees
    for col in ("joint", "URDF joint", "d", "a", "alpha", "theta offset", "limits"):
        table.add_column(col, justify="right")
    for i, name in enumerate(imp.joint_names):
        table.add_row(str(i + 1), name, f"{arm.d[i]:.4f}", f"{arm.a[i]:.4f}", f"{deg(arm.alpha[i]):.2f}",
                      f"{deg(arm.theta_offset[i]):.2f}", f"[{deg(arm.lower[i]):.1f}, {deg(arm.upper[i]):.1f}]")
    console.print(table)
    fmt = lambda v, f=1.0: "(" + ", ".join(f"{x * f:.4f}" for x in v) + ")"  # noqa: E731
    console.print(f"base (DH frame 0): xyz {fmt(arm.base_xyz)} m, rpy {fmt(arm.base_rpy, 180 / math.pi)} deg; "
                  f"tool point {fmt(arm.tool_offset)} m in frame {arm.tool_frame}; reach {arm.reach():.3f} m")
    console.print(f"tool point vs the URDF's kinematics, 257 poses: max {imp.max_error_m:.1e} m (float64), "
                  f"{imp.max_error_f32_m:.1e} m (float32 simulator)", highlight=False)


def _print_collision(console, table, col, link_radius: float, poses: int) -> None:
    """``arms --import``: each link's capsule, the URDF links it holds, defaults, exclusions."""
    for name in ("link", "radius", "extension start", "extension end", "URDF links"):
        table.add_column(name, justify="right" if name != "URDF links" else "left")
    for k, f in enumerate(col.fits):
        r = col.arm.link_radii[k] if col.arm.link_radii else link_radius
        ext = col.arm.link_extensions[k] if col.arm.link_extensions else (0.0, 0.0)
        what = ", ".join(f.urdf_links) or "-"
        what += f" (default radius: no usable collision geometry{'; ' + f.note if f.note else ''})" if f.default \
            else (f" ({f.note})" if f.note else "")
        table.add_row(str(k), f"{r:.4f}", f"{ext[0]:.4f}", f"{ext[1]:.4f}", what)
    console.print(table)
    if col.defaulted:
        console.print(f"links {', '.join(map(str, col.defaulted))} got the default radius {link_radius} m "
                      f"(--link-radius)", highlight=False)
    console.print(f"self-collision: adjacent links never checked; excluded after {poses} random poses within the "
                  f"limits and the start pose ({len(col.exclude_reasons)} pairs):", highlight=False)
    for (i, j), why in sorted(col.exclude_reasons.items()):
        console.print(f"  [{i}, {j}] {why}", highlight=False, markup=False)


def _capsule_comment(col) -> str:
    """The header lines of the written arm file that say where each link capsule comes from."""
    if col.arm.link_radii is None:
        return ("no usable <collision> geometry: no collision.link_radii written (the task's link_radius applies); "
                "self_exclude found with the default radius")
    lines = ["collision.link_radii / link_extensions: capsules fitted around each DH link segment to the URDF's "
             "<collision> geometry (neuroarm.arms.urdf_collision):"]
    for k, f in enumerate(col.fits):
        src = "default radius (no usable geometry)" if f.default else (", ".join(f.urdf_links) or f.note)
        lines.append(f"  link {k}: {src}")
    return "\n".join(lines)


def protocols() -> None:
    """List protocols (arm, task, network, target sets)."""
    from neuroarm.experiments.protocol_table import PIPELINES, PROTOCOL_SPECS, n_weights

    for p in PROTOCOL_SPECS.values():  # the table itself (no JAX); tests check it equals the built tasks' nets
        net = p.net_sizes()
        sizes = "-".join(map(str, net))
        typer.echo(f"{p.name:24s} arm={p.arm:13s} net={sizes:9s} ({n_weights(net)} params) steps={p.n_steps:2d} "
                   f"train={p.n_train} test={p.n_test}  {p.description}")
    for name, p in PIPELINES.items():
        typer.echo(f"{name:24s} pipeline: movement={p['movement_protocol']} -> supervisor 12-20-4 (softmax)  "
                   f"{p['description']}")


def targets(
    protocol: Optional[str] = typer.Option(None, help="target family (thesis | report | report-obstacles | toy) or "
                                           "protocol name (default: thesis; arm-reach with --arm)"),
    n: int = typer.Option(1000, min=1, max=10_000_000, help="number of targets (at most 10,000,000)"),
    seed: int = typer.Option(0, min=0, help="seed of the sampler"),
    stratified: bool = typer.Option(False, help="thesis only: one uniform point in each of 50 equal-area cells"),
    arm: Optional[str] = typer.Option(None, help="arm preset or DH file (docs/arms.md) whose reach to sample, with "
                                      "arm-reach's family arm-poses: the tool points of poses drawn uniformly within "
                                      "+-60 deg of the arm's start pose on every active joint, clipped to its limits "
                                      "(default protocol with --arm: arm-reach)"),
    out: Path = typer.Option(..., help="CSV file to write (header x,y,z or x,y,z,ox,oy,oz,radius; metres); with "
                                  "--scene the scenario file (JSON lines, docs/scenes.md)"),
    overwrite: bool = typer.Option(False, help="replace --out if it exists"),
    scene: Optional[Path] = typer.Option(None, help="scene file (docs/scenes.md): write --n scenarios for --arm "
                                         "(target and obstacles each, JSON lines) instead of a CSV"),
) -> None:
    """Sample a target set as the protocol draws it and write it as CSV: with the protocol's one sphere
    per target for report-obstacles; targets only for a changing world (evaluate draws its world).
    ``--arm ARM``: targets in any arm's reach (family arm-poses, docs/protocols.md).
    ``--scene FILE --arm ARM``: scenarios of a scene (docs/scenes.md)."""
    if scene is not None:
        if protocol is not None or stratified:
            raise UserError("--scene: goes with --arm, --n, --seed and --out, not --protocol or --stratified")
        from neuroarm.scenes.command import scene_targets

        typer.echo(scene_targets(scene, arm, n, seed, out, overwrite))
        return
    import numpy as np

    from neuroarm.arms import get_arm
    from neuroarm.experiments.protocol_table import PROTOCOL_SPECS as PROTOCOLS
    from neuroarm.experiments.target_families import (ARM_TARGET_FAMILIES, TARGET_FAMILIES, THESIS_SECTOR, draw_targets,
                                                      protocol_obstacles)
    from neuroarm.tasks.targets import write_scenarios_csv, write_targets_csv

    # NumPy only (the target families' FK and sphere check equal the simulator's to the bit): no JAX
    protocol = protocol or ("arm-reach" if arm is not None else "thesis")
    proto = PROTOCOLS.get(protocol)
    family = protocol if protocol in TARGET_FAMILIES else (proto.targets if proto else protocol.split("-")[0])
    if family not in TARGET_FAMILIES and family not in ARM_TARGET_FAMILIES:
        raise UserError(f"--protocol: unknown target family {protocol!r}; choose from {', '.join(TARGET_FAMILIES)} "
                        f"or a protocol name")
    if arm is not None and family not in ARM_TARGET_FAMILIES:
        raise UserError(f"--arm: only for a protocol that samples the arm's own reach (arm-reach), not {protocol!r}")
    rng = np.random.default_rng(seed)
    if stratified:
        if family != "thesis" or n != 50:
            raise UserError("--stratified: only for --protocol thesis with --n 50 (5 rings x 10 sectors)")
        points = THESIS_SECTOR.stratified(rng)
    elif family in ARM_TARGET_FAMILIES:  # the reach space around the start pose of the protocol's (or --arm's) arm
        points = draw_targets(proto, rng, n, get_arm(arm) if arm else None)
    else:
        points = TARGET_FAMILIES[family](rng, n)
    if out.is_dir() or (out.exists() and not overwrite):
        raise UserError(f"{out}: exists; pass --overwrite to replace it" if not out.is_dir() else f"{out}: is a directory")
    obstacle_proto = proto if proto is not None else PROTOCOLS.get(family)
    if obstacle_proto is not None and obstacle_proto.world is not None:
        # a changing world's spheres (moving, several per target) do not fit the one-static-sphere CSV:
        # evaluate draws them for these targets as for the protocol's test set
        write_targets_csv(out, points)
        typer.echo(f"wrote {len(points)} targets to {out} (protocol {obstacle_proto.name!r}: `neuroarm evaluate` draws "
                   f"its {obstacle_proto.world} world for them)")
        return
    if obstacle_proto is not None and obstacle_proto.n_obstacles:
        write_scenarios_csv(out, points, protocol_obstacles(obstacle_proto, points))
    else:
        write_targets_csv(out, points)
    typer.echo(f"wrote {len(points)} targets to {out}")


def algos(n_params: int = typer.Option(387, min=1, help="problem size used to show default population sizes")) -> None:
    """List the optimizers with their default population size and parameters."""
    from neuroarm.optimizers.catalog import DEFAULTS, algo_line

    for name in sorted(DEFAULTS):  # the static table (no JAX, no evosax); a test checks it against the live registry
        typer.echo(algo_line(name, n_params))
