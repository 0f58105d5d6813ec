"""hp mesh refinement to a requested accuracy (``solve(..., tolerance=...)``).

Every pass solves on the current mesh (warm-started from the best solution so
far), estimates the error of every segment and builds the next mesh:

1. **Switches.**  A switch of a bang-bang control component (:func:`bang_switches`: two
   saturated runs of opposite sign separated by at most :data:`SWITCH_POINTS` unsaturated
   control points; not a mere mid-range sign change, which a smooth interior arc has too) or
   a junction of an interior (singular or path-constrained) arc between saturated runs,
   strictly inside a segment, is a discontinuity (of the control or of its derivative) no
   polynomial resolves: a knot goes there, first fixed, then
   free (same pass, warm start), so that it settles on the switch.  Such knots
   stay free in later passes.  This is needed even when the error estimate is
   small: a coarse bang-bang solution is a *feasible*, well-integrated
   trajectory with a smooth, suboptimal control (Bilimoria-Wie on 4 x 8 LGL:
   dynamics residual 4e-7, t_f 0.27 % above the optimum).
2. **Degree or split** (Patterson, Hager & Rao 2014, the GPOPS-II ph scheme).
   For a segment with error ``e > tol``: ``P = ceil(log(e / tol) / log N)``;
   if ``N + P <= max_degree`` the degree rises to ``N + P`` (smooth solutions:
   exponential convergence makes P small), else the segment is split into
   ``max(2, ceil((N + P) / min_degree))`` equal parts of degree ``min_degree``
   (non-smooth: slow decay).
3. **Over-resolved segments.**  ``e < tol / 1000``: the degree drops by
   ``floor(log(tol / (10 e)) / log N)`` (never below ``min_degree``); two
   neighbours both over-resolved, without a switch knot between them, merge.

A pass is **rejected** when it fails to converge or its objective is worse
than the best so far by more than the best solution's error estimate (times
``max(1, |J|)``); the best solution is kept and the next pass splits the
best mesh's flagged segments instead (h refinement).  A second rejection in a
row ends the refinement.  A solve claims the tolerance only when both the
estimate (:func:`~spectraltraj.ocp.errors.quadrature_errors`) and the
segment-wise DOP853 re-integration
(:func:`~spectraltraj.ocp.errors.reintegration_errors`) are within it.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .errors import quadrature_errors, reintegration_errors
from .scaling import settled as settled_scaling

__all__ = ["solve_to_tolerance"]


def _check(tolerance, max_passes):
    try:
        tol = float(tolerance)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `tolerance` to be a number in [1e-13, 1), got {tolerance!r}") from None
    if not (1e-13 <= tol < 1.0) or not math.isfinite(tol):
        raise ValueError(f"Expected `tolerance` in [1e-13, 1), got {tolerance!r}")
    if isinstance(max_passes, bool) or not isinstance(max_passes, (int, np.integer)) or max_passes < 1:
        raise ValueError(f"Expected `max_passes` to be an integer >= 1, got {max_passes!r}")
    return tol, int(max_passes)


def bang_components(sol, share=0.5, rel=1e-2):
    """Bounded control components that reach both bounds (within ``rel`` of the range) and sit at
    one of them at ``share`` of the control points or more: the bang-bang ones, whose sign changes
    about mid-range are switches (a smooth control crossing zero is not)."""
    pr = sol.problem
    lo, hi = np.asarray(pr.u_lower, float), np.asarray(pr.u_upper, float)
    U = np.concatenate([np.asarray(Us)[:, :lo.size] for Us in sol._Us])
    out = []
    for i in range(lo.size):
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
            continue
        tol = rel * (hi[i] - lo[i])
        at_lo, at_hi = np.abs(U[:, i] - lo[i]) <= tol, np.abs(U[:, i] - hi[i]) <= tol
        if at_lo.any() and at_hi.any() and np.mean(at_lo | at_hi) >= share:
            out.append(i)
    return out


#: a control point is saturated within this fraction of its half range from a bound
SATURATION = 0.1
#: a transition between two saturated runs over at most this many (distinct) unsaturated control
#: points is a switch (a jump smeared by the polynomial); a longer one is an interior arc
#: (singular or on a path constraint), whose two junctions get knots
SWITCH_POINTS = 3
#: switches of different components closer than this fraction of the horizon are one
SIMULTANEOUS = 5e-3


def bang_switches(sol, comps=None, saturation=SATURATION, switch_points=SWITCH_POINTS):
    """Switch and arc-junction times of bang-bang control components, from their saturated runs.

    A sign change about mid-range is not enough on a multi-component bang-bang problem: a
    component that leaves its bound for an interior (singular or constrained) arc crosses zero
    smoothly inside the arc, and the polynomial control rings next to every jump.  Here a
    control point is *saturated* when within ``saturation`` of its half range from a bound; two
    consecutive saturated points of opposite sign with at most ``switch_points`` unsaturated
    points between them enclose a **switch** (located where the control crosses mid-range); a
    longer unsaturated stretch is an **interior arc**, and both of its **junctions** (where the
    control leaves and reaches the saturation level) are returned.  Ringing (same sign, short
    gap) is ignored.

    Parameters
    ----------
    sol : Solution
    comps : sequence of int, optional
        Control components (default :func:`bang_components`).

    Returns
    -------
    ndarray, shape (k,)
        Sorted times.
    """
    if comps is None:
        comps = bang_components(sol)
    pr = sol.problem
    lo, hi = np.asarray(pr.u_lower, float), np.asarray(pr.u_upper, float)
    t = np.concatenate([np.asarray(ts, float) for ts in sol._seg_t])
    U = np.concatenate([np.asarray(Us)[:, :lo.size] for Us in sol._Us])
    out = []

    def level(a, b, c, lev):
        """Time between points a and b where |c| crosses lev (linear)."""
        ca_, cb_ = abs(c[a]), abs(c[b])
        if t[b] <= t[a] or ca_ == cb_:
            return float(t[a])
        return float(t[a] + (t[b] - t[a]) * np.clip((ca_ - lev) / (ca_ - cb_), 0.0, 1.0))

    for i in comps:
        mid, half = 0.5 * (lo[i] + hi[i]), 0.5 * (hi[i] - lo[i])
        c = (U[:, i] - mid) / half
        sat = np.where(np.abs(c) >= 1.0 - saturation)[0]
        for j, k in zip(sat[:-1], sat[1:]):
            same = c[j] * c[k] > 0
            if k == j + 1 and same:
                continue
            between = np.unique(np.round(t[j + 1:k], 12))
            between = between[(between > t[j] + 1e-12) & (between < t[k] - 1e-12)].size
            if between <= switch_points:
                if same:
                    continue                     # ringing next to a bound
                for a in range(j, k):            # first mid-range crossing
                    if c[a] * c[a + 1] <= 0 and c[a] != c[a + 1]:
                        out.append(float(t[a] + (t[a + 1] - t[a]) * c[a] / (c[a] - c[a + 1])))
                        break
            else:
                out.append(level(j, j + 1, c, 1.0 - saturation))
                out.append(level(k - 1, k, c, 1.0 - saturation))
    return np.sort(np.asarray(out, float))


def _switch_fractions(sol, margin):
    """Interior switch and arc-junction times of the bang-bang components (:func:`bang_switches`)
    as mesh fractions (those within ``margin`` of either end dropped, simultaneous ones --
    within :data:`SIMULTANEOUS` of the horizon -- merged)."""
    comps = bang_components(sol)
    if not comps:
        return []
    t0, tf = sol.knot_times[0], sol.knot_times[-1]
    frac = (bang_switches(sol, comps) - t0) / (tf - t0)
    merged = []
    for f in np.sort(frac):
        if merged and f - merged[-1][-1] < SIMULTANEOUS:
            merged[-1].append(f)
        else:
            merged.append([f])
    return [float(np.mean(m)) for m in merged if margin < np.mean(m) < 1.0 - margin]


def _unmatched(sol, switches, atol=1e-7):
    """Switches not sitting on a free knot."""
    tr = sol.transcription
    free = np.asarray(sol.knots[1:-1], float)[np.asarray(tr.free_mask, bool)]
    return [f for f in switches if free.size == 0 or np.min(np.abs(free - f)) > atol]


def _record(k, sol, est, rei, action, accepted, note, t_start):
    tr = sol.transcription
    return {"pass": k, **dict( segments=int(tr.segments), degrees=[int(d) for d in tr.degrees],
                knots=[float(v) for v in sol.knots], free_knots=[bool(v) for v in tr.free_mask],
                objective=float(sol.objective), tf=float(sol.tf), success=bool(sol.success),
                status=sol.status, iterations=int(sol.iterations), solve_time=float(sol.solve_time),
                build_time=float(sol.build_time), wall_time=float(time.perf_counter() - t_start),
                scaled=bool(sol.scaled),
                error_estimate=None if est is None else float(np.max(est)),
                reintegration_error=None if rei is None else float(np.max(rei)),
                accepted=bool(accepted), action=action, note=note)}


def _next_mesh(sol, est, tol, min_degree, max_degree, switches, split_only=False):
    """Fractions, degrees and free mask of the next mesh, and a description of the change."""
    tr = sol.transcription
    fr = np.asarray(sol.knots, float)
    local = tr.kind in ("trapezoidal", "hermite-simpson", "multiple-shooting")
    free = {float(fr[i + 1]) for i, v in enumerate(tr.free_mask) if v}
    actions = {"raise": 0, "split": 0, "switch": 0, "moved": 0, "lower": 0, "merge": 0}
    # a switch near an interior knot moves that knot onto it (and frees it); the others are inserted
    fr = fr.copy()
    inserted = []
    for f in sorted(switches):
        j = int(np.argmin(np.abs(fr[1:-1] - f))) + 1 if fr.size > 2 else None
        if j is not None:
            near = 0.25 * min(fr[j] - fr[j - 1], fr[j + 1] - fr[j])
            if abs(fr[j] - f) < near and fr[j - 1] < f < fr[j + 1]:
                free.discard(float(fr[j]))
                fr[j] = f
                free.add(float(f))
                actions["moved"] += 1
                continue
        inserted.append(f)
    switches = inserted
    held = tr.segment_controls if (tr.segment_controls is not None and not switches
                                   and not actions["moved"]) else None
    segs = []                   # (start, end, degree, over-resolved, held controls)
    for s, N in enumerate(tr.degrees):
        a, b, e = fr[s], fr[s + 1], float(est[s])
        inside = [f for f in sorted(switches) if a < f < b]
        if inside and not local:
            cuts = [a] + inside + [b]
            for lo, hi in zip(cuts[:-1], cuts[1:]):
                segs.append((lo, hi, N, False, {}))
            free.update(inside)
            actions["switch"] += len(inside)
            continue
        if e > tol:
            parts, Nn = 2, N
            if not local:
                P = max(1, math.ceil(math.log(e / tol) / math.log(max(N, 2))))
                if split_only:
                    parts, Nn = 2, N
                elif N + P <= max_degree:
                    parts, Nn = 1, N + P
                else:
                    parts, Nn = max(2, math.ceil((N + P) / min_degree)), min_degree
            actions["raise" if parts == 1 else "split"] += 1
            for j in range(parts):
                segs.append((a + (b - a) * j / parts, a + (b - a) * (j + 1) / parts, Nn, False,
                             held[s] if held else {}))
            continue
        over = e < tol / 1000 and not local and not split_only
        Nn = N
        if over and N > min_degree:
            drop = int(math.floor(math.log(tol / (10 * e)) / math.log(max(N, 2)))) if e > 0 else N
            Nn = max(min_degree, N - max(drop, 0))
            if Nn < N:
                actions["lower"] += 1
        segs.append((a, b, Nn, over, held[s] if held else {}))
    # merge neighbours that are both over-resolved and not separated by a free (switch) knot
    merged = [segs[0]]
    for seg in segs[1:]:
        prev = merged[-1]
        if prev[3] and seg[3] and prev[1] not in free and prev[4] == seg[4]:
            merged[-1] = (prev[0], seg[1], max(prev[2], seg[2]), False, prev[4])
            actions["merge"] += 1
        else:
            merged.append(seg)
    f = np.array([merged[0][0]] + [m[1] for m in merged])
    d = [m[2] for m in merged]
    mask = np.array([f[i + 1] in free for i in range(len(d) - 1)], bool)
    desc = ", ".join(f"{k} {v}" for k, v in actions.items() if v) or "unchanged"
    ctrl = [m[4] for m in merged] if held else None
    return f, d, mask, desc, ctrl


def _bang_structure(sol, rel=1e-3):
    """Per segment ``{component: bound}`` of bounded controls at a bound at every control point."""
    pr = sol.problem
    lo, hi = np.asarray(pr.u_lower, float), np.asarray(pr.u_upper, float)
    out = []
    for Us in sol._Us:
        d = {}
        for i in range(lo.size):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or Us.shape[0] < 2:
                continue
            tol = rel * (hi[i] - lo[i])
            if np.all(np.abs(Us[:, i] - hi[i]) <= tol):
                d[i] = float(hi[i])
            elif np.all(np.abs(Us[:, i] - lo[i]) <= tol):
                d[i] = float(lo[i])
        out.append(d)
    return out


def _mesh_key(f, d, fm):
    return (tuple(np.round(np.asarray(f, float), 9)), tuple(int(v) for v in d), tuple(bool(v) for v in fm))


def solve_to_tolerance(problem, transcription, tolerance, max_passes=10, guess=None, min_degree=None,
                       max_degree=None, margin=0.01, **solve_kwargs):
    """hp-refine until the error estimate and the re-integration are within ``tolerance``.

    See the module docstring.  Returns the best :class:`Solution` with
    ``tolerance``, ``error_estimate``, ``reintegration_error``,
    ``tolerance_met``, ``message`` and ``history`` (one dict per solve).
    ``success`` is True only when the tolerance was confirmed.
    """
    from .solve import solve
    tol, max_passes = _check(tolerance, max_passes)
    # IPOPT relaxes bounds by bound_relax_factor (1e-8): a bang-bang optimum then undercuts by as much
    opts = dict(solve_kwargs.get("ipopt_options") or {})
    opts.setdefault("bound_relax_factor", min(1e-8, 1e-2 * tol))
    solve_kwargs["ipopt_options"] = opts
    tr = transcription
    if min_degree is None:
        min_degree = max(2, min(tr.degrees)) if tr.kind in ("lagrange", "birkhoff") else 1
    if max_degree is None:
        max_degree = max(16, max(tr.degrees))
    if tr.form == "birkhoff" and getattr(tr, "pure", False) and tr.kind == "birkhoff":
        # refined meshes resolve the switches: there the pure form's invisible top mode makes the
        # optimum non-isolated (see BirkhoffPS); the first pass keeps the user's form
        base = tr.with_mesh(tr.mesh_fractions, tr.degrees, tr.free_mask)
        base.pure = False
    else:
        base = tr
    t_start = time.perf_counter()
    history = []
    best = best_est = best_rei = None
    rejected_last = False
    tried = set()
    prev_J = None
    current, cur_guess, next_action = tr, guess, "initial mesh"
    next_kwargs = solve_kwargs
    for k in range(1, max_passes + 1):
        sol = solve(problem, current, guess=cur_guess, **next_kwargs)
        if k == 1:      # "auto" is decided once, on the first pass (next_kwargs is solve_kwargs here)
            solve_kwargs["scaling"] = settled_scaling(solve_kwargs.get("scaling", "auto"), sol.scaled)
        est = rei = None
        if sol.success:
            est = quadrature_errors(sol)
            rei = reintegration_errors(sol)
        if best is None:
            accepted = sol.success
            note = "" if accepted else f"the first solve did not converge ({sol.status})"
        elif not sol.success:
            accepted, note = False, f"rejected: not converged ({sol.status}); kept pass with J = {best.objective:.12g}"
        else:
            # the best solution's own uncertainty: its error estimate, at least what the NLP
            # tolerance and bound relaxation leave (1e-2 tol, 1e-10)
            slack = max(1e-10, 1e-2 * tol, float(np.max(best_est))) * (1.0 + abs(best.objective))
            accepted = sol.objective <= best.objective + slack
            if not accepted and float(np.max(np.maximum(est, rei))) <= 0.1 * float(np.max(np.maximum(best_est, best_rei))):
                # ten times more accurate: the best's own objective is only known to a multiple of its
                # (local) error estimate -- an under-resolved bang-bang solution undercuts the optimum
                # (Bilimoria-Wie, Birkhoff LG 8 x 8: J 5.3e-5 below t_f* with estimate 7.2e-6)
                accepted = sol.objective <= best.objective + 10.0 * float(
                    np.max(np.maximum(best_est, best_rei))) * (1.0 + abs(best.objective))
                note = "accepted: higher objective, but ten times more accurate than the best" if accepted else ""
            else:
                note = ""
            if not accepted:
                note = (f"rejected: J = {sol.objective:.12g} is worse than the best "
                        f"{best.objective:.12g} by more than its error estimate")
        history.append(_record(k, sol, est, rei, next_action, accepted, note, t_start))
        if not accepted:
            if best is None:
                return _finish(sol, history, tol, None, None, "the initial solve did not converge: "
                               f"{sol.status}; no refinement attempted")
            if rejected_last:
                return _finish(best, history, tol, best_est, best_rei,
                               "two refinements in a row were rejected; returning the best solution")
            rejected_last = True
            f, d, fm, desc, ctrl = _next_mesh(best, np.maximum(np.maximum(best_est, best_rei), 2 * tol), tol,
                                              min_degree, max_degree, [],
                                        split_only=True)
            key = _mesh_key(f, d, fm)
            if key in tried:
                return _finish(best, history, tol, best_est, best_rei,
                               "the fallback mesh was already tried; returning the best solution")
            tried.add(key)
            current, cur_guess, next_action = base.with_mesh(f, d, fm, ctrl), best, "h-split after rejection: " + desc
            next_kwargs = solve_kwargs
            continue
        rejected_last = False
        best, best_est, best_rei = sol, est, rei
        switches = _unmatched(sol, _switch_fractions(sol, margin))
        cur_tr = sol.transcription
        if not switches and cur_tr.free_knots and cur_tr.segment_controls is None:
            held = _bang_structure(sol)
            if any(held) and k < max_passes:
                # the switch structure is resolved: hold every saturated control at its bound and
                # optimise the free knots (switch times) -- near a switch the switching function
                # vanishes, so with free node controls the objective is flat in the knot position
                # (Bilimoria-Wie: t_f 1.4e-8 to 1.7e-7 above the optimum) until the structure is imposed
                n_held = sum(len(h) for h in held)
                current = cur_tr.with_mesh(sol.knots, cur_tr.degrees, cur_tr.free_mask, held)
                cur_guess, next_action = sol, f"switch-time optimisation: {n_held} segment controls held at bounds"
                next_kwargs = dict(solve_kwargs, warm_start=True)
                tried.add(_mesh_key(sol.knots, cur_tr.degrees, cur_tr.free_mask) + ("held",))
                continue
        within = float(np.max(est)) <= tol and float(np.max(rei)) <= tol and not switches
        settled = prev_J is not None and abs(sol.objective - prev_J) <= tol * (1.0 + abs(sol.objective))
        prev_J = sol.objective
        if within and settled:
            return _finish(sol, history, tol, est, rei, None)
        if k == max_passes:
            break
        # within the tolerance but the objective still moved: raise every degree (a discrete optimum
        # can integrate accurately and still be suboptimal, e.g. Lobatto on the cart-pole: residual
        # 9e-9, objective 1e-7 above the converged value)
        flags = np.maximum(est, rei) if not within else np.full(len(est), 2.0 * tol * max(
            2.0, max(sol.transcription.degrees)) ** 2)
        f, d, fm, desc, ctrl = _next_mesh(sol, flags, tol, min_degree, max_degree, switches)
        if within:
            desc = "objective not settled: " + desc
        key = _mesh_key(f, d, fm)
        if key in tried:
            return _finish(best, history, tol, best_est, best_rei,
                           "the next mesh was already tried and rejected; returning the best solution")
        tried.add(key)
        current, cur_guess, next_action = base.with_mesh(f, d, fm, ctrl), sol, desc
        pass_kwargs = dict(solve_kwargs)
        if switches and current.free_knots:
            # new switch knots: solve with them fixed first, then free them from there with a
            # small initial barrier (from a cold barrier free knots drift to worse local optima)
            pre = solve(problem, base.with_mesh(f, d, None), guess=sol, **solve_kwargs)
            history.append(_record(k, pre, None, None, "knots at the switches, fixed", pre.success,
                                   "intermediate solve: warm start of the free-knot pass", t_start))
            if pre.success:
                cur_guess = pre
                pass_kwargs["warm_start"] = True
        next_kwargs = pass_kwargs
    return _finish(best, history, tol, best_est, best_rei,
                   f"tolerance {tol:g} not reached in {max_passes} passes")


def _finish(sol, history, tol, est, rei, failure):
    sol.history = history
    sol.tolerance = tol
    sol.error_estimate = None if est is None else float(np.max(est))
    sol.reintegration_error = None if rei is None else float(np.max(rei))
    sol.segment_error_estimates = None if est is None else np.asarray(est, float)
    met = failure is None
    sol.tolerance_met = met
    if not met:
        sol.success = False
    if met:
        sol.message = (f"tolerance {tol:g} met: error estimate {sol.error_estimate:.2e}, "
                       f"re-integration {sol.reintegration_error:.2e} after {len(history)} solves")
    else:
        reached = "" if sol.error_estimate is None else (
            f" (reached: estimate {sol.error_estimate:.2e}, re-integration {sol.reintegration_error:.2e})")
        sol.message = failure + reached
    return sol
