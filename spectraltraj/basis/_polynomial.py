"""Common part of the Gauss–Lobatto polynomial bases (Chebyshev, Legendre)."""
from __future__ import annotations

import functools

import numpy as np

from ._common import (Basis, as_values, barycentric_differentiation, barycentric_matrix,
                      check_interval, check_size, readonly)


class PolynomialBasis(Basis):
    """Lagrange interpolation through N+1 Gauss–Lobatto points mapped to [a, b].

    The affine map is ``eta = (a (1 - xi) + b (1 + xi)) / 2`` (exact at the
    ends), ``mu = d eta / d xi = (b - a) / 2``.  Subclasses provide the native
    data through ``_native(N)`` -> ``(xi, w_native, lam)`` (read-only arrays)
    and ``_native_B(N)``; optionally ``_native_diff(N)`` with accurate node
    differences ``xi_i - xi_j``.
    """

    def __init__(self, N, interval=(-1.0, 1.0)):
        self.N = check_size(N, "N", minimum=1)
        self.interval = check_interval(interval)
        self._key = (self.N, self.interval)
        a, b = self.interval
        self.mu = 0.5 * (b - a)
        xi, w, lam = self._native(self.N)
        self.xi = xi
        self._lam = lam
        nodes = 0.5 * (a * (1.0 - xi) + b * (1.0 + xi))
        nodes[0], nodes[-1] = a, b
        self.nodes = readonly(nodes)
        self.weights = readonly(self.mu * w)

    @classmethod
    def _from_key(cls, key):
        return cls(*key)

    @property
    def n(self):
        """Number of grid points, N + 1."""
        return self.N + 1

    def _native_diff(self, N):
        return self.xi[:, None] - self.xi[None, :]

    def _build(self, name):
        if name == "D":
            return barycentric_differentiation(self._lam, self._native_diff(self.N)) / self.mu
        if name == "B":
            return self.mu * self._native_B(self.N)
        if name.startswith("D"):  # D{k}: exact for polynomials of degree <= N
            return self.D @ self.differentiation_matrix(int(name[1:]) - 1)
        raise KeyError(name)

    def _matrix(self, x, d):
        xi = (2.0 * x - (self.interval[0] + self.interval[1])) / (self.interval[1] - self.interval[0])
        # map the physical nodes exactly onto the native ones, so that node hits stay exact
        hits = np.clip(np.searchsorted(self.nodes, x), 0, self.n - 1)
        exact = self.nodes[hits] == x
        xi[exact] = self.xi[hits[exact]]
        L = barycentric_matrix(self.xi, self._lam, xi)
        if d == 0:
            return L
        if d > self.N:
            return np.zeros_like(L)
        return L @ self.differentiation_matrix(d)

    def _check_coefficients(self, c):
        return as_values(c, self.n, "c")

    # ---- the uniform grid interface of the Gauss / Radau bases (see ``gauss.py``)
    @property
    def support(self):
        """(n,) support of the state polynomial: the nodes themselves (Lobatto grid)."""
        return self.nodes

    @property
    def support_index(self):
        """(n,) int positions of the nodes in :attr:`support`: ``arange(n)``."""
        return readonly(np.arange(self.n))

    @property
    def support_D(self):
        """(n, n) differentiation matrix on :attr:`support`: :attr:`D`."""
        return self.D

    def support_interpolation_matrix(self, eta, derivative=0):
        """(m, n) cardinal functions of :attr:`support`: :meth:`interpolation_matrix`."""
        return self.interpolation_matrix(eta, derivative)

    def quadrature_matrix(self, eta):
        """Integrals of the cardinal polynomials from ``a`` to arbitrary points.

        Parameters
        ----------
        eta : float or (m,) array_like
            Physical upper limits in ``interval``.

        Returns
        -------
        (m, n) ndarray
            ``Q[k, j] = int_a^{eta_k} I_j``; ``quadrature_matrix(nodes) = B``
            (to rounding), ``quadrature_matrix([b])[0] = weights``.  Exact,
            through the Legendre series of the cardinal polynomials.
        """
        from .gauss import legendre_integral_vandermonde

        x = self._check_points(eta)
        a, b = self.interval
        xi = np.clip((2.0 * x - (a + b)) / (b - a), -1.0, 1.0)
        hits = np.clip(np.searchsorted(self.nodes, x), 0, self.n - 1)
        exact = self.nodes[hits] == x
        xi[exact] = self.xi[hits[exact]]
        C = _cardinal_coefficients(type(self), self._key)
        return self.mu * (legendre_integral_vandermonde(xi, self.N) @ C)


@functools.lru_cache(maxsize=16)
def _cardinal_coefficients(cls, key):
    """Legendre coefficients (n, n) of the cardinal polynomials of ``cls(*key)`` (read-only)."""
    from .gauss import cardinal_legendre_coefficients

    b = cls._from_key(key)
    return readonly(cardinal_legendre_coefficients(b.xi, b._lam))
