"""The JAX-free protocol table (what ``neuroarm protocols`` prints) equals the protocols built from it."""

from __future__ import annotations

import dataclasses

import pytest

from neuroarm.arms import get_arm, list_arms
from neuroarm.experiments.pickplace import PIPELINES as PICKPLACE_PIPELINES
from neuroarm.experiments.protocol_table import PIPELINES, PROTOCOL_SPECS, n_weights
from neuroarm.experiments.protocols import PROTOCOLS, Protocol
from neuroarm.tasks.actions import ACTIONS
from neuroarm.tasks.inputs import BLOCKS
from neuroarm.tasks.sizes import ACTION_SIZES, BLOCK_SIZES


def test_every_protocol_is_built_from_its_table_entry():
    assert list(PROTOCOLS) == list(PROTOCOL_SPECS)
    for name, p in PROTOCOLS.items():
        assert isinstance(p, Protocol)
        spec = PROTOCOL_SPECS[name]
        assert {f.name: getattr(p, f.name) for f in dataclasses.fields(spec)} == dataclasses.asdict(spec)


@pytest.mark.parametrize("name", list(PROTOCOL_SPECS))
def test_table_network_sizes_equal_the_built_task_and_mlp(name):
    p = PROTOCOLS[name]
    mlp = p.make_mlp(p.make_task())
    assert PROTOCOL_SPECS[name].net_sizes() == tuple(mlp.sizes)
    assert n_weights(PROTOCOL_SPECS[name].net_sizes()) == mlp.n_params


def test_table_sizes_for_other_arms():
    # arm-reach runs on any arm: the JAX-free sizes follow the arm's active joints like the task's
    spec = PROTOCOL_SPECS["arm-reach"]
    for arm in list_arms():
        task = PROTOCOLS["arm-reach"].make_task(arm)
        assert spec.net_sizes(arm) == (task.obs_size, *spec.hidden, task.action_size)


def test_size_tables_cover_every_block_and_mode():
    assert set(BLOCK_SIZES) == set(BLOCKS)
    assert set(ACTION_SIZES) == set(ACTIONS)
    task = PROTOCOLS["report-obstacles"].make_task(get_arm("oscar6-wrist"))
    for name, block in BLOCKS.items():
        assert block.size is BLOCK_SIZES[name]
    assert BLOCKS["obstacle_sensors"].size(task) == 9


def test_pipelines_are_one_table():
    assert PICKPLACE_PIPELINES is PIPELINES
