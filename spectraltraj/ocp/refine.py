"""Switch-time refinement for bang-bang problems (coarse solve -> knots at the switches).

:func:`align_knots` moves fixed knots onto the switches and arc junctions of the
solution until they stop moving (a fixed point; no free-knot solves, whose objective is flat
in a knot placed on a junction of a singular or interior arc); :func:`solve_on_mesh` re-solves
on the mesh of a solution with other transcription settings (e.g. another motion
representation), warm started from it.

:func:`refine_switches` is monotone: every solve it makes is a *candidate* that
is kept only if it is better than the best solution so far (the input first),
and an unconverged input is refused (``ValueError``), never turned into a
success.  What happened to every candidate is recorded in ``Solution.history`` (one dict per solve, as the hp refinement records its passes).
"""
from __future__ import annotations

import copy
import math

import numpy as np

from .scaling import settled
from .solve import solve
from .transcription import BirkhoffPS, LagrangePS

__all__ = ["refine_switches", "align_knots", "solve_on_mesh", "REFINE_IPOPT_OPTIONS", "FREE_KNOT_OPTIONS",
           "TRANSFER_OPTIONS"]

#: IPOPT options of every refinement solve (overridden by ``ipopt_options``), for a minimum-time
#: objective accurate to 1e-10 rather than 1e-8 (Bilimoria-Wie, knots at the switches, 6 x 12):
#: IPOPT's default ``bound_relax_factor`` (1e-8) lets bang-bang torques exceed their bounds by 1e-8
#: relative, which shortens the manoeuvre below its optimum (t_f 1.4e-8 below t_f* = 3.2430832775,
#: N = 12..24, Birkhoff and Lagrange alike); with 0 and ``tol`` 1e-10 the torques stay up to
#: 1e-5 inside their bounds (t_f 2e-9 above t_f*, 1.5e-8 with the NLP scaled); ``tol`` 1e-12 gives
#: 3e-11 at a few more iterations.
REFINE_IPOPT_OPTIONS = {"bound_relax_factor": 0.0, "tol": 1e-12}

#: IPOPT options of the free-knot solves (overridden by ``ipopt_options``): a small initial barrier
#: and no push of the guess into the interior of the bounds, so IPOPT starts *at* the converged
#: fixed-knot solution (whose torques sit on their bounds).  Measured on Bilimoria-Wie, Birkhoff
#: CGL 6 x 12 free knots from the fixed-knot solve at the switches of a coarse 6 or 8 x 12 solve,
#: 4 knot placements each: these options reached t_f* in 8 of 8 starts; the default bound push
#: (1e-2) with ``WARM_START_OPTIONS`` in 1 of 8 (the others ended 7e-5 to 1.6e-4 above t_f*, a
#: knot 0.017 s off its switch), a cold start in 5 of 8 (two failures at 300-800 iterations).
#: Those runs took 90-125 iterations; a free-knot solve that has not converged after ``max_iter``
#: is rejected (measured on the Betts slew, J = diag(5621, 4547, 2364), 150 deg, |u| <= 50,
#: Lagrange LGL 6 x 12: every free-knot variant tried stops at the iteration limit, 1000
#: iterations cost 15-20 s there, and the fixed-knot passes alone reach t_f = 28.6306685).
FREE_KNOT_OPTIONS = {"mu_init": 1e-6, "mu_strategy": "monotone", "bound_push": 1e-9, "bound_frac": 1e-9,
                     "max_iter": 400}


def _spaced(frac, min_seg):
    """Sorted fractions in ``(0, 1)`` at least ``2 min_seg`` apart (and from the ends), first kept."""
    kept = []
    for f in np.sort(np.asarray(frac, float)):
        if (kept[-1] if kept else 0.0) + 2 * min_seg <= f <= 1.0 - 2 * min_seg:
            kept.append(float(f))
    return kept


def _defects(sol):
    """Re-integration defects of ``sol`` (``Solution.verify``) relative to the solution's scales.

    Returns ``(worst, verify_dict)`` with ``worst`` the largest of the state defect over
    ``max(1, max |x|)``, the attitude defect in radians and the position defect over
    ``max(1, max |r|)``; ``inf`` when the integration failed.
    """
    try:
        v = sol.verify()
    except Exception as exc:  # noqa: BLE001 - reported, never fatal for the refinement
        return math.inf, {"error": f"{type(exc).__name__}: {exc}"}
    if not v.get("success", True):
        return math.inf, v
    x = np.asarray(sol.x, float)
    worst = float(v.get("max_defect", math.inf)) / max(1.0, float(np.max(np.abs(x))) if x.size else 1.0)
    if v.get("max_attitude_defect_deg") is not None:
        worst = max(worst, math.radians(float(v["max_attitude_defect_deg"])))
    if v.get("max_position_defect") is not None:
        rmax = max([float(np.max(np.abs(P["r"]))) for P in getattr(sol, "poses", {}).values()
                    if P.get("r") is not None] or [1.0])
        worst = max(worst, float(v["max_position_defect"]) / max(1.0, rmax))
    return worst, v


def refine_switches(problem, coarse, transcription="lagrange", nodes=8, grid="lgl", attitude="quaternion",
                    free_knots=True, margin=0.02, rounds=4, ipopt_options=None, controls=None,
                    objective_rtol=1e-9, verify_tol=1e-6, max_segments=None, scaling="auto", **kwargs):
    """Place segment knots at the switches of a coarse solution and re-solve, never making it worse.

    Every pass ``k = 1 .. rounds``:

    1. take the switches (``Solution.switching_times`` of the bounded
       controls) of the latest converged solution -- the input in pass 1,
       else the last candidate of the previous pass, *kept or not* (a
       rejected free-knot solve still shows where the switches want to be) --
       dropping those within ``margin * tf`` of the ends and those closer than
       twice the minimum segment length to the previous one; a knot placement
       already tried, or one with more than ``max_segments`` segments, ends
       the passes;
    2. solve with knots fixed there (guess: that solution);
    3. with ``free_knots``, re-solve with the knots free (guess: the fixed-knot
       solve; IPOPT options :data:`FREE_KNOT_OPTIONS`);
    4. stop when the best solution is a free-knot (or, without ``free_knots``,
       fixed-knot) solve of this refinement with every switch within twice the
       minimum segment length of a knot.

    Each solve of 2 and 3 is a candidate, judged against the best solution so
    far (the input first); it is **kept** only if

    * IPOPT converged (``success``), and
    * it is at least as good in the order (verified, objective): a solution is
      *verified* when its re-integration (``Solution.verify``) agrees with it
      to ``verify_tol`` (state defect relative to ``max(1, max|x|)``, attitude
      defect in rad, position defect relative to ``max(1, max|r|)``).  A
      verified candidate beats an unverified best whatever the objectives (the
      objective of a trajectory that its own controls do not reproduce is no
      achievable value: a coarse bang-bang solve with switches inside
      segments can sit *below* the optimum, e.g. Bilimoria-Wie 8 x 12
      Birkhoff, t_f 3.1e-5 below t_f*, attitude defect 2.2e-5 rad); an
      unverified candidate never replaces a verified best; otherwise the
      candidate is kept if its objective is not higher than the best's by more
      than ``objective_rtol * max(1, |best objective|)``.

    So the result is never worse than the input in that order, and never a
    failed solve.

    Parameters
    ----------
    problem : Problem
    coarse : Solution
        A converged solve (typically coarse: Gibbs ringing around the switches).
    transcription : {"lagrange", "birkhoff"}
    nodes, grid, attitude
        Per-segment settings of the refined transcription.
    free_knots : bool
    margin : float
        Fraction of the horizon near the ends where switches are ignored.
    rounds : int
        Maximum number of passes (>= 1); each makes one fixed-knot and (with
        ``free_knots``) one free-knot solve.
    controls : list of str, optional
        Names of the control blocks whose switches place the knots (default
        all bounded controls).  Use it to leave out controls with singular
        (non-unique) arcs, e.g. the force of a problem whose time is set by
        its rotation.
    ipopt_options : dict, optional
        Passed to every solve, overriding :data:`REFINE_IPOPT_OPTIONS` and
        (free knots) :data:`FREE_KNOT_OPTIONS`.
    objective_rtol : float
        Relative objective tolerance of the comparison with the best solution.
    max_segments : int, optional
        Largest number of segments of a pass (default ``max(2 S_1, S_1 + 4)``
        with S_1 the first pass's): switch detection on a singular or
        rate-limited arc sees chattering, e.g. 77 "switches" on the
        rate-limited catalogue slew, whose 78-segment solve took 280 s and
        failed.
    verify_tol : float or None
        Re-integration tolerance that makes a solution *verified*; None
        compares objectives only (and skips the re-integrations).
    scaling : bool, "auto" or dict
        ``solve``'s ``scaling`` for every solve; ``"auto"``: the decision of the input solve
        (``Solution.scaled``), so that warm starts from its optimum are not re-judged.
    **kwargs
        Extra transcription arguments; for Birkhoff ``pure`` defaults to False
        here (see :class:`BirkhoffPS`); ``min_segment`` (fraction of the
        horizon) defaults to ``1e-3 / S`` with S the first pass's segments.

    Returns
    -------
    Solution
        The best solution: a kept candidate, or a shallow copy of the input
        when no candidate was kept (the input object itself is not modified).
        It carries

        * ``refine_solutions``: the input and every candidate solve, in order;
        * ``history``: one dict per entry of ``refine_solutions`` (same order; the
          pass records, as :func:`~spectraltraj.ocp.solve` with ``tolerance=`` gives them) with
          ``pass`` (0 for the input), ``stage`` ("input", "fixed knots", "free
          knots"), ``segments``, ``knots`` (times), ``objective``, ``tf``,
          ``success``, ``status``, ``iterations``, ``solve_time_s``,
          ``build_time_s``, ``reintegration_defect`` (the relative defect above;
          None when not computed: unconverged, or ``verify_tol=None``),
          ``verified``, ``switch_knot_distance`` (largest distance [time units]
          between a detected switch outside the end margins and its nearest
          knot; 0 without switches), ``objective_change`` (against the best
          before it; None for the input and unconverged solves), ``kept``
          (became the best so far),
          ``best`` (is the solution returned; exactly one entry) and ``reason``
          (why it was kept or rejected, in words);
        * ``refine_stop``: why the passes ended, in words.

    Raises
    ------
    ValueError
        ``coarse`` did not converge (an unconverged solve has no switches to
        trust and is never turned into a success: re-solve it first), or a
        bad argument.
    """
    kinds = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS}
    if transcription not in kinds:
        raise ValueError(f"unknown `transcription` {transcription!r}; valid: {', '.join(kinds)}")
    margin = float(margin)
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"Expected `margin` in [0, 0.5), got {margin}")
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise ValueError(f"Expected `rounds` to be an int >= 1, got {rounds!r}")
    objective_rtol = float(objective_rtol)
    if not (np.isfinite(objective_rtol) and objective_rtol >= 0):
        raise ValueError(f"Expected `objective_rtol` to be finite and >= 0, got {objective_rtol}")
    if verify_tol is not None:
        verify_tol = float(verify_tol)
        if not (np.isfinite(verify_tol) and verify_tol > 0):
            raise ValueError(f"Expected `verify_tol` to be finite and > 0 (or None), got {verify_tol}")
    if max_segments is not None and (isinstance(max_segments, bool) or not isinstance(max_segments, (int, np.integer))
                                     or max_segments < 1):
        raise ValueError(f"Expected `max_segments` to be an int >= 1 (or None), got {max_segments!r}")
    _require_converged(coarse, "coarse", "refine_switches needs a converged solution -- re-solve it "
                                         "(other guess, more iterations) first")

    comps = None
    if controls is not None:
        comps = []
        for name in controls:
            sl = problem.control_slice(name)
            comps += list(range(sl.start, sl.stop))

    def switch_fractions(sol):
        t0, tf = sol.knot_times[0], sol.tf
        st = sol.switching_times(component=comps)
        frac = (np.asarray(st, float) - t0) / (tf - t0)
        return frac[(frac > margin) & (frac < 1.0 - margin)]

    def switch_knot_distance(sol):
        frac = switch_fractions(sol)
        if frac.size == 0:
            return 0.0
        knots = np.asarray(sol.knots, float)
        return float(np.max(np.min(np.abs(frac[:, None] - knots[None, :]), axis=1)) * (sol.tf - sol.knot_times[0]))

    frac = switch_fractions(coarse)
    min_seg = kwargs.pop("min_segment", 1e-3 / (len(frac) + 1))
    Tr = kinds[transcription]
    if Tr is BirkhoffPS:
        # the pure form's invisible top mode makes bang-bang optima non-isolated (measured on
        # Bilimoria-Wie: free knots drift to tf = 3.24336 instead of 3.2430835)
        kwargs.setdefault("pure", False)
    fixed_opts = dict(REFINE_IPOPT_OPTIONS)
    fixed_opts.update(ipopt_options or {})
    free_opts = dict(REFINE_IPOPT_OPTIONS, **FREE_KNOT_OPTIONS)
    free_opts.update(ipopt_options or {})

    history, log = [], []

    def record(sol, k, stage):
        entry = {"pass": k, "stage": stage, "segments": int(sol.transcription.segments),
                 "knots": np.asarray(sol.knot_times, float).tolist(), "objective": float(sol.objective),
                 "tf": float(sol.tf), "success": bool(sol.success), "status": str(sol.status),
                 "iterations": int(sol.iterations), "solve_time_s": float(sol.solve_time),
                 "build_time_s": float(sol.build_time), "reintegration_defect": None, "verified": None,
                 "switch_knot_distance": switch_knot_distance(sol) if sol.success else None,
                 "objective_change": None, "kept": False, "best": False, "reason": ""}
        if sol.success and verify_tol is not None:
            entry["reintegration_defect"], _ = _defects(sol)
            entry["verified"] = bool(entry["reintegration_defect"] <= verify_tol)
        history.append(sol)
        log.append(entry)
        return entry

    def judge(entry, best):
        """(kept, reason) of a candidate against the best entry so far."""
        if not entry["success"]:
            return False, f"rejected: not converged (IPOPT {entry['status']})"
        d = entry["objective"] - best["objective"]
        entry["objective_change"] = d
        tol = objective_rtol * max(1.0, abs(best["objective"]))
        vs = f"the best ({best['stage']}, pass {best['pass']})"
        if verify_tol is not None and entry["verified"] != best["verified"]:
            if entry["verified"]:
                return True, (f"kept: objective {d:+.2e} against {vs}, which its re-integration does not "
                              f"confirm (defect {best['reintegration_defect']:.1e} > {verify_tol:.0e}; this "
                              f"one {entry['reintegration_defect']:.1e})")
            return False, (f"rejected: re-integration defect {entry['reintegration_defect']:.1e} > "
                           f"{verify_tol:.0e} (objective {d:+.2e} against {vs}, which is verified)")
        if d > tol:
            return False, f"rejected: objective {d:+.2e} against {vs} (tolerance {tol:.1e})"
        if d < -tol:
            return True, f"kept: objective {d:+.2e} against {vs}"
        return True, f"kept: objective equal to {vs} within {tol:.1e} ({d:+.1e})"

    best = record(coarse, 0, "input")
    best["kept"], best["reason"] = True, "input"
    best_sol = coarse
    source = coarse
    scaling = settled(scaling, coarse.scaled)
    tried = set()
    stop = "rounds exhausted"
    for k in range(1, int(rounds) + 1):
        kept_frac = _spaced(switch_fractions(source), min_seg)
        key = tuple(np.round(kept_frac, 9))
        S = len(kept_frac) + 1
        if max_segments is None:
            max_segments = max(2 * S, S + 4)
        if key in tried:
            stop = f"pass {k}: the switches propose knots already tried"
            break
        if S > max_segments:
            stop = f"pass {k}: the switches propose {S} segments > max_segments = {max_segments}"
            break
        tried.add(key)
        base = dict(grid=grid, nodes=nodes, attitude=attitude, segments=S, **kwargs)
        if S > 1:
            base["knots"] = kept_frac
            base["min_segment"] = min(min_seg, 0.5 / S)
        fixed = solve(problem, Tr(**base), guess=source, ipopt_options=fixed_opts, scaling=scaling)
        candidates = [(fixed, record(fixed, k, "fixed knots"))]
        if free_knots and S > 1 and fixed.success:
            base["knots"] = fixed.knots[1:-1]
            free = solve(problem, Tr(free_knots=True, **base), guess=fixed, ipopt_options=free_opts,
                         scaling=scaling)
            candidates.append((free, record(free, k, "free knots")))
        for sol, entry in candidates:
            entry["kept"], entry["reason"] = judge(entry, best)
            if entry["kept"]:
                best, best_sol = entry, sol
        converged = [sol for sol, _ in candidates if sol.success]
        if not converged:
            stop = f"pass {k}: no solve converged"
            break
        source = converged[-1]
        final_stage = "free knots" if (free_knots and S > 1) else "fixed knots"
        if (best["pass"] > 0 and best["stage"] == final_stage
                and best["switch_knot_distance"] <= 2 * min_seg * (best_sol.tf - best_sol.knot_times[0])):
            stop = f"pass {k}: every switch of the best solution sits on a knot"
            break
    best["best"] = True
    out = best_sol if best_sol is not coarse else copy.copy(coarse)
    out.refine_solutions = history
    out.history = log
    out.refine_stop = stop
    return out


def _require_converged(sol, name, why):
    """A ValueError naming argument ``name`` unless ``sol`` is a converged Solution."""
    if not getattr(sol, "success", False):
        raise ValueError(f"`{name}` did not converge (IPOPT status {getattr(sol, 'status', None)!r}): {why}")


#: IPOPT options of :func:`solve_on_mesh` (overridden by ``ipopt_options``): no bound relaxation (a
#: relaxed bang-bang control undercuts a minimum time, see :data:`REFINE_IPOPT_OPTIONS`), the default
#: barrier and tolerance.  Measured on ``body-thrust`` (effort 1e-3, LGL 8 x 10 on the aligned knots,
#: every motion representation from the baseline): these converge for all 7; the free-knot warm start
#: (:data:`FREE_KNOT_OPTIONS` with ``tol`` 1e-12) failed for 3 of 7 (iteration limit, restoration,
#: "infeasible") and took 2-3 times longer for the others.  On the *pure* minimum-time ``body-thrust``
#: (effort 0, LGL 10 x 10 on the junctions of its planar optimum) the default barrier leaves the basin
#: (dualquat ``Restoration_Failed``, matrix another local optimum 0.5 % longer); a warm start
#: (``mu_init`` 1e-8, ``mu_strategy`` monotone, with ``tol`` 1e-8 for dualquat, whose redundant
#: initial-pose rows keep its dual infeasibility near 2e-3) converges for all 7.
TRANSFER_OPTIONS = {"bound_relax_factor": 0.0, "max_iter": 1000}


def _mesh_transcription(tr, knots=None, free_knots=None, **overrides):
    """A new pseudo-spectral transcription of the class of ``tr`` with its grid, per-segment degrees,
    knots, free-knot mask (fixed knots when ``knots`` are given) and settings (representations,
    velocity steps and integrator, ``path_points``), except ``overrides`` (constructor arguments,
    e.g. ``motion``)."""
    if tr.kind not in ("lagrange", "birkhoff"):
        raise ValueError(f"Expected a pseudo-spectral (LagrangePS or BirkhoffPS) source transcription, "
                         f"got {tr.kind!r}")
    k = np.asarray(tr.knots if knots is None else knots, float).reshape(-1)
    S = k.size + 1
    params = tr.arguments()
    params.pop("min_segment")
    params.update(segments=S, knots=k if S > 1 else None,
                  free_knots=((tr.free_mask if knots is None else False) if free_knots is None
                              else bool(free_knots)) if S > 1 else False)
    if knots is not None:
        params["nodes"] = tr.degrees[0]
    if S > 1:
        params["min_segment"] = min(tr.min_segment, 0.25 * float(np.min(np.diff(np.r_[0.0, k, 1.0]))))
    params.update(overrides)
    return type(tr)(**params)


def solve_on_mesh(problem, source, free_knots=None, ipopt_options=None, scaling="auto", **transcription):
    """Re-solve ``problem`` on the mesh of ``source`` with other transcription settings.

    The new transcription has the class, grid, per-segment degrees, knots (as fractions) and
    free-knot mask of ``source.transcription`` except what ``transcription`` overrides (keyword
    arguments of :class:`LagrangePS` / :class:`BirkhoffPS`, e.g. ``motion="dualquat"``), and the
    solve is warm started from ``source`` with :data:`TRANSFER_OPTIONS`.  The typical use is to
    solve a bang-bang or singular problem with every motion representation on the mesh whose
    knots sit on the switches found with the baseline (:func:`align_knots`,
    :func:`refine_switches`): each representation then solves its own NLP (its own states,
    controls and ``tf``) from the same start.

    Parameters
    ----------
    problem : Problem
    source : Solution
        A converged solve on a pseudo-spectral transcription.
    free_knots : bool, optional
        Free (True) or fixed (False) interior knots; default: the source's mask.
    ipopt_options : dict, optional
        Override :data:`TRANSFER_OPTIONS`.
    scaling : bool, "auto" or dict
        ``solve``'s ``scaling`` for every solve; ``"auto"``: the decision of the input solve
        (``Solution.scaled``), so that warm starts from its optimum are not re-judged.
    **transcription
        Transcription arguments that replace the source's (``nodes`` as an int applies to every
        segment).

    Returns
    -------
    Solution
        The new solve (``success`` is IPOPT's verdict; it is never replaced by the source).

    Raises
    ------
    ValueError
        ``source`` did not converge, is not pseudo-spectral, or a bad transcription argument.
    """
    _require_converged(source, "source", "solve_on_mesh warm starts from a converged solution")
    tr = _mesh_transcription(source.transcription, free_knots=free_knots, **transcription)
    opts = dict(TRANSFER_OPTIONS)
    opts.update(ipopt_options or {})
    return solve(problem, tr, guess=source, ipopt_options=opts, scaling=settled(scaling, source.scaled))


def align_knots(problem, solution, nodes=None, rounds=6, atol=1e-6, margin=0.01, ipopt_options=None,
                scaling="auto", **transcription):
    """Fixed knots on the switches and arc junctions of ``solution``, moved until they stop moving.

    Every round detects the switch and arc-junction times of the bang-bang control components
    of the latest solution (:func:`~spectraltraj.ocp.hp.bang_switches`; those within ``margin``
    of the ends dropped, simultaneous ones merged, as the hp refinement places its switch knots),
    solves with the knots fixed there (one segment of degree ``nodes`` between consecutive
    switches; guess: the latest solution; IPOPT :data:`REFINE_IPOPT_OPTIONS`) and stops when the
    new solution's own switches are within ``atol`` (fraction of the horizon) of its knots.  Knots
    are never free: on a junction of a singular or interior arc the control is continuous and the
    objective is flat in the knot position, and free-knot solves creep there (measured on
    ``body-thrust``: every free-knot hp pass stopped at 500 iterations, the fixed-knot ones
    converge in 70-270).

    Parameters
    ----------
    problem : Problem
    solution : Solution
        A converged solve on a pseudo-spectral transcription (typically a coarse uniform mesh).
    nodes : int, optional
        Degree of every segment of the aligned meshes (default: the largest degree of ``solution``).
    rounds : int
        Maximum number of fixed-knot solves (>= 1).
    atol : float
        Largest distance (fraction of the horizon) between a detected switch and its knot at the
        fixed point.
    margin : float
        Fraction of the horizon near the ends where switches are ignored.
    ipopt_options : dict, optional
        Override :data:`REFINE_IPOPT_OPTIONS`.
    scaling : bool, "auto" or dict
        ``solve``'s ``scaling`` for every solve; ``"auto"``: the decision of the input solve
        (``Solution.scaled``), so that warm starts from its optimum are not re-judged.
    **transcription
        Other transcription arguments that replace the source's (e.g. ``motion``).

    Returns
    -------
    Solution
        The last converged fixed-knot solve (the input itself when none converged), with
        ``knots_aligned`` (the fixed point was reached), ``align_stop`` (why the rounds ended) and
        ``align_history`` (per round: ``knots`` (fractions), ``tf``, ``objective``, ``success``,
        ``status``, ``iterations``, ``solve_time_s``, ``knot_shift`` -- largest distance between
        the detected switches and the knots, as a fraction of the horizon).

    Raises
    ------
    ValueError
        ``solution`` did not converge or a bad argument.
    """
    from .hp import _switch_fractions
    _require_converged(solution, "solution", "align_knots needs a converged solution")
    scaling = settled(scaling, solution.scaled)
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise ValueError(f"Expected `rounds` to be an int >= 1, got {rounds!r}")
    for name, value, lo_open in (("atol", atol, True), ("margin", margin, False)):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"Expected `{name}` to be a number, got {value!r}") from None
        if not (np.isfinite(v) and (v > 0.0 if lo_open else v >= 0.0) and v < 0.5):
            raise ValueError(f"Expected `{name}` in {'(' if lo_open else '['}0, 0.5), got {value!r}")
    atol, margin = float(atol), float(margin)
    fixed = sorted({"knots", "free_knots"} & set(transcription))
    if fixed:
        raise ValueError(f"`{fixed[0]}` is set by align_knots (fixed knots on the detected switches); "
                         f"do not pass it")
    N = max(solution.transcription.degrees) if nodes is None else nodes
    opts = dict(REFINE_IPOPT_OPTIONS)
    opts.update(ipopt_options or {})
    history, sol, stop, aligned = [], solution, f"{rounds} rounds without a fixed point", False
    frac = np.asarray(_switch_fractions(sol, margin), float)
    for k in range(1, int(rounds) + 1):
        if frac.size == 0:
            stop = f"round {k}: no switches detected"
            break
        tr = _mesh_transcription(sol.transcription, knots=frac, free_knots=False, nodes=N, **transcription)
        new = solve(problem, tr, guess=sol, ipopt_options=opts, scaling=scaling)
        rec = dict(round=k, knots=np.r_[0.0, frac, 1.0].tolist(), tf=float(new.tf), objective=float(new.objective),
                   success=bool(new.success), status=str(new.status), iterations=int(new.iterations),
                   solve_time_s=float(new.solve_time), knot_shift=None)
        history.append(rec)
        if not new.success:
            stop = f"round {k}: the fixed-knot solve did not converge ({new.status})"
            break
        sol = new
        nxt = np.asarray(_switch_fractions(sol, margin), float)
        if nxt.size == frac.size:
            rec["knot_shift"] = float(np.max(np.abs(nxt - frac)))
            if rec["knot_shift"] <= atol:
                aligned, stop = True, f"round {k}: every switch within {atol:g} of its knot"
                break
        frac = nxt
    out = sol if sol is not solution else copy.copy(solution)
    out.knots_aligned = aligned
    out.align_stop = stop
    out.align_history = history
    return out
