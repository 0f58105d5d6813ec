"""Periodic problems for harmonic balance (:mod:`spectraltraj.periodic`).

Every builder returns a grid-free :class:`spectraltraj.ocp.Problem` with
``problem.periodic = True`` and a ``problem.orbit`` (:class:`spectraltraj.ocp.OrbitSetup`) holding

* ``param_values`` : fixed values of the declared problem parameters (the
  others, e.g. the unfolding parameter of the CR3BP, are unknowns);
* ``guess_state`` : callable ``t -> (len(t), nx)`` initial guess, and
  ``period_guess``; ``guess_attitude`` (``t -> (len(t), 3, 3)``) for attitude problems;
* ``problem.reference`` (:class:`spectraltraj.ocp.Reference`): literature / closed-form
  reference values (and ``problem.constants``, the model's fixed constants);
* ``no_orbit`` : a reason string when the parameters admit no periodic orbit;
* ``default_points`` : a grid size that resolves the orbit to ~1e-10;
* ``homotopy`` : ``(parameter, value)`` from which the orbit can be continued when a direct
  solve from the guess fails (the circular orbit, the neighbourhood of L1).

Builders
--------
``vanderpol(mu)``, ``duffing(zeta, kappa, gamma, P, Omega, branch)``,
``cr3bp_lyapunov(mu, jacobi, libration, spatial)``, ``cr3bp_halo(mu, libration, family, jacobi,
period, sundman)`` (:mod:`problems.cr3bp`), ``torque_free(inertia, omega0)``,
``gravity_gradient(e, inertia)``; ``PROBLEMS`` maps the command-line names to them.
Independent shooting references: :func:`shoot_autonomous`, :func:`shoot_forced`,
:func:`shoot_lyapunov`, and for the CR3BP :func:`shoot_halo`, :func:`shoot_halo_family`,
:func:`lyapunov_halo_bifurcation`.
"""
from __future__ import annotations

import numpy as np
import casadi as ca
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from spectraltraj.ocp import Problem

__all__ = ["vanderpol", "duffing", "cr3bp_lyapunov", "cr3bp_halo", "torque_free", "gravity_gradient", "PROBLEMS",
           "duffing_hb1_amplitudes", "cr3bp_l1", "cr3bp_libration", "jacobi_constant", "torque_free_period",
           "shoot_autonomous", "shoot_forced", "shoot_lyapunov", "shoot_halo", "shoot_halo_family",
           "lyapunov_halo_bifurcation", "halo_orbit", "stability_indices", "EARTH_MOON_MU"]

VDP_MU1_PERIOD = 6.66328685932313
VDP_MU1_MAX_X = 2.00861986087484


def _rhs_numeric(problem: Problem, p=None):
    """numpy right-hand side ``f(t, x)`` of a problem without attitude (for references/guesses)."""
    f = problem.functions().f
    pv = _param_vector(problem) if p is None else np.asarray(p, float)
    return lambda t, x: np.asarray(f(x, np.zeros(problem.nu), pv, t, np.zeros(9))).ravel()


def _param_vector(problem: Problem) -> np.ndarray:
    vals = problem.orbit.param_values
    out = problem.p_guess.copy()
    for v in problem.parameters:
        if v.name in vals:
            out[v.slice] = vals[v.name]
    return out


def _simulated_guess(rhs, x0, section, period_hint, transient_periods=0.0, rtol=1e-6):
    """Guess by simulation: integrate (after an optional transient) until the first
    upward crossing of ``x[section] = x0[section]``; returns (period, dense callable)."""
    x0 = np.asarray(x0, float)
    if transient_periods > 0:
        x0 = solve_ivp(rhs, (0, transient_periods * period_hint), x0, rtol=rtol, atol=1e-9).y[:, -1]
    val = x0[section]
    d0 = rhs(0.0, x0)[section]

    def ev(t, x):
        return x[section] - val
    ev.direction = 1.0 if d0 >= 0 else -1.0
    sol = solve_ivp(rhs, (0, 4 * period_hint), x0, rtol=rtol, atol=1e-9, events=ev, dense_output=True)
    ts = [t for t in sol.t_events[0] if t > 1e-3 * period_hint]
    T = ts[0] if ts else period_hint
    return T, (lambda t: sol.sol(np.asarray(t, float)).T)


# ---------------------------------------------------------------------------- Van der Pol
def vanderpol(mu: float = 1.0) -> Problem:
    """Van der Pol limit cycle ``x'' - mu (1 - x^2) x' + x = 0`` (unknown period).

    Reference (mu = 1): period 6.66328685932313, max x 2.00861986087484.
    """
    mu = float(mu)
    if not mu > 0:
        raise ValueError(f"Expected `mu` > 0 for the Van der Pol limit cycle, got {mu}")
    pr = Problem("vanderpol")
    x = pr.state("x")
    v = pr.state("v")
    m = pr.parameter("mu", guess=mu)
    pr.dynamics(x, v)
    pr.dynamics(v, m * (1 - x ** 2) * v - x)
    T0 = 2 * np.pi * (1 + mu ** 2 / 16) if mu < 2 else (3 - 2 * np.log(2)) * mu + 7.014 * mu ** (-1 / 3)
    pr.set_time(tf=None, tf_bounds=(0.5 * T0, 2.0 * T0), tf_guess=T0)
    pr.periodic = True
    pr.orbit.update(param_values={"mu": mu})
    if mu == 1.0:
        pr.reference.update(period=VDP_MU1_PERIOD, amplitude=VDP_MU1_MAX_X)
    if mu <= 2.0:
        w = 2 * np.pi / T0
        pr.orbit.guess_state = lambda t: np.stack([2 * np.cos(w * np.asarray(t)),
                                                   -2 * w * np.sin(w * np.asarray(t))], -1)
        pr.orbit.period_guess = T0
    else:  # relaxation oscillation: a loose simulation of the attracting cycle
        rhs = _rhs_numeric(pr)
        T, g = _simulated_guess(rhs, [2.0, 0.0], 1, T0, transient_periods=1.0, rtol=1e-5)
        pr.orbit.guess_state, pr.orbit.period_guess = g, T
    pr.tf_guess = pr.orbit.period_guess
    pr.orbit.amplitude_state = 0
    pr.orbit.default_points = 61 if mu <= 2 else int(2 * round(25 * mu ** 0.75) + 1)
    return pr


# ---------------------------------------------------------------------------- Duffing
def duffing_hb1_amplitudes(zeta, kappa, gamma, P, Omega) -> np.ndarray:
    """One-harmonic balance amplitudes ``a`` (ascending) of the Duffing forced response:
    ``[(kappa - Omega^2 + 3 gamma a^2 / 4)^2 + (zeta Omega)^2] a^2 = P^2``."""
    c = kappa - Omega ** 2
    k = 0.75 * gamma
    # in s = a^2:  k^2 s^3 + 2 c k s^2 + (c^2 + (zeta Omega)^2) s - P^2 = 0
    roots = np.roots([k ** 2, 2 * c * k, c ** 2 + (zeta * Omega) ** 2, -P ** 2])
    s = np.sort(roots[(np.abs(roots.imag) < 1e-9 * (1 + np.abs(roots.real))) & (roots.real > 0)].real)
    return np.sqrt(s)


def duffing(zeta: float = 0.05, kappa: float = 1.0, gamma: float = 0.1, P: float = 0.18,
            Omega: float = 1.2, branch: str = "upper") -> Problem:
    """Forced Duffing oscillator ``q'' + zeta q' + kappa q + gamma q^3 = P cos(Omega t)``.

    The forcing frequency ``Omega`` is a problem parameter; the period is tied to it by
    the event ``tf * Omega = 2 pi`` (so that it can be continued).  ``branch`` picks the
    one-harmonic guess: ``"upper"``, ``"middle"`` (unstable) or ``"lower"``.
    """
    vals = dict(zeta=float(zeta), kappa=float(kappa), gamma=float(gamma), P=float(P), Omega=float(Omega))
    if not vals["Omega"] > 0:
        raise ValueError(f"Expected `Omega` > 0, got {Omega}")
    if branch not in ("upper", "middle", "lower"):
        raise ValueError(f"Expected `branch` in ('upper', 'middle', 'lower'), got {branch!r}")
    pr = Problem("duffing")
    q = pr.state("q")
    v = pr.state("v")
    W = pr.parameter("Omega", lower=1e-3, guess=vals["Omega"])
    pr.dynamics(q, v)
    pr.dynamics(v, vals["P"] * ca.cos(W * pr.t) - vals["zeta"] * v - vals["kappa"] * q - vals["gamma"] * q ** 3)
    T0 = 2 * np.pi / vals["Omega"]
    pr.set_time(tf=None, tf_bounds=(1e-3, 1e4), tf_guess=T0)
    pr.event_constraint(pr.tf * W - 2 * np.pi)
    pr.periodic = True
    amps = duffing_hb1_amplitudes(**vals)
    a = {"upper": amps[-1], "lower": amps[0], "middle": amps[len(amps) // 2]}[branch]
    if branch == "middle" and len(amps) < 3:
        pr.orbit.no_orbit = f"no unstable (middle) branch at Omega = {Omega}: a single response"
    Om = vals["Omega"]
    phi = np.arctan2(vals["zeta"] * Om, vals["kappa"] - Om ** 2 + 0.75 * vals["gamma"] * a ** 2)
    pr.constants = {k: vals[k] for k in ("zeta", "kappa", "gamma", "P")}
    pr.reference.values["hb1_amplitudes"] = amps.tolist()
    pr.orbit.update(param_values={"Omega": Om}, period_guess=T0, amplitude_state=0, default_points=21,
                    guess_state=lambda t: np.stack([a * np.cos(Om * np.asarray(t) - phi),
                                                    -a * Om * np.sin(Om * np.asarray(t) - phi)], -1))
    return pr


# ---------------------------------------------------------------------------- CR3BP
# (planar and spatial Lyapunov, halo and NRHO problems and their shooting references live in
# problems/cr3bp.py; re-exported here)
from problems.cr3bp import (EARTH_MOON_MU, _cr3bp_potential, cr3bp_halo, cr3bp_l1,  # noqa: E402,F401
                            cr3bp_libration, cr3bp_lyapunov, halo_orbit, jacobi_constant,
                            lyapunov_halo_bifurcation, shoot_halo, shoot_halo_family, stability_indices)


# ---------------------------------------------------------------------------- rigid bodies
def torque_free_period(inertia, omega0) -> float:
    """Closed-form period of the body rates of a torque-free asymmetric rigid body.

    With ``I1 < I2 < I3`` (any order accepted, sorted internally), energy ``2E = sum I w^2``
    and momentum ``H^2 = sum I^2 w^2``: for ``H^2 > 2E I2`` (rotation about the major axis)
    ``T = 4 K(k) / sqrt((I3 - I2)(H^2 - 2E I1) / (I1 I2 I3))``,
    ``k^2 = (I2 - I1)(2E I3 - H^2) / ((I3 - I2)(H^2 - 2E I1))``, and with I1, I3 swapped
    for ``H^2 < 2E I2``; ``K`` is :func:`scipy.special.ellipk` (argument m = k^2).
    """
    from scipy.special import ellipk
    I = np.asarray(inertia, float)
    w = np.asarray(omega0, float)
    E2 = float(np.sum(I * w ** 2))
    H2 = float(np.sum((I * w) ** 2))
    I1, I2, I3 = np.sort(I)
    if H2 < E2 * I2:
        I1, I3 = I3, I1
    m = (I2 - I1) * (E2 * I3 - H2) / ((I3 - I2) * (H2 - E2 * I1))
    lam = np.sqrt((I3 - I2) * (H2 - E2 * I1) / (I1 * I2 * I3))
    return float(4 * ellipk(m) / lam)


def _euler(I, w):
    return ca.vertcat(*[((I[(i + 1) % 3] - I[(i + 2) % 3]) * w[(i + 1) % 3] * w[(i + 2) % 3]) / I[i]
                        for i in range(3)])


def _integrate_attitude(wfun, T, R0=np.eye(3), rtol=1e-10):
    from spectraltraj.kinematics import skew
    rhs = lambda t, y: (y.reshape(3, 3) @ skew(wfun(t))).ravel()
    sol = solve_ivp(rhs, (0, T), np.asarray(R0, float).ravel(), method="DOP853", rtol=rtol, atol=rtol,
                    dense_output=True)
    return lambda t: sol.sol(np.asarray(t, float)).T.reshape(-1, 3, 3)


def torque_free(inertia=(1.0, 2.0, 3.0), omega0=(1.0, 0.1, 0.5), attitude: bool = True) -> Problem:
    """Torque-free asymmetric rigid body: periodic body rates, and (``attitude=True``) the
    attitude ``R(t) = exp(nu t skew(a)) Q(t)`` with periodic ``Q`` about the fixed inertial
    momentum direction ``a`` (``orbit.attitude_axis``), ``R(0) = I``.

    The initial body rate ``omega0`` is imposed (``boundary(initial=omega0)``), which fixes the
    phase and the two integrals (energy, momentum); the degeneracy this creates is removed by
    two unfolding parameters ``lam`` (``w' = f(w) + lam_0 J w + lam_1 J^2 w``, gradients of the
    integrals; ``lam = 0`` on every periodic orbit).  The period is compared with
    :func:`torque_free_period`.
    """
    I = np.asarray(inertia, float).reshape(-1)
    w0 = np.asarray(omega0, float).reshape(-1)
    if I.shape != (3,) or np.any(I <= 0):
        raise ValueError(f"Expected `inertia` to be 3 positive values, got {inertia}")
    if w0.shape != (3,) or not np.all(np.isfinite(w0)):
        raise ValueError(f"Expected `omega0` to be 3 finite values, got {omega0}")
    if not np.any(w0 != 0.0):
        raise ValueError("`omega0` must be non-zero: a body at rest has no periodic motion (got 0, 0, 0)")
    pr = Problem("torque-free")
    w = pr.state("omega", 3)
    lam = pr.parameter("lam", 2, guess=[0.0, 0.0])
    Iw = ca.vertcat(*[I[i] * w[i] for i in range(3)])
    pr.dynamics(w, _euler(I, w) + lam[0] * Iw + lam[1] * ca.vertcat(*[I[i] * Iw[i] for i in range(3)]))
    pr.boundary(w, initial=w0)
    pr.periodic = True
    E2, H2 = float(np.sum(I * w0 ** 2)), float(np.sum((I * w0) ** 2))
    srt = np.sort(I)
    if len(set(I.tolist())) < 3 or np.isclose(H2, E2 * srt[1], rtol=1e-9) or np.sum(np.abs(w0) > 0) < 2:
        pr.orbit.no_orbit = ("no isolated periodic body-rate orbit: axisymmetric body, separatrix "
                             "or pure spin (constant rates)")
        T = 2 * np.pi
    else:
        T = torque_free_period(I, w0)
    pr.reference.period = T if pr.orbit.no_orbit is None else None
    rhs = _rhs_numeric(pr)
    # the closed form is the reference; the guess comes from a loose simulation (first return
    # of the most varying rate component to its initial value)
    hint = 2 * np.pi / max(np.linalg.norm(w0), 1e-12)
    sec = int(np.argmax(np.abs(np.asarray(rhs(0.0, w0)))))
    T0, gs = _simulated_guess(rhs, w0, sec, 10 * hint, rtol=1e-6)
    pr.orbit.update(guess_state=gs, period_guess=T0, amplitude_state=0, default_points=51)
    pr.set_time(tf=None, tf_bounds=(0.2 * T0, 5 * T0), tf_guess=T0)
    if attitude:
        pr.attitude("R", w, initial=np.eye(3))
        h = I * w0
        pr.orbit.attitude_axis = h / np.linalg.norm(h)
        pr.orbit.guess_attitude = _integrate_attitude(gs, 1.01 * T0, rtol=1e-6)
    return pr


def gravity_gradient(e: float = 0.0, inertia=(1.0, 1.6, 2.0)) -> Problem:
    """Rigid satellite in the gravity-gradient field of an elliptic orbit (eccentricity ``e``),
    written in the true anomaly ``t = nu`` (period 2 pi): attitude R and body rates ``w``
    (rad per unit true anomaly),

    ``w' = J^-1 (-w x J w + 3/(1 + e cos t) r x J r) + 2 e sin t / (1 + e cos t) w``,
    ``r = R^T (cos t, sin t, 0)`` (the radial unit vector in body axes).

    At ``e = 0`` the Earth-pointing motion ``R = Rz(t)``, ``w = (0, 0, 1)`` is an exact periodic
    solution; it turns one full revolution per period, so ``q(2 pi) = -q(0)``.  The eccentricity
    is a problem parameter (continuation from the circular orbit).  ``inertia`` = (radial,
    along-track, orbit normal) in the Lagrange-stable ordering ``C > B > A`` by default.
    """
    J = np.asarray(inertia, float).reshape(-1)
    if J.shape != (3,) or np.any(J <= 0):
        raise ValueError(f"Expected `inertia` to be 3 positive values, got {inertia}")
    e = float(e)
    if not 0 <= e < 1:
        raise ValueError(f"Expected `e` in [0, 1), got {e}")
    pr = Problem("gravity-gradient")
    w = pr.state("w", 3, guess=[0, 0, 1])
    ecc = pr.parameter("e", lower=0.0, upper=0.99, guess=e)
    R = pr.attitude("R", w)
    t = pr.t
    rb = R.T @ ca.vertcat(ca.cos(t), ca.sin(t), 0)
    Jr = ca.vertcat(*[J[i] * rb[i] for i in range(3)])
    Jw = ca.vertcat(*[J[i] * w[i] for i in range(3)])
    tq = -ca.cross(w, Jw) + 3 / (1 + ecc * ca.cos(t)) * ca.cross(rb, Jr)
    pr.dynamics(w, ca.vertcat(*[tq[i] / J[i] for i in range(3)]) + 2 * ecc * ca.sin(t) / (1 + ecc * ca.cos(t)) * w)
    pr.set_time(tf=2 * np.pi)
    pr.periodic = True

    def Rz(t):
        t = np.asarray(t, float)
        c, s, z, o = np.cos(t), np.sin(t), np.zeros_like(t), np.ones_like(t)
        return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)
    pr.reference.period = 2 * np.pi
    pr.constants = {"inertia": J.tolist()}
    pr.orbit.update(param_values={"e": e}, period_guess=2 * np.pi, amplitude_state=2,
                    guess_state=lambda t: np.tile([0.0, 0.0, 1.0], (len(np.atleast_1d(t)), 1)),
                    guess_attitude=Rz, default_points=33, homotopy=("e", 0.0))
    return pr


# ---------------------------------------------------------------------------- periodic optimal control
def periodic_tracking() -> Problem:
    """Periodic optimal control with a closed-form answer: minimise
    ``int_0^{2 pi} (x - cos t)^2 + u^2 dt`` with ``x' = u`` and x periodic.  Euler-Lagrange
    ``x'' = x - cos t`` gives ``x* = cos(t) / 2``, ``u* = -sin(t) / 2`` and the optimal cost
    ``pi / 2`` (needs ``FourierCollocation(solver="ipopt")``)."""
    pr = Problem("tracking")
    x = pr.state("x")
    u = pr.control("u")
    pr.dynamics(x, u)
    pr.minimize_lagrange((x - ca.cos(pr.t)) ** 2 + u ** 2)
    pr.set_time(tf=2 * np.pi)
    pr.periodic = True
    pr.reference.objective = np.pi / 2
    return pr


# ---------------------------------------------------------------------------- shooting references
def shoot_autonomous(rhs, x0, T0, fix_index, rtol=1e-12, atol=1e-12, xtol=1e-13, extra=None):
    """Independent single-shooting reference for an autonomous periodic orbit: solve
    ``phi_T(x0) - x0 = 0`` for (x0 with ``x0[fix_index]`` held, T) by least squares;
    ``extra(x0)`` adds residuals (e.g. a prescribed Jacobi constant).

    Returns (x0, T, defect)."""
    x0 = np.asarray(x0, float)
    free = [i for i in range(len(x0)) if i != fix_index]

    def res(z):
        x = x0.copy()
        x[free] = z[:-1]
        xt = solve_ivp(rhs, (0, z[-1]), x, method="DOP853", rtol=rtol, atol=atol).y[:, -1]
        out = xt - x
        return out if extra is None else np.r_[out, extra(x)]
    sol = least_squares(res, np.r_[x0[free], T0], xtol=xtol, ftol=1e-15, gtol=1e-15)
    x = x0.copy()
    x[free] = sol.x[:-1]
    return x, float(sol.x[-1]), float(np.max(np.abs(sol.fun)))


def shoot_lyapunov(jacobi, x0, mu=EARTH_MOON_MU, rtol=1e-13, atol=1e-13):
    """Independent reference for a planar Lyapunov orbit by symmetric shooting: start on the
    x-axis perpendicularly, ``(x0, 0, 0, vy0)`` with ``vy0`` from the Jacobi constant (same
    sign as the guess ``x0 = (x, 0, vx, vy)``), integrate to the next x-axis crossing and
    zero ``vx`` there (scalar Newton / secant in ``x0``).

    Returns (state at t = 0 (4,), period)."""
    x0 = np.asarray(x0, float)
    sgn = np.sign(x0[3]) if x0[3] != 0 else -1.0

    def start(x):
        v2 = 2 * _cr3bp_potential(x, 0.0, mu) - jacobi
        return np.array([x, 0.0, 0.0, sgn * np.sqrt(max(v2, 0.0))])

    def rhs(t, s):
        x, y, vx, vy = s
        r1 = ((x + mu) ** 2 + y ** 2) ** 1.5
        r2 = ((x - 1 + mu) ** 2 + y ** 2) ** 1.5
        ax = x - (1 - mu) * (x + mu) / r1 - mu * (x - 1 + mu) / r2 + 2 * vy
        ay = y - (1 - mu) * y / r1 - mu * y / r2 - 2 * vx
        return [vx, vy, ax, ay]

    def cross(t, s):
        return s[1]
    cross.terminal = True
    cross.direction = -sgn

    def half(x):
        sol = solve_ivp(rhs, (0, 20.0), start(x), method="DOP853", rtol=rtol, atol=atol, events=cross)
        return sol.y_events[0][0][2], sol.t_events[0][0]

    from scipy.optimize import newton
    xs = newton(lambda x: half(x)[0], x0[0], x1=x0[0] + 1e-4, tol=1e-14, maxiter=50)
    return start(xs), 2 * half(xs)[1]


def shoot_forced(rhs, x0, T, rtol=1e-12, atol=1e-12):
    """Single-shooting reference for a T-periodic forced response: solve ``phi_T(x0) = x0``.

    Returns (x0, defect, max |x1| over the period)."""
    def res(x):
        return solve_ivp(rhs, (0, T), x, method="DOP853", rtol=rtol, atol=atol).y[:, -1] - x
    sol = least_squares(res, np.asarray(x0, float), xtol=1e-14, ftol=1e-15, gtol=1e-15)
    tt = np.linspace(0, T, 4001)
    traj = solve_ivp(rhs, (0, T), sol.x, method="DOP853", rtol=rtol, atol=atol, t_eval=tt).y
    return sol.x, float(np.max(np.abs(sol.fun))), float(np.max(np.abs(traj[0])))


from problems.rossler import rossler as _rossler  # noqa: E402  (the period-doubling cascade)

#: command-line names -> builders
PROBLEMS = {
    "vanderpol": vanderpol,
    "duffing": duffing,
    "cr3bp-lyapunov": cr3bp_lyapunov,
    "torque-free": torque_free,
    "gravity-gradient": gravity_gradient,
    "cr3bp-halo": cr3bp_halo,
    "rossler": _rossler,
}
