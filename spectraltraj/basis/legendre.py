"""Legendre–Gauss–Lobatto basis."""
from __future__ import annotations

import functools

import numpy as np

from ._common import as_values, readonly
from ._polynomial import PolynomialBasis


def legendre_vandermonde(x, degree):
    """``V[i, k] = P_k(x_i)`` for k = 0..degree by the three-term recurrence.

    Parameters
    ----------
    x : (m,) ndarray
    degree : int

    Returns
    -------
    (m, degree + 1) ndarray
    """
    P = np.empty((degree + 1, x.shape[0]))  # built degree by degree (contiguous rows)
    P[0] = 1.0
    if degree >= 1:
        P[1] = x
    for k in range(1, degree):
        P[k + 1] = ((2 * k + 1) * x * P[k] - k * P[k - 1]) / (k + 1)
    return P.T


def _legendre_pair(x, N):
    """(P_{N-1}(x), P_N(x)) by the recurrence, vectorised over x."""
    p0, p1 = np.ones_like(x), x.copy()
    for k in range(1, N):
        p0, p1 = p1, ((2 * k + 1) * x * p1 - k * p0) / (k + 1)
    return p0, p1


@functools.lru_cache(maxsize=64)
def _lgl_native(N):
    """LGL nodes (ascending), weights, barycentric weights on [-1, 1].

    The nodes are the zeros of ``(1 - x^2) P_N'(x)``, found by the Newton
    iteration ``x <- x - (x P_N - P_{N-1}) / ((N + 1) P_N)`` (note
    ``x P_N - P_{N-1} = (1 - x^2) P_N' / N`` and its derivative is
    ``(N + 1) P_N``) started from the Chebyshev–Gauss–Lobatto points.  The
    weights are ``2 / (N (N + 1) P_N(x_j)^2)``; the barycentric weights
    ``1 / P_N(x_j)`` (from ``omega'(x_j) = -N (N + 1) P_N(x_j)`` for
    ``omega = (1 - x^2) P_N'``).
    """
    h = N // 2
    j = np.arange(h + 1)
    x = np.sin(np.pi * (2 * j - N) / (2 * N))  # left half (and the middle), by symmetry
    for _ in range(100):
        pm, p = _legendre_pair(x, N)
        dx = (x * p - pm) / ((N + 1) * p)
        dx[0] = 0.0
        x = x - dx
        if np.max(np.abs(dx)) <= 4 * np.finfo(float).eps:
            break
    x[0] = -1.0
    if N % 2 == 0:
        x[h] = 0.0
    x = np.concatenate([x, -x[N - h - 1::-1]])
    _, p = _legendre_pair(x, N)
    w = 2.0 / (N * (N + 1) * p * p)
    lam = 1.0 / p
    return readonly(x), readonly(w), readonly(lam)


@functools.lru_cache(maxsize=16)
def _lgl_vandermonde(N):
    """``V[i, k] = P_k(x_i)`` on the LGL nodes for k = 0..N+1 (read-only)."""
    return readonly(legendre_vandermonde(_lgl_native(N)[0], N + 1))


@functools.lru_cache(maxsize=16)
def _lgl_to_coefficients(N):
    """Values -> Legendre coefficients: ``C[k, j] = s_k P_k(x_j) w_j``.

    ``s_k = (2k + 1)/2`` for k < N and ``s_N = N / 2`` (the discrete norm of
    P_N on the LGL grid is 2/N, not 2/(2N+1)); exact for degree <= N.
    """
    _, w, _ = _lgl_native(N)
    V = _lgl_vandermonde(N)
    s = (2.0 * np.arange(N + 1) + 1.0) / 2.0
    s[N] = N / 2.0
    return readonly((s[:, None] * V[:, :N + 1].T) * w[None, :])


@functools.lru_cache(maxsize=16)
def _lgl_B_native(N):
    """Birkhoff integration matrix on [-1, 1].

    Values -> Legendre coefficients by the (exact) LGL quadrature,
    ``a_k = s_k sum_j P_k(x_j) w_j f_j``, the series integrated with
    ``int_{-1}^x P_k = (P_{k+1} - P_{k-1}) / (2k + 1) =: Phi_k`` (k >= 1) and
    ``int_{-1}^x P_0 = P_0 + P_1``, evaluated at the nodes:
    ``B_ij = sum_k Phi_k(x_i) s_k P_k(x_j) w_j``.  The k >= 1 part is split by
    parity (``P_k`` has parity k, ``Phi_k`` parity k + 1, the nodes are
    symmetric), so only the quarter block ``i, j <= N/2`` is multiplied out,
    once for even and once for odd k: a quarter of the flops of the full
    product.
    """
    x, w, _ = _lgl_native(N)
    V = _lgl_vandermonde(N)
    s = (2.0 * np.arange(N + 1) + 1.0) / 2.0
    s[N] = N / 2.0
    k = np.arange(1, N + 1)
    h = N // 2
    Phi = (V[:h + 1, 2:N + 2] - V[:h + 1, 0:N]) / (2.0 * k + 1.0)  # Phi_k(x_i), k = 1..N, i <= N/2
    right = (V[:h + 1, 1:N + 1] * w[:h + 1, None]).T * s[1:, None]  # s_k P_k(x_j) w_j
    # k = 2, 4, ... (columns 1, 3, ...) and k = 1, 3, ... (columns 0, 2, ...)
    GE = np.ascontiguousarray(Phi[:, 1::2]) @ np.ascontiguousarray(right[1::2])
    GO = np.ascontiguousarray(Phi[:, 0::2]) @ np.ascontiguousarray(right[0::2])
    B = np.empty((N + 1, N + 1))
    q = slice(0, h + 1)  # rows / columns i <= N/2; B[::-1] etc. give their mirror images N - i
    B[q, q] = GE + GO
    B[::-1][q, q] = GO - GE
    B[:, ::-1][q, q] = GE - GO
    B[::-1, ::-1][q, q] = -GE - GO
    B += 0.5 * (1.0 + x)[:, None] * w[None, :]  # k = 0: s_0 Phi_0 P_0 w_j
    B[0] = 0.0
    return readonly(B)


class Legendre(PolynomialBasis):
    r"""Legendre–Gauss–Lobatto basis on ``interval``.

    Parameters
    ----------
    N : int
        Polynomial degree (N >= 1); the grid has ``n = N + 1`` points: ±1 and
        the zeros of ``P_N'``, mapped to [a, b].
    interval : (float, float), optional
        Physical interval (a, b), default (-1, 1).

    Attributes
    ----------
    nodes, weights : (n,) ndarray
        Physical LGL nodes and weights (``mu * 2 / (N (N+1) P_N(xi_j)^2)``),
        exact for polynomials of degree <= 2N - 1.
    mu : float
        ``(b - a) / 2``.

    Notes
    -----
    ``D`` from the barycentric weights ``1 / P_N(xi_j)`` with the
    negative-sum diagonal; ``B`` is the Birkhoff matrix
    ``(B f)_i = int_a^{eta_i} p_f d eta`` built through the Legendre series
    (row 0 zero, last row = ``weights``, ``B @ D = I - 1 e_0^T``).
    """

    kind = "legendre"

    @staticmethod
    def _native(N):
        return _lgl_native(N)

    @staticmethod
    def _native_B(N):
        return _lgl_B_native(N)

    def to_coefficients(self, values):
        """Legendre coefficients ``a_k`` with ``p(eta) = sum_k a_k P_k(xi(eta))``, along axis 0.

        Parameters
        ----------
        values : (n, ...) array_like

        Returns
        -------
        (n, ...) ndarray
        """
        v = as_values(values, self.n)
        return np.tensordot(_lgl_to_coefficients(self.N), v, axes=(1, 0))

    def from_coefficients(self, c):
        """Node values of ``sum_k c_k P_k(xi)``; inverse of :meth:`to_coefficients`."""
        c = self._check_coefficients(c)
        return np.tensordot(_lgl_vandermonde(self.N)[:, :self.n], c, axes=(1, 0))
