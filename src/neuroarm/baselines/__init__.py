"""Controllers and solvers that are not evolved: numerical inverse kinematics used as experts and
references, and the report's controllers (IK, potential field, path planner:
:mod:`neuroarm.baselines.controllers`). The analytical IK of the report arm, OSCAR-6, is
:mod:`neuroarm.arms.oscar_ik`."""

from neuroarm.baselines.ik import approach_from_above, expert_demonstrations, solve_ik
from neuroarm.baselines.resolving_ik import ResolvingIK

__all__ = ["ResolvingIK", "approach_from_above", "expert_demonstrations", "solve_ik"]
