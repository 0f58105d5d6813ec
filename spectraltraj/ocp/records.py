"""Typed records a problem carries beside its equations (grid free, like :class:`Problem`).

* :class:`Reference`: values known independently of any transcription (literature,
  closed forms, switch-time shooting), for reports, ``spectraltraj compare`` and tests;
* :class:`OrbitSetup`: what the periodic layer (:mod:`spectraltraj.periodic`) needs to know
  about a periodic problem beyond its equations: fixed parameter values, guesses of the
  state, attitude and period, the state whose amplitude a branch reports, ...

Both reject unknown field names (:meth:`OrbitSetup.update`), so that a misspelt key fails
where it is written instead of being ignored where it is read.  The model's named constants
(the CR3BP's mass ratio) are in :attr:`Problem.constants`; what a problem *builder* keeps for
its own helpers (a slew's inertia and boundary attitudes) is its own record in
:attr:`Problem.data`: the ocp and periodic layers never read it, only the builder's helpers
(e.g. ``problems.slew.slew_data``) and the command-line / compare entries that use them.

Examples
--------
>>> from spectraltraj.ocp import Problem
>>> pr = Problem("orbit")
>>> pr.orbit.update(period_guess=6.3, amplitude_state=1)
>>> pr.orbit.period_guess, pr.orbit.default_points
(6.3, 33)
>>> pr.orbit.update(period_gess=6.3)
Traceback (most recent call last):
...
ValueError: Expected the fields of `OrbitSetup` (one of amplitude_parameter, amplitude_state, attitude_axis, branch_measure, conservative, default_points, guess_attitude, guess_state, homotopy, no_orbit, param_values, period_guess, period_parameter, spatial, trivial_multipliers), got 'period_gess'
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Callable, Optional

import numpy as np

__all__ = ["Reference", "OrbitSetup"]


class _Record:
    """``update(**values)`` that accepts the dataclass's own fields only."""

    def update(self, **values) -> None:
        names = sorted(f.name for f in fields(self))
        for key, value in values.items():
            if key not in names:
                raise ValueError(f"Expected the fields of `{type(self).__name__}` (one of {', '.join(names)}), "
                                 f"got {key!r}")
            setattr(self, key, value)


@dataclass
class Reference(_Record):
    """Known values of a problem, independent of any transcription (None: not known).

    Attributes
    ----------
    tf : float or None
        Published or otherwise known optimal final time (e.g. Bilimoria-Wie 3.2430).
    optimal_tf : float or None
        A more accurate optimum than ``tf`` when one is known (Bilimoria-Wie 3.2430832775,
        switch-time shooting).
    eigenaxis_tf : float or None
        Time of the rest-to-rest eigenaxis manoeuvre of a slew (an upper bound of ``tf``).
    period, amplitude : float or None
        Period and max |x_k| (``k`` = :attr:`OrbitSetup.amplitude_state`) of a periodic orbit.
    frequency : float or None
        Angular frequency of a periodic orbit (backbones).
    objective : float or None
        Optimal objective value.
    values : dict
        Other named values (e.g. ``{"x_L1": ..., "C_L1": ...}``).
    """

    tf: Optional[float] = None
    optimal_tf: Optional[float] = None
    eigenaxis_tf: Optional[float] = None
    period: Optional[float] = None
    amplitude: Optional[float] = None
    frequency: Optional[float] = None
    objective: Optional[float] = None
    values: dict = field(default_factory=dict)


@dataclass
class OrbitSetup(_Record):
    """What :mod:`spectraltraj.periodic` reads about a periodic problem.

    Attributes
    ----------
    param_values : dict
        ``{name: value}`` of the parameters held fixed; every other parameter is an unknown.
    guess_state : callable or None
        ``t (m,) -> (m, nx)`` state guess over one period.
    guess_attitude : callable or None
        ``t (m,) -> (m, 3, 3)`` attitude guess.
    period_guess : float or None
        Period guess of an autonomous problem.
    attitude_axis : ndarray, shape (3,), or None
        Unit axis ``a`` of a precessing attitude ``R = exp(nu t skew(a)) Q`` (torque-free body:
        the angular momentum direction).
    no_orbit : str or None
        Why the problem has no orbit (a solve is then not attempted).
    default_points : int
        Collocation points of the default :class:`~spectraltraj.periodic.FourierCollocation`.
    homotopy : tuple (str, float) or None
        ``(parameter, start value)`` of the fallback continuation of ``find_orbit``.
    amplitude_state : int
        State index whose max |x_k| a branch or response curve reports.
    amplitude_parameter : str or None
        Fixed scalar parameter a backbone is continued in.
    period_parameter : str or None
        Parameter that is the period in the problem's own time (Sundman-scaled problems).
    trivial_multipliers : int or None
        Number of Floquet multipliers that are 1 by symmetry (None: 1 for an autonomous problem).
    conservative : bool or None
        Whether the flow is conservative (None: decided from the multipliers).
    spatial : bool
        A spatial CR3BP orbit (reports stability indices along the family).
    branch_measure : str
        ``"amplitude"`` or ``"period"``: the y axis of branch plots.
    """

    param_values: dict = field(default_factory=dict)
    guess_state: Optional[Callable] = None
    guess_attitude: Optional[Callable] = None
    period_guess: Optional[float] = None
    attitude_axis: Optional[np.ndarray] = None
    no_orbit: Optional[str] = None
    default_points: int = 33
    homotopy: Optional[tuple] = None
    amplitude_state: int = 0
    amplitude_parameter: Optional[str] = None
    period_parameter: Optional[str] = None
    trivial_multipliers: Optional[int] = None
    conservative: Optional[bool] = None
    spatial: bool = False
    branch_measure: str = "amplitude"
