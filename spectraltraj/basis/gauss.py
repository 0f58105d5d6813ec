"""Legendre–Gauss (LG) and Legendre–Gauss–Radau (LGR) bases.

Unlike the Lobatto bases, these grids miss one end (Radau) or both ends
(Gauss) of the interval.  Besides the common :class:`~spectraltraj.basis.Basis`
interface (interpolant of degree ``n - 1`` through the ``n = N`` nodes), they
carry the *support* of the state polynomial used by GPOPS-II style
transcriptions: the nodes plus the missing end point that the state is also
known at, with the differentiation matrix ``support_D`` (n, n + 1) of the
degree-``n`` interpolant through the support, and the integration operator
``quadrature_matrix(eta)``.
"""
from __future__ import annotations

import functools

import numpy as np

from ._common import (Basis, as_values, barycentric_differentiation, barycentric_matrix,
                      check_derivative, check_interval, check_size, readonly)
from .legendre import _legendre_pair, legendre_vandermonde

_EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------- native data
def _newton(step, x, maxiter=100):
    """Iterate ``x <- x - step(x)`` until the largest step is at most 4 ulp of 1 (quadratic convergence)."""
    for _ in range(maxiter):
        dx = step(x)
        x = x - dx
        if np.max(np.abs(dx), initial=0.0) <= 4 * _EPS:
            break
    return x


@functools.lru_cache(maxsize=64)
def _lg_native(N):
    """LG nodes (ascending), weights, barycentric weights on [-1, 1].

    The nodes are the zeros of ``P_N``, found by Newton's iteration started
    from Tricomi's approximation ``x_k ~ (1 - 1/(8 N^2) + 1/(8 N^3)) cos(pi (4k - 1) / (4N + 2))``
    (error O(N^-4), so that every start lies in the basin of its own zero),
    on the left half only (the nodes are then exactly antisymmetric, 0 in the
    middle for odd N).  ``P_N' = N (x P_N - P_{N-1}) / (x^2 - 1)``; the weights
    are ``2 / ((1 - x^2) P_N'(x)^2) = 2 (1 - x^2) / (N P_{N-1}(x))^2``, evaluated
    in a combination of the two forms whose first derivative in ``x`` vanishes
    at the zero (node rounding does not enter to first order), and the
    barycentric weights ``1 / P_N'(x_j)``.

    Returns
    -------
    xi, w, lam : (N,) ndarray
        Read-only.
    """
    h = (N + 1) // 2  # left half, with the middle zero for odd N
    k = np.arange(1, h + 1)
    x = -(1.0 - 1.0 / (8.0 * N ** 2) + 1.0 / (8.0 * N ** 3)) * np.cos(np.pi * (4 * k - 1) / (4 * N + 2))

    def step(x):
        pm, p = _legendre_pair(x, N)
        dp = N * (x * p - pm) / ((x - 1.0) * (x + 1.0))
        return p / dp

    x = _newton(step, x)
    if N % 2 == 1:
        x[h - 1] = 0.0
    x = np.concatenate([x, -x[:N - h][::-1]])
    pm, p = _legendre_pair(x, N)
    dp = N * (x * p - pm) / ((x - 1.0) * (x + 1.0))
    s = (1.0 - x) * (1.0 + x)
    w1 = 2.0 / (s * dp * dp)         # d log w1 / dx = -2x / (1 - x^2) at a zero
    w2 = 2.0 * s / (N * N * pm * pm)  # d log w2 / dx = -2x (N + 1) / (1 - x^2)
    w = w1 * (w1 / w2) ** (1.0 / N)   # stationary: first-order insensitive to the node's rounding
    return readonly(x), readonly(w), readonly(1.0 / dp)


@functools.lru_cache(maxsize=64)
def _lgr_native(N):
    """Standard LGR nodes (ascending, ``xi_0 = -1``), weights, barycentric weights on [-1, 1].

    The nodes are the zeros of ``f = P_{N-1} + P_N``: -1 and the zeros of
    ``q = f / (1 + x)`` (the Gauss–Jacobi points of weight ``1 + x``), found by
    Newton's iteration on ``q`` started from the Jacobi asymptotics
    ``x_k ~ cos(pi (k - 1/4) / N)``, k = 1..N-1.  With
    ``f' = N (P_N - P_{N-1}) / (x - 1)`` the barycentric weights are
    ``1 / f'(x_j) = sign(f'(x_j)) sqrt((1 - x_j) w_j) / 2`` and the weights
    ``w_j = (1 - x_j) / (N^2 P_{N-1}(x_j)^2)`` (``2 / N^2`` at -1), evaluated in
    a form whose first derivative in ``x_j`` vanishes (see the code), so that the
    rounding of a node near +1 (where ``d log w / dx ~ N^3``) does not spoil it.

    Returns
    -------
    xi, w, lam : (N,) ndarray
        Read-only.
    """
    k = np.arange(N - 1, 0, -1)
    x = np.cos(np.pi * (k - 0.25) / N)  # ascending

    def step(x):
        pm, p = _legendre_pair(x, N)
        f = pm + p
        df = N * (p - pm) / (x - 1.0)
        return f * (1.0 + x) / (df * (1.0 + x) - f)  # Newton step on q = f / (1 + x)

    if N > 1:
        x = _newton(step, x)
    x = np.concatenate([[-1.0], x])
    if N == 1:
        return readonly(x), readonly(np.array([2.0])), readonly(np.array([1.0]))
    pm, p = _legendre_pair(x, N)
    # (1 - x) / (N^2 P_{N-1}^2) = (1 - x) / (N^2 P_N^2) at a node, with d log / dx equal to
    # -(2N + 1) / (1 - x) and (2N - 1) / (1 - x): the geometric mean with exponents alpha and
    # 1 - alpha, alpha = (2N - 1) / (4N), is first-order insensitive to the node's rounding
    alpha = (2.0 * N - 1.0) / (4.0 * N)
    w = (1.0 - x) / (N * N * np.abs(pm) ** (2.0 * alpha) * np.abs(p) ** (2.0 * (1.0 - alpha)))
    # |1 / f'(x_j)| = sqrt((1 - x_j) w_j) / 2, sign of f' = N (P_N - P_{N-1}) / (x - 1)
    lam = np.sign(pm - p) * np.sqrt((1.0 - x) * w) / 2.0
    return readonly(x), readonly(w), readonly(lam)


def legendre_integral_vandermonde(x, degree):
    """``Phi[i, k] = int_{-1}^{x_i} P_k`` for k = 0..degree.

    ``int_{-1}^x P_0 = 1 + x`` and ``int_{-1}^x P_k = (P_{k+1} - P_{k-1}) / (2k + 1)``
    (k >= 1); exactly 0 at x = -1.

    Parameters
    ----------
    x : (m,) ndarray
    degree : int

    Returns
    -------
    (m, degree + 1) ndarray
    """
    V = legendre_vandermonde(x, degree + 1)
    Phi = np.empty((x.shape[0], degree + 1))
    Phi[:, 0] = 1.0 + x
    k = np.arange(1, degree + 1)
    Phi[:, 1:] = (V[:, 2:] - V[:, :-2]) / (2.0 * k + 1.0)
    return Phi


def cardinal_legendre_coefficients(xi, lam):
    """Legendre coefficients of the cardinal polynomials through the native nodes ``xi``.

    ``C[k, j] = (2k + 1)/2 int_{-1}^{1} P_k l_j``, k = 0..n-1, by the
    Gauss–Legendre rule of n points (exact: the integrand has degree <= 2n - 2).

    Parameters
    ----------
    xi : (n,) ndarray
        Distinct nodes in [-1, 1].
    lam : (n,) ndarray
        Their barycentric weights.

    Returns
    -------
    (n, n) ndarray
        ``l_j = sum_k C[k, j] P_k``.
    """
    n = xi.shape[0]
    t, w, _ = _lg_native(n)
    L = barycentric_matrix(xi, lam, t)                     # l_j(t_g)
    s = (2.0 * np.arange(n) + 1.0) / 2.0
    return (s[:, None] * legendre_vandermonde(t, n - 1).T * w[None, :]) @ L


# ----------------------------------------------------------------------------- classes
class _GaussType(Basis):
    """Common part of :class:`LegendreGauss` and :class:`LegendreRadau`.

    Subclasses set, in ``__init__``, the native nodes ``xi``, weights, the
    barycentric weights ``_lam``, the native support ``_xs`` with its barycentric
    weights ``_lam_s`` and ``support_index``, then call :meth:`_finish`.
    """

    def _finish(self, xi, w, lam, xs, lam_s, index):
        a, b = self.interval
        self.mu = 0.5 * (b - a)
        self.xi = xi
        self._lam = lam
        self._xs = readonly(np.asarray(xs, dtype=float))
        self._lam_s = readonly(np.asarray(lam_s, dtype=float))
        self.support_index = readonly(np.asarray(index, dtype=np.intp))
        support = self._to_physical(self._xs)
        support[self._xs == -1.0] = a  # the end points exactly
        support[self._xs == 1.0] = b
        self.support = readonly(support)
        self.nodes = readonly(support[self.support_index].copy())
        self.weights = readonly(self.mu * w)

    def _to_physical(self, xi):
        a, b = self.interval
        return 0.5 * (a * (1.0 - xi) + b * (1.0 + xi))

    def _to_native(self, x):
        """Native points of physical ``x``, exact on the support (hence the nodes), clipped."""
        a, b = self.interval
        xi = np.clip((2.0 * x - (a + b)) / (b - a), -1.0, 1.0)
        hits = np.clip(np.searchsorted(self.support, x), 0, self.n)
        exact = self.support[hits] == x
        xi[exact] = self._xs[hits[exact]]
        return xi

    @property
    def n(self):
        """Number of grid points, N."""
        return self.N

    def _build(self, name):
        if name == "D":
            return barycentric_differentiation(self._lam, self.xi[:, None] - self.xi[None, :]) / self.mu
        if name == "B":
            return self.quadrature_matrix(self.nodes)
        if name == "Ds":
            return barycentric_differentiation(self._lam_s, self._xs[:, None] - self._xs[None, :]) / self.mu
        if name == "support_D":
            return self._op("Ds")[self.support_index]
        if name == "C":
            return cardinal_legendre_coefficients(self.xi, self._lam)
        if name.startswith("Ds"):  # Ds{k}: exact for polynomials of degree <= N
            return self._op("Ds") @ self._support_differentiation(int(name[2:]) - 1)
        if name.startswith("D"):  # D{k}: exact for polynomials of degree <= N - 1
            return self.D @ self.differentiation_matrix(int(name[1:]) - 1)
        raise KeyError(name)

    def _matrix(self, x, d):
        L = barycentric_matrix(self.xi, self._lam, self._to_native(x))
        if d == 0:
            return L
        if d > self.N - 1:
            return np.zeros_like(L)
        return L @ self.differentiation_matrix(d)

    # ---- support of the state polynomial
    @property
    def support_D(self):
        """(n, n + 1) derivative at the nodes of the degree-n interpolant through
        :attr:`support` (physical units; the GPOPS-II differentiation matrix).
        Cached, read-only."""
        return self._op("support_D")

    def _support_differentiation(self, order):
        if order == 0:
            return readonly(np.eye(self.n + 1))
        return self._op("Ds" if order == 1 else f"Ds{order}")

    def support_interpolation_matrix(self, eta, derivative=0):
        """Cardinal functions of :attr:`support` (degree n) at arbitrary points.

        Parameters
        ----------
        eta : float or (m,) array_like
            Physical points in ``interval``.
        derivative : int, optional
            Derivative order (physical units).

        Returns
        -------
        (m, n + 1) ndarray
            ``M @ X`` evaluates the degree-n interpolant of the support values ``X``.
        """
        d = check_derivative(derivative)
        x = self._check_points(eta)
        L = barycentric_matrix(self._xs, self._lam_s, self._to_native(x))
        if d == 0:
            return L
        if d > self.N:
            return np.zeros_like(L)
        return L @ self._support_differentiation(d)

    def quadrature_matrix(self, eta):
        """Integrals of the cardinal polynomials from ``a`` to arbitrary points.

        Parameters
        ----------
        eta : float or (m,) array_like
            Physical upper limits in ``interval``.

        Returns
        -------
        (m, n) ndarray
            ``Q[k, j] = int_a^{eta_k} l_j``: ``Q @ f`` integrates the degree
            n - 1 interpolant of node values ``f``; ``quadrature_matrix(nodes) = B``,
            ``quadrature_matrix([b])[0] = weights``.  Exact through the
            Legendre series of the cardinal polynomials.
        """
        xi = self._to_native(self._check_points(eta))
        return self.mu * (legendre_integral_vandermonde(xi, self.N - 1) @ self._op("C"))

    # ---- Legendre coefficients
    def to_coefficients(self, values):
        """Legendre coefficients ``a_k`` (k < n) with ``p(eta) = sum_k a_k P_k(xi(eta))``, along axis 0.

        Exact by the node quadrature (degree <= 2n - 2 is integrated exactly).

        Parameters
        ----------
        values : (n, ...) array_like

        Returns
        -------
        (n, ...) ndarray
        """
        v = as_values(values, self.n)
        return np.tensordot(self._op("C"), v, axes=(1, 0))

    def from_coefficients(self, c):
        """Node values of ``sum_k c_k P_k(xi)``; inverse of :meth:`to_coefficients`."""
        c = as_values(c, self.n, "c")
        return np.tensordot(legendre_vandermonde(self.xi, self.N - 1), c, axes=(1, 0))


class LegendreGauss(_GaussType):
    r"""Legendre–Gauss basis on ``interval``: the N zeros of ``P_N``, no end point.

    Parameters
    ----------
    N : int
        Number of points (N >= 1); the interpolant through them has degree N - 1.
    interval : (float, float), optional
        Physical interval (a, b), default (-1, 1).

    Attributes
    ----------
    nodes, weights : (n,) ndarray
        Physical LG nodes (ascending, inside (a, b)) and weights
        ``mu * 2 / ((1 - xi^2) P_N'(xi)^2)``, exact for degree <= 2N - 1.
    support : (n + 1,) ndarray
        ``[a, nodes]``: the support of the degree-n state polynomial.
    support_index : (n,) ndarray of int
        ``arange(1, n + 1)``: the nodes' positions in ``support``.
    mu : float
        ``(b - a) / 2``.

    Notes
    -----
    ``D`` (n, n): barycentric (weights ``1 / P_N'(xi_j)``), negative-sum
    diagonal, exact for degree <= N - 1.  ``B = quadrature_matrix(nodes)``
    (Birkhoff, ``(B f)_i = int_a^{eta_i} p_f``); ``B @ D = I - 1 l(a)^T`` with
    ``l(a) = interpolation_matrix(a)[0]``.  ``support_D`` (n, n + 1) is exact
    for degree <= N and ``support_D @ quadrature_matrix(support) = I``: the
    differential (GPOPS-II) and integral forms of the transcription agree.
    """

    kind = "legendre-gauss"

    def __init__(self, N, interval=(-1.0, 1.0)):
        self.N = check_size(N, "N", minimum=1)
        self.interval = check_interval(interval)
        self._key = (self.N, self.interval)
        xi, w, lam = _lg_native(self.N)
        lam_s = np.concatenate([[(-1.0) ** self.N], lam / (1.0 + xi)])  # 1 / ((1 + x) P_N)'
        self._finish(xi, w, lam, np.concatenate([[-1.0], xi]), lam_s, np.arange(1, self.N + 1))

    @classmethod
    def _from_key(cls, key):
        return cls(*key)


class LegendreRadau(_GaussType):
    r"""Legendre–Gauss–Radau basis on ``interval``.

    Parameters
    ----------
    N : int
        Number of points (N >= 1); the interpolant through them has degree N - 1.
    interval : (float, float), optional
        Physical interval (a, b), default (-1, 1).
    flipped : bool, optional
        False (default): the standard LGR points, zeros of ``P_{N-1} + P_N``,
        which include ``a`` (as in GPOPS-II).  True: their mirror image, which
        includes ``b`` and not ``a``.

    Attributes
    ----------
    nodes, weights : (n,) ndarray
        Physical nodes (ascending) and weights, exact for degree <= 2N - 2;
        standard: ``mu * 2 / N^2`` at ``a``, ``mu (1 - xi_j) / (N^2 P_{N-1}(xi_j)^2)``.
    support : (n + 1,) ndarray
        Standard: ``[nodes, b]``; flipped: ``[a, nodes]``.
    support_index : (n,) ndarray of int
        Positions of the nodes in ``support``.
    flipped : bool
    mu : float
        ``(b - a) / 2``.

    Notes
    -----
    ``D`` (n, n): barycentric (weights ``1 / f'(xi_j)``, ``f = P_{N-1} + P_N``),
    negative-sum diagonal, exact for degree <= N - 1.  ``B = quadrature_matrix(nodes)``
    (standard: row 0 zero and ``B @ D = I - 1 e_0^T``).  ``support_D``
    (n, n + 1) is exact for degree <= N, and
    ``support_D @ quadrature_matrix(support) = I``.
    """

    kind = "legendre-radau"

    def __init__(self, N, interval=(-1.0, 1.0), flipped=False):
        self.N = check_size(N, "N", minimum=1)
        self.interval = check_interval(interval)
        if not isinstance(flipped, (bool, np.bool_)):
            raise ValueError(f"Expected `flipped` to be a bool, got {flipped!r}")
        self.flipped = bool(flipped)
        self._key = (self.N, self.interval, self.flipped)
        xi, w, lam = _lgr_native(self.N)
        xs = np.concatenate([xi, [1.0]])
        lam_s = np.concatenate([lam / (xi - 1.0), [0.5]])  # 1 / ((x - 1) f)'
        index = np.arange(self.N)
        if self.flipped:  # mirror image: barycentric weights reversed (up to a common sign)
            xi, w, lam = (readonly(-xi[::-1].copy()), readonly(w[::-1].copy()), readonly(lam[::-1].copy()))
            xs, lam_s, index = -xs[::-1], lam_s[::-1], index + 1
        self._finish(xi, w, lam, xs, lam_s, index)

    @classmethod
    def _from_key(cls, key):
        return cls(*key)
