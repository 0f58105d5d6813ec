"""Solve a transcribed problem with IPOPT (``casadi.nlpsol``)."""
from __future__ import annotations

import time

import casadi as ca

from ._nlp import Transcribed
from .options import merge_ipopt_options
from .scaling import automatic_scaling, check_scaling
from .solution import Solution
from .transcription import _PseudoSpectral

__all__ = ["solve", "DEFAULT_IPOPT_OPTIONS", "WARM_START_OPTIONS"]

#: IPOPT defaults (exact Hessian, MUMPS); overridden key by key by ``ipopt_options``
DEFAULT_IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-10,
    "acceptable_tol": 1e-8,
    "acceptable_iter": 10,
    "max_iter": 1000,
    "linear_solver": "mumps",
    # MUMPS' matrix scaling is the bottleneck on the dense Birkhoff/differentiation blocks
    # (5-10x per iteration measured at 1000 nodes); QAMD ordering is the fastest measured
    "mumps_scaling": 0,
    "mumps_permuting_scaling": 0,
    "mumps_pivot_order": 6,
    "mu_strategy": "adaptive",
    "hessian_approximation": "exact",
}


#: assemble the NLP derivatives from cached per-segment-type derivatives
#: (:meth:`~spectraltraj.ocp._nlp.Transcribed.derivative_functions`), expanded or not
SEGMENT_DERIVATIVES = True

#: extra defaults when warm starting from a Solution (small barrier: stay near the guess)
WARM_START_OPTIONS = {"mu_init": 1e-8, "mu_strategy": "monotone"}


def solve(problem, transcription, guess=None, ipopt_options=None, verbose=False, expand=None,
          warm_start=False, scaling="auto", tolerance=None, max_passes=10) -> Solution:
    """Transcribe ``problem`` and solve the NLP with IPOPT.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
    transcription : LagrangePS or BirkhoffPS
    guess : Solution, callable, dict or None
        A :class:`Solution` (warm start / continuation in N: interpolated
        onto the new grid, with its ``tf``, ``p`` and, for the same number of
        free-knot segments, its knots); a callable ``t -> dict(x=(nx,),
        u=(nu,), R=(3, 3))`` (missing keys use the defaults); a dict with
        ``t`` (m,), ``x`` (m, nx), ``u`` (m, nu), ``R`` (m, 3, 3) (linear
        interpolation), ``tf`` and ``p``.  Default: states linear between
        fixed boundary values, controls at their guess, attitude along the
        geodesic between the fixed boundary attitudes, ``tf = tf_guess``.
    ipopt_options : dict, optional
        IPOPT options overriding :data:`DEFAULT_IPOPT_OPTIONS`.
    verbose : bool
        IPOPT iteration log (print_level 5) and CasADi timings.
    expand : bool, optional
        Expand the MX graph to SX before solving (faster evaluation, slower
        construction for large grids).  Default: for small grids (at most 400
        nodes and ``S n^2 nx <= 4e4``; at most 64 nodes with a velocity-based
        body, whose expanded Hessian is slow to build on large grids).
    warm_start : bool
        Add :data:`WARM_START_OPTIONS` (small initial barrier parameter) to the
        IPOPT defaults.  Pays off when the guess is (nearly) optimal for the
        new NLP, e.g. freeing the knots of a converged fixed-knot solution;
        hurts continuation from a coarse grid (measured, Bilimoria-Wie,
        Birkhoff 40 x 25 from N = 30: 37 iterations with, 15 without).
    scaling : bool, "auto" or dict
        ``"auto"`` (default): solve the automatically scaled NLP
        (:class:`~spectraltraj.ocp.scaling.NLPScaling`, Betts' rules: variables from
        their bounds, guess and boundary values, constraint rows other than the
        collocation defects from their gradients, the objective to a gradient of 0.1
        at the initial point; no variable scale below 1 and no row factor below 1e-2, as
        IPOPT's tests act on the scaled NLP) unless the problem is already well
        scaled (every variable group's guess / fixed magnitude at most 10 and the
        objective's sensitivity to it within a factor 10 of 1,
        :attr:`~spectraltraj.ocp.scaling.NLPScaling.well_scaled`), then exactly the
        unscaled NLP; ``True``: always scaled; ``False``: never.  A dict passes
        options to :class:`~spectraltraj.ocp.scaling.NLPScaling` (``shift``,
        ``constraints``, ``objective``) and always scales.  The result is mapped
        back: states, multipliers and costates are those of the original NLP.
        Measured (scripts/bench_scaling.py, table in :mod:`spectraltraj.ocp.scaling`):
        the Betts slew (J ~ 1e3-1e4 kg m^2, |u| <= 50 N m, t_f 28.6 s) from the
        default guess reaches the grid's best optimum with ``Solve_Succeeded`` on
        Lagrange and Birkhoff, LGL and CGL 4 x 12, in about half the iterations of
        the unscaled NLP; the unit slews, decoupled and body-thrust are well scaled
        (solved unscaled); docking, docking-min-time and helix-tracking are scaled.

    tolerance : float, optional
        Solve to this accuracy by hp mesh refinement (:mod:`spectraltraj.ocp.hp`),
        starting from ``transcription``'s mesh: ``success`` is then True only
        when the relative error estimate of every segment and its segment-wise
        re-integration are within ``tolerance`` (in [1e-13, 1)).
    max_passes : int
        Most refinement passes (solves on distinct meshes) with ``tolerance``.

    Returns
    -------
    Solution
        Never raises on IPOPT failure: ``success`` is False and ``status``
        holds IPOPT's return status.
    """
    if not isinstance(transcription, _PseudoSpectral):
        raise ValueError(f"Expected `transcription` to be a transcription object (LagrangePS, BirkhoffPS, "
                         f"Trapezoidal, HermiteSimpson, MultipleShooting), got {transcription!r}")
    scaling = check_scaling(scaling)
    if tolerance is not None:
        from .hp import solve_to_tolerance
        return solve_to_tolerance(problem, transcription, tolerance, max_passes=max_passes, guess=guess,
                                  ipopt_options=ipopt_options, verbose=verbose, expand=expand,
                                  warm_start=warm_start, scaling=scaling)
    t_build = time.perf_counter()
    tp = Transcribed(problem, transcription)
    w0 = tp.initial_guess(guess)
    lbx, ubx = tp.bounds()
    opts = merge_ipopt_options(DEFAULT_IPOPT_OPTIONS, ipopt_options,
                               extra=WARM_START_OPTIONS if warm_start else None, verbose=verbose)
    if expand is None:
        # SX expansion of the dense D / B products costs S n^2 nx nodes
        # (measured: Birkhoff 40 x 25 nodes expanded build 7.8 s + solve 5.8 s, MX 1.3 s + 6.2 s;
        #  Lagrange N = 100 expanded build 15 s)
        # velocity-based bodies: expanded only on small grids (their expanded Hessian is slow to
        # build beyond; measured SE(3) decoupled 2 x 13: MX 290 s, SX 12 s in all)
        # with SEGMENT_DERIVATIVES the expanded derivatives cost per segment *type* (distinct grid
        # families and degrees), not per segment, so the segment count no longer matters
        # (measured docking-min-time, LGL 8 x 16: MX 0.43 s per IPOPT iteration, 36 s of 84 s in
        # function evaluations; expanded 0.23 s per iteration, 12 s of 133 s; builds 1.4 / 2.7 s)
        pts = tp.total_points
        if SEGMENT_DERIVATIVES and opts.get("hessian_approximation") == "exact":
            types = {(g.family, g.N): m for g, m in zip(tp.grids, tp.m)}
            expand = sum(m * m for m in types.values()) * tp.nxs <= 4e4 and pts <= 2000
        else:
            small = pts <= 400 and sum(m * m for m in tp.m) * tp.nxs <= 4e4
            expand = small and (not tp.has_link or pts <= 64)
    scale = automatic_scaling(tp, w0, scaling)
    if scale:
        opts = scale.ipopt_options(opts)
    nlp = scale.nlp if scale else {"x": tp.wsym, "f": tp.J, "g": tp.gsym}
    nlp_opts = {"ipopt": opts, "print_time": bool(verbose), "expand": bool(expand), "error_on_fail": False}
    if (expand or scale is None) and SEGMENT_DERIVATIVES and opts.get("hessian_approximation") == "exact":
        # derivatives per segment type (cached across meshes and solves), not CasADi's of the whole
        # graph, expanded or not (measured BirkhoffPS lgl 400 x 24, MX: CasADi's Lagrangian Hessian
        # costs 9.4 s of sparsity detection alone, nlpsol 13 s; per segment type 2-5 s in all; at
        # 40 x 24 jac_g + hess_lag per IPOPT iteration 0.2 s -> 0.02 s, identical iterates); the
        # scaled NLP reuses them on expanded graphs (NLPScaling.with_derivatives builds SX)
        try:
            derivatives = tp.derivative_functions(expand=bool(expand))
        except RuntimeError:        # a graph that does not expand, or inputs that are not selections
            derivatives = None
        if derivatives is not None:
            if scale:
                nlp, derivatives = scale.with_derivatives(derivatives, tp.oracle)
            elif expand:            # the oracle (f, g) expanded here, so that nlpsol expands nothing else
                xs = ca.SX.sym("w", tp.wsym.sparsity())
                f_sx, g_sx = tp.oracle(xs)
                nlp = {"x": xs, "f": f_sx, "g": g_sx}
            # no_nlp_grad: nlpsol's own Lagrangian gradient (only for lam_p, the multipliers of
            # nlpsol's parameter, not used here) is an AD pass over the whole graph (measured
            # BirkhoffPS lgl 40 x 24 expanded: nlpsol 4.0 s -> 0.34 s)
            nlp_opts.update(derivatives, expand=False, no_nlp_grad=True, calc_lam_p=False)
    solver = ca.nlpsol("solver", "ipopt", nlp, nlp_opts)
    args = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=tp.lbg_v, ubg=tp.ubg_v)
    if scale:
        args = scale.arguments(solver, **args)
    build_time = time.perf_counter() - t_build
    t = time.perf_counter()
    res = solver(**args)
    if scale:
        res = scale.unscale(res)
    solve_time = time.perf_counter() - t
    stats = solver.stats()
    return Solution(tp, solver, res, stats, solve_time, build_time, scaled=scale is not None)
