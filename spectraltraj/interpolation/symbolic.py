"""Symbolic grid formulas of the interpolation schemes, for transcriptions.

All functions return :class:`casadi.Function` objects.  Node data are stored
column-wise: a (9, n) matrix holds one rotation per column (column-major
``vec(R_j)``), a (4, n) matrix one scalar-first quaternion per column.

* :func:`grid_omega_matrix` -- matrix-metric grid velocity, paper eq. 42:
  ``omega_j = sum_k D_jk axial(R_j^T R_k) = axial(R_j^T (sum_k D_jk R_k))``.
  The second form (axial is linear) keeps the dense part linear, so a
  transcription's constraint Jacobian has one dense *linear* block and a
  node-local bilinear part.
* :func:`grid_omega_quaternion` -- quaternion-metric grid velocity, eq. 48:
  ``omega_j = 2 sum_k D_jk vect(q_j^c (x) q_k)``.
* :func:`velocity_step` -- one interval of the velocity-based scheme (eq. 66):
  fixed-step RK4 on ``p' = T^{-1}(p) omega(eta)``, ``p(eta_k) = 0``, with
  ``omega`` sampled at the RK nodes (:func:`velocity_sample_points`).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.kinematics import axial, quat_conj, quat_mul, tangent_tensor_inv

__all__ = ["grid_omega_matrix", "grid_omega_quaternion", "velocity_step", "velocity_sample_points"]


def _check_D(D):
    D = np.asarray(D, dtype=float)
    if D.ndim != 2 or D.shape[0] != D.shape[1] or D.shape[0] < 2:
        raise ValueError(f"Expected `D` to be a square (n, n) matrix with n >= 2, got shape {D.shape}")
    return D


def _node_axial_rtg():
    r = ca.SX.sym("r", 9)
    g = ca.SX.sym("g", 9)
    R = ca.reshape(r, 3, 3)
    G = ca.reshape(g, 3, 3)
    return ca.Function("axial_RtG", [r, g], [axial(ca.mtimes(R.T, G))])


def _node_vect_qcg():
    q = ca.SX.sym("q", 4)
    g = ca.SX.sym("g", 4)
    s = quat_mul(quat_conj(q), g)
    return ca.Function("two_vect_qcg", [q, g], [2 * s[1:4]])


def grid_omega_matrix(D) -> ca.Function:
    """Matrix-metric angular velocity at the grid points (paper eq. 42).

    Parameters
    ----------
    D : array_like, shape (n, n)
        Differentiation matrix of the basis (physical units: the result is
        the velocity per unit of the basis variable).

    Returns
    -------
    casadi.Function
        ``omega = f(R)`` with ``R`` (9, n) (column j = column-major
        ``vec(R_j)``) and ``omega`` (3, n).
    """
    D = _check_D(D)
    n = D.shape[0]
    R = ca.MX.sym("R", 9, n)
    G = ca.mtimes(R, ca.DM(D.T))
    w = _node_axial_rtg().map(n)(R, G)
    return ca.Function("grid_omega_matrix", [R], [w], ["R"], ["omega"])


def grid_omega_quaternion(D) -> ca.Function:
    """Quaternion-metric angular velocity at the grid points (paper eq. 48).

    Parameters
    ----------
    D : array_like, shape (n, n)

    Returns
    -------
    casadi.Function
        ``omega = f(Q)`` with ``Q`` (4, n) unit quaternions (consistent signs)
        and ``omega`` (3, n).
    """
    D = _check_D(D)
    n = D.shape[0]
    Q = ca.MX.sym("Q", 4, n)
    G = ca.mtimes(Q, ca.DM(D.T))
    w = _node_vect_qcg().map(n)(Q, G)
    return ca.Function("grid_omega_quaternion", [Q], [w], ["Q"], ["omega"])


def velocity_sample_points(a: float, b: float, steps: int) -> np.ndarray:
    """Points where :func:`velocity_step` needs omega: ``a + (b - a) i / (2 steps)``.

    Returns
    -------
    ndarray, shape (2 steps + 1,)
    """
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"Expected `steps` >= 1, got {steps}")
    return a + (b - a) * np.arange(2 * steps + 1) / (2.0 * steps)


def velocity_step(steps: int = 4, family: str = "tangent", m: int = 2) -> ca.Function:
    """Relative rotation over one interval of the velocity-based scheme (eq. 66).

    Integrates ``dp/deta = T^{-1}(p) omega(eta)``, ``p(eta_a) = 0``, with
    ``steps`` classical RK4 steps; ``omega`` is given at the ``2 steps + 1``
    equally spaced points of :func:`velocity_sample_points` (start, mid and end
    of every step), typically interpolated by the basis.

    Parameters
    ----------
    steps : int
        Number of RK4 steps.
    family, m : str, int
        Parameter-vector family of :func:`spectraltraj.kinematics.tangent_tensor_inv`.

    Returns
    -------
    casadi.Function
        ``p = f(omega_samples, dt)`` with ``omega_samples`` (3, 2 steps + 1)
        in physical units, ``dt`` the interval length (scalar) and ``p``
        (3, 1) the parameter vector of ``R_a^T R_b``.
    """
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"Expected `steps` >= 1, got {steps}")
    W = ca.SX.sym("omega", 3, 2 * steps + 1)
    dt = ca.SX.sym("dt")
    h = dt / steps

    def rhs(p, w):
        return ca.mtimes(tangent_tensor_inv(p, family, m), w)

    p = ca.SX.zeros(3, 1)
    for i in range(steps):
        w0, w1, w2 = W[:, 2 * i], W[:, 2 * i + 1], W[:, 2 * i + 2]
        k1 = rhs(p, w0)
        k2 = rhs(p + 0.5 * h * k1, w1)
        k3 = rhs(p + 0.5 * h * k2, w1)
        k4 = rhs(p + h * k3, w2)
        p = p + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("velocity_step", [W, dt], [p], ["omega", "dt"], ["p"])
