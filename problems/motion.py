"""Six-degree-of-freedom rigid-body problems on SE(3), each exactly as specified.

Conventions: ``R`` maps body to reference-frame components, ``omega`` is the
inertial body rate in body axes, Euler's equations ``J omega' = tau - omega x J
omega``, quaternions scalar first.  Every builder returns a :class:`MotionCase`:
the grid-free :class:`spectraltraj.ocp.Problem` plus typed data (reference
values, length scale, path-constraint geometry) used by tests, the CLI and the
benchmark.

Problems
--------
``decoupled``
    m = 1, J = I, force in the reference frame ``|F_i| <= 1``, body torque
    ``|tau_i| <= 1``; rest to rest from ``r = 0, R = I`` to ``r = (d, 0, 0)``,
    ``R`` = 180 deg about z; minimum time.  Known answer
    ``max(2 sqrt(d), 3.2430832775)`` (translation and rotation decouple; the second
    is the Bilimoria-Wie optimum).
``body-thrust``
    m = 1, J = I, force in **body** axes ``|f_i| <= 1``, ``|tau_i| <= 1``,
    ``r' = v``, ``v' = R f / m``; rest to rest from ``r = 0`` to ``r = (10, 0, 0)``,
    ``R = I`` at both ends; minimum time (the body turns to thrust along a
    diagonal).
``docking`` / ``docking-min-time``
    Clohessy-Wiltshire relative motion in the Hill frame (x radial, y along
    track, z orbit normal), ``n = 0.0011 rad/s``, attitude relative to the
    rotating Hill frame (``frame_rate = (0, 0, n)``), m = 500 kg,
    J = diag(50, 60, 70) kg m^2, ``|f_i| <= 2 N`` (body), ``|tau_i| <= 0.2 N m``;
    from ``r = (10, -100, 5) m`` at rest, body x along +y, to ``r = (0, -2, 0)``,
    ``v = (0, 0.05, 0) m/s``, same attitude, at rest relative to the Hill frame;
    approach cone ``-y >= cos 30 deg |r|`` and line of sight
    ``(R e_x) . (-r/|r|) >= cos 20 deg`` at all times.  ``docking``: fixed
    ``tf`` (default 400 s), minimise ``int f'f + tau'tau dt``;
    ``docking-min-time``: minimise ``tf``.
``helix-tracking``
    Follow the paper's §7.1 helix motion (position and Frenet frame) in least
    squares, ``int |r - r_e|^2 + |R - R_e|_F^2 dt`` over ``[0, 3 pi]``, with the
    body twist ``(omega, v)`` as states and bounded body accelerations as
    controls, starting on the exact motion: a smooth problem whose exact
    solution is the helix itself (cost 0), so the spectral convergence of each
    SE(3) scheme can be measured against it.

Examples
--------
>>> from problems.motion import build
>>> case = build("decoupled", distance=4.0)
>>> case.reference_tf, case.problem.reference.tf, case.problem.data is case
(4.0, 4.0, True)
>>> [b.name for b in case.problem.bodies]
['body']
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import casadi as ca
import numpy as np

from problems.slew import _inertia
from spectraltraj.ocp import Problem

__all__ = ["MotionCase", "PROBLEMS", "PARAMETERS", "build", "decoupled", "body_thrust", "docking",
           "docking_min_time", "helix_tracking", "body_thrust_planar_optimum", "BILIMORIA_WIE_TF_STAR", "cone_margin_deg",
           "los_margin_deg", "rot_z"]

#: Bilimoria-Wie time-optimal 180 deg rest-to-rest slew, J = I, |u_i| <= 1 (switch-time shooting on
#: its 5-switch bang-bang structure, residual 5e-16)
BILIMORIA_WIE_TF_STAR = 3.2430832775


def rot_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` [rad] about z, (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class MotionCase:
    """A 6-DOF problem and the data needed to check its solutions.

    Attributes
    ----------
    name : str
    problem : spectraltraj.ocp.Problem
    body : str
        Name of the pose in the problem.
    params : dict
        The parameter values the case was built with.
    length_scale : float
        Length used to make position errors relative [m].
    reference_tf : float or None
        Known minimum time (``decoupled``); also ``problem.reference.tf``, and the case is
        ``problem.data``.
    cone_half_angle_deg, los_half_angle_deg : float or None
        Approach-cone and line-of-sight half angles (docking problems).
    guess : callable or None
        ``t -> dict`` initial guess for :func:`spectraltraj.ocp.solve` (None: the
        library default).
    exact : callable or None
        ``t -> (R (m, 3, 3), r (m, 3))``, the exact motion (``helix-tracking``).
    """

    name: str
    problem: Problem
    body: str = "body"
    params: dict = field(default_factory=dict)
    length_scale: float = 1.0
    reference_tf: Optional[float] = None
    cone_half_angle_deg: Optional[float] = None
    los_half_angle_deg: Optional[float] = None
    guess: Optional[Callable] = None
    exact: Optional[Callable] = None

    def __post_init__(self):
        # the problem carries what is known of it and the case it belongs to (typed records)
        self.problem.reference.tf = None if self.reference_tf is None else float(self.reference_tf)
        self.problem.data = self


def _euler(J, w, tau):
    Jw = ca.mtimes(ca.DM(J), w)
    return ca.solve(ca.DM(J), tau - ca.cross(w, Jw)) if not np.allclose(J, np.diag(np.diag(J))) \
        else (tau - ca.cross(w, Jw)) / ca.DM(np.diag(J))


def _positive(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `{name}` to be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"`{name}` must be finite and > 0, got {value!r}")
    return v


# ----------------------------------------------------------------------------- decoupled
def _number_in(value, name, lo, hi, unit=""):
    """``value`` as a float in ``[lo, hi]``, else a ValueError naming ``name``."""
    try:
        e = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `{name}` to be a number, got {value!r}") from None
    if not (math.isfinite(e) and lo <= e <= hi):
        raise ValueError(f"`{name}` must be in [{lo:g}, {hi:g}]{unit}, got {value!r}")
    return e


def _effort(value):
    return _number_in(value, "effort", 0.0, 0.1)


def decoupled(distance: float = 4.0, effort: float = 0.0) -> MotionCase:
    """Decoupled translation (reference-frame force) and rotation (Bilimoria-Wie slew).

    Parameters
    ----------
    distance : float
        Translation ``d`` along x.
    effort : float
        Weight ``e`` of ``e int (F'F + tau'tau) dt`` added to ``tf`` (default 0: minimum time as
        specified).  One of the two channels has slack (rotation for ``d > 2.63``, translation
        below), so its controls are not unique; a small weight selects the minimum-effort
        controls there without changing ``tf`` (``tf`` is set by the other channel and the cost
        increases with it), which keeps the coupled SE(3) representations from trading their
        discretisation error through the slack channel (measured, LGL 2 x 20, d = 4, e = 0:
        matrix ``tf - 4 = -1.2e-4``, quaternion metric ``-1.6e-5``).
    """
    d = _positive(distance, "distance")
    e = _effort(effort)
    if d > 1e4:
        raise ValueError(f"`distance` must be <= 1e4, got {distance!r}")
    ocp = Problem("decoupled")
    v = ocp.state("v", 3)                    # reference-frame velocity
    w = ocp.state("w", 3)                    # body rate
    F = ocp.control("F", 3, lower=-1.0, upper=1.0)
    tau = ocp.control("tau", 3, lower=-1.0, upper=1.0)
    R, r = ocp.pose("body", omega=w, velocity=lambda R, r: ca.mtimes(R.T, v),
                    initial=(np.eye(3), np.zeros(3)), final=(rot_z(math.pi), np.array([d, 0.0, 0.0])))
    ocp.dynamics(v, F)
    ocp.dynamics(w, _euler(np.eye(3), w, tau))
    for s in (v, w):
        ocp.boundary(s, initial=np.zeros(3), final=np.zeros(3))
    ref = max(2.0 * math.sqrt(d), BILIMORIA_WIE_TF_STAR)
    ocp.set_time(tf=None, tf_bounds=(0.5, 10.0 * ref), tf_guess=1.1 * ref)
    ocp.minimize_mayer(ocp.tf)
    if e:
        ocp.minimize_lagrange(e * (ca.sumsqr(F) + ca.sumsqr(tau)))
    return MotionCase("decoupled", ocp, params=dict(distance=d, effort=e), length_scale=max(d, 1.0),
                      reference_tf=ref, guess=_rest_to_rest_guess(np.zeros(3), np.array([d, 0, 0]),
                                                                  np.eye(3), rot_z(math.pi), 1.1 * ref,
                                                                  perturbation=0.05))


# ----------------------------------------------------------------------------- body thrust
def body_thrust(distance: float = 10.0, effort: float = 0.0) -> MotionCase:
    """Body-axes thrust: rotation and translation coupled through ``v' = R f / m``.

    Parameters
    ----------
    distance : float
        Translation ``d`` along x (default 10, the length scale).
    effort : float
        Weight ``e`` of ``e int (f'f + tau'tau) dt`` added to ``tf`` (default 0: minimum time as
        specified).  The pure minimum-time problem has singular arcs and a non-isolated NLP
        optimum from a generic start (LGL 8 x 12 from the default guess ended at t_f = 5.33021
        and 5.32922 by rounding alone).  Its planar reduction (rotation about the body axis
        (0, 1, 1)) is solved independently by :func:`body_thrust_planar_optimum`
        (t_f = 5.326052964635), an admissible 3-D trajectory; from it, on its junction knots, the
        3-D NLP leaves the plane at the nodes (the roll torque is singular) and reaches
        t_f = 5.3260442 (LGL 10 x 10), but with interpolated torques outside the box between the
        nodes (up to 1.14; clipped, the re-integration misses by 4.8e-3).  A small weight makes
        the controls unique and the optimum planar, but it changes t_f (measured: 5.32742 at
        e = 2e-3, 5.3266290 at 1e-3), see docs/benchmarks.md, "body-thrust".
    """
    d = _positive(distance, "distance")
    e = _effort(effort)
    if d > 1e4:
        raise ValueError(f"`distance` must be <= 1e4, got {distance!r}")
    ocp = Problem("body-thrust")
    v = ocp.state("v", 3)
    w = ocp.state("w", 3)
    f = ocp.control("f", 3, lower=-1.0, upper=1.0)
    tau = ocp.control("tau", 3, lower=-1.0, upper=1.0)
    R, r = ocp.pose("body", omega=w, velocity=lambda R, r: ca.mtimes(R.T, v),
                    initial=(np.eye(3), np.zeros(3)), final=(np.eye(3), np.array([d, 0.0, 0.0])))
    ocp.dynamics(v, ca.mtimes(R, f))
    ocp.dynamics(w, _euler(np.eye(3), w, tau))
    for s in (v, w):
        ocp.boundary(s, initial=np.zeros(3), final=np.zeros(3))
    t_axis = 2.0 * math.sqrt(d)                     # thrust along one body axis, no rotation
    ocp.set_time(tf=None, tf_bounds=(0.5, 10.0 * t_axis), tf_guess=t_axis)
    ocp.minimize_mayer(ocp.tf)
    if e:
        ocp.minimize_lagrange(e * (ca.sumsqr(f) + ca.sumsqr(tau)))
    return MotionCase("body-thrust", ocp, params=dict(distance=d, effort=e), length_scale=d,
                      guess=_rest_to_rest_guess(np.zeros(3), np.array([d, 0, 0]), np.eye(3), np.eye(3),
                                                t_axis, perturbation=0.05))


def body_thrust_planar_optimum(distance: float = 10.0, pieces: int = 16, samples: int = 4001) -> dict:
    """Pure minimum time of ``body-thrust`` restricted to rotations about the body axis (0, 1, 1).

    The reduction (R = rot(a, theta), a = (0, 1, 1)/sqrt 2, tau = (0, u, u), f = (f_1, g, -g);
    with b = a x e_x the thrust is R f = (f_1 cos theta - sqrt 2 g sin theta) e_x +
    (f_1 sin theta + sqrt 2 g cos theta) b and theta'' = sqrt 2 u) is solved by control-vector
    parametrisation on its structure, symmetric about T = t_f / 2 (f odd, u even in t - T; then
    v(t_f) = 0, theta(t_f) = theta(0), r(t_f) = 2 r(T), so only x(T) = d / 2, y(T) = 0 and
    theta'(T) = 0 are imposed): f_1 = +1 on [0, T); g = +1 then -1 (switch t_1); u = +1, -1, +1
    (switches t_2, t_3), then ``pieces`` equal pieces of free constant u in [-1, 1] on [t_4, T]
    (the singular arc theta = const and the chattering junction into it: theta is a double
    integrator in u, an order-2 singular arc).  The states are integrated exactly (theta is a
    quadratic in t on every piece; x(T), y(T) = int (T - t) R f dt by 24-point Gauss-Legendre per
    piece, an entire integrand) and the 5 + ``pieces`` parameters optimised by IPOPT (tol 1e-14).
    No collocation is involved: an independent reference for the transcriptions.  Measured at
    d = 10: t_f = 5.326053041822 / 5.326052978791 / 5.326052964813 / 5.326052964641 /
    5.326052964635 / 5.326052964633 with 1 / 2 / 4 / 8 / 16 / 32 pieces (u = 0 on the whole of
    [t_4, T], i.e. no chattering: 5.326053490406), switch times t_1 = 0.343443, t_2 = 0.889946,
    t_3 = 2.02822, t_4 = 2.3428, T = 2.663026; DOP853 (rtol 1e-13) of the piecewise-constant
    controls ends within 3e-14 of the target.  The structure was read off effort-regularised
    collocation solutions at d = 10; for other distances it is an assumption (IPOPT's verdict
    is checked, the structure is not).

    Parameters
    ----------
    distance : float
        Translation d along x (default 10).
    pieces : int
        Number of free-u pieces on [t_4, T] (>= 1).
    samples : int
        Number of uniform sample times of the returned tables (>= 2; the piece ends are added).

    Returns
    -------
    dict
        ``tf``; ``switches`` (t_1, t_2, t_3, t_4, T); ``knots``: the 9 interior arc junctions
        t_1 .. t_4, T and their mirror images t_f - t_i as fractions of t_f, shape (9,);
        ``planar``: dict ``t`` (m,), ``x`` (m, 6) = (x, y, v_x, v_y, theta, theta' / sqrt 2),
        ``u`` (m, 3) = (f_1, g, u); ``guess``: the same trajectory as a guess of the 3-D
        problem (``t``, ``tf``, ``x`` (m, 6) = (v, omega), ``u`` (m, 6) = (f, tau),
        ``body`` = (R (m, 3, 3), r (m, 3))); ``final_error``: the largest deviation of the
        re-integrated final planar state from (d, 0, 0, 0, 0, 0).

    Raises
    ------
    ValueError
        Bad ``distance`` / ``pieces`` / ``samples``.
    RuntimeError
        IPOPT did not solve the parametrised problem.
    """
    from scipy.integrate import solve_ivp
    d = _positive(distance, "distance")
    for name, v, lo in (("pieces", pieces, 1), ("samples", samples, 2)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"Expected `{name}` to be an int >= {lo}, got {v!r}")
    K, s2 = int(pieces), math.sqrt(2.0)
    xg, wg = np.polynomial.legendre.leggauss(24)

    def arcs(t1, t2, t3, t4, T, uk):
        """Half-horizon pieces (start, end, f_1, g, u)."""
        h = (T - t4) / K
        return ([(0.0, t1, 1.0, 1.0, 1.0), (t1, t2, 1.0, -1.0, 1.0), (t2, t3, 1.0, -1.0, -1.0),
                 (t3, t4, 1.0, -1.0, 1.0)] + [(t4 + k * h, t4 + (k + 1) * h, 1.0, -1.0, uk[k]) for k in range(K)])

    p = ca.SX.sym("p", 5 + K)
    T = p[4]
    th, s, X, Y = 0.0, 0.0, 0.0, 0.0
    for a, b, f1, g, u in arcs(*[p[i] for i in range(5)], [p[5 + k] for k in range(K)]):
        h = b - a
        dt = 0.5 * h * (xg + 1.0)
        for k in range(xg.size):
            tk = th + s2 * (s * dt[k] + 0.5 * u * dt[k] ** 2)
            w = 0.5 * h * wg[k] * (T - a - dt[k])
            X += w * (f1 * ca.cos(tk) - s2 * g * ca.sin(tk))
            Y += w * (f1 * ca.sin(tk) + s2 * g * ca.cos(tk))
        th, s = th + s2 * (s * h + 0.5 * u * h ** 2), s + u * h
    g_ = ca.vertcat(X - d / 2, Y, s, p[1] - p[0], p[2] - p[1], p[3] - p[2], T - p[3])
    nlp = ca.nlpsol("body_thrust_planar", "ipopt", dict(x=p, f=2 * T, g=g_),
                    {"ipopt.tol": 1e-14, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                     "ipopt.max_iter": 3000})
    sc = math.sqrt(d / 10.0)                        # the d = 10 switch times, scaled as sqrt(d)
    r = nlp(x0=np.r_[sc * np.array([0.3434, 0.88995, 2.02822, 2.3428, 2.66303]), np.zeros(K)],
            lbx=np.r_[np.zeros(5), -np.ones(K)], ubx=np.r_[np.full(5, np.inf), np.ones(K)],
            lbg=np.zeros(7), ubg=np.r_[np.zeros(3), np.full(4, np.inf)])
    status = nlp.stats()["return_status"]
    if status != "Solve_Succeeded":
        raise RuntimeError(f"the planar body-thrust parametrisation did not converge ({status})")
    x = np.asarray(r["x"], float).ravel()
    t1, t2, t3, t4, T = (float(v) for v in x[:5])
    tf = 2.0 * T
    half = arcs(t1, t2, t3, t4, T, x[5:])
    full = half + [(tf - b, tf - a, -f1, -g, u) for a, b, f1, g, u in reversed(half)]

    def rhs(t, z, f1, g, u):
        return [z[2], z[3], f1 * math.cos(z[4]) - s2 * g * math.sin(z[4]),
                f1 * math.sin(z[4]) + s2 * g * math.cos(z[4]), s2 * z[5], u]

    grid = np.linspace(0.0, tf, int(samples))
    z, ts, Zs, Us = np.zeros(6), [], [], []
    for a, b, f1, g, u in full:
        tt = np.r_[a, grid[(grid > a) & (grid < b)], b]
        o = solve_ivp(rhs, (a, b), z, args=(f1, g, u), method="DOP853", rtol=1e-13, atol=1e-13, t_eval=tt)
        ts.append(tt)
        Zs.append(o.y.T)
        Us.append(np.tile([f1, g, u], (tt.size, 1)))
        z = o.y[:, -1]
    t, Z, U = np.concatenate(ts), np.concatenate(Zs), np.concatenate(Us)
    ax = np.array([0.0, 1.0, 1.0]) / s2
    bx = np.cross(ax, [1.0, 0.0, 0.0])
    A = np.array([[0.0, -ax[2], ax[1]], [ax[2], 0.0, -ax[0]], [-ax[1], ax[0], 0.0]])
    R = (np.eye(3) + np.sin(Z[:, 4])[:, None, None] * A + (1.0 - np.cos(Z[:, 4]))[:, None, None] * (A @ A))
    ex = np.array([1.0, 0.0, 0.0])
    guess = dict(t=t, tf=tf, x=np.column_stack([Z[:, 2:3] * ex + Z[:, 3:4] * bx, (s2 * Z[:, 5])[:, None] * ax]),
                 u=np.column_stack([U[:, 0], U[:, 1], -U[:, 1], np.zeros(t.size), U[:, 2], U[:, 2]]),
                 body=(R, Z[:, 0:1] * ex + Z[:, 1:2] * bx))
    return dict(tf=tf, switches=(t1, t2, t3, t4, T),
                knots=np.array([t1, t2, t3, t4, T, tf - t4, tf - t3, tf - t2, tf - t1]) / tf,
                planar=dict(t=t, x=Z, u=U), guess=guess,
                final_error=float(np.max(np.abs(z - np.array([d, 0.0, 0.0, 0.0, 0.0, 0.0])))))


def _rest_to_rest_guess(r0, rf, R0, Rf, tf, perturbation=0.0):
    """Bang-bang-like translation profile along the straight line, geodesic attitude, a small
    deterministic perturbation of the rates (breaks the symmetric saddle)."""
    from spectraltraj.kinematics import exp_so3, log_so3
    phi = np.asarray(log_so3(R0.T @ Rf), float).reshape(3)
    dr = np.asarray(rf, float) - np.asarray(r0, float)
    pert = perturbation * np.array([0.3, -0.2, 0.1])

    def fun(t):
        s = min(max(t / tf, 0.0), 1.0)
        sm = 3 * s ** 2 - 2 * s ** 3
        dsm = (6 * s - 6 * s ** 2) / tf
        R = R0 @ np.asarray(exp_so3(sm * phi), float).reshape(3, 3)
        wv = dsm * phi + pert * math.sin(math.pi * s)
        x = np.concatenate([dsm * dr, wv])
        return dict(x=x, R=R, r=np.asarray(r0) + sm * dr, body=(R, np.asarray(r0) + sm * dr))
    return fun


# ----------------------------------------------------------------------------- docking
_N_ORBIT = 0.0011


def _docking(name, tf, min_time, n=_N_ORBIT, mass=500.0, inertia=(50.0, 60.0, 70.0), fmax=2.0, taumax=0.2,
             cone_deg=30.0, los_deg=20.0, r0=(10.0, -100.0, 5.0), rf=(0.0, -2.0, 0.0),
             vf=(0.0, 0.05, 0.0), los_backoff_deg=0.0) -> MotionCase:
    n = float(n)
    if not math.isfinite(n) or n < 0:
        raise ValueError(f"`n` must be finite and >= 0, got {n!r}")
    m = _positive(mass, "mass")
    J = _inertia(inertia)
    fmax = _positive(fmax, "fmax")
    taumax = _positive(taumax, "taumax")
    r0, rf, vf = (np.asarray(a, float).reshape(3) for a in (r0, rf, vf))
    b = _number_in(los_backoff_deg, "los_backoff_deg", 0.0, 5.0, " deg")
    # the NLP's line of sight is tightened by the back-off; the margins are measured against los_deg
    ca_c, cl_c = math.cos(math.radians(cone_deg)), math.cos(math.radians(los_deg - b))
    for nm, rr in (("start", r0), ("end", rf)):
        if cone_margin_deg(rr[None], cone_deg)[0] < 0:
            raise ValueError(f"the {nm} position {rr.tolist()} is outside the {cone_deg:g} deg approach cone")
    Rb = rot_z(math.pi / 2)                         # body x along Hill +y
    if los_margin_deg(Rb[None], r0[None], los_deg - b)[0] < 0:
        raise ValueError(f"the start attitude does not see the target within {los_deg - b:g} deg")
    ocp = Problem(name)
    vH = ocp.state("v", 3)                          # Hill-frame velocity r'
    w = ocp.state("w", 3)                           # inertial body rate, body axes
    f = ocp.control("f", 3, lower=-fmax, upper=fmax)
    tau = ocp.control("tau", 3, lower=-taumax, upper=taumax)
    wH = np.array([0.0, 0.0, n])
    R, r = ocp.pose("chaser", omega=w, velocity=lambda R, r: ca.mtimes(R.T, vH),
                    initial=(Rb, r0), final=(Rb, rf), frame_rate=wH)
    acc = ca.mtimes(R, f) / m
    x, y, z = r[0], r[1], r[2]
    cw = ca.vertcat(3 * n ** 2 * x + 2 * n * vH[1], -2 * n * vH[0], -n ** 2 * z)
    ocp.dynamics(vH, cw + acc)
    ocp.dynamics(w, _euler(J, w, tau))
    w_rest = Rb.T @ wH                              # at rest relative to the Hill frame
    ocp.boundary(vH, initial=np.zeros(3), final=vf)
    ocp.boundary(w, initial=w_rest, final=w_rest)
    # approach cone, smooth form: -y >= 0 and y^2 >= cos^2 |r|^2
    ocp.path_constraint(-y, lower=0.0)
    ocp.path_constraint(y ** 2 - ca_c ** 2 * ca.sumsqr(r), lower=0.0)
    # line of sight: (R e_x) . (-r) >= cos(los) |r|
    ex = R[:, 0]
    ocp.path_constraint(-ca.dot(ex, r) - cl_c * ca.sqrt(ca.sumsqr(r) + 1e-12), lower=0.0)
    L = float(np.linalg.norm(r0 - rf))
    if min_time:
        t_guess = 2.0 * math.sqrt(L * m / fmax)
        ocp.set_time(tf=None, tf_bounds=(10.0, 20.0 * t_guess), tf_guess=t_guess)
        ocp.minimize_mayer(ocp.tf)
        T = t_guess
    else:
        T = _positive(tf, "tf")
        ocp.set_time(tf=T)
        ocp.minimize_lagrange(ca.sumsqr(f) + ca.sumsqr(tau))

    def guess(t):
        s = min(max(t / T, 0.0), 1.0)
        sm = 3 * s ** 2 - 2 * s ** 3
        dsm = (6 * s - 6 * s ** 2) / T
        rr = r0 + sm * (rf - r0)
        vv = dsm * (rf - r0) + s * vf
        return dict(x=np.concatenate([vv, w_rest]), chaser=(Rb, rr), R=Rb, r=rr)
    params = dict(tf=None if min_time else T, n=n, mass=m)
    if min_time:
        params["los_backoff_deg"] = b
    return MotionCase(name, ocp, body="chaser", params=params,
                      length_scale=L, cone_half_angle_deg=cone_deg, los_half_angle_deg=los_deg, guess=guess)


def docking(tf: float = 400.0) -> MotionCase:
    """Fixed-time (``tf`` s) minimum-effort docking in the Hill frame."""
    tf = _positive(tf, "tf")
    if not 50.0 <= tf <= 1e5:
        raise ValueError(f"`tf` must be in [50, 1e5] s (the thrust bound makes shorter times infeasible), got {tf}")
    return _docking("docking", tf, False)


def docking_min_time(los_backoff_deg: float = 0.0) -> MotionCase:
    """Minimum-time docking in the Hill frame.

    Parameters
    ----------
    los_backoff_deg : float
        Design margin ``b`` in [0, 5] deg: the NLP imposes the line of sight with the half angle
        ``20 - b`` deg, the margins (``los_half_angle_deg``, the CLI's re-check) are measured
        against 20 deg (default 0: the problem as specified).  The minimum-time optimum rides
        the line of sight, and a discrete solution touches the bound only at its constraint
        points, dipping between them (measured in docs/benchmarks.md): a back-off larger than
        those dips gives a trajectory that keeps the specified constraint at all times, at a
        small cost in ``tf``.
    """
    return _docking("docking-min-time", None, True, los_backoff_deg=los_backoff_deg)


def cone_margin_deg(r, half_angle_deg: float = 30.0) -> np.ndarray:
    """Approach-cone margin: half angle minus the angle between ``r`` (m, 3) and -y, degrees."""
    r = np.asarray(r, float).reshape(-1, 3)
    c = -r[:, 1] / np.maximum(np.linalg.norm(r, axis=1), 1e-300)
    return half_angle_deg - np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def los_margin_deg(R, r, half_angle_deg: float = 20.0) -> np.ndarray:
    """Line-of-sight margin: half angle minus the angle between body x and -r, degrees."""
    R = np.asarray(R, float).reshape(-1, 3, 3)
    r = np.asarray(r, float).reshape(-1, 3)
    ex = R[:, :, 0]
    c = -np.einsum("ni,ni->n", ex, r) / np.maximum(np.linalg.norm(r, axis=1), 1e-300)
    return half_angle_deg - np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


# ----------------------------------------------------------------------------- helix tracking
def _helix_sym(t, T):
    """Exact helix position and Frenet frame of the paper's §7.1 as CasADi expressions of ``t``."""
    u = 2 * t / T - 1
    b = 11 / T
    rho = 1 + u ** 2 / 3 + (1 - ca.cos(b * t)) / 5
    rho1 = (4 / (3 * T)) * u + (b / 5) * ca.sin(b * t)
    rho2 = 8 / (3 * T ** 2) + (b ** 2 / 5) * ca.cos(b * t)
    a = 7 * t / T
    h = 2 * t + (2 / 11) * t ** 2 / T + t * ca.sin(a) / 7
    h1 = 2 + (4 / 11) * t / T + ca.sin(a) / 7 + (t / T) * ca.cos(a)
    h2 = 4 / (11 * T) + (2 / T) * ca.cos(a) - 7 * t / T ** 2 * ca.sin(a)
    c, s = ca.cos(t), ca.sin(t)
    r0 = ca.vertcat(rho * c, rho * s, h)
    r1 = ca.vertcat(rho1 * c - rho * s, rho1 * s + rho * c, h1)
    r2 = ca.vertcat(rho2 * c - 2 * rho1 * s - rho * c, rho2 * s + 2 * rho1 * c - rho * s, h2)
    tv = r1 / ca.norm_2(r1)
    bv = ca.cross(r1, r2)
    bn = bv / ca.norm_2(bv)
    nv = ca.cross(bn, tv)
    return r0, ca.horzcat(tv, nv, bn)


def helix_tracking(amax: float = 50.0) -> MotionCase:
    """Least-squares tracking of the paper's helix motion with bounded body accelerations."""
    from problems.paper_cases import Helix
    amax = _positive(amax, "amax")
    hx = Helix()
    T = float(hx.T)
    ocp = Problem("helix-tracking")
    w = ocp.state("w", 3)
    v = ocp.state("v", 3)
    a = ocp.control("a", 6, lower=-amax, upper=amax)
    R0 = hx.rotation(np.array([0.0]))[0]
    rr0 = hx.position(np.array([0.0]))[0]
    R, r = ocp.pose("body", omega=w, velocity=v, initial=(R0, rr0))
    ocp.dynamics(w, a[0:3])
    ocp.dynamics(v, a[3:6])
    ocp.boundary(w, initial=hx.angular_velocity(np.array([0.0]))[0])
    ocp.boundary(v, initial=hx.velocity(np.array([0.0]))[0])
    re, Re = _helix_sym(ocp.t, T)
    ocp.minimize_lagrange(ca.sumsqr(r - re) + ca.sumsqr(R - Re))
    ocp.set_time(tf=T)

    def guess(t):
        tt = np.array([float(t)])
        Rg, rg = hx.rotation(tt)[0], hx.position(tt)[0]
        return dict(x=np.concatenate([hx.angular_velocity(tt)[0], hx.velocity(tt)[0]]), body=(Rg, rg),
                    R=Rg, r=rg)

    def exact(t):
        t = np.atleast_1d(np.asarray(t, float))
        return hx.rotation(t), hx.position(t)
    return MotionCase("helix-tracking", ocp, params=dict(amax=amax), length_scale=1.0, guess=guess, exact=exact)


# ----------------------------------------------------------------------------- registry
PROBLEMS = {
    "decoupled": decoupled,
    "body-thrust": body_thrust,
    "docking": docking,
    "docking-min-time": docking_min_time,
    "helix-tracking": helix_tracking,
}

#: parameters each problem accepts (name -> default)
PARAMETERS = {
    "decoupled": {"distance": 4.0, "effort": 0.0},
    "body-thrust": {"distance": 10.0, "effort": 0.0},
    "docking": {"tf": 400.0},
    "docking-min-time": {"los_backoff_deg": 0.0},
    "helix-tracking": {"amax": 50.0},
}


def build(name: str, **params) -> MotionCase:
    """Build the problem ``name`` of :data:`PROBLEMS` with keyword parameters (validated)."""
    if name not in PROBLEMS:
        raise ValueError(f"unknown problem {name!r}; valid: {', '.join(PROBLEMS)}")
    unknown = sorted(set(params) - set(PARAMETERS[name]))
    if unknown:
        valid = ", ".join(PARAMETERS[name]) or "none"
        raise ValueError(f"unknown parameter {unknown[0]!r} for problem {name!r}; valid: {valid}")
    return PROBLEMS[name](**params)
