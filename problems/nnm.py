"""Unforced, undamped problems for backbone curves (nonlinear normal modes) and their
closed-form references.

A backbone curve is the family of free periodic oscillations of the conservative system
(forcing and damping removed), parametrised by the amplitude.  Fixing the amplitude by an
event ``q(0) = A`` and the phase by ``v(0) = 0`` leaves a degenerate system (every energy
level is a periodic orbit); as for :func:`problems.periodic.cr3bp_lyapunov` the degeneracy is
removed by an unfolding parameter ``lam`` multiplying the gradient of the energy,
``x' = f(x) + lam grad H(x)``: along a solution ``H' = lam |grad H|^2``, so ``lam = 0`` on
every periodic orbit and the harmonic-balance system (period and ``lam`` unknown) is square.
``A`` is a problem parameter, so :func:`spectraltraj.periodic.continuation` (and
:func:`spectraltraj.periodic.response.backbone`) can continue the backbone in it.

Builders
--------
``duffing_backbone(kappa, gamma, amplitude)``; :func:`duffing_backbone_frequency` (complete
elliptic integral), :func:`duffing_backbone_period_quadrature` (independent quadrature of the
energy integral), :func:`backbone_of` (the backbone problem of a forced problem of
:mod:`problems.periodic`).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import quad
from scipy.special import ellipk

from spectraltraj.ocp import Problem

__all__ = ["duffing_backbone", "duffing_backbone_frequency", "duffing_backbone_period_quadrature",
           "duffing_amplitude_limit", "backbone_of", "BACKBONES"]


def _check_duffing(kappa, gamma):
    kappa, gamma = float(kappa), float(gamma)
    if not (np.isfinite(kappa) and kappa > 0):
        raise ValueError(f"Expected `kappa` > 0 (single-well Duffing oscillator), got {kappa}")
    if not np.isfinite(gamma):
        raise ValueError(f"Expected a finite `gamma`, got {gamma}")
    return kappa, gamma


def duffing_amplitude_limit(kappa: float, gamma: float) -> float:
    """Largest amplitude of a free oscillation of ``q'' + kappa q + gamma q^3 = 0``:
    ``inf`` for ``gamma >= 0``, ``sqrt(-kappa / gamma)`` (the separatrix: the maxima of the
    potential ``kappa q^2 / 2 + gamma q^4 / 4``) for a softening spring ``gamma < 0``."""
    kappa, gamma = _check_duffing(kappa, gamma)
    return float(np.inf) if gamma >= 0 else float(np.sqrt(-kappa / gamma))


def duffing_backbone_frequency(kappa: float, gamma: float, A) -> np.ndarray:
    """Exact angular frequency of the free Duffing oscillation of amplitude ``A``.

    ``q'' + kappa q + gamma q^3 = 0`` with ``q(0) = A``, ``q'(0) = 0`` has the solution
    ``q = A cn(w0 t | m)`` (``cn'' = -(1 - 2m) w0^2 cn - 2 m w0^2 cn^3`` matches the
    equation for ``w0^2 = kappa + gamma A^2``, ``m = gamma A^2 / (2 w0^2)``); ``cn`` has
    period ``4 K(m)`` in its argument, hence

    ``omega = 2 pi / T = pi sqrt(kappa + gamma A^2) / (2 K(m))``,

    with ``K`` = :func:`scipy.special.ellipk` (argument the *parameter* ``m = k^2``; a
    softening spring gives ``m < 0``, which ``ellipk`` accepts).

    Parameters
    ----------
    kappa : float
        Linear stiffness (> 0).
    gamma : float
        Cubic stiffness (hardening > 0, softening < 0).
    A : float or array_like, shape (n,)
        Amplitudes, ``0 <= A < duffing_amplitude_limit(kappa, gamma)``.

    Returns
    -------
    omega : float or ndarray, shape (n,)
    """
    kappa, gamma = _check_duffing(kappa, gamma)
    A = np.asarray(A, float)
    lim = duffing_amplitude_limit(kappa, gamma)
    if np.any(~np.isfinite(A)) or np.any(np.abs(A) >= lim):
        raise ValueError(f"Expected `A` finite with |A| < {lim:.6g} (the separatrix), got {A}")
    w0sq = kappa + gamma * A ** 2
    m = gamma * A ** 2 / (2 * w0sq)
    out = np.pi * np.sqrt(w0sq) / (2 * ellipk(m))
    return float(out) if out.ndim == 0 else out


def duffing_backbone_period_quadrature(kappa: float, gamma: float, A: float) -> float:
    """Period of the free Duffing oscillation of amplitude ``A`` by quadrature of the energy
    integral, ``T = 4 int_0^A dq / sqrt(2 (V(A) - V(q)))``, ``V = kappa q^2/2 + gamma q^4/4``,
    with ``q = A sin(theta)`` (regular integrand:
    ``V(A) - V(A sin th) = A^2 cos^2 th (kappa/2 + gamma A^2 (1 + sin^2 th) / 4)``).
    Independent of :func:`duffing_backbone_frequency` (no elliptic functions)."""
    kappa, gamma = _check_duffing(kappa, gamma)
    A = float(A)
    if not 0 < abs(A) < duffing_amplitude_limit(kappa, gamma):
        raise ValueError(f"Expected 0 < |A| < {duffing_amplitude_limit(kappa, gamma):.6g}, got {A}")
    g = lambda th: 1.0 / np.sqrt(2 * (kappa / 2 + gamma * A ** 2 * (1 + np.sin(th) ** 2) / 4))
    val, _ = quad(g, 0.0, np.pi / 2, epsabs=0.0, epsrel=1e-13, limit=200)
    return 4 * val


def duffing_backbone(kappa: float = 1.0, gamma: float = 0.1, amplitude: float = 0.5) -> Problem:
    """Backbone (nonlinear normal mode) of the Duffing oscillator ``q'' + kappa q + gamma q^3 = 0``.

    The free oscillation of amplitude ``A`` (problem parameter ``"A"``, value ``amplitude``):
    ``q(0) = A`` by an event, ``v(0) = 0`` (fixed component: the phase condition), unknown
    period, and the unfolding parameter ``lam`` (unknown) along the energy gradient
    ``grad H = (kappa q + gamma q^3, v)``:

    ``q' = v + lam (kappa q + gamma q^3)``,  ``v' = -kappa q - gamma q^3 + lam v``.

    ``reference.frequency`` is :func:`duffing_backbone_frequency`;
    ``orbit.amplitude_parameter = "A"``; ``constants`` holds ``kappa, gamma``.
    The guess is the one-harmonic balance ``q = A cos(w t)``, ``w^2 = kappa + 3 gamma A^2 / 4``.
    """
    kappa, gamma = _check_duffing(kappa, gamma)
    A = float(amplitude)
    lim = duffing_amplitude_limit(kappa, gamma)
    if not (np.isfinite(A) and 0 < A < lim):
        raise ValueError(f"Expected `amplitude` in (0, {lim:.6g}), got {amplitude}")
    pr = Problem("duffing-backbone")
    q = pr.state("q")
    v = pr.state("v")
    lam = pr.parameter("lam", guess=0.0)
    # the amplitude stays inside (0, separatrix); the upper bound leaves a margin so that the
    # period stays finite (it diverges logarithmically at the separatrix)
    Ap = pr.parameter("A", lower=1e-8, upper=(0.999 * lim if np.isfinite(lim) else None), guess=A)
    gq = kappa * q + gamma * q ** 3
    pr.dynamics(q, v + lam * gq)
    pr.dynamics(v, -gq + lam * v)
    pr.event_constraint(pr.initial(q) - Ap)
    pr.boundary(v, initial=0.0)
    pr.periodic = True
    w1 = np.sqrt(kappa + 0.75 * gamma * A ** 2) if kappa + 0.75 * gamma * A ** 2 > 0 else np.sqrt(kappa)
    T0 = 2 * np.pi / w1
    pr.set_time(tf=None, tf_bounds=(0.2 * T0, 5 * T0), tf_guess=T0)
    pr.constants = {"kappa": kappa, "gamma": gamma}
    pr.reference.frequency = duffing_backbone_frequency(kappa, gamma, A)
    pr.orbit.update(param_values={"A": A}, amplitude_state=0, amplitude_parameter="A", period_guess=T0,
                    guess_state=lambda t: np.stack([A * np.cos(w1 * np.asarray(t)),
                                                    -A * w1 * np.sin(w1 * np.asarray(t))], -1),
                    default_points=21)
    return pr


def _duffing_of(problem, amplitude=None) -> Problem:
    c = problem.constants
    return duffing_backbone(c["kappa"], c["gamma"], 0.1 if amplitude is None else amplitude)


#: forced problem name -> builder of its backbone problem ``(forced_problem, amplitude=None) -> Problem``
BACKBONES = {"duffing": _duffing_of}


def backbone_of(problem, amplitude=None) -> Problem:
    """The backbone problem (unforced, undamped) of a forced problem of :mod:`problems.periodic`
    (``problem.name`` in :data:`BACKBONES`), at ``amplitude`` (default 0.1)."""
    name = getattr(problem, "name", None)
    if name not in BACKBONES:
        raise ValueError(f"Expected `problem` with a known backbone ({', '.join(BACKBONES)}), got {name!r}")
    return BACKBONES[name](problem, amplitude)
