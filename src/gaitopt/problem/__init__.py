"""The optimization problem of the paper (Eq. 10-16): bounds, constraints, penalty, objective."""

from .defaults import DEFAULT_BOUNDS, DEFAULT_GAIT
from .problem import GAMMA, FunctionProblem, GaitProblem, Problem, RobustGaitProblem, penalised_objective, violations

__all__ = ["DEFAULT_BOUNDS", "DEFAULT_GAIT", "GAMMA", "FunctionProblem", "GaitProblem", "Problem", "RobustGaitProblem",
           "penalised_objective", "violations"]
