"""Chebyshev–Gauss–Lobatto basis (paper appendix D.1, eqs. 76–83, 91)."""
from __future__ import annotations

import functools

import numpy as np
import scipy.fft
import scipy.linalg

from ._common import as_values, readonly
from ._polynomial import PolynomialBasis


# ----------------------------------------------------------------------------- native data
@functools.lru_cache(maxsize=64)
def _cgl_native(N):
    """Ascending CGL points, Clenshaw–Curtis weights, barycentric weights on [-1, 1]."""
    j = np.arange(N + 1)
    # -cos(pi j / N) written as a sine: exactly antisymmetric, exact 0 in the middle
    xi = np.sin(np.pi * (2 * j - N) / (2 * N))
    # Clenshaw–Curtis: w_j = DCT-I(m)_j / (c_j N) with m_k = int_{-1}^{1} T_k
    k = np.arange(N + 1)
    m = np.zeros(N + 1)
    m[::2] = 2.0 / (1.0 - k[::2].astype(float) ** 2)
    w = scipy.fft.dct(m, type=1) / N
    w[0] /= 2.0
    w[-1] /= 2.0
    w = 0.5 * (w + w[::-1])  # symmetric to rounding
    lam = np.where(j % 2 == 0, 1.0, -1.0)
    lam[0] *= 0.5
    lam[-1] *= 0.5
    return readonly(xi), readonly(w), readonly(lam)


def _values_to_coefficients(f):
    """Chebyshev coefficients a_k (f = sum a_k T_k(xi)) of values at ascending CGL points, axis 0."""
    N = f.shape[0] - 1
    if N == 0:
        return f.copy()
    y = scipy.fft.dct(f, type=1, axis=0) / N
    y[0] /= 2.0
    y[-1] /= 2.0
    y[1::2] *= -1.0  # T_k(-cos t) = (-1)^k cos(k t)
    return y


def _coefficients_to_values(a):
    """Inverse of :func:`_values_to_coefficients` (evaluation at ascending CGL points)."""
    N = a.shape[0] - 1
    if N == 0:
        return a.copy()
    b = np.array(a, dtype=float, copy=True)
    b[1::2] *= -1.0
    b[1:-1] *= 0.5
    return scipy.fft.dct(b, type=1, axis=0)


def _integrate_coefficients(a):
    """Coefficients (N+2, ...) of the antiderivative vanishing at xi = -1.

    Uses int T_0 = T_1, int T_1 = T_2 / 4, and
    int T_k = T_{k+1} / (2 (k+1)) - T_{k-1} / (2 (k-1)) for k >= 2.
    """
    N = a.shape[0] - 1
    A = np.empty((N + 2,) + a.shape[1:])
    k = np.arange(2, N + 2).reshape((-1,) + (1,) * (a.ndim - 1))
    np.divide(a[1:N + 1], 2.0 * k, out=A[2:N + 2])
    A[2:N] -= a[3:N + 1] / (2.0 * k[:N - 2])
    A[1] = a[0] - 0.5 * a[2] if N >= 2 else a[0]
    sign = np.where(np.arange(1, N + 2) % 2 == 0, 1.0, -1.0)
    A[0] = -np.tensordot(sign, A[1:], axes=(0, 0))  # value 0 at xi = -1, where T_k = (-1)^k
    return A


@functools.lru_cache(maxsize=16)
def _cgl_B_native(N):
    """Birkhoff integration matrix on [-1, 1]: DCT, coefficient integration, DCT back.

    Only the columns j <= N/2 are transformed; the others follow from the
    symmetry of the nodes, ``B[i, N - j] = w_j - B[N - i, j]``
    (``int_{-1}^{x_i} l_{N-j} = int_{-x_i}^{1} l_j``).
    """
    w = _cgl_native(N)[1]
    h = N // 2
    E = np.zeros((N + 1, h + 1))
    E[np.arange(h + 1), np.arange(h + 1)] = 1.0
    A = _integrate_coefficients(_values_to_coefficients(E))
    A[N - 1] += A[N + 1]  # T_{N+1} coincides with T_{N-1} on the CGL points of degree N
    half = _coefficients_to_values(A[:N + 1])
    B = np.empty((N + 1, N + 1))
    B[:, :h + 1] = half
    j = np.arange(N - h)  # columns N - j > N/2
    B[:, N - j] = w[j][None, :] - half[::-1, j]
    B[0] = 0.0
    return readonly(B)


def _cgl_diff(N):
    """xi_i - xi_j = 2 sin(s (i + j)) sin(s (i - j)), s = pi / 2N, without cancellation."""
    s = np.pi / (2 * N)
    plus = np.sin(s * np.arange(2 * N + 1))  # sin(s (i + j)): a Hankel matrix
    minus = np.sin(s * np.arange(N + 1))     # sin(s |i - j|): a symmetric Toeplitz matrix
    T = scipy.linalg.toeplitz(minus)
    T[np.triu_indices(N + 1, 1)] *= -1.0     # sign of i - j
    return 2.0 * scipy.linalg.hankel(plus[:N + 1], plus[N:]) * T


# ----------------------------------------------------------------------------- class
class Chebyshev(PolynomialBasis):
    r"""Chebyshev–Gauss–Lobatto basis on ``interval``.

    Nodes ``xi_i = -cos(pi i / N)``, i = 0..N (ascending, paper eq. 79), mapped
    to ``eta`` in [a, b].

    Parameters
    ----------
    N : int
        Polynomial degree (N >= 1); the grid has ``n = N + 1`` points.
    interval : (float, float), optional
        Physical interval (a, b), default (-1, 1).

    Attributes
    ----------
    nodes : (n,) ndarray
        Physical nodes (read-only).
    weights : (n,) ndarray
        Clenshaw–Curtis weights for ``int_a^b f d eta`` (exact for degree <= N).
    chebyshev_weights : (n,) ndarray
        Paper eq. 80, native variable: ``int_{-1}^1 f / sqrt(1 - xi^2) d xi
        ~ sum w_k f_k`` with ``w_k = pi / (c_k N)`` (sum = pi, no ``mu`` factor).
    mu : float
        ``(b - a) / 2``.

    Notes
    -----
    ``D`` uses barycentric weights ``(-1)^j delta_j`` and exact trigonometric
    node differences, with the negative-sum diagonal (eq. 91 computed stably).
    ``B`` is the Birkhoff matrix ``(B f)_i = int_a^{eta_i} p_f d eta``: values
    -> Chebyshev coefficients (DCT-I), integration of the Chebyshev series,
    folding ``T_{N+1}`` onto ``T_{N-1}`` (equal on the grid), DCT-I back.
    Row 0 is zero and the last row equals ``weights``.  ``B @ D = I - 1 e_0^T``
    exactly; ``D @ B f = f`` for node values of polynomials of degree <= N - 1.
    """

    kind = "chebyshev"

    @staticmethod
    def _native(N):
        return _cgl_native(N)

    @staticmethod
    def _native_B(N):
        return _cgl_B_native(N)

    def _native_diff(self, N):
        return _cgl_diff(N)

    @property
    def chebyshev_weights(self):
        """Paper eq. 80: ``pi / (c_k N)`` with ``c_0 = c_N = 2``, else 1 (native, sum = pi)."""
        w = np.full(self.n, np.pi / self.N)
        w[0] *= 0.5
        w[-1] *= 0.5
        return readonly(w)

    def to_coefficients(self, values):
        """Chebyshev coefficients ``a_k`` with ``p(eta) = sum_k a_k T_k(xi(eta))``, along axis 0.

        Parameters
        ----------
        values : (n, ...) array_like
            Node values.

        Returns
        -------
        (n, ...) ndarray
        """
        return _values_to_coefficients(as_values(values, self.n))

    def from_coefficients(self, c):
        """Node values of ``sum_k c_k T_k(xi)``; inverse of :meth:`to_coefficients`."""
        return _coefficients_to_values(self._check_coefficients(c))
