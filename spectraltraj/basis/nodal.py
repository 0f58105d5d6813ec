"""Lagrange interpolation through arbitrary distinct points (the support of a transcription segment).

The Gauss-Lobatto bases interpolate through their own quadrature points.  A
Radau or Gauss segment carries its state on a different point set (the
collocation points plus a non-collocated end point); :class:`NodalPolynomial`
supplies the interpolation, differentiation and integration (quadrature)
operators on any such set.
"""
from __future__ import annotations

import functools

import numpy as np

from ._common import barycentric_differentiation, barycentric_matrix, readonly


@functools.lru_cache(maxsize=64)
def _gauss_native(q):
    return np.polynomial.legendre.leggauss(q)


def _barycentric_weights(x):
    """``1 / prod_{k != j} (x_j - x_k)`` scaled by the interval (overflow-safe for n <= ~500)."""
    n = x.size
    c = 4.0 / (x[-1] - x[0]) if n > 1 else 1.0      # capacity scaling: products stay O(1)
    diff = (x[:, None] - x[None, :]) * c
    np.fill_diagonal(diff, 1.0)
    lam = 1.0 / np.prod(diff, axis=1)
    return lam / np.max(np.abs(lam))


class NodalPolynomial:
    """Polynomial of degree ``n - 1`` through ``n`` distinct points.

    Parameters
    ----------
    points : (n,) array_like
        Distinct points, ascending.

    Attributes
    ----------
    nodes : (n,) ndarray
    n : int
    D : (n, n) ndarray
        Differentiation matrix on the nodes (negative-sum diagonal).

    Examples
    --------
    >>> import numpy as np
    >>> p = NodalPolynomial([0.0, 0.5, 1.0])
    >>> np.round(p.quadrature_matrix([0.5, 1.0]) @ np.array([1.0, 1.0, 1.0]), 12)
    array([0.5, 1. ])
    """

    def __init__(self, points):
        x = np.asarray(points, dtype=float).reshape(-1)
        if x.size < 1 or not np.all(np.isfinite(x)):
            raise ValueError(f"Expected `points` to be a finite (n,) array with n >= 1, got {points!r}")
        if x.size > 1 and not np.all(np.diff(x) > 0):
            raise ValueError("Expected `points` to be strictly increasing")
        self.nodes = readonly(x)
        self.n = int(x.size)
        self._lam = _barycentric_weights(x)
        self._D = None

    @property
    def D(self) -> np.ndarray:
        if self._D is None:
            if self.n == 1:
                self._D = readonly(np.zeros((1, 1)))
            else:
                self._D = readonly(barycentric_differentiation(self._lam, self.nodes[:, None] - self.nodes[None, :]))
        return self._D

    def interpolation_matrix(self, eta, derivative: int = 0) -> np.ndarray:
        """``(m, n)`` matrix of the cardinal functions (or their ``derivative``) at ``eta``."""
        eta = np.atleast_1d(np.asarray(eta, dtype=float)).reshape(-1)
        if self.n == 1:
            return np.ones((eta.size, 1)) if derivative == 0 else np.zeros((eta.size, 1))
        L = barycentric_matrix(self.nodes, self._lam, eta)
        for _ in range(int(derivative)):
            L = L @ self.D
        return L

    def quadrature_matrix(self, eta, start: float | None = None) -> np.ndarray:
        """``Q[k, j] = int_start^{eta_k} l_j`` (default ``start`` = the first node), shape (m, n).

        Gauss-Legendre quadrature of the cardinal functions with ``ceil(n / 2) + 1``
        points on every ``[start, eta_k]`` (exact for their degree ``n - 1``).
        """
        eta = np.atleast_1d(np.asarray(eta, dtype=float)).reshape(-1)
        a = float(self.nodes[0] if start is None else start)
        xg, wg = _gauss_native(self.n // 2 + 1)
        half = 0.5 * (eta - a)                                   # (m,)
        pts = a + half[:, None] * (1.0 + xg[None, :])            # (m, q)
        L = self.interpolation_matrix(pts.reshape(-1)).reshape(eta.size, xg.size, self.n)
        return np.einsum("mq,mqn->mn", half[:, None] * wg[None, :], L)
