"""Independent shooting references for bifurcations of periodic orbits.

Nothing here uses harmonic balance: the flow and the monodromy matrix come from the
variational equations integrated with DOP853 (rtol = atol = 1e-12 by default), the
bifurcation points from Gauss-Newton (:func:`scipy.optimize.least_squares`, 3-point
finite-difference Jacobian) on

* a forced (known period ``T(p)``) response: ``phi_T(x0; p) - x0 = 0`` plus
  ``det(Phi - I) = 0`` (fold; a multiplier at +1), ``det(Phi + I) = 0`` (period doubling) or
  ``det(Phi^(2) - I) = 0`` (Neimark-Sacker; ``Phi^(2)`` the second compound matrix, whose
  eigenvalues are the products of pairs of multipliers);
* an autonomous orbit: ``phi_T(x0; p) - x0 = 0`` with one component of ``x0`` held (the
  section), plus ``det(Phi + I) = 0`` (period doubling).

Also: the forced Duffing right-hand side and Jacobian in plain numpy (fast references), and
the transverse multiplier of the pitchfork test oscillator (:func:`pitchfork_reference`).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

__all__ = ["flow_and_monodromy", "monodromy", "second_compound", "shoot_bifurcation_forced",
           "shoot_symmetry_breaking_forced",
           "shoot_bifurcation_autonomous", "duffing_system", "forced_vanderpol_system", "pitchfork_rhs", "pitchfork_reference"]


def flow_and_monodromy(rhs, jac, x0, T, t0: float = 0.0, rtol: float = 1e-12, atol: float = 1e-12):
    """Integrate ``x' = f(t, x)`` and ``Phi' = A(t, x) Phi`` (``Phi(t0) = I``) over ``[t0, t0 + T]``.

    Parameters
    ----------
    rhs : callable ``(t, x) -> (n,)``
    jac : callable ``(t, x) -> (n, n)``
    x0 : array_like, shape (n,)
    T : float

    Returns
    -------
    xT : ndarray, shape (n,)
    Phi : ndarray, shape (n, n)
    """
    x0 = np.asarray(x0, float)
    n = x0.size

    def f(t, y):
        x = y[:n]
        P = y[n:].reshape(n, n)
        return np.r_[rhs(t, x), (jac(t, x) @ P).ravel()]
    sol = solve_ivp(f, (t0, t0 + T), np.r_[x0, np.eye(n).ravel()], method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"variational integration failed: {sol.message}")
    return sol.y[:n, -1], sol.y[n:, -1].reshape(n, n)


def monodromy(rhs, jac, x0, T, t0: float = 0.0, rtol: float = 1e-12, atol: float = 1e-12) -> np.ndarray:
    """Monodromy matrix ``Phi(t0 + T)`` of the orbit through ``x0`` (shape (n, n))."""
    return flow_and_monodromy(rhs, jac, x0, T, t0, rtol, atol)[1]


def _sorted_eigs(Phi):
    m = np.linalg.eigvals(Phi)
    return m[np.argsort(-np.abs(m))]


def second_compound(A) -> np.ndarray:
    """Second compound matrix of ``A`` (n, n): the action on ``R^n ^ R^n``, shape (n(n-1)/2,)*2,
    entries ``det A[(p, q), (r, s)]`` over index pairs ``p < q``, ``r < s``; its eigenvalues
    are the products ``mu_i mu_j`` (i < j) of the eigenvalues of ``A``."""
    A = np.asarray(A, float)
    n = A.shape[0]
    pairs = [(p, q) for p in range(n) for q in range(p + 1, n)]
    C = np.empty((len(pairs), len(pairs)))
    for i, (p, q) in enumerate(pairs):
        for j, (r, s) in enumerate(pairs):
            C[i, j] = A[p, r] * A[q, s] - A[p, s] * A[q, r]
    return C


def _test(Phi, kind):
    n = Phi.shape[0]
    if kind == "fold":
        return np.linalg.det(Phi - np.eye(n))
    if kind == "period-doubling":
        return np.linalg.det(Phi + np.eye(n))
    if kind == "neimark-sacker":  # a pair mu_i mu_j = 1 (|mu| = 1 for a complex pair)
        C = second_compound(Phi)
        return np.linalg.det(C - np.eye(C.shape[0]))
    raise ValueError(f"Expected `kind` in ('fold', 'period-doubling', 'neimark-sacker'), got {kind!r}")


def shoot_bifurcation_forced(system, x0, p0, period, kind: str = "fold", rtol: float = 1e-12,
                             atol: float = 1e-12):
    """Fold (multiplier +1) or period doubling (multiplier -1) of a forced periodic response.

    Parameters
    ----------
    system : callable ``p -> (rhs, jac)``
        numpy right-hand side ``(t, x) -> (n,)`` and its Jacobian ``(t, x) -> (n, n)`` at
        the parameter value ``p``.
    x0 : array_like, shape (n,)
        Guess of the state at t = 0.
    p0 : float
        Guess of the parameter value.
    period : callable ``p -> T``
        The forcing period (e.g. ``2 pi / Omega``).
    kind : {"fold", "period-doubling", "neimark-sacker"}

    Returns
    -------
    dict
        ``value`` (parameter), ``x0`` (n,), ``period``, ``multipliers`` (n,) by decreasing
        modulus, ``residual`` (max-norm of the final equations).
    """
    x0 = np.asarray(x0, float)
    n = x0.size
    _test(np.eye(n), kind)  # validates `kind`

    def res(u):
        rhs, jac = system(u[-1])
        xT, Phi = flow_and_monodromy(rhs, jac, u[:n], period(u[-1]), rtol=rtol, atol=atol)
        return np.r_[xT - u[:n], _test(Phi, kind)]
    sol = least_squares(res, np.r_[x0, float(p0)], jac="3-point", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200)
    u = sol.x
    rhs, jac = system(u[-1])
    Phi = monodromy(rhs, jac, u[:n], period(u[-1]), rtol=rtol, atol=atol)
    return {"value": float(u[-1]), "x0": u[:n].copy(), "period": float(period(u[-1])),
            "multipliers": _sorted_eigs(Phi), "residual": float(np.max(np.abs(res(u))))}


def shoot_bifurcation_autonomous(system, x0, T0, p0, fix_index: int, kind: str = "period-doubling",
                                 rtol: float = 1e-12, atol: float = 1e-12):
    """Period doubling of an autonomous periodic orbit by single shooting.

    Unknowns: ``x0`` without ``x0[fix_index]`` (held: the Poincaré section), the period and the
    parameter; equations: ``phi_T(x0) - x0 = 0`` and ``det(Phi + I) = 0``.

    Parameters
    ----------
    system : callable ``p -> (rhs, jac)``
    x0 : array_like, shape (n,)
    T0, p0 : float
        Guesses of the period and the parameter.
    fix_index : int
    kind : {"period-doubling"}

    Returns
    -------
    tuple
        ``(value, x0 (n,), period, multipliers (n,), residual)``.
    """
    if kind != "period-doubling":
        raise ValueError(f"Expected `kind` = 'period-doubling' for an autonomous orbit, got {kind!r}")
    x0 = np.asarray(x0, float)
    n = x0.size
    free = [i for i in range(n) if i != fix_index]

    def state(u):
        x = x0.copy()
        x[free] = u[:n - 1]
        return x

    def res(u):
        rhs, jac = system(u[-1])
        x = state(u)
        xT, Phi = flow_and_monodromy(rhs, jac, x, u[-2], rtol=rtol, atol=atol)
        return np.r_[xT - x, _test(Phi, kind)]
    sol = least_squares(res, np.r_[x0[free], float(T0), float(p0)], jac="3-point", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=200)
    u = sol.x
    rhs, jac = system(u[-1])
    Phi = monodromy(rhs, jac, state(u), u[-2], rtol=rtol, atol=atol)
    return float(u[-1]), state(u), float(u[-2]), _sorted_eigs(Phi), float(np.max(np.abs(res(u))))


def shoot_symmetry_breaking_forced(system, x0, p0, period, rtol: float = 1e-12, atol: float = 1e-12):
    """Symmetry-breaking pitchfork of a Z2-symmetric forced response, ``f(-x, t + T/2) = -f(x, t)``
    (e.g. the Duffing oscillator with odd restoring force): the symmetric orbits are the fixed
    points of the half-period map ``G(x0) = -phi_{T/2}(x0)``, ``Phi_T = (dG)^2``; they lose the
    symmetry where ``dG = -Phi_{T/2}`` has the eigenvalue -1 (a period doubling of ``G``; a +1 of
    ``Phi_T`` while the symmetric branch does not turn).  Unknowns (x0, p); equations
    ``-phi_{T/2}(x0) - x0 = 0`` and ``det(Phi_{T/2} - I) = 0`` (regular there, unlike the
    full-period system).

    Returns
    -------
    dict
        ``value``, ``x0``, ``period``, ``multipliers`` (of the full monodromy ``Phi_{T/2}^2``),
        ``half_multipliers`` (of ``dG``), ``residual``.
    """
    x0 = np.asarray(x0, float)
    n = x0.size

    def res(u):
        rhs, jac = system(u[-1])
        xh, Ph = flow_and_monodromy(rhs, jac, u[:n], 0.5 * period(u[-1]), rtol=rtol, atol=atol)
        return np.r_[-xh - u[:n], np.linalg.det(Ph - np.eye(n))]
    sol = least_squares(res, np.r_[x0, float(p0)], jac="3-point", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=200)
    u = sol.x
    rhs, jac = system(u[-1])
    Ph = monodromy(rhs, jac, u[:n], 0.5 * period(u[-1]), rtol=rtol, atol=atol)
    return {"value": float(u[-1]), "x0": u[:n].copy(), "period": float(period(u[-1])),
            "multipliers": _sorted_eigs(Ph @ Ph), "half_multipliers": _sorted_eigs(-Ph),
            "residual": float(np.max(np.abs(res(u))))}


def duffing_system(zeta: float = 0.05, kappa: float = 1.0, gamma: float = 0.1, P: float = 0.18):
    """``Omega -> (rhs, jac)`` of ``q'' + zeta q' + kappa q + gamma q^3 = P cos(Omega t)`` in numpy
    (for :func:`shoot_bifurcation_forced`; ``period = 2 pi / Omega``)."""
    def system(Om):
        def rhs(t, s):
            q, v = s
            return np.array([v, P * np.cos(Om * t) - zeta * v - kappa * q - gamma * q ** 3])

        def jac(t, s):
            return np.array([[0.0, 1.0], [-kappa - 3 * gamma * s[0] ** 2, -zeta]])
        return rhs, jac
    return system


def forced_vanderpol_system(mu: float = 0.2, P: float = 0.5):
    """``Omega -> (rhs, jac)`` of ``x'' - mu (1 - x^2) x' + x = P cos(Omega t)`` in numpy."""
    def system(Om):
        def rhs(t, s):
            x, v = s
            return np.array([v, mu * (1 - x ** 2) * v - x + P * np.cos(Om * t)])

        def jac(t, s):
            x, v = s
            return np.array([[0.0, 1.0], [-2 * mu * x * v - 1.0, mu * (1 - x ** 2)]])
        return rhs, jac
    return system


def pitchfork_rhs(mu: float = 0.5, lam: float = 2.0):
    """numpy right-hand side of the pitchfork test oscillator
    (:func:`problems.rossler.pitchfork_oscillator`)."""
    def rhs(t, s):
        x, v, z = s
        return np.array([v, mu * (1 - x ** 2 + z ** 2) * v - x, (lam - x ** 2) * z - z ** 3])
    return rhs


def pitchfork_reference(mu: float = 0.5, rtol: float = 1e-12, atol: float = 1e-12):
    """Branch point of the pitchfork test oscillator (:func:`problems.rossler.pitchfork_oscillator`)
    by shooting and quadrature: on the invariant plane ``z = 0`` the orbit is the Van der Pol
    cycle (period ``T``), whose transverse multiplier is ``exp(int_0^T (lam - x^2) dt)``; it
    crosses +1 at ``lam* = (1/T) int_0^T x^2 dt``.

    Returns
    -------
    lam : float
    period : float
    x0 : ndarray, shape (2,)
        A point of the cycle (``v = 0``).
    """
    from .periodic import shoot_autonomous

    def rhs(t, s):
        x, v = s
        return [v, mu * (1 - x ** 2) * v - x]
    x0, T, defect = shoot_autonomous(rhs, [2.0, 0.0], 2 * np.pi * (1 + mu ** 2 / 16), fix_index=1)
    if defect > 1e-10:
        raise RuntimeError(f"Van der Pol shooting did not converge (defect {defect:.1e})")

    def quad(t, s):
        return [s[1], mu * (1 - s[0] ** 2) * s[1] - s[0], s[0] ** 2]
    q = solve_ivp(quad, (0, T), [x0[0], x0[1], 0.0], method="DOP853", rtol=rtol, atol=atol).y[2, -1]
    return float(q / T), float(T), np.asarray(x0, float)
