"""A periodic solution found by harmonic balance (:class:`PeriodicSolution`): interpolants,
harmonic content, DOP853 re-integration check, JSON record."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Optional

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from spectraltraj.basis import Fourier
from spectraltraj.interpolation import interpolate
from spectraltraj.kinematics import exp_so3, skew
from spectraltraj.ocp.verification import Verification

from .stability import multiplier_pairs

if TYPE_CHECKING:  # pragma: no cover
    from .transcription import Transcription

__all__ = ["PeriodicSolution"]


@dataclass
class PeriodicSolution:
    """A periodic solution found by :class:`FourierCollocation`.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Collocation times ``t0 + span T j / M``.
    x : ndarray, shape (M, nx)
    R : ndarray, shape (M, 3, 3) or None
        Node attitudes; with a precession axis these are the periodic factors Q_j
        (``R(t) = exp(nu t skew(a)) Q(t)``, use :meth:`attitude`).
    q : ndarray, shape (M, 4) or None
        Node quaternions (quaternion metrics).
    period : float
        The problem's period ``T`` (``tf - t0``; a forcing period stays one).
    orbit_period : float
        Period of the orbit, ``orbit_span T`` (see :attr:`Transcription.orbit_span`).
    params : dict
        All problem parameters (fixed and solved for).
    success : bool
        Converged **and** verified periodic.
    reason : str or None
        Why ``success`` is False.
    residual : float
        Max-norm of the collocation equations.
    defect : float or None
        Closure of the orbit re-integrated with DOP853 (rtol 1e-12) in 8 segments
        (see :meth:`verify`).
    """

    problem: object
    transcription: Transcription
    z: np.ndarray
    pfix: np.ndarray
    x: np.ndarray
    R: Optional[np.ndarray]
    q: Optional[np.ndarray]
    period: float
    params: dict
    nu: float
    residual: float
    iterations: int
    status: str
    success: bool
    reason: Optional[str]
    solve_time: float
    axis: Optional[np.ndarray] = None
    u: Optional[np.ndarray] = None
    defect: Optional[float] = None
    floquet: Optional[np.ndarray] = None
    extra: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- basics
    @property
    def points(self) -> int:
        return self.transcription.M

    @property
    def span(self) -> float:
        return self.transcription.span * self.period

    @property
    def orbit_period(self) -> float:
        """Period of the orbit: ``orbit_span * period`` (``2 T`` for a period-doubled
        response on a span-2 grid; the problem's period ``T`` otherwise)."""
        return getattr(self.transcription, "orbit_span", 1) * self.period

    @property
    def physical_period(self) -> float:
        """The period in the problem's own time: the parameter ``problem.orbit.period_parameter`` when
        the problem declares one (a time-regularised problem, whose transcription period is in
        the new independent variable), else :attr:`orbit_period`."""
        name = self.problem.orbit.period_parameter
        if name is not None and name in self.params:
            return float(self.params[name])
        return self.orbit_period

    @property
    def t(self) -> np.ndarray:
        return self.problem.t0_value + self.span * np.arange(self.points) / self.points

    @property
    def basis(self) -> Fourier:
        return Fourier(self.points, period=self.span)

    def __call__(self, t) -> np.ndarray:
        """Trigonometric interpolant of the states, shape (len(t), nx)."""
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        return self.basis.interpolation_matrix(t) @ self.x

    def attitude(self, t) -> np.ndarray:
        """Attitude at times ``t`` (matrix-metric interpolation of the node attitudes and,
        with a precession axis, the factor ``exp(nu t skew(a))``), shape (len(t), 3, 3)."""
        if self.R is None:
            raise ValueError("the problem has no attitude")
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        Q = np.asarray(interpolate(self.basis, self.R, scheme="matrix")(t))
        ax = self.axis
        if ax is not None:
            Q = np.stack([exp_so3(self.nu * tk * ax) @ Qk for tk, Qk in zip(t, Q)])
        return Q

    def coefficients(self) -> np.ndarray:
        """Real Fourier coefficients of the node states, shape (M, nx) (basis layout)."""
        return self.basis.to_coefficients(self.x)

    def harmonic_content(self) -> np.ndarray:
        """Magnitude of each harmonic, max over states, relative to the largest harmonic
        (``|a_l, b_l|`` for l = 0..H), shape (H + 1,)."""
        c = self.coefficients()
        M = self.points
        K = (M - 1) // 2
        mags = [np.max(np.abs(c[0]))]
        for l in range(1, K + 1):
            mags.append(np.max(np.hypot(c[2 * l - 1], c[2 * l])))
        if M % 2 == 0:
            mags.append(np.max(np.abs(c[-1])))
        mags = np.array(mags)
        return mags / max(np.max(mags[1:]) if mags.size > 1 else 1.0, 1e-300)

    @property
    def spectral_tail(self) -> float:
        """Relative size of the highest harmonic (accuracy estimate of the truncation)."""
        return float(self.harmonic_content()[-1])

    def amplitude(self, index: Optional[int] = None, samples: int = 2001) -> float:
        """max |x_index| over the grid's span (``span`` periods; dense trigonometric interpolant)."""
        if index is None:
            index = int(self.problem.orbit.amplitude_state)
        from scipy.optimize import minimize_scalar
        tt = self.problem.t0_value + np.linspace(0, self.span, samples, endpoint=False)
        vals = np.abs(self(tt)[:, index])
        k = int(np.argmax(vals))
        h = self.span / samples
        g = lambda s: -abs(float(self(np.array([s]))[0, index]))
        res = minimize_scalar(g, bounds=(tt[k] - h, tt[k] + h), method="bounded",
                              options={"xatol": 1e-12 * max(1.0, self.span)})
        return float(max(vals[k], -res.fun))

    # ---------------------------------------------------------------- verification
    def parameter_vector(self) -> np.ndarray:
        """All problem parameters (fixed and solved for) as the problem's vector, shape (np,)."""
        pr = self.problem
        p = np.zeros(pr.np)
        for v in pr.parameters:
            p[v.slice] = self.params[v.name]
        return p

    def rhs_expression(self) -> dict:
        """The full right-hand side as SX at the solution's parameters (one builder for the
        re-integration and the linearisation of :mod:`~spectraltraj.periodic.stability`).

        Returns
        -------
        dict
            ``t`` (SX 1), ``x`` (SX nx), ``r`` (SX 9, column-major attitude), ``u`` (SX nu),
            ``y`` (the integrated state: ``x``, or ``[x; r]`` with an attitude), ``f`` (state
            derivative), ``omega`` (body rate or None), ``rhs`` (``y'``).
        """
        fns, pr = self.transcription.fns, self.problem
        p = self.parameter_vector()
        xs, rs, ts, us = ca.SX.sym("x", pr.nx), ca.SX.sym("r", 9), ca.SX.sym("t"), ca.SX.sym("u", pr.nu)
        f = fns.f(xs, us, p, ts, rs)
        w = None
        y, rhs = xs, f
        if self.R is not None:
            w = fns.omega(xs, us, p, ts, rs)
            y = ca.vertcat(xs, rs)
            rhs = ca.vertcat(f, ca.vec(ca.mtimes(ca.reshape(rs, 3, 3), skew(w))))
        return dict(t=ts, x=xs, r=rs, u=us, y=y, f=f, omega=w, rhs=rhs)

    def rhs(self):
        """numpy right-hand side ``(t, y)`` of the states (and attitude, 9 column-major
        entries after the states when the problem has one) at the solution's parameters."""
        e = self.rhs_expression()
        F = ca.Function("rhs", [e["t"], e["y"], e["u"]], [e["rhs"]])
        if self.problem.nu:  # controls: trigonometric interpolant of the node controls
            return lambda t, y: np.asarray(F(t, y, self.control(np.array([t]))[0])).ravel()
        return lambda t, y: np.asarray(F(t, y, np.zeros(0))).ravel()

    def control(self, t) -> np.ndarray:
        """Trigonometric interpolant of the node controls, shape (len(t), nu)."""
        if self.u is None:
            raise ValueError("the problem has no controls")
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        return self.basis.interpolation_matrix(t) @ self.u

    def initial_value(self) -> np.ndarray:
        """State (and attitude) at t0 as a flat vector for integration."""
        y = self.x[0].copy()
        if self.R is not None:
            y = np.r_[y, self.R[0].T.ravel()]
        return y

    def verify(self, rtol: float = 1e-12, atol: float = 1e-12, segments: int = 8) -> Verification:
        """Re-integrate the orbit with DOP853 and set ``defect``; ``success = False`` if it
        exceeds the method's ``verify_tol``.

        The period of the orbit (:attr:`orbit_period`) is cut into ``segments`` equal pieces;
        each is integrated from the trigonometric interpolant (node 0 for the first) and must
        land on the start of the next one, the last on ``x(0)`` (and ``exp(nu T skew(a)) R(0)``).  ``defect`` is the
        largest mismatch.  Short segments keep the check meaningful for strongly unstable
        orbits, where one-period closure amplifies the collocation error by the largest
        Floquet multiplier.

        Returns
        -------
        spectraltraj.ocp.verification.Verification
            The record every ``verify()`` of the package returns: ``max_defect`` (= ``closure_defect``
            = ``defect``), ``segment_errors`` (S,) the mismatch at the end of each piece,
            ``tolerance`` = ``verify_tol``, ``success``, ``reason``.
        """
        T = self.orbit_period
        t0 = self.problem.t0_value
        S = max(1, int(segments))
        tk = t0 + T * np.arange(S) / S
        Y = self(tk)
        if self.R is not None:
            Ra = self.attitude(tk)
            Ra[0] = self.attitude(np.array([t0]))[0] if self.axis is not None else self.R[0]
            Y = np.hstack([Y, np.transpose(Ra, (0, 2, 1)).reshape(S, 9)])
        Y[0] = self.initial_value()
        end = Y[0].copy()
        nx = self.problem.nx
        if self.R is not None and self.axis is not None:
            Rend = exp_so3(self.nu * T * self.axis) @ self.R[0]
            end[nx:] = Rend.T.ravel()
        targets = np.vstack([Y[1:], end[None, :]])
        # the S pieces are integrated together, as one stacked system in the local time
        # tau in [0, T / S] (one mapped CasADi call per right-hand side evaluation instead of S:
        # the Python call overhead is most of the cost); DOP853's error norm is the RMS over
        # all components, so the tolerances are divided by sqrt(S) to keep each piece's own
        # error where an integration of it alone would put it
        e = self.rhs_expression()
        F = ca.Function("rhs", [e["t"], e["y"], e["u"]], [e["rhs"]]).map(S)
        ny, nu = Y.shape[1], self.problem.nu

        def stacked(tau, y):
            tt = tk + tau
            U = self.control(tt).T if nu else np.zeros((0, S))
            return np.asarray(F(tt[None, :], y.reshape(S, ny).T, U)).T.ravel()
        tol = self.transcription.method.verify_tol
        seg, ok = np.full(S, np.inf), True
        try:
            sq = np.sqrt(S)
            sol = solve_ivp(stacked, (0.0, T / S), Y.ravel(), method="DOP853", rtol=rtol / sq, atol=atol / sq)
            ok = bool(sol.success)
            seg = np.max(np.abs(sol.y[:, -1].reshape(S, ny) - targets), axis=1)
        except Exception as exc:  # pragma: no cover - integrator failure
            self.defect, self.success, self.reason = np.inf, False, f"re-integration failed: {exc}"
            return Verification(success=False, max_defect=np.inf, segment_errors=seg, rtol=rtol, tolerance=tol,
                                closure_defect=np.inf, reason=self.reason)
        d = float(np.max(seg)) if ok else np.inf
        self.defect = d
        reason = None
        if not ok or not d <= tol:
            self.success = False
            reason = self.reason = (f"not periodic: the re-integrated orbit misses closure by {d:.2e} "
                                    f"(> {tol:.0e})")
        return Verification(success=bool(ok and d <= tol), max_defect=d, segment_errors=seg, rtol=rtol,
                            tolerance=tol, closure_defect=d, reason=reason)

    def to_dict(self) -> dict:
        """JSON-ready record (keys of the ``spectraltraj periodic`` command)."""
        out = {
            "problem": self.problem.name,
            "params": self.params,
            "points": self.points,
            "period": self.physical_period,
            "amplitude": self.amplitude() if np.all(np.isfinite(self.x)) else None,  # problem.orbit.amplitude_state
            "residual": self.residual,
            "success": bool(self.success),
            "reason": self.reason,
            "defect": self.defect,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "spectral_tail": self.spectral_tail if np.all(np.isfinite(self.x)) else None,
            "harmonic_content": self.harmonic_content().tolist() if np.all(np.isfinite(self.x)) else None,
        }
        if self.orbit_period != self.period:
            out["orbit_period"] = self.orbit_period
        if self.floquet is not None:
            out["floquet_multipliers"] = multiplier_pairs(self.floquet)
            out["stable"] = self.extra.get("stable")
        if self.R is not None:
            out["attitude"] = self.transcription.att_kind
        out.update({k: v for k, v in self.extra.items() if k not in out})
        return out
