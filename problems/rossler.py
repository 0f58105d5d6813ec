"""The Rössler system as a periodic problem, and its independent shooting references.

``x' = -y - z``, ``y' = x + a y``, ``z' = b + z (x - c)`` with ``a = b = 0.2`` (defaults) and the
continuation parameter ``c``.  For these ``a, b`` the period-1 orbit born in the Hopf bifurcation
period-doubles at ``c ~ 2.83`` (the first step of the Feigenbaum cascade, the 2T orbit doubles
again at ``c ~ 3.84``); :func:`rossler_period_doubling` locates the first one by single shooting.

Builders / references
---------------------
:func:`rossler` (problem, grid-free), :func:`rossler_rhs` (numpy right-hand side),
:func:`shoot_rossler` (periodic orbit by single shooting, :func:`problems.periodic.shoot_autonomous`),
:func:`rossler_period_doubling` (parameter value where a Floquet multiplier of the monodromy
matrix is -1: shooting residual plus ``det(Phi + I) = 0``, least squares with DOP853).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spectraltraj.ocp import Problem

from .shooting import monodromy, shoot_bifurcation_autonomous

# problems.periodic imports this module (its problem table): its helpers are imported where used

__all__ = ["rossler", "rossler_rhs", "rossler_jacobian", "shoot_rossler", "rossler_period_doubling",
           "pitchfork_oscillator", "forced_vanderpol"]


def rossler_rhs(a: float = 0.2, b: float = 0.2, c: float = 2.5):
    """numpy right-hand side ``f(t, x)`` of the Rössler system (shape (3,))."""
    def f(t, s):
        x, y, z = s
        return np.array([-y - z, x + a * y, b + z * (x - c)])
    return f


def rossler_jacobian(a: float = 0.2, b: float = 0.2, c: float = 2.5):
    """numpy ``df/dx(t, x)`` of the Rössler system (shape (3, 3)) and ``df/dc`` (shape (3,))."""
    def A(t, s):
        x, y, z = s
        return np.array([[0.0, -1.0, -1.0], [1.0, a, 0.0], [z, 0.0, x - c]])

    def dc(t, s):
        return np.array([0.0, 0.0, -s[2]])
    return A, dc


def rossler(a: float = 0.2, b: float = 0.2, c: float = 2.5, transient: float = 60.0) -> Problem:
    """Periodic orbit of the Rössler system (unknown period, integral phase condition).

    Parameters
    ----------
    a, b : float
        Fixed constants (default 0.2, 0.2).
    c : float
        The continuation parameter (a problem parameter, fixed to ``c`` in ``orbit.param_values``).
    transient : float
        Time integrated before the guess is taken (the attracting orbit; below the first
        period doubling, ``c < 2.83``, it is the period-1 orbit).

    Returns
    -------
    Problem
        ``orbit``: ``param_values`` {"c": c}, ``guess_state``/``period_guess`` from a loose
        simulation (first return to the section ``y = y0``), ``default_points`` 41;
        ``constants`` {"a", "b"}.
    """
    a, b, c = float(a), float(b), float(c)
    if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c)):
        raise ValueError(f"Expected finite `a`, `b`, `c`, got {a}, {b}, {c}")
    if not c > 0:
        raise ValueError(f"Expected `c` > 0, got {c}")
    pr = Problem("rossler")
    x = pr.state("x")
    y = pr.state("y")
    z = pr.state("z")
    cc = pr.parameter("c", guess=c)
    pr.dynamics(x, -y - z)
    pr.dynamics(y, x + a * y)
    pr.dynamics(z, b + z * (x - cc))
    from .periodic import _simulated_guess
    rhs = rossler_rhs(a, b, c)
    x0 = solve_ivp(rhs, (0, transient), [1.0, 1.0, 0.0], rtol=1e-9, atol=1e-11).y[:, -1]
    # start the guess where x is maximal along y = 0 crossings is not needed: any phase works
    T, g = _simulated_guess(rhs, x0, 1, 6.0, rtol=1e-9)
    pr.set_time(tf=None, tf_bounds=(0.3 * T, 3.0 * T), tf_guess=T)
    pr.periodic = True
    pr.constants = {"a": a, "b": b}
    pr.reference.values.update(pd1_c_approx=2.83, pd2_c_approx=3.84)
    pr.orbit.update(param_values={"c": c}, guess_state=g, period_guess=T, amplitude_state=0, default_points=41)
    return pr


def shoot_rossler(x0, T0, a: float = 0.2, b: float = 0.2, c: float = 2.5, fix_index: int = 1):
    """Periodic Rössler orbit by single shooting from ``(x0, T0)`` (``x0[fix_index]`` held).

    Returns
    -------
    x0 : ndarray, shape (3,)
    T : float
    multipliers : ndarray, shape (3,), complex
        Eigenvalues of the monodromy matrix (DOP853, rtol 1e-12), by decreasing modulus.
    """
    from .periodic import shoot_autonomous
    rhs = rossler_rhs(a, b, c)
    xs, T, defect = shoot_autonomous(rhs, x0, T0, fix_index)
    if defect > 1e-9:
        raise RuntimeError(f"Rössler shooting did not converge (defect {defect:.1e})")
    A, _ = rossler_jacobian(a, b, c)
    Phi = monodromy(rhs, A, xs, T)
    mult = np.linalg.eigvals(Phi)
    return xs, T, mult[np.argsort(-np.abs(mult))]


def rossler_period_doubling(x0, T0, c0, a: float = 0.2, b: float = 0.2, fix_index: int = 1):
    """The period-doubling value of ``c`` by shooting: ``phi_T(x0) - x0 = 0`` and
    ``det(Phi(x0, T, c) + I) = 0`` for (x0 without ``x0[fix_index]``, T, c).

    Returns
    -------
    c : float
    x0 : ndarray, shape (3,)
    T : float
    multipliers : ndarray, shape (3,), complex
    residual : float
    """
    def system(cv):
        rhs = rossler_rhs(a, b, cv)
        A, _ = rossler_jacobian(a, b, cv)
        return rhs, A
    return shoot_bifurcation_autonomous(system, x0, T0, c0, fix_index, kind="period-doubling")


# ---------------------------------------------------------------------------- pitchfork test oscillator
def pitchfork_oscillator(mu: float = 0.5, lam: float = 1.5) -> Problem:
    """A Z2-symmetric autonomous system with a known pitchfork of periodic orbits:

    ``x' = v``, ``v' = mu (1 - x^2 + z^2) v - x``, ``z' = (lam - x^2) z - z^3``.

    The plane ``z = 0`` is invariant (symmetry ``z -> -z``); on it the orbit is the Van der
    Pol cycle for every ``lam``, with transverse multiplier ``exp(int_0^T (lam - x^2) dt)``,
    which passes through +1 at ``lam* = mean(x^2)`` over the cycle
    (:func:`problems.shooting.pitchfork_reference`): there a pair of orbits with ``z != 0``
    (``z -> -z`` images, coupled back into the oscillator through ``z^2``, which enlarges the
    cycle and makes the pitchfork supercritical: the new orbits exist for ``lam > lam*``)
    branches off.
    ``lam`` is the continuation parameter; the guess is the Van der Pol cycle in ``z = 0``.
    """
    mu, lam = float(mu), float(lam)
    if not mu > 0:
        raise ValueError(f"Expected `mu` > 0, got {mu}")
    pr = Problem("pitchfork-oscillator")
    x = pr.state("x")
    v = pr.state("v")
    z = pr.state("z")
    la = pr.parameter("lam", guess=lam)
    pr.dynamics(x, v)
    pr.dynamics(v, mu * (1 - x ** 2 + z ** 2) * v - x)
    pr.dynamics(z, (la - x ** 2) * z - z ** 3)
    T0 = 2 * np.pi * (1 + mu ** 2 / 16)
    w = 2 * np.pi / T0
    pr.set_time(tf=None, tf_bounds=(0.5 * T0, 2.0 * T0), tf_guess=T0)
    pr.periodic = True
    pr.orbit.update(param_values={"lam": lam}, period_guess=T0, amplitude_state=2, default_points=41,
                    guess_state=lambda t: np.stack([2 * np.cos(w * np.asarray(t)), -2 * w * np.sin(w * np.asarray(t)),
                                                    0 * np.asarray(t)], -1))
    return pr


# ---------------------------------------------------------------------------- forced Van der Pol
def forced_vanderpol(mu: float = 0.2, P: float = 0.5, Omega: float = 1.0) -> Problem:
    """Forced Van der Pol oscillator ``x'' - mu (1 - x^2) x' + x = P cos(Omega t)`` (the forced,
    frequency-locked response; ``Omega`` a problem parameter with the period tied to it by the
    event ``tf Omega = 2 pi``, like :func:`problems.periodic.duffing`).

    Leaving the 1:1 locking region the locked response loses stability by a Neimark-Sacker
    bifurcation (strong forcing): for this planar system the pair of multipliers has
    ``|mu|^2 = det Phi = exp(mu int_0^T (1 - x^2) dt)``, so it crosses the unit circle where the
    mean of ``x^2`` over the response is 1 (:func:`problems.shooting.shoot_bifurcation_forced`
    with ``kind="neimark-sacker"`` is the shooting reference).  The guess is the one-harmonic
    response ``a cos(Omega t - phi)`` of the averaged equations (largest amplitude root).
    """
    mu, P, Om = float(mu), float(P), float(Omega)
    if not mu > 0 or not Om > 0:
        raise ValueError(f"Expected `mu` > 0 and `Omega` > 0, got {mu}, {Om}")
    pr = Problem("forced-vanderpol")
    x = pr.state("x")
    v = pr.state("v")
    W = pr.parameter("Omega", lower=1e-3, guess=Om)
    pr.dynamics(x, v)
    pr.dynamics(v, mu * (1 - x ** 2) * v - x + P * ca.cos(W * pr.t))
    T0 = 2 * np.pi / Om
    pr.set_time(tf=None, tf_bounds=(1e-3, 1e4), tf_guess=T0)
    pr.event_constraint(pr.tf * W - 2 * np.pi)
    pr.periodic = True
    # one-harmonic balance: x = a cos(W t - phi): ((1 - W^2) a)^2 + (mu W a (1 - a^2/4))^2 = P^2
    # in s = a^2: (mu W)^2 s^3 / 16 - (mu W)^2 s^2 / 2 + ((1 - W^2)^2 + (mu W)^2) s - P^2 = 0
    s = np.roots([(mu * Om) ** 2 / 16, -(mu * Om) ** 2 / 2, (1 - Om ** 2) ** 2 + (mu * Om) ** 2, -P ** 2])
    s = np.sort(s[(np.abs(s.imag) < 1e-9) & (s.real > 0)].real)
    a = float(np.sqrt(s[-1])) if s.size else P
    phi = np.arctan2(-mu * Om * (1 - a ** 2 / 4), 1 - Om ** 2)
    pr.constants = {"mu": mu, "P": P}
    pr.orbit.update(param_values={"Omega": Om}, period_guess=T0, amplitude_state=0, default_points=31,
                    guess_state=lambda t: np.stack([a * np.cos(Om * np.asarray(t) - phi),
                                                    -a * Om * np.sin(Om * np.asarray(t) - phi)], -1))
    return pr
