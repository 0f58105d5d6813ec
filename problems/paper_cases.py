"""The numerical examples of the seed paper, §7 (exact fields and error measures).

Cases
-----
``helix``
    §7.1: the non-periodic helix ``r(η) = ρ cos η ī1 + ρ sin η ī2 + p η ī3`` on
    ``[0, T]``, ``T = 3π``, with its Frenet frame ``R = [t̄, n̄, b̄]``.  Exact fields:
    ``ω = axial(Rᵀ R') = {τ, 0, κ}`` (dimensional twist and curvature) and
    ``Rᵀ r' = {‖r'‖, 0, 0}``.
``periodic-rotation``
    §7.2 case A: Euler angles ``φ = Ω t``, ``θ = π/13 sin 2Ωt``, ``ψ = π/17 (1 - cos 3Ωt)``,
    ``Ω = 9 rad/s``, period ``T = 2π/Ω``.
``periodic-motion``
    §7.2 case B: ``φ = t``, ``θ = π/11 sin 5t``, ``ψ = π/7 (1 - cos 3t)`` and
    ``r = {cos t + sin 3t / 7, sin t + (1 - cos 5t)/9, sin 7t / 7 + (1 - cos 9t)/9}``,
    period ``2π``.

The paper does not state the Euler sequence; 3-1-3, ``R = R3(φ) R1(θ) R3(ψ)``, is used
(see ``/work/shared/paper/EQUATIONS.md`` §7.2: with it the Shepperd sign flip happens
at ``φ ≈ 3π/2`` as the paper reports).

Error measures (paper eqs. 67-68)
---------------------------------
``E_R = [1/T ∫ dist_m²(R, Rᵉ) dη]^½``, ``E_ω = [1/T ∫ ‖ω - ωᵉ‖² / ‖ωᵉ‖² dη]^½``,
``E_r`` and ``E_v`` likewise with the inertial position ``r`` and the body-frame linear
velocity ``Rᵀ r'`` (the dual part of the dual velocity).  The quadrature runs over a fine
grid of ``n = 100 N`` points:

* ``quadrature="paper"`` (default for non-periodic cases) is the rule *as printed*: the
  ``n + 1`` Chebyshev-Gauss-Lobatto points on ``[0, T]`` with the weights of eq. (80),
  ``w_j = π / (c_j n)``, and ``E = [½ Σ w_j e_j²]^½``.  Rule (80) carries the weight
  ``1/√(1-ξ²)``, so this is a Chebyshev-weighted mean square (a constant error ``c``
  gives ``c √(π/2)``); convergence rates are not affected.
* ``quadrature="uniform"``: the true RMS on the fine grid (trapezoid rule on ``n``
  equal intervals; the periodic trapezoid rule, eq. 85, for periodic cases, which is
  the default there since the paper does not state its rule).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

__all__ = ["PaperCase", "Helix", "PeriodicRotation", "PeriodicMotion", "CASES", "get_case",
           "euler313", "error_measures", "fine_grid", "BASES", "QUATERNION_MODES",
           "make_case_basis", "run", "fitted_rate"]


# ----------------------------------------------------------------------------------------
# Euler angles 3-1-3 with exact body-frame angular velocity
# ----------------------------------------------------------------------------------------
def euler313(phi, theta, psi, dphi=None, dtheta=None, dpsi=None):
    """Rotation ``R3(φ) R1(θ) R3(ψ)`` and (optionally) its body angular velocity.

    Parameters
    ----------
    phi, theta, psi : (n,) array_like
        Precession, nutation, spin.
    dphi, dtheta, dpsi : (n,) array_like, optional
        Their derivatives; if given the body-frame ``ω = axial(Rᵀ R')`` is returned too.

    Returns
    -------
    R : (n, 3, 3) ndarray
    omega : (n, 3) ndarray, only if the derivatives are given
    """
    phi, theta, psi = (np.asarray(a, dtype=float) for a in (phi, theta, psi))
    c1, s1 = np.cos(phi), np.sin(phi)
    c2, s2 = np.cos(theta), np.sin(theta)
    c3, s3 = np.cos(psi), np.sin(psi)
    R = np.empty(phi.shape + (3, 3))
    R[..., 0, 0] = c1 * c3 - s1 * c2 * s3
    R[..., 0, 1] = -c1 * s3 - s1 * c2 * c3
    R[..., 0, 2] = s1 * s2
    R[..., 1, 0] = s1 * c3 + c1 * c2 * s3
    R[..., 1, 1] = -s1 * s3 + c1 * c2 * c3
    R[..., 1, 2] = -c1 * s2
    R[..., 2, 0] = s2 * s3
    R[..., 2, 1] = s2 * c3
    R[..., 2, 2] = c2
    if dphi is None:
        return R
    dphi, dtheta, dpsi = (np.asarray(a, dtype=float) for a in (dphi, dtheta, dpsi))
    omega = np.stack([dphi * s2 * s3 + dtheta * c3,
                      dphi * s2 * c3 - dtheta * s3,
                      dphi * c2 + dpsi], axis=-1)
    return R, omega


# ----------------------------------------------------------------------------------------
# cases
# ----------------------------------------------------------------------------------------
@dataclass
class PaperCase:
    """An exact rotation or motion field on ``[0, T]`` (or one period ``T``).

    Subclasses implement :meth:`rotation`, :meth:`angular_velocity` and, for motions,
    :meth:`position` and :meth:`velocity` (all vectorised over ``eta``).
    """

    name: str
    T: float
    periodic: bool
    is_motion: bool
    default_nodes: tuple = (8, 16, 32, 64, 128)

    def rotation(self, eta) -> np.ndarray:  # (n, 3, 3)
        raise NotImplementedError

    def angular_velocity(self, eta) -> np.ndarray:  # (n, 3) body frame
        raise NotImplementedError

    def position(self, eta) -> Optional[np.ndarray]:  # (n, 3) inertial
        return None

    def velocity(self, eta) -> Optional[np.ndarray]:  # (n, 3) body frame R^T r'
        return None

    def samples(self, eta) -> dict:
        """Exact node data at ``eta`` as keyword arguments for
        :func:`spectraltraj.interpolation.interpolate` (except ``scheme``)."""
        eta = np.asarray(eta, dtype=float)
        out = {"nodes": self.rotation(eta), "angular_velocity": self.angular_velocity(eta)}
        if self.is_motion:
            out["positions"] = self.position(eta)
            out["velocities"] = self.velocity(eta)
        return out


class Helix(PaperCase):
    """Paper §7.1: helix with varying radius and pitch, Frenet frame, ``T = 3π``."""

    def __init__(self):
        super().__init__(name="helix", T=3 * np.pi, periodic=False, is_motion=True)

    def _r_derivs(self, eta):
        """r, r', r'', r''' as (n, 3) arrays (closed forms)."""
        T = self.T
        eta = np.asarray(eta, dtype=float)
        u = 2 * eta / T - 1
        b = 11 / T
        rho = 1 + u ** 2 / 3 + (1 - np.cos(b * eta)) / 5
        rho1 = (4 / (3 * T)) * u + (b / 5) * np.sin(b * eta)
        rho2 = 8 / (3 * T ** 2) + (b ** 2 / 5) * np.cos(b * eta)
        rho3 = -(b ** 3 / 5) * np.sin(b * eta)
        a = 7 * eta / T
        h = 2 * eta + (2 / 11) * eta ** 2 / T + eta * np.sin(a) / 7
        h1 = 2 + (4 / 11) * eta / T + np.sin(a) / 7 + (eta / T) * np.cos(a)
        h2 = 4 / (11 * T) + (2 / T) * np.cos(a) - 7 * eta / T ** 2 * np.sin(a)
        h3 = -21 / T ** 2 * np.sin(a) - 49 * eta / T ** 3 * np.cos(a)
        c, s = np.cos(eta), np.sin(eta)
        r0 = np.stack([rho * c, rho * s, h], -1)
        r1 = np.stack([rho1 * c - rho * s, rho1 * s + rho * c, h1], -1)
        r2 = np.stack([rho2 * c - 2 * rho1 * s - rho * c,
                       rho2 * s + 2 * rho1 * c - rho * s, h2], -1)
        r3 = np.stack([rho3 * c - 3 * rho2 * s - 3 * rho1 * c + rho * s,
                       rho3 * s + 3 * rho2 * c - 3 * rho1 * s - rho * c, h3], -1)
        return r0, r1, r2, r3

    def rotation(self, eta):
        _, r1, r2, _ = self._r_derivs(eta)
        t = r1 / np.linalg.norm(r1, axis=-1, keepdims=True)
        bv = np.cross(r1, r2)
        bn = bv / np.linalg.norm(bv, axis=-1, keepdims=True)
        n = np.cross(bn, t)
        return np.stack([t, n, bn], axis=-1)

    def twist_curvature(self, eta):
        """Dimensional twist ``τ`` and curvature ``κ`` (paper §7.1), each (n,)."""
        _, r1, r2, r3 = self._r_derivs(eta)
        c12 = np.cross(r1, r2)
        n1 = np.linalg.norm(r1, axis=-1)
        c2 = np.einsum("...i,...i", c12, c12)
        tau = n1 * np.einsum("...i,...i", c12, r3) / c2
        kappa = np.sqrt(c2) / n1 ** 2
        return tau, kappa

    def angular_velocity(self, eta):
        tau, kappa = self.twist_curvature(eta)
        return np.stack([tau, np.zeros_like(tau), kappa], -1)

    def position(self, eta):
        return self._r_derivs(eta)[0]

    def velocity(self, eta):
        r1 = self._r_derivs(eta)[1]
        n1 = np.linalg.norm(r1, axis=-1)
        return np.stack([n1, np.zeros_like(n1), np.zeros_like(n1)], -1)


class PeriodicRotation(PaperCase):
    """Paper §7.2 case A (rotation only), ``Ω = 9 rad/s``, ``T = 2π/Ω``."""

    def __init__(self, Omega: float = 9.0):
        super().__init__(name="periodic-rotation", T=2 * np.pi / Omega, periodic=True,
                         is_motion=False, default_nodes=(4, 8, 16, 32, 64, 128))
        self.Omega = Omega

    def _angles(self, t):
        W = self.Omega
        t = np.asarray(t, dtype=float)
        ang = (W * t, np.pi / 13 * np.sin(2 * W * t), np.pi / 17 * (1 - np.cos(3 * W * t)))
        dang = (np.full_like(t, W), 2 * W * np.pi / 13 * np.cos(2 * W * t),
                3 * W * np.pi / 17 * np.sin(3 * W * t))
        return ang, dang

    def rotation(self, eta):
        ang, _ = self._angles(eta)
        return euler313(*ang)

    def angular_velocity(self, eta):
        ang, dang = self._angles(eta)
        return euler313(*ang, *dang)[1]


class PeriodicMotion(PaperCase):
    """Paper §7.2 case B (motion), period ``2π``."""

    def __init__(self):
        super().__init__(name="periodic-motion", T=2 * np.pi, periodic=True, is_motion=True,
                         default_nodes=(4, 8, 16, 32, 64, 128))

    @staticmethod
    def _angles(t):
        t = np.asarray(t, dtype=float)
        ang = (t, np.pi / 11 * np.sin(5 * t), np.pi / 7 * (1 - np.cos(3 * t)))
        dang = (np.ones_like(t), 5 * np.pi / 11 * np.cos(5 * t), 3 * np.pi / 7 * np.sin(3 * t))
        return ang, dang

    def rotation(self, eta):
        return euler313(*self._angles(eta)[0])

    def angular_velocity(self, eta):
        ang, dang = self._angles(eta)
        return euler313(*ang, *dang)[1]

    def position(self, eta):
        t = np.asarray(eta, dtype=float)
        return np.stack([np.cos(t) + np.sin(3 * t) / 7,
                         np.sin(t) + (1 - np.cos(5 * t)) / 9,
                         np.sin(7 * t) / 7 + (1 - np.cos(9 * t)) / 9], -1)

    def _rdot(self, t):
        t = np.asarray(t, dtype=float)
        return np.stack([-np.sin(t) + 3 * np.cos(3 * t) / 7,
                         np.cos(t) + 5 * np.sin(5 * t) / 9,
                         np.cos(7 * t) + np.sin(9 * t)], -1)

    def velocity(self, eta):
        R = self.rotation(eta)
        return np.einsum("...ji,...j->...i", R, self._rdot(eta))


CASES: dict[str, Callable[[], PaperCase]] = {
    "helix": Helix,
    "periodic-rotation": PeriodicRotation,
    "periodic-motion": PeriodicMotion,
}


def get_case(name: str) -> PaperCase:
    """Case by name; ``ValueError`` listing the valid names otherwise."""
    try:
        return CASES[name]()
    except KeyError:
        raise ValueError(f"Unknown case {name!r}; valid names: {', '.join(CASES)}") from None


# ----------------------------------------------------------------------------------------
# error measures
# ----------------------------------------------------------------------------------------
def fine_grid(N: int, domain, periodic: bool, quadrature: Optional[str] = None):
    """Fine grid ``n = 100 N`` and the weights ``c_j`` such that ``E = (Σ c_j e_j²)^½``.

    Parameters
    ----------
    N : int
        The number the interpolation was built with.
    domain : (a, b)
        Interval (or period) the errors are measured over.
    periodic : bool
    quadrature : {"paper", "uniform"}, optional
        Default: ``"paper"`` for non-periodic, ``"uniform"`` (periodic trapezoid) for
        periodic data.

    Returns
    -------
    eta : (m,) ndarray
    c : (m,) ndarray
    """
    a, b = map(float, domain)
    n = 100 * int(N)
    if quadrature is None:
        quadrature = "uniform" if periodic else "paper"
    if quadrature == "paper" and not periodic:
        j = np.arange(n + 1)
        xi = -np.cos(np.pi * j / n)
        w = np.full(n + 1, np.pi / n)
        w[[0, -1]] *= 0.5
        return a + (b - a) * (xi + 1) / 2, 0.5 * w
    if quadrature == "uniform":
        if periodic:
            return a + (b - a) * np.arange(n) / n, np.full(n, 1.0 / n)
        c = np.full(n + 1, 1.0 / n)
        c[[0, -1]] *= 0.5
        return np.linspace(a, b, n + 1), c
    raise ValueError(f"Unknown quadrature {quadrature!r}; valid names: paper, uniform")


def _dist_m2(R, Re):
    d = R - Re
    return np.einsum("...ij,...ij->...", d, d)


def _rel2(x, xe):
    return np.sum((x - xe) ** 2, -1) / np.sum(xe ** 2, -1)


def error_measures(case: PaperCase, f, N: int, domain=None, quadrature: Optional[str] = None):
    """Paper errors ``E_R, E_omega`` (eq. 67) and ``E_r, E_v`` (eq. 68) of interpolant ``f``.

    Parameters
    ----------
    case : PaperCase
    f : interpolant
        Callable ``f(eta) -> (m, 3, 3)`` with ``f.angular_velocity`` and, for motions,
        ``f.position`` / ``f.velocity``.
    N : int
        Sets the fine grid ``n = 100 N``.
    domain : (a, b), optional
        Default ``(0, T)``.
    quadrature : see :func:`fine_grid`.

    Returns
    -------
    dict with float values ``E_R``, ``E_omega`` and ``E_r``, ``E_v`` (``None`` for rotations).
    """
    domain = (0.0, case.T) if domain is None else domain
    eta, c = fine_grid(N, domain, case.periodic, quadrature)
    out = {"E_R": float(np.sqrt(c @ _dist_m2(f(eta), case.rotation(eta)))),
           "E_omega": float(np.sqrt(c @ _rel2(f.angular_velocity(eta),
                                                case.angular_velocity(eta))))}
    if case.is_motion:
        out["E_r"] = float(np.sqrt(c @ _rel2(f.position(eta), case.position(eta))))
        out["E_v"] = float(np.sqrt(c @ _rel2(f.velocity(eta), case.velocity(eta))))
    else:
        out["E_r"] = out["E_v"] = None
    return out


# ----------------------------------------------------------------------------------------
# running one configuration
# ----------------------------------------------------------------------------------------
BASES = ("chebyshev", "fourier", "bspline", "legendre")
QUATERNION_MODES = ("double-period", "continuous", "extracted")


def make_case_basis(case: PaperCase, kind: str, N: int, period_factor: int = 1):
    """The basis of size ``N`` the paper uses for ``case``: on ``[0, T]`` (non-periodic) or
    one period (periodic; ``period_factor=2`` for the double period of §7.2)."""
    from spectraltraj.basis import BSpline, Chebyshev, Fourier, Legendre
    T = case.T * period_factor
    if kind == "chebyshev":
        return Chebyshev(N, interval=(0.0, T))
    if kind == "legendre":
        return Legendre(N, interval=(0.0, T))
    if kind == "bspline":
        return BSpline(N, degree=3, interval=(0.0, T), periodic=case.periodic)
    if kind == "fourier":
        if not case.periodic:
            raise ValueError(f"The fourier basis needs a periodic case; {case.name!r} is not "
                             f"periodic (use chebyshev, legendre or bspline)")
        return Fourier(N, period=T)
    raise ValueError(f"Unknown basis {kind!r}; valid names: {', '.join(BASES)}")


def run(case: PaperCase, kind: str, scheme: str, N: int, quadrature: Optional[str] = None,
        quaternion_mode: Optional[str] = None, **options) -> dict:
    """Interpolate ``case`` with ``N`` and return the paper's error measures.

    Parameters
    ----------
    quaternion_mode : {"double-period", "continuous", "extracted"}, optional
        Quaternion metric on a periodic case (paper §7.2): interpolate over ``2T`` with
        continuous signs (default, the paper's remedy), over ``T`` with continuous but
        non-periodic signs, or over ``T`` with the Klumpp-Shepperd signs (periodic but
        discontinuous).  Ignored otherwise.
    **options
        Passed to :func:`spectraltraj.interpolation.interpolate`.
    """
    from spectraltraj.interpolation import interpolate
    factor = 1
    if scheme == "quaternion" and case.periodic:
        mode = quaternion_mode or "double-period"
        if mode not in QUATERNION_MODES:
            raise ValueError(f"Unknown quaternion mode {mode!r}; valid names: "
                             f"{', '.join(QUATERNION_MODES)}")
        if mode == "double-period":
            factor = 2
        else:
            options.setdefault("quaternion_signs", mode)
    basis = make_case_basis(case, kind, N, factor)
    f = interpolate(basis, scheme=scheme, **case.samples(basis.nodes), **options)
    return error_measures(case, f, N, domain=(0.0, case.T * factor), quadrature=quadrature)


def fitted_rate(Ns, errors, last: Optional[int] = None):
    """Least-squares slope ``-d log E / d log N`` (algebraic rate), over the last ``last``
    points if given; ``None`` if fewer than two finite positive errors."""
    N = np.asarray(Ns, dtype=float)
    E = np.asarray([np.nan if e is None else e for e in errors], dtype=float)
    if last is not None:
        N, E = N[-last:], E[-last:]
    ok = np.isfinite(E) & (E > 0)
    if ok.sum() < 2:
        return None
    return float(-np.polyfit(np.log(N[ok]), np.log(E[ok]), 1)[0])
