"""``spectraltraj compare``: sweep problems x transcriptions x attitudes x motions x N.

Prints the Markdown table; ``--json`` writes ``{"runs": [...]}``, ``--table`` the table,
``--plot-dir`` the figures (one sub-directory per problem when there are several).  Exit
codes: 0 when at least one run converged, 1 when none did, 2 for a user mistake (unknown
name, bad value, unreachable Dask scheduler); in the last two cases nothing is written.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys
import warnings

from spectraltraj.cli import UsageError, check_output
from spectraltraj.cli._common import SCALING, add_scaling_argument

EXAMPLES = """examples:
  spectraltraj compare --problem double-integrator --transcriptions lagrange:cgl,birkhoff:cgl --nodes 8,16,32
  spectraltraj compare --problem bilimoria-wie --transcriptions birkhoff:cgl,lagrange:cgl,lagrange:lgl \\
      --attitude quaternion,matrix,velocity --nodes 16,32,64 --jobs 2 --json runs.json --plot-dir figs
  spectraltraj compare --problem helix --transcriptions matrix,quaternion,velocity --nodes 8,16,32,64
  spectraltraj compare --problem vanderpol --transcriptions differentiation,birkhoff --nodes 9,17,33,65
  spectraltraj compare --problems decoupled,docking --transcriptions lagrange:lgl,birkhoff:cgl \
      --motions quaternion+position,dualquat,matrix --nodes 16,24 --segments 2
  spectraltraj compare --problem double-integrator --transcriptions hermite-simpson,trapezoidal,lagrange:lgr \
      --nodes 10,20,40
  spectraltraj compare --problem bilimoria-wie --transcriptions lagrange:lgr,birkhoff:lg,hermite-simpson \
      --nodes 8 --segments 4 --tolerance 1e-6 --json refined.json
  spectraltraj compare --list

transcriptions (optimal-control problems): NAME[:GRID][:KEY=VALUE...]
  lagrange, birkhoff       pseudo-spectral on GRID cgl (default), lgl, lgr (Radau), lgr-flipped, lg (Gauss);
                           N = polynomial degree per segment, S = --segments
  trapezoidal, hermite-simpson, multiple-shooting
                           local methods, no GRID: N is the number of intervals (rockit's N, Dymos'
                           num_segments), per segment: N x S intervals in all (--nodes 20 = 20 intervals;
                           --nodes 1 --segments 20 is the same); records carry intervals = N x S.
                           multiple-shooting:integrator=cvodes (default rk4), :steps=K (RK4 steps per
                           interval); it takes the state-kind representations only (quaternion,
                           quaternion+position, dualquat)
--tolerance TOL solves every run by hp mesh refinement from its (N, S) mesh; a run is a success only
  when the tolerance is confirmed; records gain error_estimate, reintegration_error, passes, history.
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "compare", help="compare transcriptions, grids, attitude/motion representations and N on problems",
        description="Run a sweep (problem x transcription x attitude x motion x N), verify each run, and "
                    "report accuracy, cost and conditioning.", epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--problems", "--problem", dest="problem", metavar="NAMES",
                   help="comma-separated registered problem names (see --list), swept one after the other")
    p.add_argument("--param", action="append", default=[], metavar="K=V",
                   help="builder parameter (repeatable), e.g. --param axis=x; with several problems it "
                        "goes to those that accept it")
    p.add_argument("--transcriptions", help="comma-separated NAME[:GRID], e.g. birkhoff:cgl,lagrange:lgr,"
                                            "hermite-simpson (local methods take no grid, see below; "
                                            "interpolation: schemes such as matrix:chebyshev; periodic: differentiation,birkhoff)")
    p.add_argument("--attitude", "--attitudes", dest="attitude",
                   help="comma-separated attitude representations (problems with an attitude): "
                        "quaternion,matrix,velocity")
    p.add_argument("--motions", help="comma-separated motion representations (problems with a pose, 6-DOF): "
                                     "quaternion+position (default), dualquat, matrix, quaternion-metric, "
                                     "vector, geodesic, velocity")
    p.add_argument("--nodes", help="comma-separated resolutions, e.g. 16,32,64 (polynomial degree per segment; "
                                   "intervals per segment for the local methods)")
    p.add_argument("--segments", default="1", help="comma-separated segment counts (default 1)")
    p.add_argument("--tolerance", metavar="TOL", type=float,
                   help="solve each optimal-control run to this accuracy by hp mesh refinement "
                        "(1e-13 <= TOL < 1)")
    p.add_argument("--max-passes", metavar="K", type=int, help="refinement passes at most (with --tolerance; default 10)")
    add_scaling_argument(p)
    p.add_argument("--reference", type=float, help="reference objective, one problem only (default: the "
                                                   "problem's known optimum, else the finest converged run)")
    ex = p.add_mutually_exclusive_group()
    ex.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1: sequential)")
    ex.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler address, or 'local' for a LocalCluster "
                                                      "(needs the [distributed] extra)")
    p.add_argument("--workers", type=int, default=2, help="workers of --dask local (default 2)")
    p.add_argument("--dask-timeout", type=float, default=10.0,
                   help="seconds to wait for a remote Dask scheduler (default 10)")
    p.add_argument("--timeout", type=float, help="seconds per run (a run past it is recorded as failed)")
    p.add_argument("--condition-limit", type=int, default=2500, metavar="SIZE",
                   help="compute cond(constraint Jacobian) densely up to max(n_var, n_con) = SIZE "
                        "(default 2500; 0 disables)")
    p.add_argument("--json", metavar="PATH", help="write {\"runs\": [...]} here")
    p.add_argument("--table", metavar="PATH", help="write the Markdown table here")
    p.add_argument("--plot-dir", metavar="DIR", help="write the figures (PNG) here")
    p.add_argument("--format", default="png", choices=("png", "pdf", "svg"), help="figure format")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table on stdout")
    p.add_argument("--list", action="store_true", help="list the registered problems and exit")
    p.set_defaults(func=main)


def _list() -> int:
    from spectraltraj.compare import KINDS, get_problem, problem_names
    from spectraltraj.compare.registry import builder_parameters
    for kind in KINDS:
        for name in problem_names(kind):
            e = get_problem(name)
            params = builder_parameters(e.builder)
            print(f"{name:28s} {kind:9s} {e.description}"
                  + (f"  [params: {', '.join(params)}]" if params else ""))
    return 0


#: library argument names -> the options that set them, in error messages
_OPTION_NAMES = (("`motions`", "`--motions`"), ("`attitude`", "`--attitude`"), ("`problems`", "`--problems`"),
                 ("`transcriptions`", "`--transcriptions`"), ("`nodes`", "`--nodes`"),
                 ("`segments`", "`--segments`"), ("`tolerance`", "`--tolerance`"),
                 ("`max_passes`", "`--max-passes`"))


def _options(exc) -> str:
    """A library error's first line, naming the command-line options instead of the arguments."""
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    for arg, option in _OPTION_NAMES:
        msg = msg.replace(arg, option)
    return msg


def main(args) -> int:
    from spectraltraj import compare as cmp
    from spectraltraj.compare.spec import parse_params

    if args.list:
        return _list()
    if not args.problem:
        raise UsageError("compare: --problems is required (see --list for the valid names)")
    if args.jobs < 1:
        raise UsageError(f"compare: --jobs must be >= 1, got {args.jobs}")
    if args.condition_limit < 0:
        raise UsageError(f"compare: --condition-limit must be >= 0, got {args.condition_limit}")
    if args.workers < 1:
        raise UsageError(f"compare: --workers must be >= 1, got {args.workers}")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"compare: --timeout must be > 0 seconds, got {args.timeout}")
    if args.reference is not None and not math.isfinite(args.reference):
        raise UsageError(f"compare: --reference must be finite, got {args.reference}")
    if not (math.isfinite(args.dask_timeout) and args.dask_timeout > 0):
        raise UsageError(f"compare: --dask-timeout must be finite and > 0 seconds, got {args.dask_timeout}")
    if args.max_passes is not None and args.tolerance is None:
        raise UsageError("compare: --max-passes needs --tolerance (it bounds the refinement passes)")
    max_passes = 10 if args.max_passes is None else args.max_passes
    try:  # every name and value is checked before anything runs or is written
        cmp.check_refinement(args.tolerance, max_passes)
        params = parse_params(args.param)
        names = cmp.problem_list(args.problem)
        if args.reference is not None and len(names) > 1:
            raise ValueError("--reference applies to one problem; drop it to use each problem's own")
        split = cmp.split_params(names, params)
    except ValueError as exc:
        raise UsageError(f"compare: {_options(exc)}") from None
    resolved = []
    for name, own in zip(names, split):
        try:
            with warnings.catch_warnings():  # NaN from the user's values (e.g. omega0=[0,0,0]): a usage error
                warnings.simplefilter("error", RuntimeWarning)
                resolved.append(cmp.resolve_target(name, own))
        except (ValueError, TypeError, RuntimeWarning) as exc:  # TypeError: a builder rejecting a value
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if own and not any(f"`{key}`" in msg for key in own):
                mine = [item for item in args.param if item.split("=", 1)[0].strip() in own]
                msg += f" (in --param {' '.join(mine)})"
            raise UsageError(f"compare: problem {name!r}: {msg}") from None
    try:
        cmp.check_unique(resolved)
        cmp.plan_specs(resolved, args.transcriptions, args.nodes, args.attitude, args.segments, args.motions)
    except ValueError as exc:
        raise UsageError(f"compare: {_options(exc)}") from None
    check_output(args.json, "--json", make_parents=True)
    check_output(args.table, "--table", make_parents=True)
    check_output(args.plot_dir, "--plot-dir", directory=True, make_parents=True)
    client = cluster = None
    if args.dask is not None:  # connect before the progress bar starts: an unreachable address is one line
        try:
            client, cluster = cmp.connect_dask(args.dask, args.dask_timeout, args.workers)
        except cmp.DaskConnectionError as exc:
            raise UsageError(str(exc)) from None
    try:
        res = cmp.compare(names, args.transcriptions, args.nodes, args.attitude, args.segments,
                          motions=args.motions, params=params, reference=args.reference, jobs=args.jobs,
                          dask=client, dask_workers=args.workers,
                          dask_connect_timeout=args.dask_timeout, timeout=args.timeout, quiet=args.quiet,
                          condition_limit=args.condition_limit,
                          keep_trajectories=args.plot_dir is not None, tolerance=args.tolerance,
                          scaling=SCALING[args.scaling],
                          max_passes=max_passes)
    except ValueError as exc:
        raise UsageError(f"compare: {exc}") from None
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if not args.quiet:
        print(res.table(), end="")
        for part in res.parts:
            label = f"reference ({part.specs[0].problem}): " if len(res.parts) > 1 and part.specs else "reference: "
            print(f"{label}{part.reference} ({part.reference_source})" if part.reference is not None
                  else f"{label}none")
    if args.json is not None:
        path = res.to_json(args.json)
        if not args.quiet:
            print(f"wrote {path}")
    if args.table is not None:
        path = pathlib.Path(args.table)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(res.table())
    if args.plot_dir is not None:
        for path in res.plot(args.plot_dir, fmt=args.format):
            if not args.quiet:
                print(f"wrote {path}")
    ok = sum(bool(r["success"]) for r in res.runs)
    if ok < len(res.runs):
        print(f"spectraltraj compare: {len(res.runs) - ok} of {len(res.runs)} runs failed", file=sys.stderr)
    return 0 if ok else 1

