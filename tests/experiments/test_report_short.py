"""The short faithful report protocols (issue 20): the wide protocols' task on targets near the
start, calibrated on the potential field's path (report Table 3.2: 31.04 cm)."""

import dataclasses

import jax.numpy as jnp
import numpy as np

from neuroarm.arms import get_arm, tool_position
from neuroarm.baselines.controllers import PotentialField
from neuroarm.evaluate import episode_metrics, rollout_policy
from neuroarm.experiments.protocols import (
    REPORT_OBSTACLES_SHORT_BAND, REPORT_SHORT_BAND, REPORT_START, get_protocol,
)
from neuroarm.tasks.obstacles import collides
from neuroarm.arms.kinematics import chain_points_jf

REPORT_PF_PATH_M = 0.3104  # report Table 3.2, potential field


def _start_tool() -> np.ndarray:
    return np.asarray(tool_position(get_arm("oscar6-wrist"), np.asarray(REPORT_START, np.float32)[None])[0], np.float64)


def test_short_protocols_change_only_the_targets():
    for wide, short in (("report-reach", "report-reach-short"), ("report-obstacles", "report-obstacles-short")):
        a, b = dataclasses.asdict(get_protocol(wide)), dataclasses.asdict(get_protocol(short))
        changed = {k for k in a if a[k] != b[k]}
        assert changed == {"name", "description", "targets"}, changed


def test_short_targets_lie_in_their_band_of_the_report_reach_space():
    tool = _start_tool()
    for name, band in (("report-reach-short", REPORT_SHORT_BAND), ("report-obstacles-short", REPORT_OBSTACLES_SHORT_BAND)):
        p = get_protocol(name)
        for t in (p.train_targets(), p.test_targets()):
            d = np.linalg.norm(t - tool, axis=1)
            assert band[0] <= d.min() and d.max() <= band[1], name
            # in front of the base (the 180 deg sweep), distinct draws
            assert (t[:, 0] > 0).all() and len(np.unique(t, axis=0)) == len(t)


def test_short_obstacles_clear_the_start_pose():
    p = get_protocol("report-obstacles-short")
    t = p.train_targets()
    obs = p.obstacles_for(t)  # (E, 1, 4)
    np.testing.assert_allclose(obs[:, 0, :3], 0.5 * (_start_tool() + t), atol=1e-6)
    arm = get_arm("oscar6-wrist")
    pts = chain_points_jf(arm, np.asarray(REPORT_START, np.float32)[:, None])
    hit = collides(np.broadcast_to(np.asarray(pts), pts.shape[:2] + (len(t),)),
                   np.transpose(obs, (1, 2, 0)).astype(np.float32), 0.03)
    assert not np.asarray(hit).any()


def test_the_potential_fields_path_is_the_calibration():
    """The band was chosen so that the potential field's mean path on the 168 training targets is
    the report's 31.04 cm within 10 % (docs/protocols.md); a change of task or baseline shows here."""
    p = get_protocol("report-reach-short")
    t = p.train_targets()
    assert len(t) == 168
    ep, _, _ = rollout_policy(p.make_task(), PotentialField(), jnp.asarray(t, jnp.float32), None)
    path = float(episode_metrics(ep)["mean_path_length_m"])
    assert abs(path - REPORT_PF_PATH_M) <= 0.10 * REPORT_PF_PATH_M, path
