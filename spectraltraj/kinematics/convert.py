"""Interop converters: scipy (scalar-last) quaternions, Euler angles, axis–angle, 4×4 transforms."""
from __future__ import annotations

import numpy as np

from . import _backend as B
from . import dual as K
from ._validate import ORTHO_TOL, UNIT_TOL, check_array, check_rotation
from .motion import motion_parts, motion_tensor
from .rotation import _exp, log_so3

__all__ = [
    "quat_from_scipy", "quat_to_scipy", "euler_to_matrix", "matrix_to_euler",
    "axis_angle_to_matrix", "matrix_to_axis_angle", "motion_to_homogeneous",
    "homogeneous_to_motion", "quat_sign_continuous",
]


def quat_from_scipy(q_xyzw):
    """Scalar-first quaternion ``(..., 4)`` from scipy's **scalar-last** ``(x, y, z, w)`` order.

    Use with ``scipy.spatial.transform.Rotation.as_quat()``.  No normalization is done.
    """
    q = check_array(q_xyzw, (4,), "q_xyzw")
    x, y, z, w = K.comps(q, 4)
    return K.vec([w, x, y, z])


def quat_to_scipy(q):
    """Scipy's **scalar-last** ``(x, y, z, w)`` order from a scalar-first quaternion ``(..., 4)``.

    Use with ``scipy.spatial.transform.Rotation.from_quat(...)``.
    """
    q = check_array(q, (4,), "q")
    w, x, y, z = K.comps(q, 4)
    return K.vec([x, y, z, w])


# ---------------------------------------------------------------------- Euler angles
_SEQS = ("313", "321")


def _elementary(axis, a):
    c, s = K.cos(a), K.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    if axis == 1:
        return K.mat([[o, z, z], [z, c, -s], [z, s, c]])
    if axis == 2:
        return K.mat([[c, z, s], [z, o, z], [-s, z, c]])
    return K.mat([[c, -s, z], [s, c, z], [z, z, o]])


def euler_to_matrix(angles, seq="313"):
    """Rotation matrix of body-fixed (intrinsic) Euler angles.

    ``seq="313"``: ``R = R3(a1) R1(a2) R3(a3)`` (precession, nutation, spin);
    ``seq="321"``: ``R = R3(a1) R2(a2) R1(a3)`` (yaw, pitch, roll).  Equal to scipy's
    ``Rotation.from_euler("ZXZ" / "ZYX", angles)``.

    Parameters
    ----------
    angles : (..., 3) array or CasADi (3, 1)
    seq : {"313", "321"}
    """
    if seq not in _SEQS:
        raise ValueError(f"Unknown Euler sequence {seq!r}; expected one of {_SEQS}")
    angles = check_array(angles, (3,), "angles")
    a1, a2, a3 = K.comps(angles, 3)
    axes = [int(c) for c in seq]
    return K.matmul(K.matmul(_elementary(axes[0], a1), _elementary(axes[1], a2)),
                    _elementary(axes[2], a3))


def matrix_to_euler(R, seq="313", orthogonalize=False, tol=ORTHO_TOL):
    """Euler angles ``(..., 3)`` of a rotation matrix (inverse of :func:`euler_to_matrix`).

    Ranges: ``313``: ``a1, a3 ∈ (−π, π]``, ``a2 ∈ [0, π]``; ``321``: ``a1, a3 ∈ (−π, π]``,
    ``a2 ∈ [−π/2, π/2]``.  At gimbal lock (``sin a2 = 0`` for 313, ``cos a2 = 0`` for 321) the
    convention ``a3 = 0`` is used.
    """
    if seq not in _SEQS:
        raise ValueError(f"Unknown Euler sequence {seq!r}; expected one of {_SEQS}")
    R = check_rotation(R, "R", orthogonalize=orthogonalize, tol=tol)
    M = K.mcomps(R, 3)
    if seq == "313":
        sa2 = K.sqrt(M[0][2] * M[0][2] + M[1][2] * M[1][2] + 1e-300)
        lock = sa2 < 1e-12
        a2 = K.atan2(sa2, M[2][2])
        a1 = K.where(lock, K.atan2(M[1][0], M[0][0]), K.atan2(M[0][2], -M[1][2]))
        a3 = K.where(lock, 0.0, K.atan2(M[2][0], M[2][1]))
    else:
        ca2 = K.sqrt(M[2][1] * M[2][1] + M[2][2] * M[2][2] + 1e-300)
        lock = ca2 < 1e-12
        a2 = K.atan2(-M[2][0], ca2)
        a1 = K.where(lock, K.atan2(-M[0][1], M[1][1]), K.atan2(M[1][0], M[0][0]))
        a3 = K.where(lock, 0.0, K.atan2(M[2][1], M[2][2]))
    return K.vec([a1, a2, a3])


# ---------------------------------------------------------------------- axis-angle
def axis_angle_to_matrix(axis, angle, normalize=False, tol=UNIT_TOL):
    """Rotation by ``angle (...,)`` about the unit ``axis (..., 3)``: ``exp(angle·axis̃)``."""
    axis = check_array(axis, (3,), "axis")
    if normalize:
        axis = K.normalize(axis)
    elif not B.is_casadi(K.primal(axis)):
        dev = np.abs(np.linalg.norm(np.asarray(K.primal(axis)), axis=-1) - 1.0)
        if dev.size and float(np.max(dev)) > tol:
            raise ValueError(f"`axis` is not a unit vector: |‖axis‖ − 1| = {float(np.max(dev)):.1e} "
                             f"> {tol:.0e} (pass normalize=True to normalize)")
    if not isinstance(angle, K.Dual):
        angle = B.as_input(angle)
    return _exp(K.vec([angle * c for c in K.comps(axis, 3)]))


def matrix_to_axis_angle(R, orthogonalize=False, tol=ORTHO_TOL):
    """``(axis (..., 3), angle (...,))`` of a rotation, angle in [0, π] (axis ``e1`` at identity)."""
    phi = log_so3(R, orthogonalize=orthogonalize, tol=tol)
    th2 = K.dot(phi, phi)
    small = th2 < 1e-300
    th = K.sqrt(K.where(small, 1.0, th2))
    c = K.comps(phi, 3)
    axis = K.vec([K.where(small, 1.0, c[0] / th), K.where(small, 0.0, c[1] / th),
                  K.where(small, 0.0, c[2] / th)])
    return axis, K.where(small, 0.0, th)


# ---------------------------------------------------------------------- homogeneous 4×4
def motion_to_homogeneous(M, tol=ORTHO_TOL):
    """4×4 homogeneous transform ``[[R, r], [0, 1]]`` of a motion tensor ``R + ε r̃R``."""
    R, r = motion_parts(M, tol=tol)
    Rc = K.mcomps(R, 3)
    rc = K.comps(r, 3)
    z = 0.0 * rc[0]
    return K.mat([Rc[0] + [rc[0]], Rc[1] + [rc[1]], Rc[2] + [rc[2]], [z, z, z, 1.0 + z]])


def homogeneous_to_motion(H, tol=ORTHO_TOL):
    """Motion tensor ``R + ε r̃R`` of a 4×4 homogeneous transform (last row must be 0 0 0 1)."""
    H = check_array(H, (4, 4), "H")
    if not B.is_casadi(H):
        dev = np.abs(H[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0]))
        if dev.size and float(np.max(dev)) > tol:
            raise ValueError(f"`H` last row is not [0, 0, 0, 1]: deviation {float(np.max(dev)):.1e}"
                             f" > {tol:.0e}")
        R = check_rotation(H[..., :3, :3], "H[:3, :3]", tol=tol)
        return motion_tensor(R, H[..., :3, 3])
    return motion_tensor(H[:3, :3], H[:3, 3])


# ---------------------------------------------------------------------- sign continuity
def quat_sign_continuous(q, axis=0):
    """Flip signs of a sampled (dual) quaternion field so that neighbours have ``q_kᵀ q_{k−1} >= 0``.

    Numeric only.  The first sample keeps its sign.  For a periodic field the result may end
    with ``−q_0`` (double-cover: interpolate over a double period, paper §7.2).

    Parameters
    ----------
    q : (..., 4) array or Dual; samples along ``axis``
    axis : int
        Sampling axis (not the last one).
    """
    q = check_array(q, (4,), "q")
    if B.is_casadi(K.primal(q)):
        raise ValueError("`q`: quat_sign_continuous is numeric (numpy) only")
    P = np.asarray(K.primal(q))
    if P.ndim < 2:
        return q
    ax = axis % (P.ndim - 1) if axis < 0 else axis
    if ax >= P.ndim - 1:
        raise ValueError(f"`axis`={axis} must be a sampling axis of q with shape {P.shape}")
    Pm = np.moveaxis(P, ax, 0)
    dots = np.sum(Pm[1:] * Pm[:-1], axis=-1)
    flips = np.concatenate([np.ones((1,) + dots.shape[1:]), np.where(dots < 0, -1.0, 1.0)])
    sign = np.moveaxis(np.cumprod(flips, axis=0), 0, ax)[..., None]
    if isinstance(q, K.Dual):
        return K.Dual(q.primal * sign, q.dual * sign)
    return P * sign
