"""neuroarm: evolve neural-network controllers for robot arms on a batched kinematic simulator."""

__version__ = "0.1.0"
