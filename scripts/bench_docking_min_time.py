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
"""
from __future__ import annotations

import argparse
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two rows only")
    ap.add_argument("--motions", default="", help="comma list warm-started from the 16 x 4, b = 1 baseline")
    ap.add_argument("--scaling", choices=("auto", "on", "off"), default="auto",
                    help="solve's scaling (default auto, the library's; the first table was measured with off)")
    args = ap.parse_args(argv)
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
