"""docking-min-time: the line-of-sight margin between the nodes against ``path_points``, the grid,
the line-of-sight back-off, and the representations warm-started from the baseline.

Every run: ``LagrangePS(grid="lgl", nodes=N, segments=S, motion=M, velocity_steps=2,
path_points=K)``, the case's own guess (representations: warm start from the baseline
Solution of the same row), IPOPT defaults; margins on the CLI's 2001-point re-check
(:func:`spectraltraj.cli.motion.path_margins`), errors from ``Solution.verify()``.

Usage::

    OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg python scripts/bench_docking_min_time.py [--quick]
        [--motions dualquat,quaternion-metric,...]

Prints one markdown row per run (several minutes: the k > 0 and 16 x 8 solves take 30 s to a few
minutes each on a shared 2-core machine).

``--spread``: why the representations do not agree to 1e-5 on this problem -- the spread of the
*baseline's own* local optima.  The baseline (quaternion + position, no back-off, IPOPT defaults,
``scaling="auto"``) cold from the case's guess on LGL 16 x 16, 16 x 4, 16 x 8, 24 x 8, 12 x 16;
then warm started from the 16 x 16 optimum on 16 x 4, 16 x 8, 24 x 8, 24 x 16; then every
representation of ``--motions`` on the 16 x 16 mesh from that optimum (``solve_on_mesh``); with
``--fine NxS`` the baseline warm started on that mesh and every representation again there.  One row
per solve: t_f, its deviation from the 16 x 16 baseline, status, iterations, the smallest
line-of-sight margin on the 2001-point re-check, the re-integrated final errors, wall time.  Writes
section "dmt-spread" of docs/benchmarks.md unless ``--no-doc``.

``--hp``: the library's hp refinement to a requested accuracy on the baseline,
``solve(problem, LagrangePS(grid="lgl", nodes=12, segments=8), tolerance=TOL, max_passes=8,
ipopt_options=dict(max_iter=1500))`` with ``los_backoff_deg = B`` (``--tolerance`` 1e-6, ``--backoff``
0.5 by default): one row per solve of its history (mesh, action, status, t_f, error estimate,
re-integration error); writes section "dmt-hp" unless ``--no-doc``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from problems.motion import build
from spectraltraj.cli.motion import path_margins
from spectraltraj.ocp import LagrangePS, solve

#: (N, S, path_points, los_backoff_deg)
ROWS = [(16, 2, 0, 0.0), (16, 2, 4, 0.0), (16, 4, 0, 0.0), (16, 4, 4, 0.0), (12, 8, 0, 0.0),
        (16, 8, 0, 0.0), (16, 2, 0, 3.0), (16, 4, 0, 1.0), (16, 4, 4, 0.1)]
QUICK = [(16, 2, 0, 0.0), (16, 4, 0, 1.0)]


def run(N, S, k, b, motion="quaternion+position", guess=None, scaling="auto"):
    case = build("docking-min-time", los_backoff_deg=b)
    tr = LagrangePS(grid="lgl", nodes=N, segments=S, motion=motion, velocity_steps=2, path_points=k)
    t0 = time.perf_counter()
    sol = solve(case.problem, tr, guess=case.guess if guess is None else guess, warm_start=guess is not None,
                scaling=scaling)
    wall = time.perf_counter() - t0
    m = path_margins(case, sol)
    v = sol.verify()
    row = (f"| {motion} | {N} x {S} | {k} | {b:g} | {sol.status} | {sol.tf:.6f} | {np.min(m['los']):+.3g} | "
           f"{m['los_nodes']:+.1e} | {np.min(m['cone']):.2f} | {v['final_position_error']:.1e} | "
           f"{v['final_attitude_error_deg']:.1e} | {sol.iterations} | {wall:.0f} |")
    return sol, row


def _publish(section, text, doc):
    """Print a table and, with ``doc``, write it into its section of docs/benchmarks.md."""
    print(text)
    if doc:
        sys.path.insert(0, os.path.dirname(__file__))
        from _benchdoc import write_section
        write_section(section, text)


SPREAD_COLD = [(16, 16), (16, 4), (16, 8), (24, 8), (12, 16)]
SPREAD_WARM = [(16, 4), (16, 8), (24, 8), (24, 16)]


def spread(motions, doc=True, fine=None):
    """The ``--spread`` table (see the module docstring); ``fine = (N, S)``: also every motion on
    that mesh, from the baseline warm started there from its 16 x 16 optimum."""
    from spectraltraj.ocp import solve_on_mesh
    case = build("docking-min-time")
    t_all, load0 = time.perf_counter(), os.getloadavg()[0]
    rows, base = [], None

    def row(kind, motion, N, S, sol, wall, ref=None):
        m = path_margins(case, sol)
        v = sol.verify()
        ref = base if ref is None else ref
        dev = "" if ref is None else f"{sol.tf / ref.tf - 1:+.2e}"
        rows.append(f"| {kind} | {motion} | {N} x {S} | {sol.tf:.6f} | {dev} | {sol.status} | {sol.iterations} | "
                    f"{np.min(m['los']):+.3f} | {v['final_position_error']:.1e} | "
                    f"{v['final_attitude_error_deg']:.1e} | {wall:.0f} |")
        print(rows[-1], flush=True)

    def lgl(N, S, motion="quaternion+position"):
        return LagrangePS(grid="lgl", nodes=N, segments=S, motion=motion, velocity_steps=2)
    cold = {}
    for N, S in SPREAD_COLD:
        t0 = time.perf_counter()
        cold[(N, S)] = solve(case.problem, lgl(N, S), guess=case.guess)
        if (N, S) == (16, 16):
            base = cold[(N, S)]
        row("cold", "quaternion+position", N, S, cold[(N, S)], time.perf_counter() - t0)
    if not base.success:
        raise SystemExit(f"the 16 x 16 baseline did not converge: {base.status}")
    for N, S in SPREAD_WARM:
        t0 = time.perf_counter()
        sol = solve(case.problem, lgl(N, S), guess=base, warm_start=True)
        row("warm from 16 x 16", "quaternion+position", N, S, sol, time.perf_counter() - t0)
    for motion in motions:
        t0 = time.perf_counter()
        sol = solve_on_mesh(case.problem, base, motion=motion)
        row("solve_on_mesh", motion, 16, 16, sol, time.perf_counter() - t0)
    if fine:
        t0 = time.perf_counter()
        fb = solve(case.problem, lgl(*fine), guess=base, warm_start=True)
        row("warm from 16 x 16", "quaternion+position", *fine, fb, time.perf_counter() - t0)
        for motion in motions:
            t0 = time.perf_counter()
            sol = solve_on_mesh(case.problem, fb, motion=motion)
            row(f"solve_on_mesh (deviation from the {fine[0]} x {fine[1]} baseline)", motion, *fine, sol,
                time.perf_counter() - t0, ref=fb)
    head = [f"Command: `OPENBLAS_NUM_THREADS=1 python scripts/bench_docking_min_time.py --spread --motions "
            f"{','.join(motions)}" + (f" --fine {fine[0]}x{fine[1]}" if fine else "")
            + f"` ({(time.perf_counter() - t_all) / 60:.1f} min in all; 1-minute load average "
            f"{load0:.1f} before). Deviation: from the cold 16 x 16 baseline (t_f = {base.tf:.6f}).", "",
            "| start | motion | N x S | t_f | (t_f - t_f,base) / t_f,base | status | iter | min LOS margin [deg] "
            "| final pos err [m] | final att err [deg] | wall [s] |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    _publish("dmt-spread", "\n".join(head + rows), doc)


def hp(tolerance, backoff, doc=True):
    """The ``--hp`` table (module docstring)."""
    case = build("docking-min-time", los_backoff_deg=backoff)
    t_all, load0 = time.perf_counter(), os.getloadavg()[0]
    sol = solve(case.problem, LagrangePS(grid="lgl", nodes=12, segments=8), guess=case.guess, tolerance=tolerance,
                max_passes=8, ipopt_options=dict(max_iter=1500))
    total = time.perf_counter() - t_all

    def num(v, spec):
        return "—" if v is None else format(v, spec)
    rows = [f"| {h['pass']} | {h['segments']} | {sum(h['degrees'])} | {h['action']} | {h['status']} | "
            f"{h['tf']:.6f} | {num(h['error_estimate'], '.2e')} | {num(h['reintegration_error'], '.2e')} | "
            f"{'yes' if h['accepted'] else 'no'} | {h['iterations']} |" for h in sol.history]
    head = [f"Command: `OPENBLAS_NUM_THREADS=1 python scripts/bench_docking_min_time.py --hp --tolerance {tolerance:g} "
            f"--backoff {backoff:g}` ({total / 60:.1f} min; 1-minute load average {load0:.1f} before). "
            f"Result: success {sol.success}, {sol.message}; returned t_f = {sol.tf:.6f}.", "",
            "| pass | segments | nodes | action | status | t_f | error estimate | re-integration | accepted | iter |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    _publish("dmt-hp", "\n".join(head + rows), doc)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two rows only")
    ap.add_argument("--motions", default="", help="comma list warm-started from the 16 x 4, b = 1 baseline")
    ap.add_argument("--scaling", choices=("auto", "on", "off"), default="auto",
                    help="solve's scaling (default auto, the library's; the first table was measured with off)")
    ap.add_argument("--spread", action="store_true", help="the spread of the baseline's local optima, then "
                    "--motions on its 16 x 16 mesh (writes docs/benchmarks.md section dmt-spread)")
    ap.add_argument("--no-doc", action="store_true", help="with --spread / --hp: do not write docs/benchmarks.md")
    ap.add_argument("--fine", metavar="NxS", help="with --spread: also every --motions on this mesh (e.g. 24x16)")
    ap.add_argument("--hp", action="store_true", help="hp refinement of the baseline to --tolerance "
                    "(writes docs/benchmarks.md section dmt-hp)")
    ap.add_argument("--tolerance", type=float, default=1e-6, help="with --hp (default 1e-6)")
    ap.add_argument("--backoff", type=float, default=0.5, help="with --hp: los_backoff_deg (default 0.5)")
    args = ap.parse_args(argv)
    if args.hp:
        hp(args.tolerance, args.backoff, doc=not args.no_doc)
        return
    if args.spread:
        fine = None
        if args.fine:
            try:
                fine = tuple(int(v) for v in args.fine.lower().split("x"))
            except ValueError:
                fine = ()
            if len(fine) != 2 or min(fine) < 1:
                ap.error(f"--fine: expected NxS with positive integers (e.g. 24x16), got {args.fine!r}")
        spread([m for m in args.motions.split(",") if m], doc=not args.no_doc, fine=fine)
        return
    scaling = {"auto": "auto", "on": True, "off": False}[args.scaling]
    print("| motion | N x S | path_points | back-off [deg] | status | t_f | min LOS margin [deg] | at nodes "
          "| min cone [deg] | final pos err [m] | final att err [deg] | iter | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    base = None
    for N, S, k, b in (QUICK if args.quick else ROWS):
        sol, row = run(N, S, k, b, scaling=scaling)
        print(row, flush=True)
        if (N, S, k, b) == (16, 4, 0, 1.0):
            base = sol
    for motion in [m for m in args.motions.split(",") if m]:
        print(run(16, 4, 0, 1.0, motion, guess=base, scaling=scaling)[1], flush=True)


if __name__ == "__main__":
    main()
