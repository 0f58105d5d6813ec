"""Shared machinery of the bases: argument checks, caching, barycentric formulas.

Every basis class derives from :class:`Basis`.  A basis is a light object; its
dense operators are built once per ``(class, size, interval)`` key by
:func:`_cached_operator` (an :func:`functools.lru_cache`) and returned as
read-only arrays, so that callers cannot corrupt the shared cache.
"""
from __future__ import annotations

import functools
import numbers

import numpy as np

_EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------- checks
def check_size(value, name, minimum=1):
    """Return ``value`` as a Python int >= ``minimum`` or raise ``ValueError``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"Expected `{name}` to be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"Expected `{name}` to be an integer >= {minimum}, got {value}")
    return value


def check_interval(interval, name="interval"):
    """Return ``(a, b)`` as floats with a < b, both finite, or raise ``ValueError``."""
    try:
        a, b = (float(v) for v in interval)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `{name}` to be a pair (a, b) of floats, got {interval!r}") from None
    if not (np.isfinite(a) and np.isfinite(b)) or not a < b:
        raise ValueError(f"Expected `{name}` = (a, b) finite with a < b, got {(a, b)!r}")
    return a, b


def check_positive(value, name):
    """Return ``value`` as a finite float > 0 or raise ``ValueError``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `{name}` to be a positive float, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"Expected `{name}` to be a finite positive float, got {v!r}")
    return v


def check_derivative(derivative):
    """Return the derivative order as an int >= 0 or raise ``ValueError``."""
    return check_size(derivative, "derivative", minimum=0)


def as_points(eta, name="eta"):
    """Return ``eta`` as a finite 1-D float array (a scalar becomes shape (1,))."""
    x = np.asarray(eta, dtype=float)
    if x.ndim == 0:
        x = x[None]
    if x.ndim != 1:
        raise ValueError(f"Expected `{name}` to be a scalar or have shape (m,), got {x.shape}")
    bad = ~np.isfinite(x)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"Expected `{name}` to be finite, got {x[i]!r} at index {i}")
    return x


def as_values(values, n, name="values"):
    """Return ``values`` as a float array with ``shape[0] == n`` (NaN allowed: it is data)."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 0 or v.shape[0] != n:
        raise ValueError(f"Expected `{name}` to have shape ({n}, ...), got {v.shape}")
    return v


def readonly(a):
    """Mark an array read-only (in place) and return it."""
    a = np.asarray(a)
    a.flags.writeable = False
    return a


# ----------------------------------------------------------------------------- caching
@functools.lru_cache(maxsize=64)
def _cached_operator(cls, key, name):
    """Build operator ``name`` of basis ``cls(*key)`` once; return it read-only."""
    return readonly(np.ascontiguousarray(cls._from_key(key)._build(name)))


# ----------------------------------------------------------------------------- barycentric
def barycentric_matrix(nodes, lam, x):
    """Barycentric (second form) Lagrange interpolation matrix.

    Parameters
    ----------
    nodes : (n,) ndarray
        Distinct interpolation nodes.
    lam : (n,) ndarray
        Barycentric weights (any common scaling).
    x : (m,) ndarray
        Evaluation points.

    Returns
    -------
    (m, n) ndarray
        ``L[i, k] = l_k(x_i)``; rows of points that coincide with a node are
        exact unit vectors.
    """
    diff = x[:, None] - nodes[None, :]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        W = lam[None, :] / diff
    hit = ~np.isfinite(W).all(axis=1)
    if hit.any():
        W[hit] = 0.0
        W[hit, np.argmin(np.abs(diff[hit]), axis=1)] = 1.0
    ok = ~hit
    W[ok] /= W[ok].sum(axis=1, keepdims=True)
    return W


def barycentric_differentiation(lam, diff):
    """Differentiation matrix on the nodes from barycentric weights.

    ``D[i, j] = (lam_j / lam_i) / (x_i - x_j)`` off the diagonal and the
    negative-sum trick ``D[i, i] = -sum_{j != i} D[i, j]`` on it, so that
    ``D @ 1 = 0`` holds to rounding.

    Parameters
    ----------
    lam : (n,) ndarray
        Barycentric weights.
    diff : (n, n) ndarray
        ``x_i - x_j`` (callers may pass an accurately computed version).
    """
    n = lam.shape[0]
    with np.errstate(divide="ignore"):
        D = (lam[None, :] / lam[:, None]) / diff
    D[np.arange(n), np.arange(n)] = 0.0
    D[np.arange(n), np.arange(n)] = -D.sum(axis=1)
    return D


# ----------------------------------------------------------------------------- base class
class Basis:
    """Common interface of all bases (see ``docs/design.md``, section basis).

    Subclasses define ``kind``, ``_key`` (hashable constructor arguments),
    ``_from_key``, ``nodes``, ``weights`` and ``_build(name)`` for the operators
    ``"D"``, ``"B"`` (and optionally more), plus ``_matrix(x, derivative)``.
    """

    kind = "basis"
    dim = 1
    periodic = False
    period = None

    # ---- construction / identity
    @classmethod
    def _from_key(cls, key):  # pragma: no cover - overridden
        raise NotImplementedError

    def __eq__(self, other):
        return type(self) is type(other) and self._key == other._key

    def __hash__(self):
        return hash((type(self).__name__, self._key))

    def __repr__(self):
        args = ", ".join(repr(k) for k in self._key)
        return f"{type(self).__name__}({args})"

    # ---- cached operators
    def _op(self, name):
        return _cached_operator(type(self), self._key, name)

    def differentiation_matrix(self, order=1):
        """(n, n) matrix mapping node values to the ``order``-th derivative of the
        interpolant at the nodes, in physical units. Cached, read-only."""
        order = check_size(order, "order", minimum=0)
        if order == 0:
            return readonly(np.eye(self.n))
        return self._op("D" if order == 1 else f"D{order}")

    def integration_matrix(self):
        """(n, n) integration matrix ``B`` (see the class docstring). Cached, read-only."""
        return self._op("B")

    @property
    def D(self):
        """Alias of :meth:`differentiation_matrix` (first derivative)."""
        return self.differentiation_matrix()

    @property
    def B(self):
        """Alias of :meth:`integration_matrix`."""
        return self.integration_matrix()

    # ---- evaluation
    def _check_points(self, eta, name="eta"):
        """Finite 1-D points; inside the interval (with rounding slack) unless periodic."""
        x = as_points(eta, name)
        a, b = self.interval
        if self.periodic:
            return x
        tol = 64 * _EPS * max(abs(a), abs(b), b - a)
        out = (x < a - tol) | (x > b + tol)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise ValueError(
                f"Expected `{name}` inside the interval [{a!r}, {b!r}], got {x[i]!r} at index {i}")
        return np.clip(x, a, b)

    def interpolation_matrix(self, eta, derivative=0):
        """Cardinal functions (or their derivatives) at arbitrary points.

        Parameters
        ----------
        eta : float or (m,) array_like
            Physical evaluation points (inside ``interval`` unless the basis is
            periodic, in which case any real value is wrapped).
        derivative : int, optional
            Derivative order (physical units, chain-rule factor applied).

        Returns
        -------
        (m, n) ndarray
            ``M[i, k] = I_k^{(derivative)}(eta_i)``; ``M @ f`` evaluates the
            interpolant of node values ``f``.
        """
        d = check_derivative(derivative)
        x = self._check_points(eta)
        return self._matrix(x, d)

    def interpolate(self, values, eta, derivative=0):
        """Evaluate the interpolant of node ``values`` (shape (n, ...)) at ``eta``."""
        v = as_values(values, self.n)
        M = self.interpolation_matrix(eta, derivative)
        return np.tensordot(M, v, axes=(1, 0))

    def integrate(self, values):
        """Quadrature ``sum_k w_k f_k`` of node ``values`` (shape (n, ...)) along axis 0."""
        v = as_values(values, self.n)
        return np.tensordot(self.weights, v, axes=(0, 0))
