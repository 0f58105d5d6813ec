"""Tensor-product interpolation in several variables (paper eq. 100)."""
from __future__ import annotations

import functools

import numpy as np

from ._common import Basis


def _check_bases(bases):
    bases = tuple(bases)
    if not bases or not all(isinstance(b, Basis) for b in bases):
        raise ValueError(f"Expected `bases` to be a non-empty sequence of bases, got {bases!r}")
    return bases


def _check(bases, points, derivative, grid):
    bases = _check_bases(bases)
    d = len(bases)
    derivative = (0,) * d if derivative is None else tuple(derivative)
    if len(derivative) != d:
        raise ValueError(f"Expected `derivative` to have {d} entries, got {derivative!r}")
    if grid:
        pts = tuple(points)
        if len(pts) != d:
            raise ValueError(f"Expected `points` to be {d} one-dimensional arrays, got {len(pts)}")
        mats = [b.interpolation_matrix(p, k) for b, p, k in zip(bases, pts, derivative)]
    else:
        pts = np.asarray(points, dtype=float)
        if pts.ndim == 1 and d == 1:
            pts = pts[:, None]
        if pts.ndim != 2 or pts.shape[1] != d:
            raise ValueError(f"Expected `points` to have shape (m, {d}), got {pts.shape}")
        mats = [b.interpolation_matrix(pts[:, i], k) for i, (b, k) in enumerate(zip(bases, derivative))]
    return bases, mats


def tensor_interpolation_matrix(bases, points, derivative=None, grid=False):
    """Weights ``I_k(eta) = I_{k_1}(eta_1) ... I_{k_l}(eta_l)`` of eq. 100.

    Parameters
    ----------
    bases : sequence of l bases
    points : (m, l) array_like, or (if ``grid``) l arrays of shapes (m_i,)
        Scattered points, or the axes of an evaluation grid.
    derivative : sequence of l ints, optional
        Derivative order per variable (default all 0).
    grid : bool, optional
        Evaluate on the outer-product grid of the axes in ``points``.

    Returns
    -------
    (m, n_1 * ... * n_l) or (m_1 * ... * m_l, n_1 * ... * n_l) ndarray
        Rows are evaluation points, columns the multi-index ``k`` in C order,
        i.e. they match ``values.reshape(n_1 * ... * n_l, ...)``.  Built as a
        row-wise Kronecker (Khatri–Rao) product, or a Kronecker product on grids.
    """
    _, mats = _check(bases, points, derivative, grid)
    if grid:
        return functools.reduce(np.kron, mats)
    m = mats[0].shape[0]
    W = mats[0]
    for L in mats[1:]:
        W = (W[:, :, None] * L[:, None, :]).reshape(m, -1)
    return W


def tensor_interpolate(bases, values, points, derivative=None, grid=False):
    """Evaluate the tensor-product interpolant of grid ``values`` (eq. 100).

    Parameters
    ----------
    bases : sequence of l bases
    values : (n_1, ..., n_l, ...) array_like
        Values on the tensor grid ``(bases[0].nodes x ... x bases[l-1].nodes)``;
        trailing dimensions are carried along.
    points : (m, l) array_like, or (if ``grid``) l arrays of shapes (m_i,)
    derivative : sequence of l ints, optional
        Partial derivative orders (physical units).
    grid : bool, optional
        Evaluate on the outer-product grid of the axes in ``points``.

    Returns
    -------
    (m, ...) or (m_1, ..., m_l, ...) ndarray
        Contracted one variable at a time with ``einsum`` / ``tensordot``
        (cost ``m * n_1 * ... * n_l`` for scattered points), no Python loop
        over points.
    """
    bases, mats = _check(bases, points, derivative, grid)
    v = np.asarray(values, dtype=float)
    shape = tuple(b.n for b in bases)
    if v.shape[:len(bases)] != shape:
        raise ValueError(f"Expected `values` to have shape {shape + ('...',)}, got {v.shape}")
    if grid:
        out = v
        for i, L in enumerate(mats):  # contract axis i, put the new axis in place
            out = np.moveaxis(np.tensordot(L, out, axes=(1, i)), 0, i)
        return out
    out = np.einsum("qa,a...->q...", mats[0], v)
    for L in mats[1:]:
        out = np.einsum("qb,qb...->q...", L, out)
    return out


class TensorProduct:
    """Tensor-product basis in ``dim`` variables (paper eq. 100), usable where a basis is.

    Parameters
    ----------
    bases : sequence of bases
        One 1-D basis per variable.

    Attributes
    ----------
    dim : int
        Number of variables.
    n : int
        ``n_1 * ... * n_dim`` grid points.
    nodes : (n, dim) ndarray
        Grid points in C order (the last variable fastest), matching
        ``values.reshape(n, ...)`` of grid values of shape (n_1, ..., n_dim, ...).
    weights : (n,) ndarray
        Product quadrature weights (Kronecker product).
    """

    periodic = False
    period = None

    def __init__(self, bases):
        self.bases = bases = _check_bases(bases)
        self.dim = len(bases)
        self.n = int(np.prod([b.n for b in bases]))
        grids = np.meshgrid(*(b.nodes for b in bases), indexing="ij")
        self.nodes = np.stack([g.ravel() for g in grids], axis=-1)
        self.weights = functools.reduce(np.kron, [b.weights for b in bases])
        self.nodes.flags.writeable = False
        self.weights.flags.writeable = False

    def __repr__(self):
        return f"TensorProduct({list(self.bases)!r})"

    def interpolation_matrix(self, points, derivative=0):
        """(m, n) weights ``I_k(eta)`` at scattered points of shape (m, dim).

        ``derivative`` is 0 or a sequence of ``dim`` partial derivative orders.
        """
        d = None if np.isscalar(derivative) and derivative == 0 else derivative
        return tensor_interpolation_matrix(self.bases, points, d)
