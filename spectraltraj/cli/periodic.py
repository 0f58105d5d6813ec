"""``spectraltraj periodic``: periodic orbits by harmonic balance from the command line.

Examples::

    spectraltraj periodic --problem vanderpol --param mu=1
    spectraltraj periodic --problem duffing --continue Omega=0.5:1.6 --plot duffing.png
    spectraltraj periodic --problem cr3bp-lyapunov --param jacobi=3.15 --json orbit.json
    spectraltraj periodic --problem torque-free --param inertia=1,2,3 --param omega0=1,0.1,0.5

Exit codes: 0 orbit found, 1 no orbit (JSON still written with ``success: false`` and
the reason), 2 bad input (one line on stderr).
"""
from __future__ import annotations

import inspect
import json
import math
import warnings

import numpy as np

from spectraltraj.cli import UsageError, check_output, jsonable, parse_int


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "periodic", help="periodic orbits by harmonic balance (Fourier collocation)",
        description="Periodic solutions by Fourier collocation (harmonic balance): limit cycles, "
                    "forced responses, CR3BP Lyapunov orbits, rigid-body motions; Floquet "
                    "stability; pseudo-arclength continuation in one parameter.")
    p.add_argument("--problem", required=True, metavar="NAME",
                   help="vanderpol, duffing, cr3bp-lyapunov, torque-free, gravity-gradient")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE[,VALUE...]",
                   help="problem parameter (repeatable)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--harmonics", metavar="H", help="number of harmonics, M = 2H + 1 points (default: "
                   "the problem's grid, refined until the highest harmonic is below 1e-10)")
    g.add_argument("--points", metavar="M", help="number of collocation points (odd recommended; "
                   "at most spectraltraj.periodic.collocation.MAX_POINTS)")
    p.add_argument("--continue", dest="cont", metavar="NAME=START:STOP",
                   help="pseudo-arclength continuation of NAME from START to STOP")
    p.add_argument("--steps", metavar="K", default="40", help="initial continuation step |STOP-START|/K")
    p.add_argument("--form", choices=("differentiation", "birkhoff"), default="differentiation")
    p.add_argument("--attitude", choices=("matrix", "quaternion", "quaternion2T"), default="matrix",
                   help="attitude representation (quaternion variants for comparison only)")
    p.add_argument("--json", metavar="PATH", help="write the result record as JSON")
    p.add_argument("--plot", metavar="PATH", help="orbit plot, or the branch plot with --continue")
    p.set_defaults(func=run)


def _parse_value(text: str):
    parts = [t.strip() for t in text.split(",")]
    vals = []
    for t in parts:
        try:
            v = float(t)
        except ValueError:
            if len(parts) == 1:
                return t  # a word (e.g. branch=upper)
            raise UsageError(f"cannot parse {text!r} as numbers") from None
        if not math.isfinite(v):
            raise UsageError(f"non-finite value in {text!r}")
        vals.append(v)
    return vals[0] if len(vals) == 1 else vals


def _builder_params(builder) -> list:
    return [n for n, prm in inspect.signature(builder).parameters.items() if n != "attitude"]


def run(args) -> int:
    from problems.periodic import PROBLEMS
    from spectraltraj.periodic import FourierCollocation
    from spectraltraj.periodic.collocation import MAX_POINTS

    if args.problem not in PROBLEMS:
        raise UsageError(f"unknown problem {args.problem!r}; valid: {', '.join(PROBLEMS)}")
    builder = PROBLEMS[args.problem]
    valid = _builder_params(builder)
    params = {}
    for item in args.param:
        if "=" not in item:
            raise UsageError(f"--param expects NAME=VALUE, got {item!r}")
        name, val = item.split("=", 1)
        name = name.strip()
        if name not in valid:
            raise UsageError(f"unknown parameter {name!r} for {args.problem}; valid: {', '.join(valid)}")
        params[name] = _parse_value(val)
    cont = None
    if args.cont:
        try:
            name, rng = args.cont.split("=", 1)
            a, b = (float(x) for x in rng.split(":"))
        except ValueError:
            raise UsageError(f"--continue expects NAME=START:STOP, got {args.cont!r}") from None
        name = name.strip()
        if not (math.isfinite(a) and math.isfinite(b)) or a == b:
            raise UsageError(f"--continue needs finite START != STOP, got {a}:{b}")
        cont = (name, a, b)
        if name in valid:
            params[name] = a
    steps = parse_int(args.steps, "--steps")
    check_output(args.json, "--json")
    check_output(args.plot, "--plot", figure=True)
    try:
        with warnings.catch_warnings():  # NaN from the user's values (e.g. omega0=0,0,0): a usage error
            warnings.simplefilter("error", RuntimeWarning)
            problem = builder(**params)
    except (ValueError, TypeError, RuntimeWarning) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not any(f"`{name}`" in msg for name in params):  # e.g. float() on a list: say which --param
            msg += f" (in --param {' '.join(args.param)})"
        raise UsageError(f"{args.problem}: {msg}") from None
    if cont is not None:
        cnames = [v.name for v in problem.parameters if v.name in problem.meta.get("param_values", {})]
        if cont[0] not in cnames:
            raise UsageError(f"cannot continue {cont[0]!r} for {args.problem}; valid: "
                             f"{', '.join(cnames) if cnames else '(none)'}")
    user_grid = args.harmonics is not None or args.points is not None
    if args.harmonics is not None:
        M = 2 * parse_int(args.harmonics, "--harmonics") + 1
    elif args.points is not None:
        M = parse_int(args.points, "--points")
    else:
        M = int(problem.meta.get("default_points", 33))
    if M < 3:
        raise UsageError(f"need at least 3 points, got {M}")
    if M > MAX_POINTS:
        raise UsageError(f"--{'harmonics' if args.harmonics is not None else 'points'} gives {M} points; "
                         f"at most {MAX_POINTS} are supported")
    try:
        method = FourierCollocation(points=M, form=args.form, attitude=args.attitude)
    except ValueError as exc:
        raise UsageError(str(exc)) from None

    try:  # a ValueError here is raised by the user's data (e.g. a zero initial rate)
        return _solve(args, problem, method, cont, params, M, steps, user_grid)
    except ValueError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise UsageError(f"{args.problem}: {msg}") from None


def _solve(args, problem, method, cont, params, M, steps, user_grid) -> int:
    from spectraltraj.periodic import continuation, find_orbit, floquet_multipliers, is_stable

    if cont is None:
        sol = find_orbit(problem, method, refine=0 if user_grid else 2)
        if sol.success:
            try:
                sol.floquet = floquet_multipliers(sol)
                sol.extra["stability_method"] = "floquet"
                sol.extra["stable"] = is_stable(sol.floquet, sol.transcription.autonomous)
            except ValueError as exc:  # stability not defined for this representation
                sol.extra["stability_note"] = str(exc)
        record = sol.to_dict()
        record["problem"] = args.problem
        record.setdefault("floquet_multipliers", None)
        record.setdefault("stable", None)
        ok = bool(sol.success)
        _print_single(record)
        if args.plot and ok:
            _plot_orbit(sol, args.plot)
    else:
        br = continuation(problem, cont[0], cont[1], cont[2], method=method, steps=steps)
        recs = br.records()
        for r in recs:
            r["problem"] = args.problem
        record = {"problem": args.problem, "params": params, "points": M, "continuation": cont[0],
                  "success": bool(br.success and br.points), "reason": br.reason,
                  "folds": [recs[i]["params"][cont[0]] for i in br.folds],
                  "branch": recs, "solve_time": br.solve_time}
        ok = record["success"]
        print(f"{args.problem}: branch in {cont[0]} with {len(recs)} points, folds at "
              f"{[round(f, 6) for f in record['folds']]}" + ("" if ok else f"; FAILED: {br.reason}"))
        if args.plot and br.points:
            br.plot(args.plot, measure=problem.meta.get("branch_measure", "amplitude"))
    if args.json is not None:
        with open(args.json, "w") as fh:
            json.dump(jsonable(record), fh, indent=1)
    return 0 if ok else 1


def _print_single(r) -> None:
    if r["success"]:
        stab = {True: "stable", False: "unstable", None: "stability n/a"}[r.get("stable")]
        print(f"{r['problem']}: period {r['period']:.15g}, amplitude {r['amplitude']:.12g}, "
              f"residual {r['residual']:.1e}, closure {r['defect']:.1e}, {r['points']} points, {stab}")
    else:
        print(f"{r['problem']}: no periodic orbit: {r['reason']}")


def _plot_orbit(sol, path) -> None:
    import matplotlib
    import matplotlib.pyplot as plt
    t = sol.problem.t0_value + np.linspace(0, sol.period, 600)
    X = sol(t)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for i in range(X.shape[1]):
        ax[0].plot(t, X[:, i], label=f"x{i + 1}")
    ax[0].plot(sol.t, sol.x, "k.", ms=3)
    ax[0].set_xlabel("t")
    ax[0].legend()
    ax[0].set_title(f"{sol.problem.name}: period {sol.period:.10g}")
    if X.shape[1] >= 2:
        ax[1].plot(X[:, 0], X[:, 1])
        ax[1].set_xlabel("x1")
        ax[1].set_ylabel("x2")
        ax[1].set_title("orbit")
    if sol.floquet is not None:
        m = sol.floquet
        ax[1].text(0.02, 0.02, "|Floquet| = " + ", ".join(f"{abs(v):.3g}" for v in m),
                   transform=ax[1].transAxes, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


