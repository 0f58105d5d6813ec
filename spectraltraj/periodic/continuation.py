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
from .stability import floquet_multipliers, hill_exponents, is_stable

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
    """

    parameter: str
    points: list
    folds: list
    success: bool
    reason: Optional[str]
    solve_time: float = 0.0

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

    def plot(self, path=None, ax=None, measure: str = "amplitude"):
        """Branch plot: ``measure`` ("amplitude": max |x_k| with k = meta['amplitude_state'],
        or "period") against the parameter; stable parts solid, unstable dashed, folds marked."""
        import matplotlib
        import matplotlib.pyplot as plt
        own = ax is None
        if own:
            fig, ax = plt.subplots(figsize=(6, 4))
        lam, st = self.values, self.stable
        if measure == "period":
            amp, ylabel = np.array([p.period for p in self.points]), "period"
        else:
            k = int(self.points[0].problem.meta.get("amplitude_state", 0)) if self.points else 0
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
    sol.extra["stable"] = is_stable(mult, sol.transcription.autonomous)
    sol.extra["stability_method"] = how


def continuation(problem, parameter: str, start: float, stop: float,
                 method: Optional[FourierCollocation] = None, guess=None, steps: int = 40,
                 ds: Optional[float] = None, ds_max: Optional[float] = None, max_points: Optional[int] = None,
                 stability: Optional[str] = "hill", max_corrector: int = 8, refine: int = 2) -> Branch:
    """Continue a periodic solution of ``problem`` in ``parameter`` from ``start`` to ``stop``.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
    parameter : str
        Name of a (scalar) problem parameter.
    start, stop : float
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
        How many times the grid may be refined (M -> 2M + 1) when a new point does not
        pass verification.

    Returns
    -------
    Branch
    """
    method = method or FourierCollocation(points=33)
    names = [v.name for v in problem.parameters]
    if parameter not in names:
        raise ValueError(f"unknown continuation parameter {parameter!r}; valid: {names}")
    var = problem.parameters[names.index(parameter)]
    if var.size != 1:
        raise ValueError(f"continuation parameter {parameter!r} must be scalar, has {var.size} entries")
    start, stop = float(start), float(stop)
    if start == stop:
        raise ValueError("`start` and `stop` must differ")
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"Expected `steps` >= 1, got {steps}")
    t_begin = time.perf_counter()
    tr = method.transcribe(problem, fixed={parameter: start})
    if parameter not in [v.name for v in tr.fixed_params]:
        raise ValueError(f"parameter {parameter!r} is an unknown of the problem, not a continuation parameter")
    k = 0
    for v in tr.fixed_params:
        if v.name == parameter:
            break
        k += v.size
    pfix = tr.pfix_value.copy()
    z = tr.initial_guess(guess)
    first = tr.solve(z, pfix=pfix)
    if not first.success:
        return Branch(parameter, [], [], False, f"no periodic solution at {parameter} = {start}: {first.reason}",
                      time.perf_counter() - t_begin)
    first.extra["parameter_value"] = start
    first.extra["fold"] = False
    _stability(first, stability)
    points = [first]
    folds = []
    M = tr.M
    w = np.ones(tr.nz + 1)
    w[tr.slices["X"]] = 1.0 / M
    if "A" in tr.slices:
        w[tr.slices["A"]] = 1.0 / M
    sq = np.sqrt(w)
    ds0 = abs(stop - start) / steps
    ds = ds0 if ds is None else float(ds)
    ds_max = 4 * ds0 if ds_max is None else float(ds_max)
    ds_min = 1e-5 * ds0
    max_points = 20 * steps if max_points is None else int(max_points)
    direction = np.sign(stop - start)
    y = np.r_[first.z, start]
    xref = first.x.ravel().copy()
    v_prev = None
    reason = None
    refinements = 0
    tol = method.tol

    def full(y, xref):
        pf = pfix.copy()
        pf[k] = y[-1]
        r, Jz, Jp = tr.jacobians(y[:-1], pf, xref)
        return r, sp.hstack([Jz, sp.csc_matrix(Jp[:, k:k + 1])]).tocsc()

    def tangent(y, xref, v_prev):
        # bordered system [J S^-1; v_prev^T] v = [0; 1] (first: v_prev = e_lam), then normalised
        _, J = full(y, xref)
        Js = J @ sp.diags(1.0 / sq)
        if v_prev is None:
            v_prev = np.zeros(tr.nz + 1)
            v_prev[-1] = direction
        A = sp.vstack([Js, sp.csr_matrix(v_prev[None, :])]).tocsc()
        rhs = np.zeros(A.shape[0])
        rhs[-1] = 1.0
        v = sparse_solve(A, rhs)
        return v / np.linalg.norm(v)

    v = tangent(y, xref, None)
    while len(points) < max_points:
        yh = sq * y
        accepted = False
        while ds >= ds_min:
            yp = yh + ds * v
            yc = yp / sq
            ok = False
            for it in range(1, max_corrector + 1):
                r, J = full(yc, xref)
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
                    r, _ = full(yc, xref)
                    ok = np.max(np.abs(r)) <= 1e3 * tol
                    break
            if ok:
                accepted = True
                break
            ds *= 0.5
        if not accepted:
            reason = f"step size fell below {ds_min:.1e} at {parameter} = {y[-1]:.6g}"
            break
        lam_new = yc[-1]
        crossed = (lam_new - stop) * direction >= 0
        if crossed:  # natural-parameter solve exactly at stop from the interpolated point
            s = (stop - y[-1]) / (lam_new - y[-1]) if lam_new != y[-1] else 1.0
            zg = y[:-1] + s * (yc[:-1] - y[:-1])
            pf = pfix.copy()
            pf[k] = stop
            zc, res, itn, st = tr.newton(zg, pfix=pf, xref=xref)
            if st != "converged":
                reason = f"final solve at {parameter} = {stop} failed ({st})"
                break
            yc = np.r_[zc, stop]
        pf = pfix.copy()
        pf[k] = yc[-1]
        r = np.asarray(tr.residual(yc[:-1], pf, xref)).ravel()
        sol = tr.unpack(yc[:-1], pf, residual=float(np.max(np.abs(r))), iterations=it, status="converged",
                        success=True, reason=None, solve_time=0.0)
        sol.verify()
        v_orient = v
        if not sol.success and refinements < refine:
            # the grid no longer resolves the orbit: refine it (M -> 2M + 1) and re-solve here
            finer = FourierCollocation(points=2 * tr.M + 1, form=method.form, attitude=method.attitude,
                                       tol=method.tol, max_iter=method.max_iter, verify_tol=method.verify_tol)
            tr2 = finer.transcribe(problem, fixed={parameter: float(yc[-1])})
            z2 = tr2.initial_guess(sol)
            z2, res2, _, st2 = tr2.newton(z2, pfix=tr2.pfix_value, xref=tr2.xref_value)
            if st2 == "converged":
                refinements += 1
                tr, M = tr2, tr2.M
                pfix = tr2.pfix_value.copy()
                w = np.ones(tr.nz + 1)
                w[tr.slices["X"]] = 1.0 / M
                if "A" in tr.slices:
                    w[tr.slices["A"]] = 1.0 / M
                sq = np.sqrt(w)
                sol = tr.unpack(z2, pfix, residual=res2, iterations=it, status="converged", success=True,
                                reason=None, solve_time=0.0)
                sol.verify()
                yc = np.r_[z2, yc[-1]]
                y = yc.copy()
                v_orient = np.zeros(tr.nz + 1)
                v_orient[-1] = np.sign(v[-1]) or 1.0
        sol.extra["parameter_value"] = float(yc[-1])
        v_new = tangent(yc, sol.x.ravel(), v_orient)
        if v_new @ v_orient < 0:
            v_new = -v_new
        fold = bool(np.sign(v_new[-1]) != np.sign(v[-1]) and abs(v[-1]) > 0 and v_orient is v)
        sol.extra["fold"] = fold
        _stability(sol, stability)
        if fold:
            folds.append(len(points))
        points.append(sol)
        if not sol.success:
            reason = f"point at {parameter} = {yc[-1]:.6g} failed verification: {sol.reason}"
            break
        y, v = yc, v_new
        xref = sol.x.ravel().copy()
        if it <= 3:
            ds = min(1.5 * ds, ds_max)
        elif it > 5:
            ds *= 0.7
        if crossed:
            break
    else:
        reason = f"max_points = {max_points} reached before {parameter} = {stop}"
    ok = reason is None
    return Branch(parameter, points, folds, ok, reason, time.perf_counter() - t_begin)


def find_orbit(problem, method: Optional[FourierCollocation] = None, guess=None, steps: int = 20,
               refine: int = 2, tail_tol: float = 1e-10):
    """Solve directly; if Newton converged but the orbit does not close, refine the grid
    (M -> 2M + 1, at most ``refine`` times; also while the relative size of the highest
    harmonic exceeds ``tail_tol``); if it still fails and
    ``problem.meta['homotopy'] = (name, value)`` is given, continue the orbit from
    ``name = value`` (e.g. the circular orbit) to the requested value.

    Returns
    -------
    PeriodicSolution
        ``extra['homotopy']`` records the continuation used, if any.
    """
    method = method or FourierCollocation(points=int(problem.meta.get("default_points", 33)))
    sol = method.solve(problem, guess=guess)
    for _ in range(refine):  # converged but not closing, or a large spectral tail: too coarse
        if sol.status != "converged" or problem.meta.get("no_orbit"):
            break
        if sol.success and sol.spectral_tail <= tail_tol:
            break
        finer = FourierCollocation(points=2 * sol.points + 1, form=method.form, attitude=method.attitude,
                                   solver=method.solver, tol=method.tol, max_iter=method.max_iter,
                                   verify_tol=method.verify_tol)
        sol = finer.solve(problem, guess=sol)
        method = finer
    hom = problem.meta.get("homotopy")
    if sol.success or not hom or problem.meta.get("no_orbit"):
        return sol
    name, value = hom
    target = problem.meta.get("param_values", {}).get(name)
    if target is None or float(target) == float(value):
        return sol
    br = continuation(problem, name, float(value), float(target), method=method, steps=steps, stability=None)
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
