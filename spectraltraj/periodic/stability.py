"""Stability of periodic solutions: Floquet multipliers and Hill's method.

Both work on the linearisation ``y' = A(t) y`` about a :class:`PeriodicSolution`:

* states only (``A = df/dx``) when the problem has no attitude, or when neither ``f`` nor
  ``omega`` depend on the attitude (the attitude is then slaved to the states, e.g. the
  torque-free body);
* otherwise in tangent coordinates ``(dx, dtheta)`` with ``dR = R skew(dtheta)``:
  ``dx' = f_x dx + f_R vec(R skew(dtheta))``,
  ``dtheta' = -omega x dtheta + omega_x dx + omega_R vec(R skew(dtheta))``.

:func:`floquet_multipliers` integrates the variational equations along the orbit
(DOP853, tight tolerances) and returns the eigenvalues of the monodromy matrix.
:func:`hill_exponents` takes the eigenvalues ``lambda`` of the Hill matrix
``blockdiag(A(t_j)) - D kron I`` (the harmonic-balance Jacobian in physical units,
``D`` the Fourier differentiation matrix for the period); of its ``M n``
eigenvalues, which repeat the ``n`` Floquet exponents shifted by ``i k 2 pi / T``,
it keeps the ``n`` whose eigenvectors are the most "low-frequency": the centroid of
the energy over the signed harmonic index, ``|sum l |c_l|^2| / sum |c_l|^2``, closest to 0
(the symmetry criterion of Lazarus & Thomas 2010; a copy shifted by ``i m 2 pi/T`` has
its centroid moved by ``m``), ties broken by the smallest ``|Im lambda|``.  An even grid is
resampled to M + 1 points (its Nyquist mode makes the Hill matrix degenerate).  Multipliers are ``exp(lambda T)``.
"""
from __future__ import annotations

from typing import Optional

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spectraltraj.basis import Fourier
from spectraltraj.kinematics import skew

__all__ = ["floquet_multipliers", "hill_exponents", "is_stable", "linearization", "trivial_multipliers",
           "nontrivial_multipliers", "multiplier_pairs"]


def linearization(solution):
    """CasADi function ``A(t, y)`` of the linearised dynamics about a solution.

    Parameters
    ----------
    solution : PeriodicSolution

    Returns
    -------
    A : casadi.Function
        ``(t, y) -> (n, n)``, ``y`` = states (and the 9 column-major attitude entries).
    n : int
        Dimension of the linearisation (nx, or nx + 3 in tangent coordinates).
    rhs : casadi.Function
        ``(t, y) -> y'`` of the full state.
    """
    tr = solution.transcription
    fns = tr.fns
    if tr.axis is not None and _attitude_coupled(fns):
        raise ValueError("stability of a precessing attitude coupled to the dynamics is not supported")
    e = solution.rhs_expression()
    nu = solution.problem.nu  # the linearisation of the free motion: controls at zero
    sub = (lambda ex: ca.substitute(ex, e["u"], ca.DM.zeros(nu))) if nu else (lambda ex: ex)
    t, x, r, y, f, rhs = e["t"], e["x"], e["r"], e["y"], sub(e["f"]), sub(e["rhs"])
    nx = solution.problem.nx
    if solution.R is None or not _attitude_coupled(fns):
        A = ca.jacobian(f, x)
        n = nx
    else:
        w = sub(e["omega"])
        Rm = ca.reshape(r, 3, 3)
        dx = ca.SX.sym("dx", nx)
        dth = ca.SX.sym("dth", 3)
        dR = ca.vec(ca.mtimes(Rm, skew(dth)))
        d = ca.vertcat(dx, dth)
        ddx = ca.jtimes(f, x, dx) + ca.jtimes(f, r, dR)
        ddth = -ca.cross(w, dth) + ca.jtimes(w, x, dx) + ca.jtimes(w, r, dR)
        A = ca.jacobian(ca.vertcat(ddx, ddth), d)
        n = nx + 3
    return ca.Function("A", [t, y], [A]), n, ca.Function("rhs", [t, y], [rhs])


def _attitude_coupled(fns) -> bool:
    f = fns.f
    ins = [f.sx_in(i) for i in range(f.n_in())]
    dep = bool(ca.depends_on(f.call(ins)[0], ins[4]))
    if fns.omega is not None:
        dep = dep or bool(ca.depends_on(fns.omega.call(ins)[0], ins[4]))
    return dep


def floquet_multipliers(solution, rtol: float = 1e-12, atol: float = 1e-12, return_monodromy: bool = False):
    """Floquet multipliers from the monodromy matrix (variational equations, DOP853) over the
    period of the orbit (``solution.orbit_period``: ``span T`` on a state-only ``span``-period grid).

    Parameters
    ----------
    solution : PeriodicSolution
    rtol, atol : float
        Integrator tolerances.
    return_monodromy : bool

    Returns
    -------
    multipliers : ndarray, shape (n,), complex
        Sorted by decreasing modulus.
    monodromy : ndarray, shape (n, n)
        Only if ``return_monodromy``.
    """
    A, n, rhs = linearization(solution)
    ny = int(rhs.size1_out(0))
    ts, ys, Ph = ca.SX.sym("t"), ca.SX.sym("y", ny), ca.SX.sym("P", n, n)
    G = ca.Function("var", [ts, ca.vertcat(ys, ca.vec(Ph))],
                    [ca.vertcat(rhs(ts, ys), ca.vec(ca.mtimes(A(ts, ys), Ph)))])
    y0 = np.r_[solution.initial_value(), np.eye(n).ravel(order="F")]
    t0 = solution.problem.t0_value
    sol = solve_ivp(lambda t, y: np.asarray(G(t, y)).ravel(), (t0, t0 + solution.orbit_period), y0,
                    method="DOP853", rtol=rtol, atol=atol)
    Phi = sol.y[ny:, -1].reshape(n, n, order="F")
    mult = np.linalg.eigvals(Phi)
    mult = mult[np.argsort(-np.abs(mult))]
    return (mult, Phi) if return_monodromy else mult


def hill_exponents(solution, return_all: bool = False):
    """Floquet exponents and multipliers by Hill's method.

    Parameters
    ----------
    solution : PeriodicSolution
    return_all : bool
        Also return all M n eigenvalues of the Hill matrix.

    Returns
    -------
    exponents : ndarray, shape (n,), complex
        The ``n`` selected Floquet exponents (imaginary parts reduced to the fundamental
        strip ``(-pi/T, pi/T]``), ``T = solution.orbit_period`` (``span`` times the problem's
        period on a state-only ``span``-period grid, whose M points then cover one period of the orbit).
    multipliers : ndarray, shape (n,), complex
        ``exp(exponents T)``, sorted by decreasing modulus (consistent with
        :func:`floquet_multipliers`, the monodromy over ``T``).
    eigenvalues : ndarray, shape (M n,), complex
        Only if ``return_all``.
    """
    A, n, _ = linearization(solution)
    M = solution.points
    tr = solution.transcription
    if tr.span != getattr(tr, "orbit_span", 1):
        raise ValueError("Hill's method needs a grid over one period of the orbit (an attitude on a "
                         f"{tr.span}-period grid is not)")
    T = solution.orbit_period  # = span * period: the grid covers one period of the orbit
    if M % 2 == 0:
        # an even grid carries the Nyquist mode, which D cannot see (D (-1)^j = 0): its copies
        # of the exponents are degenerate with the central ones.  Use the odd grid M + 1,
        # sampling the trigonometric interpolant of the solution.
        M += 1
        tt = solution.problem.t0_value + T * np.arange(M) / M
        y = solution(tt)
        if solution.R is not None:
            y = np.hstack([y, np.transpose(solution.attitude(tt), (0, 2, 1)).reshape(M, 9)])
    else:
        tt, y = solution.t, _node_states(solution)
    Aj = np.asarray(A.map(M)(tt, y.T))  # (n, n*M)
    Aj = Aj.reshape(n, M, n).transpose(1, 0, 2)
    D = Fourier(M, period=T).D
    H = -np.kron(D, np.eye(n))
    for j in range(M):
        H[j * n:(j + 1) * n, j * n:(j + 1) * n] += Aj[j]
    lam, V = np.linalg.eig(H)
    C = np.fft.fft(V.reshape(M, n, -1), axis=0)  # (M, n, Mn) harmonic content of each eigenvector
    l = np.fft.fftfreq(M, d=1.0 / M)
    if M % 2 == 0:
        l[M // 2] = 0.0  # the Nyquist mode is its own alias: no direction
    E = np.sum(np.abs(C) ** 2, axis=1)  # (M, Mn)
    centroid = (l @ E) / np.sum(E, axis=0)
    w = 2 * np.pi / T
    order = np.lexsort((np.abs(lam.imag), np.abs(centroid)))
    pick = []
    for k in order:
        dup = False
        for j in pick:  # a copy shifted by i m w (m != 0) of an exponent already taken
            m = np.round((lam[k].imag - lam[j].imag) / w)
            if m != 0 and abs(lam[k] - lam[j] - 1j * m * w) <= 1e-6 * (1 + abs(lam[j])):
                dup = True
                break
        if not dup:
            pick.append(k)
        if len(pick) == n:
            break
    ex = lam[np.array(pick)]
    ex = ex.real + 1j * (ex.imag - w * np.round(ex.imag / w))
    mult = np.exp(ex * T)
    order = np.argsort(-np.abs(mult))
    out = (ex[order], mult[order])
    return out + (lam,) if return_all else out


def _node_states(solution):
    y = solution.x
    if solution.R is not None:
        y = np.hstack([y, np.transpose(solution.R, (0, 2, 1)).reshape(solution.points, 9)])
    return y


def trivial_multipliers(solution) -> int:
    """How many Floquet multipliers of a solution are trivially 1: ``problem.orbit
    .trivial_multipliers`` when the problem says (a conservative family: the time shift and
    each integral, e.g. 2 for the CR3BP, 3 with a Sundman clock), else 1 for an autonomous
    problem (the time shift) and 0 for a forced one."""
    n = solution.problem.orbit.trivial_multipliers
    if n is not None:
        return int(n)
    return 1 if solution.transcription.autonomous else 0


def nontrivial_multipliers(multipliers, trivial: int) -> np.ndarray:
    """The multipliers without the ``trivial`` ones closest to 1 (removed one at a time)."""
    m = np.asarray(multipliers, complex)
    for _ in range(min(int(trivial), m.size)):
        m = np.delete(m, int(np.argmin(np.abs(m - 1))))
    return m


def multiplier_pairs(multipliers) -> list:
    """JSON-ready ``[[re, im], ...]`` of complex multipliers."""
    return [[float(np.real(x)), float(np.imag(x))] for x in np.asarray(multipliers)]


def is_stable(multipliers, autonomous: bool, tol: float = 1e-5, trivial: Optional[int] = None) -> bool:
    """True if every non-trivial multiplier lies in the closed unit disk up to ``tol``.

    ``trivial`` multipliers closest to 1 are removed first (default: 1 for autonomous systems,
    0 otherwise; see :func:`trivial_multipliers`) -- for a conservative family the Jordan
    partners of the trivial pair split by the integration error around 1 and must not decide."""
    m = nontrivial_multipliers(multipliers, (1 if autonomous else 0) if trivial is None else trivial)
    return bool(np.all(np.abs(m) <= 1 + tol))
