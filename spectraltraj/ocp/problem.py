"""Grid-free description of an optimal-control (or periodic) problem.

A :class:`Problem` holds symbols and CasADi expressions only.  It never knows
about grids, bases or transcriptions: a transcription asks it for CasADi
:class:`casadi.Function` objects through :meth:`Problem.functions` and lifts
them over its nodes.

Symbols
-------
* states ``x`` (stacked in declaration order), controls ``u``, parameters
  ``p``, time ``t``;
* rigid **bodies**: any number of attitudes on SO(3) (:meth:`Problem.attitude`)
  and poses on SE(3) (:meth:`Problem.pose`).  The problem sees an attitude as
  a 3x3 SX symbol ``R`` (material frame -> reference frame columns, paper
  convention) with kinematics ``R' = R skew(omega) - skew(omega_F) R``, and a
  pose as ``(R, r)`` with, in addition, ``r' = R v`` (``v`` the body-frame
  velocity); ``omega``, ``v`` are expressions of states/controls given by the
  user and ``omega_F`` the (constant) rate of a rotating reference frame.
  Each transcription picks the body's representation (a scheme object of
  :mod:`spectraltraj.interpolation.representation`) and substitutes ``R``,
  ``r``;
* boundary symbols: :meth:`Problem.initial` / :meth:`Problem.final` return
  symbols standing for a state at t0 / tf, usable in event constraints and
  the Mayer cost, together with :attr:`Problem.t0` and :attr:`Problem.tf`.

Examples
--------
>>> import casadi as ca
>>> from spectraltraj.ocp import Problem
>>> ocp = Problem("double-integrator")
>>> x = ocp.state("x", 1); v = ocp.state("v", 1)
>>> a = ocp.control("a", 1, lower=-1, upper=1)
>>> ocp.set_time(t0=0.0, tf=None, tf_bounds=(0.1, 10.0), tf_guess=2.0)
>>> ocp.dynamics(x, v); ocp.dynamics(v, a)
>>> ocp.boundary(x, initial=0.0, final=1.0); ocp.boundary(v, initial=0.0, final=0.0)
>>> ocp.minimize_mayer(ocp.tf)
>>> ocp.nx, ocp.nu
(2, 1)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import casadi as ca
import numpy as np

from .records import OrbitSetup, Reference

__all__ = ["Problem", "Variable", "Body", "Attitude", "ProblemFunctions"]


def _as_bounds(value, n: int, default: float, name: str) -> np.ndarray:
    if value is None:
        return np.full(n, default, dtype=float)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise ValueError(f"Expected `{name}` to have {n} entries, got {arr.size}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"`{name}` contains NaN: {arr.tolist()}")
    return arr


@dataclass
class Variable:
    """A named block of states, controls or parameters.

    Attributes
    ----------
    name : str
    sym : casadi.SX, shape (n, 1)
    lower, upper : ndarray, shape (n,)
        Bounds (``-inf`` / ``inf`` when free).
    guess : ndarray, shape (n,)
        Default initial guess (constant over time).
    offset : int
        Position of the block inside the stacked vector.
    """

    name: str
    sym: ca.SX
    lower: np.ndarray
    upper: np.ndarray
    guess: np.ndarray
    offset: int

    @property
    def size(self) -> int:
        return int(self.sym.numel())

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.size)


@dataclass
class Body:
    """A rigid body: an attitude R in SO(3) or a pose (R, r) in SE(3).

    Attributes
    ----------
    name : str
    R : casadi.SX, shape (3, 3)
        Symbol standing for the rotation matrix (body -> reference frame).
    omega : casadi.SX, shape (3, 1)
        Body-frame angular velocity (inertial rate when ``frame_rate`` is
        given), an expression of states, controls, parameters, time and body
        symbols.
    r : casadi.SX, shape (3, 1) or None
        Position symbol (poses only), reference-frame components.
    velocity : casadi.SX, shape (3, 1) or None
        Body-frame velocity ``v`` with ``r' = R v`` (poses only).
    frame_rate : ndarray, shape (3,) or None
        Angular velocity ``omega_F`` of the reference frame in its own axes:
        ``R' = R skew(omega) - skew(omega_F) R``.
    initial, final : ndarray, shape (3, 3) or None
        Fixed boundary attitudes (None when free).
    r_initial, r_final : ndarray, shape (3,) or None
        Fixed boundary positions (poses; None when free).
    R0, Rf : casadi.SX, shape (3, 3)
        Boundary symbols usable in event constraints and the Mayer cost.
    r0, rf : casadi.SX, shape (3, 1) or None
        Boundary position symbols (poses).
    """

    name: str
    R: ca.SX
    omega: ca.SX
    initial: Optional[np.ndarray] = None
    final: Optional[np.ndarray] = None
    R0: ca.SX = None
    Rf: ca.SX = None
    r: Optional[ca.SX] = None
    velocity: Optional[ca.SX] = None
    frame_rate: Optional[np.ndarray] = None
    r_initial: Optional[np.ndarray] = None
    r_final: Optional[np.ndarray] = None
    r0: Optional[ca.SX] = None
    rf: Optional[ca.SX] = None

    @property
    def is_pose(self) -> bool:
        """True for a pose on SE(3), False for an attitude on SO(3)."""
        return self.r is not None

    def relative_omega(self) -> ca.SX:
        """Angular velocity relative to the reference frame, body axes: ``omega - R^T omega_F``."""
        if self.frame_rate is None:
            return self.omega
        return self.omega - ca.mtimes(self.R.T, ca.DM(self.frame_rate))


#: former name of :class:`Body` (one attitude)
Attitude = Body


@dataclass
class ProblemFunctions:
    """CasADi functions a transcription lifts over its nodes.

    Every pointwise function has the signature ``(x, u, p, t, R)`` with
    ``x`` (nx,1), ``u`` (nu,1), ``p`` (np,1), ``t`` scalar and ``R`` the
    stacked body poses: per body (declaration order) ``vec(R)`` column-major
    (9) and, for a pose, ``r`` (3); zeros(9) without bodies.  Boundary
    functions take the same stacking at t0 (``R0``) and tf (``Rf``).

    Attributes
    ----------
    f : casadi.Function
        ``xdot = f(x, u, p, t, R)``, (nx, 1).
    omega : casadi.Function or None
        Stacked body twists relative to the reference frame
        ``omega(x, u, p, t, R)``: per body ``omega - R^T omega_F`` (3) and,
        for a pose, ``v`` (3); None without bodies.
    lagrange : casadi.Function
        Running cost integrand, scalar.
    path : casadi.Function
        Path constraints ``g(x, u, p, t, R)``, (ng, 1); bounds in
        ``path_lower`` / ``path_upper``.
    boundary : casadi.Function
        ``(x0, xf, t0, tf, p, R0, Rf)`` -> (ne, 1) event constraints; bounds
        ``event_lower`` / ``event_upper``.
    mayer : casadi.Function
        ``(x0, xf, t0, tf, p, R0, Rf)`` -> scalar.
    """

    f: ca.Function
    omega: Optional[ca.Function]
    lagrange: ca.Function
    path: ca.Function
    path_lower: np.ndarray
    path_upper: np.ndarray
    boundary: ca.Function
    event_lower: np.ndarray
    event_upper: np.ndarray
    mayer: ca.Function


class Problem:
    """An optimal-control problem, grid free.

    Parameters
    ----------
    name : str
        Used in reports and JSON output.
    """

    def __init__(self, name: str = "problem"):
        self.name = str(name)
        self._states: list[Variable] = []
        self._controls: list[Variable] = []
        self._params: list[Variable] = []
        self._dyn: dict[str, ca.SX] = {}
        self._path: list[tuple[ca.SX, np.ndarray, np.ndarray]] = []
        self._events: list[tuple[ca.SX, np.ndarray, np.ndarray]] = []
        self._init: dict[str, np.ndarray] = {}
        self._final: dict[str, np.ndarray] = {}
        self._x0_syms: dict[str, ca.SX] = {}
        self._xf_syms: dict[str, ca.SX] = {}
        self._bodies: list[Body] = []
        self.t = ca.SX.sym("t")
        self.t0 = ca.SX.sym("t0")
        self.tf = ca.SX.sym("tf")
        self.t0_value = 0.0
        self.tf_value: Optional[float] = None
        self.tf_bounds = (0.0, np.inf)
        self.tf_guess = 1.0
        self._mayer = ca.SX(0)
        self._lagrange = ca.SX(0)
        self.periodic = False
        #: values known independently of any transcription (reports, compare, tests)
        self.reference = Reference()
        #: what the periodic layer reads about a periodic problem (guesses, fixed parameters, ...)
        self.orbit = OrbitSetup()
        #: named model constants fixed by the builder (e.g. ``{"mu": 0.0121}``), for reports
        self.constants: dict = {}
        #: the problem builder's own typed record (e.g. a slew's inertia and boundary attitudes)
        #: for its helpers; never read by the ocp and periodic layers
        self.data = None

    # ------------------------------------------------------------------ variables
    def _add(self, store, name, n, lower, upper, guess, default_guess=0.0):
        if not isinstance(name, str) or not name:
            raise ValueError(f"`name` must be a non-empty string, got {name!r}")
        if any(v.name == name for v in self._states + self._controls + self._params) or \
                any(b.name == name for b in self._bodies):
            raise ValueError(f"`name` {name!r} is already used")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ValueError(f"Expected `n` to be an integer for {name!r}, got {n!r}")
        n = int(n)
        if n < 1:
            raise ValueError(f"Expected `n` >= 1 for {name!r}, got {n}")
        lo = _as_bounds(lower, n, -np.inf, "lower")
        up = _as_bounds(upper, n, np.inf, "upper")
        if np.any(lo > up):
            raise ValueError(f"`lower` > `upper` for {name!r}: {lo.tolist()} > {up.tolist()}")
        if guess is None:
            g = np.clip(np.full(n, default_guess), lo, up)
        else:
            g = _as_bounds(guess, n, 0.0, "guess")
            _check_within(g, lo, up, f"`guess` of {name!r}")
        offset = sum(v.size for v in store)
        var = Variable(name, ca.SX.sym(name, n), lo, up, g, offset)
        store.append(var)
        return var.sym

    def state(self, name: str, n: int = 1, lower=None, upper=None, guess=None) -> ca.SX:
        """Declare a state block; returns its SX symbol, shape (n, 1)."""
        sym = self._add(self._states, name, n, lower, upper, guess)
        self._x0_syms[name] = ca.SX.sym(name + "_0", int(n))
        self._xf_syms[name] = ca.SX.sym(name + "_f", int(n))
        return sym

    def control(self, name: str, n: int = 1, lower=None, upper=None, guess=None) -> ca.SX:
        """Declare a control block; returns its SX symbol, shape (n, 1)."""
        return self._add(self._controls, name, n, lower, upper, guess)

    def parameter(self, name: str, n: int = 1, lower=None, upper=None, guess=None) -> ca.SX:
        """Declare a static optimisation parameter; returns its SX symbol (n, 1)."""
        return self._add(self._params, name, n, lower, upper, guess)

    def _check_body_name(self, name):
        if not isinstance(name, str) or not name:
            raise ValueError(f"`name` must be a non-empty string, got {name!r}")
        if any(b.name == name for b in self._bodies) or \
                any(v.name == name for v in self._states + self._controls + self._params):
            raise ValueError(f"`name` {name!r} is already used")

    @staticmethod
    def _check_vector3(value, name):
        value = ca.SX(value)
        if value.shape == (1, 3):
            value = value.T
        if value.shape != (3, 1):
            raise ValueError(f"Expected `{name}` to have shape (3, 1), got {value.shape}")
        return value

    @staticmethod
    def _check_frame_rate(frame_rate):
        if frame_rate is None:
            return None
        w = np.asarray(frame_rate, dtype=float).reshape(-1)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"Expected `frame_rate` to be 3 finite numbers, got {frame_rate!r}")
        return w

    def attitude(self, name: str, omega, initial=None, final=None, frame_rate=None) -> ca.SX:
        """Declare an attitude R in SO(3) with ``R' = R skew(omega) - skew(omega_F) R``.

        Parameters
        ----------
        name : str
        omega : casadi.SX, shape (3, 1)
            Body-frame angular velocity as an expression of declared symbols.
        initial, final : array_like, shape (3, 3), optional
            Fixed boundary attitudes (rotation matrices).
        frame_rate : array_like, shape (3,), optional
            Constant angular velocity ``omega_F`` of the reference frame (e.g.
            a Hill frame); ``omega`` is then the inertial body rate.

        Returns
        -------
        casadi.SX, shape (3, 3)
            The symbol R to use in dynamics, costs and constraints.
        """
        self._check_body_name(name)
        omega = self._check_vector3(omega, "omega")
        R = ca.SX.sym(name, 3, 3)
        body = Body(name, R, omega, R0=ca.SX.sym(name + "_0", 3, 3), Rf=ca.SX.sym(name + "_f", 3, 3),
                    frame_rate=self._check_frame_rate(frame_rate))
        Ri = _check_rotation(initial, "initial") if initial is not None else None
        Rf = _check_rotation(final, "final") if final is not None else None
        body.initial, body.final = Ri, Rf
        self._bodies.append(body)
        return R

    def pose(self, name: str, omega, velocity, initial=None, final=None, frame_rate=None):
        """Declare a rigid-body pose (R, r) on SE(3).

        Kinematics ``R' = R skew(omega) - skew(omega_F) R`` and ``r' = R v``
        (``v`` = ``velocity``, body frame; ``r`` in reference-frame
        components).

        Parameters
        ----------
        name : str
        omega : casadi.SX, shape (3, 1), or callable
            Body-frame angular velocity (the inertial body rate when
            ``frame_rate`` is given).  A callable ``(R, r) -> expression``
            receives the pose symbols (e.g. ``lambda R, r: R.T @ w_ref``).
        velocity : casadi.SX, shape (3, 1), or callable
            Body-frame velocity ``v = R^T r'``; a callable ``(R, r) ->
            expression`` receives the pose symbols (e.g. ``lambda R, r:
            R.T @ v`` for a reference-frame velocity state ``v``).
        initial, final : tuple (R, r), optional
            Fixed boundary pose: ``R`` (3, 3) rotation and ``r`` (3,)
            position; either part may be None (free).
        frame_rate : array_like, shape (3,), optional
            Constant angular velocity of the reference frame, its own axes.

        Returns
        -------
        R : casadi.SX, shape (3, 3)
        r : casadi.SX, shape (3, 1)
        """
        self._check_body_name(name)
        R = ca.SX.sym(name + "_R", 3, 3)
        r = ca.SX.sym(name + "_r", 3)
        omega = self._check_vector3(omega(R, r) if callable(omega) else omega, "omega")
        velocity = self._check_vector3(velocity(R, r) if callable(velocity) else velocity, "velocity")
        body = Body(name, R, omega, R0=ca.SX.sym(name + "_R0", 3, 3), Rf=ca.SX.sym(name + "_Rf", 3, 3),
                    r=r, velocity=velocity, frame_rate=self._check_frame_rate(frame_rate),
                    r0=ca.SX.sym(name + "_r0", 3), rf=ca.SX.sym(name + "_rf", 3))
        self._pose_boundary(body, initial, final)
        self._bodies.append(body)
        return R, r

    def set_pose_boundary(self, name: str, initial=None, final=None) -> None:
        """Fix the pose of body ``name`` at t0 and/or tf (tuples ``(R, r)``, parts may be None)."""
        body = self.body(name)
        if not body.is_pose:
            raise ValueError(f"body {name!r} is an attitude, not a pose; use `set_attitude_boundary`")
        self._pose_boundary(body, initial, final)

    @staticmethod
    def _pose_boundary(body, initial, final):
        """Validate both boundary poses, then set them (nothing is set on an error)."""
        new = {}
        for which, value in (("initial", initial), ("final", final)):
            if value is None:
                continue
            if not isinstance(value, (tuple, list)) or len(value) != 2:
                raise ValueError(f"Expected `{which}` to be a tuple (R, r), got {type(value).__name__}")
            Rv, rv = value
            if Rv is not None:
                new[which] = _check_rotation(Rv, which)
            if rv is not None:
                rv = np.asarray(rv, dtype=float).reshape(-1)
                if rv.shape != (3,) or not np.all(np.isfinite(rv)):
                    raise ValueError(f"Expected the `{which}` position to be 3 finite numbers, got {value[1]!r}")
                new["r_" + which] = rv
        for k, v in new.items():
            setattr(body, k, v)

    def set_attitude_boundary(self, initial=None, final=None, name=None) -> None:
        """Fix an attitude at t0 and/or tf (rotation matrices, shape (3, 3)); default the first body."""
        if not self._bodies:
            raise ValueError("no attitude declared; call `attitude()` first")
        body = self._bodies[0] if name is None else self.body(name)
        if initial is not None:
            body.initial = _check_rotation(initial, "initial")
        if final is not None:
            body.final = _check_rotation(final, "final")

    @property
    def bodies(self) -> list[Body]:
        """The declared attitudes and poses, in declaration order."""
        return list(self._bodies)

    def body(self, name: str) -> Body:
        """The attitude or pose called ``name``."""
        for b in self._bodies:
            if b.name == name:
                return b
        raise ValueError(f"unknown body {name!r}; valid: {[b.name for b in self._bodies]}")

    @property
    def attitude_state(self) -> Optional[Body]:
        """The first body when it is the problem's only attitude (None otherwise)."""
        if len(self._bodies) == 1 and not self._bodies[0].is_pose:
            return self._bodies[0]
        return None

    # ------------------------------------------------------------------ time
    def set_time(self, t0: float = 0.0, tf: Optional[float] = None, tf_bounds=None,
                 tf_guess: Optional[float] = None) -> None:
        """Fix the horizon ``[t0, tf]`` or leave ``tf`` free within ``tf_bounds`` (default ``(t0, inf)``)."""
        if not np.isfinite(float(t0)):
            raise ValueError(f"Expected `t0` to be finite, got {t0!r}")
        self.t0_value = float(t0)
        if tf_bounds is None:
            tf_bounds = (self.t0_value, np.inf)
        if tf is not None:
            tf = float(tf)
            if not np.isfinite(tf) or tf <= self.t0_value:
                raise ValueError(f"`tf` must be finite and > t0 = {self.t0_value}, got {tf}")
            self.tf_value = tf
            self.tf_guess = tf
            self.tf_bounds = (tf, tf)
        else:
            lo, hi = (float(b) for b in tf_bounds)
            if not lo < hi:
                raise ValueError(f"`tf_bounds` must be increasing, got {tf_bounds}")
            if lo < self.t0_value:
                raise ValueError(f"`tf_bounds` must not start before t0 = {self.t0_value}, got {tf_bounds}")
            if tf_guess is not None and not lo <= float(tf_guess) <= hi:
                raise ValueError(f"`tf_guess` = {tf_guess} is outside `tf_bounds` = {tf_bounds}")
            self.tf_value = None
            self.tf_bounds = (lo, hi)
            if tf_guess is None:
                tf_guess = lo + 1.0 if np.isinf(hi) else 0.5 * (lo + hi)
            self.tf_guess = float(tf_guess)

    @property
    def free_final_time(self) -> bool:
        return self.tf_value is None

    # ------------------------------------------------------------------ equations
    def _find_state(self, sym) -> Variable:
        if isinstance(sym, str):
            for v in self._states:
                if v.name == sym:
                    return v
        else:
            for v in self._states:
                if v.sym is sym or (isinstance(sym, ca.SX) and v.sym.shape == sym.shape
                                    and ca.is_equal(v.sym, sym, 1)):
                    return v
        raise ValueError(f"`state` {sym} is not a declared state")

    def dynamics(self, state, rhs) -> None:
        """Set ``d state / dt = rhs`` (an expression of declared symbols)."""
        var = self._find_state(state)
        rhs = ca.SX(rhs)
        if rhs.shape == (1, var.size) and var.size > 1:
            rhs = rhs.T
        if rhs.shape != (var.size, 1):
            raise ValueError(f"Expected `rhs` for state {var.name!r} to have shape ({var.size}, 1), got {rhs.shape}")
        if var.name in self._dyn:
            raise ValueError(f"the dynamics of state {var.name!r} are already given (a second `rhs` would "
                             "silently replace the first)")
        self._dyn[var.name] = rhs

    def path_constraint(self, expr, lower=-np.inf, upper=np.inf) -> None:
        """Add ``lower <= expr(x, u, p, t, R) <= upper`` at every node."""
        expr = ca.vec(ca.SX(expr))
        n = int(expr.numel())
        lo, up = _as_bounds(lower, n, -np.inf, "lower"), _as_bounds(upper, n, np.inf, "upper")
        _check_ordered(lo, up)
        self._path.append((expr, lo, up))

    def boundary(self, state, initial=None, final=None) -> None:
        """Fix a state block at t0 and/or tf; NaN entries stay free."""
        var = self._find_state(state)
        if initial is not None:
            v0 = _as_bounds_nan(initial, var.size, "initial")
            _check_within(v0, var.lower, var.upper, f"`initial` value of {var.name!r}")
            self._init[var.name] = v0
        if final is not None:
            vf = _as_bounds_nan(final, var.size, "final")
            _check_within(vf, var.lower, var.upper, f"`final` value of {var.name!r}")
            self._final[var.name] = vf

    def initial(self, state) -> ca.SX:
        """Symbol for the value of a state block at t0 (events, Mayer cost)."""
        return self._x0_syms[self._find_state(state).name]

    def final(self, state) -> ca.SX:
        """Symbol for the value of a state block at tf (events, Mayer cost)."""
        return self._xf_syms[self._find_state(state).name]

    def event_constraint(self, expr, lower=0.0, upper=0.0) -> None:
        """Add ``lower <= expr <= upper`` in boundary symbols (initial/final/t0/tf/p/R0/Rf)."""
        expr = ca.vec(ca.SX(expr))
        n = int(expr.numel())
        lo, up = _as_bounds(lower, n, 0.0, "lower"), _as_bounds(upper, n, 0.0, "upper")
        _check_ordered(lo, up)
        self._events.append((expr, lo, up))

    def minimize_mayer(self, expr) -> None:
        """Add a terminal cost in boundary symbols (e.g. ``problem.tf``)."""
        self._mayer = self._mayer + _scalar_cost(expr)

    def minimize_lagrange(self, expr) -> None:
        """Add a running cost integrand ``L(x, u, p, t, R)`` (integrated over [t0, tf])."""
        self._lagrange = self._lagrange + _scalar_cost(expr)

    # ------------------------------------------------------------------ queries
    @property
    def states(self) -> list[Variable]:
        return list(self._states)

    @property
    def controls(self) -> list[Variable]:
        return list(self._controls)

    @property
    def parameters(self) -> list[Variable]:
        return list(self._params)

    @property
    def nx(self) -> int:
        return sum(v.size for v in self._states)

    @property
    def nu(self) -> int:
        return sum(v.size for v in self._controls)

    @property
    def np(self) -> int:
        return sum(v.size for v in self._params)

    def _stack(self, store, attr):
        if not store:
            return np.zeros(0)
        return np.concatenate([getattr(v, attr) for v in store])

    @property
    def x_lower(self): return self._stack(self._states, "lower")
    @property
    def x_upper(self): return self._stack(self._states, "upper")
    @property
    def x_guess(self): return self._stack(self._states, "guess")
    @property
    def u_lower(self): return self._stack(self._controls, "lower")
    @property
    def u_upper(self): return self._stack(self._controls, "upper")
    @property
    def u_guess(self): return self._stack(self._controls, "guess")
    @property
    def p_lower(self): return self._stack(self._params, "lower")
    @property
    def p_upper(self): return self._stack(self._params, "upper")
    @property
    def p_guess(self): return self._stack(self._params, "guess")

    def _boundary_vector(self, store: dict) -> np.ndarray:
        out = np.full(self.nx, np.nan)
        for v in self._states:
            if v.name in store:
                out[v.slice] = store[v.name]
        return out

    @property
    def x_initial(self) -> np.ndarray:
        """Fixed initial state values, shape (nx,), NaN where free."""
        return self._boundary_vector(self._init)

    @property
    def x_final(self) -> np.ndarray:
        """Fixed final state values, shape (nx,), NaN where free."""
        return self._boundary_vector(self._final)

    def state_slice(self, name: str) -> slice:
        for v in self._states:
            if v.name == name:
                return v.slice
        raise ValueError(f"unknown state {name!r}; valid: {[v.name for v in self._states]}")

    def control_slice(self, name: str) -> slice:
        for v in self._controls:
            if v.name == name:
                return v.slice
        raise ValueError(f"unknown control {name!r}; valid: {[v.name for v in self._controls]}")

    def validate(self) -> None:
        """Check that every state has dynamics; raise ValueError otherwise."""
        if not self._states and not self._bodies:
            raise ValueError("the problem has no states")
        missing = [v.name for v in self._states if v.name not in self._dyn]
        if missing:
            raise ValueError(f"no dynamics given for states {missing}")

    def functions(self) -> ProblemFunctions:
        """Build the CasADi functions a transcription needs (see :class:`ProblemFunctions`)."""
        self.validate()
        x = ca.vertcat(*[v.sym for v in self._states]) if self._states else ca.SX(0, 1)
        u = ca.vertcat(*[v.sym for v in self._controls]) if self._controls else ca.SX(0, 1)
        p = ca.vertcat(*[v.sym for v in self._params]) if self._params else ca.SX(0, 1)
        bodies = self._bodies
        if bodies:
            Rv = ca.vertcat(*[ca.vertcat(ca.vec(b.R), b.r) if b.is_pose else ca.vec(b.R) for b in bodies])
        else:
            Rv = ca.vec(ca.SX.sym("R_unused", 3, 3))
        args = [x, u, p, self.t, Rv]
        names = ["x", "u", "p", "t", "R"]
        xdot = ca.vertcat(*[self._dyn[v.name] for v in self._states]) if self._states else ca.SX(0, 1)
        f = _function("f", args, [xdot], names, ["xdot"], "`rhs` of the dynamics")
        omega = None
        if bodies:
            tw = ca.vertcat(*[ca.vertcat(b.relative_omega(), b.velocity) if b.is_pose else b.relative_omega()
                              for b in bodies])
            omega = _function("omega", args, [tw], names, ["omega"], "a body's `omega` / `velocity`")
        L = _function("L", args, [self._lagrange], names, ["L"], "`expr` of the Lagrange cost")
        if self._path:
            g = ca.vertcat(*[e for e, _, _ in self._path])
            glo = np.concatenate([lo for _, lo, _ in self._path])
            gup = np.concatenate([up for _, _, up in self._path])
        else:
            g, glo, gup = ca.SX(0, 1), np.zeros(0), np.zeros(0)
        path = _function("path", args, [g], names, ["g"], "`expr` of a path constraint")
        x0 = ca.vertcat(*[self._x0_syms[v.name] for v in self._states]) if self._states else ca.SX(0, 1)
        xf = ca.vertcat(*[self._xf_syms[v.name] for v in self._states]) if self._states else ca.SX(0, 1)
        if bodies:
            R0 = ca.vertcat(*[ca.vertcat(ca.vec(b.R0), b.r0) if b.is_pose else ca.vec(b.R0) for b in bodies])
            Rf = ca.vertcat(*[ca.vertcat(ca.vec(b.Rf), b.rf) if b.is_pose else ca.vec(b.Rf) for b in bodies])
        else:
            R0 = ca.vec(ca.SX.sym("R0_unused", 3, 3))
            Rf = ca.vec(ca.SX.sym("Rf_unused", 3, 3))
        bargs = [x0, xf, self.t0, self.tf, p, R0, Rf]
        bnames = ["x0", "xf", "t0", "tf", "p", "R0", "Rf"]
        if self._events:
            e = ca.vertcat(*[e for e, _, _ in self._events])
            elo = np.concatenate([lo for _, lo, _ in self._events])
            eup = np.concatenate([up for _, _, up in self._events])
        else:
            e, elo, eup = ca.SX(0, 1), np.zeros(0), np.zeros(0)
        boundary = _function("events", bargs, [e], bnames, ["e"], "`expr` of an event constraint")
        mayer = _function("mayer", bargs, [self._mayer], bnames, ["M"], "`expr` of the Mayer cost")
        return ProblemFunctions(f, omega, L, path, glo, gup, boundary, elo, eup, mayer)

    def __repr__(self) -> str:
        return (f"Problem({self.name!r}, nx={self.nx}, nu={self.nu}, np={self.np}, "
                f"bodies={[b.name for b in self._bodies]}, "
                f"tf={'free' if self.free_final_time else self.tf_value})")


def _as_bounds_nan(value, n, name):
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n:
        raise ValueError(f"Expected `{name}` to have {n} entries, got {arr.size}")
    return arr


def _check_rotation(R, name, tol=1e-9) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"Expected `{name}` attitude to have shape (3, 3), got {R.shape}")
    dev = np.linalg.norm(R.T @ R - np.eye(3))
    if not np.isfinite(dev) or dev > tol:
        raise ValueError(f"`{name}` attitude is not orthogonal: ||R^T R - I|| = {dev:.1e} > {tol:.0e}")
    if np.linalg.det(R) < 0:
        raise ValueError(f"`{name}` attitude has det(R) = {np.linalg.det(R):.3f} < 0 (a reflection)")
    return R


def _function(name, args, outs, in_names, out_names, what) -> ca.Function:
    """``casadi.Function``, with CasADi's "variables [...] are free" turned into a ValueError
    that says which expression uses symbols the problem did not declare."""
    try:
        return ca.Function(name, args, outs, in_names, out_names)
    except RuntimeError as exc:
        msg = str(exc)
        if "are free" not in msg:
            raise
        i, j = msg.find("variables ["), msg.find("] are free")
        free = msg[i + len("variables "):j + 1] if 0 <= i < j else "(see CasADi)"
        raise ValueError(f"{what} uses symbols the problem did not declare: {free}; declare them with "
                         "state(), control() or parameter()") from None


def _check_within(value, lo, up, what):
    """Finite entries of ``value`` within ``[lo, up]``, else a ValueError naming the entries."""
    v = np.asarray(value, float)
    bad = np.flatnonzero(np.isfinite(v) & ((v < lo) | (v > up)))
    if bad.size:
        raise ValueError(f"{what} lies outside [lower, upper] at entries {bad.tolist()}: "
                         f"{v[bad].tolist()} not in [{np.asarray(lo)[bad].tolist()}, {np.asarray(up)[bad].tolist()}]")


def _check_ordered(lo, up):
    """``lower <= upper`` entry by entry, else a ValueError naming both."""
    bad = np.flatnonzero(np.asarray(lo, float) > np.asarray(up, float))
    if bad.size:
        raise ValueError(f"`lower` > `upper` at entries {bad.tolist()}")


def _scalar_cost(expr):
    e = ca.SX(expr)
    if e.numel() != 1:
        raise ValueError(f"Expected `expr` (a cost) to be a scalar, got shape {e.shape}")
    return e
