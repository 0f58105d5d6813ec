"""The circular restricted three-body problem (CR3BP) for harmonic balance: planar and spatial
Lyapunov orbits about L1 / L2, halo orbits and near-rectilinear halo orbits (NRHOs), and
independent shooting references (plain DOP853).

Equations (rotating frame, unit distance between the primaries, ``mu`` the smaller mass at
``(1 - mu, 0, 0)``): with ``U = (x^2 + y^2) / 2 + (1 - mu) / r1 + mu / r2`` and the Jacobi
constant ``C = 2 U - |v|^2``,

``r' = v + lam grad_r C``,  ``v' = grad U + (2 vy, -2 vx, 0) + lam grad_v C``.

The unfolding parameter ``lam`` (an unknown; ``lam = 0`` on every periodic orbit, since
``C' = lam |grad C|^2``) removes the degeneracy created by imposing the Jacobi constant by an
event; the phase is ``y(0) = 0`` (node 0 on the x-z plane).  The spatial problems declare two
parameters, ``jacobi`` (event ``C(x(0)) - jacobi = 0``) and ``period`` (event
``t_f - period = 0``); exactly one of them is fixed (``orbit.param_values``), the other is
an unknown, so a family can be continued in either.

Northern / southern (Howell 1984, the JPL three-body periodic orbit database): a halo orbit
is *southern* when its largest out-of-plane excursion is below the plane (``z < 0``), northern
otherwise; the two are mirror images under ``z -> -z``.  The 9:2 synodic-resonant L2 NRHO of
the Earth-Moon system (period 1.5111) is southern: ``z = -0.1821`` at its apolune x-z plane
crossing (see :func:`nrho_9_2_reference`).

Time regularisation (``sundman=True``, for orbits passing close to the Moon): the
independent variable becomes ``s`` with ``dt/ds = r2`` (eccentric-anomaly-like near the
Moon), an extra periodic clock state ``tau`` with ``tau' = r2 - rate``, ``tau(0) = 0`` gives
the physical time ``t = rate s + tau(s)``; the s-period ``S`` is the transcription's period
and the event ``rate S - period = 0`` ties the physical period (a parameter) to it.
Measured on the 9:2 NRHO (perilune ~0.009 from the Moon): 101 points give a spectral tail of
1.5e-10 and agree with shooting to 4e-11; plain Fourier collocation still misses closure by
6.6e-6 on 801 points (2.8e-3 on 401).  Period targets below :data:`SUNDMAN_PERIOD` are
regularised by default.

The halo symmetry ``(t, y, vx, vz) -> (-t, -y, -vx, -vz)`` is not used to halve the unknowns
(the full-period grid keeps the generic transcription and its bifurcation tests).

Harmonic-balance route to a halo orbit (:func:`halo_orbit`, :func:`halo_family`): the spatial
Lyapunov family continued in ``jacobi`` with branch-point detection, the refined branch point,
the branch switch (``switch_at``) and continuation of the halo family.  Shooting references:
:func:`lyapunov_initial_state`, :func:`lyapunov_halo_bifurcation`, :func:`shoot_halo`,
:func:`shoot_halo_family`.
"""
from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from spectraltraj.ocp import Problem
from spectraltraj.periodic.stability import nontrivial_multipliers

__all__ = ["EARTH_MOON_MU", "LIBRATION_POINTS", "HALO_FAMILIES", "jacobi_constant", "cr3bp_libration",
           "cr3bp_l1", "cr3bp_lyapunov", "cr3bp_halo", "cr3bp_rhs", "shoot_lyapunov_spatial",
           "lyapunov_initial_state", "vertical_monodromy", "lyapunov_halo_bifurcation", "shoot_halo",
           "halo_orbit", "halo_family", "halo_state", "physical_period", "stability_indices", "halo_class",
           "nrho_9_2_reference", "mirror_solution", "halo_branch_point", "OrbitGuess", "orbit_guess",
           "SUNDMAN_PERIOD"]

EARTH_MOON_MU = 0.012150585609624
LIBRATION_POINTS = ("L1", "L2")
HALO_FAMILIES = ("northern", "southern")


# ---------------------------------------------------------------------------- basics
def _cr3bp_potential(x, y, mu, z=0.0):
    """Effective potential ``U = (x^2 + y^2)/2 + (1 - mu)/r1 + mu/r2`` (numpy or CasADi)."""
    r1 = ((x + mu) ** 2 + y ** 2 + z ** 2) ** 0.5
    r2 = ((x - 1 + mu) ** 2 + y ** 2 + z ** 2) ** 0.5
    return 0.5 * (x ** 2 + y ** 2) + (1 - mu) / r1 + mu / r2


def jacobi_constant(state, mu=EARTH_MOON_MU):
    """Jacobi constant ``C = 2 U - |v|^2`` of CR3BP states.

    Parameters
    ----------
    state : array_like, shape (..., 4) or (..., 6) (or (..., 7) with the Sundman clock)
        Planar ``(x, y, vx, vy)`` or spatial ``(x, y, z, vx, vy, vz)`` states.
    mu : float

    Returns
    -------
    ndarray, shape (...)
    """
    s = np.asarray(state, float)
    n = s.shape[-1]
    if n == 4:
        return 2 * _cr3bp_potential(s[..., 0], s[..., 1], mu) - s[..., 2] ** 2 - s[..., 3] ** 2
    if n in (6, 7):
        return (2 * _cr3bp_potential(s[..., 0], s[..., 1], mu, s[..., 2])
                - s[..., 3] ** 2 - s[..., 4] ** 2 - s[..., 5] ** 2)
    raise ValueError(f"Expected `state` with 4 (planar) or 6 (spatial) components, got {n}")


def _check_mu(mu):
    mu = float(mu)
    if not 0 < mu < 0.5:
        raise ValueError(f"Expected `mu` in (0, 0.5), got {mu}")
    return mu


def _check_libration(libration):
    if libration not in LIBRATION_POINTS:
        raise ValueError(f"Expected `libration` in {LIBRATION_POINTS}, got {libration!r}")
    return libration


#: below this period a halo target is regularised by default (orbits approaching the Moon)
SUNDMAN_PERIOD = 2.5


def _as_bool(value, name):
    """A flag from Python or the command line (True/False, 1/0, "true"/"false", "yes"/"no")."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float, np.integer, np.floating)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false", "yes", "no", "1", "0"):
        return value.strip().lower() in ("true", "yes", "1")
    raise ValueError(f"Expected `{name}` to be a flag (True/False, 1/0), got {value!r}")


def _auto_sundman(sundman, period):
    if sundman is None:
        return period is not None and float(period) < SUNDMAN_PERIOD
    return _as_bool(sundman, "sundman")


def _check_halo_request(mu, libration, family, jacobi, period):
    """Validated (mu, libration, family) of a halo request with exactly one of jacobi / period."""
    out = _check_mu(mu), _check_libration(libration), _check_family(family)
    if (jacobi is None) == (period is None):
        raise ValueError("give exactly one of `jacobi` and `period` (the other is an unknown), got "
                         f"jacobi={jacobi!r}, period={period!r}")
    return out


def _check_family(family):
    if family not in HALO_FAMILIES:
        raise ValueError(f"Expected `family` in {HALO_FAMILIES}, got {family!r}")
    return family


def cr3bp_libration(mu=EARTH_MOON_MU, point="L1"):
    """Collinear libration point and its Jacobi constant.

    Parameters
    ----------
    mu : float
    point : {"L1", "L2"}
        L1 between the primaries, L2 beyond the smaller one.

    Returns
    -------
    (x, C) : (float, float)
    """
    mu = _check_mu(mu)
    if point not in LIBRATION_POINTS:
        raise ValueError(f"Expected `point` in {LIBRATION_POINTS}, got {point!r}")
    dU = lambda x: x - (1 - mu) * (x + mu) / abs(x + mu) ** 3 - mu * (x - 1 + mu) / abs(x - 1 + mu) ** 3
    if point == "L1":
        xl = brentq(dU, -mu + 1e-3, 1 - mu - 1e-3, xtol=1e-15)
    else:
        xl = brentq(dU, 1 - mu + 1e-6, 2.0, xtol=1e-15)
    return xl, float(jacobi_constant([xl, 0, 0, 0], mu))


def cr3bp_l1(mu=EARTH_MOON_MU):
    """(x_L1, C_L1): the L1 point (between the primaries) and its Jacobi constant."""
    return cr3bp_libration(mu, "L1")


def cr3bp_rhs(mu=EARTH_MOON_MU, stm=False):
    """numpy right-hand side ``f(t, s)`` of the spatial CR3BP (no unfolding), ``s`` (6,) or,
    with ``stm=True``, (42,): the state and the column-major 6 x 6 state transition matrix."""
    mu = float(mu)

    def f(t, s):
        x, y, z, vx, vy, vz = s[:6]
        r1 = ((x + mu) ** 2 + y ** 2 + z ** 2) ** 0.5
        r2 = ((x - 1 + mu) ** 2 + y ** 2 + z ** 2) ** 0.5
        a1, a2 = (1 - mu) / r1 ** 3, mu / r2 ** 3
        ax = x - a1 * (x + mu) - a2 * (x - 1 + mu) + 2 * vy
        ay = y - a1 * y - a2 * y - 2 * vx
        az = -a1 * z - a2 * z
        d = np.array([vx, vy, vz, ax, ay, az])
        if not stm:
            return d
        b1, b2 = 3 * (1 - mu) / r1 ** 5, 3 * mu / r2 ** 5
        p1 = np.array([x + mu, y, z])
        p2 = np.array([x - 1 + mu, y, z])
        G = -(a1 + a2) * np.eye(3) + b1 * np.outer(p1, p1) + b2 * np.outer(p2, p2)
        G[0, 0] += 1
        G[1, 1] += 1
        A = np.zeros((6, 6))
        A[:3, 3:] = np.eye(3)
        A[3:, :3] = G
        A[3, 4], A[4, 3] = 2.0, -2.0
        P = s[6:].reshape(6, 6, order="F")
        return np.r_[d, (A @ P).ravel(order="F")]
    return f


# ---------------------------------------------------------------------------- problems
def _linear_guess(mu, xl, cl, jacobi, spatial):
    """Linearised in-plane centre motion at a collinear point scaled to a Jacobi constant:
    (guess callable t -> (len(t), n), period)."""
    r = ca.SX.sym("r", 2)
    v = ca.SX.sym("v", 2)
    gU = ca.gradient(_cr3bp_potential(r[0], r[1], mu), r)
    A = np.asarray(ca.Function("A", [r, v], [ca.jacobian(ca.vertcat(v, gU + ca.vertcat(2 * v[1], -2 * v[0])),
                                                         ca.vertcat(r, v))])([xl, 0], [0, 0]))
    ev, V = np.linalg.eig(A)
    k = int(np.argmin(np.abs(ev.real)))
    w, vec = abs(ev[k].imag), V[:, k]
    vec = vec * 1j * np.conj(vec[1]) / abs(vec[1])
    if ev[k].imag < 0:
        vec = np.conj(vec)
    vec = vec / abs(vec[0])
    dC = (cl - jacobi_constant([xl + 1e-4 * vec[0].real, 0, 1e-4 * vec[2].real, 1e-4 * vec[3].real], mu)) / 1e-8
    eps = np.sqrt((cl - jacobi) / dC) if jacobi < cl else 1e-3
    if spatial:
        vec = np.array([vec[0], vec[1], 0, vec[2], vec[3], 0])
        base = np.array([xl, 0, 0, 0, 0, 0])
    else:
        base = np.array([xl, 0, 0, 0])
    guess = lambda t: base + eps * np.real(vec[None, :] * np.exp(1j * w * np.asarray(t))[:, None])
    return guess, 2 * np.pi / w


def _spatial_problem(name, mu, jacobi, period, sundman=False, jacobi_guess=3.0, period_guess=3.0):
    """The spatial CR3BP with the unfolding parameter ``lam`` and the parameters ``jacobi``
    and ``period`` (exactly one given: fixed; the other an unknown)."""
    pr = Problem(name)
    r = pr.state("r", 3)
    v = pr.state("v", 3)
    lam = pr.parameter("lam", guess=0.0)
    Cj = pr.parameter("jacobi", guess=float(jacobi) if jacobi is not None else float(jacobi_guess))
    Tp = pr.parameter("period", lower=1e-3, guess=float(period) if period is not None else float(period_guess))
    U = _cr3bp_potential(r[0], r[1], mu, r[2])
    gU = ca.gradient(U, r)
    fr = v + lam * 2 * gU
    fv = gU + ca.vertcat(2 * v[1], -2 * v[0], 0) + lam * (-2 * v)
    r0, v0 = pr.initial(r), pr.initial(v)
    pr.event_constraint(2 * _cr3bp_potential(r0[0], r0[1], mu, r0[2]) - ca.sumsqr(v0) - Cj)
    if sundman:
        tau = pr.state("tau")
        rate = pr.parameter("rate", lower=1e-6, guess=1.0)
        r2 = ca.sqrt((r[0] - 1 + mu) ** 2 + r[1] ** 2 + r[2] ** 2)
        pr.dynamics(r, r2 * fr)
        pr.dynamics(v, r2 * fv)
        pr.dynamics(tau, r2 - rate)
        pr.boundary(tau, initial=[0.0])
        pr.event_constraint(pr.tf * rate - Tp)
    else:
        pr.dynamics(r, fr)
        pr.dynamics(v, fv)
        pr.event_constraint(pr.tf - Tp)
    pr.boundary(r, initial=[np.nan, 0.0, np.nan])
    pr.periodic = True
    vals = {}
    if jacobi is not None:
        vals["jacobi"] = float(jacobi)
    if period is not None:
        vals["period"] = float(period)
    pr.constants = {"mu": mu, "sundman": bool(sundman)}
    pr.orbit.update(param_values=vals,
                    # the physical period is a parameter (the transcription's period is in s when
                    # regularised); trivial multipliers: time shift, Jacobi integral (+ the clock)
                    period_parameter="period", trivial_multipliers=3 if sundman else 2, conservative=True)
    return pr


def cr3bp_lyapunov(mu: float = EARTH_MOON_MU, jacobi: float = 3.17, libration: str = "L1",
                   spatial: bool = False) -> Problem:
    """Lyapunov orbit about L1 or L2 of the CR3BP with Jacobi constant ``jacobi``.

    The period is unknown; the Jacobi constant is imposed by an event constraint and the
    resulting degeneracy of a conservative system is removed by the unfolding parameter
    ``lam`` (``x' = f(x) + lam grad C(x)``; ``lam = 0`` at every periodic orbit).  The phase
    condition is the fixed component ``y(0) = 0`` (the orbit crosses the x-axis at t = 0).

    Parameters
    ----------
    mu : float
        Mass ratio in (0, 0.5).
    jacobi : float
        Jacobi constant, below ``C(libration)``.
    libration : {"L1", "L2"}
    spatial : bool
        Planar states ``(x, y, vx, vy)`` (False) or the spatial problem ``(x, y, z, vx, vy, vz)``
        with ``z = vz = 0`` on the orbit (True): the vertical Floquet pair is then part of the
        linearisation and the Lyapunov -> halo branch point is a singularity of the
        harmonic-balance Jacobian.  The spatial problem has the parameters ``lam``, ``jacobi``
        (fixed) and ``period`` (an unknown, ``t_f - period = 0``), like :func:`cr3bp_halo`.
    """
    mu = _check_mu(mu)
    libration = _check_libration(libration)
    spatial = _as_bool(spatial, "spatial")
    jacobi = float(jacobi)
    xl, cl = cr3bp_libration(mu, libration)
    guess, T0 = _linear_guess(mu, xl, cl, jacobi, spatial)
    if spatial:
        pr = _spatial_problem("cr3bp-lyapunov", mu, jacobi, None, period_guess=T0)
    else:
        pr = Problem("cr3bp-lyapunov")
        r = pr.state("r", 2)
        v = pr.state("v", 2)
        lam = pr.parameter("lam", guess=0.0)
        Cj = pr.parameter("jacobi", guess=jacobi)
        U = _cr3bp_potential(r[0], r[1], mu)
        gU = ca.gradient(U, r)
        pr.dynamics(r, v + lam * 2 * gU)
        pr.dynamics(v, gU + ca.vertcat(2 * v[1], -2 * v[0]) + lam * (-2 * v))
        r0, v0 = pr.initial(r), pr.initial(v)
        pr.event_constraint(2 * _cr3bp_potential(r0[0], r0[1], mu) - ca.sumsqr(v0) - Cj)
        pr.boundary(r, initial=[np.nan, 0.0])
        pr.periodic = True
        pr.constants = {"mu": mu}
        pr.orbit.update(param_values={"jacobi": jacobi}, trivial_multipliers=2, conservative=True)
    pr.constants["libration"] = libration
    pr.orbit.update(amplitude_state=0, default_points=61, branch_measure="period",
                    homotopy=("jacobi", cl - 1e-4), spatial=bool(spatial), guess_state=guess, period_guess=T0)
    pr.reference.values.update({f"x_{libration}": xl, f"C_{libration}": cl})
    if not jacobi < cl:
        pr.orbit.no_orbit = (f"no {libration} Lyapunov orbit with Jacobi constant {jacobi} >= "
                             f"C({libration}) = {cl:.10f}")
    pr.set_time(tf=None, tf_bounds=(0.3 * T0, 3 * T0), tf_guess=T0)
    return pr


def cr3bp_halo(mu: float = EARTH_MOON_MU, libration: str = "L1", family: str = "northern",
               jacobi=None, period=None, sundman=None) -> Problem:
    """Halo orbit about L1 or L2 of the CR3BP with a given Jacobi constant or period.

    Parameters
    ----------
    mu : float
    libration : {"L1", "L2"}
    family : {"northern", "southern"}
        Sign of the largest out-of-plane excursion (module docstring).
    jacobi, period : float, optional
        Exactly one: the fixed parameter; the other is an unknown (continue the family in
        ``"jacobi"`` or ``"period"``).
    sundman : bool, optional
        Time regularisation ``dt/ds = r2`` with the clock state ``tau`` (module docstring):
        states ``(x, y, z, vx, vy, vz, tau)``, the transcription's period is the s-period,
        ``params['period']`` the physical one.  For orbits close to the Moon (NRHOs).
        Default (None): regularised for a ``period`` below :data:`SUNDMAN_PERIOD` = 2.5.

    Returns
    -------
    Problem
        ``orbit.guess_state`` / ``orbit.period_guess`` evaluate lazily the
        harmonic-balance route of :func:`halo_orbit` (Lyapunov family, branch point, branch
        switch, continuation), on first use.

    Raises
    ------
    ValueError
        Unknown ``libration`` / ``family``, both or neither of ``jacobi`` / ``period``, a
        non-finite or non-positive value.
    """
    mu, libration, family = _check_halo_request(mu, libration, family, jacobi, period)
    if jacobi is not None:
        jacobi = float(jacobi)
        if not np.isfinite(jacobi):
            raise ValueError(f"Expected a finite `jacobi`, got {jacobi}")
    if period is not None:
        period = float(period)
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"Expected `period` > 0, got {period}")
    sundman = _auto_sundman(sundman, period)
    xl, cl = cr3bp_libration(mu, libration)
    pr = _spatial_problem("cr3bp-halo", mu, jacobi, period, sundman=sundman,
                          jacobi_guess=cl - 0.02, period_guess=3.0)
    seed = _LazySeed(pr.orbit, pr.nx, mu, libration, family, jacobi, period, sundman)
    pr.constants.update(libration=libration, family=family)
    pr.reference.values.update({f"x_{libration}": xl, f"C_{libration}": cl})
    pr.orbit.update(amplitude_state=2, default_points=61 if not sundman else 101, branch_measure="period",
                    spatial=True, guess_state=seed, period_guess=seed)
    if jacobi is not None and jacobi >= cl:
        pr.orbit.no_orbit = (f"no {libration} halo orbit with Jacobi constant {jacobi} >= "
                             f"C({libration}) = {cl:.10f}")
    pr.set_time(tf=None, tf_bounds=(1e-3, 1e3), tf_guess=3.0)
    return pr


class _LazySeed:
    """Guess of :func:`cr3bp_halo` computed on first use: ``seed(t)`` the states,
    ``float(seed)`` the (transcription) period.  When the continuation route finds no orbit,
    ``orbit.no_orbit`` is set to its reason (the solve is then not attempted) and the guess
    is a placeholder."""

    def __init__(self, orbit, nx, *key):
        self.orbit, self.nx, self.key = orbit, nx, key
        self.sol = None
        self.failed = None
        #: the message when the request itself is invalid (e.g. a Jacobi constant above the
        #: family's branch point): a usage error, not a failed solve
        self.invalid = None

    def resolve(self):
        """Run the continuation route now; returns the orbit or None (then ``failed`` says why,
        and ``invalid`` too when the arguments admit no orbit on the family)."""
        return self._sol()

    def _sol(self):
        if self.sol is None and self.failed is None:
            mu, libration, family, jacobi, period, sundman = self.key
            try:
                sol = halo_orbit(mu, libration, family, jacobi=jacobi, period=period, sundman=sundman)
            except ValueError as exc:
                self.failed = self.invalid = str(exc)
            else:
                if sol.success:
                    self.sol = sol
                else:
                    self.failed = sol.reason
            if self.failed is not None:
                if self.orbit.no_orbit is None:
                    self.orbit.no_orbit = self.failed
        return self.sol

    def __call__(self, t):
        sol = self._sol()
        if sol is None:
            return np.zeros((len(np.atleast_1d(t)), self.nx))
        return sol(t)

    def __float__(self):
        sol = self._sol()
        return 3.0 if sol is None else float(sol.period)


# ---------------------------------------------------------------------------- shooting references
_RTOL = _ATOL = 1e-13


def _integrate(mu, s0, t1, stm=False, events=None, dense=False):
    y0 = np.r_[s0, np.eye(6).ravel(order="F")] if stm else np.asarray(s0, float)
    return solve_ivp(cr3bp_rhs(mu, stm), (0.0, t1), y0, method="DOP853", rtol=_RTOL, atol=_ATOL,
                     events=events, dense_output=dense)


def _planar_symmetric(mu, jacobi, x_guess, sgn, tol=1e-14, max_iter=40):
    """Symmetric shooting of a planar Lyapunov orbit (start ``(x, 0, 0, 0, vy, 0)``, vy from the
    Jacobi constant with sign ``sgn``, zero vx at the next x-axis crossing); Newton in x on the
    state transition matrix (variable crossing time), steps limited to 0.01."""
    f = cr3bp_rhs(mu)

    def start(x):
        v2 = 2 * _cr3bp_potential(x, 0.0, mu) - jacobi
        if v2 <= 0:
            raise ValueError(f"no real velocity at x = {x} for Jacobi constant {jacobi}")
        return np.array([x, 0.0, 0.0, 0.0, sgn * np.sqrt(v2), 0.0])

    def cross(t, s):
        return s[1]
    cross.terminal = True
    cross.direction = -sgn
    x = float(x_guess)
    for _ in range(max_iter):
        s0 = start(x)
        sol = _integrate(mu, s0, 20.0, stm=True, events=cross)
        if not sol.t_events[0].size:
            raise ValueError(f"the orbit from x = {x} does not return to the x-axis")
        t, y = sol.t_events[0][0], sol.y_events[0][0]
        P = y[6:].reshape(6, 6, order="F")
        d = f(t, y[:6])
        G = P - np.outer(d, P[1]) / d[1]
        Ux = x - (1 - mu) * (x + mu) / abs(x + mu) ** 3 - mu * (x - 1 + mu) / abs(x - 1 + mu) ** 3
        ds0 = np.array([1.0, 0, 0, 0, Ux / s0[4], 0])
        dvx = G[3] @ ds0
        dx = -y[3] / dvx
        if abs(y[3]) <= tol or abs(dx) < 1e-15:
            break
        x += float(np.clip(dx, -0.01, 0.01))
    if not abs(y[3]) <= 1e-11:
        raise ValueError(f"symmetric Lyapunov shooting did not converge at C = {jacobi} (vx = {y[3]:.1e})")
    return s0, 2 * t


class _LyapunovFamily:
    """Planar Lyapunov orbits by symmetric shooting, each solved from the nearest one already
    known (crossing extrapolated with the amplitude law ``x - x_L ~ sqrt(C_L - C)``)."""

    def __init__(self, mu, libration):
        self.mu, self.libration = mu, libration
        self.xl, self.cl = cr3bp_libration(mu, libration)
        guess, _ = _linear_guess(mu, self.xl, self.cl, self.cl - 1e-4, True)
        g = guess(np.zeros(1))[0]
        self.sgn = float(np.sign(g[4]))
        self.known = {self.cl - 1e-4: _planar_symmetric(mu, self.cl - 1e-4, g[0], self.sgn)}

    def __call__(self, C, step=3e-3):
        C = float(C)
        if not C < self.cl:
            raise ValueError(f"Expected `jacobi` < C({self.libration}) = {self.cl:.10f}, got {C}")
        while True:
            Ck = min(self.known, key=lambda c: abs(c - C))
            if abs(Ck - C) < 1e-15:
                return self.known[Ck]
            Cn = C if abs(C - Ck) <= step else Ck + np.sign(C - Ck) * step
            xk = self.known[Ck][0][0]
            xg = self.xl + (xk - self.xl) * np.sqrt((self.cl - Cn) / (self.cl - Ck))
            self.known[Cn] = _planar_symmetric(self.mu, Cn, xg, self.sgn)


@functools.lru_cache(maxsize=8)
def _family(mu, libration):
    return _LyapunovFamily(mu, libration)


def lyapunov_initial_state(mu=EARTH_MOON_MU, libration="L1", jacobi=3.17):
    """Planar Lyapunov orbit about ``libration`` with Jacobi constant ``jacobi`` by symmetric
    shooting (DOP853, rtol = atol = 1e-13), marched in C from the linearised orbit near the
    libration point: (state at the x-axis crossing with vy < 0 (6,), period)."""
    mu = _check_mu(mu)
    libration = _check_libration(libration)
    s0, T = _family(mu, libration)(jacobi)
    return s0.copy(), float(T)


def shoot_lyapunov_spatial(jacobi, x0, mu=EARTH_MOON_MU):
    """Spatial Lyapunov orbit by symmetric shooting from the guess ``x0 = (x, 0, 0, 0, vy, 0)``:
    (state (6,), period)."""
    x0 = np.asarray(x0, float)
    return _planar_symmetric(float(mu), float(jacobi), x0[0], np.sign(x0[4]) if x0[4] else -1.0)


def vertical_monodromy(mu, state0, period):
    """Monodromy of the vertical variations ``(z, vz)`` along a planar orbit (2, 2):
    ``dz'' = -((1 - mu)/r1^3 + mu/r2^3) dz``, integrated with the orbit (DOP853)."""
    mu = float(mu)
    base = cr3bp_rhs(mu)

    def f(t, y):
        s = y[:6]
        x, yy = s[0], s[1]
        q = (1 - mu) / ((x + mu) ** 2 + yy ** 2) ** 1.5 + mu / ((x - 1 + mu) ** 2 + yy ** 2) ** 1.5
        P = y[6:].reshape(2, 2)
        return np.r_[base(t, s), (np.array([[0.0, 1.0], [-q, 0.0]]) @ P).ravel()]
    sol = solve_ivp(f, (0, period), np.r_[state0, 1.0, 0.0, 0.0, 1.0], method="DOP853", rtol=_RTOL, atol=_ATOL)
    return sol.y[6:, -1].reshape(2, 2)


@functools.lru_cache(maxsize=16)
def lyapunov_halo_bifurcation(mu=EARTH_MOON_MU, libration="L1", xtol=1e-13):
    """Jacobi constant of the Lyapunov -> halo bifurcation by shooting: the vertical pair of
    the monodromy (the (z, vz) block) has trace 2 (a multiplier through +1); brentq in C.

    Returns
    -------
    dict
        ``jacobi``, ``period``, ``state`` (6,) of the bifurcating Lyapunov orbit.
    """
    mu = _check_mu(mu)
    libration = _check_libration(libration)
    _, cl = cr3bp_libration(mu, libration)

    def g(C):
        s0, T = lyapunov_initial_state(mu, libration, float(C))
        return np.trace(vertical_monodromy(mu, s0, T)) - 2.0
    # bracket: march down from the libration point until the trace exceeds 2
    hi = cl - 1e-3
    ghi = g(hi)
    lo = hi - 6e-3
    while g(lo) * ghi > 0:
        hi, lo = lo, lo - 6e-3
        if lo < cl - 0.2:
            raise ValueError(f"no Lyapunov -> halo bifurcation found on the {libration} family")
    Cb = brentq(g, lo, hi, xtol=xtol, rtol=1e-15)
    s0, T = lyapunov_initial_state(mu, libration, float(Cb))
    return {"jacobi": float(Cb), "period": float(T), "state": s0}


def _crossing_residual(mu, p, fixed, sgn_y):
    """Half-orbit map of a symmetric spatial orbit started at ``(x0, 0, z0, 0, vy0, 0)``.

    ``p`` = (x0, z0, vy0).  ``fixed``: ("jacobi", C) -> integrate to the next y = 0 crossing,
    residual (vx, vz, C(x0) - C); ("period", T) -> integrate to T/2, residual (y, vx, vz);
    ("z0", z) -> unknowns (x0, vy0), residual (vx, vz) at the crossing.  Returns
    (residual, Jacobian with respect to the unknowns, half period)."""
    x0, z0, vy0 = p
    s0 = np.array([x0, 0.0, z0, 0.0, vy0, 0.0])
    kind, val = fixed
    f = cr3bp_rhs(mu)
    if kind == "period":
        sol = _integrate(mu, s0, val / 2, stm=True)
        y = sol.y[:, -1]
        P = y[6:].reshape(6, 6, order="F")
        r = y[[1, 3, 5]]
        J = P[np.ix_([1, 3, 5], [0, 2, 4])]
        return r, J, val / 2

    def cross(t, s):
        return s[1]
    cross.terminal = True
    cross.direction = -sgn_y
    # skip t = 0 (y(0) = 0): start the event search after a short arc
    t_skip = 0.05
    a = _integrate(mu, s0, t_skip, stm=True)
    sol = solve_ivp(cr3bp_rhs(mu, True), (t_skip, 50.0), a.y[:, -1], method="DOP853", rtol=_RTOL, atol=_ATOL,
                    events=cross)
    if not sol.t_events[0].size:
        raise ValueError("the orbit does not return to the x-z plane")
    t = sol.t_events[0][0]
    y = sol.y_events[0][0]
    P = y[6:].reshape(6, 6, order="F")
    d = f(t, y[:6])
    # dG/dp at the crossing (variable time): Phi[g, p] - d_g / d_y Phi[y, p]
    Jfull = P - np.outer(d, P[1]) / d[1]
    if kind == "jacobi":
        C = val
        r = np.r_[y[3], y[5], jacobi_constant(s0, mu) - C]
        h = 1e-7
        dC = [(jacobi_constant(s0 + h * e, mu) - jacobi_constant(s0 - h * e, mu)) / (2 * h)
              for e in np.eye(6)[[0, 2, 4]]]
        J = np.vstack([Jfull[np.ix_([3, 5], [0, 2, 4])], dC])
    elif kind == "z0":
        r = np.r_[y[3], y[5]]
        J = Jfull[np.ix_([3, 5], [0, 4])]
    else:  # "free": the 2 x 3 Jacobian of (vx, vz) in (x0, z0, vy0)
        r = np.r_[y[3], y[5]]
        J = Jfull[np.ix_([3, 5], [0, 2, 4])]
    return r, J, t


def shoot_halo(state0, jacobi=None, period=None, z0=None, mu=EARTH_MOON_MU, tol=1e-13, max_iter=30):
    """Halo (or any y-symmetric spatial) orbit by differential correction at the x-z plane crossing.

    Starts at ``(x0, 0, z0, 0, vy0, 0)`` (from the guess ``state0``), integrates with DOP853
    (rtol = atol = 1e-13) to the next ``y = 0`` crossing (or to ``period / 2``) and zeroes
    ``vx`` and ``vz`` there by Newton's method on the state transition matrix.

    Parameters
    ----------
    state0 : array_like, shape (6,)
        Guess at the crossing.
    jacobi, period, z0 : float, optional
        Exactly one: the fixed Jacobi constant, period, or initial height ``z0``.
    mu : float

    Returns
    -------
    state : ndarray, shape (6,)
    period : float
    """
    given = [(k, v) for k, v in (("jacobi", jacobi), ("period", period), ("z0", z0)) if v is not None]
    if len(given) != 1:
        raise ValueError("give exactly one of `jacobi`, `period`, `z0`")
    kind, val = given[0]
    s = np.asarray(state0, float)
    sgn_y = np.sign(s[4]) if s[4] else 1.0
    p = np.array([s[0], s[2] if kind != "z0" else float(val), s[4]])
    idx = [0, 2] if kind == "z0" else [0, 1, 2]
    r, J, th = _crossing_residual(mu, p, (kind, float(val)), sgn_y)
    for _ in range(max_iter):
        if np.max(np.abs(r)) <= tol:
            break
        dp = np.linalg.solve(J, -r)
        a = min(1.0, 0.02 / max(np.max(np.abs(dp)), 1e-300))  # steps limited to 0.02, then backtracking
        for _ in range(20):
            q = p.copy()
            q[idx] += a * dp
            try:
                rq, Jq, tq = _crossing_residual(mu, q, (kind, float(val)), sgn_y)
            except ValueError:
                rq = None
            if rq is not None and np.linalg.norm(rq) < np.linalg.norm(r) * (1 - 1e-4 * a) + 1e-14:
                break
            a *= 0.5
        if rq is None:
            break
        p, r, J, th = q, rq, Jq, tq
        if np.max(np.abs(a * dp)) < 1e-15:
            break
    if np.max(np.abs(r)) > 1e3 * tol:
        raise ValueError(f"halo differential correction did not converge (residual {np.max(np.abs(r)):.1e})")
    return np.array([p[0], 0.0, p[1], 0.0, p[2], 0.0]), 2 * th


def halo_class(states) -> str:
    """"northern" or "southern": the sign of z at the largest out-of-plane excursion of
    sampled states (N, >= 3)."""
    z = np.asarray(states, float)[:, 2]
    return "southern" if z[np.argmax(np.abs(z))] < 0 else "northern"


def nrho_9_2_reference():
    """Literature values of the Earth-Moon 9:2 synodic-resonant L2 southern NRHO (approximate):
    period 1.5111 (two ninths of the synodic month in Earth-Moon units), initial state at the
    apolune x-z plane crossing x0 = 1.0220, z0 = -0.1821, vy0 = -0.1033."""
    return {"period": 1.5111, "x0": 1.0220, "z0": -0.1821, "vy0": -0.1033}


def stability_indices(multipliers, trivial=None) -> np.ndarray:
    """Stability indices ``nu = (lambda + 1/lambda) / 2`` of the non-trivial reciprocal pairs.

    Parameters
    ----------
    multipliers : array_like, complex, shape (n,)
        Floquet multipliers (6 for the spatial CR3BP, 7 with the Sundman clock).
    trivial : int, optional
        How many multipliers closest to 1 are trivial (2 for the CR3BP: the flow direction and
        the energy; the clock state of the regularised problem adds one).  Default: ``n - 4``
        for spatial orbits (n >= 6: two non-trivial pairs), ``n - 2`` for planar ones.

    Returns
    -------
    ndarray, shape ((n - trivial) // 2,)
        Largest |nu| first; |nu| > 1 unstable, |nu| <= 1 (on the unit circle) stable.  A
        complex-unstable quartet (multipliers off both the real axis and the unit circle, whose
        ``nu`` is complex) is reported as ``(|lambda| + 1/|lambda|) / 2 > 1``, so that the index
        never calls an unstable orbit stable.
    """
    m = np.asarray(multipliers, complex)
    if trivial is None:
        trivial = m.size - 4 if m.size >= 6 else m.size - 2
    m = nontrivial_multipliers(m, trivial)
    quartet = (np.abs(m.imag) > 1e-9 * (1 + np.abs(m))) & (np.abs(np.abs(m) - 1) > 1e-6)
    nu = np.where(quartet, (np.abs(m) + 1 / np.abs(m)) / 2, np.real((m + 1 / m) / 2))
    nu = nu[np.argsort(-np.abs(nu))]
    return np.array([0.5 * (nu[2 * i] + nu[2 * i + 1]) for i in range(len(nu) // 2)])


class OrbitGuess:
    """A guess for :meth:`Transcription.initial_guess` from an integrated orbit (duck-types the
    parts of :class:`~spectraltraj.periodic.PeriodicSolution` it reads).

    Parameters
    ----------
    fun : callable
        ``t -> (len(t), nx)`` states.
    period : float
        Period of ``fun`` in the transcription's time (the s-period when regularised).
    params : dict
        Guesses of the free parameters.
    """

    R = None
    u = None
    nu = 0.0
    axis = None

    def __init__(self, fun, period, params):
        self.fun, self.period, self.params = fun, float(period), dict(params)

    def __call__(self, t):
        return np.asarray(self.fun(np.atleast_1d(np.asarray(t, float))), float)


def orbit_guess(state0, period, mu=EARTH_MOON_MU, sundman=False, jacobi=None):
    """:class:`OrbitGuess` from an initial state (6,) and a physical period, by DOP853
    (the Sundman s-time and clock ``tau`` when ``sundman``)."""
    s0 = np.asarray(state0, float)[:6]
    C = float(jacobi_constant(s0, mu)) if jacobi is None else float(jacobi)
    params = {"lam": 0.0, "jacobi": C, "period": float(period)}
    if not sundman:
        sol = _integrate(mu, s0, period, dense=True)
        return OrbitGuess(lambda t: sol.sol(np.mod(t, period)).T, period, params)
    f = cr3bp_rhs(mu)

    def g(s, y):  # (state, t) in s-time
        r2 = np.sqrt((y[0] - 1 + mu) ** 2 + y[1] ** 2 + y[2] ** 2)
        return np.r_[r2 * f(0.0, y[:6]), r2]

    def back(s, y):
        return y[6] - period
    back.terminal = True
    back.direction = 1
    sol = solve_ivp(g, (0, 1e4), np.r_[s0, 0.0], method="DOP853", rtol=_RTOL, atol=_ATOL, events=back,
                    dense_output=True)
    S = float(sol.t_events[0][0])
    rate = period / S

    def fun(s):
        y = sol.sol(np.mod(s, S)).T
        return np.c_[y[:, :6], y[:, 6] - rate * np.mod(s, S)]
    params["rate"] = rate
    return OrbitGuess(fun, S, params)


def shoot_halo_family(mu=EARTH_MOON_MU, libration="L1", family="northern", stop=None, ds=1e-2,
                      max_steps=2000):
    """Halo family by shooting-based pseudo-arclength continuation: the curve
    ``(vx, vz)(x0, z0, vy0) = 0`` at the next x-z plane crossing (:func:`shoot_halo`'s map),
    tangent the null vector of the 2 x 3 Jacobian, Newton corrector on the arclength
    condition, from the bifurcating Lyapunov orbit (:func:`lyapunov_halo_bifurcation`) until
    ``stop(state, period)`` is True.

    Returns
    -------
    list of (state (6,), period)
    """
    mu = _check_mu(mu)
    libration = _check_libration(libration)
    family = _check_family(family)
    b = lyapunov_halo_bifurcation(mu, libration)
    s0 = b["state"].copy()
    dz = 1e-3
    s1, T1 = shoot_halo(s0 + [0, 0, dz, 0, 0, 0], z0=dz, mu=mu)
    sol = _integrate(mu, s1, T1, dense=True)
    sgn = 1.0 if halo_class(sol.sol(np.linspace(0, T1, 400)).T) == family else -1.0
    s1 = s1 * [1, 1, sgn, 1, 1, sgn]
    out = [(s0, b["period"]), (s1, T1)]
    p = s1[[0, 2, 4]]
    v = p - s0[[0, 2, 4]]
    v /= np.linalg.norm(v)
    sgn_y = np.sign(s1[4])
    for _ in range(max_steps):
        if stop is not None and stop(*out[-1]):
            break
        h = ds
        while True:
            q = p + h * v
            ok = False
            for it in range(12):
                try:
                    r, J, th = _crossing_residual(mu, q, ("free", 0.0), sgn_y)
                except ValueError:
                    break
                g = np.r_[r, v @ (q - p) - h]
                if np.max(np.abs(g)) <= 1e-13:
                    ok = True
                    break
                dq = np.linalg.solve(np.vstack([J, v]), -g)
                q = q + dq
                if np.max(np.abs(dq)) < 1e-15:
                    ok = np.max(np.abs(r)) <= 1e-11
                    break
            # reject a corrector that left the family (jumped, or reversed the crossing direction)
            ok = ok and np.sign(q[2]) == sgn_y and np.linalg.norm(q - p - h * v) < 0.5 * h
            if ok or h < 1e-6:
                break
            h *= 0.5
        if not ok:
            raise ValueError("shooting continuation of the halo family failed")
        _, J, _ = _crossing_residual(mu, q, ("free", 0.0), sgn_y)
        vn = np.linalg.svd(J)[2][-1]
        v = vn if vn @ v > 0 else -vn
        p = q
        out.append((np.array([q[0], 0, q[1], 0, q[2], 0]), 2 * th))
    return out


# ---------------------------------------------------------------------------- harmonic-balance route
def _halo_problem(mu, libration, family, jacobi, period, sundman, guess=None):
    """The halo problem without the lazy guess (``guess``: an :class:`OrbitGuess` or a
    PeriodicSolution whose states, period and parameters become the orbit guess)."""
    xl, cl = cr3bp_libration(mu, libration)
    pg = float(guess.params.get("period", 3.0)) if guess is not None else 3.0
    jg = float(guess.params.get("jacobi", cl - 0.02)) if guess is not None else cl - 0.02
    pr = _spatial_problem("cr3bp-halo", mu, jacobi, period, sundman=sundman, jacobi_guess=jg, period_guess=pg)
    pr.constants.update(libration=libration, family=family)
    pr.reference.values.update({f"x_{libration}": xl, f"C_{libration}": cl})
    pr.orbit.update(amplitude_state=2, default_points=61, branch_measure="period", spatial=True)
    T = 3.0
    if guess is not None:
        T = float(guess.period)
        pr.orbit.guess_state = lambda t: guess(np.asarray(t, float))
        pr.orbit.period_guess = T
    pr.set_time(tf=None, tf_bounds=(1e-3, 1e3), tf_guess=T)
    return pr


def halo_state(solution):
    """(x0, z0, vy0) at the x-z plane crossing of node 0 and the physical period of a
    harmonic-balance halo orbit (plain or regularised): (ndarray (3,), float)."""
    return np.asarray(solution.x[0][[0, 2, 4]], float), physical_period(solution)


def physical_period(solution) -> float:
    """Physical period of a CR3BP solution: the transcription's period, or
    ``params['period']`` for the regularised problem (whose transcription period is in s)."""
    return float(solution.physical_period)


def mirror_solution(solution):
    """:class:`OrbitGuess` of the mirror image ``z -> -z`` (northern <-> southern) of a solution."""
    sgn = np.ones(solution.x.shape[1])
    sgn[[2, 5]] = -1.0
    return OrbitGuess(lambda t: solution(t) * sgn, solution.period, solution.params)


def _to_sundman(mu, solution):
    """Regularised guess from a plain halo solution (DOP853 from its node 0)."""
    return orbit_guess(solution.x[0][:6], solution.period, mu=mu, sundman=True,
                       jacobi=solution.params.get("jacobi"))


@functools.lru_cache(maxsize=32)
def _branch_point(mu, libration, points):
    """Harmonic-balance continuation of the spatial Lyapunov family in ``jacobi`` with
    bifurcation detection from near the libration point: the first refined branch point."""
    from spectraltraj.periodic import FourierCollocation, continuation
    _, cl = cr3bp_libration(mu, libration)
    C0 = cl - 0.004
    lyap = cr3bp_lyapunov(mu, C0, libration, spatial=True)
    br = continuation(lyap, "jacobi", C0, cl - 0.05, method=FourierCollocation(points=points), steps=8,
                      detect=True, stability=None)
    pts = [b for b in getattr(br, "bifurcations", []) if b.type == "branch-point"]
    if not pts:
        raise ValueError(f"no Lyapunov -> halo branch point found on the {libration} Lyapunov family "
                         f"({br.reason or 'branch ended'})")
    return pts[0], br


def halo_branch_point(mu=EARTH_MOON_MU, libration="L1", points=61):
    """The refined Lyapunov -> halo branch point of the harmonic-balance continuation
    (:class:`~spectraltraj.periodic.bifurcation.BifurcationPoint`, type "branch-point")."""
    return _branch_point(_check_mu(mu), _check_libration(libration), int(points))[0]


@functools.lru_cache(maxsize=32)
def _switch(mu, libration, family, points, step=0.01):
    """First halo orbit of the requested family past the branch point (branch switch in
    ``jacobi``; the direction sign whose orbit has the requested family)."""
    from spectraltraj.periodic import continuation
    bp = halo_branch_point(mu, libration, points)
    for d in (1, -1):
        br = continuation(bp.solution.problem, "jacobi", None, bp.value - step, switch_at=bp, switch_direction=d, steps=2,
                          stability=None, detect=False)
        if not (br.points and br.points[-1].success):
            continue
        sol = br.points[-1]
        if np.max(np.abs(sol.x[:, 2])) > 1e-6 and halo_class(sol.x) == family:
            return sol, d
    raise ValueError(f"the branch switch at {libration} C = {bp.value:.10f} gave no {family} halo orbit")


def halo_orbit(mu=EARTH_MOON_MU, libration="L1", family="northern", jacobi=None, period=None, method=None,
               sundman=None, steps=10):
    """Halo orbit by harmonic balance, found by continuation alone.

    The spatial Lyapunov family is continued in ``jacobi`` from near the libration point
    with bifurcation detection (:func:`spectraltraj.periodic.continuation`, ``detect``), the
    refined branch point (``Branch.bifurcations``, type "branch-point") is used to switch to
    the halo branch (``switch_at``, ``switch_direction = +1 / -1``: the sign whose orbit is of
    ``family``), and the halo family is continued to the requested ``jacobi`` or ``period``
    (in ``period`` through the fixed-period problem of :func:`cr3bp_halo`; regularised by
    Sundman's transformation when ``sundman``).

    Parameters
    ----------
    mu : float
    libration : {"L1", "L2"}
    family : {"northern", "southern"}
    jacobi, period : float, optional
        Exactly one.
    method : FourierCollocation, optional
        Grid of the final continuation (default 61 points, 101 with ``sundman``).
    sundman : bool, optional
        Default (None): regularised for a ``period`` below :data:`SUNDMAN_PERIOD`.
    steps : int
        Initial continuation step ``|stop - start| / steps``.

    Returns
    -------
    PeriodicSolution
        ``success`` False (with the reason) when the target is not reached on the family.
    """
    mu, libration, family = _check_halo_request(mu, libration, family, jacobi, period)
    name, target = ("jacobi", float(jacobi)) if jacobi is not None else ("period", float(period))
    sundman = _auto_sundman(sundman, period)
    br = halo_family(mu, libration, family, name, target, method=method, sundman=sundman, steps=steps,
                     stability=None, detect=False, max_points=8 * steps)
    last = br.points[-1]
    if not br.success or abs(last.extra.get("parameter_value", np.nan) - target) > 1e-12:
        last.success = False
        last.reason = (f"no {libration} {family} halo orbit with {name} = {target} reached on the family "
                       f"(continuation: {br.reason})")
        if name == "jacobi" and br.folds:  # the family's Jacobi constant turns before the target
            raise ValueError(f"`jacobi` = {target}: no {libration} {family} halo orbit with this Jacobi constant "
                             f"(the family's Jacobi constant turns near {br.values[br.folds[0]]:.6f})")
    last.extra["halo_branch"] = br
    return last


def halo_family(mu=EARTH_MOON_MU, libration="L1", family="northern", parameter="jacobi", stop=3.1,
                method=None, sundman=False, steps=10, stability="hill", detect=True, max_points=None):
    """The halo family by harmonic-balance continuation from the Lyapunov -> halo branch point
    (see :func:`halo_orbit`) to ``parameter = stop``.

    Parameters
    ----------
    parameter : {"jacobi", "period"}
    stop : float
    method : FourierCollocation, optional
        Default 61 points (101 with ``sundman``).
    sundman : bool
    steps : int
    stability, detect :
        As in :func:`spectraltraj.periodic.continuation` (stability along the family and
        bifurcations on it).
    max_points : int, optional

    Returns
    -------
    Branch
        Its first point is the first halo orbit past the branch point (``jacobi`` 0.01 below it).
    """
    from spectraltraj.periodic import FourierCollocation, continuation
    mu = _check_mu(mu)
    libration = _check_libration(libration)
    family = _check_family(family)
    if parameter not in ("jacobi", "period"):
        raise ValueError(f"Expected `parameter` in ('jacobi', 'period'), got {parameter!r}")
    _, cl = cr3bp_libration(mu, libration)
    if parameter == "jacobi" and not float(stop) < cl:
        raise ValueError(f"Expected `jacobi` < C({libration}) = {cl:.10f} (no halo orbit above it), got {stop}")
    sundman = _as_bool(sundman, "sundman")
    method = method or FourierCollocation(points=101 if sundman else 61)
    bp = halo_branch_point(mu, libration, 61)
    if parameter == "jacobi" and not float(stop) < bp.value:
        raise ValueError(f"Expected `jacobi` < {bp.value:.10f}: the {libration} halo family bifurcates from the "
                         f"Lyapunov family there and lies below it (Earth-Moon families), got {stop}")
    start, _ = _switch(mu, libration, family, 61)
    guess = _to_sundman(mu, start) if sundman else start
    fixed = {parameter: float(start.params[parameter])}
    pr = _halo_problem(mu, libration, family, fixed.get("jacobi"), fixed.get("period"), sundman, guess=guess)
    br = continuation(pr, parameter, fixed[parameter], float(stop), method=method, guess=None, steps=steps,
                      stability=stability, detect=detect, max_points=max_points)
    if not br.points:
        raise ValueError(f"halo continuation failed at the start: {br.reason}")
    return br
