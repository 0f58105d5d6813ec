"""The transcription catalogue on one fixed grid each (README "Which transcription to use when").

Bilimoria-Wie (t_f* = 3.2430832775) and the cart-pole swing-up (58.80766745817, LGR 8 x 20): one
run per row, error, iterations and wall time; then the tolerance solves.

    python scripts/bench_catalogue.py
"""
import time, numpy as np
from spectraltraj.ocp import solve, LagrangePS, BirkhoffPS
from spectraltraj.ocp.transcription import Trapezoidal, HermiteSimpson, MultipleShooting
from problems.slew import bilimoria_wie, eigenaxis_guess, BILIMORIA_WIE_TF_STAR as TS
from problems.smooth import cart_pole
pr = bilimoria_wie()
rows = [("Lagrange LGL 12x4", LagrangePS(grid="lgl", nodes=12, segments=4)),
        ("Lagrange LGR 12x4", LagrangePS(grid="lgr", nodes=12, segments=4)),
        ("Lagrange LG 12x4", LagrangePS(grid="lg", nodes=12, segments=4)),
        ("Birkhoff CGL 12x4", BirkhoffPS(grid="cgl", nodes=12, segments=4)),
        ("Birkhoff LGR 12x4", BirkhoffPS(grid="lgr", nodes=12, segments=4)),
        ("Hermite-Simpson K=48", HermiteSimpson(intervals=48)),
        ("Trapezoidal K=96", Trapezoidal(intervals=96)),
        ("Multiple shooting RK4 K=48", MultipleShooting(intervals=48)),
        ]
print("| transcription | points | t_f − t_f* | iter | wall [s] |")
for name, tr in rows:
    t = time.perf_counter(); s = solve(pr, tr, guess=eigenaxis_guess(pr)); w = time.perf_counter() - t
    print(f"| {name} | {s.t.size} | {s.tf - TS:+.1e} | {s.iterations}{'' if s.success else ' (' + s.status + ')'} | {w:.2f} |", flush=True)
for name, tr in [("Lagrange LGL 8x4", LagrangePS(grid="lgl", nodes=8, segments=4)), ("Lagrange LGR 8x4", LagrangePS(grid="lgr", nodes=8, segments=4)), ("Birkhoff LG 8x4", BirkhoffPS(grid="lg", nodes=8, segments=4))]:
    t = time.perf_counter(); s = solve(pr, tr, guess=eigenaxis_guess(pr), tolerance=1e-8); w = time.perf_counter() - t
    print(f"| {name} tolerance=1e-8 | {s.t.size} | {s.tf - TS:+.1e} | {len(s.history)} solves | {w:.2f} |", flush=True)
cp = cart_pole(); ref = 58.80766745817
for name, tr in [("Lagrange LGL 8x4", LagrangePS(grid="lgl", nodes=8, segments=4)), ("Lagrange LGR 8x4", LagrangePS(grid="lgr", nodes=8, segments=4)), ("Birkhoff LG 8x4", BirkhoffPS(grid="lg", nodes=8, segments=4)), ("Hermite-Simpson K=40", HermiteSimpson(intervals=40)), ("Trapezoidal K=80", Trapezoidal(intervals=80)), ("MS RK4 K=40", MultipleShooting(intervals=40))]:
    t = time.perf_counter(); s = solve(cp, tr); w = time.perf_counter() - t
    print(f"| cart-pole {name} | {s.t.size} | {(s.objective - ref)/ref:+.1e} | {s.iterations} | {w:.2f} |", flush=True)
