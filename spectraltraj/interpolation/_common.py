"""Shared pieces of the interpolation schemes: node fields, weighted sums, extraction.

A node field is either a stack of rotation matrices ``(n, 3, 3)`` (raw numpy) or of motion
tensors ``ℛ_k = R_k + ε r̃_k R_k`` (:class:`~spectraltraj.kinematics.Dual`).  Every scheme is
written once with the generic operations of :mod:`spectraltraj.kinematics.dual`; the dual
part of the result is the motion (principle of transference), the primal part the rotation.
"""
from __future__ import annotations

import numpy as np

from spectraltraj.kinematics import axial, matrix_to_quat, skew
from spectraltraj.kinematics import dual as K
from spectraltraj.kinematics._validate import check_rotation

__all__ = ["InterpolationError", "motion_nodes", "combine", "position_of", "align_signs",
           "shepperd_signs", "node_quaternions", "chunks"]


class InterpolationError(ValueError):
    """A scheme was used outside its domain (no convergence, indefinite Hessian, ...).

    The message names the evaluation point and the pair of grid nodes responsible.
    """


def motion_nodes(nodes, positions=None, n=None, name="nodes"):
    """Validate node rotations (and positions) and build the node field.

    Parameters
    ----------
    nodes : (n, 3, 3) array_like
        Rotation matrices (material → inertial).
    positions : (n, 3) array_like, optional
        Inertial positions; if given the field is the dual motion tensor ``R + ε r̃ R``.
    n : int, optional
        Expected number of nodes.

    Returns
    -------
    ndarray (n, 3, 3) or Dual (n, 3, 3)
    """
    R = np.asarray(nodes, dtype=float)
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise ValueError(f"Expected `{name}` to have shape (n, 3, 3), got {R.shape}")
    if n is not None and R.shape[0] != n:
        raise ValueError(f"Expected `{name}` to have shape ({n}, 3, 3) (one per basis node), "
                         f"got {R.shape}")
    R = check_rotation(R, name)
    if positions is None:
        return R
    r = np.asarray(positions, dtype=float)
    if r.shape != (R.shape[0], 3):
        raise ValueError(f"Expected `positions` to have shape ({R.shape[0]}, 3), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("`positions` contains NaN or inf")
    return K.Dual(R, skew(r) @ R)


def combine(W, X):
    """``Σ_k W[i, k] X_k`` along the node axis for raw or Dual ``X`` of shape (n, ...).

    ``W`` is an (m, n) array or a lazy evaluator with ``apply`` (see ``_evaluate``)."""
    if hasattr(W, "apply"):
        if isinstance(X, K.Dual):
            return K.Dual(W.apply(X.primal), W.apply(X.dual))
        return W.apply(X)
    if isinstance(X, K.Dual):
        return K.Dual(np.tensordot(W, X.primal, axes=(1, 0)),
                      np.tensordot(W, X.dual, axes=(1, 0)))
    return np.tensordot(W, X, axes=(1, 0))


def position_of(Rm):
    """Inertial position ``r`` of a dual motion tensor (``r̃ = R° Rᵀ``), ``(..., 3)``."""
    return axial(Rm.dual @ np.swapaxes(Rm.primal, -1, -2))


def align_signs(Q, reference=None):
    """Flip (dual) quaternions so that successive primal parts have ``q_{k-1}·q_k >= 0``.

    With ``reference`` (4,) every quaternion is aligned with it instead.
    """
    P = np.array(K.primal(Q), dtype=float)
    sgn = np.ones(P.shape[0])
    if reference is not None:
        sgn = np.where(P @ np.asarray(reference, float) < 0, -1.0, 1.0)
    else:
        for k in range(1, P.shape[0]):
            if (sgn[k - 1] * P[k - 1]) @ P[k] < 0:
                sgn[k] = -1.0
    return _apply_sign(Q, sgn)


def shepperd_signs(Q):
    """Klumpp-Shepperd sign rule of the paper §7.2: the largest component is positive."""
    P = np.asarray(K.primal(Q), dtype=float)
    big = P[np.arange(P.shape[0]), np.argmax(np.abs(P), axis=1)]
    return _apply_sign(Q, np.where(big < 0, -1.0, 1.0))


def _apply_sign(Q, sgn):
    if isinstance(Q, K.Dual):
        return K.Dual(Q.primal * sgn[:, None], Q.dual * sgn[:, None])
    return np.asarray(Q) * sgn[:, None]


def node_quaternions(field, signs="continuous"):
    """Unit (dual) quaternions of the node field with the requested sign convention.

    Parameters
    ----------
    field : ndarray or Dual (n, 3, 3)
    signs : {"continuous", "extracted"}
        ``"continuous"``: successive nodes have non-negative primal inner products (the
        paper's requirement for eq. 44); ``"extracted"``: the Klumpp-Shepperd choice
        (largest component positive), which may jump between neighbours.
    """
    Q = matrix_to_quat(field)
    if signs == "continuous":
        return align_signs(Q)
    if signs == "extracted":
        return shepperd_signs(Q)
    raise ValueError(f"Unknown quaternion sign convention {signs!r}; valid names: "
                     "continuous, extracted")


def chunks(m, n, budget=200_000):
    """Slices of ``range(m)`` so that each chunk times ``n`` stays under ``budget``."""
    step = max(1, budget // max(n, 1))
    return [slice(i, min(i + step, m)) for i in range(0, m, step)]
