"""The NumPy target families draw exactly the sets the JAX simulator's kinematics draw.

The reference runs the same family code with the simulator's FK and sphere check swapped in
(``neuroarm.arms.kinematics``, ``neuroarm.tasks.obstacles``): every protocol's training and test
targets and obstacles must be equal to the bit, so no recorded figure can move.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm, kinematics
from neuroarm.experiments import target_families
from neuroarm.experiments.protocols import PROTOCOLS, TEST_SEED
from neuroarm.tasks import obstacles


@pytest.fixture
def jax_fk(monkeypatch):
    """The family code on the simulator's kinematics and collision check (the code before the NumPy twins)."""
    def chain_points(arm, q):
        return np.asarray(kinematics.chain_points(arm, jnp.asarray(q)))

    monkeypatch.setattr(target_families, "frames", lambda arm, q, upto=None: np.asarray(kinematics.frames(arm, q, upto)))
    monkeypatch.setattr(target_families, "tool_position", lambda arm, q: np.asarray(kinematics.tool_position(arm, q)))
    monkeypatch.setattr(target_families, "chain_points", chain_points)
    monkeypatch.setattr(target_families, "collides", lambda p, o, r: np.asarray(obstacles.collides(p, o, r)))


def sets(name: str) -> list[np.ndarray]:
    p = PROTOCOLS[name]
    train, test = p.train_targets(), p.test_targets()
    out = [train, test]
    if p.n_obstacles and p.world is None:
        out += [p.obstacles_for(train), p.obstacles_for(test)]
    return out


# one protocol per family; a scene protocol's scenarios come from its scene (tests/experiments/test_scene_reach.py)
FAMILIES = {p.targets: name for name, p in reversed(PROTOCOLS.items()) if p.targets != "scene"}


@pytest.mark.parametrize("name", sorted(FAMILIES.values()))
def test_every_family_draws_the_simulators_sets(name, jax_fk, monkeypatch):
    reference = sets(name)
    monkeypatch.undo()
    ours = sets(name)
    for a, b in zip(ours, reference):
        assert a.dtype == b.dtype and np.array_equal(a, b)


def test_arm_poses_on_every_arm_draw_the_simulators_targets(jax_fk, monkeypatch):
    arms = [get_arm(n) for n in ("ur5", "puma560", "thesis6", "oscar6-wrist", "planar2")]
    p = PROTOCOLS["arm-reach"]
    reference = [p.draw_targets(np.random.default_rng(TEST_SEED), 500, arm) for arm in arms]
    monkeypatch.undo()
    for arm, ref in zip(arms, reference):
        assert np.array_equal(p.draw_targets(np.random.default_rng(TEST_SEED), 500, arm), ref), arm.name
