"""Optimal-control layer: grid-free problems, transcriptions, solving, solutions."""
from .problem import Problem, ProblemFunctions, Variable, Attitude

__all__ = ["Problem", "ProblemFunctions", "Variable", "Attitude"]
