"""The task a run saves is the task it rebuilds: every field, every protocol (issue 16)."""

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.experiments.controller_io import save_controller
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.experiments.protocols import PROTOCOLS
from neuroarm.tasks import ReachTask
from neuroarm.tasks.serialize import task_from_dict, task_to_dict


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_every_protocol_task_survives_controller_json(tmp_path, name):
    protocol = PROTOCOLS[name]
    task = protocol.make_task()
    mlp = protocol.make_mlp(task)
    save_controller(tmp_path, SimpleNamespace(mlp=mlp, task=task, protocol=protocol, arm=task.arm),
                    np.zeros(mlp.n_params, np.float32))
    _, rebuilt, net, _ = controller_from_run(tmp_path)
    assert rebuilt == task and net.sizes == mlp.sizes


def test_fields_no_protocol_changes_round_trip_too():
    """The numbers no protocol sets (and which earlier files never held) survive a JSON round trip."""
    arm = get_arm("oscar6-wrist")
    task = ReachTask(arm, n_steps=7, inputs=("joints", "obstacle_sensors"), start=tuple(arm.fixed), stop_threshold=0.3,
                     n_obstacles=2, link_radius=0.045, sensor_range=0.2, sensor_points=(2, -1), collision_substeps=5,
                     locked=(1,))
    assert task_from_dict(arm, json.loads(json.dumps(task_to_dict(task)))) == task
    assert {f.name for f in dataclasses.fields(ReachTask)} - {"arm"} == set(task_to_dict(task))


def test_an_unknown_task_field_is_named():
    with pytest.raises(ValueError, match="unknown task field.*'reward'"):
        task_from_dict(get_arm("planar2"), {"n_steps": 3, "reward": 1.0})
