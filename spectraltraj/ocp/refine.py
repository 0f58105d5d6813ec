"""Switch-time refinement for bang-bang problems (coarse solve -> knots at the switches)."""
from __future__ import annotations

import numpy as np

from .solve import solve
from .transcription import BirkhoffPS, LagrangePS

__all__ = ["refine_switches"]


def _spaced(frac, min_seg):
    """Sorted fractions in ``(0, 1)`` at least ``2 min_seg`` apart (and from the ends), first kept."""
    kept = []
    for f in np.sort(np.asarray(frac, float)):
        if (kept[-1] if kept else 0.0) + 2 * min_seg <= f <= 1.0 - 2 * min_seg:
            kept.append(float(f))
    return kept


def refine_switches(problem, coarse, transcription="lagrange", nodes=8, grid="lgl", attitude="quaternion",
                    free_knots=True, margin=0.02, rounds=4, ipopt_options=None, controls=None, **kwargs):
    """Place segment knots at the switches of a coarse solution and re-solve.

    1. ``coarse.switching_times()`` (sign changes of bounded controls about the
       middle of their range, inside segments and across knots), dropping those
       within ``margin * tf`` of the ends and those closer than twice the
       minimum segment length to the previous one;
    2. solve with those fixed knots (warm start from ``coarse``);
    3. with ``free_knots``, re-solve with the knots free (warm start from 2 with
       a small initial barrier; from a cold barrier the knots drift to worse
       local optima);
    4. if the result (the free-knot solve, or the fixed-knot one when that
       failed) still has switches farther than twice the minimum segment length
       from every knot, repeat 2-3 with knots at the switches of that result, until every
       switch sits on a knot (at most ``rounds`` passes in all).

    Step 4 matters on Bilimoria-Wie: the coarse 4 x 12 Birkhoff solution shows
    the 5 torque switches, but the first free-knot solve stops in a local
    optimum (t_f 7e-5 too high) with knots next to, not at, two switches; the
    second pass (CGL; the fourth on LGL) reaches t_f* = 3.24308327 to ~2e-9.

    Parameters
    ----------
    problem : Problem
    coarse : Solution
        Typically a single-segment solution (Gibbs ringing around the switches).
    transcription : {"lagrange", "birkhoff"}
    nodes, grid, attitude
        Per-segment settings of the refined transcription.
    free_knots : bool
    margin : float
        Fraction of the horizon near the ends where switches are ignored.
    rounds : int
        Maximum number of knot-placement passes (>= 1).
    controls : list of str, optional
        Names of the control blocks whose switches place the knots (default
        all bounded controls).  Use it to leave out controls with singular
        (non-unique) arcs, e.g. the force of a problem whose time is set by
        its rotation.
    ipopt_options : dict, optional
    **kwargs
        Extra transcription arguments; for Birkhoff ``pure`` defaults to False
        here (see :class:`BirkhoffPS`); ``min_segment`` (fraction of the
        horizon) defaults to ``1e-3 / S`` with S the first pass's segments.

    Returns
    -------
    Solution
        The last successful solve (a failed free-knot solve falls back to its
        fixed-knot solution; a failed fixed-knot solve ends the passes and is
        returned); ``.history`` lists every solution (coarse first).
    """
    kinds = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS}
    if transcription not in kinds:
        raise ValueError(f"unknown `transcription` {transcription!r}; valid: {', '.join(kinds)}")
    margin = float(margin)
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"Expected `margin` in [0, 0.5), got {margin}")
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or rounds < 1:
        raise ValueError(f"Expected `rounds` to be an int >= 1, got {rounds!r}")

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

    frac = switch_fractions(coarse)
    min_seg = kwargs.pop("min_segment", 1e-3 / (len(frac) + 1))
    kept = _spaced(frac, min_seg)
    Tr = kinds[transcription]
    if Tr is BirkhoffPS:
        # the pure form's invisible top mode makes bang-bang optima non-isolated (measured on
        # Bilimoria-Wie: free knots drift to tf = 3.24336 instead of 3.2430835)
        kwargs.setdefault("pure", False)
    history = [coarse]
    sol = coarse
    for _ in range(int(rounds)):
        S = len(kept) + 1
        base = dict(grid=grid, nodes=nodes, attitude=attitude, segments=S, **kwargs)
        if S > 1:
            base["knots"] = kept
            base["min_segment"] = min(min_seg, 0.5 / S)
        fixed = solve(problem, Tr(**base), guess=sol, ipopt_options=ipopt_options)
        history.append(fixed)
        sol = fixed
        if free_knots and S > 1 and fixed.success:
            base["knots"] = fixed.knots[1:-1]
            free = solve(problem, Tr(free_knots=True, **base), guess=fixed, ipopt_options=ipopt_options,
                         warm_start=True)
            history.append(free)
            if free.success:   # else go on from the fixed-knot solution
                sol = free
        if not sol.success:
            break
        knots, frac = sol.knots[1:-1], switch_fractions(sol)
        if all(np.any(np.abs(knots - f) < 2 * min_seg) for f in frac):
            break
        kept = _spaced(frac, min_seg)
    sol.history = history
    return sol
