"""TensorBoard event files of a run, read back with TensorBoard's own reader (EventAccumulator)."""

import json
import time

import numpy as np
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from neuroarm.experiments.tblog import EventLog


def scalars(path) -> dict[str, list[tuple[int, float]]]:
    acc = EventAccumulator(str(path))
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def test_a_run_writes_the_scalars_of_metrics_jsonl(toy_run):
    lines = [json.loads(x) for x in (toy_run / "metrics.jsonl").read_text().splitlines()]
    assert list(toy_run.glob("events.out.tfevents.*")), "no event file beside metrics.jsonl"
    got = scalars(toy_run)
    assert {"best", "best_so_far", "mean", "step_size", "evals_per_second"} <= set(got)
    steps = [ln["generation"] for ln in lines]
    for tag, key in (("best", "best"), ("mean", "mean"), ("best_so_far", "best_so_far"), ("step_size", "step")):
        assert [s for s, _ in got[tag]] == steps
        np.testing.assert_allclose([v for _, v in got[tag]], [ln[key] for ln in lines], rtol=1e-6)  # float32 in the file
    rate = dict(got["evals_per_second"])
    for a, b in zip(lines, lines[1:]):
        if b["wall_s"] > a["wall_s"]:
            np.testing.assert_allclose(rate[b["generation"]], (b["evals"] - a["evals"]) / (b["wall_s"] - a["wall_s"]),
                                       rtol=1e-5)


def test_species_count_and_step_size_tags():
    log = EventLog.__new__(EventLog)
    log.prev = None
    assert log.scalars({"generation": 1, "evals": 150, "wall_s": 2.0, "best": 0.5, "mean": 0.7, "n_species": 4.0}) == \
        {"best": 0.5, "mean": 0.7, "n_species": 4.0}
    assert log.scalars({"generation": 2, "evals": 300, "wall_s": 3.5, "best": 0.4, "mean": 0.6, "sigma": 0.2}) == \
        {"best": 0.4, "mean": 0.6, "step_size": 0.2, "evals_per_second": 100.0}


def test_resume_drops_the_events_past_the_checkpoint(tmp_path):
    """A run killed after generation 10 but checkpointed at 6 resumes at 7: TensorBoard shows the
    resumed values for 7.. and not the dead process's."""
    with EventLog(tmp_path) as log:
        for g in range(1, 11):
            log.write({"generation": g, "evals": 10 * g, "wall_s": float(g), "best": 1.0, "mean": 1.0})
    time.sleep(1.1)  # event file names carry the second they were opened: the resumed file sorts after
    with EventLog(tmp_path, generation=6) as log:
        for g in range(7, 9):
            log.write({"generation": g, "evals": 10 * g, "wall_s": float(g), "best": 2.0, "mean": 2.0})
    assert scalars(tmp_path)["best"] == [(g, 1.0) for g in range(1, 7)] + [(7, 2.0), (8, 2.0)]


def test_events_follow_a_renamed_run_directory(tmp_path):
    """--overwrite renames the new run's directory at its first checkpoint while the loop writes on."""
    new, final = tmp_path / ".run.new-x", tmp_path / "run"
    new.mkdir()
    with EventLog(new) as log:
        log.write({"generation": 1, "evals": 10, "wall_s": 1.0, "best": 1.0, "mean": 1.0})
        log.flush()
        new.rename(final)
        log.write({"generation": 2, "evals": 20, "wall_s": 2.0, "best": 0.5, "mean": 1.0})
    assert scalars(final)["best"] == [(1, 1.0), (2, 0.5)]
