"""Rigid-body motion: motion tensors, screw exp/log, dual quaternions, dual velocity (paper §2.4–2.6).

A motion tensor is the dual orthogonal matrix ``𝓡 = R + ε r̃ R`` (a :class:`Dual` with parts
``(..., 3, 3)``), where ``R`` maps material to inertial components and ``r`` is the inertial
position of the material frame's origin.  Every motion operation is the rotation operation of
:mod:`.rotation` applied to dual arguments (principle of transference): its primal part *is*
the rotation operation.  Composition is ``A @ B``, inverse ``A.T``, relative motion ``A.T @ B``.
"""
from __future__ import annotations

import numpy as np

from . import _backend as B
from . import dual as K
from .dual import Dual
from .rotation import _exp, _m2q, _q2m, _qmul, _quat_log, axial, skew
from ._validate import ORTHO_TOL, UNIT_TOL, check_array, check_quat, check_rotation

__all__ = [
    "motion_tensor", "motion_parts", "relative_motion", "exp_motion", "log_motion",
    "screw_parameters", "dualquat_from_pose", "pose_from_dualquat", "motion_to_dualquat",
    "dualquat_to_motion", "velocity", "virtual_motion", "quat_velocity", "quat_rate",
]


def motion_tensor(R, r):
    """Motion tensor ``R + ε r̃ R`` from rotation ``R (..., 3, 3)`` and position ``r (..., 3)``."""
    R = check_array(R, (3, 3), "R")
    r = check_array(r, (3,), "r")
    if isinstance(R, Dual) or isinstance(r, Dual):
        raise ValueError("`R` and `r` must be real (primal) arrays, not Dual")
    return Dual(R, K.matmul(skew(r), R))


def motion_parts(M, check=True, tol=ORTHO_TOL):
    """Rotation and position ``(R, r)`` of a motion tensor, ``r̃ = R° Rᵀ`` (``r = axial(R°Rᵀ)``)."""
    if not isinstance(M, Dual):
        raise ValueError("Expected `M` to be a Dual motion tensor R + ε r̃R")
    if check:
        M = check_rotation(M, "M", tol=tol)
    R = M.primal
    return R, axial(K.matmul(M.dual, K.transpose(R)))


def relative_motion(A, B):
    """Relative rotation / motion ``Aᵀ B`` (resolved in the frame of ``A``)."""
    A = check_array(A, (3, 3), "A")
    B = check_array(B, (3, 3), "B")
    return K.matmul(K.transpose(A), B)


def exp_motion(phi):
    """Screw motion ``exp(d ñ̃)`` of a dual motion vector ``φ + εφ°`` (Chasles).

    ``φ = d n̄`` (rotation) and ``φ° = d° n̄ + d (r_a × n̄)`` (slide ``d°`` along the axis through
    ``r_a``).  Same code as :func:`exp_so3` on dual numbers.

    Parameters
    ----------
    phi : Dual with parts (..., 3)

    Returns
    -------
    Dual (..., 3, 3) motion tensor
    """
    phi = check_array(K.lift(phi), (3,), "phi")
    return _exp(phi)


def log_motion(M, tol=ORTHO_TOL):
    """Dual motion vector ``(d + εd°) n̄̂`` of a motion tensor, ``d ∈ [0, π]``.

    ``exp_motion(log_motion(M)) = M``; the dual part equals ``T⁻¹(φ) Rᵀ r`` with the
    geodesic tangent tensor (paper §2.5).
    """
    M = check_rotation(K.lift(M), "M", tol=tol)
    return _quat_log(_m2q(M))


def screw_parameters(M, tol=ORTHO_TOL):
    """Chasles parameters of a motion tensor (numeric): rotation ``d``, slide ``d°``, axis, point.

    Returns
    -------
    d : (...,) rotation angle in [0, π]
    d_slide : (...,) translation along the axis, ``n̄ᵀ r``
    n : (..., 3) unit axis (``[1, 0, 0]`` for a pure translation: then ``d_slide = ‖r‖`` along
        ``n = r/‖r‖`` when ``r ≠ 0``)
    point : (..., 3) point of the axis closest to the origin (zero for pure translations)
    """
    if not isinstance(M, Dual) or B.is_casadi(M.primal):
        raise ValueError("Expected `M` to be a numeric Dual motion tensor (screw_parameters is "
                         "numpy only)")
    phi = log_motion(M, tol=tol)
    ph = np.asarray(phi.primal)
    pd = np.asarray(phi.dual)
    d = np.linalg.norm(ph, axis=-1)
    small = d < 1e-12
    ds = np.where(small, 1.0, d)
    n = ph / ds[..., None]
    _, r = motion_parts(M, check=False)
    r = np.asarray(r)
    rn = np.linalg.norm(r, axis=-1)
    n_tr = np.where((rn > 0)[..., None], r / np.where(rn > 0, rn, 1.0)[..., None],
                    np.array([1.0, 0.0, 0.0]))
    n = np.where(small[..., None], n_tr, n)
    slide = np.sum(n * pd, axis=-1)
    slide = np.where(small, rn, slide)
    moment = (pd - slide[..., None] * n) / ds[..., None]           # r_a × n̄
    point = np.where(small[..., None], 0.0, np.cross(n, moment))
    return d, slide, n, point


# ---------------------------------------------------------------------- dual quaternions
def dualquat_from_pose(q, r, normalize=False, tol=UNIT_TOL):
    """Unit dual quaternion ``q + ε ½ r̂ ⊗ q`` (``r̂ = {0; r}``) of rotation ``q`` and position ``r``.

    Parameters
    ----------
    q : (..., 4) unit quaternion, scalar first
    r : (..., 3) inertial position

    Returns
    -------
    Dual (..., 4)
    """
    q = check_quat(q, "q", normalize=normalize, tol=tol)
    r = check_array(r, (3,), "r")
    r1, r2, r3 = K.comps(r, 3)
    rq = K.vec([0.0 * r1, r1, r2, r3])
    return Dual(q, 0.5 * _qmul(rq, q))


def pose_from_dualquat(e, normalize=False, tol=UNIT_TOL):
    """``(q, r)`` of a unit dual quaternion: ``r = 2 vect(q° ⊗ q^c)``."""
    if not isinstance(e, Dual):
        raise ValueError("Expected `e` to be a Dual quaternion")
    e = check_quat(e, "e", normalize=normalize, tol=tol)
    q0, q1, q2, q3 = K.comps(e.primal, 4)
    qc = K.vec([q0, -q1, -q2, -q3])
    rq = _qmul(e.dual, qc)
    c = K.comps(rq, 4)
    return e.primal, K.vec([2.0 * c[1], 2.0 * c[2], 2.0 * c[3]])


def motion_to_dualquat(M, tol=ORTHO_TOL):
    """Unit dual quaternion of a motion tensor (singularity-free, primal ``q0 >= 0``).

    Shepperd/Klumpp on dual numbers (same code as :func:`matrix_to_quat`); agrees with the
    eigen-system route of eqs. 37–38 (:func:`~spectraltraj.kinematics.davenport_quat`).
    """
    M = check_rotation(K.lift(M), "M", tol=tol)
    return _m2q(M)


def dualquat_to_motion(e, normalize=False, tol=UNIT_TOL):
    """Motion tensor of a unit dual quaternion (paper eq. 14, dual)."""
    e = check_quat(K.lift(e), "e", normalize=normalize, tol=tol)
    return _q2m(e)


# ---------------------------------------------------------------------- velocities
def velocity(R, dR):
    """Material (dual) velocity ``v = axial(Rᵀ R')`` (paper eq. 5).

    Raw ``R, R'`` give the angular velocity / curvature ``ω``; motion tensors
    ``𝓡, 𝓡'`` (Dual) give ``v = ω + ε Rᵀ r'``.

    Parameters
    ----------
    R, dR : (..., 3, 3) arrays, CasADi (3, 3), or Dual
    """
    R = check_array(R, (3, 3), "R")
    dR = check_array(dR, (3, 3), "dR")
    return axial(K.matmul(K.transpose(R), dR))


def virtual_motion(R, deltaR):
    """Virtual (dual) rotation ``δu = axial(Rᵀ δR)`` (paper eq. 6), material components.

    Together with :func:`velocity` it satisfies the transpositional relation (eq. 7)
    ``δv = δu' + ṽ δu``.
    """
    R = check_array(R, (3, 3), "R")
    deltaR = check_array(deltaR, (3, 3), "deltaR")
    return axial(K.matmul(K.transpose(R), deltaR))


def quat_velocity(q, dq):
    """Material (dual) velocity from a unit (dual) quaternion and its derivative: ``2 vect(q^c ⊗ q')``."""
    q = check_array(q, (4,), "q")
    dq = check_array(dq, (4,), "dq")
    q0, q1, q2, q3 = K.comps(q, 4)
    w = _qmul(K.vec([q0, -q1, -q2, -q3]), dq)
    c = K.comps(w, 4)
    return K.vec([2.0 * c[1], 2.0 * c[2], 2.0 * c[3]])


def quat_rate(q, v):
    """Quaternion kinematics ``q' = ½ q ⊗ {0; v}`` (paper eq. 16), material ``v``."""
    q = check_array(q, (4,), "q")
    v = check_array(v, (3,), "v")
    v1, v2, v3 = K.comps(v, 3)
    return 0.5 * _qmul(q, K.vec([0.0 * v1, v1, v2, v3]))
