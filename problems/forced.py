"""Forced oscillators with period doublings (test problems of the harmonic-balance continuation
on a two-period grid, ``FourierCollocation(span=2)``).

:func:`double_well_duffing`: ``q'' + zeta q' - q + q^3 = P cos(Omega t)``, the in-well response
of the twin-well Duffing oscillator; with ``zeta = 0.3, Omega = 1.2`` the response around
the right well ``q = 1`` loses stability by a period doubling (a Floquet multiplier through
-1) near ``P = 0.265`` (the first step of its classic period-doubling cascade).
:func:`double_well_system` is its numpy right-hand side for the shooting references of
:mod:`problems.shooting`, with ``P`` the parameter.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.ocp import Problem

__all__ = ["double_well_duffing", "double_well_system"]


def double_well_duffing(zeta: float = 0.3, P: float = 0.2, Omega: float = 1.2, well: int = 1) -> Problem:
    """Twin-well forced Duffing oscillator ``q'' + zeta q' - q + q^3 = P cos(Omega t)``.

    Parameters
    ----------
    zeta : float
        Damping (> 0).
    P : float
        Forcing amplitude, a problem parameter (continued; default value ``P``).
    Omega : float
        Forcing frequency (> 0), a problem parameter; the period is tied to it by the event
        ``tf * Omega = 2 pi``.
    well : {1, -1}
        The well of the guess: ``q = well + a cos(Omega t - phi)``, the linear response about
        the well's bottom (stiffness 2).

    Returns
    -------
    spectraltraj.ocp.Problem
        Periodic, states ``(q, v)``, parameters ``P`` and ``Omega`` (both in
        ``orbit.param_values``).
    """
    if not zeta > 0:
        raise ValueError(f"Expected `zeta` > 0, got {zeta}")
    if not Omega > 0:
        raise ValueError(f"Expected `Omega` > 0, got {Omega}")
    if well not in (1, -1):
        raise ValueError(f"Expected `well` in (1, -1), got {well!r}")
    zeta, P, Om = float(zeta), float(P), float(Omega)
    pr = Problem("double_well_duffing")
    q = pr.state("q")
    v = pr.state("v")
    Pp = pr.parameter("P", guess=P)
    W = pr.parameter("Omega", lower=1e-3, guess=Om)
    pr.dynamics(q, v)
    pr.dynamics(v, Pp * ca.cos(W * pr.t) - zeta * v + q - q ** 3)
    T0 = 2 * np.pi / Om
    pr.set_time(tf=None, tf_bounds=(1e-3, 1e4), tf_guess=T0)
    pr.event_constraint(pr.tf * W - 2 * np.pi)
    pr.periodic = True
    # linear response about the bottom of the well (q'' + zeta q' + 2 (q - well) = P cos)
    a = P / np.hypot(2.0 - Om ** 2, zeta * Om)
    phi = np.arctan2(zeta * Om, 2.0 - Om ** 2)
    pr.constants = {"zeta": zeta}
    pr.orbit.update(param_values={"P": P, "Omega": Om}, period_guess=T0, amplitude_state=0,
                    guess_state=lambda t: np.stack([well + a * np.cos(Om * np.asarray(t) - phi),
                                                    -a * Om * np.sin(Om * np.asarray(t) - phi)], -1),
                    default_points=31)
    return pr


def double_well_system(zeta: float = 0.3, Omega: float = 1.2):
    """``P -> (rhs, jac)`` of :func:`double_well_duffing` in numpy (for
    :func:`problems.shooting.shoot_bifurcation_forced` with ``period = lambda P: 2 pi / Omega``)."""
    def system(P):
        def rhs(t, s):
            q, v = s
            return np.array([v, P * np.cos(Omega * t) - zeta * v + q - q ** 3])

        def jac(t, s):
            return np.array([[0.0, 1.0], [1.0 - 3 * s[0] ** 2, -zeta]])
        return rhs, jac
    return system
