"""Backend shim: one set of primitive operations for numpy arrays and CasADi expressions.

Every kinematics kernel is written once in terms of the functions of this module (and of
their dual-number lifts in :mod:`spectraltraj.kinematics.dual`).  Dispatch is on type:

* CasADi ``SX`` / ``MX`` / ``DM``: one element, vectors are column vectors ``(n, 1)``,
  matrices ``(n, n)``; operations map to ``casadi`` functions and branches to
  ``casadi.if_else`` (which evaluates both branches: callers pass safe arguments).
* anything else is converted to a float ``numpy`` array; vectors live in the last axis
  ``(..., n)``, matrices in the last two ``(..., n, n)``, and leading axes broadcast.

No function here writes in place.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def is_casadi(*xs) -> bool:
    """True if any argument is a CasADi expression (SX, MX or DM)."""
    return any(isinstance(x, CASADI_TYPES) for x in xs)


def _ufunc(np_f, ca_f):
    def f(x):
        if isinstance(x, CASADI_TYPES):
            return ca_f(x)
        return np_f(x)

    f.__name__ = np_f.__name__
    return f


sin = _ufunc(np.sin, ca.sin)
cos = _ufunc(np.cos, ca.cos)
tan = _ufunc(np.tan, ca.tan)
sqrt = _ufunc(np.sqrt, ca.sqrt)
exp = _ufunc(np.exp, ca.exp)
log = _ufunc(np.log, ca.log)
asin = _ufunc(np.arcsin, ca.asin)
acos = _ufunc(np.arccos, ca.acos)
atan = _ufunc(np.arctan, ca.atan)
fabs = _ufunc(np.abs, ca.fabs)


def atan2(y, x):
    if is_casadi(y, x):
        return ca.atan2(y, x)
    return np.arctan2(y, x)


def fmax(x, y):
    if is_casadi(x, y):
        return ca.fmax(x, y)
    return np.maximum(x, y)


def where(cond, x, y):
    """``cond ? x : y`` elementwise (numpy ``where``, CasADi ``if_else``; both sides evaluated).

    numpy: when ``cond`` is uniform and the selected side is already a float array of the
    result shape, that array itself is returned (same values as ``np.where``, no copy; the
    layer never writes in place).
    """
    if is_casadi(cond, x, y):
        return ca.if_else(cond, x, y)
    if isinstance(cond, np.ndarray) and cond.size:
        pick = y if not cond.any() else (x if cond.all() else None)
        if (isinstance(pick, np.ndarray) and pick.dtype == np.float64
                and pick.shape == np.broadcast_shapes(cond.shape, np.shape(x), np.shape(y))):
            return pick
    return np.where(cond, x, y)


def logical_and(a, b):
    if is_casadi(a, b):
        return ca.logic_and(a, b)
    return np.logical_and(a, b)


# ----------------------------------------------------------------------------- components
def comp(x, i):
    """Component ``i`` of a vector: ``x[..., i]`` (numpy) or ``x[i]`` (CasADi)."""
    if isinstance(x, CASADI_TYPES):
        return x[i]
    return x[..., i]


def mcomp(A, i, j):
    """Entry ``(i, j)`` of a matrix: ``A[..., i, j]`` or ``A[i, j]``."""
    if isinstance(A, CASADI_TYPES):
        return A[i, j]
    return A[..., i, j]


def comps(x, n):
    """All ``n`` components of a vector (numpy: contiguous copies, faster for big batches)."""
    if isinstance(x, CASADI_TYPES):
        return [x[i] for i in range(n)]
    xt = np.ascontiguousarray(np.moveaxis(x, -1, 0))
    return [xt[i] for i in range(n)]


def mcomps(A, n, m=None):
    """All entries of a matrix as a list of rows."""
    m = n if m is None else m
    if isinstance(A, CASADI_TYPES):
        return [[A[i, j] for j in range(m)] for i in range(n)]
    At = np.ascontiguousarray(np.moveaxis(A, (-2, -1), (0, 1)))
    return [[At[i, j] for j in range(m)] for i in range(n)]


def _np_stack_last(cs):
    """Stack scalar components along a new last axis.

    The components are copied once, as contiguous rows of a ``(n, ...)`` buffer, and a
    view with that axis moved last is returned (not C-contiguous for batches; results of
    :func:`apply_chunked` are copied into a contiguous output anyway).
    """
    arrs = [c if isinstance(c, np.ndarray) and c.dtype == np.float64 else np.asarray(c, dtype=float)
            for c in cs]
    shape = arrs[0].shape
    if any(a.shape != shape for a in arrs):
        arrs = np.broadcast_arrays(*arrs)
    return np.moveaxis(np.stack(arrs, axis=0), 0, -1)


def vec(cs):
    """Pack scalar components into a vector (numpy ``(..., n)``, CasADi ``(n, 1)``)."""
    if is_casadi(*cs):
        return ca.vertcat(*cs)
    return _np_stack_last(cs)


def mat(rows):
    """Pack a list of rows of scalar components into a matrix."""
    flat = [c for r in rows for c in r]
    if is_casadi(*flat):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])
    n, m = len(rows), len(rows[0])
    arr = _np_stack_last(flat)
    return arr.reshape(arr.shape[:-1] + (n, m))


def matmul(A, B):
    if is_casadi(A, B):
        return ca.mtimes(A, B)
    return np.matmul(A, B)


def matvec(A, v):
    if is_casadi(A, v):
        return ca.mtimes(A, v)
    return np.matmul(A, v[..., None])[..., 0]


def transpose(A):
    if isinstance(A, CASADI_TYPES):
        return A.T
    return np.swapaxes(A, -1, -2)


def eye(n, like=None):
    if like is not None and isinstance(like, CASADI_TYPES):
        return ca.DM.eye(n)
    return np.eye(n)


def as_input(x):
    """Return CasADi expressions unchanged; convert anything else to a float numpy array."""
    if isinstance(x, CASADI_TYPES):
        return x
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return float(x)
    return np.asarray(x, dtype=float)


def shape_of(x):
    return tuple(x.shape)


#: Batch size of the numpy chunking in :func:`apply_chunked` (temporaries stay in cache).
CHUNK = 16384


def _rows_layout(x):
    """Same values as the ``(m, *core)`` array ``x``, stored with the batch axis last.

    One copy; :func:`comps` / :func:`mcomps` of the result are then free views (the
    components are contiguous rows), for the check and the kernel alike.
    """
    perm = tuple(range(1, x.ndim)) + (0,)
    return np.ascontiguousarray(x.transpose(perm)).transpose(np.argsort(perm))


def apply_chunked(kernel, args, cores, core_out, check=None):
    """Run ``kernel(*args)`` on numpy batches in chunks of :data:`CHUNK` elements.

    Same kernel, same results: only memory locality changes (the many small temporaries of
    a componentwise kernel then stay in cache).  Non-numpy arguments (CasADi, Dual) call
    ``kernel`` directly; numpy results are returned C-contiguous.

    Parameters
    ----------
    kernel : callable
    args : sequence of arrays with trailing core shapes ``cores``
    cores : sequence of tuples, the core (non-batch) shape of each argument
    core_out : tuple, core shape of the result
    check : callable, optional
        ``check(*chunk_args) -> bool`` run on each chunk before the kernel (validation while
        the chunk is in cache).  If it returns False, ``None`` is returned at once and the
        caller runs its full (slow, message-producing) validation.

    Returns
    -------
    array of shape ``lead + core_out`` (or the kernel's own result for non-numpy
    arguments), or ``None`` when ``check`` failed
    """
    if not all(isinstance(a, np.ndarray) for a in args):
        return kernel(*args)
    leads = [a.shape[:a.ndim - len(c)] for a, c in zip(args, cores)]
    lead = np.broadcast_shapes(*leads)
    n = int(np.prod(lead)) if lead else 1
    if n <= CHUNK:
        if check is not None and not check(*args):
            return None
        return np.ascontiguousarray(kernel(*args))
    flat = [np.broadcast_to(a, lead + tuple(c)).reshape((n,) + tuple(c)) for a, c in zip(args, cores)]
    out = np.empty((n,) + tuple(core_out))
    for s in range(0, n, CHUNK):
        chunk = [_rows_layout(f[s:s + CHUNK]) for f in flat]
        if check is not None and not check(*chunk):
            return None
        out[s:s + CHUNK] = kernel(*chunk)
    return out.reshape(lead + tuple(core_out))
