"""Pseudo-arclength continuation of periodic solutions in one parameter.

The harmonic-balance equations ``r(z, lam) = 0`` (``z`` the unknowns of
:class:`~spectraltraj.periodic.collocation.Transcription`, ``lam`` one fixed problem
parameter) are continued along their solution curve in ``y = (z, lam)``:

* tangent ``v``: the null vector of ``[dr/dz, dr/dlam]`` (smallest right singular vector)
  in the scaled norm ``|y|^2 = sum_X z^2 / M + sum_rest z^2 + lam^2``, oriented along the
  previous tangent (first: towards ``stop``);
* predictor ``y + ds v``; corrector: Newton on ``r = 0`` and ``v . (y - y_pred) = 0``;
* grid refinement (M -> 2M + 1) when a point fails its re-integration check;
* step control: ``ds`` grows by 1.5 after a fast corrector (<= 3 iterations), shrinks by 0.7
  after a slow one and is halved after a failure (down to ``ds_min``);
* folds: sign change of the ``lam`` component of the tangent between two points;
* bifurcations (``detect``): folds, branch points, period doublings and Neimark-Sacker points
  detected by test functions, refined and classified (:mod:`.bifurcation`), in
  ``Branch.bifurcations``; ``switch_at`` starts on the branch bifurcating at a branch point
  or on the period-doubled branch (forced problems: on a grid over two forcing periods);
* stability of every point by Hill's method (default) or
  :func:`~spectraltraj.periodic.stability.floquet_multipliers`; the integral phase condition is re-referenced to the last point.

The last point is placed exactly at ``stop`` by a natural-parameter solve when the branch
crosses it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import scipy.sparse as sp

from .collocation import FourierCollocation, PeriodicSolution, sparse_solve
from .config import MAX_POINTS
from .stability import floquet_multipliers, hill_exponents, is_stable, trivial_multipliers

__all__ = ["continuation", "Branch"]


@dataclass
class Branch:
    """A continued branch of periodic solutions.

    Attributes
    ----------
    parameter : str
    points : list of PeriodicSolution
        In branch order; ``point.extra`` holds ``parameter_value``, ``stable``, ``fold``.
    folds : list of int
        Indices of points right after a fold (turning point in the parameter).
    success : bool
        True if the branch reached ``stop``.
    reason : str or None
    bifurcations : list of BifurcationPoint
        Detected and refined bifurcations in branch order (folds included, as type "fold").
    """

    parameter: str
    points: list
    folds: list
    success: bool
    reason: Optional[str]
    solve_time: float = 0.0
    bifurcations: list = field(default_factory=list)

    @property
    def values(self) -> np.ndarray:
        return np.array([p.extra["parameter_value"] for p in self.points])

    @property
    def amplitudes(self) -> np.ndarray:
        return np.array([p.amplitude() for p in self.points])

    @property
    def stable(self) -> np.ndarray:
        return np.array([bool(p.extra.get("stable")) for p in self.points])

    def records(self) -> list:
        return [p.to_dict() for p in self.points]

    def to_dict(self) -> dict:
        """JSON-ready record: parameter, success, reason, the points' records, the fold values
        and ``bifurcations`` (:meth:`BifurcationPoint.to_dict`)."""
        return {"parameter": self.parameter, "success": bool(self.success), "reason": self.reason,
                "solve_time": self.solve_time, "points": self.records(),
                "folds": [float(self.values[i]) for i in self.folds],
                "bifurcations": [b.to_dict() for b in self.bifurcations]}

    def plot(self, path=None, ax=None, measure: str = "amplitude"):
        """Branch plot: ``measure`` ("amplitude": max |x_k| with k = problem.orbit.amplitude_state,
        or "period") against the parameter; stable parts solid, unstable dashed, folds and the
        other bifurcations (BP, PD, NS) marked."""
        import matplotlib.pyplot as plt
        own = ax is None
        if own:
            fig, ax = plt.subplots(figsize=(6, 4))
        lam, st = self.values, self.stable
        if measure == "period":
            amp, ylabel = np.array([p.physical_period for p in self.points]), "period"
        else:
            k = int(self.points[0].problem.orbit.amplitude_state) if self.points else 0
            amp, ylabel = self.amplitudes, f"amplitude max |x{k + 1}|"
        first = {True: True, False: True}
        i = 0
        while i < len(lam):
            j = i
            while j + 1 < len(lam) and st[j + 1] == st[i]:
                j += 1
            sl = slice(i, min(j + 2, len(lam)))
            lab = ("stable" if st[i] else "unstable") if first[bool(st[i])] else None
            first[bool(st[i])] = False
            ax.plot(lam[sl], amp[sl], "-" if st[i] else "--", color="C0" if st[i] else "C3", label=lab)
            i = j + 1
        if self.folds:
            ax.plot(lam[self.folds], amp[self.folds], "kx", label="fold")
        marks = {"branch-point": ("o", "BP"), "period-doubling": ("s", "PD"), "neimark-sacker": ("^", "NS")}
        for kind, (mk, lab) in marks.items():
            pts = [b for b in self.bifurcations if b.type == kind]
            if pts:
                val = [b.period if measure == "period" else b.solution.amplitude(k) for b in pts]
                ax.plot([b.value for b in pts], val, mk, mfc="none", color="k", label=lab)
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(ylabel)
        ax.legend()
        ax.grid(True, alpha=0.3)
        if own and path is not None:
            fig.tight_layout()
            fig.savefig(path, dpi=120)
            plt.close(fig)
        return ax


def _stability(sol: PeriodicSolution, how: Optional[str]):
    if how is None or not sol.success:
        return
    if how == "hill":
        mult = hill_exponents(sol)[1]
    else:
        mult = floquet_multipliers(sol)
    sol.floquet = mult
    sol.extra["stable"] = is_stable(mult, sol.transcription.autonomous, trivial=trivial_multipliers(sol))
    sol.extra["stability_method"] = how


def _scale(tr) -> np.ndarray:
    """Square roots of the weights of the scaled norm on y = (z, lam)."""
    w = np.ones(tr.nz + 1)
    w[tr.slices["X"]] = 1.0 / tr.M
    if "A" in tr.slices:
        w[tr.slices["A"]] = 1.0 / tr.M
    return np.sqrt(w)


class _Curve:
    """The continuation equations ``r(z, lam) = 0`` of one transcription in ``y = (z, lam)``:
    extended Jacobian, tangent, corrector and unpacking (used by :func:`continuation` and by
    the refinement in :mod:`.bifurcation`).  ``scale`` holds the square roots of the weights
    of the scaled norm; tangents are unit vectors in the scaled coordinates ``scale * y``."""

    def __init__(self, tr, parameter: str, max_corrector: int = 8, direction: float = 1.0):
        self.parameter = parameter
        self.max_corrector = int(max_corrector)
        self.direction = float(direction)
        self.set_transcription(tr)

    def set_transcription(self, tr, pfix=None):
        k = 0
        for v in tr.fixed_params:
            if v.name == self.parameter:
                break
            k += v.size
        else:
            raise ValueError(f"parameter {self.parameter!r} is an unknown of the problem, not a continuation parameter")
        self.tr, self.k = tr, k
        self.pfix = (tr.pfix_value if pfix is None else np.asarray(pfix, float)).copy()
        self.scale = _scale(tr)
        self.tol = tr.method.tol
        self.autonomous = tr.autonomous

    def pf(self, lam) -> np.ndarray:
        pf = self.pfix.copy()
        pf[self.k] = lam
        return pf

    def full(self, y, xref):
        """Residual (nr,) and extended Jacobian ``[dr/dz, dr/dlam]`` (sparse, (nr, nz + 1))."""
        r, Jz, Jp = self.tr.jacobians(y[:-1], self.pf(y[-1]), xref)
        return r, sp.hstack([Jz, sp.csc_matrix(Jp[:, self.k:self.k + 1])]).tocsc()

    def scaled_jacobian(self, y, xref):
        return (self.full(y, xref)[1] @ sp.diags(1.0 / self.scale)).tocsc()

    def tangent(self, y, xref, v_prev=None) -> np.ndarray:
        """Unit tangent (scaled coordinates): bordered system ``[J S^-1; v_prev^T] v = [0; 1]``
        (first point: ``v_prev = e_lam`` towards ``stop``), normalised."""
        Js = self.scaled_jacobian(y, xref)
        if v_prev is None:
            v_prev = np.zeros(self.tr.nz + 1)
            v_prev[-1] = self.direction
        A = sp.vstack([Js, sp.csr_matrix(v_prev[None, :])]).tocsc()
        rhs = np.zeros(A.shape[0])
        rhs[-1] = 1.0
        v = sparse_solve(A, rhs)
        return v / np.linalg.norm(v)

    def correct(self, yp, v, xref, start=None, max_iter: Optional[int] = None):
        """Newton on ``r = 0`` and ``v . (S y - yp) = 0`` from ``start`` (default ``yp``; both
        scaled ``yp``, unscaled ``start``), at most ``max_iter`` (default ``max_corrector``)
        iterations.  Returns (y, converged, iterations)."""
        sq, tol = self.scale, self.tol
        yc = yp / sq if start is None else np.array(start, float)
        ok = False
        it = 0
        for it in range(1, (self.max_corrector if max_iter is None else int(max_iter)) + 1):
            r, J = self.full(yc, xref)
            g = np.r_[r, v @ (sq * yc - yp)]
            if np.max(np.abs(g)) <= tol:
                ok = True
                it -= 1
                break
            JJ = sp.vstack([J, sp.csr_matrix((v * sq)[None, :])]).tocsc()
            if not np.all(np.isfinite(JJ.data)) or not np.all(np.isfinite(g)):
                break
            dy = sparse_solve(JJ, -g)
            yc = yc + dy
            if np.max(np.abs(dy)) < 1e-14 * (1 + np.max(np.abs(yc))):
                r, _ = self.full(yc, xref)
                ok = np.max(np.abs(r)) <= 1e3 * tol
                break
        return yc, ok, it

    def unpack(self, y, xref, iterations: int = 0) -> PeriodicSolution:
        """The orbit at ``y`` (not verified); ``extra['parameter_value']`` set."""
        pf = self.pf(y[-1])
        r = np.asarray(self.tr.residual(y[:-1], pf, xref)).ravel()
        sol = self.tr.unpack(np.array(y[:-1]), pf, residual=float(np.max(np.abs(r))), iterations=iterations,
                             status="converged", success=True, reason=None, solve_time=0.0)
        sol.extra["parameter_value"] = float(y[-1])
        return sol


def _regrid(curve, sol, lam):
    """``sol`` (a point of the branch on the previous grid) re-solved on ``curve``'s grid at
    ``lam``: (y, xref, solution) or None."""
    tr = curve.tr
    z = tr.initial_guess(sol)
    xref = z[tr.slices["X"]].copy()
    z, res, it, st = tr.newton(z, pfix=curve.pf(lam), xref=xref)
    if st != "converged":
        return None
    y = np.r_[z, lam]
    return y, xref, curve.unpack(y, xref, it)


class _DoubledGuess:
    """A guess of period 2T for :meth:`Transcription.initial_guess`: the T-orbit ``sol`` on the
    doubled span plus ``eps`` times a T-antiperiodic ``mode``.  ``period`` is ``2 sol.period``
    (an autonomous orbit on a grid of the same span) or, with ``forced``, ``sol.period`` (the
    problem's period stays the forcing period; the grid has twice the span)."""

    def __init__(self, sol, mode=None, eps: float = 0.0, forced: bool = False):
        self._sol, self._mode, self._eps = sol, mode, float(eps)
        self.period = sol.period if forced else 2 * sol.period
        self.params = dict(sol.params)
        self.nu, self.R, self.u, self.axis = sol.nu, None, None, sol.axis

    def __call__(self, t):
        x = self._sol(t)
        return x if self._mode is None or self._eps == 0 else x + self._eps * self._mode(t)


def _doubled_mode(point, M2: int) -> np.ndarray:
    """The -1 Floquet mode ``point.direction`` (M, nx) at the nodes of the orbit's period T_o,
    extended T_o-antiperiodically to ``[T_o, 2 T_o)`` (the negative) and resampled by
    trigonometric interpolation (2M nodes over 2 T_o) at ``M2`` equispaced points of
    ``[0, 2 T_o)``, shape (M2, nx)."""
    from spectraltraj.basis import Fourier
    sol0 = point.solution
    d = np.asarray(point.direction, float)
    M, nx = sol0.points, sol0.problem.nx
    if d.shape != (M, nx):
        raise ValueError(f"`switch_at`.direction of a period doubling has shape {d.shape}, expected {(M, nx)} "
                         f"(the -1 Floquet mode at the orbit's nodes)")
    if not np.all(np.isfinite(d)) or not np.any(d):
        raise ValueError("`switch_at`.direction of a period doubling is zero or not finite (expected the -1 "
                         "Floquet mode at the orbit's nodes)")
    T2 = 2 * sol0.orbit_period
    basis = Fourier(2 * M, period=T2)
    return basis.interpolation_matrix(T2 * np.arange(M2) / M2) @ np.vstack([d, -d])


def _switch_start(point, parameter, direction_sign, eps, stability, max_corrector):
    """First point of the branch that bifurcates at ``point``: (curve, y, v, xref, solution) or a
    failure reason (str)."""
    sol0 = point.solution
    tr = sol0.transcription
    if point.type == "branch-point":
        curve = _Curve(tr, parameter, max_corrector)
        curve.set_transcription(tr, sol0.pfix)
        y0 = np.r_[sol0.z, point.value]
        d = np.asarray(point.direction, float)
        if d.shape != y0.shape:
            raise ValueError(f"`switch_at`.direction has shape {d.shape}, expected {y0.shape} (the (z, lam) space "
                             f"of the point's transcription)")
    else:  # period doubling: the 2T orbit
        if tr.has_att or tr.problem.nu:
            raise ValueError("`switch_at` of type 'period-doubling' needs a problem without attitude or controls")
        if parameter == tr.problem.orbit.period_parameter:
            raise ValueError(f"`switch_at`: a period doubling of a family continued in its period {parameter!r} "
                             "cannot be followed in the same parameter (the doubled orbit has twice the period); "
                             "continue the family in another parameter (e.g. the Jacobi constant) and switch there")
        # autonomous (period free): an ordinary orbit of period ~2T of the same problem, on a
        # grid of the same span; otherwise (forced: the period is tied to the forcing by the
        # events) the problem's period stays T and the grid covers twice the span
        forced = not (tr.autonomous and tr.free_T)
        m = tr.method
        M2 = 2 * tr.M + 1
        span = getattr(tr, "orbit_span", 1)
        method2 = m.with_points(M2).with_span(2 * span if forced else span)
        tr2 = method2.transcribe(sol0.problem, fixed={parameter: float(point.value)})
        curve = _Curve(tr2, parameter, max_corrector)
        curve.set_transcription(tr2, sol0.pfix)
        z2 = tr2.initial_guess(_DoubledGuess(sol0, forced=forced))
        y0 = np.r_[z2, point.value]
        X2 = _doubled_mode(point, M2)
        d = np.zeros_like(y0)
        d[tr2.slices["X"]] = X2.ravel()
    sq = curve.scale
    xref = y0[curve.tr.slices["X"]].copy()
    ds_vec = sq * d * float(direction_sign)
    ds_vec /= np.linalg.norm(ds_vec)
    step = float(eps)
    for _ in range(6):
        y1, ok, it = curve.correct(sq * y0 + step * ds_vec, ds_vec, xref)
        if ok:
            sol = curve.unpack(y1, xref, it)
            sol.verify()
            if sol.success:
                xr = sol.x.ravel().copy()
                v = curve.tangent(y1, xr, ds_vec)
                if v @ ds_vec < 0:
                    v = -v
                sol.extra["fold"] = False
                _stability(sol, stability)
                return curve, y1, v, xr, sol
        step *= 0.5
    return f"no point found on the bifurcating branch within {eps:.2e} (scaled) of {parameter} = {point.value:.10g}"


def continuation(problem, parameter: str, start: Optional[float], stop: float,
                 method: Optional[FourierCollocation] = None, guess=None, steps: int = 40,
                 ds: Optional[float] = None, ds_max: Optional[float] = None, max_points: Optional[int] = None,
                 stability: Optional[str] = "hill", max_corrector: int = 8, refine: int = 2,
                 detect=True, switch_at=None, switch_direction: int = 1,
                 switch_step: Optional[float] = None) -> Branch:
    """Continue a periodic solution of ``problem`` in ``parameter`` from ``start`` to ``stop``.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
    parameter : str
        Name of a (scalar) problem parameter.
    start, stop : float
        ``start`` may be None with ``switch_at`` (it is the point's value).
    method : FourierCollocation, optional
    guess : PeriodicSolution, optional
        Guess for the first point (default: the problem's guess).
    steps : int
        Initial step ``ds = |stop - start| / steps`` (scaled arclength); ``ds_max = 4 ds``.
    max_points : int, optional
        Default ``20 * steps``.
    stability : {"hill", "floquet", None}
        How the multipliers of every point are computed (Hill's method needs no
        integration; every point is still re-integrated once to verify its closure).
    max_corrector : int
    refine : int
        How many times (over the whole branch) the grid may be refined (M -> 2M + 1) when a
        point -- the first one included -- converges but does not pass verification.
    detect : bool or iterable of str
        Bifurcation types to detect, refine and report in ``Branch.bifurcations``
        (:data:`~.bifurcation.BIFURCATION_TYPES`; True: all, "neimark-sacker" skipped for a
        conservative problem; False: none, only ``Branch.folds`` by the tangent).  Across a step
        where the grid was refined, the previous point is re-solved on the finer grid so that the
        test functions are compared (and refined) on one grid.
    switch_at : BifurcationPoint, optional
        Start on the branch bifurcating at this point (a "branch-point", or a
        "period-doubling": the 2T orbit on a grid of 2M + 1 points -- of the same span for an
        autonomous problem, whose period becomes ~2T; of twice the span for a forced one, whose
        period stays the forcing period T, ``FourierCollocation(span=2)``, with the guess the
        T-orbit sampled on the doubled span plus a multiple of the -1 Floquet mode):
        step ``switch_step`` (default ``ds``) off the old branch along
        ``switch_direction * point.direction``, correct on the hyperplane orthogonal to it, then
        ordinary continuation towards ``stop`` (which the new branch need not reach: a
        supercritical branch goes its own way; bound it with ``max_points``).  The problem and
        grid are the point's (``point.solution.transcription``; ``method`` is not used), the first
        point of the new branch is ``Branch.points[0]``.
    switch_direction : {+1, -1}
    switch_step : float, optional

    Returns
    -------
    Branch
    """
    from .bifurcation import (BifurcationPoint, changed, is_conservative, parse_detect, refine as refine_point,
                              test_values)
    kinds = parse_detect(detect)
    names = [v.name for v in problem.parameters]
    if parameter not in names:
        raise ValueError(f"unknown continuation parameter {parameter!r}; valid: {names}")
    var = problem.parameters[names.index(parameter)]
    if var.size != 1:
        raise ValueError(f"continuation parameter {parameter!r} must be scalar, has {var.size} entries")
    if switch_at is not None:
        if not isinstance(switch_at, BifurcationPoint):
            raise ValueError(f"Expected `switch_at` to be a BifurcationPoint, got {type(switch_at).__name__}")
        if switch_at.type not in ("branch-point", "period-doubling"):
            raise ValueError(f"Expected `switch_at` of type 'branch-point' or 'period-doubling' (a branch to switch "
                             f"to), got a {switch_at.type!r} point")
        if switch_at.parameter != parameter:
            raise ValueError(f"`switch_at` was found in {switch_at.parameter!r}, not in `parameter` {parameter!r}")
        if switch_at.direction is None:
            raise ValueError("`switch_at` has no bifurcating direction")
        if switch_direction not in (1, -1):
            raise ValueError(f"Expected `switch_direction` in (+1, -1), got {switch_direction!r}")
        if start is None:
            start = switch_at.value
    if start is None:
        raise ValueError("`start` is required unless `switch_at` is given")
    start, stop = float(start), float(stop)
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ValueError(f"Expected finite `start` and `stop`, got {start}, {stop}")
    if start == stop:
        raise ValueError("`start` and `stop` must differ")
    lo, hi = float(np.min(var.lower)), float(np.max(var.upper))
    for nm, val in (("start", start), ("stop", stop)):
        if not lo <= val <= hi:
            raise ValueError(f"`{nm}` = {val} leaves the domain of {parameter!r}: [{lo}, {hi}]")
    if isinstance(steps, bool) or int(steps) != steps or steps < 1:
        raise ValueError(f"Expected `steps` to be an integer >= 1, got {steps!r}")
    steps = int(steps)
    if stability not in ("hill", "floquet", None):
        raise ValueError(f"Expected `stability` in ('hill', 'floquet', None), got {stability!r}")
    for nm, val in (("ds", ds), ("ds_max", ds_max), ("switch_step", switch_step)):
        if val is not None and not (np.isfinite(val) and val > 0):
            raise ValueError(f"Expected `{nm}` > 0, got {val!r}")
    if max_points is not None and (int(max_points) != max_points or max_points < 1):
        raise ValueError(f"Expected `max_points` to be an integer >= 1, got {max_points!r}")
    if int(refine) != refine or refine < 0:
        raise ValueError(f"Expected `refine` to be an integer >= 0, got {refine!r}")
    if method is not None and not isinstance(method, FourierCollocation):
        raise ValueError(f"Expected `method` to be a FourierCollocation, got {type(method).__name__}")
    t_begin = time.perf_counter()
    direction = np.sign(stop - start)
    ds0 = abs(stop - start) / steps
    first_refinements = 0
    if switch_at is None:
        method = method or FourierCollocation(points=33)
        tr = method.transcribe(problem, fixed={parameter: start})
        curve = _Curve(tr, parameter, max_corrector, direction)
        z = tr.initial_guess(guess)
        first = tr.solve(z, pfix=curve.pfix)
        while (not first.success and first.status == "converged" and first_refinements < refine
               and 2 * tr.M + 1 <= MAX_POINTS):
            # converged but the orbit does not close: the grid is too coarse for the first point, refine it
            # (M -> 2M + 1), as later points are refined
            method = method.with_points(2 * tr.M + 1)
            tr = method.transcribe(problem, fixed={parameter: start})
            curve = _Curve(tr, parameter, max_corrector, direction)
            first = tr.solve(tr.initial_guess(first), pfix=curve.pfix)
            first_refinements += 1
        if not first.success:
            return Branch(parameter, [], [], False, f"no periodic solution at {parameter} = {start}: {first.reason}",
                          time.perf_counter() - t_begin)
        first.extra["parameter_value"] = start
        first.extra["fold"] = False
        _stability(first, stability)
        y = np.r_[first.z, start]
        xref = first.x.ravel().copy()
        v = curve.tangent(y, xref, None)
    else:
        out = _switch_start(switch_at, parameter, switch_direction, ds0 if switch_step is None else switch_step,
                            stability, max_corrector)
        if isinstance(out, str):
            return Branch(parameter, [], [], False, out, time.perf_counter() - t_begin)
        curve, y, v, xref, first = out
        curve.direction = direction
        tr = curve.tr
        method = tr.method
    if "neimark-sacker" in kinds and is_conservative(first):
        kinds = tuple(k for k in kinds if k != "neimark-sacker")
    points = [first]
    folds = []
    bifs = []
    tests_prev = test_values(curve, y, v, xref, first, kinds) if kinds else {}
    ds = ds0 if ds is None else float(ds)
    ds_max = 4 * ds0 if ds_max is None else float(ds_max)
    ds_min = 1e-5 * ds0
    max_points = 20 * steps if max_points is None else int(max_points)
    reason = None
    refinements = first_refinements  # `refine` bounds the refinements of the whole branch
    while len(points) < max_points:
        sq = curve.scale
        yh = sq * y
        accepted = False
        while ds >= ds_min:
            yc, ok, it = curve.correct(yh + ds * v, v, xref)
            if ok:
                accepted = True
                break
            ds *= 0.5
        if not accepted:
            reason = f"step size fell below {ds_min:.1e} at {parameter} = {y[-1]:.6g}"
            break
        lam_new = yc[-1]
        crossed = (lam_new - stop) * direction >= 0 and (y[-1] - stop) * direction < 0
        if crossed:  # natural-parameter solve exactly at stop from the interpolated point
            s = (stop - y[-1]) / (lam_new - y[-1]) if lam_new != y[-1] else 1.0
            zg = y[:-1] + s * (yc[:-1] - y[:-1])
            zc, res, itn, st = tr.newton(zg, pfix=curve.pf(stop), xref=xref)
            if st != "converged":
                reason = f"final solve at {parameter} = {stop} failed ({st})"
                break
            yc = np.r_[zc, stop]
        y_prev, v_prev, xref_prev = y, v, xref
        sol = curve.unpack(yc, xref, it)
        sol.verify()
        v_orient = v
        comparable = True  # the previous point and this one are on the same grid
        if not sol.success and refinements < refine:
            # the grid no longer resolves the orbit: refine it (M -> 2M + 1) and re-solve here
            finer = method.with_points(2 * tr.M + 1)
            tr2 = finer.transcribe(tr.problem, fixed={parameter: float(yc[-1])})
            z2 = tr2.initial_guess(sol)
            pf2 = tr2.pfix_value.copy()
            z2, res2, _, st2 = tr2.newton(z2, pfix=pf2, xref=tr2.xref_value)
            if st2 == "converged":
                refinements += 1
                curve.set_transcription(tr2, pf2)
                tr = tr2
                sol = tr.unpack(z2, pf2, residual=res2, iterations=it, status="converged", success=True,
                                reason=None, solve_time=0.0)
                sol.verify()
                yc = np.r_[z2, yc[-1]]
                v_orient = np.zeros(tr.nz + 1)
                v_orient[-1] = np.sign(v[-1]) or 1.0
                comparable = False
                # the previous point re-solved on the finer grid: folds and bifurcations crossed
                # in this step are still detected (the test functions then share one grid)
                prev = _regrid(curve, points[-1], y_prev[-1])
                if prev is not None:
                    y_prev, xref_prev, prev_sol = prev
                    chord = curve.scale * (yc - y_prev)
                    if np.linalg.norm(chord) > 0:
                        chord /= np.linalg.norm(chord)
                        v_prev = curve.tangent(y_prev, xref_prev, chord)
                        if v_prev @ chord < 0:
                            v_prev = -v_prev
                        v_orient = chord
                        tests_prev = (test_values(curve, y_prev, v_prev, xref_prev, prev_sol, kinds)
                                      if kinds else {})
                        comparable = True
                if not comparable:  # said, not silently lost
                    sol.extra["note"] = (f"grid refined to M = {tr.M} between {parameter} = {y_prev[-1]:.10g} and "
                                         f"{yc[-1]:.10g} and the previous point could not be re-solved on it: "
                                         "bifurcations in this step are not detected")
        sol.extra["parameter_value"] = float(yc[-1])
        xref_new = sol.x.ravel().copy()
        v_new = curve.tangent(yc, xref_new, v_orient)
        if v_new @ v_orient < 0:
            v_new = -v_new
        fold = bool(np.sign(v_new[-1]) != np.sign(v_prev[-1]) and abs(v_prev[-1]) > 0 and comparable)
        sol.extra["fold"] = fold
        _stability(sol, stability)
        if fold:
            folds.append(len(points))
        tests_new = test_values(curve, yc, v_new, xref_new, sol, kinds) if kinds and sol.success else {}
        if comparable and tests_prev and tests_new:
            for kind in changed(tests_prev, tests_new):
                bp = refine_point(curve, kind, y_prev, v_prev, xref_prev, yc, index=len(points))
                if bp is not None:
                    bifs.append(bp)
        tests_prev = tests_new
        points.append(sol)
        if not sol.success:
            reason = f"point at {parameter} = {yc[-1]:.6g} failed verification: {sol.reason}"
            break
        y, v = yc, v_new
        xref = xref_new
        if it <= 3:
            ds = min(1.5 * ds, ds_max)
        elif it > 5:
            ds *= 0.7
        if crossed:
            break
    else:
        reason = f"max_points = {max_points} reached before {parameter} = {stop}"
    ok = reason is None
    bifs.sort(key=lambda b: (b.index, b.extra.get("arclength", 0.0)))
    return Branch(parameter, points, folds, ok, reason, time.perf_counter() - t_begin, bifurcations=bifs)


def find_orbit(problem, method: Optional[FourierCollocation] = None, guess=None, steps: int = 20,
               refine: int = 2, tail_tol: float = 1e-10):
    """Solve directly; if Newton converged but the orbit does not close, refine the grid
    (M -> 2M + 1, at most ``refine`` times; also while the relative size of the highest
    harmonic exceeds ``tail_tol``); if it still fails and
    ``problem.orbit.homotopy = (name, value)`` is given, continue the orbit from
    ``name = value`` (e.g. the circular orbit) to the requested value.

    Returns
    -------
    PeriodicSolution
        ``extra['homotopy']`` records the continuation used, if any.
    """
    method = method or FourierCollocation(points=int(problem.orbit.default_points))
    sol = method.solve(problem, guess=guess)
    for _ in range(refine):  # converged but not closing, or a large spectral tail: too coarse
        if sol.status != "converged" or problem.orbit.no_orbit:
            break
        if sol.success and sol.spectral_tail <= tail_tol:
            break
        finer = method.with_points(2 * sol.points + 1)
        sol = finer.solve(problem, guess=sol)
        method = finer
    hom = problem.orbit.homotopy
    if sol.success or not hom or problem.orbit.no_orbit:
        return sol
    name, value = hom
    target = problem.orbit.param_values.get(name)
    if target is None or float(target) == float(value):
        return sol
    br = continuation(problem, name, float(value), float(target), method=method, steps=steps, stability=None,
                      detect=False)
    if not br.success or not br.points:
        sol.reason = f"{sol.reason}; continuation from {name} = {value} failed: {br.reason}"
        return sol
    last = br.points[-1]
    last.solve_time = br.solve_time
    last.extra["homotopy"] = {"parameter": name, "from": float(value), "points": len(br.points)}
    for key in ("parameter_value", "fold", "stable"):
        last.extra.pop(key, None)
    last.floquet = None
    return last
