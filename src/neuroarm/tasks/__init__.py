"""Tasks (reset/step pairs) and target sets."""

from neuroarm.tasks.reach import ReachState, ReachTask, distance
from neuroarm.tasks.targets import (FloorSector, read_scenarios_csv, read_targets_csv, write_scenarios_csv,
                                    write_targets_csv)

__all__ = ["FloorSector", "ReachState", "ReachTask", "distance", "read_scenarios_csv", "read_targets_csv",
           "write_scenarios_csv", "write_targets_csv"]
