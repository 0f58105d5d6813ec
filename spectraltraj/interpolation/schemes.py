"""The four metric-based schemes of paper §5 as kernels on weight matrices.

Each kernel takes the node field (raw rotations ``(n, 3, 3)`` or Dual motion tensors), the
weights ``W0[i, k] = I_k(η_i)`` ``(m, n)`` and optionally ``W1[i, k] = I_k'(η_i)``, and returns
the interpolated field ``(m, 3, 3)`` and the (dual) velocity ``(m, 3)`` (``None`` without
``W1``).  They are written once with the generic operations of
:mod:`spectraltraj.kinematics.dual`, so the same code interpolates rotations (raw input) and
motions (dual input); averaging is the case of one row of constant weights.
"""
from __future__ import annotations

import numpy as np

from spectraltraj.kinematics import (axial, exp_so3, log_so3, quat_conj, quat_mul, quat_to_matrix,
                                     generating_function, skew, tangent_tensor_inv, valid_angle)
from spectraltraj.kinematics import dual as K
from spectraltraj.kinematics.closest import davenport_quat, polar_decomposition

from ._common import InterpolationError, chunks, combine
from ._evaluate import dense

__all__ = ["matrix_kernel", "quaternion_kernel", "vector_kernel", "ModifiedVector"]


def _vecpart(q):
    return K.vec(K.comps(q, 4)[1:])


def _tr_minus(S):
    """``tr(S) I − S`` for raw or Dual ``(m, 3, 3)``."""
    t = K.trace(S)
    return t[..., None, None] * np.eye(3) - S


# ---------------------------------------------------------------------------------- matrix
def _cofactor(X):
    """Cofactor matrix ``det(X) X⁻ᵀ`` and ``det X`` of a batch of 3×3 matrices."""
    a, b, c = X[..., 0, 0], X[..., 0, 1], X[..., 0, 2]
    d, e, f = X[..., 1, 0], X[..., 1, 1], X[..., 1, 2]
    g, h, i = X[..., 2, 0], X[..., 2, 1], X[..., 2, 2]
    C = np.empty(X.shape)
    C[..., 0, 0] = e * i - f * h
    C[..., 0, 1] = f * g - d * i
    C[..., 0, 2] = d * h - e * g
    C[..., 1, 0] = c * h - b * i
    C[..., 1, 1] = a * i - c * g
    C[..., 1, 2] = b * g - a * h
    C[..., 2, 0] = b * f - c * e
    C[..., 2, 1] = c * d - a * f
    C[..., 2, 2] = a * e - b * d
    det = a * C[..., 0, 0] + b * C[..., 0, 1] + c * C[..., 0, 2]
    return C, det


def polar_rotation(G, tol=1e-15, max_iter=30):
    """Primal polar factor ``G = R S`` by the scaled Newton iteration, batched (raw ``G``).

    ``X ← ½(γ X + γ⁻¹ X⁻ᵀ)``, ``γ = |det X|^(-1/3)`` (closed-form 3×3 inverse), quadratic
    convergence to the orthogonal polar factor.  It is the rotation of appendix C when
    ``det G > 0``; points with ``det G <= 0``, a condition number above 1e6 or no convergence
    are delegated to the SVD route of :func:`spectraltraj.kinematics.closest.polar_decomposition`
    (which also raises for a non-unique minimiser).  Returns ``R`` and ``S = RᵀG``.
    """
    G = np.asarray(G, dtype=float)
    X = G.copy()
    C, det0 = _cofactor(G)
    nrm = np.sqrt(np.einsum("...ij,...ij->...", G, G))
    ok = det0 > 1e-6 * nrm ** 3 / 5.196152422706632  # |det| relative to (‖G‖_F/√3)³
    done = ~ok
    for _ in range(max_iter):
        C, det = _cofactor(X)
        det = np.where(ok, det, 1.0)
        g = np.abs(det) ** (-1.0 / 3.0)
        Xn = 0.5 * (g[..., None, None] * X + C / (g * det)[..., None, None])
        change = np.max(np.abs(Xn - X), axis=(-2, -1))
        X = np.where(ok[..., None, None], Xn, X)
        done = done | (change <= tol * 8)
        if np.all(done):
            break
    bad = ~ok | ~done
    if np.any(bad):
        X[bad] = polar_decomposition(G[bad])[0]
    S = np.swapaxes(X, -1, -2) @ G
    return X, 0.5 * (S + np.swapaxes(S, -1, -2))


def matrix_kernel(field, W0, W1=None, method="polar"):
    """Matrix metric (§5.1): closest motion to ``G = Σ I_k ℛ_k``; velocity by eq. 41.

    ``v = 2 [tr(S) I − S]⁻¹ axial(ℛᵀ G')`` with ``S = ℛᵀ G`` (explicit solution of eq. 41;
    at a grid point it reduces to eq. 42).

    Parameters
    ----------
    method : {"polar", "davenport"}
        Closest-rotation route (appendix C / eq. 36-38); they agree (§5.1.3).
    """
    G = combine(W0, field)
    if method not in ("polar", "davenport"):
        raise ValueError(f"Unknown closest-rotation method {method!r}; valid names: polar, "
                         "davenport")
    try:
        if method == "polar" and not isinstance(G, K.Dual):
            R, S = polar_rotation(G)
        elif method == "polar":
            R, S = polar_decomposition(G)
        else:
            R = quat_to_matrix(davenport_quat(G), normalize=True)
            S = K.matmul(K.transpose(R), G)
    except ValueError as exc:  # degenerate G: the minimiser of eq. 35 is not unique
        raise InterpolationError(f"matrix metric: {exc}") from None
    if W1 is None:
        return R, None
    Gp = combine(W1, field)
    A = _tr_minus(S)
    b = 2.0 * axial(K.matmul(K.transpose(R), Gp))
    if isinstance(A, K.Dual):
        return R, K.solve(A, b)
    C, det = _cofactor(A)                          # A symmetric: A⁻¹ = Cᵀ/det = C/det
    return R, np.einsum("...ij,...j->...i", C, b) / det[..., None]


# ------------------------------------------------------------------------------ quaternion
def quaternion_kernel(quats, W0, W1=None, tol=1e-12):
    """Quaternion metric (§5.2): ``ê = ĝ/‖ĝ‖`` (eq. 44), ``v = 2 vect(ê^c ⊗ ĝ')/‖ĝ‖`` (eq. 47).

    Parameters
    ----------
    quats : (n, 4) ndarray or Dual
        Node (dual) quaternions with the sign convention already chosen.

    Raises
    ------
    InterpolationError
        Where ``‖ĝ‖ <= tol`` (the scheme's only singularity).
    """
    g = combine(W0, quats)
    nrm = K.norm(g, 4)
    bad = np.asarray(K.primal(nrm)) <= tol
    if np.any(bad):
        raise InterpolationError(f"quaternion metric: ‖Σ I_k ê_k‖ = "
                                 f"{float(np.min(K.primal(nrm))):.2e} vanishes at evaluation "
                                 f"point index {int(np.flatnonzero(bad)[0])} (node signs cancel)")
    e = g / nrm[..., None]
    R = quat_to_matrix(e, normalize=True)
    if W1 is None:
        return R, None
    gp = combine(W1, quats)
    v = 2.0 * _vecpart(quat_mul(quat_conj(e), gp)) / nrm[..., None]
    return R, v


# ---------------------------------------------------------------------------------- vector
class ModifiedVector:
    """Modified vectors ``r(d) n̄`` of the vector metric (eq. 52), normalised to ``r'(0) = 1``.

    * ``geodesic``: ``r = d`` (§5.4, eq. 59);
    * ``sine`` family ``m``: ``r = (m/2) sin(2d/m)`` (∝ ``(ds/dd) s``);
    * ``tangent`` family ``m``: ``r = m sec²(d/m) tan(d/m)``.

    The scale does not change the stationarity equation (52).  ``r_k = (r(d)/d) φ_k`` with
    ``φ_k = axial log S_k``; its derivative with respect to a rotation ``R ← R exp(δψ̃)`` is
    ``−(f I + g φφᵀ) T_g⁻¹(−φ) δψ`` with ``f = r/d``, ``g = (r' − r/d)/d²`` and ``T_g⁻¹``
    the geodesic inverse tangent tensor; this equals ``−T_r⁻¹(−r_k) δψ`` of eq. 53.
    """

    SMALL = 1e-3  # d² below which the even series of f and g are used

    def __init__(self, family="geodesic", m=2):
        if family not in ("geodesic", "sine", "tangent"):
            raise ValueError(f"Unknown vector-metric family {family!r}; valid names: geodesic, "
                             "sine, tangent")
        if family != "geodesic":
            valid_angle(family, m)  # validates m
        self.family, self.m = family, int(m)
        if family == "geodesic":
            self.c = (1.0, 0.0, 0.0)
            self.dmax = np.pi
        elif family == "sine":
            q = (2.0 / m) ** 2
            self.c = (1.0, -q / 6.0, q * q / 120.0)           # r = d + c3 d³ + c5 d⁵ + ...
            self.dmax = min(np.pi, valid_angle("sine", m))
        else:
            q = 1.0 / m ** 2
            self.c = (1.0, 4.0 / 3.0 * q, 17.0 / 15.0 * q * q)
            self.dmax = min(np.pi, valid_angle("tangent", m))

    def r(self, d):
        if self.family == "geodesic":
            return d
        m = self.m
        if self.family == "sine":
            return 0.5 * m * K.sin(2.0 * d / m)
        c = K.cos(d / m)
        return m * K.tan(d / m) / (c * c)

    def dr(self, d):
        m = self.m
        if self.family == "geodesic":
            return 1.0 + 0.0 * d
        if self.family == "sine":
            return K.cos(2.0 * d / m)
        x = d / m
        c, t = K.cos(x), K.tan(x)
        return (1.0 + 3.0 * t * t) / (c * c)

    def fg(self, d2):
        """``f = r/d`` and ``g = (r' − r/d)/d²`` as functions of ``d² = φᵀφ`` (raw or Dual)."""
        _, c3, c5 = self.c
        if self.family == "geodesic":
            return 1.0 + 0.0 * d2, 0.0 * d2
        small = K.primal(d2) < self.SMALL          # numpy bool array or CasADi expression
        ds = K.where(small, 1.0, d2)
        d = K.sqrt(ds)
        f = K.where(small, 1.0 + c3 * d2 + c5 * d2 * d2, self.r(d) / d)
        g = K.where(small, 2.0 * c3 + 4.0 * c5 * d2, (self.dr(d) - self.r(d) / d) / ds)
        return f, g

    def vector_and_jacobian(self, phi):
        """``r_k`` (..., 3) and ``J_k = (f I + g φφᵀ) T_g⁻¹(−φ)`` (..., 3, 3) (raw or Dual)."""
        f, g = self.fg(K.dot(phi, phi))
        r = phi * f[..., None]
        P = f[..., None, None] * np.eye(3) + g[..., None, None] * (phi[..., :, None] * phi[..., None, :])
        return r, K.matmul(P, tangent_tensor_inv(-phi, "geodesic"))


def _angles(phi):
    return np.linalg.norm(np.asarray(K.primal(phi)), axis=-1)


def vector_kernel(field, W0, W1=None, family="geodesic", m=2, R0=None, tol=1e-12,
                  max_iter=50, eta=None):
    """Vector metric (§5.3) and geodesic metric (§5.4): Newton on ``Σ I_k r_k = 0`` (eq. 52/59).

    Primal: Newton ``δψ = [Σ I_k T_r⁻¹(−r_k)]⁻¹ Σ I_k r_k``, ``R ← R exp(δψ̃)``, from the
    matrix-metric interpolant (``R0``).  After convergence the Hessian (eq. 54, the symmetric
    part of the Newton matrix) is checked for positive definiteness, and the objective (eq. 49)
    must not exceed its value at the initial guess.  Dual part (Definition
    1): one linear step from the trial motion ``R + ε0``: ``z = J⁻¹ F°``, ``ℛ = R(I + ε z̃)``.
    Velocity by eq. 56/62 in dual arithmetic.

    Raises
    ------
    InterpolationError
        Relative rotation outside the family's range, no convergence, or an indefinite
        Hessian; the message names the evaluation point and the node pair.
    """
    mv = ModifiedVector(family, m)
    W0, W1 = dense(W0), (None if W1 is None else dense(W1))
    Rn = np.asarray(K.primal(field))
    dual = isinstance(field, K.Dual)
    mpts, n = W0.shape
    R_out = np.empty((mpts, 3, 3))
    Rd_out = np.empty((mpts, 3, 3)) if dual else None
    v_out = None
    if W1 is not None:
        v_out = (np.empty((mpts, 3)), np.empty((mpts, 3)) if dual else None)
    if R0 is None:
        R0 = matrix_kernel(Rn, W0)[0]
    label = f"{family}" + ("" if family == "geodesic" else f" m={m}")

    def where(i):
        return f"η = {eta[i]:.6g}" if eta is not None else f"point {i}"

    def pair(i, w, d):
        j = int(np.argmax(np.abs(w)))
        k = int(np.argmax(d * (np.abs(w) > 1e-12 * np.abs(w).max())))
        return j, k

    for sl in chunks(mpts, n, budget=120_000):
        w = W0[sl]
        R = np.array(R0[sl])
        for it in range(max_iter):
            S = np.swapaxes(R, -1, -2)[:, None] @ Rn[None]               # (c, n, 3, 3)
            phi = log_so3(S)
            d = _angles(phi)
            over = (d >= mv.dmax * (1 - 1e-9)) & (np.abs(w) > 0)
            if np.any(over):
                i, k = np.argwhere(over)[0]
                j = pair(i, w[i], d[i])[0]
                raise InterpolationError(
                    f"{label} metric at {where(sl.start + i)}: relative rotation to node {k} is "
                    f"{d[i, k]:.4g} rad >= {mv.dmax:.4g} (outside the family's range; nodes "
                    f"{j} and {k} are too far apart for this metric)")
            r, J = mv.vector_and_jacobian(phi)
            F = np.einsum("ck,cki->ci", w, r)
            Jt = np.einsum("ck,ckij->cij", w, J)
            step = np.linalg.solve(Jt, F[..., None])[..., 0]
            R = R @ exp_so3(step)
            if np.max(np.abs(step)) < tol:
                break
        else:
            i = int(np.argmax(np.max(np.abs(step), axis=-1)))
            j, k = pair(i, w[i], d[i])
            raise InterpolationError(
                f"{label} metric at {where(sl.start + i)}: Newton did not converge in {max_iter} "
                f"iterations (|δψ| = {np.abs(step[i]).max():.2e}); the iterate is {d[i, k]:.4g} "
                f"rad from node {k} (nearest node {j}): nodes {j} and {k} are too far apart "
                f"for this metric")
        # final residual quantities at the converged rotation
        S = np.swapaxes(R, -1, -2)[:, None] @ Rn[None]
        phi = log_so3(S)
        r, J = mv.vector_and_jacobian(phi)
        Jt = np.einsum("ck,ckij->cij", w, J)
        H = 0.5 * (Jt + np.swapaxes(Jt, -1, -2))
        lam = np.linalg.eigvalsh(H)[:, 0]
        if np.any(lam <= 1e-10):
            i = int(np.argmin(lam))
            d = _angles(phi)
            j, k = pair(i, w[i], d[i])
            raise InterpolationError(
                f"{label} metric at {where(sl.start + i)}: Hessian (eq. 54) not positive definite "
                f"(smallest eigenvalue {lam[i]:.3e}); the stationary point is not a minimum; it "
                f"is {d[i, k]:.4g} rad from node {k} (nearest node {j}): nodes {j} and {k} are "
                f"too far apart for this metric")
        # the objective (eq. 49) must not exceed its value at the initial guess: Newton is not
        # a descent method and may land on a distant stationary point (J is not convex)
        d_end = _angles(phi)
        s_end = generating_function(d_end, family, m) ** 2
        s_ini = generating_function(_angles(log_so3(np.swapaxes(R0[sl], -1, -2)[:, None]
                                                    @ Rn[None])), family, m) ** 2
        J_end, J_ini = np.einsum("ck,ck->c", w, s_end), np.einsum("ck,ck->c", w, s_ini)
        scale = np.einsum("ck,ck->c", np.abs(w), s_ini + s_end)
        worse = J_end > J_ini + 1e-9 * scale + 1e-15
        if np.any(worse):
            i = int(np.flatnonzero(worse)[0])
            j, k = pair(i, w[i], d_end[i])
            raise InterpolationError(
                f"{label} metric at {where(sl.start + i)}: Newton converged to a stationary point "
                f"whose objective {J_end[i]:.4g} exceeds that of the initial guess "
                f"{J_ini[i]:.4g} (a distant local minimum); it is {d_end[i, k]:.4g} rad from node "
                f"{k} (nearest node {j}): nodes {j} and {k} are too far apart for this metric")
        R_out[sl] = R
        if not dual and W1 is None:
            continue
        Rm = R
        if dual:
            Sd = K.Dual(S, np.swapaxes(R, -1, -2)[:, None] @ np.asarray(field.dual)[None])
            rd, _ = mv.vector_and_jacobian(log_so3(Sd))
            Fd = np.einsum("ck,cki->ci", w, rd.dual)
            z = np.linalg.solve(Jt, Fd[..., None])[..., 0]
            Rm = K.Dual(R, R @ skew(z))
            Rd_out[sl] = Rm.dual
        if W1 is not None:
            S = K.matmul(K.transpose(Rm)[:, None], field[None] if dual else Rn[None])
            r, J = mv.vector_and_jacobian(log_so3(S))
            Jw = combine_rows(w, J)
            rp = combine_rows(W1[sl], r)
            v = K.solve(Jw, rp)
            v_out[0][sl] = K.primal(v)
            if dual:
                v_out[1][sl] = v.dual
    Rres = K.Dual(R_out, Rd_out) if dual else R_out
    if W1 is None:
        return Rres, None
    return Rres, (K.Dual(*v_out) if dual else v_out[0])


def combine_rows(w, X):
    """``Σ_k w[c, k] X[c, k, ...]`` (per-row weights) for raw or Dual X of shape (c, n, ...)."""
    extra = "ij"[: (np.asarray(K.primal(X)).ndim - 2)]
    spec = f"ck,ck{extra}->c{extra}"
    if isinstance(X, K.Dual):
        return K.Dual(np.einsum(spec, w, X.primal), np.einsum(spec, w, X.dual))
    return np.einsum(spec, w, X)
