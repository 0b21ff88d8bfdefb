"""gaitopt: walking gaits for small biped robots by approximated optimization, in MuJoCo."""

__version__ = "0.1.0"

from .optimizers import Result, minimize  # noqa: E402
from .problem.problem import FunctionProblem, GaitProblem, Problem  # noqa: E402

__all__ = ["FunctionProblem", "GaitProblem", "Problem", "Result", "minimize"]
