"""Benchmark: Bilimoria-Wie minimum-time slew, pseudo-spectral transcriptions vs a Hermite-Simpson baseline.

1. Reference t_f* computed in the run by two independent methods: Hermite-Simpson (HS,
   written here with CasADi) at doubling interval counts with observed-order Richardson
   extrapolation, and the spectral solution with knots at the torque switches.
2. Time to reach |t_f - t_f*| <= 1e-4, 1e-6, 1e-8 for HS, fixed-knot Birkhoff and
   Lagrange (8 segments, quaternion) and the switch-refined spectral pipeline (all
   solves counted) and Birkhoff 40 x N warm started, with ratios against HS in the same process.
3. Conditioning of the constraint Jacobian vs N, single segment, Birkhoff vs Lagrange.
4. Large N: Birkhoff 40 x 25 warm started; single-segment Birkhoff time per iteration
   at N = 64..256 extrapolated to N = 1000; matrix and velocity attitudes at one N.
Writes section "slew" of docs/benchmarks.md.

    /work/venv/bin/python scripts/bench_slew.py            # default (~6 min on the loaded 2-core box)
    /work/venv/bin/python scripts/bench_slew.py --quick    # reduced (~3 min)
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _benchdoc import write_section  # noqa: E402

from problems.slew import BILIMORIA_WIE_TF, bilimoria_wie, eigenaxis_guess, slew_data  # noqa: E402
from spectraltraj.kinematics import (matrix_to_quat, quat_conj, quat_mul, quat_sign_continuous,  # noqa: E402
                                     quat_to_matrix)

TOLS = (1e-4, 1e-6, 1e-8)
COND_MAX_VARS = 2500  # dense SVD only below this many decision variables
IPOPT = {"tol": 1e-10, "max_iter": 1000}
DRIFT = 1e-5  # a switch-pipeline run this far above t_f* ended in a different local optimum


# ----------------------------------------------------------------------------- baseline
def _continuous_quats(Rs):
    """Unit quaternions (n, 4) of rotations (n, 3, 3), neighbours sign-continuous."""
    return np.asarray(quat_sign_continuous(matrix_to_quat(np.asarray(Rs, float))), float)


def hermite_simpson(problem, intervals, guess, ipopt_options=None):
    """Separated Hermite-Simpson transcription with quaternion attitude (the baseline).

    States ``(q, w)`` at ``intervals + 1`` knots and at the midpoints, controls at knots
    and midpoints, free ``tf``.  Quaternion norm is not constrained (it is conserved by
    the kinematics up to the O(h^4) truncation); the target attitude is imposed sign
    free, ``vec(conj(q_target) * q_f) = 0``.

    Returns
    -------
    dict
        tf, success, status, iterations, solve_time, jac_nnz, n_vars, cond (or None).
    """
    data = slew_data(problem)
    J = data.inertia
    umax = data.umax
    q0 = _continuous_quats(data.R0[None])[0]
    qt = _continuous_quats(data.Rf[None])[0]
    w0 = data.initial_rate
    K = int(intervals)

    x, u = ca.SX.sym("x", 7), ca.SX.sym("u", 3)
    q, w = x[:4], x[4:]
    qdot = 0.5 * quat_mul(q, ca.vertcat(0, w))
    wdot = ca.mtimes(ca.DM(np.linalg.inv(J)), u - ca.cross(w, ca.mtimes(ca.DM(J), w)))
    f = ca.Function("f", [x, u], [ca.vertcat(qdot, wdot)])

    X, Xm = ca.SX.sym("X", 7, K + 1), ca.SX.sym("Xm", 7, K)
    U, Um = ca.SX.sym("U", 3, K + 1), ca.SX.sym("Um", 3, K)
    tf = ca.SX.sym("tf")
    h = tf / K
    fk, fm = f.map(K + 1)(X, U), f.map(K)(Xm, Um)
    g_mid = Xm - 0.5 * (X[:, :-1] + X[:, 1:]) - h / 8 * (fk[:, :-1] - fk[:, 1:])
    g_col = X[:, 1:] - X[:, :-1] - h / 6 * (fk[:, :-1] + 4 * fm + fk[:, 1:])
    qf_rel = quat_mul(quat_conj(ca.DM(qt)), X[:4, -1])
    g = ca.vertcat(ca.vec(g_mid), ca.vec(g_col), X[:, 0] - ca.DM(np.r_[q0, w0]), X[4:, -1], qf_rel[1:])
    lbg, ubg = np.zeros(g.numel()), np.zeros(g.numel())
    for b, sdir, alpha in data.keep_out:  # (R(q) b) . s <= cos(alpha) at knots and midpoints
        qq = ca.SX.sym("qq", 4)
        cone = ca.Function("cone", [qq], [ca.dot(ca.mtimes(quat_to_matrix(qq / ca.norm_2(qq)), ca.DM(b)),
                                                  ca.DM(sdir))])
        gc = ca.vec(ca.horzcat(cone.map(K + 1)(X[:4, :]), cone.map(K)(Xm[:4, :])))
        g = ca.vertcat(g, gc)
        lbg = np.r_[lbg, np.full(gc.numel(), -np.inf)]
        ubg = np.r_[ubg, np.full(gc.numel(), math.cos(alpha))]
    z = ca.vertcat(ca.vec(X), ca.vec(Xm), ca.vec(U), ca.vec(Um), tf)

    big = np.inf
    wlo = -data.rate_max if data.rate_max is not None else np.full(3, -big)
    xlo = np.r_[np.full(4, -1.5), wlo]
    xup = -xlo
    lbz = np.r_[np.tile(xlo, 2 * K + 1), np.tile(-umax, 2 * K + 1), problem.tf_bounds[0]]
    ubz = np.r_[np.tile(xup, 2 * K + 1), np.tile(umax, 2 * K + 1), problem.tf_bounds[1]]

    T = guess.T
    tk, tm = np.linspace(0, T, K + 1), (np.arange(K) + 0.5) * T / K
    gk, gm = guess(tk), guess(tm)
    qk = _continuous_quats(gk["R"])
    qm = _continuous_quats(np.concatenate([gk["R"][:1], gm["R"]]))[1:]
    if qm[0] @ qk[0] < 0:
        qm = -qm
    z0 = np.r_[np.c_[qk, gk["x"]].ravel(), np.c_[qm, gm["x"]].ravel(),
               gk["u"].ravel(), gm["u"].ravel(), T]

    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
    opts.update({f"ipopt.{k}": v for k, v in (ipopt_options or IPOPT).items()})
    nlp = {"x": z, "f": tf, "g": g}
    tb = time.perf_counter()
    solver = ca.nlpsol("hs", "ipopt", nlp, opts)
    build = time.perf_counter() - tb
    t0 = time.perf_counter()
    res = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    jac = ca.Function("jac_g_hs", [z], [ca.jacobian(g, z)])
    jac_sp = jac.sparsity_out(0)
    cond = None
    if z.numel() <= COND_MAX_VARS:
        cond = _cond(np.asarray(jac(res["x"])))
    return dict(tf=float(res["x"][-1]), success=bool(st["success"]), status=st["return_status"],
                iterations=int(st["iter_count"]), solve_time=wall, build_time=build, jac_nnz=int(jac_sp.nnz()),
                n_vars=int(z.numel()), cond=cond)


def _cond(A):
    s = np.linalg.svd(np.asarray(A, float), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


# ----------------------------------------------------------------------------- spectral
def _run(problem, tr, guess, warm_start=False):
    from spectraltraj.ocp import solve

    return solve(problem, tr, guess=guess, ipopt_options=dict(IPOPT), warm_start=warm_start)


def _all_switches(sol):
    """Switch times of a knots-at-switches solution (``Solution.switching_times`` sees switches inside
    segments and on knots, and keeps close pairs apart)."""
    return np.sort(np.asarray(sol.switching_times(), float))


def switch_pipeline(problem, guess, nodes, second_pass=True):
    """Coarse Birkhoff 4 x 12 -> ``refine_switches`` (degree 12) -> optionally knots at *all* switches
    (second pass, degree ``nodes``, fixed then free knots, pure=False Birkhoff).  Returns (solution,
    total wall time incl. NLP construction, total iterations, list of stage tf)."""
    from spectraltraj.ocp import BirkhoffPS, refine_switches

    t0 = time.perf_counter()
    coarse = _run(problem, BirkhoffPS(grid="cgl", nodes=12, segments=4), guess)
    sol = refine_switches(problem, coarse, transcription="birkhoff", grid="cgl",
                          nodes=12 if second_pass else nodes, ipopt_options=dict(IPOPT))
    hist = list(sol.refine_solutions)
    if second_pass and sol.success:
        frac = _all_switches(sol) / sol.tf
        base = dict(grid="cgl", nodes=nodes, segments=frac.size + 1, knots=frac, pure=False, min_segment=1e-4)
        fixed = _run(problem, BirkhoffPS(**base), sol)
        hist.append(fixed)
        if fixed.success:
            base["knots"] = fixed.knots[1:-1]
            sol = _run(problem, BirkhoffPS(free_knots=True, **base), fixed, warm_start=True)
            hist.append(sol)
        else:
            sol = fixed
    wall = time.perf_counter() - t0
    return sol, wall, sum(int(h.iterations) for h in hist), [float(h.tf) for h in hist]


def _stats(sol, cond=False):
    st = sol.nlp_stats
    c = float(sol.jacobian_condition()) if cond and st["n_var"] <= COND_MAX_VARS else None
    return dict(tf=float(sol.tf), success=bool(sol.success), status=sol.status, iterations=int(sol.iterations),
                solve_time=float(sol.solve_time), build_time=float(sol.build_time),
                wall=float(sol.solve_time + sol.build_time), jac_nnz=st["jac_nnz"], n_vars=st["n_var"], cond=c)


# ----------------------------------------------------------------------------- reference
def richardson(Ks, tfs):
    """Observed order and extrapolated limit from a doubling sequence.

    Order ``p``: least-squares slope of ``log|tf_K - tf_2K|`` against ``log K`` (all consecutive
    differences).  Limit: ``tf_last + d_last / (2^p - 1)`` with ``d_last = tf_last - tf_prev``.
    Returns (p, limit, monotone) -- ``monotone`` False when the differences change sign, in which
    case the extrapolation is not justified and ``|d_last| / (2^p - 1)`` is only an error scale."""
    K, t = np.asarray(Ks, float), np.asarray(tfs, float)
    d = np.diff(t)
    p = -np.polyfit(np.log(K[1:]), np.log(np.abs(d)), 1)[0]
    lim = t[-1] + d[-1] / (2.0 ** p - 1.0)
    return float(p), float(lim), bool(np.all(np.sign(d) == np.sign(d[-1])))


# ----------------------------------------------------------------------------- report
def _fmt(v, spec):
    return "—" if v is None else format(v, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reduced run (~3 min)")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md")
    args = ap.parse_args(argv)
    from spectraltraj.ocp import BirkhoffPS, LagrangePS

    q = args.quick
    K_hs = [16, 32, 64, 128, 256, 512] + ([] if q else [1024])
    N_fixed = [6, 8, 12] if q else [6, 8, 12, 16, 24]
    N_pipe = [8, 16] if q else [8, 12, 16]
    N_cond = [16, 32, 64]
    N_single = [64, 128] if q else [64, 128, 256]
    N_att = 16 if q else 32
    N_40 = [15, 25] if q else [15, 20, 25]
    problem = bilimoria_wie()
    guess = eigenaxis_guess(problem)
    cmd = "/work/venv/bin/python scripts/bench_slew.py" + (" --quick" if q else "")
    out = []

    def say(s=""):
        print(s, flush=True)
        out.append(s)

    # -- 1. reference ---------------------------------------------------------------------
    print("HS baseline ...", flush=True)
    hs = []
    for K in K_hs:
        r = hermite_simpson(problem, K, guess, IPOPT)
        r["wall"] = r["solve_time"] + r["build_time"]
        hs.append((K, r))
        print(f"  K={K}: tf={r['tf']:.10f} {r['status']} it={r['iterations']} {r['wall']:.2f} s", flush=True)
    ok = [(K, r) for K, r in hs if r["success"]]
    p_hs, tf_rich, mono = richardson([K for K, _ in ok[-4:]], [r["tf"] for _, r in ok[-4:]])
    print("switch pipeline ...", flush=True)
    pipe = []
    for N in N_pipe:
        sol, wall, it, stages = switch_pipeline(problem, guess, N)
        v = sol.verify()
        pipe.append((N, sol, wall, it, stages, v))
        print(f"  N={N}: tf={sol.tf:.10f} stages={['%.7f' % s for s in stages]} {wall:.2f} s "
              f"defect={v['max_defect']:.1e}", flush=True)
    sol1, wall1, it1, _ = switch_pipeline(problem, guess, 16, second_pass=False)
    v1 = sol1.verify()
    good = [e for e in pipe if e[1].success]
    # every pipeline run re-integrates with a ~1e-9 defect, i.e. is a feasible slew: the smallest t_f among
    # them is the best upper bound (a run that ended in a worse local optimum is flagged below)
    best = min(good, key=lambda e: e[1].tf) if good else None
    tf_spec = best[1].tf if good else float("nan")
    tf_ref = tf_spec if good else tf_rich
    d_last = ok[-1][1]["tf"] - ok[-2][1]["tf"]
    say(f"Bilimoria–Wie (J = I, |u_i| ≤ 1, 180° about z). Command: `{cmd}`. IPOPT {IPOPT} (plus the library "
        f"defaults for the spectral solves), CGL grids, the same perturbed eigenaxis guess everywhere. Times are "
        f"wall time of NLP construction + IPOPT on a shared, loaded 2-core machine (noisy to ~±30 %).")
    say()
    say("### 1. Reference t_f*")
    say()
    say("| method | t_f |")
    say("|---|---|")
    for K, r in hs:
        say(f"| HS K = {K} | {r['tf']:.10f}{'' if r['success'] else ' (' + r['status'] + ')'} |")
    say(f"| HS Richardson, last {min(4, len(ok))} K, observed order p = {p_hs:.2f}"
        f"{'' if mono else ' (differences alternate in sign: extrapolation not justified)'} "
        f"| {tf_rich:.10f} |")
    for N, sol, wall, it, stages, v in pipe:
        say(f"| spectral, knots at all {len(sol.knots) - 2} switches, N = {N} per segment "
            f"(defect {v['max_defect']:.1e}, final attitude err {v['final_attitude_error_deg']:.1e}°) "
            f"| {sol.tf:.10f}{'' if sol.success else ' (' + sol.status + ')'}"
            f"{' (worse local optimum: the knot stages drifted)' if sol.tf - tf_ref > DRIFT else ''} |")
    say(f"| `refine_switches` alone (its {len(sol1.knots) - 2} detected switches), N = 16 "
        f"(defect {v1['max_defect']:.1e}) | {sol1.tf:.10f} |")
    say(f"| published (4 decimals) | {BILIMORIA_WIE_TF:.4f} |")
    say()
    say(f"t_f* = {tf_ref:.10f} (spectral, N = {best[0] if good else '—'}, the smallest t_f of the "
        f"switch-pipeline runs, all of which re-integrate as feasible slews). Spectral − HS Richardson = "
        f"{tf_spec - tf_rich:+.1e}; spectral − HS K = {ok[-1][0]} = {tf_spec - ok[-1][1]['tf']:+.1e} (last HS "
        f"step {d_last:+.1e}); spectral N = {good[0][0] if good else '—'} vs N = {best[0] if good else '—'}: "
        f"{(good[0][1].tf - tf_spec) if good else float('nan'):+.1e}; t_f* − published = "
        f"{tf_ref - BILIMORIA_WIE_TF:+.1e}.")
    say()

    # -- 2. time to accuracy ----------------------------------------------------------------
    print("fixed-knot spectral ...", flush=True)
    series = {"HS baseline (K intervals)": [(K, r["tf"], r["wall"], r["iterations"], r["success"]) for K, r in hs]}
    for name, cls in (("Birkhoff", BirkhoffPS), ("Lagrange", LagrangePS)):
        rows = []
        for N in N_fixed:
            r = _stats(_run(problem, cls(grid="cgl", nodes=N, segments=8), guess))
            rows.append((N, r["tf"], r["wall"], r["iterations"], r["success"]))
            print(f"  {name} 8x{N}: tf={r['tf']:.10f} {r['wall']:.2f} s", flush=True)
        series[f"{name} fixed knots, 8 segments × N"] = rows
    print("Birkhoff 40 x N warm started ...", flush=True)
    rows, coarse = [], None
    for N in N_40:
        t0 = time.perf_counter()
        coarse = _run(problem, BirkhoffPS(grid="cgl", nodes=12, segments=4), guess)
        big = _run(problem, BirkhoffPS(grid="cgl", nodes=N, segments=40), coarse)
        wall_big = time.perf_counter() - t0
        rows.append((N, big.tf, wall_big, int(coarse.iterations + big.iterations), big.success))
        print(f"  40x{N}: tf={big.tf:.10f} {wall_big:.2f} s", flush=True)
    k40 = "Birkhoff fixed knots, 40 segments × N (warm start from 4×12)"
    series[k40] = rows
    series["refine_switches (coarse 4×12 + refine), N"] = [(16, sol1.tf, wall1, it1, sol1.success)]
    series["switch pipeline (coarse + refine + all switches), N"] = [(N, s.tf, w, it, s.success)
                                                                   for N, s, w, it, _, _ in pipe]
    say("### 2. Time to accuracy (errors against t_f*)")
    say()
    say("| method | N / K | t_f − t_f* | iter | time [s] |")
    say("|---|---|---|---|---|")
    for label, rows in series.items():
        for N, tf, wall, it, succ in rows:
            say(f"| {label} | {N} | {tf - tf_ref:+.1e}{'' if succ else ' (failed)'} | {it} | {wall:.2f} |")
    say()

    def t_to(rows, tol):
        t = [w for _, tf, w, _, s in rows if s and abs(tf - tf_ref) <= tol]
        return min(t) if t else None

    base = series["HS baseline (K intervals)"]
    ref_N = best[0] if good else None
    pipe_key = "switch pipeline (coarse + refine + all switches), N"
    say(f"Time to reach |t_f − t_f*| ≤ tol (cheapest qualifying run); ratio = HS time / method time "
        f"(> 1: faster than HS). The pipeline run with N = {ref_N} defines t_f* and is left out of this table.")
    say()
    say("| method | " + " | ".join(f"≤ {tol:g} [s] | ratio" for tol in TOLS) + " |")
    say("|---|" + "---|---|" * len(TOLS))
    for label, rows in series.items():
        if label == pipe_key:
            rows = [r for r in rows if r[0] != ref_N]
        cells = []
        for tol in TOLS:
            tt, tb = t_to(rows, tol), t_to(base, tol)
            cells += [_fmt(tt, ".2f"), f"{tb / tt:.2g}×" if (tt and tb) else "—"]
        say(f"| {label} | " + " | ".join(cells) + " |")
    say()
    n_sw = len(best[1].knots) - 2 if good else 0
    pipe_it = ", ".join(str(it) for _, _, _, it, _, _ in pipe)
    pipe_wall = min([w for _, s_, w, _, _, _ in pipe if s_.success and abs(s_.tf - tf_ref) <= DRIFT] or [np.nan])
    agree = [e[1].tf for e in good if abs(e[1].tf - tf_ref) <= DRIFT]
    spread = float(np.ptp(agree)) if len(agree) > 1 else float("nan")
    verdict, winners = [], {}
    for tol in TOLS:
        fastest = [(t_to([r for r in rows if not (label == pipe_key and r[0] == ref_N)], tol), label)
                   for label, rows in series.items()]
        fastest = sorted(f for f in fastest if f[0] is not None)
        winners[tol] = fastest[0][1].split(' (')[0] if fastest else None
        if fastest and np.isfinite(spread) and tol < spread:
            verdict.append(f"≤ {tol:g}: not verifiable (below the {spread:.1e} self-agreement of the "
                           f"switch-pipeline runs that define t_f*)")
        else:
            verdict.append(f"≤ {tol:g}: " + (f"{winners[tol]} ({fastest[0][0]:.2f} s)"
                                             if fastest else "no run qualifies"))
    e_hs = ", ".join(f"{r['tf'] - tf_ref:+.0e}" for _, r in hs)
    e40 = ", ".join(f"{tf - tf_ref:+.0e}" for _, tf, _, _, _ in series[k40])
    say("Fastest per tolerance — " + "; ".join(verdict) + f". Why: the optimum is bang-bang ({n_sw} "
        f"switch knots in the pipeline, incl. close pairs). On a fixed grid every switch that falls inside "
        f"an interval leaves an O(h)–O(h²) error whose size depends on where it falls, so the errors are "
        f"erratic in K or N (HS, K = {K_hs[0]}…{K_hs[-1]}: {e_hs}; "
        f"Birkhoff 40 × N for N = {', '.join(map(str, N_40))}: {e40}) and fixed-knot spectral segments converge only "
        f"algebraically (Gibbs ringing). At 1e-4 the winner is {winners.get(1e-4)}; at 1e-6 {winners.get(1e-6)}. "
        f"Many short Birkhoff segments warm started from a coarse solve are sparse (~80 iterations), but "
        f"their accuracy is not monotone in N and must be checked against t_f*. Knots at the switches make every arc "
        f"smooth, so the error is set by N (N = {pipe[0][0]} per segment re-integrates with defect "
        f"{pipe[0][5]['max_defect']:.0e}; N = {good[0][0] if good else '—'} and {ref_N} agree to "
        f"{spread:.1e}); this is the only route whose accuracy is verifiable by its own convergence, but "
        f"finding the switches costs extra NLPs whose knot stages need hundreds of IPOPT iterations "
        f"(pipeline totals {pipe_it}) and can end in a worse local optimum (flagged in table 1), so it "
        f"costs {pipe_wall:.0f} s. A tolerance below that self-agreement cannot be claimed by any run.")
    say()

    # -- 3. conditioning --------------------------------------------------------------------
    print("conditioning ...", flush=True)
    say("### 3. Conditioning vs N (single segment, quaternion attitude)")
    say()
    say("| transcription | N | t_f − t_f* | iter | time [s] | Jac nnz | cond(J) |")
    say("|---|---|---|---|---|---|---|")
    conds = {}
    for name, cls in (("Birkhoff (pure)", BirkhoffPS), ("Lagrange", LagrangePS)):
        for N in N_cond:
            r = _stats(_run(problem, cls(grid="cgl", nodes=N), guess), cond=True)
            conds.setdefault(name, []).append(r["cond"])
            say(f"| {name} | {N} | {r['tf'] - tf_ref:+.1e} | {r['iterations']} | {r['wall']:.2f} "
                f"| {r['jac_nnz']} | {_fmt(r['cond'], '.2e')} |")
    say()
    say("cond growth N = {}→{}: ".format(N_cond[0], N_cond[-1]) + "; ".join(
        f"{k} {v[-1] / v[0]:.1f}×" for k, v in conds.items() if v[0] and v[-1]) + ".")
    say()

    # -- 4. large N -------------------------------------------------------------------------
    print("large N ...", flush=True)
    say("### 4. Large N")
    say()
    say("| run | nodes | t_f − t_f* | iter | time [s] | s / iter | Jac nnz |")
    say("|---|---|---|---|---|---|---|")
    rb = _stats(big)  # the last 40 x N run of section 2 (N = 25)
    say(f"| Birkhoff 40 × {N_40[-1]} (warm start from 4 × 12, total incl. coarse) | {40 * (N_40[-1] + 1)} | {rb['tf'] - tf_ref:+.1e}"
        f"{'' if rb['success'] else ' (' + rb['status'] + ')'} | {rb['iterations']} | {wall_big:.2f} "
        f"| {rb['solve_time'] / max(rb['iterations'], 1):.3f} | {rb['jac_nnz']} |")
    per_it = []
    for N in N_single:
        r = _stats(_run(problem, BirkhoffPS(grid="cgl", nodes=N), guess))
        pit = r["solve_time"] / max(r["iterations"], 1)
        per_it.append((N, pit))
        say(f"| Birkhoff single segment | {N + 1} | {r['tf'] - tf_ref:+.1e}"
            f"{'' if r['success'] else ' (' + r['status'] + ')'} | {r['iterations']} | {r['wall']:.2f} "
            f"| {pit:.3f} | {r['jac_nnz']} |")
    for att in ("matrix", "velocity"):
        r = _stats(_run(problem, BirkhoffPS(grid="cgl", nodes=N_att, attitude=att), guess))
        say(f"| Birkhoff single segment, {att} attitude | {N_att + 1} | {r['tf'] - tf_ref:+.1e}"
            f"{'' if r['success'] else ' (' + r['status'] + ')'} | {r['iterations']} | {r['wall']:.2f} "
            f"| {r['solve_time'] / max(r['iterations'], 1):.3f} | {r['jac_nnz']} |")
    Ns, ts = np.array([n for n, _ in per_it], float), np.array([t for _, t in per_it])
    expo = float(np.polyfit(np.log(Ns), np.log(ts), 1)[0])
    t1000 = float(ts[-1] * (1000.0 / Ns[-1]) ** max(expo, 3.0))
    say()
    say(f"Single segment: time per iteration grows as N^{expo:.1f} over N = {N_single[0]}–{N_single[-1]} (dense "
        f"(N+1)² Birkhoff/differentiation blocks couple every node: the KKT factorisation is dense, O(N³) "
        f"asymptotically). Extrapolated with exponent max({expo:.1f}, 3) to N = 1000: ≈ {t1000:.0f} s per "
        f"iteration, i.e. ≈ {t1000 * 40 / 3600:.1f} h for a typical 40 iterations (more with a slower linear solver or "
        f"more iterations) — the regime of the hours Dymos users report for single-segment Birkhoff with "
        f"hundreds of nodes. 40 segments × {N_40[-1]} keep each dense block {N_40[-1] + 1} × {N_40[-1] + 1}, "
        f"so the KKT matrix is block-banded and sparse: {rb['jac_nnz']} Jacobian nonzeros for {40 * (N_40[-1] + 1)} "
        f"nodes, "
        f"solved in {wall_big:.0f} s.")
    text = "\n".join(out)
    print()
    print(text)
    if not args.no_doc:
        write_section("slew", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
