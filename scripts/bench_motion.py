"""Benchmark: motion representations on SE(3) in optimal control (issue 10).

The paper's claim -- interpolate the *motion* (dual numbers / SE(3) objects), not rotation plus
displacement -- measured on the 6-DOF problems of :mod:`problems.motion`, each transcribed with
``LagrangePS(grid="lgl", nodes=N, segments=S, motion=M, velocity_steps=2)`` for every motion
representation ``M`` of :data:`spectraltraj.ocp.MOTIONS` and a few grids.  Baseline:
``quaternion+position`` (rotation plus displacement), run first on every grid in the same
process; build and solve times are reported as ratios to it at the same grid.

Per run: objective error against the finest baseline run of the same problem (``decoupled``: its
objective is ``tf`` (+ the effort term), exact ``tf = 4``; ``docking``: fixed ``tf = 400``,
minimum effort; ``helix-tracking``: cost 0 at the exact answer), the largest position / attitude
error of the dense output against the exact helix (``helix-tracking``), the re-integrated final
position error (``Solution.verify``, representation-independent quaternion + position
kinematics; above ``1e-3 * case.length_scale`` the run is flagged), IPOPT iterations, the NLP
size (``Solution.nlp_stats``) and, on small NLPs, the condition number of the active constraint
Jacobian.  Writes section "motion" of docs/benchmarks.md and docs/figures/bench_motion.png.

    OPENBLAS_NUM_THREADS=1 python scripts/bench_motion.py            # default sweep (~10 min, 2 cores)
    OPENBLAS_NUM_THREADS=1 python scripts/bench_motion.py --quick    # smoke run (~3 min)
    python scripts/bench_motion.py --problems docking --motions dualquat,matrix --nodes 16 --no-doc
    python scripts/bench_motion.py --min-time body-thrust,docking-min-time --tolerance 1e-6   # cross-table

``--min-time``: the minimum-time cross-table of issue 10 -- every representation solved by hp
refinement (``solve(..., tolerance=, max_passes=)``) from the same initial LGL mesh; per run
t_f, its relative deviation from the baseline's, whether the tolerance was met, the
re-integrated final position (relative to the length scale) and attitude errors, the smallest
cone / line-of-sight margins on a 2001-point grid of the dense output (plus the nodes), the
number of passes and the wall time.  Printed only (no docs section).

``--aligned body-thrust``: the cross-table of ``body-thrust`` on one mesh.  Default (``--effort 0``,
pure minimum time): knots at the 9 arc junctions of the planar optimum
(:func:`problems.motion.body_thrust_planar_optimum`, an independent reference), the baseline
quaternion + position on LGL N = 6 then ``--nodes`` (default 10) on those 10 segments from it,
then every representation by ``solve_on_mesh`` from the baseline (small initial barrier).  With
``--effort e > 0`` (regularised): the baseline on LGL N = 10, 2 -> 4 -> 8 uniform segments, then
``align_knots``.  The velocity scheme at N = 14.  Per run t_f, its relative deviation from the
baseline (and from the planar optimum), IPOPT status and iterations, the re-integrated final
errors, the largest excess of the interpolated controls over their bounds and the final position
error re-integrated with clipped controls, build / solve / wall time.  Writes section "body-thrust" of docs/benchmarks.md unless
``--no-doc``.

    OPENBLAS_NUM_THREADS=1 python scripts/bench_motion.py --aligned body-thrust      # ~5 min
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time
from dataclasses import dataclass, field

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _benchdoc import write_section  # noqa: E402

from problems.motion import build  # noqa: E402
from spectraltraj.kinematics import log_so3  # noqa: E402
from spectraltraj.ocp import MOTIONS, LagrangePS, solve  # noqa: E402
from spectraltraj.ocp.solve import WARM_START_OPTIONS  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "bench_motion.png"
BASE = "quaternion+position"
#: per-segment N above which a representation is skipped (geodesic / vector: n^2 pair functions per
#: segment, ~15 s to build at 2 x 13 nodes; the screw scheme unrolls RK4 steps, ~10 s at 2 x 13)
COST_CAP = {"geodesic": 16, "vector": 16, "velocity": 24}
COND_MAX_VARS = 1500          # dense SVD of the constraint Jacobian only below this many variables
FLAG = 1e-3                   # re-integrated final position error > FLAG * length_scale: flagged
IPOPT = {"max_iter": 500}


@dataclass
class Variant:
    key: str
    problem: str
    label: str
    params: dict
    grids: list                       # [(N, S)], every motion
    ref_grid: tuple | None = None     # extra baseline-only reference run (None: finest baseline grid)
    extra: dict = field(default_factory=dict)   # motion -> [(N, S)] additional grids (with the baseline)
    quick: list | None = None


VARIANTS = [
    Variant("decoupled", "decoupled", "decoupled (d = 4, effort 1e-3; min tf + effort)",
            dict(distance=4.0, effort=1e-3), [(8, 2), (12, 2)], ref_grid=(16, 2), quick=[(12, 2)]),
    Variant("decoupled-e0", "decoupled", "decoupled (d = 4, effort 0; min tf)",
            dict(distance=4.0, effort=0.0), [(12, 2)], ref_grid=(16, 2)),
    Variant("docking", "docking", "docking (tf = 400 s, min effort)", {}, [(12, 2), (16, 2)],
            ref_grid=(32, 2), extra={"matrix": [(16, 4)]}, quick=[(16, 2)]),
    Variant("helix", "helix-tracking", "helix-tracking (tf = 3 pi, exact answer = helix)", {},
            [(6, 4), (9, 4), (12, 4)], quick=[(6, 4), (9, 4)]),   # 4 segments: the grid schemes'
    # neighbour bound (20 deg) holds on the exact helix; on 1 segment they found spurious optima
]
ALIASES = {"helix-tracking": "helix", "decoupled-effort0": "decoupled-e0"}


@dataclass
class _CaseInfo:
    """What the report needs of a MotionCase (``--report``: rebuilt from the saved records)."""
    length_scale: float


def _err_deg(Ra, Rb):
    return np.degrees(np.linalg.norm(np.asarray(log_so3(np.swapaxes(Ra, -1, -2) @ Rb)).reshape(-1, 3), axis=1))


def _cond_without_zero_rows(sol):
    """``jacobian_condition`` with the rows that vanish on the free columns dropped (constraints on
    bound-fixed variables only, e.g. an initial pose already fixed by bounds): ``0 = 0`` rows make
    the library number infinite without saying anything about the rest of the Jacobian."""
    import casadi as ca
    tp = sol._tp
    J = np.asarray(ca.DM(ca.Function("jac_g", [tp.wsym], [ca.jacobian(tp.gsym, tp.wsym)])(sol._w)).full())
    lbx, ubx = tp.bounds()
    g = np.asarray(ca.Function("g", [tp.wsym], [tp.gsym])(sol._w)).reshape(-1)
    rows = (tp.lbg_v == tp.ubg_v) | (np.abs(g - tp.lbg_v) < 1e-7) | (np.abs(g - tp.ubg_v) < 1e-7)
    J = J[rows][:, lbx != ubx]
    nz = np.linalg.norm(J, axis=1) > 0
    s = np.linalg.svd(J[nz], compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf"), int((~nz).sum())


def run_one(case, motion, N, S, cond):
    """One solve; returns a record (timings from the Solution, re-integration, helix errors).  An
    exception (build, IPOPT, re-integration, dense output) is recorded in ``error`` and flags the run."""
    t0 = time.perf_counter()
    rec = dict(motion=motion, N=N, S=S, cond=None)
    try:
        sol = solve(case.problem, LagrangePS(grid="lgl", nodes=N, segments=S, motion=motion, velocity_steps=2),
                    guess=case.guess, ipopt_options=dict(IPOPT))
    except Exception as exc:  # noqa: BLE001 - report, do not abort the sweep
        rec.update(failed=True, flag=True, error=f"solve: {type(exc).__name__}: {exc}"[:300],
                   wall=time.perf_counter() - t0)
        return rec
    rec.update(success=bool(sol.success), status=sol.status, objective=float(sol.objective), tf=float(sol.tf),
               iterations=int(sol.iterations), build=float(sol.build_time), solve=float(sol.solve_time),
               wall=time.perf_counter() - t0, **sol.nlp_stats)
    errors = []
    try:
        v = sol.verify()
        rec["pos_err"] = float(v["final_position_error"])
        rec["att_err"] = float(v["final_attitude_error_deg"])
    except Exception as exc:  # noqa: BLE001
        rec["pos_err"] = rec["att_err"] = None
        errors.append(f"verify: {type(exc).__name__}: {exc}"[:300])
    if case.exact is not None:
        try:
            t = np.linspace(0.0, sol.tf, 1001)
            R, r = sol(t)[case.body]
            Re, re = case.exact(t)
            rec["track_r"] = float(np.max(np.linalg.norm(r - re, axis=1)))
            rec["track_R"] = float(np.max(_err_deg(Re, R)))
        except Exception as exc:  # noqa: BLE001
            rec["track_r"] = rec["track_R"] = None
            errors.append(f"dense output: {type(exc).__name__}: {exc}"[:300])
    if cond and rec["n_var"] <= COND_MAX_VARS:
        try:
            rec["cond"] = float(sol.jacobian_condition())
            if not rec["cond"] < 1e14:
                rec["cond_nz"], rec["zero_rows"] = _cond_without_zero_rows(sol)
        except Exception as exc:  # noqa: BLE001
            errors.append(f"cond: {type(exc).__name__}: {exc}"[:300])
    if errors:
        rec["error"] = "; ".join(errors)
    rec["flag"] = bool(errors) or (not rec["success"]) or not (
        rec["pos_err"] is not None and rec["pos_err"] <= FLAG * case.length_scale)
    return rec


def _code_state():
    """``HEAD`` commit and whether the library had uncommitted edits when the run started."""
    import subprocess
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "spectraltraj", "problems"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except Exception:  # noqa: BLE001 - not a git checkout
        return "unknown"
    return f"{head}" + (" + uncommitted library edits" if dirty else "")


def _out(r):
    """No solution record (skipped by the cost cap, or the solve raised)."""
    return bool(r.get("skipped") or r.get("failed"))


def sweep(variant, motions, nodes_override, quick, caps):
    """All runs of one variant: per grid the baseline first, then the other motions."""
    case = build(variant.problem, **variant.params)
    grids = list(variant.quick or variant.grids) if quick else list(variant.grids)
    if nodes_override:
        S = grids[0][1]
        grids = [(N, S) for N in nodes_override]
    plan = [(g, [m for m in motions if m != BASE]) for g in grids]
    for m, gs in variant.extra.items():
        if m in motions and not quick and not nodes_override:
            plan += [(g, [m]) for g in gs if g not in grids]
    cond_grid = min(grids)            # conditioning on the smallest grid of the sweep
    # untimed warm-up of this problem's first-call costs on a grid the sweep does not use
    solve(case.problem, LagrangePS(grid="lgl", nodes=4, segments=1, motion=BASE), guess=case.guess,
          ipopt_options=dict(max_iter=20))
    recs = []
    for (N, S), others in plan:
        for m in [BASE] + others:
            if N > caps.get(m, 10 ** 9):
                recs.append(dict(motion=m, N=N, S=S, skipped=True))
                print(f"  {variant.key} {m:19s} {S}x{N}: skipped (cost cap N <= {caps[m]})", flush=True)
                continue
            r = run_one(case, m, N, S, cond=(N, S) == cond_grid or (N, S) not in grids)
            recs.append(r)
            if r.get("failed"):
                print(f"  {variant.key} {m:19s} {S}x{N}: FAILED {r['error']}", flush=True)
                continue
            if r.get("error"):
                print(f"    error: {r['error']}", flush=True)
            print(f"  {variant.key} {m:19s} {S}x{N}: {r['status']} obj={r['objective']:.10g} tf={r['tf']:.10g} "
                  f"it={r['iterations']} build={r['build']:.2f}s solve={r['solve']:.2f}s "
                  f"re-int pos err={_e(r['pos_err'])}" + (f" helix err={_e(r['track_r'])}" if 'track_r' in r else "")
                  + (f" cond={r['cond']:.2e}" if r['cond'] else ""), flush=True)
    ref = None
    if variant.ref_grid and not quick and variant.ref_grid not in grids:
        N, S = variant.ref_grid
        ref = run_one(case, BASE, N, S, cond=False)
        ref["reference"] = True
        print(f"  {variant.key} reference {BASE} {S}x{N}: obj={ref['objective']:.12g} tf={ref['tf']:.12g}", flush=True)
    base_runs = [r for r in recs if r["motion"] == BASE and not _out(r) and r["success"]]
    if ref is None or not ref["success"]:
        ref = max(base_runs, key=lambda r: (r["S"] * r["N"], r["N"])) if base_runs else None
    for r in recs:
        if _out(r):
            continue
        b = next((x for x in recs if x["motion"] == BASE and x["N"] == r["N"] and x["S"] == r["S"]
                  and not _out(x)), None)
        r["build_ratio"] = r["build"] / b["build"] if b else None
        r["solve_ratio"] = r["solve"] / b["solve"] if b else None
        c = r.get("cond_nz") or r["cond"]
        r["cond_ratio"] = c / b["cond"] if b and c and b.get("cond") else None
        r["jac_ratio"] = r["jac_nnz"] / b["jac_nnz"] if b else None
        r["obj_err"] = r["objective"] - ref["objective"] if ref else None
    return case, recs, ref


# ----------------------------------------------------------------------------- report
def _e(v, spec=".1e"):
    return "—" if v is None else format(v, spec)


def _x(v):
    return "—" if v is None else f"{v:.2f}"


def full_table(variant, recs, ref):
    helix = variant.problem == "helix-tracking"
    head = ("| motion | S × N | status | obj − obj_ref | " + ("max ‖r − r_e‖ | max ∠(R, R_e) [°] | " if helix else "")
            + "re-int pos err | iter | n_var | n_con | jac nnz | hess nnz | build / base | solve / base "
              "| cond(J) | cond / base |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    notes = []
    for r in recs:
        if _out(r):
            why = "skipped (cost)" if r.get("skipped") else "failed ✗: " + r["error"].replace("|", "/")
            lines.append(f"| {r['motion']} | {r['S']} × {r['N']} | {why} |" + " — |" * (head.count("|") - 4))
            continue
        status = ("ok" if r["success"] else r["status"]) + (" ✗" if r["flag"] else "")
        if r.get("error"):
            notes.append(f"{r['motion']} {r['S']} × {r['N']}: {r['error']}")
            status += f" [{len(notes)}]"
        cells = [r["motion"], f"{r['S']} × {r['N']}", status, _e(r["obj_err"], "+.1e")]
        if helix:
            cells += [_e(r.get("track_r")), _e(r.get("track_R"))]
        cells += [_e(r["pos_err"]), str(r["iterations"]), str(r["n_var"]), str(r["n_con"]), str(r["jac_nnz"]),
                  str(r["hess_nnz"]), _x(r["build_ratio"]), _x(r["solve_ratio"]), _e(r["cond"], ".2e")
                  + (f" ({r['cond_nz']:.2e}*)" if r.get("cond_nz") else ""), _e(r["cond_ratio"], ".2g")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [""] + [f"[{i}] {n}" for i, n in enumerate(notes, 1)] if notes else []
    return "\n".join(lines)


def summary_table(results, motions):
    """One row per motion: error on the finest common grid of each variant, size and time ratios."""
    cols, finest = [], {}
    for variant, case, recs, ref in results:
        gs = sorted({(r["N"], r["S"]) for r in recs if r["motion"] == BASE and not _out(r)})
        main = [g for g in gs if (g[0], g[1]) in {(n, s) for n, s in (variant.grids + (variant.quick or []))}] or gs
        finest[variant.key] = main
    head = ["motion"]
    for variant, case, recs, ref in results:
        for N, S in finest[variant.key][-2 if variant.problem == "helix-tracking" else -1:]:
            what = "max ‖r − r_e‖" if variant.problem == "helix-tracking" else "obj − obj_ref"
            head.append(f"{variant.key} {S}×{N}: {what}")
            cols.append((variant, recs, N, S))
    head += ["jac nnz / base", "build / base", "solve / base", "iter / base",
             "cond / base (" + " / ".join(v.key for v, _, _, _ in results) + ", smallest grid)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in motions:
        cells = [m]
        for variant, recs, N, S in cols:
            r = next((x for x in recs if x["motion"] == m and x["N"] == N and x["S"] == S), None)
            if r is None or _out(r):
                cells.append("—" if r is None else ("skipped" if r.get("skipped") else "failed ✗"))
                continue
            v = r.get("track_r") if variant.problem == "helix-tracking" else r["obj_err"]
            cells.append(_e(v, ".1e" if variant.problem == "helix-tracking" else "+.1e") + (" ✗" if r["flag"] else ""))
        mine = [r for _, _, recs, _ in results for r in recs if r["motion"] == m and not _out(r)]
        bases = {(id(recs), r["N"], r["S"]): r for _, _, recs, _ in results for r in recs
                 if r["motion"] == BASE and not _out(r)}
        it = []
        for _, _, recs, _ in results:
            for r in recs:
                b = bases.get((id(recs), r["N"], r["S"]))
                if r["motion"] == m and not _out(r) and b and b["iterations"] > 0:
                    it.append(r["iterations"] / b["iterations"])
        for vals in ([r["jac_ratio"] for r in mine], [r["build_ratio"] for r in mine],
                     [r["solve_ratio"] for r in mine], it):
            vals = [v for v in vals if v is not None and np.isfinite(v)]
            if not vals:
                cells.append("—")
            elif len(vals) == 1 or np.ptp(vals) < 1e-12:
                cells.append(f"{vals[0]:.2g}")
            else:
                cells.append(f"{np.exp(np.mean(np.log(vals))):.2g} ({min(vals):.2g}–{max(vals):.2g})")
        conds = []       # per problem: the baseline's condition number differs by 1e8 between problems
        for _, _, recs, _ in results:
            c = [r["cond_ratio"] for r in recs if r["motion"] == m and not _out(r) and r.get("cond_ratio")]
            conds.append(f"{c[0]:.2g}" if c else "—")
        cells.append(" / ".join(conds))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(results, motions, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    colors = {m: f"C{i}" for i, m in enumerate(MOTIONS)}
    by = {v.key: (v, recs, ref) for v, _, recs, ref in results}
    ax = axes[0]
    if "helix" in by:
        _, recs, _ = by["helix"]
        for m in motions:
            rr = [r for r in recs if r["motion"] == m and not _out(r) and r.get("track_r") is not None]
            if rr:
                ax.semilogy([r["N"] for r in rr], [r["track_r"] for r in rr], "o-", color=colors[m], label=m)
        ax.set_xlabel("N (one segment)")
        ax.set_ylabel("max ‖r − r_e‖ over [0, 3π]")
        ax.set_title("helix-tracking: position error vs N")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes[1]
    if "docking" in by:
        _, recs, ref = by["docking"]
        grids = sorted({(r["S"], r["N"]) for r in recs if not _out(r)})
        width = 0.8 / max(len(grids), 1)
        for j, (S, N) in enumerate(grids):
            for i, m in enumerate(motions):
                r = next((x for x in recs if x["motion"] == m and x["N"] == N and x["S"] == S
                          and not _out(x)), None)
                if r is None:
                    continue
                e = max(abs(r["obj_err"]) / abs(ref["objective"]), 1e-16)
                ax.bar(i + (j - (len(grids) - 1) / 2) * width, e, width, color=f"C{j}",
                       hatch="//" if r["flag"] else None, edgecolor="k" if r["flag"] else None,
                       label=f"{S} × {N}" if i == 0 or (m == "matrix" and (S, N) == (16, 4)) else None)
        ax.set_yscale("log")
        ax.set_xticks(range(len(motions)))
        ax.set_xticklabels(motions, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("|obj − obj_ref| / obj_ref")
        ax.set_title(f"docking: objective error (ref: {BASE} {ref['S']}×{ref['N']};\nhatched = re-integration "
                     f"error > {FLAG:g}·L)", fontsize=9)
        h, lab = ax.get_legend_handles_labels()
        seen = {}
        for hh, ll in zip(h, lab):
            seen.setdefault(ll, hh)
        ax.legend(seen.values(), seen.keys(), fontsize=8)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    ax = axes[2]
    keys = [v.key for v, _, _, _ in results]
    width = 0.8 / max(len(keys), 1)
    for j, k in enumerate(keys):
        _, recs, _ = by[k]
        for i, m in enumerate(motions):
            tot = []
            for r in recs:
                if r["motion"] != m or _out(r):
                    continue
                b = next((x for x in recs if x["motion"] == BASE and x["N"] == r["N"] and x["S"] == r["S"]
                          and not _out(x)), None)
                if b:
                    tot.append((r["build"] + r["solve"]) / (b["build"] + b["solve"]))
            if tot:
                ax.bar(i + (j - (len(keys) - 1) / 2) * width, np.exp(np.mean(np.log(tot))), width, color=f"C{j}",
                       label=k if i == 0 else None)
    ax.set_yscale("log")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(range(len(motions)))
    ax.set_xticklabels(motions, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("(build + solve) / baseline (geo. mean)")
    ax.set_title("time ratio to the baseline (same grid, same process)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


#: initial mesh (N, S) of the minimum-time cross-table
MIN_TIME_START = {"body-thrust": (10, 2), "docking-min-time": (16, 2)}


def min_time_table(problems, motions, tolerance, passes, max_iter):
    """The ``--min-time`` cross-table (see the module docstring); returns the records."""
    from problems.motion import cone_margin_deg, los_margin_deg
    recs = []
    for name in problems:
        case = build(name)
        N, S = MIN_TIME_START.get(name, (12, 2))
        base_tf = None
        for m in motions:
            t0 = time.perf_counter()
            rec = dict(problem=name, motion=m, N=N, S=S)
            try:
                sol = solve(case.problem, LagrangePS(grid="lgl", nodes=N, segments=S, motion=m, velocity_steps=2),
                            guess=case.guess, tolerance=tolerance, max_passes=passes,
                            ipopt_options=dict(max_iter=max_iter))
            except Exception as exc:  # noqa: BLE001 - report, do not abort the table
                rec.update(error=f"{type(exc).__name__}: {exc}"[:200], wall=time.perf_counter() - t0)
                recs.append(rec)
                print(f"  {name} {m:19s} FAILED {rec['error']}", flush=True)
                continue
            rec.update(tf=float(sol.tf), met=bool(sol.tolerance_met), passes=len(sol.history),
                       message=sol.message, wall=time.perf_counter() - t0,
                       estimate=sol.error_estimate, reint=sol.reintegration_error)
            v = sol.verify()
            rec["pos_rel"] = float(v["final_position_error"]) / case.length_scale
            rec["att_deg"] = float(v["final_attitude_error_deg"])
            if case.cone_half_angle_deg is not None:
                t = np.unique(np.concatenate([np.linspace(0.0, sol.tf, 2001), sol.t]))
                R, r = sol(t)[case.body]
                rec["cone"] = float(np.min(cone_margin_deg(r, case.cone_half_angle_deg)))
                rec["los"] = float(np.min(los_margin_deg(R, r, case.los_half_angle_deg)))
            if m == BASE:
                base_tf = rec["tf"]
            rec["dev"] = None if base_tf is None else (rec["tf"] - base_tf) / base_tf
            recs.append(rec)
            print(f"  {name} {m:19s} tf={rec['tf']:.10f} dev={_e(rec['dev'])} met={rec['met']} "
                  f"passes={rec['passes']} pos/L={_e(rec['pos_rel'])} att={_e(rec['att_deg'])} deg "
                  f"cone={_e(rec.get('cone'))} los={_e(rec.get('los'))} wall={rec['wall']:.1f}s | {rec['message']}",
                  flush=True)
    print("\n| problem | motion | t_f | rel. dev. from baseline | tolerance met | passes | final pos / L | "
          "final att [deg] | min cone [deg] | min LOS [deg] | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in recs:
        if "tf" not in r:
            print(f"| {r['problem']} | {r['motion']} | failed: {r['error']} | | | | | | | | {r['wall']:.1f} |")
            continue
        print(f"| {r['problem']} | {r['motion']} | {r['tf']:.10f} | {_e(r['dev'])} | {r['met']} | {r['passes']} | "
              f"{_e(r['pos_rel'])} | {_e(r['att_deg'])} | {_e(r.get('cone'))} | {_e(r.get('los'))} | {r['wall']:.1f} |")
    return recs


#: segment degree of the aligned body-thrust table per representation (default: --nodes)
ALIGNED_NODES = {"velocity": 14}


#: IPOPT options of the pure minimum-time transfers: a warm start (with the default barrier dualquat
#: ends in ``Restoration_Failed`` and matrix in another local optimum, t_f 5.3553) and IPOPT's default
#: ``tol`` 1e-8 (with the library's 1e-10 dualquat stops at the iteration limit with t_f within 7e-8 of
#: the baseline, dual infeasibility 2e-3: its NLP has redundant initial-pose rows, so the multipliers
#: are not unique)
PURE_TRANSFER_OPTIONS = dict(WARM_START_OPTIONS, tol=1e-8)


def _aligned_baseline(effort, nodes):
    """Baseline of the ``--aligned`` table: ``(case, baseline, reference t_f or None, text)``.

    ``effort == 0``: knots at the 9 arc junctions of the planar optimum
    (:func:`problems.motion.body_thrust_planar_optimum`), quaternion + position LGL N = 6 then
    ``nodes`` on those 10 segments from it.  ``effort > 0``: LGL N = 10 on 2 -> 4 -> 8 uniform
    segments, then ``align_knots``."""
    from problems.motion import body_thrust_planar_optimum
    from spectraltraj.ocp import align_knots
    case = build("body-thrust", effort=effort)
    if effort == 0:
        ref = body_thrust_planar_optimum()
        sol = ref["guess"]
        for N in (6, nodes):
            sol = solve(case.problem, LagrangePS(grid="lgl", nodes=N, segments=10, knots=list(ref["knots"]),
                                                 velocity_steps=2),
                        guess=sol, ipopt_options={"bound_relax_factor": 0.0, "max_iter": 3000})
            if not sol.success:
                raise SystemExit(f"baseline {N} x 10 did not converge: {sol.status}")
        return case, sol, ref["tf"], (f"reference: the planar optimum (`body_thrust_planar_optimum`, control-vector "
                                      f"parametrisation, 16 pieces) t_f,planar = {ref['tf']:.12f}; baseline: "
                                      f"quaternion+position, LGL N = 6 then {nodes} on its 10 arc-junction segments "
                                      f"(from it), t_f = {sol.tf:.10f}")
    sol = None
    for S in (2, 4, 8):
        sol = solve(case.problem, LagrangePS(grid="lgl", nodes=10, segments=S, velocity_steps=2),
                    guess=case.guess if sol is None else sol, ipopt_options={"max_iter": 500})
        if not sol.success:
            raise SystemExit(f"baseline 10 x {S} did not converge: {sol.status}")
    al = align_knots(case.problem, sol, nodes=nodes, atol=1e-5, ipopt_options={"max_iter": 2000})  # 500 not enough since 2515112 (rounding)
    if not (al.success and al.knots_aligned):
        raise SystemExit(f"knot alignment failed: {al.align_stop}")
    return case, al, None, (f"baseline: quaternion+position, LGL N = 10 on 2, 4, 8 uniform segments (warm started), "
                            f"then `align_knots` (N = {nodes}): {len(al.align_history)} fixed-knot rounds, "
                            f"t_f = {al.tf:.10f}")


def aligned_table(motions, effort, nodes, doc):
    """The ``--aligned body-thrust`` cross-table (see the module docstring); returns the records."""
    from spectraltraj.ocp import solve_on_mesh
    t_all, load0 = time.perf_counter(), os.getloadavg()[0]
    case, al, tf_ref, text = _aligned_baseline(effort, nodes)
    t_align = time.perf_counter() - t_all
    print(f"{text}, knots {np.round(al.knot_times, 6).tolist()} ({t_align:.1f} s)", flush=True)
    opts = PURE_TRANSFER_OPTIONS if effort == 0 else None
    recs = []
    for m in motions:
        t0 = time.perf_counter()
        N = ALIGNED_NODES.get(m, nodes)
        s_ = al if (m == BASE and N == nodes) else solve_on_mesh(case.problem, al, motion=m, nodes=N,
                                                                 ipopt_options=opts)
        v = s_.verify()
        vc = s_.verify(clip_controls=True)
        lo, hi = np.asarray(case.problem.u_lower, float), np.asarray(case.problem.u_upper, float)
        ud = np.asarray(s_(np.linspace(0.0, s_.tf, 20001))["u"], float)[:, :lo.size]
        rec = dict(motion=m, N=N, tf=float(s_.tf), dev=(s_.tf - al.tf) / al.tf, status=s_.status,
                   u_over=float(max(np.max(ud - hi), np.max(lo - ud), 0.0)),
                   clip_pos_rel=float(vc["final_position_error"]) / case.length_scale,
                   success=bool(s_.success), iterations=int(s_.iterations), build=float(s_.build_time),
                   solve=float(s_.solve_time), wall=time.perf_counter() - t0,
                   pos_rel=float(v["final_position_error"]) / case.length_scale,
                   att_deg=float(v["final_attitude_error_deg"]),
                   dev_ref=None if tf_ref is None else (s_.tf - tf_ref) / tf_ref)
        recs.append(rec)
        print(f"  {m:19s} N={N} tf={rec['tf']:.10f} dev={rec['dev']:+.2e}"
              + ("" if tf_ref is None else f" dev_ref={rec['dev_ref']:+.2e}")
              + f" {rec['status']} it={rec['iterations']} pos/L={rec['pos_rel']:.1e} att={rec['att_deg']:.1e} deg "
              f"wall={rec['wall']:.1f}s", flush=True)
    ref_col = tf_ref is not None
    lines = [f"Command: `OPENBLAS_NUM_THREADS=1 python scripts/bench_motion.py --aligned body-thrust --effort {effort:g} "
             f"--nodes {nodes}` (code: {_code_state()}; {(time.perf_counter() - t_all) / 60:.1f} min in all; "
             f"1-minute load average {load0:.1f} before). {text}, knot times "
             f"{np.round(al.knot_times, 6).tolist()} ({t_align:.0f} s). Every other representation: "
             f"`solve_on_mesh(problem, baseline, motion=M, nodes=N"
             + (", ipopt_options=PURE_TRANSFER_OPTIONS)`." if opts else ")`.")
             + " Control overshoot: the largest excess of the interpolated controls over their bounds on 20001 "
             "points; clipped: `verify(clip_controls=True)`.", "",
             "| motion | N | t_f | (t_f − t_f,base) / t_f,base |" + (" (t_f − t_f,planar) / t_f,planar |" if ref_col else "")
             + " IPOPT | iterations | final pos / L | final att [deg] | control overshoot | final pos / L, clipped "
             "| build [s] | solve [s] |",
             "|---|---|---|---|" + ("---|" if ref_col else "") + "---|---|---|---|---|---|---|---|"]
    for r in recs:
        lines.append(f"| {r['motion']} | {r['N']} | {r['tf']:.10f} | {r['dev']:+.2e} | "
                     + (f"{r['dev_ref']:+.2e} | " if ref_col else "")
                     + f"{r['status']} | {r['iterations']} | {r['pos_rel']:.1e} | {r['att_deg']:.1e} | {r['u_over']:.1e} | "
                     f"{r['clip_pos_rel']:.1e} | {r['build']:.1f} | {r['solve']:.1f} |")
    print("\n".join(lines))
    if doc:
        write_section("body-thrust", "### body-thrust: every representation on one mesh (table)\n\n"
                      + "\n".join(lines))
    return recs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aligned", metavar="PROBLEM", choices=["body-thrust"],
                    help="only the aligned-mesh cross-table of body-thrust (see the module docstring)")
    ap.add_argument("--effort", type=float, default=0.0, help="with --aligned: effort weight (default 0: pure "
                    "minimum time, on the junction knots of the planar optimum)")
    ap.add_argument("--min-time", metavar="PROBLEMS", help="only the minimum-time cross-table of these "
                    "comma-separated problems (body-thrust, docking-min-time) by hp refinement")
    ap.add_argument("--tolerance", type=float, default=1e-6, help="with --min-time: hp tolerance (default 1e-6)")
    ap.add_argument("--max-passes", type=int, default=8, help="with --min-time: hp passes (default 8)")
    ap.add_argument("--max-iter", type=int, default=500, help="with --min-time: IPOPT iterations per pass "
                    "(default 500)")
    ap.add_argument("--problems", help="comma-separated variants: " + ",".join(v.key for v in VARIANTS)
                    + " (default all)")
    ap.add_argument("--motions", help="comma-separated motion representations (default all of MOTIONS; the "
                    f"baseline {BASE} is always run)")
    ap.add_argument("--nodes", help="comma-separated N overriding every variant's grids (segments kept)")
    ap.add_argument("--cap", help="cost caps, e.g. geodesic=16,vector=16,velocity=24 (max N per segment)")
    ap.add_argument("--quick", action="store_true", help="smoke run: one or two grids per problem, no "
                    "reference runs, no extra grids")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md")
    ap.add_argument("--save", help="also write the records of the run to this JSON file")
    ap.add_argument("--report", metavar="JSON", help="no runs: re-render the tables, the section and the figure "
                    "from a file written by --save (its command and timings are kept)")
    ap.add_argument("--figure", default=str(FIGURE), help=f"figure path (default {FIGURE.relative_to(ROOT)}; "
                    "'' for none)")
    args = ap.parse_args(argv)
    if args.aligned:
        motions = [m.strip() for m in args.motions.split(",")] if args.motions else list(MOTIONS)
        motions = [BASE] + [m for m in motions if m != BASE]
        aligned_table(motions, args.effort, int(args.nodes) if args.nodes else 10, not args.no_doc)
        return 0
    if args.min_time:
        motions = [m.strip() for m in args.motions.split(",")] if args.motions else list(MOTIONS)
        motions = [BASE] + [m for m in motions if m != BASE]
        min_time_table([p.strip() for p in args.min_time.split(",")], motions, args.tolerance, args.max_passes,
                       args.max_iter)
        return 0

    keys = [ALIASES.get(k, k) for k in args.problems.split(",")] if args.problems else [v.key for v in VARIANTS]
    bad = [k for k in keys if k not in {v.key for v in VARIANTS}]
    if bad:
        ap.error(f"unknown problem {bad[0]!r}; valid: {', '.join(v.key for v in VARIANTS)}")
    motions = [m.strip() for m in args.motions.split(",")] if args.motions else list(MOTIONS)
    bad = [m for m in motions if m not in MOTIONS]
    if bad:
        ap.error(f"unknown motion {bad[0]!r}; valid: {', '.join(MOTIONS)}")
    motions = [BASE] + [m for m in motions if m != BASE]
    nodes = [int(n) for n in args.nodes.split(",")] if args.nodes else None
    caps = dict(COST_CAP)
    if args.cap:
        for item in args.cap.split(","):
            k, v = item.split("=")
            caps[k.strip()] = int(v)

    if args.report:
        saved = json.loads(pathlib.Path(args.report).read_text())
        by_key = {v.key: v for v in VARIANTS}
        results = [(by_key[d["key"]], _CaseInfo(d["length_scale"]), d["records"], d["ref"]) for d in saved["variants"]]
        motions, caps, cmd, total, load0, load1, code = (saved[k] for k in (
            "motions", "caps", "command", "total_s", "load_before", "load_after", "code"))
        quick = saved["quick"]
        rendered = f" Tables, figure and findings re-rendered from its records by `python scripts/bench_motion.py --report {args.report}`."
    else:
        load0 = os.getloadavg()[0]
        t_all = time.perf_counter()
        # warm-up (imports, CasADi/IPOPT first-call costs) outside the timed runs
        warm = build("decoupled", distance=4.0, effort=1e-3)
        solve(warm.problem, LagrangePS(grid="lgl", nodes=6, segments=2, motion=BASE), guess=warm.guess)
        envs = "".join(f"{k}={os.environ[k]} " for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
                       if k in os.environ)
        cmd = envs + " ".join(["python scripts/bench_motion.py"] + list(sys.argv[1:] if argv is None else argv))
        quick = args.quick
        rendered = ""
        code = _code_state()
        results = []
        for v in VARIANTS:
            if v.key not in keys:
                continue
            print(f"{v.label} ...", flush=True)
            case, recs, ref = sweep(v, motions, nodes, args.quick, caps)
            results.append((v, case, recs, ref))
            total, load1 = time.perf_counter() - t_all, os.getloadavg()[0]
            if args.save:     # after every problem: a crash later keeps the finished ones
                pathlib.Path(args.save).write_text(json.dumps(dict(
                    command=cmd, code=code, total_s=total, load_before=load0, load_after=load1, motions=motions,
                    caps=caps, quick=quick, variants=[dict(key=v.key, length_scale=c.length_scale, records=rr,
                                                           ref=rf) for v, c, rr, rf in results]), indent=1))
        if args.save:
            print(f"wrote {args.save}")
    out = []

    def say(s=""):
        out.append(s)

    say(f"Command: `{cmd}` (code: {code}; {total / 60:.1f} min in all; machine: {os.cpu_count()} logical cores, shared; "
        f"1-minute load average {load0:.1f} before, {load1:.1f} after). Every run: "
        f"`LagrangePS(grid=\"lgl\", nodes=N, segments=S, motion=M, velocity_steps=2)`, the case's own guess, "
        f"IPOPT defaults + {IPOPT}. Baseline `{BASE}` (rotation plus displacement, quaternion and position "
        f"states), run first on every grid; `build / base`, `solve / base`, `cond / base` are ratios to it on the "
        f"same grid in the same process (read the ratios, not seconds). `obj − obj_ref`: against the finest "
        f"baseline run of the same problem. `re-int pos err`: final position error of `Solution.verify()` "
        f"(DOP853 re-integration with the representation-independent quaternion + position kinematics); "
        f"✗ = above {FLAG:g} × length scale (or IPOPT failed). `cond(J)`: active constraint Jacobian, "
        f"smallest grid of each problem only (≤ {COND_MAX_VARS} variables); `(…*)`: the same with the rows "
        f"that vanish on the free variables dropped (constraints on bound-fixed variables only, `0 = 0` rows "
        f"that make the first number infinite); `cond / base` uses the starred value. Cost caps (N per segment): "
        + ", ".join(f"{k} ≤ {v}" for k, v in caps.items()) + "." + rendered)
    say()
    say("### Summary")
    say()
    say(summary_table(results, motions))
    say()
    say("Size, time and iteration ratios: geometric mean over every grid of every problem (min–max). ✗: "
        "flagged by re-integration (or failed); on helix-tracking the re-integration of the coarse grids' "
        "controls drifts for every representation, the baseline included, so there the error column is the "
        "measure.")
    say()
    for v, case, recs, ref in results:
        say(f"### {v.label}")
        say()
        if ref is not None:
            extra = f", tf − 4 = {ref['tf'] - 4.0:+.1e}" if v.problem == "decoupled" else ""
            say(f"obj_ref = {ref['objective']:.12g} ({BASE}, {ref['S']} × {ref['N']}{extra}; "
                f"length scale {case.length_scale:g}).")
            say()
        say(full_table(v, recs, ref))
        say()
    if args.figure:
        p = plot(results, motions, pathlib.Path(args.figure))
        print(f"wrote {p} ({p.stat().st_size / 1024:.0f} KB)")
        try:
            rel = p.resolve().relative_to(ROOT / "docs")
        except ValueError:
            rel = p
        say(f"![motion representations]({rel})")
        say()
        say("Left: helix-tracking position error of the dense output against the exact helix vs N. Middle: "
            "docking objective error per representation and grid (hatched: flagged by re-integration). Right: "
            f"(build + solve) time relative to `{BASE}` on the same grid.")
    text = "\n".join(out)
    print()
    print(text)
    if not args.no_doc:
        write_section("motion", "## Motion representations on SE(3) (issue 10)\n\n" + text
                      + ("\n\n" + NOTES if NOTES and not quick else ""))
        print("wrote the 'motion' section of docs/benchmarks.md")
    return 0


NOTES = """Findings (the recorded run, code as committed; the default `scaling="auto"` and the helix on 4
segments):

* **The claim is not borne out in this optimal-control setting: rotation plus displacement was as accurate
  or more accurate than every motion representation on every problem and grid, except the screw scheme on the
  coarsest helix grid (3.7e-4 against 4.2e-4), and it was the cheapest (build + solve) on every grid except
  helix 4 × 12 (dual quaternion 0.55x, quaternion metric 0.73x its time) and 4 × 6 (dual quaternion 0.99x).**
  Where the solution is resolved (decoupled 2 × 12 with effort, docking 2 × 16), every representation that found
  the right optimum agrees with the baseline to 5e-8 (decoupled) / 3.4e-11 (docking); the screw scheme
  (`velocity`, 2 RK4 steps per interval) is 5.3e-7 / 1.3e-6 low (its integrator error). The NLPs are larger:
  dual quaternions 1.2x Jacobian nonzeros and build time, the grid schemes 2.3-3.1x nonzeros, the screw scheme
  4.2x; geodesic / vector builds cost 21x the baseline (6-63x: n^2 pair functions) and their solves 11-16x.
* **Coupling lets the discretisation error leak through slack channels.** decoupled with effort 0: the baseline
  keeps tf = 4 - 8e-11 (2 x 12); every coupled representation undercuts it (dual quaternion -4.7e-5, geodesic
  -6.8e-5, quaternion metric -8.0e-5, vector -1.5e-4, screw -3.2e-4, matrix -5.8e-4) in 37-93 iterations
  against 16; the re-integrated final position errors (0.1-1.2 mm) stay below the 1e-3 × L flag, so only the
  exact answer exposes them.
* **Spurious optima, flagged by re-integration:** docking, matrix metric at 2 × 12 and 2 × 16 (cost 336.9 and
  321.4 instead of 384.676, final position off by 6.5 m and 8.6 m; correct at 4 × 16, 116 iterations) and the
  quaternion metric at 2 × 12 (379.0, 1.4 m; correct at 2 × 16).
* **helix-tracking (smooth, exact answer known), 4 segments: the baseline converges spectrally (4.2e-4, 1.1e-6,
  1.2e-9 at N = 6, 9, 12), the screw scheme to its RK4 error (3.7e-4, 8.7e-6, 1.3e-6), the dual quaternion
  about 10x per 3 nodes (4.9e-3, 6.3e-4, 6.2e-5).** The four grid schemes converge more slowly (2.2e-4 to 6.7e-4
  at N = 12) and have the *same* objective error on every grid (+5.5, +9.4e-2, +1.6e-5; attitude error 66, 9.8,
  0.24 deg): their common 20 deg neighbour-rotation bound, not the metric, decides the coarse grids (on one
  segment, the previous table, the bound made them miss the helix entirely).
* Conditioning (smallest grid of each problem, unscaled Jacobian): on docking the baseline's is 1.3e10 at 2 × 12
  (positions in metres next to unit quaternions), the dual quaternion's 4.5e12, the grid and screw schemes'
  3.0e3-3.6e4; on the helix the grid schemes' are 2.4e3-3.1e3 times the baseline's (1.3e3), the screw scheme's
  0.28 times.
"""

if __name__ == "__main__":
    sys.exit(main())
