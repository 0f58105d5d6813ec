"""Rotations: skew/axial maps, quaternions, Rodrigues exp/log on SO(3) (paper §2.1, §2.6).

Every function takes numpy arrays (broadcasting over leading axes), one CasADi element
(SX/MX/DM), or :class:`~spectraltraj.kinematics.dual.Dual` arguments.  With dual arguments the
same code is the motion operation (dual quaternion → motion tensor, screw exp/log, ...).

Quaternions are scalar first ``(q0, q1, q2, q3)``.  ``R`` maps material to inertial components
(columns of ``R`` are the body axes).
"""
from __future__ import annotations

import numpy as np

from . import _backend as B
from . import dual as K
from ._backend import apply_chunked
from ._validate import (ORTHO_TOL, UNIT_TOL, check_array, check_quat, check_quat_deferred,
                        check_rotation)

__all__ = [
    "skew", "axial", "quat_mul", "quat_conj", "quat_to_matrix", "matrix_to_quat", "exp_so3",
    "log_so3", "quat_A", "quat_B", "quat_identity", "SMALL_ANGLE2",
]

#: Threshold on θ² below which small-angle series replace the closed forms.
SMALL_ANGLE2 = 1e-6


def skew(a):
    """Tilde map (paper eq. 4): ``skew(a) @ b = a × b``.

    Parameters
    ----------
    a : (..., 3) array, CasADi (3, 1) or Dual

    Returns
    -------
    (..., 3, 3) skew-symmetric matrix
    """
    a = check_array(a, (3,), "a")
    a1, a2, a3 = K.comps(a, 3)
    z = 0.0 * a1
    return K.mat([[z, -a3, a2], [a3, z, -a1], [-a2, a1, z]])


def axial(A):
    """Axial vector (paper eq. 4): ``½{A32 − A23; A13 − A31; A21 − A12}``.

    Parameters
    ----------
    A : (..., 3, 3) array, CasADi (3, 3) or Dual

    Returns
    -------
    (..., 3) vector with ``skew(axial(A)) = (A − Aᵀ)/2``
    """
    A = check_array(A, (3, 3), "A")
    M = K.mcomps(A, 3)
    return K.vec([0.5 * (M[2][1] - M[1][2]), 0.5 * (M[0][2] - M[2][0]),
                  0.5 * (M[1][0] - M[0][1])])


# ------------------------------------------------------------------------------ quaternions
def _qmul(a, b):
    a0, a1, a2, a3 = K.comps(a, 4)
    b0, b1, b2, b3 = K.comps(b, 4)
    return K.vec([
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
        a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
        a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1,
    ])


def quat_mul(a, b):
    """Hamilton product ``a ⊗ b = {a0 b0 − aᵀb; a0 b + b0 a + a × b}`` (scalar first).

    ``quat_to_matrix(quat_mul(a, b)) = quat_to_matrix(a) @ quat_to_matrix(b)``.  Dual
    arguments give the dual-quaternion product.

    Parameters
    ----------
    a, b : (..., 4) arrays (broadcast), CasADi (4, 1) or Dual
    """
    a = check_array(a, (4,), "a")
    b = check_array(b, (4,), "b")
    return apply_chunked(_qmul, (a, b), ((4,), (4,)), (4,))


def quat_conj(q):
    """Conjugate ``{q0; −q}`` of a (dual) quaternion ``(..., 4)``."""
    q = check_array(q, (4,), "q")
    q0, q1, q2, q3 = K.comps(q, 4)
    return K.vec([q0, -q1, -q2, -q3])


def quat_identity(shape=()):
    """Identity quaternion ``{1, 0, 0, 0}`` broadcast to ``shape + (4,)``."""
    return np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), tuple(shape) + (4,)).copy()


def quat_A(q):
    """Left-multiplication matrix of eq. 17: ``quat_A(a) @ b = a ⊗ b``, shape ``(..., 4, 4)``."""
    q = check_array(q, (4,), "q")
    e0, e1, e2, e3 = K.comps(q, 4)
    return K.mat([[e0, -e1, -e2, -e3],
                  [e1, e0, -e3, e2],
                  [e2, e3, e0, -e1],
                  [e3, -e2, e1, e0]])


def quat_B(q):
    """Right-multiplication matrix of eq. 17: ``quat_B(b) @ a = a ⊗ b``, shape ``(..., 4, 4)``."""
    q = check_array(q, (4,), "q")
    e0, e1, e2, e3 = K.comps(q, 4)
    return K.mat([[e0, -e1, -e2, -e3],
                  [e1, e0, e3, -e2],
                  [e2, -e3, e0, e1],
                  [e3, e2, -e1, e0]])


def _q2m(q):
    e0, e1, e2, e3 = K.comps(q, 4)
    s0, s1, s2, s3 = e0 * e0, e1 * e1, e2 * e2, e3 * e3
    d01, d23, u01, u23 = s0 - s1, s2 - s3, s0 + s1, s2 + s3
    t0, t1, t2 = 2.0 * e0, 2.0 * e1, 2.0 * e2
    x12, x13, x23 = t1 * e2, t1 * e3, t2 * e3
    x01, x02, x03 = t0 * e1, t0 * e2, t0 * e3
    return K.mat([
        [u01 - u23, x12 - x03, x13 + x02],
        [x12 + x03, d01 + d23, x23 - x01],
        [x13 - x02, x23 + x01, d01 - d23],
    ])


def quat_to_matrix(q, normalize=False, tol=UNIT_TOL):
    """Rotation matrix ``(e0² − eᵀe)I + 2e0 ẽ + 2eeᵀ`` of a unit quaternion (paper eq. 14).

    With a unit dual quaternion this is the motion tensor ``R + ε r̃R``.

    Parameters
    ----------
    q : (..., 4) array (scalar first), CasADi (4, 1) or Dual
    normalize : bool
        Normalize ``q`` (dual normalization for Dual) instead of raising when it is not unit.
    tol : float
        Tolerance on ``|‖q‖ − 1|`` (numeric path).

    Returns
    -------
    (..., 3, 3) rotation matrix (or Dual motion tensor)
    """
    q, chunk_check = check_quat_deferred(q, "q", normalize=normalize, tol=tol)
    R = apply_chunked(_q2m, (q,), ((4,),), (3, 3), check=chunk_check)
    if R is None:  # a chunk failed the cheap unit test: full check (raises with the deviation)
        q = check_quat(q, "q", tol=tol)
        R = apply_chunked(_q2m, (q,), ((4,),), (3, 3))
    return R


def _m2q(R):
    """Shepperd/Klumpp extraction, both backends and dual (selection on the primal part).

    The symmetric matrix ``W = 4 q qᵀ`` is linear in ``R`` (``W00 = 1 + tr R``,
    ``W01 = R32 − R23``, ``W11 = 1 + 2R11 − tr R``, ``W12 = R12 + R21``, ...).  Its row ``k`` with
    the largest diagonal (``W_kk >= 1`` for a rotation) gives ``q = W_k / (2 √W_kk)``.
    """
    M = K.mcomps(R, 3)
    t = M[0][0] + M[1][1] + M[2][2]
    a32 = M[2][1] - M[1][2]
    a13 = M[0][2] - M[2][0]
    a21 = M[1][0] - M[0][1]
    s12 = M[0][1] + M[1][0]
    s13 = M[0][2] + M[2][0]
    s23 = M[1][2] + M[2][1]
    rows = [
        [1.0 + t, a32, a13, a21],
        [a32, 1.0 + 2 * M[0][0] - t, s12, s13],
        [a13, s12, 1.0 + 2 * M[1][1] - t, s23],
        [a21, s13, s23, 1.0 + 2 * M[2][2] - t],
    ]
    keys = [K.primal(t), K.primal(M[0][0]), K.primal(M[1][1]), K.primal(M[2][2])]
    best, piv, best_key = rows[0], rows[0][0], keys[0]
    for k in range(1, 4):
        c = keys[k] > best_key
        best = [K.where(c, rows[k][i], best[i]) for i in range(4)]
        piv = K.where(c, rows[k][k], piv)
        best_key = K.where(c, keys[k], best_key) if k < 3 else best_key
    # scale 1/(2√W_kk) (safe: clamped for the unselected / non-rotation case), sign q0 >= 0
    f = 0.5 / K.sqrt(_safe_pos(piv))
    f = K.where(K.primal(best[0]) < 0, -f, f)
    return K.vec([f * b for b in best])


def _safe_pos(x):
    """``max(x, 1e-6)`` on the primal part (dual part unchanged when not clamped)."""
    if isinstance(x, K.Dual):
        c = x.primal < 1e-6
        return K.Dual(B.where(c, 1e-6, x.primal), B.where(c, 0.0, x.dual))
    return B.fmax(x, 1e-6)


def matrix_to_quat(R, orthogonalize=False, tol=ORTHO_TOL):
    """Unit quaternion of a rotation matrix, singularity free (Shepperd / Klumpp), ``q0 >= 0``.

    The component with the largest ``4 q_i²`` (largest of ``tr R, R11, R22, R33``) is taken
    from the diagonal, the others from off-diagonal sums/differences divided by it.  With a
    dual orthogonal matrix (motion tensor) the same formulas give the unit dual quaternion.

    Parameters
    ----------
    R : (..., 3, 3) array, CasADi (3, 3) or Dual
    orthogonalize : bool
        Replace a non-orthogonal numeric ``R`` by its polar factor instead of raising.
    tol : float
        Tolerance on ``‖RᵀR − I‖_F`` (numeric path).

    Returns
    -------
    (..., 4) quaternion, scalar first, with ``q0 >= 0`` (Dual for dual input)
    """
    R = check_rotation(R, "R", orthogonalize=orthogonalize, tol=tol)
    return apply_chunked(_m2q, (R,), ((3, 3),), (4,))


# ------------------------------------------------------------------------------ exp / log
def _exp_coeffs(th2):
    """``sin θ/θ`` and ``(1 − cos θ)/θ²`` guarded on θ² (safe in both branches)."""
    small = K.primal(th2) < SMALL_ANGLE2
    ths = K.where(small, 1.0, th2)
    th = K.sqrt(ths)
    s_half = K.sin(0.5 * th) / th
    th4 = th2 * th2
    a = K.where(small, 1.0 - th2 / 6.0 + th4 / 120.0, K.sin(th) / th)
    b = K.where(small, 0.5 - th2 / 24.0 + th4 / 720.0, 2.0 * s_half * s_half)
    return a, b


def _exp(phi):
    p1, p2, p3 = K.comps(phi, 3)
    th2 = p1 * p1 + p2 * p2 + p3 * p3
    a, b = _exp_coeffs(th2)
    c = 1.0 - b * th2
    bp1, bp2, bp3 = b * p1, b * p2, b * p3
    ap1, ap2, ap3 = a * p1, a * p2, a * p3
    b12, b13, b23 = bp1 * p2, bp1 * p3, bp2 * p3  # shared by the symmetric pairs
    return K.mat([
        [c + bp1 * p1, b12 - ap3, b13 + ap2],
        [b12 + ap3, c + bp2 * p2, b23 - ap1],
        [b13 - ap2, b23 + ap1, c + bp3 * p3],
    ])


def exp_so3(phi):
    """Rodrigues formula ``exp(φ̃) = I + (sin θ/θ) φ̃ + ((1 − cos θ)/θ²) φ̃²``, θ = ‖φ‖.

    Small θ uses series guarded on θ² (finite values and gradients at φ = 0).  A Dual
    argument ``φ + εφ°`` (screw / motion vector) gives the motion tensor ``exp(d ñ̃)``.

    Parameters
    ----------
    phi : (..., 3) rotation vector, CasADi (3, 1) or Dual

    Returns
    -------
    (..., 3, 3) rotation matrix (Dual motion tensor for dual input)
    """
    phi = check_array(phi, (3,), "phi")
    return apply_chunked(_exp, (phi,), ((3,),), (3, 3))


def _quat_log(q):
    """Rotation vector of a unit quaternion with q0 >= 0: ``2 atan2(‖e‖, e0) e/‖e‖``."""
    e0, e1, e2, e3 = K.comps(q, 4)
    s2 = e1 * e1 + e2 * e2 + e3 * e3
    small = K.primal(s2) < SMALL_ANGLE2
    s2s = K.where(small, 1.0, s2)
    s = K.sqrt(s2s)
    e0s = K.where(small, e0, 1.0)
    x2 = s2 / (e0s * e0s)  # only used in the small branch, where e0 ~ 1
    series = (2.0 / e0s) * (1.0 - x2 / 3.0 + x2 * x2 / 5.0 - x2 * x2 * x2 / 7.0)
    f = K.where(small, series, 2.0 * K.atan2(s, e0) / s)
    return K.vec([f * e1, f * e2, f * e3])


def log_so3(R, orthogonalize=False, tol=ORTHO_TOL):
    """Rotation vector ``φ = axial(log R)`` with angle ``‖φ‖ ∈ [0, π]``.

    Computed through the singularity-free quaternion (:func:`matrix_to_quat`, ``q0 >= 0``) as
    ``φ = 2 atan2(‖e‖, e0) e/‖e‖``, with a series for small ``‖e‖`` (finite gradients at
    the identity) and no special case at π.  A dual orthogonal ``R`` (motion tensor) gives the
    dual motion vector ``(d + εd°) n̄`` of the screw motion.

    Parameters
    ----------
    R : (..., 3, 3) array, CasADi (3, 3) or Dual

    Returns
    -------
    (..., 3) rotation vector (Dual for dual input)
    """
    R = check_rotation(R, "R", orthogonalize=orthogonalize, tol=tol)
    return apply_chunked(lambda x: _quat_log(_m2q(x)), (R,), ((3, 3),), (3,))
