"""Optimal-control layer: grid-free problems, transcriptions, solving, solutions.

>>> from spectraltraj.ocp import Problem, LagrangePS, BirkhoffPS, solve
"""
from .problem import Problem, ProblemFunctions, Variable, Attitude
from .records import OrbitSetup, Reference
from .transcription import LagrangePS, BirkhoffPS, GRIDS, ATTITUDES, MOTIONS
from .solution import Solution
from .solve import solve, DEFAULT_IPOPT_OPTIONS, WARM_START_OPTIONS
from .refine import refine_switches, align_knots, solve_on_mesh

__all__ = ["Problem", "ProblemFunctions", "Variable", "Attitude", "Reference", "OrbitSetup", "LagrangePS", "BirkhoffPS",
           "GRIDS", "ATTITUDES", "MOTIONS", "Solution", "solve", "DEFAULT_IPOPT_OPTIONS", "WARM_START_OPTIONS",
           "refine_switches", "align_knots", "solve_on_mesh"]
