"""Optimizers behind one `minimize`: approximated optimization (sao) and the baselines de, cmaes, random."""

from .baselines import CmaesOptions, DeOptions, RandomOptions
from .evaluator import BudgetExhausted, Evaluation, Evaluator, Progress
from .minimize import METHODS, Result, minimize
from .sao import SaoOptions
from .surrogate import MLPEnsemble, SurrogateOptions

__all__ = [
    "BudgetExhausted", "CmaesOptions", "DeOptions", "Evaluation", "Evaluator", "METHODS", "MLPEnsemble",
    "Progress", "RandomOptions", "Result", "SaoOptions", "SurrogateOptions", "minimize",
]
