"""Fast evaluation of ``Σ_k I_k^{(d)}(η) X_k`` without forming the dense weight matrix.

The schemes only need weighted sums of the embedded node values (9 matrix or 4 quaternion
components, or velocities; twice that for dual numbers).  For the bases of
:mod:`spectraltraj.basis` these sums are evaluated from the basis' own coefficients
(``basis.to_coefficients``): the Chebyshev recurrence and one matrix product, the real Fourier
series, and ``scipy.interpolate.BSpline`` on the control points for B-splines (local, O(p)
per point).  Any other basis (Legendre, tensor products, user node sets) falls back to the
dense ``basis.interpolation_matrix``.  The result equals ``interpolation_matrix(eta, d) @ X``
to rounding (checked in ``tests/test_interp_schemes.py``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["weights", "LazyWeights", "dense"]

_EPS = np.finfo(float).eps


class LazyWeights:
    """Stands for the (m, n) weight matrix; ``apply(X)`` returns ``W @ X`` along axis 0."""

    def __init__(self, basis, eta, derivative):
        self.basis, self.eta, self.derivative = basis, eta, derivative
        self.shape = (eta.shape[0], basis.n)

    def dense(self):
        return self.basis.interpolation_matrix(self.eta, derivative=self.derivative)

    def apply(self, X):
        X = np.asarray(X, dtype=float)
        flat = X.reshape(X.shape[0], -1)
        return self._apply(flat).reshape((self.shape[0],) + X.shape[1:])


class _Chebyshev(LazyWeights):
    def _apply(self, F):
        a, b = self.basis.interval
        xi = np.clip((2.0 * self.eta - (a + b)) / (b - a), -1.0, 1.0)
        c = self.basis.to_coefficients(F)
        if self.derivative:
            c = np.polynomial.chebyshev.chebder(c, m=self.derivative, scl=2.0 / (b - a), axis=0)
        return (c.T @ _chebyshev_T(xi, self.basis.n)[:c.shape[0]]).T


_T_CACHE = {}


def _chebyshev_T(xi, n):
    """(n, m) matrix of T_k(ξ_i) by the three-term recurrence (stable on [-1, 1]).

    The last matrix is kept, so that the value and derivative sums at the same points
    (``f.evaluate``) share it."""
    key = (n, xi.shape[0], hash(xi.tobytes()))
    hit = _T_CACHE.get("last")
    if hit is not None and hit[0] == key:
        return hit[1]
    Tm = np.empty((n, xi.shape[0]))
    Tm[0] = 1.0
    if n > 1:
        Tm[1] = xi
    x2 = 2.0 * xi
    for k in range(2, n):
        np.multiply(x2, Tm[k - 1], out=Tm[k])
        Tm[k] -= Tm[k - 2]
    Tm.flags.writeable = False
    _T_CACHE["last"] = (key, Tm)
    return Tm


class _Fourier(LazyWeights):
    def _apply(self, F):
        M, T, d = self.basis.n, float(self.basis.period), self.derivative
        c = self.basis.to_coefficients(F)
        K = (M - 1) // 2
        w = 2.0 * np.pi / T
        k = np.arange(1, K + 1)
        th = np.outer(self.eta, w * k)
        # d-th derivative of cos / sin: shift the phase by d π/2 and scale by (k w)^d
        scale = (w * k) ** d
        C = np.cos(th + 0.5 * np.pi * d) * scale
        S = np.sin(th + 0.5 * np.pi * d) * scale
        out = C @ c[1:2 * K + 1:2] + S @ c[2:2 * K + 1:2]
        if d == 0:
            out = out + c[0]
        if M % 2 == 0:
            q = 0.5 * M * w
            out = out + np.outer(q ** d * np.cos(q * self.eta + 0.5 * np.pi * d), c[-1])
        return out


class _BSpline(LazyWeights):
    def _apply(self, F):
        from scipy.interpolate import BSpline as SciBSpline
        bs = self.basis
        p = bs.degree
        g = bs.to_coefficients(F)
        x = self.eta
        if bs.periodic:
            nfun = len(bs.knots) - p - 1
            g = g[(np.arange(nfun) - p) % bs.n]
            a, b = bs.interval
            x = a + np.mod(x - a, bs.period)
            x = np.where(x >= b, a, x)
        spl = SciBSpline(np.asarray(bs.knots), g, p, extrapolate=True)
        if self.derivative:
            spl = spl.derivative(self.derivative)
        return spl(x)


_KINDS = {"chebyshev": _Chebyshev, "fourier": _Fourier, "bspline": _BSpline}


def weights(basis, eta, derivative=0):
    """Weights for ``combine``: a :class:`LazyWeights` for known 1-D bases, else dense."""
    cls = _KINDS.get(getattr(basis, "kind", None))
    if cls is None or getattr(basis, "dim", 1) != 1:
        return basis.interpolation_matrix(eta, derivative=derivative)
    x = np.asarray(eta, dtype=float)
    if not getattr(basis, "periodic", False):
        a, b = basis.interval
        tol = 64 * _EPS * max(abs(a), abs(b), b - a)
        out = (x < a - tol) | (x > b + tol)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise ValueError(f"Expected `eta` inside the interval [{a!r}, {b!r}], got {x[i]!r} "
                             f"at index {i}")
        x = np.clip(x, a, b)
    return cls(basis, x, derivative)


def dense(W):
    """The (m, n) matrix of ``W`` (lazy or already dense)."""
    return W.dense() if isinstance(W, LazyWeights) else W
