"""Segment grids of a transcription: where the state lives, where the dynamics are collocated.

A segment of polynomial degree N on the basis variable ``sigma in [0, 1]``
carries

* its **state points** ``pts`` (both ends included; the last is shared with
  the next segment);
* its **collocation points** ``pts[coll]`` (dynamics, controls, path
  constraints and the cost quadrature live there);
* its **support** ``pts[supp]``: the points of the degree-N state polynomial.

============  ===========================  =======================  =====================
grid          state points                 collocation points       support
============  ===========================  =======================  =====================
cgl, lgl      the N + 1 Lobatto points     all                      all
lgr           N Radau points (0 incl.), 1  the N Radau points       all (GPOPS-II)
lgr-flipped   0, N flipped Radau points    the N flipped points     all
lg            0, N Gauss points, 1         the N Gauss points       0 and the Gauss points
============  ===========================  =======================  =====================

For ``lg`` the end state is not on the polynomial: it is the quadrature
``x(1) = x(0) + h w^T F`` (Benson, Huntington & Rao).  Local methods are
segments too: the trapezoidal rule is the Birkhoff form on LGL N = 1 and
separated Hermite-Simpson the Birkhoff form on LGL N = 2 (its midpoint row of
``B`` is ``(5/24, 1/3, -1/24)``, i.e. ``x_m = (x_0 + x_1)/2 + h (f_0 - f_1)/8``
once the last row ``x_1 = x_0 + h (f_0 + 4 f_m + f_1)/6`` is substituted).
"""
from __future__ import annotations

import functools

import numpy as np

from spectraltraj.basis import make_basis

__all__ = ["GRIDS", "SegmentGrid", "segment_grid"]

#: grid families of the pseudo-spectral transcriptions
GRIDS = ("cgl", "lgl", "lgr", "lgr-flipped", "lg")
LOBATTO = ("cgl", "lgl")


class SegmentGrid:
    """Numeric operators of one segment type (read-only; build through :func:`segment_grid`).

    Attributes
    ----------
    family : str
    N : int
        Degree of the state polynomial.
    pts : ndarray, shape (m,)
        State points on [0, 1].
    coll : ndarray of int, shape (nc,)
        Indices of the collocation points in ``pts``.
    supp : ndarray of int, shape (ms,)
        Indices of the support points in ``pts``.
    weights : ndarray, shape (nc,)
        Quadrature weights of the collocation points on [0, 1].
    D : ndarray, shape (ms, ms)
        Differentiation matrix on the support.
    Dc : ndarray, shape (nc, ms)
        Its rows at the collocation points.
    Q : ndarray, shape (m - 1, nc)
        Birkhoff rows: ``x(pts[i]) = x(0) + h sum_j Q[i-1, j] f_j`` for the
        degree ``nc - 1`` interpolant of ``f`` through the collocation points.
    E : ndarray, shape (m, nc)
        Interpolation of collocation-point values (controls) to every state point.
    lobatto : bool
        Collocation at every state point (``nc == m``).
    end_quadrature : bool
        The end state is a quadrature, not on the polynomial (``lg``).
    top : ndarray, shape (nc,) or None
        Lobatto only: the top Chebyshev/Legendre coefficient of collocation values
        (``BirkhoffPS(pure=False)`` constrains it to zero).
    basis : object
        Support interpolant with ``nodes`` and ``interpolation_matrix(sigma)``
        (the Lobatto basis itself, else the Gauss/Radau basis's support view): dense output.
    control_basis : object
        Interpolant through the collocation points (controls, twists).
    """

    def __init__(self, family: str, N: int):
        self.family, self.N = family, int(N)
        if family in LOBATTO:
            b = make_basis(family, self.N, interval=(0.0, 1.0))
            self.pts = np.asarray(b.nodes, float)
            m = self.pts.size
            self.coll = self.supp = np.arange(m)
            self.weights = np.asarray(b.weights, float)
            self.D = np.asarray(b.D, float)
            self.Q = np.asarray(b.B, float)[1:]
            self.basis = self.control_basis = b
            top = np.asarray(b.to_coefficients(np.eye(m)), float)[-1]
            self.top = top / np.max(np.abs(top))
            self.end_quadrature = False
        else:
            b = make_basis(family, self.N, interval=(0.0, 1.0))
            x = np.asarray(b.nodes, float)
            if family == "lgr":
                self.pts = np.concatenate([x, [1.0]])
                self.coll = np.arange(self.N)
                self.supp = np.arange(self.N + 1)
            elif family == "lgr-flipped":
                self.pts = np.concatenate([[0.0], x])
                self.coll = np.arange(1, self.N + 1)
                self.supp = np.arange(self.N + 1)
            else:  # lg
                self.pts = np.concatenate([[0.0], x, [1.0]])
                self.coll = np.arange(1, self.N + 1)
                self.supp = np.arange(self.N + 1)
            self.weights = np.asarray(b.weights, float)
            self.basis = _Support(b)
            self.D = self.basis.D
            self.control_basis = b
            self.Q = np.asarray(b.quadrature_matrix(self.pts[1:]), float)
            self.top = None
            self.end_quadrature = family == "lg"
        self.lobatto = family in LOBATTO
        pos = {int(j): i for i, j in enumerate(self.supp)}
        self.coll_in_supp = np.array([pos[int(j)] for j in self.coll])
        self.Dc = self.D[self.coll_in_supp]
        self.E = np.asarray(self.control_basis.interpolation_matrix(self.pts), float)
        if self.lobatto:
            self.E = np.eye(self.pts.size)
        for name in ("pts", "coll", "supp", "weights", "D", "Dc", "Q", "E", "coll_in_supp"):
            getattr(self, name).setflags(write=False)

    @property
    def m(self) -> int:
        """Number of state points."""
        return int(self.pts.size)

    @property
    def nc(self) -> int:
        """Number of collocation points."""
        return int(self.coll.size)

    def __repr__(self) -> str:
        return f"SegmentGrid({self.family!r}, N={self.N})"


class _Support:
    """The state polynomial of a Gauss/Radau segment: interpolation through the basis's ``support``."""

    def __init__(self, b):
        self._b = b
        self.nodes = np.asarray(b.support, float)
        # square differentiation matrix at every support point (the basis's support_D has the rows
        # at the collocation points only)
        self.D = np.asarray(b.support_interpolation_matrix(self.nodes, derivative=1), float)

    def interpolation_matrix(self, sigma):
        return np.asarray(self._b.support_interpolation_matrix(sigma), float)


@functools.lru_cache(maxsize=256)
def segment_grid(family: str, N: int) -> SegmentGrid:
    """The (cached) :class:`SegmentGrid` of ``family`` at degree ``N``."""
    if family not in GRIDS:
        raise ValueError(f"unknown `grid` {family!r}; valid: {', '.join(GRIDS)}")
    return SegmentGrid(family, int(N))
