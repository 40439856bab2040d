"""How many generations each step of the run loop runs: sized by measured time, not by a count.

A step of a vector search is one call of its jitted chunk (one compiled program; a step may run
fewer generations than the chunk holds: the rest are skipped inside it), so steps of any length
compute exactly the generations one long step would. The :class:`Pacer` sizes each step to about
``interval_s`` of work (progress moves at least once a second) and, under a time budget
(``--minutes``), never past the deadline less the reserve for what follows the loop: the final
evaluation (measured by running it once after the first step, which also compiles it) and the
report (its last measured time on this machine, :class:`Timings`). Issue 21 part 3.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from neuroarm.experiments.checkpoint import atomic_write_bytes


class Pacer:
    """Generations per step: 1 for the first two (the first compiles, the second is timed), then
    enough for ``interval_s`` at the measured seconds per generation, at most ``max_gens`` and at
    most 4x the last step (a step that ran faster than measured does not make the next one huge).

    ``deadline`` is in the seconds of the loop's clock; with it, :meth:`next` returns 0 once the
    time left before ``deadline - reserve`` cannot hold one more generation.
    """

    def __init__(self, max_gens: int, interval_s: float = 0.5, deadline: float | None = None) -> None:
        self.max_gens, self.interval_s, self.deadline = max(1, max_gens), interval_s, deadline
        self.reserve = self.reserve_eval = 0.0  # seconds kept free after the loop (all; the final evaluation)
        self.per_gen: float | None = None  # seconds per generation, from timed (not compiling) steps
        self.steps, self.last_n = 0, 1

    def record(self, n: int, seconds: float) -> None:
        """A step of ``n`` generations took ``seconds``; the first step (compilation) is not a measure."""
        self.steps += 1
        self.last_n = n
        if self.steps > 1:
            rate = seconds / max(n, 1)
            # the slower of the last step and the running estimate: under a budget an overestimate costs
            # a fraction of a step, an underestimate an overrun
            self.per_gen = rate if self.per_gen is None else max(rate, 0.5 * (rate + self.per_gen))

    def time_left(self, now: float) -> float | None:
        """Seconds left for generations under the budget (deadline less reserve), or None without a budget."""
        return None if self.deadline is None else self.deadline - self.reserve - now

    def next(self, now: float, remaining_gens: int) -> int:
        """Generations of the next step (0: stop, the budget holds no more)."""
        if remaining_gens <= 0:
            return 0
        left = self.time_left(now)
        if self.per_gen is None:  # nothing measured yet: one generation (the very first step always runs)
            return 1 if self.steps == 0 or left is None or left > 0 else 0
        n = min(self.max_gens, remaining_gens, 4 * self.last_n, max(1, int(self.interval_s / max(self.per_gen, 1e-9))))
        if left is not None:
            n = min(n, math.floor(left / self.per_gen))
        return max(n, 0)

    def eta(self, now: float, remaining_gens: int) -> float | None:
        """Seconds until the loop ends: the budget's end, or the generations left at the measured rate."""
        by_count = None if self.per_gen is None else remaining_gens * self.per_gen
        left = self.time_left(now)
        if left is None:
            return by_count
        return max(0.0, left) if by_count is None else max(0.0, min(left, by_count))


class Timings:
    """Measured seconds of the phases after a run (the report), per protocol, kept beside the JAX
    cache (``$NEUROARM_JAX_CACHE``, default ``~/.cache/neuroarm/jax``; off: nothing kept), so the
    next run under ``--minutes`` on this machine reserves what the last one took."""

    def __init__(self, path: Path | None) -> None:
        self.path = path  # None: nothing kept

    @classmethod
    def default(cls) -> "Timings":
        cache = os.environ.get("NEUROARM_JAX_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "neuroarm", "jax"))
        return cls(None if cache.lower() == "off" else Path(cache) / "phase_timings.json")

    def _read(self) -> dict:
        try:
            data = json.loads(self.path.read_text()) if self.path and self.path.is_file() else {}
        except (OSError, ValueError):
            return {}  # unreadable: estimate as on a first run
        return data if isinstance(data, dict) else {}

    def get(self, phase: str, protocol: str) -> float | None:
        value = self._read().get(phase, {}).get(protocol)
        return float(value) if isinstance(value, (int, float)) and value >= 0 else None

    def put(self, phase: str, protocol: str, seconds: float) -> None:
        if self.path is None:
            return
        data = self._read()
        data.setdefault(phase, {})[protocol] = round(float(seconds), 3)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(self.path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
        except OSError:
            pass  # a read-only cache: the next run estimates again


def report_reserve(timings: Timings, protocol: str, final_eval_s: float) -> float:
    """Seconds to keep for the report. Its last measured time for ``protocol`` is kept as a multiple
    of that run's compiling final evaluation (``report_per_eval``), so a record made while the machine
    was slower or faster scales with ``final_eval_s`` measured now; a first run keeps three final
    evaluations' worth (it compiles and runs a traced rollout, then draws) plus 5 s."""
    ratio = timings.get("report_per_eval", protocol)
    return ratio * final_eval_s if ratio is not None else 3.0 * final_eval_s + 5.0


def record_report(timings: Timings, protocol: str, report_s: float) -> None:
    """Keep ``report_s`` as a multiple of the final evaluation this run timed (``final_eval_s``)."""
    eval_s = timings.get("final_eval_s", protocol)
    if eval_s:
        timings.put("report_per_eval", protocol, report_s / eval_s)
