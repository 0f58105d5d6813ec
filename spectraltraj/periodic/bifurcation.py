"""Bifurcations of periodic orbits along a continued branch: test functions, refinement,
classification and the data needed to switch branches.

Test functions (evaluated at every accepted point of :func:`~.continuation.continuation`):

* **fold** (limit point): the parameter component of the unit tangent ``v`` of the branch in
  the scaled ``(z, lam)`` space changes sign;
* **branch point** (e.g. a symmetry-breaking pitchfork): ``sign det [J; v^T]`` with ``J = [J_z
  J_lam]`` the extended Jacobian of the harmonic-balance equations.  ``[J; v^T]`` is regular at
  regular points *and at folds*, singular exactly where the null space of ``J`` becomes 2-D,
  so the sign changes at a branch point and not at a fold.  The trivial multipliers at +1 of
  autonomous (time shift) and conservative (time shift and the integral) problems do not
  enter: the transcription's phase condition and unfolding parameter remove them from ``J_z``;
* **period doubling**: ``sign det H_-`` with ``H_- = blockdiag(A(t_j)) - kron(D_-, I)`` the Hill
  operator on *T-antiperiodic* functions (``u(t + T) = -u(t)``: the half-integer harmonics of the
  doubled span), sampled on an even number ``N`` of points of one period (``D_-`` the
  spectral differentiation of the half-integer harmonics ``k + 1/2``, ``k < N/2``, which ``N``
  points represent exactly).  ``H_-`` is real and singular exactly when a Floquet multiplier
  is -1; complex eigenvalues come in conjugate pairs, so the sign changes when a real
  multiplier passes through -1;
* **Neimark-Sacker**: ``prod_{i<j} (mu_i mu_j - 1)`` over the (Hill) multipliers (the
  trivial one of an autonomous problem removed), refined on ``|mu| - 1`` of the complex
  pair nearest the unit circle.  Skipped for volume-preserving (conservative) problems — every multiplier of a
  conservative system comes with its reciprocal, the elliptic ones sit *on* the unit circle, and
  the product is identically ~0 — recognised by ``|prod mu| = 1`` (Liouville) at the first point
  or by ``problem.orbit.conservative``.

Symmetry-breaking pitchforks are exact branch points only if the *discrete* equations keep the
symmetry: ``z -> -z`` type symmetries (the CR3BP halo bifurcation) are kept on any grid, but a
symmetry with a half-period time shift (``(q, t) -> (-q, t + T/2)`` of the forced Duffing
oscillator) only on an even grid, where ``t + T/2`` is a shift by ``M/2`` nodes; on an odd grid
aliasing breaks it at the truncation level, the pitchfork is slightly imperfect and may be
missed or stepped across.  Two crossings of one test function within one step cancel (not
detected): keep the steps small where bifurcations are dense.

Refinement: a sign change between two points is located by Brent's method on the test
function along the branch (each evaluation: a corrector solve on the hyperplane
``v0 . (y - y0) = s`` of the bracket's first point), with smooth bordered scalars ``g`` in
place of the determinants (``[A b; c^T 0] [w; g] = [0; 1]``, ``b, c`` the smallest singular
vectors of ``A`` at the bracket), then Newton on a regular augmented system: for folds the minimally augmented system
``r(z, lam) = 0, g(z, lam) = 0`` (``g`` of ``J_z``; its gradient by a central difference of the
Jacobian along the null vector), for branch points the Moore-Keller system
``r + beta psi = 0, J^T psi = 0, |psi| = 1`` (regular at a simple branch point, where the
arclength corrector used by the bracketing is singular).  Where the determinant sign changes
but the bordered scalar does not (borders from too far away), the bracket is first shrunk by
bisection on the sign.  The refined orbit is re-integrated (``verify``) and its
multipliers computed by monodromy (:func:`floquet_multipliers`) and Hill's method.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.optimize import brentq

from spectraltraj.basis import Fourier

from .solution import PeriodicSolution
from .stability import floquet_multipliers, hill_exponents, linearization, multiplier_pairs

__all__ = ["BifurcationPoint", "BIFURCATION_TYPES", "MULTIPLIER_CHECK_TOL", "parse_detect", "is_conservative", "antiperiodic_hill_operator",
           "bordered_scalar", "period_doubling_mode"]

#: the bifurcation types detected along a branch
BIFURCATION_TYPES = ("fold", "branch-point", "period-doubling", "neimark-sacker")

#: largest distance of the critical monodromy multiplier from +1 / -1 / the unit circle for
#: ``extra['multiplier_check']`` (loose: at the Lyapunov -> halo branch point of the CR3BP four
#: multipliers sit at +1 in a Jordan-like cluster and move by ~sqrt(perturbation))
MULTIPLIER_CHECK_TOL = 1e-4

#: a refined branch point / period doubling must make its matrix singular to this relative level
#: (smallest over largest singular value), else ``refined`` is False
SINGULAR_TOL = 1e-9


@dataclass
class BifurcationPoint:
    """A detected and refined bifurcation of a branch of periodic orbits.

    Attributes
    ----------
    type : {"fold", "branch-point", "period-doubling", "neimark-sacker"}
    parameter : str
        The continuation parameter.
    value : float
        Refined parameter value.
    solution : PeriodicSolution
        Refined orbit at the point (re-integrated: ``solution.success``, ``solution.defect``).
    multipliers : ndarray, shape (n,), complex
        Floquet multipliers by monodromy (:func:`floquet_multipliers`), by decreasing modulus.
    hill_multipliers : ndarray, shape (n,), complex
        The same by Hill's method (:func:`hill_exponents`).
    index : int
        The point lies between ``branch.points[index - 1]`` and ``branch.points[index]``.
    tangent : ndarray, shape (nz + 1,) or None
        Branch tangent at the point in the ``(z, lam)`` coordinates of the transcription
        (unit length in the scaled norm ``sum_X z^2 / M + sum_rest z^2 + lam^2``).
    direction : ndarray or None
        Bifurcating direction, for :func:`continuation(..., switch_at=point)`:
        branch point: shape (nz + 1,), the vector of the 2-D null space of ``[J_z J_lam]``
        orthogonal to ``tangent`` (same coordinates and norm); period doubling: shape
        (M, nx), the Floquet mode of the multiplier -1 at the orbit's nodes (over
        ``[T, 2T)`` it is the negative, ``T`` the orbit's period ``solution.orbit_period``),
        unit RMS; None otherwise.
    refined : bool
        The refinement converged: Brent bracket below ``1e-13`` in the scaled arclength (and,
        for folds, the augmented Newton converged; for branch points / period doublings, the
        extended Jacobian / antiperiodic Hill operator singular to :data:`SINGULAR_TOL`), and the
        orbit verified.
    test_value : float
        Final value of the test function: the bordered scalar (fold: of ``J_z`` after the
        augmented Newton; period doubling: of the antiperiodic Hill operator), the relative
        smallest singular value of ``[J_z J_lam]`` (branch point), ``|mu| - 1`` (Neimark-Sacker).
    extra : dict
        ``"interval"`` (parameter values of the bracketing points), ``"arclength"`` (scaled,
        from the first one), ``"singular_values"`` (smallest ones of the extended Jacobian at a
        branch point), ``"critical_multiplier"`` (monodromy) and ``"multiplier_check"`` (it is
        within :data:`MULTIPLIER_CHECK_TOL` of +1 / -1 / the unit circle), ``"augmented_newton"``
        (folds), ``"mode_sigma"`` (period doubling: relative smallest singular value of the
        antiperiodic Hill operator).
    """

    type: str
    parameter: str
    value: float
    solution: PeriodicSolution
    multipliers: np.ndarray
    hill_multipliers: np.ndarray
    index: int
    tangent: Optional[np.ndarray] = None
    direction: Optional[np.ndarray] = None
    refined: bool = False
    test_value: float = float("nan")
    extra: dict = field(default_factory=dict)

    @property
    def period(self) -> float:
        """The orbit's period in the problem's time (:attr:`PeriodicSolution.physical_period`)."""
        return float(self.solution.physical_period)

    @property
    def amplitude(self) -> float:
        return float(self.solution.amplitude())

    def critical_multiplier(self, hill: bool = False) -> complex:
        """The multiplier that crosses: nearest +1 (fold, branch point; for an autonomous
        problem the trivial one is removed first), nearest -1 (period doubling), nearest the
        unit circle among the complex ones (Neimark-Sacker)."""
        m = np.asarray(self.hill_multipliers if hill else self.multipliers, complex)
        return critical_multiplier(m, self.type, self.solution.transcription.autonomous)

    def to_dict(self) -> dict:
        """JSON-ready record."""
        pair = multiplier_pairs
        return {"type": self.type, "parameter": self.parameter, "value": float(self.value),
                "period": self.period, "amplitude": self.amplitude, "multipliers": pair(self.multipliers),
                "hill_multipliers": pair(self.hill_multipliers), "refined": bool(self.refined),
                "index": int(self.index), "test_value": float(self.test_value),
                "multiplier_check": self.extra.get("multiplier_check"),
                "hill_monodromy_difference": self.extra.get("hill_monodromy_difference"),
                "note": self.extra.get("note")}

    def __repr__(self):
        return (f"BifurcationPoint({self.type!r}, {self.parameter}={self.value:.12g}, period={self.period:.10g}, "
                f"refined={self.refined})")


def critical_multiplier(m, kind: str, autonomous: bool) -> complex:
    m = np.asarray(m, complex)
    if kind in ("fold", "branch-point"):
        if autonomous and m.size > 1:
            m = np.delete(m, int(np.argmin(np.abs(m - 1))))
        return complex(m[int(np.argmin(np.abs(m - 1)))])
    if kind == "period-doubling":
        return complex(m[int(np.argmin(np.abs(m + 1)))])
    cplx = m[np.abs(m.imag) > 1e-10]
    if cplx.size == 0:
        return complex("nan")
    return complex(cplx[int(np.argmin(np.abs(np.abs(cplx) - 1)))])


def parse_detect(detect, conservative: bool = False) -> tuple:
    """The bifurcation types to detect from ``continuation(detect=...)``.

    ``True``: all of :data:`BIFURCATION_TYPES` (without "neimark-sacker" for a conservative
    problem); ``False`` / ``None``: none; an iterable (or a single name): those types.
    """
    if detect is None or detect is False:
        return ()
    if detect is True:
        return tuple(t for t in BIFURCATION_TYPES if not (conservative and t == "neimark-sacker"))
    items = [detect] if isinstance(detect, str) else list(detect)
    for t in items:
        if t not in BIFURCATION_TYPES:
            raise ValueError(f"Expected `detect` types in {BIFURCATION_TYPES}, got {t!r}")
    return tuple(t for t in BIFURCATION_TYPES if t in items)


# ---------------------------------------------------------------------------- linear algebra
def bordered_scalar(A, b, c) -> float:
    """``g`` of ``[A b; c^T 0] [w; g] = [0; 1]`` (``A`` square): a smooth scalar that vanishes
    exactly where ``A`` is singular (``g = -det A / det [A b; c^T 0]`` up to the sign)."""
    A = A.toarray() if sp.issparse(A) else np.asarray(A, float)
    n = A.shape[0]
    B = np.zeros((n + 1, n + 1))
    B[:n, :n] = A
    B[:n, n] = b
    B[n, :n] = c
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    return float(sla.solve(B, rhs, check_finite=False)[-1])


def _borders(A):
    """Left and right singular vectors of the smallest singular value of ``A`` (and all of them)."""
    A = A.toarray() if sp.issparse(A) else np.asarray(A, float)
    U, S, Vt = np.linalg.svd(A)
    return U[:, -1], Vt[-1], S


def _det_sign(A) -> float:
    A = A.toarray() if sp.issparse(A) else np.asarray(A, float)
    s, _ = np.linalg.slogdet(A)
    return float(np.real(s))


def _antiperiodic_D(N: int, T: float) -> np.ndarray:
    """Spectral differentiation of T-antiperiodic functions on ``N`` (even) points of
    ``[0, T)``: the 2N-point Fourier matrix of the doubled span folded with ``u_{j+N} = -u_j``."""
    D2 = Fourier(2 * N, period=2 * T).D
    return D2[:N, :N] - D2[:N, N:]


def _points_for(sol) -> int:
    M = sol.points
    return M + 1 if M % 2 else M


def antiperiodic_hill_operator(sol: PeriodicSolution, N: Optional[int] = None, lin=None):
    """Hill operator on T-antiperiodic functions, ``blockdiag(A(t_j)) - kron(D_-, I_n)``
    (``T = sol.orbit_period``: on a state-only ``span``-period grid the orbit's period ``span``
    times the problem's).

    Parameters
    ----------
    sol : PeriodicSolution
    N : int, optional
        Even number of sample points over one period (default: M, or M + 1 for odd M).
    lin : tuple, optional
        ``linearization(sol)`` if already built.

    Returns
    -------
    H : ndarray, shape (N n, N n)
    t : ndarray, shape (N,)
    n : int
        Dimension of the linearisation.
    """
    N = _points_for(sol) if N is None else int(N)
    if N % 2:
        raise ValueError(f"Expected an even `N`, got {N}")
    tr = sol.transcription
    if tr.span != getattr(tr, "orbit_span", 1):
        raise ValueError("the period-doubling test needs a grid over one period of the orbit")
    A, n, _ = lin if lin is not None else linearization(sol)
    T = sol.orbit_period
    tt = sol.problem.t0_value + T * np.arange(N) / N
    y = sol(tt)
    if sol.R is not None:
        y = np.hstack([y, np.transpose(sol.attitude(tt), (0, 2, 1)).reshape(N, 9)])
    Aj = np.asarray(A.map(N)(tt, y.T)).reshape(n, N, n).transpose(1, 0, 2)
    H = -np.kron(_antiperiodic_D(N, T), np.eye(n))
    for j in range(N):
        H[j * n:(j + 1) * n, j * n:(j + 1) * n] += Aj[j]
    return H, tt, n


def period_doubling_mode(sol: PeriodicSolution, N: Optional[int] = None):
    """Floquet mode of the multiplier -1 (the null vector of :func:`antiperiodic_hill_operator`).

    Returns
    -------
    mode : callable ``t -> (len(t), n)``
        T-antiperiodic trigonometric interpolant of the mode (unit RMS over a period).
    sigma : float
        Relative smallest singular value of the operator (~0 at a period doubling).
    """
    H, tt, n = antiperiodic_hill_operator(sol, N)
    N = tt.size
    U, S, Vt = np.linalg.svd(H)
    u = Vt[-1].reshape(N, n)
    u = u / np.sqrt(np.mean(np.sum(u ** 2, axis=1)))
    k = np.unravel_index(np.argmax(np.abs(u)), u.shape)
    u = u * np.sign(u[k])
    T = sol.orbit_period
    basis = Fourier(2 * N, period=2 * T)
    vals = np.vstack([u, -u])
    t0 = sol.problem.t0_value

    def mode(t):
        t = np.atleast_1d(np.asarray(t, float)) - t0
        return basis.interpolation_matrix(t) @ vals
    return mode, float(S[-1] / S[0])


# ---------------------------------------------------------------------------- test functions
def is_conservative(sol: PeriodicSolution) -> bool:
    """Volume-preserving flow (``|prod mu| = 1``, Liouville) or ``problem.orbit.conservative``."""
    said = sol.problem.orbit.conservative
    if said is not None:
        return bool(said)
    try:
        m = sol.floquet if sol.floquet is not None else hill_exponents(sol)[1]
    except ValueError:
        return False
    return bool(abs(np.sum(np.log(np.abs(np.asarray(m, complex))))) < 1e-7)


def _ns_value(m, autonomous: bool) -> float:
    """``prod_{i<j} (mu_i mu_j - 1)`` over the multipliers (the trivial one of an autonomous
    problem removed): real, continuous when two real multipliers collide and become complex,
    zero when a complex pair reaches the unit circle (or at a neutral saddle ``mu_i mu_j = 1``,
    which the refinement rejects: it follows a complex pair)."""
    m = np.asarray(m, complex)
    if autonomous and m.size:
        m = np.delete(m, int(np.argmin(np.abs(m - 1))))
    i, j = np.triu_indices(m.size, 1)
    return float(np.real(np.prod(m[i] * m[j] - 1.0))) if i.size else 1.0


def test_values(curve, y, v, xref, sol, kinds) -> dict:
    """Sign-carrying test values at an accepted point (see the module docstring); a type whose
    test does not apply (period doubling / Neimark-Sacker without a one-period linearisation,
    e.g. the quaternion metric on 2T or a precessing attitude coupled to the dynamics) is left out."""
    out = {}
    if "fold" in kinds:
        out["fold"] = float(v[-1])
    if "branch-point" in kinds:
        J = curve.scaled_jacobian(y, xref)
        if J.shape[0] + 1 == J.shape[1]:  # square equations (Newton); not for least squares
            out["branch-point"] = _det_sign(sp.vstack([J, sp.csr_matrix(v[None, :])]))
    if "period-doubling" in kinds:
        try:
            out["period-doubling"] = _det_sign(antiperiodic_hill_operator(sol)[0])
        except ValueError:  # no linearisation / not a one-period grid: not tested
            pass
    if "neimark-sacker" in kinds:
        try:
            m = sol.floquet if sol.floquet is not None else hill_exponents(sol)[1]
            out["neimark-sacker"] = _ns_value(m, curve.autonomous)
        except ValueError:
            pass
    return out


def changed(prev: dict, new: dict) -> list:
    """Types whose test value changed sign between two points (in BIFURCATION_TYPES order)."""
    return [k for k in BIFURCATION_TYPES if k in prev and k in new and np.sign(prev[k]) != np.sign(new[k])]


# ---------------------------------------------------------------------------- refinement
def refine(curve, kind: str, y0, v0, xref, y1, index: int, tol_s: float = 1e-13) -> Optional[BifurcationPoint]:
    """Locate the ``kind`` bifurcation between the points ``y0`` (tangent ``v0``) and ``y1``.

    ``curve`` is the continuation's equation object (``scale``, ``correct``,
    ``tangent``, ``scaled_jacobian``, ``full``, ``unpack``, ``parameter``).  Returns None if the
    test function shows no sign change along the re-corrected branch (a spurious detection).
    """
    sq = curve.scale
    yh0 = sq * y0
    s1 = float(v0 @ (sq * y1 - yh0))
    cache = {s1: np.array(y1, float)}  # the accepted end point (a fresh correction near a branch
    # point may land on the other branch)

    def point(s):
        key = float(s)
        if key not in cache:
            cache[key] = None
            if s == 0.0:
                cache[key] = y0.copy()
            else:  # warm start from the nearest corrected point, else from the predictor
                for start in (_start_for(s), None):
                    yc, ok, _ = curve.correct(yh0 + s * v0, v0, xref, start=start, max_iter=30)
                    if ok:
                        cache[key] = yc
                        break
        if cache[key] is None:
            raise _NoPoint(f"no corrector convergence at s = {s}")
        return cache[key]

    def _start_for(s):  # warm start: the corrected point of the nearest evaluated s
        best = None
        for k, yk in list(cache.items()):
            if yk is not None and (best is None or abs(k - s) < abs(best[0] - s)):
                best = (k, yk)
        if best is None:
            return None
        return best[1] + (s - best[0]) * v0 / sq

    if kind in ("branch-point", "period-doubling"):
        if kind == "branch-point":
            def A_of(s):
                y = point(s)
                return sp.vstack([curve.scaled_jacobian(y, xref), sp.csr_matrix(v0[None, :])]).toarray()
        else:
            N = _points_for(curve.unpack(y0, xref))

            def A_of(s):
                return antiperiodic_hill_operator(curve.unpack(point(s), xref), N)[0]
        try:
            # branch points are polished by Newton on the Moore-Keller system: a coarse bracket will do
            bp = kind == "branch-point"
            found = _locate_singular(A_of, 0.0, s1, tol_s, coarse=1e-3 * abs(s1) if bp else 0.0, brent=not bp)
        except (_NoPoint, ValueError, np.linalg.LinAlgError):
            return None
        if found is None:
            return None
        s_star, G, ok = found
    else:
        if kind == "fold":
            def G(s):
                y = point(s)
                return curve.tangent(y, xref, v0)[-1]
        elif kind == "neimark-sacker":
            def G(s):
                m = hill_exponents(curve.unpack(point(s), xref))[1]
                cm = critical_multiplier(m, kind, curve.autonomous)
                return float(abs(cm) - 1.0) if np.isfinite(cm) else float("nan")
        else:  # pragma: no cover - validated by parse_detect
            raise ValueError(f"Expected `kind` in {BIFURCATION_TYPES}, got {kind!r}")
        try:
            g0, g1 = G(0.0), G(s1)
        except (_NoPoint, ValueError, np.linalg.LinAlgError):
            return None
        if not (np.isfinite(g0) and np.isfinite(g1)) or np.sign(g0) == np.sign(g1):
            return None
        try:
            s_star, rr = brentq(G, 0.0, s1, xtol=tol_s, rtol=4 * np.finfo(float).eps, maxiter=100,
                                full_output=True)
            ok = rr.converged
        except (_NoPoint, ValueError, np.linalg.LinAlgError):
            return None
    try:
        y = point(s_star)
    except _NoPoint:
        return None
    gval = float(G(s_star))
    tangent = curve.tangent(y, xref, v0) if kind != "branch-point" else None
    direction = None
    extra = {"interval": [float(y0[-1]), float(y1[-1])], "arclength": float(s_star)}
    if kind == "fold":
        yn, gn, conv = _fold_newton(curve, y, xref, tangent)
        if conv:
            y, gval = yn, gn
            tangent = curve.tangent(y, xref, v0)
        ok = ok and conv
        extra["augmented_newton"] = bool(conv)
    if kind == "branch-point":
        yn, res, conv = _branch_point_newton(curve, y, xref)
        extra["augmented_newton"] = bool(conv)
        if conv:
            y = yn
        ok = conv
        J = curve.scaled_jacobian(y, xref).toarray()
        _, S, Vt = np.linalg.svd(J)
        Nsp = Vt[-2:]  # 2-D null space (rows, orthonormal)
        t = Nsp.T @ (Nsp @ v0)
        t /= np.linalg.norm(t)
        d = Nsp.T @ (Nsp @ _perp(Nsp, t))
        d /= np.linalg.norm(d)
        k = int(np.argmax(np.abs(d)))
        d *= np.sign(d[k])
        tangent, direction = t / sq, d / sq  # (z, lam) coordinates, unit in the scaled norm
        extra["singular_values"] = S[-3:].tolist()
        gval = float(S[-1] / S[0])
        if not S[-1] <= SINGULAR_TOL * S[0]:  # only nearly rank-deficient: not a branch point
            ok = False
            extra["note"] = (f"the extended Jacobian is only nearly rank-deficient there (sigma_min / sigma_max = "
                             f"{S[-1] / S[0]:.1e}): an imperfect bifurcation, e.g. a symmetry the grid breaks at "
                             f"the truncation level (a half-period time shift on an odd grid), or a jump between "
                             f"nearby branches")
    sol = curve.unpack(y, xref)
    sol.verify()
    if kind == "period-doubling":
        mode, sigma = period_doubling_mode(sol)
        direction = mode(sol.t)
        extra["mode_sigma"] = sigma
        if not sigma <= SINGULAR_TOL:
            ok = False
    sol.extra["parameter_value"] = float(y[-1])
    fm = floquet_multipliers(sol)
    hm = hill_exponents(sol)[1]
    sol.floquet = hm
    if kind != "branch-point" and tangent is not None:
        tangent = tangent / sq  # (z, lam) coordinates, unit in the scaled norm
    cm = critical_multiplier(fm, kind, curve.autonomous)
    ch = critical_multiplier(hm, kind, curve.autonomous)
    extra["critical_multiplier"] = [float(np.real(cm)), float(np.imag(cm))]
    # cross-check by the multipliers: the classification must show in the monodromy's, and
    # Hill's method must agree with the monodromy on the critical one
    target = {"fold": 1.0, "branch-point": 1.0, "period-doubling": -1.0}.get(kind)
    miss = abs(cm - target) if target is not None else abs(abs(cm) - 1.0)
    extra["multiplier_check"] = bool(np.isfinite(miss) and miss < MULTIPLIER_CHECK_TOL)
    extra["hill_monodromy_difference"] = float(abs(ch - cm))
    agree = bool(np.isfinite(extra["hill_monodromy_difference"])
                 and extra["hill_monodromy_difference"] < MULTIPLIER_CHECK_TOL)
    # refined = the location converged, the orbit re-integrates, and both multiplier checks hold
    refined = bool(ok and sol.success and extra["multiplier_check"] and agree)
    if ok and sol.success and not refined:
        extra["note"] = (extra.get("note", "") + "; " if extra.get("note") else "") + (
            "located, but the multipliers do not confirm the type (monodromy critical multiplier "
            f"{cm:.6g}, Hill {ch:.6g})")
    return BifurcationPoint(type=kind, parameter=curve.parameter, value=float(y[-1]), solution=sol,
                            multipliers=fm, hill_multipliers=hm, index=index, tangent=tangent,
                            direction=direction, refined=refined, test_value=gval, extra=extra)


class _NoPoint(RuntimeError):
    """The corrector found no point of the branch at that arclength."""


def _locate_singular(A_of, lo: float, hi: float, tol: float, max_iter: int = 60, coarse: float = 0.0,
                     brent: bool = True):
    """Where the square matrix ``A_of(s)`` becomes singular in ``[lo, hi]`` (``sign det`` differs
    at the ends): Brent on the bordered scalar with borders (smallest singular vectors) from the
    end with the smaller singular value; when that scalar shows no sign change or Brent lands on
    a pole (the bordered matrix itself singular: borders from too far away), bisect on
    ``sign det`` and retry with borders from the shrunken bracket.

    Bisection stops at a bracket of ``coarse`` (unconverged; for a Newton polish afterwards);
    ``brent=False``: bisection only.

    Returns (s, G, converged) with ``G`` the last bordered scalar, or None (no sign change)."""
    sgn = lambda s: _det_sign(A_of(s))
    f_lo, f_hi = sgn(lo), sgn(hi)
    if f_lo == f_hi or f_lo == 0 or f_hi == 0:
        return None
    G = None
    for _ in range(max_iter):
        b, c, _ = min((_borders(A_of(lo)), _borders(A_of(hi))), key=lambda t: t[2][-1])
        G = (lambda b, c: (lambda s: bordered_scalar(A_of(s), b, c)))(b, c)
        g_lo, g_hi = G(lo), G(hi)
        if brent and np.isfinite(g_lo) and np.isfinite(g_hi) and np.sign(g_lo) != np.sign(g_hi):
            try:
                s_star, rr = brentq(G, lo, hi, xtol=tol, rtol=4 * np.finfo(float).eps, maxiter=100,
                                    full_output=True)
                g = G(s_star)
                if rr.converged and abs(g) <= 1e-6 * max(abs(g_lo), abs(g_hi)):
                    return s_star, G, True
            except _NoPoint:
                pass
        if abs(hi - lo) <= tol:
            return 0.5 * (lo + hi), G, True
        if abs(hi - lo) <= coarse:
            return 0.5 * (lo + hi), G, False
        for frac in (0.5, 0.3, 0.7, 0.1, 0.9):  # a point where the corrector converges
            mid = lo + frac * (hi - lo)
            try:
                f = sgn(mid)
                break
            except _NoPoint:
                continue
        else:
            raise _NoPoint(f"no corrector convergence inside [{lo}, {hi}]")
        if f == f_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), G, False


def _perp(Nsp, t):
    """The unit vector of span(rows of Nsp) orthogonal to t (t in the span)."""
    a = Nsp @ t
    q = np.array([-a[1], a[0]])
    return Nsp.T @ q


def _branch_point_newton(curve, y, xref, max_iter: int = 10):
    """Newton on the regular branch-point system (Moore / Keller)

        ``r(y) + beta psi = 0``,  ``J(y)^T psi = 0``,  ``psi . psi = 1``

    in ``(y, psi, beta)`` (``J = [J_z J_lam]``, ``psi`` the left null vector, ``beta = 0`` at the
    solution); regular at a simple branch point, where the arclength corrector is singular.  The
    Hessian of ``psi . r`` by central differences of the Jacobian along the coordinates
    (``2 (nz + 1)`` Jacobian evaluations per iteration).

    Returns (y, residual, converged)."""
    y = np.array(y, float)
    n1 = y.size
    r, J = curve.full(y, xref)
    n = r.size
    if n + 1 != n1:
        return y, float("nan"), False
    U = np.linalg.svd(J.toarray())[0]
    psi, beta = U[:, -1].copy(), 0.0
    tol = curve.tol
    res = float("inf")
    for it in range(max_iter + 1):
        r, J = curve.full(y, xref)
        Jd = J.toarray()
        F = np.r_[r + beta * psi, Jd.T @ psi, psi @ psi - 1.0]
        res = float(np.max(np.abs(F)))
        if np.max(np.abs(r)) <= tol and np.max(np.abs(Jd.T @ psi)) <= 1e3 * tol and abs(beta) <= tol:
            return y, res, True
        if it == max_iter or not np.isfinite(res):
            break
        H = _hessian_psi_r(curve, y, xref, psi)
        A = np.zeros((2 * n + 2, 2 * n + 2))
        A[:n, :n1] = Jd
        A[:n, n1:n1 + n] = beta * np.eye(n)
        A[:n, -1] = psi
        A[n:n + n1, :n1] = H
        A[n:n + n1, n1:n1 + n] = Jd.T
        A[-1, n1:n1 + n] = 2 * psi
        try:
            d = sla.solve(A, -F, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            break
        y = y + d[:n1]
        psi = psi + d[n1:n1 + n]
        beta = beta + d[-1]
    return y, res, False


def _hessian_psi_r(curve, y, xref, psi) -> np.ndarray:
    """Hessian of ``psi . r(y)`` (shape (nz + 1, nz + 1)) by central differences of ``J(y)^T psi``.

    Without an attitude the node states enter ``r`` nonlinearly only through ``f`` at their own
    node (the Fourier operators are linear; events act on node 0; the phase condition is linear),
    so the state-state part is block diagonal by node: state ``i`` of *every* node is perturbed at
    once (``nx`` evaluations), the other unknowns (period, free parameters, ``lam``) one by one.
    With an attitude (the grid velocity couples nodes) every coordinate is perturbed alone."""
    tr = curve.tr
    n1 = y.size
    g = lambda yy: curve.full(yy, xref)[1].T @ psi
    hs = 1e-6 * (1.0 + np.abs(y))
    H = np.zeros((n1, n1))
    xs = tr.slices["X"]
    colour = not tr.has_att and not tr.problem.nu
    if colour:
        M, nx = tr.M, tr.nx
        nodes = np.arange(xs.start, xs.stop).reshape(M, nx)
        for i in range(nx):
            cols = nodes[:, i]
            h = float(np.max(hs[cols]))
            e = np.zeros(n1)
            e[cols] = h
            d = (g(y + e) - g(y - e)) / (2 * h)  # rows (j, k) of node j: H[(j, k), (j, i)]
            for j in range(M):
                H[nodes[j], nodes[j, i]] = d[nodes[j]]
        single = [k for k in range(n1) if not xs.start <= k < xs.stop]
    else:
        single = list(range(n1))
    for k in single:
        e = np.zeros(n1)
        e[k] = hs[k]
        H[:, k] = (g(y + e) - g(y - e)) / (2 * hs[k])
    if colour and single:  # the other rows of the state columns, by symmetry
        X = np.arange(xs.start, xs.stop)
        H[np.ix_(single, X)] = H[np.ix_(X, single)].T
    return 0.5 * (H + H.T)


def _fold_newton(curve, y, xref, v, max_iter: int = 6):
    """Newton on the minimally augmented fold system ``r(z, lam) = 0``, ``g(z, lam) = 0`` with
    ``[J_z b; c^T 0] [w; g] = [0; 1]``, ``b, c`` the singular vectors of ``J_z`` at the start,
    ``grad g = -wl^T d(J_z w)/dy`` by a central difference along ``(w, 0)``.

    Returns (y, g, converged)."""
    y = np.array(y, float)
    nz = y.size - 1
    r, J = curve.full(y, xref)
    Jz = J[:, :nz].toarray()
    if Jz.shape[0] != nz:
        return y, float("nan"), False
    bl, br, _ = _borders(Jz)
    tol = curve.tol
    n = nz
    B = np.zeros((n + 1, n + 1))
    for it in range(max_iter + 1):
        r, J = curve.full(y, xref)
        Jd = J.toarray()
        B[:n, :n] = Jd[:, :nz]
        B[:n, n] = bl
        B[n, :n] = br
        B[n, n] = 0.0
        e = np.zeros(n + 1)
        e[-1] = 1.0
        sol = sla.solve(B, e, check_finite=False)
        w, g = sol[:n], sol[n]
        wl = sla.solve(B.T, e, check_finite=False)[:n]
        if np.max(np.abs(r)) <= tol and abs(g) <= 1e-11:
            return y, float(g), True
        if it == max_iter:
            break
        h = 1e-6 / max(1.0, np.max(np.abs(w)))
        ew = np.r_[w, 0.0]
        _, Jp = curve.full(y + h * ew, xref)
        _, Jm = curve.full(y - h * ew, xref)
        dJw = (Jp - Jm).toarray() / (2 * h)  # d(J(y) w)/dy along (w, 0): (n, nz + 1)
        gy = -(wl @ dJw)
        A = np.vstack([Jd, gy[None, :]])
        dy = sla.solve(A, -np.r_[r, g], check_finite=False)
        y = y + dy
        if not np.all(np.isfinite(y)):
            return y, float("nan"), False
    return y, float(g), False
