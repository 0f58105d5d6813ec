"""Switch-time refinement for bang-bang problems (coarse solve -> knots at the switches)."""
from __future__ import annotations

import numpy as np

from .solve import solve
from .transcription import BirkhoffPS, LagrangePS

__all__ = ["refine_switches"]


def refine_switches(problem, coarse, transcription="lagrange", nodes=8, grid="lgl", attitude="quaternion",
                    free_knots=True, margin=0.02, ipopt_options=None, **kwargs):
    """Place segment knots at the switches of a coarse solution and re-solve.

    1. ``coarse.switching_times()`` (sign changes of bounded controls about the
       middle of their range), dropping those within ``margin * tf`` of the
       ends and merging those closer than twice the minimum segment length;
    2. solve with those fixed knots (warm start from ``coarse``);
    3. with ``free_knots``, re-solve with the knots free (warm start from 2 with
       a small initial barrier; from a cold barrier the knots drift to worse
       local optima).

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
    ipopt_options : dict, optional
    **kwargs
        Extra transcription arguments; for Birkhoff ``pure`` defaults to False
        here (see :class:`BirkhoffPS`).

    Returns
    -------
    Solution
        The last solve; ``.history`` lists every solution (coarse first).
    """
    kinds = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS}
    if transcription not in kinds:
        raise ValueError(f"unknown `transcription` {transcription!r}; valid: {', '.join(kinds)}")
    margin = float(margin)
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"Expected `margin` in [0, 0.5), got {margin}")
    t0, tf = coarse.knot_times[0], coarse.tf
    frac = (np.asarray(coarse.switching_times(), float) - t0) / (tf - t0)
    frac = frac[(frac > margin) & (frac < 1.0 - margin)]
    S = len(frac) + 1
    min_seg = kwargs.pop("min_segment", 1e-3 / S)
    kept = []
    for f in frac:
        if (kept[-1] if kept else 0.0) + 2 * min_seg <= f <= 1.0 - 2 * min_seg:
            kept.append(f)
    S = len(kept) + 1
    Tr = kinds[transcription]
    if Tr is BirkhoffPS:
        # the pure form's invisible top mode makes bang-bang optima non-isolated (measured on
        # Bilimoria-Wie: free knots drift to tf = 3.24336 instead of 3.2430835)
        kwargs.setdefault("pure", False)
    history = [coarse]
    base = dict(grid=grid, nodes=nodes, attitude=attitude, segments=S, **kwargs)
    if S > 1:
        base["knots"] = kept
        base["min_segment"] = min(min_seg, 0.5 / S)
    sol = solve(problem, Tr(**base), guess=coarse, ipopt_options=ipopt_options)
    history.append(sol)
    if free_knots and S > 1 and sol.success:
        base["knots"] = sol.knots[1:-1]
        sol = solve(problem, Tr(free_knots=True, **base), guess=sol, ipopt_options=ipopt_options,
                    warm_start=True)
        history.append(sol)
    sol.history = history
    return sol
