"""gaitopt: walking gaits for small biped robots by approximated optimization, in MuJoCo."""

from .optimizers import Result, minimize
from .problem.problem import FunctionProblem, GaitProblem, Problem, RobustGaitProblem
from .version import __version__

__all__ = ["__version__", "FunctionProblem", "GaitProblem", "Problem", "Result", "RobustGaitProblem", "minimize"]
