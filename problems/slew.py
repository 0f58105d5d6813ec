"""Minimum-time spacecraft slews: problem builders and closed-form initial guesses.

Every builder returns a grid-free :class:`spectraltraj.ocp.Problem` with

* states ``w`` (3): body angular velocity [rad/s];
* controls ``u`` (3): body torques, box bounds ``|u_i| <= umax_i``;
* the attitude ``R`` (material -> inertial) with kinematics ``R' = R skew(w)``;
* rigid-body (Euler) dynamics ``J w' = u - w x (J w)`` for any symmetric
  positive-definite inertia ``J`` (diagonal or full);
* free final time, cost ``tf``.

Optional path constraints: angular-rate box bounds (``rate_max``) and sensor
keep-out cones: a body-fixed boresight ``b`` must stay at least ``alpha`` away
from an inertial direction ``s``, ``(R b) . s <= cos(alpha)``.

The slew data (inertia, bounds, boundary attitudes, ...) are stored as a
:class:`SlewData` in ``problem.data`` (:func:`slew_data`) so that :func:`eigenaxis_guess` and
:func:`switching_functions` can be applied to any problem built here.

Default guess
-------------
:func:`eigenaxis_guess` is the library's default guess for every builder.  The
bare eigenaxis manoeuvre is a stationary point of the NLP (symmetric about the
eigenaxis), and IPOPT started there stays on it or near it: the Betts slew
``rest_to_rest(inertia=(5621, 4547, 2364), axis=(1, 0, 0), angle=150 deg,
umax=50)`` from the unperturbed guess stops after 1000 iterations at the
eigenaxis time 34.31 s (``Maximum_Iterations_Exceeded``) instead of reaching
the optimum 28.63 s.  So every builder stores a small deterministic
symmetry-breaking perturbation (``SlewData.perturbation``, used when
:func:`eigenaxis_guess` is called without one): :data:`DEFAULT_PERTURBATION`
= 0.05 rad for :func:`rest_to_rest` and :func:`motion_to_rest`, 0.2 rad for
:func:`bilimoria_wie`, 0.05 rad for the :func:`catalog` entries.  The
perturbation is the rotation ``exp(eps sin(pi t/T) r)`` (zero at both ends)
about a fixed unit direction ``r`` drawn from ``numpy.random.default_rng(seed)``,
``seed = 0`` unless given, with the matching rate and a torque offset of
``eps`` times the bounds; ``perturbation=0`` gives the bare eigenaxis guess.

Examples
--------
>>> from problems.slew import bilimoria_wie, eigenaxis_guess
>>> ocp = bilimoria_wie()
>>> round(ocp.reference.eigenaxis_tf, 4), ocp.reference.tf
(3.5449, 3.243)
>>> guess = eigenaxis_guess(ocp, perturbation=0.1, seed=1)
>>> sorted(guess(0.5))
['R', 'u', 'x']
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import casadi as ca
import numpy as np

from spectraltraj.kinematics import exp_so3, log_so3, quat_to_matrix
from spectraltraj.ocp import Problem

__all__ = [
    "bilimoria_wie", "rest_to_rest", "motion_to_rest", "eigenaxis_guess",
    "eigenaxis_time", "switching_functions", "catalog", "BILIMORIA_WIE_TF", "BILIMORIA_WIE_TF_STAR",
    "DEFAULT_PERTURBATION", "SlewData", "slew_data",
]

#: Published minimum time of the Bilimoria-Wie benchmark (J = I, |u_i| <= 1,
#: rest-to-rest 180 deg about a body axis), Bilimoria & Wie, JGCD 16(3), 1993.
BILIMORIA_WIE_TF = 3.2430

#: Accurate minimum time of the Bilimoria-Wie benchmark: switch-time shooting on its 5-switch
#: bang-bang structure (residual 5e-16); :func:`spectraltraj.ocp.refine_switches` reaches it to
#: 1e-10 from coarse 4, 6 or 8 x 12 solves (tests/test_ocp_refine.py).
BILIMORIA_WIE_TF_STAR = 3.2430832775

#: Default size [rad] of the symmetry-breaking perturbation of the eigenaxis guess stored by
#: :func:`rest_to_rest` and :func:`motion_to_rest` (see the module docstring).  Measured on the
#: Betts slew, Lagrange LGL 4 x 12: 0.01, 0.05 and 0.1 all reach t_f = 28.660745 in 77-105
#: iterations; 0 stops at the eigenaxis time after 1000 iterations.
DEFAULT_PERTURBATION = 0.05


# ----------------------------------------------------------------------------- validation
def _inertia(inertia) -> np.ndarray:
    J = np.asarray(inertia, dtype=float)
    if J.ndim == 0:
        J = np.full(3, float(J))
    if J.shape == (3,):
        J = np.diag(J)
    elif J.shape == (9,):
        J = J.reshape(3, 3)
    if J.shape != (3, 3):
        raise ValueError(f"Expected `inertia` to have 3 (diagonal) or 9 (full 3x3) values, "
                         f"got shape {np.shape(inertia)}")
    if not np.all(np.isfinite(J)):
        raise ValueError(f"`inertia` must be finite, got {J.tolist()}")
    scale = max(np.abs(J).max(), 1e-300)
    if np.abs(J - J.T).max() > 1e-12 * scale:
        raise ValueError(f"`inertia` must be symmetric, got {J.tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (J + J.T))
    if eig.min() <= 1e-12 * scale:
        raise ValueError(f"`inertia` must be positive definite, got eigenvalues {np.round(eig, 12).tolist()}")
    return 0.5 * (J + J.T)


def _positive3(value, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(3, float(arr[0]))
    if arr.size != 3:
        raise ValueError(f"Expected `{name}` to be a scalar or 3 values, got {arr.size}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"`{name}` must be finite and > 0, got {arr.tolist()}")
    return arr


def _unit_vector(v, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.size != 3:
        raise ValueError(f"Expected `{name}` to have shape (3,), got {np.shape(v)}")
    n = np.linalg.norm(arr)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"`{name}` must be a nonzero finite vector, got {arr.tolist()}")
    return arr / n


def _quaternion(q, name: str, normalize: bool) -> np.ndarray:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.size != 4:
        raise ValueError(f"Expected `{name}` to have 4 entries (scalar first), got {arr.size}")
    n = np.linalg.norm(arr)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"`{name}` must be a nonzero finite quaternion, got {arr.tolist()}")
    if abs(n - 1.0) > 1e-9 and not normalize:
        raise ValueError(f"`{name}` is not a unit quaternion (norm {n:.9g}); "
                         f"normalize it or pass normalize=True (--normalize)")
    return arr / n


def _target(R0, axis, angle, target_quaternion, normalize) -> np.ndarray:
    """Final attitude from (axis, angle) about a body axis or from a quaternion."""
    if target_quaternion is not None:
        if axis is not None or angle is not None:
            raise ValueError("give either `axis` and `angle` or `target_quaternion`, not both")
        return np.asarray(quat_to_matrix(_quaternion(target_quaternion, "target_quaternion", normalize)))
    if axis is None or angle is None:
        raise ValueError("give both `axis` and `angle` (radians), or `target_quaternion`")
    e = _unit_vector(axis, "axis")
    angle = float(angle)
    if not np.isfinite(angle):
        raise ValueError(f"`angle` must be finite, got {angle}")
    if abs(angle) > 2 * np.pi + 1e-12:
        raise ValueError(f"`angle` is in radians and must satisfy |angle| <= 2*pi, got {angle} "
                         f"(degrees? use numpy.deg2rad)")
    return R0 @ np.asarray(exp_so3(angle * e))


def _keep_out(keep_out) -> list[tuple[np.ndarray, np.ndarray, float]]:
    if keep_out is None:
        return []
    items = [keep_out] if (len(keep_out) == 3 and np.ndim(keep_out[2]) == 0
                           and np.size(keep_out[0]) == 3) else list(keep_out)
    cones = []
    for k, item in enumerate(items):
        try:
            b, s, alpha = item
        except (TypeError, ValueError):
            raise ValueError(f"Expected `keep_out[{k}]` to be (boresight_body, direction_inertial, "
                             f"alpha_rad), got {item!r}") from None
        alpha = float(alpha)
        if not 0.0 < alpha < np.pi:
            raise ValueError(f"`keep_out[{k}]` half-angle must be in (0, pi) radians, got {alpha}")
        cones.append((_unit_vector(b, f"keep_out[{k}] boresight"),
                      _unit_vector(s, f"keep_out[{k}] direction"), alpha))
    return cones


# ----------------------------------------------------------------------------- eigenaxis guess
def _eigenaxis_accel(J, umax, e, angle) -> float:
    """Largest angular acceleration a such that bang-bang about body axis e is admissible.

    Along the manoeuvre ``w = thetadot e``, ``u = a J e (+/-) + thetadot^2 e x (J e)`` and
    ``thetadot <= sqrt(a angle)``, hence ``a (|J e|_i + angle |e x J e|_i) <= umax_i``.
    """
    Je = J @ e
    demand = np.abs(Je) + angle * np.abs(np.cross(e, Je))
    with np.errstate(divide="ignore"):
        return float(np.min(np.where(demand > 0, umax / np.where(demand > 0, demand, 1), np.inf)))


def eigenaxis_time(inertia, umax, angle, axis) -> float:
    """Duration of the admissible bang-bang rest-to-rest eigenaxis manoeuvre.

    Parameters
    ----------
    inertia : array_like, shape (3,) or (3, 3)
    umax : float or array_like, shape (3,)
    angle : float
        Rotation angle [rad] about the body-fixed eigenaxis.
    axis : array_like, shape (3,)

    Returns
    -------
    float
        ``2 sqrt(angle / a)`` with ``a`` the largest admissible acceleration;
        ``2 sqrt(pi)`` for the Bilimoria-Wie data.
    """
    J, u, e = _inertia(inertia), _positive3(umax, "umax"), _unit_vector(axis, "axis")
    angle = abs(float(angle))
    return 2.0 * math.sqrt(angle / _eigenaxis_accel(J, u, e, angle)) if angle > 0 else 0.0


class _EigenaxisGuess:
    """Closed-form guess: detumble about the fixed body axis of ``w0``, then bang-bang eigenaxis."""

    def __init__(self, J, umax, R0, Rf, w0, perturbation=0.0, seed=0, rate_max=None):
        self.J, self.umax = J, umax
        rate_max = None if rate_max is None else np.asarray(rate_max, float)
        w0 = np.zeros(3) if w0 is None else np.asarray(w0, float)
        self.w0, self.R0 = w0, R0
        # phase 1: w = w0 (1 - t/t1) about the fixed body axis w0/|w0| (exact rotation exp(w0 t1/2))
        Jw, gyro = np.abs(J @ w0), np.abs(np.cross(w0, J @ w0))
        if np.linalg.norm(w0) > 0:
            room = umax - gyro
            t1 = np.max(np.where(room > 0, Jw / np.where(room > 0, room, 1), 2 * Jw / umax))
            self.t1 = float(max(t1, 1e-9))
        else:
            self.t1 = 0.0
        self.R1 = R0 @ np.asarray(exp_so3(0.5 * self.t1 * w0))
        # phase 2: rest-to-rest eigenaxis from R1 to Rf
        phi = np.asarray(log_so3(self.R1.T @ Rf), float).reshape(3)
        self.theta = float(np.linalg.norm(phi))
        self.e = phi / self.theta if self.theta > 1e-12 else np.array([0.0, 0.0, 1.0])
        self.a = _eigenaxis_accel(J, umax, self.e, self.theta) if self.theta > 1e-12 else 0.0
        # peak rate along e, limited by the rate bounds: bang-coast-bang if sqrt(a theta) exceeds it
        self.wpeak = math.sqrt(self.a * self.theta)
        if rate_max is not None and self.theta > 1e-12:
            with np.errstate(divide="ignore"):
                self.wpeak = min(self.wpeak, float(np.min(rate_max / np.abs(self.e))))
        self.ta = self.wpeak / self.a if self.theta > 1e-12 else 0.0    # acceleration (and braking) time
        self.tc = (self.theta - self.wpeak * self.ta) / self.wpeak if self.theta > 1e-12 else 0.0
        self.tc = max(self.tc, 0.0)                                     # coast time
        self.t2 = 2.0 * self.ta + self.tc
        self.T = self.t1 + self.t2
        self.eps = float(perturbation)
        rng = np.random.default_rng(seed)
        r = rng.standard_normal(3)
        self.r = r / np.linalg.norm(r)

    def _batch(self, t):
        """``(w (m, 3), u (m, 3), R (m, 3, 3))`` at times ``t`` (m,): :meth:`__call__` vectorised."""
        t = np.clip(t, 0.0, self.T)
        J, e, a, ta, wp = self.J, self.e, self.a, self.ta, self.wpeak
        m = t.size
        w, wdot, R = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros((m, 3, 3))
        one = t < self.t1
        if one.any():
            t1 = t[one]
            w[one] = self.w0 * (1.0 - t1 / self.t1)[:, None]
            wdot[one] = -self.w0 / self.t1
            R[one] = self.R0 @ np.asarray(exp_so3((t1 - 0.5 * t1 * t1 / self.t1)[:, None] * self.w0),
                                          float).reshape(-1, 3, 3)
        two = ~one
        if two.any():
            tau = t[two] - self.t1
            rem = np.maximum(self.t2 - tau, 0.0)
            acc, coast = tau <= ta, (tau > ta) & (tau <= ta + self.tc)
            th = np.where(acc, 0.5 * a * tau ** 2, np.where(coast, 0.5 * wp * ta + wp * (tau - ta),
                                                             self.theta - 0.5 * a * rem ** 2))
            thd = np.where(acc, a * tau, np.where(coast, wp, a * rem))
            thdd = np.where(acc, a, np.where(coast, 0.0, -a))
            w[two], wdot[two] = thd[:, None] * e, thdd[:, None] * e
            R[two] = self.R1 @ np.asarray(exp_so3(th[:, None] * e), float).reshape(-1, 3, 3)
        u = wdot @ J.T + np.cross(w, w @ J.T)
        if self.eps and self.T > 0:
            c = np.sin(math.pi * t / self.T)
            E = np.asarray(exp_so3(self.eps * c[:, None] * self.r), float).reshape(-1, 3, 3)
            rate = self.eps * math.pi / self.T * np.cos(math.pi * t / self.T)
            w = np.einsum("mji,mj->mi", E, w) + rate[:, None] * self.r
            R = R @ E
            u = u + self.eps * c[:, None] * self.umax * np.roll(self.r, 1)
        return w, np.clip(u, -self.umax, self.umax), R

    #: ``__call__`` takes arrays of times (one batched evaluation per solve)
    vectorized = True

    def __call__(self, t):
        t_arr = np.asarray(t, dtype=float)
        w, u, R = self._batch(t_arr.reshape(-1))
        return {"x": w.reshape(t_arr.shape + (3,)), "u": u.reshape(t_arr.shape + (3,)),
                "R": R.reshape(t_arr.shape + (3, 3))}


def eigenaxis_guess(problem: Problem, perturbation: Optional[float] = None, seed: int = 0) -> Callable:
    """Closed-form initial guess for a slew built by this module.

    Rest-to-rest: bang-bang rotation about the eigenaxis of ``R0^T Rf`` with the
    largest admissible acceleration (gyroscopic torque included, so the guess
    satisfies the torque bounds), bang-coast-bang when the peak rate would
    exceed ``rate_max``.  Motion-to-rest: first a detumble at a linearly
    decreasing rate about the fixed body axis of the initial rate, then the
    eigenaxis manoeuvre from the attitude reached.  Both phases are exact
    solutions of the kinematics (rotations about a fixed body axis).

    Parameters
    ----------
    problem : Problem
        Built by :func:`rest_to_rest`, :func:`motion_to_rest` or :func:`bilimoria_wie`.
    perturbation : float, optional
        Size [rad] of a smooth attitude perturbation ``exp(eps sin(pi t/T) r)``
        (zero at both ends) with a matching rate and torque perturbation.  The
        symmetric eigenaxis guess is a stationary point of the NLP and IPOPT stays
        on the (non-optimal) eigenaxis solution; a perturbation breaks the symmetry.
        Default: ``slew_data(problem).perturbation``, the builder's
        ``perturbation`` (:data:`DEFAULT_PERTURBATION` = 0.05 rad unless given;
        0.2 rad for :func:`bilimoria_wie`); 0 gives the bare eigenaxis guess.
    seed : int
        Seed of the direction ``r`` (``numpy.random.default_rng(seed)``, a fixed
        unit vector: the default guess is deterministic).

    Returns
    -------
    callable
        ``guess(t) -> dict(x=(3,), u=(3,), R=(3, 3))`` (arrays of leading shape
        ``t.shape`` for array ``t``), defined on ``[0, guess.T]`` and clamped
        outside; ``guess.T`` equals ``problem.tf_guess``.
    """
    data = slew_data(problem)
    if perturbation is None:
        perturbation = data.perturbation
    return _EigenaxisGuess(data.inertia, data.umax, data.R0, data.Rf, data.initial_rate, perturbation, seed,
                           data.rate_max)


@dataclass(frozen=True)
class SlewData:
    """What a slew builder of this module knows about its problem (``problem.data``).

    Attributes
    ----------
    inertia : ndarray, shape (3, 3)
    umax : ndarray, shape (3,)
        Torque bounds ``|u_i| <= umax_i``.
    R0, Rf : ndarray, shape (3, 3)
        Boundary attitudes (body -> inertial).
    initial_rate : ndarray, shape (3,)
    rate_max : ndarray, shape (3,), or None
        Rate bounds ``|w_i| <= rate_max_i``.
    keep_out : tuple of (ndarray (3,), ndarray (3,), float)
        Keep-out cones ``(b, s, alpha)``: ``(R b) . s <= cos(alpha)``.
    perturbation : float
        Default perturbation [rad] of :func:`eigenaxis_guess`.
    """

    inertia: np.ndarray
    umax: np.ndarray
    R0: np.ndarray
    Rf: np.ndarray
    initial_rate: np.ndarray
    rate_max: Optional[np.ndarray]
    keep_out: tuple
    perturbation: float


def slew_data(problem) -> SlewData:
    """The :class:`SlewData` of a problem built by this module (``problem.data``).

    Raises
    ------
    ValueError
        ``problem`` was not built here.
    """
    data = getattr(problem, "data", None)
    if not isinstance(data, SlewData):
        raise ValueError("Expected `problem` built by problems.slew (its `data` is not a SlewData)")
    return data


# ----------------------------------------------------------------------------- builders
def _perturbation(value) -> float:
    try:
        eps = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `perturbation` to be a number of radians, got {value!r}") from None
    if not (np.isfinite(eps) and 0.0 <= eps <= math.pi):
        raise ValueError(f"`perturbation` must be in [0, pi] rad, got {value!r}")
    return eps


def _slew(name, J, umax, R0, Rf, w0, rate_max, keep_out, tf_max, perturbation) -> Problem:
    perturbation = _perturbation(perturbation)
    if rate_max is not None:
        rate_max = _positive3(rate_max, "rate_max")
        if np.any(np.abs(w0) > rate_max):
            raise ValueError(f"`initial_rate` {w0.tolist()} violates `rate_max` {rate_max.tolist()}")
    cones = _keep_out(keep_out)
    for k, (b, s, alpha) in enumerate(cones):
        for label, R in (("initial", R0), ("final", Rf)):
            if (R @ b) @ s > math.cos(alpha) + 1e-12:
                sep = math.degrees(math.acos(np.clip((R @ b) @ s, -1, 1)))
                raise ValueError(f"`keep_out[{k}]` is violated by the {label} attitude: boresight is "
                                 f"{sep:.3f} deg from the direction, cone half-angle "
                                 f"{math.degrees(alpha):.3f} deg")
    guess = _EigenaxisGuess(J, umax, R0, Rf, w0, 0.0, rate_max=rate_max)
    T = guess.T
    if T <= 0:
        raise ValueError("the target attitude equals the initial attitude and the body is at rest: "
                         "nothing to slew")
    if tf_max is None:
        tf_max = 2.0 * T
    tf_max = float(tf_max)
    if not (np.isfinite(tf_max) and tf_max > 0):
        raise ValueError(f"`tf_max` must be finite and > 0, got {tf_max}")

    ocp = Problem(name)
    lo = None if rate_max is None else -rate_max
    w = ocp.state("w", 3, lower=lo, upper=rate_max)
    u = ocp.control("u", 3, lower=-umax, upper=umax)
    R = ocp.attitude("R", w, initial=R0, final=Rf)
    Jinv = np.linalg.inv(J)
    Jw = ca.mtimes(ca.DM(J), w)
    ocp.dynamics(w, ca.mtimes(ca.DM(Jinv), u - ca.cross(w, Jw)))
    ocp.boundary(w, initial=w0, final=np.zeros(3))
    for b, s, alpha in cones:
        ocp.path_constraint(ca.dot(ca.mtimes(R, ca.DM(b)), ca.DM(s)), upper=math.cos(alpha))
    ocp.set_time(t0=0.0, tf=None, tf_bounds=(1e-3 * T, tf_max), tf_guess=min(T, 0.9 * tf_max))
    ocp.minimize_mayer(ocp.tf)
    ocp.reference.eigenaxis_tf = T
    ocp.data = SlewData(inertia=np.array(J, float), umax=np.array(umax, float), R0=np.array(R0, float),
                        Rf=np.array(Rf, float), initial_rate=np.array(w0, float),
                        rate_max=None if rate_max is None else np.array(rate_max, float),
                        keep_out=tuple((np.array(b, float), np.array(s, float), float(a)) for b, s, a in cones),
                        perturbation=float(perturbation))
    return ocp


def rest_to_rest(inertia=(1.0, 1.0, 1.0), axis=None, angle=None, target_quaternion=None,
                 initial_quaternion=None, umax=1.0, rate_max=None, keep_out=None,
                 normalize=False, tf_max=None, perturbation=DEFAULT_PERTURBATION,
                 name="rest-to-rest") -> Problem:
    """Minimum-time rest-to-rest slew of a rigid body.

    Parameters
    ----------
    inertia : array_like, shape (3,), (9,) or (3, 3)
        Principal moments or the full symmetric positive-definite inertia [kg m^2].
    axis : array_like, shape (3,), optional
        Body-fixed rotation axis (normalised; must be nonzero).
    angle : float, optional
        Rotation angle [rad] about ``axis``, ``|angle| <= 2 pi``.
    target_quaternion : array_like, shape (4,), optional
        Final attitude (scalar first, body -> inertial) instead of ``axis``/``angle``.
    initial_quaternion : array_like, shape (4,), optional
        Initial attitude; identity by default.  ``axis``/``angle`` rotate from it.
    umax : float or array_like, shape (3,)
        Torque bounds ``|u_i| <= umax_i`` (> 0).
    rate_max : float or array_like, shape (3,), optional
        Angular-rate bounds ``|w_i| <= rate_max_i``.
    keep_out : tuple or list of tuples, optional
        ``(b, s, alpha)``: body boresight b (3,), inertial direction s (3,),
        half-angle alpha [rad]; path constraint ``(R b) . s <= cos(alpha)``.
    normalize : bool
        Normalise non-unit quaternions instead of raising.
    tf_max : float, optional
        Upper bound of the final time (default twice the eigenaxis time).
    perturbation : float
        Default perturbation [rad] of :func:`eigenaxis_guess` for this problem,
        in [0, pi]: a small deterministic symmetry-breaking rotation of the
        eigenaxis guess (:data:`DEFAULT_PERTURBATION` = 0.05 rad; see the module
        docstring); 0 leaves the guess on the eigenaxis saddle.
    name : str

    Returns
    -------
    Problem
        With ``reference.eigenaxis_tf`` and its :class:`SlewData` in ``data``.

    Raises
    ------
    ValueError
        Non-SPD inertia, ``umax <= 0``, zero axis, non-unit quaternion (unless
        ``normalize``), angle out of range, boundary attitude inside a keep-out cone.
    """
    J = _inertia(inertia)
    u = _positive3(umax, "umax")
    R0 = (np.eye(3) if initial_quaternion is None
          else np.asarray(quat_to_matrix(_quaternion(initial_quaternion, "initial_quaternion", normalize))))
    Rf = _target(R0, axis, angle, target_quaternion, normalize)
    return _slew(name, J, u, R0, Rf, np.zeros(3), rate_max, keep_out, tf_max, perturbation)


def motion_to_rest(inertia=(1.0, 1.0, 1.0), initial_rate=(0.0, 0.0, 0.0), axis=None, angle=None,
                   target_quaternion=None, initial_quaternion=None, umax=1.0, rate_max=None,
                   keep_out=None, normalize=False, tf_max=None, perturbation=DEFAULT_PERTURBATION,
                   name="motion-to-rest") -> Problem:
    """Minimum-time slew from a tumbling state (body rates ``initial_rate`` [rad/s]) to rest.

    Same parameters as :func:`rest_to_rest` plus ``initial_rate`` (3,), the body
    angular velocity at t0.  ``axis``/``angle`` or ``target_quaternion`` give the
    final attitude; ``axis=None, angle=None, target_quaternion=None`` means
    "come to rest at the initial attitude".  The default guess is perturbed by
    ``perturbation`` = :data:`DEFAULT_PERTURBATION` = 0.05 rad, as for
    :func:`rest_to_rest`.
    """
    J = _inertia(inertia)
    u = _positive3(umax, "umax")
    w0 = np.asarray(initial_rate, dtype=float).reshape(-1)
    if w0.size != 3 or not np.all(np.isfinite(w0)):
        raise ValueError(f"Expected `initial_rate` to be 3 finite values, got {np.shape(initial_rate)}")
    R0 = (np.eye(3) if initial_quaternion is None
          else np.asarray(quat_to_matrix(_quaternion(initial_quaternion, "initial_quaternion", normalize))))
    if axis is None and angle is None and target_quaternion is None:
        Rf = R0
    else:
        Rf = _target(R0, axis, angle, target_quaternion, normalize)
    return _slew(name, J, u, R0, Rf, w0, rate_max, keep_out, tf_max, perturbation)


def bilimoria_wie(axis="z", perturbation=0.2, tf_max=None) -> Problem:
    """The Bilimoria-Wie benchmark: J = I, |u_i| <= 1, rest-to-rest 180 deg about a body axis.

    Published optimum ``t_f = 3.2430`` (``reference.tf``), 8.5 % below the
    eigenaxis time ``2 sqrt(pi) = 3.5449`` (``reference.eigenaxis_tf``); accurate
    optimum :data:`BILIMORIA_WIE_TF_STAR` = 3.2430832775 (``reference.optimal_tf``).

    Parameters
    ----------
    axis : {"x", "y", "z"} or array_like, shape (3,)
        Body axis of the 180 deg rotation (a principal axis; any by symmetry).
    perturbation : float
        Default eigenaxis-guess perturbation [rad], 0.2 (the unperturbed guess
        converges to the eigenaxis solution, t_f = 2 sqrt(pi)).
    tf_max : float, optional
    """
    if isinstance(axis, str):
        try:
            axis = np.eye(3)[{"x": 0, "y": 1, "z": 2}[axis]]
        except KeyError:
            raise ValueError(f"`axis` must be 'x', 'y', 'z' or a vector, got {axis!r}") from None
    ocp = rest_to_rest(np.ones(3), axis=axis, angle=np.pi, umax=1.0, tf_max=tf_max,
                       perturbation=perturbation, name="bilimoria-wie")
    ocp.reference.update(tf=BILIMORIA_WIE_TF, optimal_tf=BILIMORIA_WIE_TF_STAR)
    return ocp


# ----------------------------------------------------------------------------- Pontryagin checks
def switching_functions(problem: Problem, costates_w) -> np.ndarray:
    """Switching functions ``sigma = J^{-T} lambda_w`` of a min-time slew.

    The Hamiltonian is affine in the torque, ``H = ... + lambda_w^T J^{-1} u``, so
    Pontryagin's principle gives ``u_i = -umax_i sign(sigma_i)``.

    Parameters
    ----------
    problem : Problem
        A slew built by this module.
    costates_w : array_like, shape (n, 3)
        Costates of the rate state ``w`` at n times.

    Returns
    -------
    ndarray, shape (n, 3)
    """
    J = slew_data(problem).inertia
    lam = np.asarray(costates_w, dtype=float)
    if lam.ndim != 2 or lam.shape[1] != 3:
        raise ValueError(f"Expected `costates_w` to have shape (n, 3), got {lam.shape}")
    return lam @ np.linalg.inv(J)  # rows: (J^{-T} lambda)^T = lambda^T J^{-1}


def catalog() -> dict[str, Callable[[], Problem]]:
    """Named slew problems with small, fast defaults (used by tests, compare and the CLI).

    Each entry stores a default guess perturbation (0.2 rad for Bilimoria-Wie,
    0.05 rad for the others), so ``eigenaxis_guess(problem)`` never starts on
    the eigenaxis saddle.

    Returns
    -------
    dict
        name -> zero-argument builder.
    """
    return {
        "bilimoria-wie": bilimoria_wie,
        "rest-to-rest-full-inertia": lambda: rest_to_rest(
            [[2.0, 0.1, 0.0], [0.1, 1.5, 0.05], [0.0, 0.05, 1.0]],
            axis=(1.0, 1.0, 0.0), angle=np.pi / 2, umax=1.0, perturbation=0.05,
            name="rest-to-rest-full-inertia"),
        "motion-to-rest": lambda: motion_to_rest(
            (1.0, 1.2, 0.8), initial_rate=(0.2, -0.1, 0.3), axis=(0.0, 1.0, 0.0),
            angle=np.pi / 3, umax=1.0, perturbation=0.05, name="motion-to-rest"),
        "rest-to-rest-rate-limited": lambda: rest_to_rest(
            np.ones(3), axis=(0.0, 0.0, 1.0), angle=np.pi / 2, umax=1.0, rate_max=0.8,
            perturbation=0.05, name="rest-to-rest-rate-limited"),
        "rest-to-rest-keep-out": lambda: rest_to_rest(
            np.ones(3), axis=(0.0, 0.0, 1.0), angle=np.pi / 2, umax=1.0,
            keep_out=((1.0, 0.0, 0.0), (np.sqrt(0.5), np.sqrt(0.5), 0.0), np.deg2rad(20.0)),
            perturbation=0.05, name="rest-to-rest-keep-out"),
    }
