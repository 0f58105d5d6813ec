"""Benchmark: Bilimoria-Wie minimum-time slew, pseudo-spectral transcriptions vs a Hermite-Simpson baseline.

For each transcription (Lagrange, Birkhoff) x attitude representation x N, and for a
plain Hermite-Simpson transcription with quaternion states written here with CasADi
(the baseline, same process, same IPOPT options): t_f error against the published
optimum 3.2430, IPOPT iterations, wall time of the solve, constraint-Jacobian
nonzeros and the 2-norm condition number of the constraint Jacobian at the solution
(dense SVD, small problems only).  Prints ratios against the baseline and writes
section "slew" of docs/benchmarks.md.

    /work/venv/bin/python scripts/bench_slew.py            # full sweep N = 16..512 (+1000 Birkhoff)
    /work/venv/bin/python scripts/bench_slew.py --quick    # reduced sweep, a few minutes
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

from problems.slew import BILIMORIA_WIE_TF, bilimoria_wie, eigenaxis_guess  # noqa: E402
from spectraltraj.kinematics import matrix_to_quat, quat_conj, quat_mul, quat_to_matrix  # noqa: E402

TOL_TF = 1e-4
COND_MAX_VARS = 2500  # dense SVD only below this many decision variables
IPOPT = {"tol": 1e-9, "max_iter": 1000}


# ----------------------------------------------------------------------------- baseline
def _continuous_quats(Rs):
    q = np.asarray(matrix_to_quat(np.asarray(Rs)))
    for k in range(1, len(q)):
        if q[k] @ q[k - 1] < 0:
            q[k] = -q[k]
    return q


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
    data = problem.meta["slew"]
    J = np.asarray(data["inertia"])
    umax = np.asarray(data["umax"])
    q0 = _continuous_quats(np.asarray(data["R0"])[None])[0]
    qt = _continuous_quats(np.asarray(data["Rf"])[None])[0]
    w0 = np.asarray(data["initial_rate"])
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
    for b, sdir, alpha in data["keep_out"]:  # (R(q) b) . s <= cos(alpha) at knots and midpoints
        qq = ca.SX.sym("qq", 4)
        cone = ca.Function("cone", [qq], [ca.dot(ca.mtimes(quat_to_matrix(qq / ca.norm_2(qq)), ca.DM(b)),
                                                  ca.DM(sdir))])
        gc = ca.vec(ca.horzcat(cone.map(K + 1)(X[:4, :]), cone.map(K)(Xm[:4, :])))
        g = ca.vertcat(g, gc)
        lbg = np.r_[lbg, np.full(gc.numel(), -np.inf)]
        ubg = np.r_[ubg, np.full(gc.numel(), math.cos(alpha))]
    z = ca.vertcat(ca.vec(X), ca.vec(Xm), ca.vec(U), ca.vec(Um), tf)

    big = np.inf
    wlo = -np.asarray(data["rate_max"]) if data["rate_max"] is not None else np.full(3, -big)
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
def spectral(problem, cls, attitude, nodes, guess, segments=1, refine=False):
    """One pseudo-spectral solve; ``refine``: coarse 4 x 12 Birkhoff solve, then knots at the switches
    (``refine_switches``, Birkhoff, degree ``nodes`` per segment); times are summed over all solves."""
    from spectraltraj.ocp import BirkhoffPS, refine_switches, solve

    t0 = time.perf_counter()
    if refine:
        coarse = solve(problem, BirkhoffPS(grid="cgl", nodes=12, segments=4, attitude=attitude), guess=guess,
                       ipopt_options=dict(IPOPT))
        sol = refine_switches(problem, coarse, transcription="birkhoff", grid="cgl", nodes=nodes,
                              attitude=attitude, ipopt_options=dict(IPOPT))
        hist = sol.history
    else:
        tr = cls(grid="cgl", nodes=nodes, segments=segments, attitude=attitude)
        sol = solve(problem, tr, guess=guess, ipopt_options=dict(IPOPT))
        hist = [sol]
    wall = time.perf_counter() - t0
    stats = sol.nlp_stats or {}
    n_vars = stats.get("n_var")
    cond = None
    if n_vars is not None and n_vars <= COND_MAX_VARS:
        cond = float(sol.jacobian_condition())
    return dict(tf=float(sol.tf), success=bool(sol.success), status=sol.status,
                iterations=sum(int(h.iterations) for h in hist),
                solve_time=sum(float(h.solve_time) for h in hist),
                build_time=sum(float(h.build_time) for h in hist), wall=wall,
                jac_nnz=stats.get("jac_nnz"), n_vars=n_vars, cond=cond)


# ----------------------------------------------------------------------------- report
def _fmt(v, spec):
    return "—" if v is None else format(v, spec)


def _row(method, N, r):
    err = abs(r["tf"] - BILIMORIA_WIE_TF) if r["success"] else None
    return (f"| {method} | {N} | {r['tf']:.6f} | {_fmt(err, '.1e')} | {'yes' if r['success'] else r['status']} "
            f"| {r['iterations']} | {r['solve_time']:.2f} | {r['build_time']:.2f} | {_fmt(r['jac_nnz'], 'd')} "
            f"| {_fmt(r['cond'], '.2e')} |")


def time_to_tol(rows, tol=TOL_TF):
    ok = [r["solve_time"] for r in rows if r["success"] and abs(r["tf"] - BILIMORIA_WIE_TF) <= tol]
    return min(ok) if ok else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="reduced sweep")
    ap.add_argument("--cap", type=float, default=None,
                    help="stop a series once a solve exceeds this many seconds (default 60, quick 20)")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md")
    args = ap.parse_args(argv)
    from spectraltraj.ocp import BirkhoffPS, LagrangePS

    cap = args.cap if args.cap is not None else (20.0 if args.quick else 60.0)
    if args.quick:
        Ns = [16, 32, 64]
        Nb = {"birkhoff": Ns, "lagrange": Ns}
        N4 = [8, 12, 16]
        N8 = [6, 8, 12]
        Nref = [8, 12, 16]
        K_hs = [16, 32, 64, 128]
        attitudes = ["quaternion", "matrix", "velocity"]
    else:
        Ns = [16, 32, 64, 128, 256, 512]
        Nb = {"birkhoff": Ns + [1000], "lagrange": Ns}
        N4 = [8, 12, 16, 24, 32, 64]
        N8 = [6, 8, 12, 16, 32]
        Nref = [8, 12, 16, 24]
        K_hs = [16, 32, 64, 128, 256, 512, 1024]
        attitudes = ["quaternion", "matrix", "velocity"]
    problem = bilimoria_wie()
    guess = eigenaxis_guess(problem)
    cmd = "/work/venv/bin/python scripts/bench_slew.py" + (" --quick" if args.quick else "")

    results = {}
    print("baseline: Hermite-Simpson, quaternion states")
    series = []
    for K in K_hs:
        r = hermite_simpson(problem, K, guess)
        series.append((K, r))
        print("  " + _row("HS", K, r), flush=True)
        if r["solve_time"] > cap:
            break
    results["HS baseline"] = series
    specs = [(f"{name}/{att}", cls, att, 1, Nb[name])
             for name, cls in (("birkhoff", BirkhoffPS), ("lagrange", LagrangePS)) for att in attitudes]
    specs += [(f"{name}/quaternion S=4", cls, "quaternion", 4, N4)
              for name, cls in (("birkhoff", BirkhoffPS), ("lagrange", LagrangePS))]
    specs += [("birkhoff/quaternion S=8", BirkhoffPS, "quaternion", 8, N8)]
    specs += [("birkhoff/quaternion refined", "refine", "quaternion", None, Nref)]
    for label, cls, att, S, Nlist in specs:
        series = []
        for N in Nlist:
            try:
                r = (spectral(problem, None, att, N, guess, refine=True) if cls == "refine"
                     else spectral(problem, cls, att, N, guess, segments=S))
            except (NotImplementedError, ValueError) as exc:
                print(f"  {label} N={N}: not available ({str(exc).splitlines()[0]})")
                break
            series.append((N, r))
            print("  " + _row(label, N, r), flush=True)
            if r["wall"] > cap:
                break
        if series:
            results[label] = series

    base_rows = [r for _, r in results["HS baseline"]]
    t_base = time_to_tol(base_rows)
    lines = [f"Bilimoria–Wie (J = I, |u_i| ≤ 1, 180° about z), reference t_f* = {BILIMORIA_WIE_TF:.4f} "
             f"(published, 4 decimals). Baseline: separated Hermite–Simpson with quaternion states "
             f"(K intervals), written in the benchmark. Same IPOPT options {IPOPT}, CGL grid (N = degree "
             f"per segment), one segment unless marked S=4 / S=8 (uniform knots), same perturbed eigenaxis guess (cold start). Time = IPOPT solve, build = NLP construction (s); cond = 2-norm condition "
             f"number of the constraint Jacobian at the solution (dense, ≤ {COND_MAX_VARS} variables). "
             f"A series stops after a solve longer than {cap:.0f} s.",
             "", f"Command: `{cmd}`", "",
             "| method | N / K | t_f | abs. error | converged | iter | time [s] | build [s] | Jac nnz | cond |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label, series in results.items():
        lines += [_row(label, N, r) for N, r in series]
    t_base3 = time_to_tol(base_rows, 1e-3)
    lines += ["", f"Solve time to reach |t_f − t_f*| ≤ {TOL_TF:g} and ≤ 1e-3 (fastest qualifying N); "
                  f"speed-up = baseline time / method time:", "",
              f"| method | time to {TOL_TF:g} [s] | speed-up | time to 1e-3 [s] | speed-up "
              f"| cond growth (largest/smallest N with cond) |",
              "|---|---|---|---|---|---|"]
    for label, series in results.items():
        tt = time_to_tol([r for _, r in series])
        tt3 = time_to_tol([r for _, r in series], 1e-3)
        ratio = (t_base / tt) if (tt and t_base) else None
        ratio3 = f"{t_base3 / tt3:.2g}×" if (tt3 and t_base3) else "—"
        conds = [(N, r["cond"]) for N, r in series if r["cond"] is not None and r["success"]]
        growth = (f"{conds[-1][1] / conds[0][1]:.1f}× (N {conds[0][0]}→{conds[-1][0]})"
                  if len(conds) >= 2 else "—")
        ratio_s = "—" if ratio is None else f"{ratio:.2g}×"
        lines.append(f"| {label} | {_fmt(tt, '.2f')} | {ratio_s} | {_fmt(tt3, '.2f')} | {ratio3} | {growth} |")
    hs_last = results["HS baseline"][-1]
    lines += ["", f"The published t_f* is rounded to 4 decimals (±5e-5), so errors near 1e-4 are at the "
                  f"resolution of the reference (HS K = {hs_last[0]}: {hs_last[1]['tf']:.6f}). "
                  f"The optimal torques are bang-bang (5 switches): a single global polynomial per "
                  f"segment converges only algebraically in N (Gibbs ringing at the switches), which is what "
                  f"the single-segment rows measure; more, shorter segments (S=4, S=8 rows) localise it. "
                  f"'refined' = coarse Birkhoff 4 × 12 solve, then `refine_switches`: knots at the detected "
                  f"switches (6 segments of degree N, fixed then free knots); its times and iterations are "
                  f"summed over the three solves. Its cond is of the free-knot NLP (pure=False Birkhoff)."]
    text = "\n".join(lines)
    print()
    print(text)
    if not args.no_doc:
        write_section("slew", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
