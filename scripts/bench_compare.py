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
from spectraltraj.compare import connect_dask  # noqa: E402  (the LocalCluster of --dask local)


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

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    seq = compare("bilimoria-wie", quiet=False, **sweep)
    t_seq = time.perf_counter() - t0
    print(f"sequential: {t_seq:.1f} s", flush=True)

    t0 = time.perf_counter()
    client, cluster = connect_dask("local", 10.0, n_workers=2)
    t_start = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        par = compare("bilimoria-wie", quiet=False, dask=client, **sweep)
        t_dask = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    print(f"dask local, 2 workers: cluster start-up {t_start:.1f} s, sweep {t_dask:.1f} s", flush=True)
    load1 = os.getloadavg()[0]

    same = 0
    for a, b in zip(seq.runs, par.runs):
        a, b = strip_timings(a), strip_timings(b)
        if a == b:
            same += 1
        else:
            diff = {k: (a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}
            print(f"records differ ({a['transcription']}/{a['attitude']} N={a['nodes']}): {diff}")
    ok = sum(bool(r["success"]) for r in seq.runs)
    busy = sum(r["wall_time_s"] for r in seq.runs)
    summary = (f"| mode | wall time [s] | ratio to sequential | speed-up |\n|---|---|---|---|\n"
               f"| sequential | {t_seq:.1f} | 1.00 | 1.00x |\n"
               f"| dask local, 2 workers: sweep | {t_dask:.1f} | {t_dask / t_seq:.2f} | {t_seq / t_dask:.2f}x |\n"
               f"| dask local, 2 workers: sweep + cluster start-up ({t_start:.1f} s) | {t_dask + t_start:.1f} | "
               f"{(t_dask + t_start) / t_seq:.2f} | {t_seq / (t_dask + t_start):.2f}x |\n"
               f"\nSum of the per-run wall times: sequential {busy:.1f} s, on the Dask workers "
               f"{sum(r['wall_time_s'] for r in par.runs):.1f} s (a ratio near 1 means each worker had a core "
               f"to itself; near 2, the two workers shared one).\n"
               f"Longest single run: {max(r['wall_time_s'] for r in seq.runs):.1f} s of {busy:.1f} s in all "
               f"(a 2-worker sweep cannot beat max(longest run, total / 2) = "
               f"{max(max(r['wall_time_s'] for r in seq.runs), busy / 2):.1f} s).\n")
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
        envs = "".join(f"{k}={os.environ[k]} " for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
                       if k in os.environ)
        cmd = envs + "python scripts/bench_compare.py" + (" --quick" if args.quick else "") + (
            f" --nodes {args.nodes}" if args.nodes else "")
        text = (f"Command: `{cmd}` (machine: {os.cpu_count()} logical cores, shared; 1-minute load "
                f"average {load0:.1f} before, {load1:.1f} after).\n\n"
                f"Bilimoria-Wie sweep, 2 transcriptions x 3 attitude representations x N = {nodes}: "
                f"{n_runs} runs, {ok} converged; reference t_f = {seq.reference} ({seq.reference_source}).\n"
                f"Records of the two modes identical apart from timings: {same}/{len(seq.runs)}. "
                f"The machine is shared with other jobs: read the ratios, not the seconds.\n\n"
                + summary + "\nSequential records:\n\n" + seq.table())
        write_section("compare", text)
        print("wrote the 'compare' section of docs/benchmarks.md")
    return 0 if same == len(seq.runs) else 1


if __name__ == "__main__":
    sys.exit(main())
