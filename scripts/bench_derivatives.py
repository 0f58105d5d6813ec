"""NLP derivatives per segment type (``spectraltraj.ocp.solve.SEGMENT_DERIVATIVES``) against
CasADi's derivatives of the whole graph, in the same process: build time (``nlpsol``), solve
time, iterations and objective for 6-DOF motion problems and the Bilimoria-Wie slew.

Usage::

    MPLBACKEND=Agg python scripts/bench_derivatives.py [--no-write]

Each case is solved alternately with the flag off (baseline) and on, best of 2, the per-type
derivative cache cleared before every run (cold builds); the table gives
ratios baseline / per-type (> 1: per-type faster) and writes the ``derivatives`` section of
docs/benchmarks.md.
"""
from __future__ import annotations

import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
os.environ.setdefault("MPLBACKEND", "Agg")

import spectraltraj.ocp._nlp as _nlp  # noqa: E402
import spectraltraj.ocp.solve as S  # noqa: E402
from spectraltraj.ocp import LagrangePS, solve  # noqa: E402
from problems.motion import build  # noqa: E402
from problems.slew import bilimoria_wie, eigenaxis_guess  # noqa: E402


def cases():
    dec = build("decoupled", distance=4.0, effort=1e-3)
    bw = bilimoria_wie()
    return [
        ("decoupled d=4, matrix, LGL 4 x 8", dec.problem,
         LagrangePS(grid="lgl", nodes=8, segments=4, motion="matrix"), dec.guess),
        ("decoupled d=4, velocity (RK4 x 2), LGL 4 x 8", dec.problem,
         LagrangePS(grid="lgl", nodes=8, segments=4, motion="velocity", velocity_steps=2), dec.guess),
        ("decoupled d=4, dualquat, LGL 4 x 8", dec.problem,
         LagrangePS(grid="lgl", nodes=8, segments=4, motion="dualquat"), dec.guess),
        ("Bilimoria-Wie, quaternion, LGL 8 x 8", bw, LagrangePS(grid="lgl", nodes=8, segments=8), eigenaxis_guess(bw)),
    ]


def run(pr, tr, guess, flag):
    S.SEGMENT_DERIVATIVES = flag
    _nlp.DERIVATIVE_CACHE.clear()  # cold: the per-type derivatives are built again for every run
    t = time.perf_counter()
    sol = solve(pr, tr, guess=guess)
    wall = time.perf_counter() - t
    return dict(build=sol.build_time, solve=sol.solve_time, wall=wall, it=sol.iterations, J=sol.objective,
                ok=bool(sol.success))


def main():
    rows = []
    for name, pr, tr, g in cases():
        best = {False: None, True: None}
        for rep in range(2):
            for flag in (False, True):
                r = run(pr, tr, g, flag)
                if best[flag] is None or r["wall"] < best[flag]["wall"]:
                    best[flag] = r
        b, n = best[False], best[True]
        rows.append((name, b, n))
        print(name, b, n, flush=True)
    S.SEGMENT_DERIVATIVES = True
    lines = ["| case | build whole graph [s] | build per type [s] | ratio | solve whole [s] | solve per type [s] "
             "| ratio | wall ratio | iterations (whole / per type) | |J_whole - J_type| |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, b, n in rows:
        lines.append(f"| {name} | {b['build']:.2f} | {n['build']:.2f} | {b['build'] / n['build']:.2f}x | "
                     f"{b['solve']:.2f} | {n['solve']:.2f} | {b['solve'] / n['solve']:.2f}x | "
                     f"{b['wall'] / n['wall']:.2f}x | {b['it']} / {n['it']} | {abs(b['J'] - n['J']):.1e} |")
    load = os.getloadavg()[0]
    text = ("Same process, alternating, best of 2 (ratio = whole graph / per type: > 1 means the per-type "
            f"derivatives are faster); 1-minute load average at the end {load:.1f} on 2 cores.\n\n"
            + "\n".join(lines) + "\n\nCommand: `MPLBACKEND=Agg python scripts/bench_derivatives.py`")
    print(text)
    if "--no-write" not in sys.argv:
        from _benchdoc import write_section
        write_section("derivatives", "## NLP derivatives per segment type (issue 10/11 core)\n\n" + text)


if __name__ == "__main__":
    main()
