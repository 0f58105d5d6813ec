"""Benchmark of the spectral operators: build time of D and B, and accuracy of B.

Usage::

    python scripts/bench_basis.py [--max-N 4096] [--baseline-max-N 512] [--no-write]

For Chebyshev (CGL) and Legendre (LGL) grids with N = 64 ... max-N it times,
from cold caches, the nodes/weights, the differentiation matrix D and the
Birkhoff integration matrix B, and measures the error of B on the smooth
integrand f = e^x cos 5x over [-1, 1] (exact antiderivative known).  The
baseline, run in the same process for N <= baseline-max-N, is the naive
construction: B row by row with a Gauss–Legendre rule on [-1, eta_i] applied
to the barycentric cardinal functions (an (N+1) x q evaluation per row), and D
entry by entry from the paper's closed forms in Python loops.  The table goes
to the section "basis" of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from spectraltraj.basis import Chebyshev, Legendre  # noqa: E402
from spectraltraj.basis import _common, chebyshev, legendre  # noqa: E402


def f(x):
    return np.exp(x) * np.cos(5 * x)


def F(x):  # antiderivative vanishing at -1
    G = lambda t: np.exp(t) * (np.cos(5 * t) + 5 * np.sin(5 * t)) / 26
    return G(x) - G(-1.0)


def clear_caches():
    _common._cached_operator.cache_clear()
    for fn in (chebyshev._cgl_native, chebyshev._cgl_B_native, legendre._lgl_native,
               legendre._lgl_vandermonde, legendre._lgl_to_coefficients, legendre._lgl_B_native):
        fn.cache_clear()


def timed(fn, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def build_fast(cls, N):
    clear_caches()
    t0 = time.perf_counter()
    b = cls(N)
    t1 = time.perf_counter()
    D = np.asarray(b.D)
    t2, c2 = time.perf_counter(), time.process_time()
    B = np.asarray(b.B)
    t3, c3 = time.perf_counter(), time.process_time()
    return b, D, B, (t1 - t0, t2 - t1, t3 - t2, c3 - c2)


def naive_B(b):
    """Row-by-row Gauss–Legendre integration of the cardinal functions (baseline)."""
    q = b.N // 2 + 2
    t, w = np.polynomial.legendre.leggauss(q)
    B = np.zeros((b.n, b.n))
    for i in range(1, b.n):
        a, x = -1.0, b.nodes[i]
        pts = a + 0.5 * (x - a) * (t + 1)
        B[i] = 0.5 * (x - a) * w @ b.interpolation_matrix(pts)
    return B


def naive_D(b):
    """Entry-by-entry D in Python loops (the closed forms, eqs. 91 / LGL analogue)."""
    x, lam = b.nodes, b._lam
    n = b.n
    D = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                D[i, j] = lam[j] / lam[i] / (x[i] - x[j])
        D[i, i] = -sum(D[i, j] for j in range(n) if j != i)
    return D


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-N", type=int, default=4096)
    ap.add_argument("--baseline-max-N", type=int, default=512)
    ap.add_argument("--no-write", action="store_true", help="print only, do not touch docs/benchmarks.md")
    args = ap.parse_args(argv)

    Ns = [N for N in (64, 128, 256, 512, 1024, 2048, 4096) if N <= args.max_N]
    header = ("| basis | N | nodes [s] | D [s] | B [s] | B cpu [s] | max err B f | naive D [s] "
              "| naive B [s] | naive err B f | D speed-up | B speed-up |")
    lines = [header, "|" + "---|" * 12]
    load0 = os.getloadavg()[0]
    for cls in (Chebyshev, Legendre):
        for N in Ns:
            repeat = 3 if N <= 512 else 1
            best = [np.inf] * 4
            for _ in range(repeat):
                b, D, B, ts = build_fast(cls, N)
                best = [min(u, v) for u, v in zip(best, ts)]
            err = np.abs(B @ f(b.nodes) - F(b.nodes)).max()
            row = [cls.__name__, str(N)] + [f"{t:.2e}" for t in best] + [f"{err:.1e}"]
            if N <= args.baseline_max_N:
                tD, Dn = timed(lambda: naive_D(b), 1)
                tB, Bn = timed(lambda: naive_B(b), 1)
                errn = np.abs(Bn @ f(b.nodes) - F(b.nodes)).max()
                assert np.abs(Dn - D).max() < 1e-8 * N ** 2 and np.abs(Bn - B).max() < 1e-12
                row += [f"{tD:.2e}", f"{tB:.2e}", f"{errn:.1e}", f"{tD / best[1]:.0f}x", f"{tB / best[2]:.0f}x"]
            else:
                row += ["-"] * 5
            line = "| " + " | ".join(row) + " |"
            print(line, flush=True)
            lines.append(line)
            del b, D, B
            clear_caches()
    threads = "".join(f"{k}={os.environ[k]} " for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
                      if k in os.environ)
    text = "\n".join([
        "Build time of the CGL / LGL operators from cold caches (best of 3 for N <= 512), and the "
        "error of the Birkhoff matrix on f = e^x cos 5x over [-1, 1]. Baseline (same run): D "
        "entry by entry in Python loops, B row by row by Gauss–Legendre quadrature of the "
        "barycentric cardinal functions. Speed-up = baseline time / library time (wall clock). "
        "`B cpu` is the process CPU time of the B build (BLAS may use 2 threads); wall times on "
        f"this shared 2-core machine are inflated by other jobs (load average {load0:.1f} at the "
        f"start, {os.getloadavg()[0]:.1f} at the end); under such load a multi-threaded OpenBLAS "
        "spins and can be slower than one thread, hence the thread setting in the command.",
        "",
        f"Command: `{threads}python scripts/bench_basis.py --max-N {args.max_N} "
        f"--baseline-max-N {args.baseline_max_N}`",
        "",
        *lines,
    ])
    if not args.no_write:
        from _benchdoc import write_section
        write_section("basis", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
