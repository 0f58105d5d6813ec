"""Input validation for the kinematics layer (numeric path only: symbols cannot be checked)."""
from __future__ import annotations

import numpy as np

from . import _backend as B
from .dual import Dual, _gram_error, comps, dot, orthogonality_error, sqrt, vec

#: Default tolerance on ``|‖q‖ − 1|`` (and ``|q̂ᵀq̂°|``) for unit (dual) quaternions.
UNIT_TOL = 1e-9
#: Default tolerance on ``‖RᵀR − I‖_F`` (and ``‖symm(RᵀR°)‖_F``) for (dual) rotation matrices.
ORTHO_TOL = 1e-9


def _fmt_shape(shape):
    return "(..., " + ", ".join(str(s) for s in shape) + ")"


def _check_shape(x, shape, name):
    """Trailing-shape check of a numpy part; returns it as a float array."""
    x = np.asarray(x, dtype=float)
    if x.ndim < len(shape) or tuple(x.shape[x.ndim - len(shape):]) != tuple(shape):
        raise ValueError(f"Expected `{name}` to have shape {_fmt_shape(shape)}, got {x.shape}")
    return x


def _check_part(x, shape, name):
    """Shape and finiteness check of one raw part; returns the part (CasADi vectors as columns)."""
    x = B.as_input(x)
    if B.is_casadi(x):
        sh = tuple(x.shape)
        if len(shape) == 1:
            if sh == (1, shape[0]) and shape[0] != 1:
                x = x.T
            elif sh != (shape[0], 1):
                raise ValueError(f"Expected `{name}` to have shape ({shape[0]}, 1) for a CasADi "
                                 f"element, got {sh}")
        elif sh != tuple(shape):
            raise ValueError(f"Expected `{name}` to have shape {tuple(shape)} for a CasADi element, "
                             f"got {sh}")
        if isinstance(x, B.ca.DM):
            a = np.asarray(x, dtype=float)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"`{name}` contains NaN or inf")
        return x
    x = _check_shape(x, shape, name)
    if not np.all(np.isfinite(x)):
        bad = int(np.size(x) - np.count_nonzero(np.isfinite(x)))
        raise ValueError(f"`{name}` contains {bad} NaN or inf entries")
    return x


def check_array(x, shape, name):
    """Check the trailing shape (and finiteness) of a raw or Dual input."""
    if isinstance(x, Dual):
        return Dual(_check_part(x.primal, shape, name), _check_part(x.dual, shape, name + ".dual"))
    return _check_part(x, shape, name)


def _numeric(x):
    """True for numpy data and CasADi DM (values that can be checked); False for SX/MX."""
    p = x.primal if isinstance(x, Dual) else x
    return not B.is_casadi(p) or isinstance(p, B.ca.DM)


def _values(x, shape):
    """Numeric values of a raw part with trailing ``shape`` (DM columns become ``(n,)``)."""
    if isinstance(x, B.ca.DM):
        return np.asarray(x, dtype=float).reshape(shape, order="F" if len(shape) == 2 else "C")
    return np.asarray(x, dtype=float)


def check_quat(q, name="q", normalize=False, tol=UNIT_TOL):
    """Validate a (dual) quaternion ``(..., 4)``; ``normalize=True`` repairs instead of raising."""
    q = check_array(q, (4,), name)
    if normalize:
        n = sqrt(dot(q, q, 4))
        q = vec([c / n for c in comps(q, 4)])
        return q
    if _numeric(q):
        P = _values(q.primal if isinstance(q, Dual) else q, (4,))
        dev = np.abs(np.sqrt(np.einsum("...i,...i->...", P, P)) - 1.0)
        worst = float(np.max(dev)) if dev.size else 0.0
        if worst > tol:
            raise ValueError(f"`{name}` is not a unit quaternion: |‖{name}‖ − 1| = {worst:.1e} > "
                             f"{tol:.0e} (pass normalize=True to normalize)")
        if isinstance(q, Dual):
            D = _values(q.dual, (4,))
            dev = np.abs(np.sum(P * D, axis=-1))
            worst = float(np.max(dev)) if dev.size else 0.0
            if worst > tol:
                raise ValueError(f"`{name}` is not a unit dual quaternion: |q̂ᵀq̂°| = {worst:.1e} > "
                                 f"{tol:.0e} (pass normalize=True to normalize)")
    return q


_ONES4 = np.ones(4)


def check_quat_deferred(q, name="q", normalize=False, tol=UNIT_TOL):
    """Like :func:`check_quat`, but for plain numpy input return ``(q, chunk_check)``.

    Only the shape is checked here; ``chunk_check(chunk) -> bool`` is meant for
    :func:`~spectraltraj.kinematics._backend.apply_chunked`, so that the unit-norm and
    finiteness test runs on each chunk while it is in cache.  It is a cheap conservative
    pre-test ``|q·q − 1| <= tol (2 − tol)`` (no square root; NaN/inf fail it): every chunk that
    passes it satisfies ``|‖q‖ − 1| <= tol``.  When a chunk fails it, the caller must run the
    full :func:`check_quat`, which raises with the measured deviation (or accepts the input if
    the pre-test was only pessimistic).  Other input (CasADi, Dual, ``normalize=True``) is
    checked at once and returned with ``chunk_check = None``.
    """
    if normalize or isinstance(q, Dual) or B.is_casadi(q):
        return check_quat(q, name, normalize=normalize, tol=tol), None
    q = _check_shape(q, (4,), name)
    # |n − 1| > tol  implies  |n² − 1| = |n − 1|(n + 1) > tol (2 − tol); margin for rounding
    thr = tol * (2.0 - tol) - 1e-15

    def chunk_check(c):
        if not c.size:
            return True
        rows = np.moveaxis(c, -1, 0)  # (4, m): contiguous inside apply_chunked
        ss = _ONES4 @ (rows * rows).reshape(4, -1)
        return bool(1.0 - thr <= np.min(ss)) and bool(np.max(ss) <= 1.0 + thr)

    return q, chunk_check


def check_rotation(R, name="R", orthogonalize=False, tol=ORTHO_TOL):
    """Validate a (dual) rotation matrix ``(..., 3, 3)``.

    ``orthogonalize=True`` replaces it by its polar factor (closest (dual) rotation, paper
    appendix C) instead of raising; that repair is numeric only.
    """
    R = check_array(R, (3, 3), name)
    if not _numeric(R):
        if orthogonalize:
            raise ValueError(f"orthogonalize=True is only available for numeric `{name}`")
        return R
    if orthogonalize:
        from .closest import closest_rotation
        return closest_rotation(R, method="polar")
    P = _values(R.primal if isinstance(R, Dual) else R, (3, 3))
    met = B.apply_chunked(_rotation_metrics, (P,), ((3, 3),), (2,))
    err, det = met[..., 0], met[..., 1]
    worst = float(np.max(err)) if np.size(err) else 0.0
    if worst > tol:
        raise ValueError(f"`{name}` is not orthogonal: ‖{name}ᵀ{name} − I‖ = {worst:.1e} > "
                         f"{tol:.0e} (pass orthogonalize=True to project)")
    if isinstance(R, Dual):
        err = orthogonality_error(Dual(P, _values(R.dual, (3, 3))))
        worst = float(np.max(err)) if np.size(err) else 0.0
        if worst > tol:
            raise ValueError(f"`{name}` is not dual orthogonal: ‖symm({name}ᵀ{name}°)‖ = "
                             f"{worst:.1e} > {tol:.0e} (pass orthogonalize=True to project)")
    if np.size(det) and float(np.min(det)) < 0:
        raise ValueError(f"`{name}` is orthogonal but not a rotation: det({name}) = "
                         f"{float(np.min(det)):.3f} < 0")
    return R


def _rotation_metrics(P):
    """``(‖PᵀP − I‖_F, det P)`` per element, stacked in the last axis (numpy kernel)."""
    m = B.mcomps(P, 3)
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
           - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    return np.stack([_gram_error(P), det], axis=-1)
