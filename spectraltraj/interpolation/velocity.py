"""Velocity-based (Birkhoff) interpolation, paper §6 (eqs. 65-66).

The (dual) velocity is interpolated in the linear space se(3), ``v(η) = Σ I_k(η) v_k``
(eq. 65), and the kinematic compatibility equation ``p' = T⁻¹(p) v(η)`` (eq. 66, written in
the physical variable, i.e. ``dp/dξ = μ T⁻¹(p) v`` with ``dη = μ dξ``) is integrated on each
interval ``[η_k, η_{k+1}]`` from ``p(η_k) = 0``; then ``ℛ(η) = ℛ_k ℛ(p(η))``.  Every
evaluation point integrates from the largest grid point ``η_k <= η`` (for periodic bases the
interval after the last grid point wraps to the first), so ``ℛ(η_k) = ℛ_k`` exactly and the
field jumps at ``η_{k+1}`` by the integration's mismatch with ``ℛ_{k+1}`` — a property of
the scheme, which ties velocities to motions only through the constraint
``p_{k,k+1} = p(ℛ_kᵀ ℛ_{k+1})`` of a solver.

Integrator (why)
----------------
Fixed-step **Gauss-Legendre implicit Runge-Kutta** with ``s`` stages (order ``2s``,
adjustable; tableau computed from the Legendre nodes), each step solved by fixed-point
iteration.  Reasons: (1) every query point has its own integration length ``η − η_k``; a
fixed number of steps lets all points advance together as one vectorised batch (no per-point
Python loop, unlike ``solve_ivp``); (2) the spectral interpolants converge to ~1e-14, so the
integrator must be far more accurate than the interpolation: order ``2s = 8`` with
``h ‖v‖ <= 0.25`` gives local errors below 1e-15, whereas ``solve_ivp`` with practical
tolerances would cap the measured convergence; (3) the dual (motion) part is integrated by
the same iteration in dual arithmetic (its equation is linear given the primal part).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from spectraltraj.kinematics import param_to_matrix, tangent_tensor_inv
from spectraltraj.kinematics import dual as K

from ._common import InterpolationError, chunks, combine
from ._evaluate import weights

__all__ = ["gauss_legendre_tableau", "VelocityField"]


@lru_cache(maxsize=None)
def gauss_legendre_tableau(s: int):
    """Butcher tableau ``(c, A, b)`` of the ``s``-stage Gauss-Legendre method (order ``2s``).

    ``c`` are the Legendre roots mapped to ``[0, 1]``, ``b`` the Gauss weights and
    ``A[i, j] = ∫_0^{c_i} ℓ_j(τ) dτ`` with ``ℓ_j`` the Lagrange polynomials on ``c``.
    """
    if not isinstance(s, (int, np.integer)) or s < 1:
        raise ValueError(f"Expected `stages` to be a positive integer, got {s!r}")
    x, w = np.polynomial.legendre.leggauss(int(s))
    c, b = (x + 1) / 2, w / 2
    A = np.empty((s, s))
    for j in range(s):
        others = np.delete(c, j)
        coef = np.atleast_1d(np.poly(others)) / np.prod(c[j] - others)
        integ = np.polyint(coef)
        A[:, j] = np.polyval(integ, c) - np.polyval(integ, 0.0)
    return c, A, b


def _lincomb(coef, X):
    """``Σ_j coef[.., j] X[j]`` for raw or Dual stage stacks ``X`` (s, m, 3)."""
    if isinstance(X, K.Dual):
        return K.Dual(np.tensordot(coef, X.primal, axes=(-1, 0)),
                      np.tensordot(coef, X.dual, axes=(-1, 0)))
    return np.tensordot(coef, X, axes=(-1, 0))


class VelocityField:
    """Evaluator of the velocity-based scheme on a 1-D basis.

    Parameters
    ----------
    basis : 1-D basis (Chebyshev, Legendre, Fourier, BSpline, ...)
    field : (n, 3, 3) ndarray or Dual
        Node rotations / motion tensors.
    vel : (n, 3) ndarray or Dual
        Node (dual) velocities ``ω_k (+ ε Rᵀr')_k`` in the material frame.
    family, m : str, int
        Parameter vector of the relative motion (default the rotation/motion vector).
    stages : int
        Gauss-Legendre stages (order ``2·stages``).
    max_step : float
        Upper bound on ``h · max_k ‖ω_k‖`` that sets the (fixed) number of steps.
    """

    def __init__(self, basis, field, vel, family="geodesic", m=2, stages=4, max_step=0.25):
        if getattr(basis, "dim", 1) != 1:
            raise ValueError("The velocity-based scheme is one-dimensional (paper §6): it cannot "
                             "be used with a tensor-product basis")
        self.basis, self.field, self.vel = basis, field, vel
        self.family, self.m = family, m
        self.tableau = gauss_legendre_tableau(stages)
        nodes = np.asarray(basis.nodes, dtype=float)
        if np.any(np.diff(nodes) <= 0):
            raise ValueError("`basis.nodes` must be strictly increasing for the velocity scheme")
        self.periodic = bool(getattr(basis, "periodic", False))
        self.nodes = nodes
        if self.periodic:
            self.period = float(basis.period)
            ends = np.append(nodes, nodes[0] + self.period)
        else:
            ends = nodes
        wmax = float(np.max(np.linalg.norm(np.asarray(K.primal(vel)), axis=-1)))
        dmax = float(np.max(np.diff(ends)))
        self.steps = max(1, math.ceil(dmax * wmax / float(max_step)))
        self.max_iter = 60

    def _locate(self, eta):
        x = np.asarray(eta, dtype=float)
        if self.periodic:
            x = self.nodes[0] + np.mod(x - self.nodes[0], self.period)
        k = np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, len(self.nodes) - 1)
        return x, k

    def _v(self, t):
        return combine(weights(self.basis, t), self.vel)

    def velocity(self, eta):
        """Interpolated (dual) velocity, eq. 65, ``(m, 3)``."""
        return self._v(np.asarray(eta, dtype=float))

    def relative_parameters(self, eta):
        """``p(η)`` of the motion relative to the interval's left node, and the node index."""
        x, k = self._locate(eta)
        c, A, b = self.tableau
        s = len(c)
        out = []
        for sl in chunks(len(x), s * self.basis.n, budget=400_000):
            out.append(self._integrate(x[sl], k[sl], c, A, b))
        P = out[0] if len(out) == 1 else _concat(out)
        return P, k

    def _integrate(self, x, k, c, A, b):
        s, m = len(c), len(x)
        t0 = self.nodes[k]
        h = (x - t0) / self.steps
        dual = isinstance(self.vel, K.Dual)
        p = K.Dual(np.zeros((m, 3)), np.zeros((m, 3))) if dual else np.zeros((m, 3))
        for j in range(self.steps):
            ts = t0[None, :] + (j + c[:, None]) * h[None, :]              # (s, m)
            V = _reshape(self._v(ts.reshape(-1)), (s, m, 3))
            Kst = K.matvec(tangent_tensor_inv(_bcast(p, s), self.family, self.m), V)
            for it in range(self.max_iter):
                P = _bcast(p, s) + _lincomb(A, Kst) * h[None, :, None]
                Knew = K.matvec(tangent_tensor_inv(P, self.family, self.m), V)
                delta = _maxabs(Knew - Kst)
                Kst = Knew
                if delta <= 1e-15 * (1.0 + _maxabs(Kst)):
                    break
            else:
                raise InterpolationError(
                    f"velocity scheme: the Gauss-Legendre stage iteration did not converge "
                    f"(change {delta:.2e}); reduce `max_step`")
            p = p + _lincomb(b, Kst) * h[:, None]
        return p

    def evaluate(self, eta):
        """Interpolated field ``ℛ_k ℛ(p(η))`` ``(m, 3, 3)`` (raw or Dual)."""
        P, k = self.relative_parameters(eta)
        return K.matmul(self.field[k], param_to_matrix(P, self.family, self.m))


def _reshape(X, shape):
    if isinstance(X, K.Dual):
        return K.Dual(X.primal.reshape(shape), X.dual.reshape(shape))
    return X.reshape(shape)


def _bcast(p, s):
    if isinstance(p, K.Dual):
        return K.Dual(np.broadcast_to(p.primal, (s,) + p.primal.shape),
                      np.broadcast_to(p.dual, (s,) + p.dual.shape))
    return np.broadcast_to(p, (s,) + p.shape)


def _maxabs(X):
    if isinstance(X, K.Dual):
        return max(float(np.max(np.abs(X.primal), initial=0.0)),
                   float(np.max(np.abs(X.dual), initial=0.0)))
    return float(np.max(np.abs(X), initial=0.0))


def _concat(parts):
    if isinstance(parts[0], K.Dual):
        return K.Dual(np.concatenate([p.primal for p in parts]),
                      np.concatenate([p.dual for p in parts]))
    return np.concatenate(parts)
