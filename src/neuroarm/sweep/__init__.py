"""``neuroarm sweep``: grids and random samples of evolution runs, locally or on a Ray cluster."""

from neuroarm.sweep.run import run_sweep
from neuroarm.sweep.spec import Cell, Sweep, expand, load_sweep

__all__ = ["Cell", "Sweep", "expand", "load_sweep", "run_sweep"]
