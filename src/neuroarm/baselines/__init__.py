"""Controllers and solvers that are not evolved: inverse kinematics (numerical; analytical for
the report arm comes with the report reproduction) used as experts and references."""

from neuroarm.baselines.ik import approach_from_above, expert_demonstrations, solve_ik
from neuroarm.baselines.resolving_ik import ResolvingIK

__all__ = ["ResolvingIK", "approach_from_above", "expert_demonstrations", "solve_ik"]
