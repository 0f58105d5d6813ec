"""Dual numbers, dual vectors and dual matrices (paper §2.2), and the generic operations.

A :class:`Dual` ``a + ε a°`` (``ε² = 0``) holds a primal and a dual part of the same shape.
The parts are numpy arrays (any leading batch shape; vectors ``(..., n)``, matrices
``(..., n, n)``) or CasADi expressions of one element (vectors ``(n, 1)``).

The module-level functions (``sin``, ``cos``, ``sqrt``, ``atan2``, ``where``, ``comp``, ``vec``,
``mat``, ``matmul``, ``matvec``, ``transpose``, ...) accept raw arrays / CasADi expressions **or**
:class:`Dual` objects.  Every kinematics kernel is written once with them; called with dual
arguments the same kernel gives the motion operation whose primal part is the rotation
operation (principle of transference).  Analytic functions follow
``f(a + ε a°) = f(a) + ε a° f'(a)``; branches and comparisons use primal parts only.
"""
from __future__ import annotations

import numpy as np

from . import _backend as B

__all__ = [
    "Dual", "primal", "dualpart", "is_dual", "sin", "cos", "tan", "sqrt", "exp", "log", "asin",
    "atan", "atan2", "where", "comp", "mcomp", "comps", "mcomps", "vec", "mat", "matmul",
    "matvec", "transpose", "dot", "norm", "normalize", "inv", "solve", "is_orthogonal",
    "orthogonality_error", "trace", "symm",
]


class Dual:
    """Dual quantity ``primal + ε·dual`` with ``ε² = 0``.

    Parameters
    ----------
    primal : array_like or casadi.SX/MX/DM
        Primal part, shape ``(...)``, ``(..., n)`` or ``(..., n, n)``.
    dual : array_like or casadi.SX/MX/DM, optional
        Dual part, same shape (default zero).

    Notes
    -----
    ``+``, ``-``, ``*``, ``/`` act elementwise with broadcasting (scalars, vectors, matrices);
    ``@`` is the matrix-matrix product, :func:`matvec` the matrix-vector product, ``.T`` the
    transpose of the last two axes.  Dual numbers have no order: compare ``.primal``.
    """

    __array_ufunc__ = None  # make numpy defer to our reflected operators
    __slots__ = ("primal", "dual")

    def __init__(self, primal, dual=None):
        if isinstance(primal, Dual):
            raise TypeError("Dual parts must not themselves be Dual")
        self.primal = B.as_input(primal)
        if dual is None:
            dual = 0.0 * self.primal
        self.dual = B.as_input(dual)

    # -- arithmetic ---------------------------------------------------------------------
    def __add__(self, o):
        o = lift(o)
        return Dual(self.primal + o.primal, self.dual + o.dual)

    __radd__ = __add__

    def __sub__(self, o):
        o = lift(o)
        return Dual(self.primal - o.primal, self.dual - o.dual)

    def __rsub__(self, o):
        return lift(o) - self

    def __neg__(self):
        return Dual(-self.primal, -self.dual)

    def __pos__(self):
        return self

    def __mul__(self, o):
        o = lift(o)
        return Dual(self.primal * o.primal, self.primal * o.dual + self.dual * o.primal)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = lift(o)
        return Dual(self.primal / o.primal,
                    (self.dual * o.primal - self.primal * o.dual) / (o.primal * o.primal))

    def __rtruediv__(self, o):
        return lift(o) / self

    def __pow__(self, n):
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"Dual ** n needs a non-negative integer n, got {n!r}")
        if n == 0:
            return Dual(1.0 + 0.0 * self.primal, 0.0 * self.dual)
        return Dual(self.primal ** n, n * self.primal ** (n - 1) * self.dual)

    def __matmul__(self, o):
        return matmul(self, o)

    def __rmatmul__(self, o):
        return matmul(o, self)

    @property
    def T(self):
        return Dual(B.transpose(self.primal), B.transpose(self.dual))

    @property
    def shape(self):
        return tuple(self.primal.shape)

    def __getitem__(self, idx):
        return Dual(self.primal[idx], self.dual[idx])

    def __repr__(self):
        return f"Dual(primal={self.primal!r}, dual={self.dual!r})"


def is_dual(x) -> bool:
    return isinstance(x, Dual)


def lift(x) -> Dual:
    """Promote a raw value to a :class:`Dual` with zero dual part."""
    if isinstance(x, Dual):
        return x
    x = B.as_input(x)
    return Dual(x, 0.0 * x)


def primal(x):
    """Primal part of a Dual, or ``x`` itself."""
    return x.primal if isinstance(x, Dual) else x


def dualpart(x):
    """Dual part of a Dual, or zero."""
    return x.dual if isinstance(x, Dual) else 0.0 * x


# -------------------------------------------------------------------- analytic functions
def _analytic(f, df):
    def g(x):
        if isinstance(x, Dual):
            return Dual(f(x.primal), x.dual * df(x.primal))
        return f(x)

    g.__name__ = f.__name__
    g.__doc__ = f"{f.__name__}(x) for raw or Dual x: f(a + εa°) = f(a) + ε a° f'(a)."
    return g


sin = _analytic(B.sin, B.cos)
cos = _analytic(B.cos, lambda a: -B.sin(a))
tan = _analytic(B.tan, lambda a: 1.0 / (B.cos(a) * B.cos(a)))
sqrt = _analytic(B.sqrt, lambda a: 0.5 / B.sqrt(a))
exp = _analytic(B.exp, B.exp)
log = _analytic(B.log, lambda a: 1.0 / a)
asin = _analytic(B.asin, lambda a: 1.0 / B.sqrt(1.0 - a * a))
atan = _analytic(B.atan, lambda a: 1.0 / (1.0 + a * a))


def atan2(y, x):
    """atan2 for raw or Dual arguments; dual part ``(x y° − y x°)/(x² + y²)``."""
    if isinstance(y, Dual) or isinstance(x, Dual):
        y, x = lift(y), lift(x)
        return Dual(B.atan2(y.primal, x.primal),
                    (x.primal * y.dual - y.primal * x.dual)
                    / (x.primal * x.primal + y.primal * y.primal))
    return B.atan2(y, x)


def where(cond, x, y):
    """``cond ? x : y``; ``cond`` is a primal (raw) condition, both branches are evaluated."""
    if isinstance(x, Dual) or isinstance(y, Dual):
        x, y = lift(x), lift(y)
        return Dual(B.where(cond, x.primal, y.primal), B.where(cond, x.dual, y.dual))
    return B.where(cond, x, y)


# -------------------------------------------------------------------- structure
def comp(x, i):
    if isinstance(x, Dual):
        return Dual(B.comp(x.primal, i), B.comp(x.dual, i))
    return B.comp(x, i)


def mcomp(A, i, j):
    if isinstance(A, Dual):
        return Dual(B.mcomp(A.primal, i, j), B.mcomp(A.dual, i, j))
    return B.mcomp(A, i, j)


def comps(x, n):
    """The ``n`` components of a (dual) vector."""
    if isinstance(x, Dual):
        return [Dual(a, b) for a, b in zip(B.comps(x.primal, n), B.comps(x.dual, n))]
    return B.comps(x, n)


def mcomps(A, n, m=None):
    """The entries of a (dual) matrix as a list of rows."""
    if isinstance(A, Dual):
        P, D = B.mcomps(A.primal, n, m), B.mcomps(A.dual, n, m)
        return [[Dual(a, b) for a, b in zip(rp, rd)] for rp, rd in zip(P, D)]
    return B.mcomps(A, n, m)


def vec(cs):
    """Pack components (raw or Dual) into a vector."""
    if any(isinstance(c, Dual) for c in cs):
        cs = [lift(c) for c in cs]
        return Dual(B.vec([c.primal for c in cs]), B.vec([c.dual for c in cs]))
    return B.vec(cs)


def mat(rows):
    """Pack rows of components (raw or Dual) into a matrix."""
    if any(isinstance(c, Dual) for r in rows for c in r):
        rows = [[lift(c) for c in r] for r in rows]
        return Dual(B.mat([[c.primal for c in r] for r in rows]),
                    B.mat([[c.dual for c in r] for r in rows]))
    return B.mat(rows)


def matmul(A, Bm):
    if isinstance(A, Dual) or isinstance(Bm, Dual):
        A, Bm = lift(A), lift(Bm)
        return Dual(B.matmul(A.primal, Bm.primal),
                    B.matmul(A.primal, Bm.dual) + B.matmul(A.dual, Bm.primal))
    return B.matmul(A, Bm)


def matvec(A, v):
    if isinstance(A, Dual) or isinstance(v, Dual):
        A, v = lift(A), lift(v)
        return Dual(B.matvec(A.primal, v.primal),
                    B.matvec(A.primal, v.dual) + B.matvec(A.dual, v.primal))
    return B.matvec(A, v)


def transpose(A):
    if isinstance(A, Dual):
        return A.T
    return B.transpose(A)


def dot(a, b, n=3):
    """Scalar product of two n-vectors (raw or Dual)."""
    ac, bc = comps(a, n), comps(b, n)
    s = ac[0] * bc[0]
    for i in range(1, n):
        s = s + ac[i] * bc[i]
    return s


def norm(a, n=3):
    """(Dual) Euclidean norm ``sqrt(aᵀa)``; the dual part needs a nonzero primal."""
    return sqrt(dot(a, a, n))


def normalize(a, n=3):
    """Unit (dual) vector ``a/‖a‖`` (paper §2.2: ā = b/√(bᵀb), a° = b°/√(bᵀb) − (bᵀb°) b/(bᵀb)^{3/2})."""
    nrm = norm(a, n)
    return vec([c / nrm for c in comps(a, n)])


def trace(A, n=3):
    t = mcomp(A, 0, 0)
    for i in range(1, n):
        t = t + mcomp(A, i, i)
    return t


def symm(A):
    """Symmetric part ``(A + Aᵀ)/2``."""
    return 0.5 * (A + transpose(A))


# -------------------------------------------------------------------- numeric linear algebra
def inv(A):
    """Inverse of a (dual) square matrix (numpy path): ``A⁻¹ − ε A⁻¹ A° A⁻¹``."""
    if isinstance(A, Dual):
        Ai = inv(A.primal)
        return Dual(Ai, -B.matmul(B.matmul(Ai, A.dual), Ai))
    if B.is_casadi(A):
        return B.ca.inv(A)
    return np.linalg.inv(A)


def solve(A, b):
    """Solve the (dual) linear system ``A x = b`` for a vector ``b`` (primal, then ``A x° = b° − A° x``)."""
    if isinstance(A, Dual) or isinstance(b, Dual):
        A, b = lift(A), lift(b)
        x = solve(A.primal, b.primal)
        return Dual(x, solve(A.primal, b.dual - B.matvec(A.dual, x)))
    if B.is_casadi(A, b):
        return B.ca.solve(A, b)
    return np.linalg.solve(A, b[..., None])[..., 0]


def _gram_error(A, D=None):
    """Numeric ``‖AᵀA − I‖_F`` (D None) or ``‖symm(AᵀD)‖_F``, componentwise (fast for batches)."""
    n = A.shape[-1]
    Ac = B.mcomps(A, n)
    Dc = Ac if D is None else B.mcomps(D, n)
    tot = 0.0
    for i in range(n):
        for j in range(i, n):
            g = Ac[0][i] * Dc[0][j]
            for k in range(1, n):
                g = g + Ac[k][i] * Dc[k][j]
            if D is None:
                e = g - 1.0 if i == j else g
            else:
                h = Ac[0][j] * Dc[0][i]
                for k in range(1, n):
                    h = h + Ac[k][j] * Dc[k][i]
                e = 0.5 * (g + h)
            tot = tot + (e * e if i == j else 2.0 * e * e)
    return np.sqrt(tot)


def orthogonality_error(A):
    """Deviation from (dual) orthogonality, numeric, per element.

    Returns ``‖AᵀA − I‖_F`` for a raw matrix, and ``max(‖AᵀA − I‖_F, ‖symm(AᵀA°)‖_F)`` for a Dual
    (a dual matrix is orthogonal iff ``AᵀA = I`` and ``AᵀA°`` is skew, paper §2.2).
    """
    if isinstance(A, Dual):
        P = np.asarray(A.primal, dtype=float)
        return np.maximum(_gram_error(P), _gram_error(P, np.asarray(A.dual, dtype=float)))
    return _gram_error(np.asarray(A, dtype=float))


def is_orthogonal(A, tol=1e-9):
    """Numeric (dual) orthogonality test, elementwise boolean."""
    return orthogonality_error(A) <= tol
