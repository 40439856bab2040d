"""TensorBoard event files beside ``metrics.jsonl``: ``tensorboard --logdir runs`` shows every run.

One scalar per generation (the event's step) and tag, from the same line ``metrics.jsonl`` gets:
``best`` (cost of the generation's best), ``best_so_far``, ``mean`` (mean cost of the
population), ``step_size`` (CMA-ES's sigma or the strategy's step size; absent for NEAT),
``n_species`` (NEAT), ``evals_per_second`` (evaluations over wall time since the previous line).
Written with the ``tensorboard`` package's record writer and summary protobufs (no TensorFlow,
no torch) through a file handle held open, not tensorboard's ``EventFileWriter``: that one reopens
the file by name for every write, and an ``--overwrite`` run renames its directory at its first
checkpoint while the loop writes on. A resumed run starts with a ``SessionLog.START`` event at its first new generation,
which makes TensorBoard's reader drop the events the killed run wrote after its checkpoint
(``EventAccumulator``'s purge of orphaned data), as ``metrics.jsonl`` is truncated there.
"""

from __future__ import annotations

import itertools
import os
import socket
import time
from pathlib import Path

from tensorboard.compat.proto import event_pb2, summary_pb2
from tensorboard.summary.writer.record_writer import RecordWriter

TAGS = {"best": "best", "best_so_far": "best_so_far", "mean": "mean", "n_species": "n_species"}
STEP_KEYS = ("step", "sigma")  # the first present is the step size
_FILE_IDS = itertools.count()


def event_file_name() -> str:
    """TensorBoard's event file name (its reader takes files with "tfevents" in the name, in name order)."""
    return f"events.out.tfevents.{int(time.time()):010d}.{socket.gethostname()}.{os.getpid()}.{next(_FILE_IDS)}"


class EventLog:
    """Scalars of each ``metrics.jsonl`` line into an event file in ``run_dir``."""

    def __init__(self, run_dir: str | Path, generation: int = 0) -> None:
        self.file = (Path(run_dir) / event_file_name()).open("wb")
        self.writer = RecordWriter(self.file)
        self.prev: tuple[int, float] | None = None  # (evals, wall_s) of the previous line
        self.add(event_pb2.Event(wall_time=time.time(), file_version="brain.Event:2"))
        if generation > 0:  # resumed: TensorBoard drops what the old process wrote past the checkpoint
            self.add(event_pb2.Event(wall_time=time.time(), step=generation + 1,
                                     session_log=event_pb2.SessionLog(status=event_pb2.SessionLog.START)))
        self.flush()

    def add(self, event: event_pb2.Event) -> None:
        self.writer.write(event.SerializeToString())

    def scalars(self, line: dict) -> dict[str, float]:
        """The tags and values of one ``metrics.jsonl`` line."""
        out = {tag: float(line[key]) for key, tag in TAGS.items() if key in line}
        step = next((line[k] for k in STEP_KEYS if k in line), None)
        if step is not None:
            out["step_size"] = float(step)
        evals, wall = int(line["evals"]), float(line["wall_s"])
        if self.prev is not None and wall > self.prev[1]:
            out["evals_per_second"] = (evals - self.prev[0]) / (wall - self.prev[1])
        self.prev = (evals, wall)
        return out

    def write(self, line: dict) -> None:
        values = [summary_pb2.Summary.Value(tag=tag, simple_value=v) for tag, v in self.scalars(line).items()]
        self.add(event_pb2.Event(wall_time=time.time(), step=int(line["generation"]),
                                 summary=summary_pb2.Summary(value=values)))

    def flush(self) -> None:
        self.file.flush()

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> "EventLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
