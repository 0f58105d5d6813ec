"""B-spline bases, clamped and periodic, used through cardinal functions (paper appendix E)."""
from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from ._common import Basis, as_values, check_interval, check_size, readonly

_EPS = np.finfo(float).eps


def bspline_basis(knots, degree, x, derivative=0):
    """All B-splines of a knot vector (or their derivatives) at points, by Cox–de Boor.

    Own implementation (paper eqs. 93, 94 with 0/0 := 0, and the derivative
    form ``dI_{k,q}/dx = q [I_{k,q-1} / (u_{k+q} - u_k) - I_{k+1,q-1} / (u_{k+q+1} - u_{k+1})]``,
    equivalent to eq. 97b), vectorised over points and functions.

    Parameters
    ----------
    knots : (K,) ndarray
        Non-decreasing knot vector.
    degree : int
        Degree p.
    x : (m,) ndarray
        Points in ``[knots[p], knots[K - p - 1]]``; each point is assigned to
        the span ``[u_j, u_{j+1})`` containing it, the last one closed.
    derivative : int
        Derivative order d >= 0.

    Returns
    -------
    (m, K - p - 1) ndarray
        ``A[i, k] = I_{k,p}^{(d)}(x_i)``.
    """
    u = np.asarray(knots, dtype=float)
    K, p = u.shape[0], degree
    nfun = K - p - 1
    if derivative > p:
        return np.zeros((x.shape[0], nfun))
    span = np.searchsorted(u, x, side="right") - 1
    span = np.clip(span, p, K - p - 2)
    A = np.zeros((x.shape[0], K - 1))
    A[np.arange(x.shape[0]), span] = 1.0
    xc = x[:, None]

    def ratio(num, den):
        with np.errstate(divide="ignore", invalid="ignore"):
            r = num / den
        return np.where(den > 0, r, 0.0)

    top = p - derivative
    for q in range(1, top + 1):  # values of degree q
        left = ratio(xc - u[None, :K - q - 1], (u[q:K - 1] - u[:K - q - 1])[None, :])
        right = ratio(u[None, q + 1:K] - xc, (u[q + 1:K] - u[1:K - q])[None, :])
        A = left * A[:, :K - q - 1] + right * A[:, 1:K - q]
    for q in range(top + 1, p + 1):  # derivative raising, degree q
        a = ratio(q, (u[q:K - 1] - u[:K - q - 1]))[None, :]
        b = ratio(q, (u[q + 1:K] - u[1:K - q]))[None, :]
        A = a * A[:, :K - q - 1] - b * A[:, 1:K - q]
    return A


class BSpline(Basis):
    r"""Spline interpolation of degree ``degree`` through N + 1 points, as cardinal functions.

    Parameters
    ----------
    N : int
        N + 1 grid points and N + 1 (distinct) B-spline functions, N >= 1.
    degree : int, optional
        Degree p with 1 <= p <= N (default 3, cubic).
    interval : (float, float), optional
        (a, b); default (-1, 1), or ``(knots[0], knots[-1])`` when ``knots`` is given.
    periodic : bool, optional
        Closed spline of period ``b - a`` (paper eqs. 98, 99): wrap-around knots
        and control points; ``C^{p-1}`` everywhere including the seam.
    knots : (N - p + 2,) or (N + 2,) array_like, optional
        Strictly increasing **breakpoints** (distinct knots) from a to b:
        ``N - p + 2`` of them for a clamped spline (end knots get multiplicity
        p + 1), ``N + 2`` for a periodic one (``u_0 .. u_{N+1}``).  Default uniform.

    Attributes
    ----------
    nodes : (n,) ndarray
        Interpolation sites: Greville abscissae ``(u_{i+1} + ... + u_{i+p}) / p``
        (Schoenberg–Whitney holds), wrapped into ``[a, b)`` and sorted when
        periodic (uniform odd degree: the breakpoints ``u_0 .. u_N``).
    knots : (K,) ndarray
        Full knot vector (periodic: extended by p knots on each side).
    weights : (n,) ndarray
        ``int_a^b I_k d eta`` of the cardinal functions.
    period : float or None
        ``b - a`` if periodic.
    mu : float
        ``(b - a) / 2`` (clamped), ``(b - a) / (2 pi)`` (periodic): the same
        native variables as Chebyshev / Fourier.

    Notes
    -----
    Cardinal functions ``I_k(eta) = sum_j N_j(eta) (M^{-1})_{jk}`` with the
    collocation matrix ``M_{ij} = N_j(eta_i)`` (eqs. 96 / 99), solved as a
    banded system (clamped, ``scipy.linalg.solve_banded``) or a sparse cyclic
    one (periodic, ``scipy.sparse.linalg.splu``).  ``D`` (and higher orders)
    are exact spline derivatives at the nodes.  ``B`` (clamped):
    ``(B f)_i = int_a^{eta_i} s_f``, by Gauss–Legendre on every piece between
    breakpoints and nodes (exact).  ``B`` (periodic), as for
    :class:`Fourier`: the zero-mean periodic antiderivative of ``s_f - mean(s_f)``.
    Coefficients (:meth:`to_coefficients`) are the control points ``g``.
    """

    kind = "bspline"

    def __init__(self, N, degree=3, interval=None, periodic=False, knots=None):
        self.N = check_size(N, "N", minimum=1)
        self.degree = p = check_size(degree, "degree", minimum=1)
        if p > self.N:
            raise ValueError(f"Expected `degree` < number of points N + 1 = {self.N + 1}, got {degree}")
        self.periodic = bool(periodic)
        nb = self.N + 2 if self.periodic else self.N - p + 2
        if knots is not None:
            brk = np.asarray(knots, dtype=float)
            if brk.ndim != 1 or brk.shape[0] != nb:
                raise ValueError(f"Expected `knots` to have shape ({nb},) (breakpoints for N={self.N}, "
                                 f"degree={p}, periodic={self.periodic}), got {brk.shape}")
            if not np.isfinite(brk).all():
                raise ValueError(f"Expected `knots` to be finite, got {brk.tolist()}")
            steps = np.diff(brk)
            if (steps <= 0).any():
                i = int(np.flatnonzero(steps <= 0)[0])
                raise ValueError(f"Expected `knots` to be strictly increasing, got {brk[i]!r} "
                                 f"followed by {brk[i + 1]!r} at index {i + 1}")
            if interval is not None and check_interval(interval) != (brk[0], brk[-1]):
                raise ValueError(f"Expected `interval` to equal (knots[0], knots[-1]) = "
                                 f"{(float(brk[0]), float(brk[-1]))}, got {tuple(interval)!r}")
            self.interval = (float(brk[0]), float(brk[-1]))
            knot_key = tuple(float(v) for v in brk)
        else:
            self.interval = check_interval((-1.0, 1.0) if interval is None else interval)
            a, b = self.interval
            brk = np.linspace(a, b, nb)
            brk[0], brk[-1] = a, b
            knot_key = None
        self._key = (self.N, p, self.interval, self.periodic, knot_key)
        a, b = self.interval
        self.breakpoints = readonly(brk)
        if self.periodic:
            P = b - a
            self.period = P
            self.mu = P / (2 * np.pi)
            ext = np.concatenate([brk[self.N + 1 - p:self.N + 1] - P, brk, brk[1:p + 1] + P])
            self.knots = readonly(ext)
            g = np.array([ext[i + 1:i + p + 1].mean() for i in range(p, self.N + p + 1)])
            g = np.where(g >= b, g - P, g)
            g = np.where(g < a, g + P, g)
            close = np.abs(g[:, None] - brk[None, :]) <= 8 * _EPS * max(abs(a), abs(b), P)
            g = np.where(close.any(1), brk[np.argmax(close, axis=1)], g)
            g = np.sort(np.where(g >= b, a, g))
        else:
            self.period = None
            self.mu = 0.5 * (b - a)
            full = np.concatenate([np.full(p, a), brk, np.full(p, b)])
            self.knots = readonly(full)
            g = np.array([full[i + 1:i + p + 1].mean() for i in range(self.N + 1)])
            g[0], g[-1] = a, b
        if np.any(np.diff(g) <= 0):
            raise ValueError(f"Expected `knots` giving distinct interpolation sites, got sites {g.tolist()}")
        self.nodes = readonly(g)

    @property
    def weights(self):
        """(n,) ``int_a^b I_k d eta`` (over one period if periodic). Cached, read-only."""
        return self._op("w")

    @classmethod
    def _from_key(cls, key):
        N, p, interval, periodic, knots = key
        return cls(N, degree=p, interval=None if knots is not None else interval,
                   periodic=periodic, knots=knots)

    @property
    def n(self):
        """Number of grid points, N + 1."""
        return self.N + 1

    # ---- evaluation of the (folded) B-spline functions
    def _wrap(self, x):
        a, b = self.interval
        if not self.periodic:
            return x
        y = a + np.mod(x - a, self.period)
        return np.where(y >= b, a, y)

    def basis_matrix(self, eta, derivative=0):
        """(m, n) B-spline functions ``N_j^{(d)}(eta)`` (periodic: folded, eq. 98), physical units."""
        x = self._wrap(self._check_points(eta))
        A = bspline_basis(self.knots, self.degree, x, derivative)
        if self.periodic:
            p, n = self.degree, self.n
            cols = (np.arange(A.shape[1]) - p) % n
            F = np.zeros((A.shape[0], n))
            np.add.at(F.T, cols, A.T)
            return F
        return A

    def _collocation(self):
        return self.basis_matrix(self.nodes)

    def _build(self, name):
        n, p = self.n, self.degree
        if name == "G":  # inverse collocation matrix: cardinal coefficients
            Mc = self._collocation()
            if self.periodic:
                lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(Mc))
                return lu.solve(np.eye(n))
            rows, cols = np.nonzero(Mc)
            lo, up = int(max(rows - cols)), int(max(cols - rows))
            ab = np.zeros((lo + up + 1, n))
            for k in range(-lo, up + 1):
                d = np.diagonal(Mc, k)
                ab[up - k, max(k, 0):max(k, 0) + d.shape[0]] = d
            return scipy.linalg.solve_banded((lo, up), ab, np.eye(n))
        if name == "D":
            return self._matrix(self.nodes, 1)
        if name.startswith("D"):
            return self._matrix(self.nodes, int(name[1:]))
        if name in ("w", "B", "r"):
            return self._integrals(name)
        raise KeyError(name)

    def _matrix(self, x, d):
        return self.basis_matrix(x, d) @ self._op("G")

    def _integrals(self, name):
        """Exact integrals of the cardinal functions by Gauss–Legendre on every piece."""
        a, b = self.interval
        cuts = np.unique(np.concatenate([self.breakpoints, self.nodes]))
        q = self.degree // 2 + 2  # exact for degree p + 2
        t, wq = np.polynomial.legendre.leggauss(q)
        h = np.diff(cuts)
        xq = (cuts[:-1, None] + 0.5 * h[:, None] * (t[None, :] + 1.0)).ravel()
        wx = (0.5 * h[:, None] * wq[None, :]).ravel()
        Mq = self._matrix(np.clip(xq, a, b), 0)
        if name == "w":
            return wx @ Mq
        if name == "r":  # int_a^b (b - t) I_k(t) dt, for the periodic mean
            return (wx * (b - xq)) @ Mq
        S = (wx[:, None] * Mq).reshape(cuts.shape[0] - 1, q, self.n).sum(axis=1)
        C = np.vstack([np.zeros((1, self.n)), np.cumsum(S, axis=0)])
        B = C[np.searchsorted(cuts, self.nodes)]
        if self.periodic:
            P, w, r = self.period, self.weights, self._op("r")
            B = B - np.outer(self.nodes - a, w) / P        # antiderivative of s - mean
            B = B - (r / P - 0.5 * w)[None, :]             # minus its mean over the period
        else:
            B[0] = 0.0
        return B

    # ---- coefficients = control points
    def to_coefficients(self, values):
        """Control points ``g`` (shape (n, ...)) of the interpolating spline, along axis 0."""
        v = as_values(values, self.n)
        return np.tensordot(self._op("G"), v, axes=(1, 0))

    def from_coefficients(self, c):
        """Node values of the spline with control points ``c``; inverse of :meth:`to_coefficients`."""
        c = as_values(c, self.n, "c")
        return np.tensordot(self._collocation(), c, axes=(1, 0))
