"""Rotation / motion parameter vectors ``p = p(d) n̄`` (paper §2.5, eqs. 8–13).

Families (generating function ``p(d)``, valid rotation angles ``|d| < d_max``):

=============  ===================  ============
family          p(d)                 d_max
=============  ===================  ============
``geodesic``    d                    π
``sine``        m sin(d/m)           m π / 2
``tangent``     m tan(d/m)           m π / 2
=============  ===================  ============

``m`` is a positive integer (``sine, m=2`` is Euler–Rodrigues, ``tangent, m=2`` Gibbs/Rodrigues,
``tangent, m=4`` the Wiener–Milenković parameters).  All coefficient functions are even in
``d`` and are evaluated from ``s = pᵀp``; below ``s < SMALL_P2`` they switch to power series in
``s`` (built once per family by truncated series arithmetic), so values and CasADi gradients
are finite at ``p = 0``.  Dual arguments give the motion versions (dual ``p``, dual tensors).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from . import dual as K
from .rotation import _quat_log, _m2q
from ._validate import ORTHO_TOL, _numeric, _values, check_array, check_rotation

__all__ = [
    "param_to_matrix", "matrix_to_param", "tangent_tensor", "tangent_tensor_inv",
    "generating_function", "valid_angle", "param_rate", "relative_param_rate", "FAMILIES",
]

FAMILIES = ("geodesic", "sine", "tangent")
#: Threshold on ``s = pᵀp`` (or ``d²``) below which series are used.
SMALL_P2 = 1e-2
_NT = 9  # series terms kept (orders s^0 .. s^8)


# ------------------------------------------------------------------ truncated power series
def _smul(a, b):
    return [sum(a[i] * b[k - i] for i in range(k + 1)) for k in range(_NT)]


def _sinv(a):
    r = [0.0] * _NT
    r[0] = 1.0 / a[0]
    for k in range(1, _NT):
        r[k] = -sum(a[i] * r[k - i] for i in range(1, k + 1)) / a[0]
    return r


def _scale(a, c):
    """a(x) -> a(c x)."""
    return [a[k] * c ** k for k in range(_NT)]


def _shift(a):
    """(a(x) − a(0)) / x, assuming a(0) == 0 (up to rounding)."""
    return a[1:] + [0.0]


def _compose(a, g):
    """a(g(s)) for g(0) = 0 (Horner in series arithmetic)."""
    r = [0.0] * _NT
    for k in reversed(range(_NT)):
        r = _smul(r, g)
        r[0] += a[k]
    return r


_SINC = [(-1) ** k / math.factorial(2 * k + 1) for k in range(_NT)]     # sin√x/√x
_COS = [(-1) ** k / math.factorial(2 * k) for k in range(_NT)]          # cos√x
_VERS = [(-1) ** k / math.factorial(2 * k + 2) for k in range(_NT)]     # (1−cos√x)/x


def _check_family(family, m):
    if family not in FAMILIES:
        raise ValueError(f"Unknown parameter-vector family {family!r}; expected one of {FAMILIES}")
    if family != "geodesic" and (not isinstance(m, (int, np.integer)) or isinstance(m, bool)
                                 or m < 1):
        raise ValueError(f"Expected `m` to be a positive integer for family {family!r}, got {m!r}")


def valid_angle(family="tangent", m=2):
    """Upper bound ``d_max`` of the open range of rotation angles ``|d| < d_max`` (paper §2.4)."""
    _check_family(family, m)
    return math.pi if family == "geodesic" else m * math.pi / 2.0


@lru_cache(maxsize=None)
def _series(family, m):
    """Series in ``s = p²`` of the coefficient functions, and of ``p(d)/d`` in ``x = d²``."""
    if family == "geodesic":
        pd = [1.0] + [0.0] * (_NT - 1)                   # p/d
    elif family == "sine":
        pd = _scale(_SINC, 1.0 / m ** 2)                 # m sin(d/m)/d
    else:
        pd = _smul(_scale(_SINC, 1.0 / m ** 2), _sinv(_scale(_COS, 1.0 / m ** 2)))
    dp = [(2 * k + 1) * pd[k] for k in range(_NT)]       # p'(d) (x-series)
    # x = d² as a series in s = p² = x (p/d)²: fixed point x = s / (p/d)(x)²
    ident = [0.0, 1.0] + [0.0] * (_NT - 2)
    X = ident[:]
    for _ in range(_NT + 1):
        X = _smul(ident, _sinv(_compose(_smul(pd, pd), X)))
    dp_ = lambda ser: _compose(ser, X)  # noqa: E731  x-series -> s-series
    d_over_p = dp_(_sinv(pd))
    c1 = _smul(dp_(_SINC), d_over_p)                     # sin d / p
    c2 = _smul(dp_(_VERS), _smul(d_over_p, d_over_p))    # (1 − cos d)/p²
    a0 = dp_(dp)                                         # dp/dd
    # d/(2 tan(d/2)) = cos(d/2) / (sin(d/2)/(d/2))
    half_cot = _smul(_scale(_COS, 0.25), _sinv(_scale(_SINC, 0.25)))
    num = [u - v for u, v in zip(a0, dp_(_smul(pd, half_cot)))]
    a2 = _shift(num)                                     # [p' − p/(2 tan(d/2))] / p²
    c3 = _shift([u - v for u, v in zip(_sinv(a0), c1)])  # (1/a0 − sin d/p)/p²
    return {"c1": c1, "c2": c2, "a0": a0, "a2": a2, "c3": c3, "pd": pd}


def _horner(coef, s, nterms=_NT - 1):
    r = coef[nterms - 1] + 0.0 * s
    for k in reversed(range(nterms - 1)):
        r = r * s + coef[k]
    return r


def _angle_from_norm(pn, family, m):
    """Rotation angle d >= 0 from ‖p‖ (inverse generating function)."""
    if family == "geodesic":
        return pn
    if family == "sine":
        return m * K.asin(pn / m)
    return m * K.atan(pn / m)


def _p_of_d(d, family, m):
    if family == "geodesic":
        return d
    if family == "sine":
        return m * K.sin(d / m)
    return m * K.tan(d / m)


def _dp_of_d(d, family, m):
    if family == "geodesic":
        return 1.0 + 0.0 * d
    if family == "sine":
        return K.cos(d / m)
    c = K.cos(d / m)
    return 1.0 / (c * c)


def _check_norm(p, family, m, name, need_T=False, need_Tinv=False):
    """Numeric validity checks of ‖p‖ for the family.

    Sine family: ``‖p‖ <= m`` (``< m`` when ``T`` is needed: ``a0 = cos(d/m) = 0`` there).
    ``T`` and ``T⁻¹`` additionally need ``d < 2π`` (``tan(d/2) = 0`` makes them singular):
    that limits the geodesic family to ``‖p‖ < 2π`` and the sine / tangent families with
    ``m > 4`` to ``d < 2π``.
    """
    if not _numeric(p):
        return
    P = _values(K.primal(p), (3,))
    pn = np.sqrt(np.einsum("...i,...i->...", P, P))
    if not pn.size:
        return
    worst = float(np.max(pn))
    if family == "sine" and (worst > m * (1 + 1e-12) or (need_T and worst >= m * (1 - 1e-12))):
        rel = ">" if not need_T else ">="
        raise ValueError(f"`{name}` is outside the valid range of the sine family with m={m}: "
                         f"‖{name}‖ = {worst:.6g} {rel} m = {m} (rotation angle d_max = "
                         f"{valid_angle(family, m):.6g})")
    if need_T or need_Tinv:
        d = float(_angle_from_norm(min(worst, m) if family == "sine" else worst, family, m))
        if d >= 2 * math.pi * (1 - 1e-12):
            raise ValueError(f"`{name}` is outside the range of the {family} family tangent tensor: "
                             f"rotation angle d = {d:.6g} >= 2π (‖{name}‖ = {worst:.6g}), where "
                             f"T and T⁻¹ are singular")


def _rodrigues_coeffs(s, names):
    """Exact rational coefficients of the tangent family with m = 2 (Gibbs-Rodrigues vector
    ``p = 2 tan(d/2) n̄``): ``c1 = 4/(4+s)``, ``c2 = 2/(4+s)``, ``a0 = 1 + s/4``, ``a2 = 1/4``,
    ``c3 = 0``; no branches, so CasADi graphs (and their Hessians) stay small."""
    q = 4.0 + s
    table = {"c1": lambda: 4.0 / q, "c2": lambda: 2.0 / q, "a0": lambda: 1.0 + 0.25 * s,
             "a2": lambda: 0.25 + 0.0 * s, "c3": lambda: 0.0 * s}
    return [table[nm]() for nm in names]


def _coeffs(p, family, m, names):
    """Coefficient functions of s = pᵀp (guarded series / closed forms)."""
    s = K.dot(p, p)
    if family == "tangent" and m == 2:
        return _rodrigues_coeffs(s, names)
    small = K.primal(s) < SMALL_P2
    ss = K.where(small, 1.0, s)
    pn = K.sqrt(ss)
    d = _angle_from_norm(pn, family, m)
    ser = _series(family, m)
    out = []
    for nm in names:
        if nm == "c1":
            g = K.sin(d) / pn
        elif nm == "c2":
            sh = K.sin(0.5 * d) / pn
            g = 2.0 * sh * sh
        elif nm == "a0":
            g = _dp_of_d(d, family, m)
        elif nm == "a2":
            g = (_dp_of_d(d, family, m) - 0.5 * pn / K.tan(0.5 * d)) / ss
        elif nm == "c3":
            g = (1.0 / _dp_of_d(d, family, m) - K.sin(d) / pn) / ss
        else:  # pragma: no cover
            raise KeyError(nm)
        out.append(K.where(small, _horner(ser[nm], s), g))
    return out


def _poly_tilde(p, c0, c1, c2):
    """``c0 I + c1 p̃ + c2 p̃p̃`` with p̃p̃ = ppᵀ − (pᵀp) I, componentwise."""
    p1, p2, p3 = K.comps(p, 3)
    s = p1 * p1 + p2 * p2 + p3 * p3
    dg = c0 - c2 * s
    return K.mat([
        [dg + c2 * p1 * p1, c2 * p1 * p2 - c1 * p3, c2 * p1 * p3 + c1 * p2],
        [c2 * p1 * p2 + c1 * p3, dg + c2 * p2 * p2, c2 * p2 * p3 - c1 * p1],
        [c2 * p1 * p3 - c1 * p2, c2 * p2 * p3 + c1 * p1, dg + c2 * p3 * p3],
    ])


def generating_function(d, family="tangent", m=2):
    """``p(d)`` of the family (raw or Dual ``d``)."""
    _check_family(family, m)
    return _p_of_d(d, family, m)


def param_to_matrix(p, family="tangent", m=2):
    """Rotation (motion) tensor of a parameter vector (paper eq. 8).

    ``R(p) = I + (sin d/p) p̃ + ((1 − cos d)/p²) p̃p̃`` with ``p = ‖p‖`` and ``d`` the angle.

    Parameters
    ----------
    p : (..., 3) array, CasADi (3, 1) or Dual (dual ``p`` → motion tensor)
    family : {"geodesic", "sine", "tangent"}
    m : int
        Positive integer of the sine/tangent family (ignored for geodesic).

    Returns
    -------
    (..., 3, 3)

    Raises
    ------
    ValueError
        Shape / NaN problems, or (sine family, numeric) ``‖p‖ > m``.
    """
    _check_family(family, m)
    p = check_array(p, (3,), "p")
    _check_norm(p, family, m, "p")
    c1, c2 = _coeffs(p, family, m, ("c1", "c2"))
    return _poly_tilde(p, 1.0, c1, c2)


def matrix_to_param(R, family="tangent", m=2, orthogonalize=False, tol=ORTHO_TOL):
    """Parameter vector ``p = p(d) n̄`` of a rotation (motion) tensor, ``d ∈ [0, π]``.

    Computed as ``p = (p(d)/d) φ`` from the singularity-free rotation vector ``φ`` (see
    :func:`~spectraltraj.kinematics.log_so3`).  A dual orthogonal ``R`` gives the dual ``p``.

    Raises
    ------
    ValueError
        (numeric) if the rotation angle is outside the family's range: ``d >= mπ/2`` for the
        tangent family, ``d > mπ/2`` for the sine family.  Geodesic accepts ``d = π`` (one of
        the two equivalent vectors ±π n̄ is returned).
    """
    _check_family(family, m)
    R = check_rotation(R, "R", orthogonalize=orthogonalize, tol=tol)
    phi = _quat_log(_m2q(R))
    if family == "geodesic":
        return phi
    x = K.dot(phi, phi)
    if _numeric(x):
        d = np.sqrt(np.asarray(K.primal(x), dtype=float))
        worst = float(np.max(d)) if d.size else 0.0
        dmax = valid_angle(family, m)
        bad = worst >= dmax * (1 - 1e-12) if family == "tangent" else worst > dmax * (1 + 1e-12)
        if bad:
            raise ValueError(f"`R` has a rotation angle d = {worst:.6g} outside the valid range of "
                             f"the {family} family with m={m} (|d| < {dmax:.6g})")
    small = K.primal(x) < SMALL_P2
    xs = K.where(small, 1.0, x)
    d = K.sqrt(xs)
    k = K.where(small, _horner(_series(family, m)["pd"], x), _p_of_d(d, family, m) / d)
    return K.vec([k * c for c in K.comps(phi, 3)])


def tangent_tensor_inv(p, family="tangent", m=2):
    """Inverse tangent tensor ``T⁻¹(p) = a0 I + ½ p̃ + a2 p̃p̃`` (paper eq. 10, "+" sign).

    ``a0 = dp/dd``, ``a2 = [dp/dd − p/(2 tan(d/2))]/p²``.  With material velocities
    ``v = axial(RᵀR')`` it gives ``p' = T⁻¹(p) v`` (eq. 9).

    Parameters
    ----------
    p : (..., 3) array, CasADi (3, 1) or Dual
    family, m : see :func:`param_to_matrix`

    Returns
    -------
    (..., 3, 3)
    """
    _check_family(family, m)
    p = check_array(p, (3,), "p")
    _check_norm(p, family, m, "p", need_Tinv=True)
    a0, a2 = _coeffs(p, family, m, ("a0", "a2"))
    return _poly_tilde(p, a0, 0.5, a2)


def tangent_tensor(p, family="tangent", m=2):
    """Tangent tensor ``T(p) = I/a0 − ((1 − cos d)/p²) p̃ + ((1/a0 − sin d/p)/p²) p̃p̃``.

    ``T(p) p' = v`` and ``Tᵀ(p) = T(−p)``; identity (11): ``R(p) = T(−p) T⁻¹(p)``.

    Raises
    ------
    ValueError
        (numeric) sine family with ``‖p‖ >= m`` (``a0 = cos(d/m) = 0``: T is singular).
    """
    _check_family(family, m)
    p = check_array(p, (3,), "p")
    _check_norm(p, family, m, "p", need_T=True)
    a0, c2, c3 = _coeffs(p, family, m, ("a0", "c2", "c3"))
    return _poly_tilde(p, 1.0 / a0, -c2, c3)


def param_rate(p, v, family="tangent", m=2):
    """``p' = T⁻¹(p) v`` (paper eq. 9), ``v`` material (dual) velocity ``(..., 3)``."""
    return K.matvec(tangent_tensor_inv(p, family, m), check_array(v, (3,), "v"))


def relative_param_rate(p12, v1, v2, family="tangent", m=2):
    """Derivative of the relative parameter vector (paper eq. 12).

    ``p12' = −T⁻¹(−p12) v1 + T⁻¹(p12) v2`` where ``R(p12) = R1ᵀ R2`` and
    ``v_i = axial(R_iᵀ R_i')``.
    """
    p12 = check_array(p12, (3,), "p12")
    minus = K.vec([-c for c in K.comps(p12, 3)])
    return (K.matvec(tangent_tensor_inv(p12, family, m), check_array(v2, (3,), "v2"))
            - K.matvec(tangent_tensor_inv(minus, family, m), check_array(v1, (3,), "v1")))
