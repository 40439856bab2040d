"""Hash the compiled rollout of each protocol, names and source locations stripped (issue 16).

Two trees whose hashes agree run the same XLA program, so their speed and their numbers are the
same by construction. Compare a tree with an older checkout (``git worktree add /tmp/old REV``):

    PYTHONPATH=/tmp/old/src python tests/data/program_hashes.py > old.txt
    python tests/data/program_hashes.py > new.txt && diff old.txt new.txt

Instruction names follow the Python functions that traced them (a renamed function renames its
ops), so they are replaced by their position before hashing.
"""

from __future__ import annotations

import hashlib
import re
import sys

import jax.numpy as jnp

from neuroarm.evaluate.rollout import rollout
from neuroarm.experiments.protocols import PROTOCOLS, TRAIN_SEED


def program_text(name: str, n_targets: int = 64, popsize: int = 19) -> str:
    p = PROTOCOLS[name]
    task = p.make_task()
    mlp = p.make_mlp(task)
    pts = p.train_targets()[:n_targets]
    world_obstacles, world = p.world_for(pts, TRAIN_SEED + 2)
    obstacles = world_obstacles if world_obstacles is not None else p.obstacles_for(pts)
    starts = p.starts_for(pts, TRAIN_SEED + 1)
    args = (task, mlp, jnp.zeros((popsize, mlp.n_params)), jnp.asarray(pts, jnp.float32),
            None if obstacles is None else jnp.asarray(obstacles, jnp.float32),
            None if starts is None else jnp.asarray(starts, jnp.float32), world, p.noise_key("train"))
    txt = rollout.lower(*args).compile().as_text()
    txt = re.sub(r", metadata=\{[^}]*\}", "", txt)
    txt = re.sub(r",? ?stack_frame_id=[0-9]+", "", txt)
    lines = [line for line in txt.splitlines() if re.match(r"^(HloModule|ENTRY|%|  |[a-z_].*\{$|\})", line)
             and not re.match(r"^\s*[0-9]+ [\"{]", line)]
    body = "\n".join(lines)
    names = {}
    return re.sub(r"%[A-Za-z_][\w.-]*", lambda m: names.setdefault(m.group(0), f"%v{len(names)}"), body)


def main(argv: list[str]) -> None:
    for name in argv or sorted(PROTOCOLS):
        text = program_text(name)
        print(name, hashlib.sha1(text.encode()).hexdigest()[:12], len(text.splitlines()), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
