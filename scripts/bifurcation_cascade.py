"""Period-doubling cascade of the Rössler system by harmonic-balance continuation with
bifurcation detection and branch switching (spectraltraj.periodic.bifurcation), each period
doubling checked against single shooting (problems/rossler.rossler_period_doubling).

    python scripts/bifurcation_cascade.py [--doublings 3] [--points 61] [--json out.json]

From the period-1 orbit at c = 2.7 (a = b = 0.2) the branch is continued in c; at each
detected period doubling the continuation switches to the doubled branch (grid 2M + 1) and
continues it to c = 4.3.  Prints c*, the period, the critical multiplier (monodromy and Hill),
the shooting value and the difference, and the ratio of successive intervals (Feigenbaum's
delta = 4.669... only in the limit).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from problems.rossler import rossler, rossler_period_doubling  # noqa: E402
from spectraltraj.periodic import FourierCollocation, continuation  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doublings", type=int, default=3)
    ap.add_argument("--points", type=int, default=61)
    ap.add_argument("--stop", type=float, default=4.3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    pr = rossler(c=2.7)
    t0 = time.perf_counter()
    br = continuation(pr, "c", 2.7, args.stop, method=FourierCollocation(points=args.points), steps=8,
                      detect=("period-doubling",))
    rows = []
    for k in range(args.doublings):
        pds = [b for b in br.bifurcations if b.type == "period-doubling"]
        if not pds:
            print(f"no period doubling on branch {k} ({br.reason or 'reached stop'})")
            break
        b = pds[0]
        t1 = time.perf_counter()
        c_ref, _, T_ref, mult, res = rossler_period_doubling(b.solution.x[0], b.period, b.value + 1e-4)
        row = {"doubling": k + 1, "points": b.solution.points, "c": b.value, "period": b.period,
               "critical_floquet": [b.critical_multiplier().real, b.critical_multiplier().imag],
               "critical_hill": [b.critical_multiplier(True).real, b.critical_multiplier(True).imag],
               "c_shooting": c_ref, "difference": b.value - c_ref, "shooting_residual": res,
               "refined": b.refined, "shooting_time": time.perf_counter() - t1}
        rows.append(row)
        print(f"PD{k + 1}: M = {row['points']:4d}  c* = {b.value:.12f}  T = {b.period:.10f}  "
              f"mu_F = {row['critical_floquet'][0]:+.10f}  mu_H = {row['critical_hill'][0]:+.10f}  "
              f"shooting c* = {c_ref:.12f}  diff = {row['difference']:+.1e}", flush=True)
        if k + 1 == args.doublings:
            break
        br = continuation(pr, "c", None, args.stop, switch_at=b, steps=8, detect=("period-doubling",))
    if len(rows) >= 3:
        cs = [r["c"] for r in rows]
        for i in range(len(cs) - 2):
            print(f"delta_{i + 1} = (c{i + 2} - c{i + 1}) / (c{i + 3} - c{i + 2}) = "
                  f"{(cs[i + 1] - cs[i]) / (cs[i + 2] - cs[i + 1]):.6f}")
    print(f"total {time.perf_counter() - t0:.1f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
