"""Closest rotation / motion to a non-orthogonal (dual) matrix (paper §5.1, appendix C).

Two independent numeric, batched routes (they agree, §5.1.3):

* :func:`polar_decomposition` — ``G = R S`` with ``S`` symmetric and ``tr(S) I − S`` positive
  definite (theorem 1; also for ``det G < 0``, where ``S`` is then indefinite), primal part by
  SVD; for a dual ``G`` the dual part from ``[tr(S) I − S] z = 2 axial(Rᵀ G°)``,
  ``R° = R z̃``, ``S° = RᵀG° − z̃ S`` (theorem 2, eq. 75).
* :func:`davenport_quat` — eigenvector of the largest eigenvalue of ``K(G)`` (eq. 23) and the
  dual part from the bordered linear system (eq. 38).
"""
from __future__ import annotations

import numpy as np

from . import _backend as B
from . import dual as K
from .dual import Dual
from .rotation import _q2m, axial, skew
from ._validate import check_array

__all__ = ["davenport_K", "polar_decomposition", "davenport_quat", "closest_rotation"]

#: Relative gap below which the closest rotation is declared non-unique.
DEGENERACY_TOL = 1e-12


def davenport_K(G):
    """Davenport's symmetric 4×4 matrix ``K(G)`` (paper eq. 23), linear in ``G``.

    ``tr(R(q)ᵀ G) = qᵀ K(G) q`` (eq. 22).  Works on numpy batches, CasADi and Dual (then
    ``K(G) + ε K(G°)``).

    Parameters
    ----------
    G : (..., 3, 3)

    Returns
    -------
    (..., 4, 4)
    """
    G = check_array(G, (3, 3), "G")
    M = K.mcomps(G, 3)
    t = M[0][0] + M[1][1] + M[2][2]
    a = [M[2][1] - M[1][2], M[0][2] - M[2][0], M[1][0] - M[0][1]]  # 2 axial(G)
    S = [[M[i][j] + M[j][i] for j in range(3)] for i in range(3)]  # 2 symm(G)
    return K.mat([[t, a[0], a[1], a[2]],
                  [a[0], S[0][0] - t, S[0][1], S[0][2]],
                  [a[1], S[1][0], S[1][1] - t, S[1][2]],
                  [a[2], S[2][0], S[2][1], S[2][2] - t]])


def _numeric_only(G, name):
    if B.is_casadi(K.primal(G)):
        raise ValueError(f"`{name}`: the closest-rotation routines are numeric (numpy) only")


def polar_decomposition(G):
    """Polar decomposition ``G = R S`` of theorems 1–2 (appendix C), batched.

    Parameters
    ----------
    G : (..., 3, 3) array or Dual
        Invertible (primal part).  ``det G < 0`` is allowed: ``R`` is still a rotation and
        ``tr(S) I − S`` positive definite (``S`` has one negative eigenvalue).

    Returns
    -------
    R : (..., 3, 3) rotation (Dual motion tensor for dual ``G``)
    S : (..., 3, 3) symmetric (Dual for dual ``G``)

    Raises
    ------
    ValueError
        If the minimiser is not unique: ``σ2 + sign(det G) σ3 <= 1e-12 σ1`` (σ descending).
    """
    G = check_array(G, (3, 3), "G")
    _numeric_only(G, "G")
    Gp = np.asarray(K.primal(G), dtype=float)
    W, sig, Vt = np.linalg.svd(Gp)
    zeta = np.sign(np.linalg.det(W @ Vt))
    gap = sig[..., 1] + zeta * sig[..., 2]
    bad = gap <= DEGENERACY_TOL * sig[..., 0]
    if np.any(bad):
        raise ValueError(f"`G` has no unique closest rotation: σ2 + sign(det G)·σ3 = "
                         f"{float(np.min(gap)):.3e} <= {DEGENERACY_TOL:.0e}·σ1")
    dvec = np.stack([np.ones_like(zeta), np.ones_like(zeta), zeta], axis=-1)
    R = (W * dvec[..., None, :]) @ Vt
    V = np.swapaxes(Vt, -1, -2)
    S = (V * (dvec * sig)[..., None, :]) @ Vt
    if not isinstance(G, Dual):
        return R, S
    Gd = np.asarray(G.dual, dtype=float)
    RtGd = np.swapaxes(R, -1, -2) @ Gd
    H = np.trace(S, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - S
    z = np.linalg.solve(H, 2.0 * axial(RtGd)[..., None])[..., 0]
    Z = skew(z)
    return Dual(R, R @ Z), Dual(S, RtGd - Z @ S)


def davenport_quat(G):
    """Closest rotation (motion) as a unit (dual) quaternion by Davenport's method.

    Primal: unit eigenvector of the largest eigenvalue ``ℓ`` of ``K(G)`` (eq. 36–37a), sign
    ``q0 >= 0``.  Dual (for dual ``G``): solution of the bordered system (eq. 38)
    ``[[K(G) − ℓ I, −q], [−qᵀ, 0]] {q°; ℓ°} = −{K(G°) q; 0}``.

    Parameters
    ----------
    G : (..., 3, 3) array or Dual

    Returns
    -------
    (..., 4) unit quaternion (Dual unit dual quaternion for dual ``G``)

    Raises
    ------
    ValueError
        If the largest eigenvalue is not simple (relative gap <= 1e-12): non-unique minimiser.
    """
    G = check_array(G, (3, 3), "G")
    _numeric_only(G, "G")
    Kg = np.asarray(davenport_K(K.primal(G)))
    lam, vecs = np.linalg.eigh(Kg)
    gap = lam[..., 3] - lam[..., 2]
    scale = np.max(np.abs(lam), axis=-1)
    if np.any(gap <= DEGENERACY_TOL * scale):
        raise ValueError(f"`G` has no unique closest rotation: the largest eigenvalue of K(G) is "
                         f"not simple (gap {float(np.min(gap / scale)):.3e} relative)")
    q = vecs[..., :, 3]
    q = q * np.where(q[..., :1] < 0, -1.0, 1.0)
    if not isinstance(G, Dual):
        return q
    Kd = np.asarray(davenport_K(np.asarray(G.dual, dtype=float)))
    lmax = lam[..., 3]
    shape = q.shape[:-1]
    A = np.zeros(shape + (5, 5))
    A[..., :4, :4] = Kg - lmax[..., None, None] * np.eye(4)
    A[..., :4, 4] = -q
    A[..., 4, :4] = -q
    rhs = np.zeros(shape + (5,))
    rhs[..., :4] = -(Kd @ q[..., None])[..., 0]
    sol = np.linalg.solve(A, rhs[..., None])[..., 0]
    return Dual(q, sol[..., :4])


def closest_rotation(G, method="polar"):
    """Rotation (motion) closest to ``G`` in the Frobenius (matrix) metric: ``max tr(Rᵀ G)``.

    Parameters
    ----------
    G : (..., 3, 3) array or Dual (dual → closest motion tensor, Definition 1)
    method : {"polar", "davenport"}

    Returns
    -------
    (..., 3, 3) rotation matrix (Dual motion tensor for dual ``G``)
    """
    if method == "polar":
        return polar_decomposition(G)[0]
    if method == "davenport":
        return _q2m(davenport_quat(G))
    raise ValueError(f"Unknown method {method!r}; expected 'polar' or 'davenport'")
