"""Benchmark the comparison harness: the Bilimoria-Wie sweep, sequential vs ``--dask local``.

Runs the same sweep (both transcriptions, all attitude representations, N = 16..256;
``--quick``: a small subset) twice in this process, sequentially and on a Dask
LocalCluster of 2 single-threaded worker processes, checks that both give the same
records apart from timings, prints the wall times and the speed-up, and writes the
sweep table and the timings into the "compare" section of docs/benchmarks.md.

Usage::

    python scripts/bench_compare.py [--quick | --nodes 16,32] [--no-doc] [--plot-dir DIR]
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from spectraltraj.compare import compare, strip_timings  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 16 only (a few minutes on a shared 2-core machine)")
    ap.add_argument("--nodes", help="comma-separated N, overriding the default list (e.g. 16,32)")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md")
    ap.add_argument("--plot-dir", help="also write the sweep's figures here")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per run (default 300)")
    args = ap.parse_args(argv)

    nodes = [16] if args.quick else [16, 32, 64, 128, 256]
    if args.nodes:
        nodes = [int(n) for n in args.nodes.split(",")]
    sweep = dict(transcriptions="birkhoff:cgl,lagrange:cgl", attitudes="quaternion,matrix,velocity",
                 nodes=nodes, timeout=args.timeout, keep_trajectories=bool(args.plot_dir))
    n_runs = 2 * 3 * len(nodes)
    print(f"Bilimoria-Wie sweep: 2 transcriptions x 3 attitudes x N={nodes} = {n_runs} runs", flush=True)

    t0 = time.perf_counter()
    seq = compare("bilimoria-wie", quiet=False, **sweep)
    t_seq = time.perf_counter() - t0
    print(f"sequential: {t_seq:.1f} s", flush=True)

    t0 = time.perf_counter()
    par = compare("bilimoria-wie", quiet=False, dask="local", dask_workers=2, **sweep)
    t_dask = time.perf_counter() - t0
    print(f"dask local (2 workers, cluster start-up included): {t_dask:.1f} s", flush=True)

    same = 0
    for a, b in zip(seq.runs, par.runs):
        a, b = strip_timings(a), strip_timings(b)
        if a == b:
            same += 1
        else:
            diff = {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}
            print(f"records differ ({a['transcription']}/{a['attitude']} N={a['nodes']}): {diff}")
    speedup = t_seq / t_dask
    ok = sum(bool(r["success"]) for r in seq.runs)
    summary = (f"| mode | wall time [s] | ratio to sequential |\n|---|---|---|\n"
               f"| sequential | {t_seq:.1f} | 1.00 |\n"
               f"| dask local, 2 workers | {t_dask:.1f} | {t_dask / t_seq:.2f} (speed-up {speedup:.2f}x) |\n")
    print()
    print(seq.table())
    print(summary)
    print(f"records identical apart from timings: {same}/{len(seq.runs)}; converged: {ok}/{len(seq.runs)}; "
          f"reference t_f = {seq.reference} ({seq.reference_source})")
    if args.plot_dir:
        for p in seq.plot(args.plot_dir):
            print(f"wrote {p}")
    if not args.no_doc:
        from _benchdoc import write_section
        cmd = "python scripts/bench_compare.py" + (" --quick" if args.quick else "") + (
            f" --nodes {args.nodes}" if args.nodes else "")
        text = (f"Command: `{cmd}` (machine: {os.cpu_count()} logical cores, shared).\n\n"
                f"Bilimoria-Wie sweep, 2 transcriptions x 3 attitude representations x N = {nodes}: "
                f"{n_runs} runs, {ok} converged; reference t_f = {seq.reference} ({seq.reference_source}).\n"
                f"The Dask time includes starting the LocalCluster. Records of the two modes identical apart "
                f"from timings: {same}/{len(seq.runs)}.\n\n"
                + summary + "\nSequential records:\n\n" + seq.table())
        write_section("compare", text)
        print("wrote the 'compare' section of docs/benchmarks.md")
    return 0 if same == len(seq.runs) else 1


if __name__ == "__main__":
    sys.exit(main())
