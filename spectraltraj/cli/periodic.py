"""``spectraltraj periodic``: periodic orbits by harmonic balance from the command line.

Examples::

    spectraltraj periodic --problem vanderpol --param mu=1
    spectraltraj periodic --problem duffing --continue Omega=0.5:2.2 --plot duffing.png
    spectraltraj periodic --problem cr3bp-lyapunov --param jacobi=3.15 --json orbit.json
    spectraltraj periodic --problem cr3bp-lyapunov --param libration=L2 --param spatial=1 \
        --continue jacobi=3.17:3.10 --switch-branch --json halo.json --plot halo.png
    spectraltraj periodic --problem cr3bp-halo --param libration=L2 --param family=southern \
        --param period=1.5111 --json nrho.json
    spectraltraj periodic --problem torque-free --param inertia=1,2,3 --param omega0=1,0.1,0.5

With ``--continue`` every point of the branch is recorded (parameter, period, amplitude,
stability, Floquet multipliers) with the detected and refined bifurcations
(``bifurcations: [{type, parameter, value, period, amplitude, multipliers}]``); with
``--switch-branch`` the continuation switches at the first branch point or period doubling
and follows the new family to STOP (``switched``).  A forced problem with a known backbone
(``duffing``) continued in its forcing frequency gives the frequency response (harmonic
amplitudes, refined folds, the backbone curve on the same figure).

Exit codes: 0 orbit found, 1 no orbit or a continuation that stopped (JSON still written with
``success: false``, the reason and the branch computed so far), 2 bad input (one line on stderr).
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
                   help="vanderpol, duffing, cr3bp-lyapunov, torque-free, gravity-gradient, cr3bp-halo, rossler")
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
    p.add_argument("--switch-branch", action="store_true",
                   help="with --continue: switch at the first branch point or period doubling and follow "
                        "the new family to STOP")
    p.add_argument("--switch-direction", choices=("+1", "-1"), default="+1",
                   help="side of the bifurcating direction the switched branch starts on")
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
    if args.switch_branch and cont is None:
        raise UsageError("--switch-branch needs --continue NAME=START:STOP")
    check_output(args.json, "--json")
    check_output(args.plot, "--plot", figure=True)
    problem = _build(args, builder, params)
    if cont is not None and cont[0] in valid:
        # the range must stay in the problem's domain: the builder validates STOP too
        end = _build(args, builder, dict(params, **{cont[0]: cont[2]}), what=f"--continue STOP {cont[0]}={cont[2]}")
        if end.orbit.no_orbit and cont[0] == "jacobi":
            raise UsageError(f"{args.problem}: --continue STOP {cont[0]}={cont[2]} leaves the family: "
                             f"{end.orbit.no_orbit}")
    if problem.orbit.no_orbit and "jacobi" in params:  # a Jacobi constant with no orbit on the family
        raise UsageError(f"{args.problem}: `jacobi` = {params['jacobi']}: {problem.orbit.no_orbit}")
    seed = problem.orbit.guess_state
    if hasattr(seed, "resolve"):  # a guess by continuation (cr3bp-halo): bad values show here
        seed.resolve()
        if seed.invalid:
            raise UsageError(f"{args.problem}: {seed.invalid}")
    if cont is not None:
        cnames = [v.name for v in problem.parameters if v.name in problem.orbit.param_values]
        if cont[0] not in cnames:
            raise UsageError(f"cannot continue {cont[0]!r} for {args.problem}; valid: "
                             f"{', '.join(cnames) if cnames else '(none)'}")
    user_grid = args.harmonics is not None or args.points is not None
    if args.harmonics is not None:
        M = 2 * parse_int(args.harmonics, "--harmonics") + 1
    elif args.points is not None:
        M = parse_int(args.points, "--points")
    else:
        M = int(problem.orbit.default_points)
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


def _build(args, builder, params, what=None):
    """The problem from the builder; its ValueError (a bad value) is a usage error naming it."""
    try:
        with warnings.catch_warnings():  # NaN from the user's values (e.g. omega0=0,0,0): a usage error
            warnings.simplefilter("error", RuntimeWarning)
            return builder(**params)
    except (ValueError, TypeError, RuntimeWarning) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if what is not None:
            msg = f"{what}: {msg}"
        elif not any(f"`{name}`" in msg for name in params):  # e.g. float() on a list: say which --param
            msg += f" (in --param {' '.join(args.param)})"
        raise UsageError(f"{args.problem}: {msg}") from None


def _solve(args, problem, method, cont, params, M, steps, user_grid) -> int:
    from spectraltraj.periodic import continuation, find_orbit, floquet_multipliers, is_stable
    from spectraltraj.periodic.stability import trivial_multipliers

    if cont is None:
        sol = find_orbit(problem, method, refine=0 if user_grid else 2)
        if sol.success:
            try:
                sol.floquet = floquet_multipliers(sol)
                sol.extra["stability_method"] = "floquet"
                sol.extra["stable"] = is_stable(sol.floquet, sol.transcription.autonomous,
                                                trivial=trivial_multipliers(sol))
            except ValueError as exc:  # stability not defined for this representation
                sol.extra["stability_note"] = str(exc)
        record = sol.to_dict()
        record["problem"] = args.problem
        record.setdefault("floquet_multipliers", None)
        record.setdefault("stable", None)
        if problem.orbit.spatial:
            record.update(_cr3bp_keys(sol))
        ok = bool(sol.success)
        _print_single(record)
        if args.plot and ok:
            _plot_orbit(sol, args.plot)
        if args.json is not None:
            with open(args.json, "w") as fh:
                json.dump(jsonable(record), fh, indent=1)
        return 0 if ok else 1
    name, a, b = cont
    response = None if args.switch_branch else _backbone_problem(problem, name)
    if response is not None:  # forced problem continued in its forcing frequency
        from spectraltraj.periodic.response import frequency_response
        fr = frequency_response(problem, name, a, b, points=steps, method=method, backbone=response)
        br = fr.branch
        record = _branch_record(args.problem, params, M, br) if br is not None else \
            {"problem": args.problem, "params": params, "points": M, "continuation": name, "branch": [],
             "folds": [], "bifurcations": []}
        record["frequency_response"] = fr.to_dict()
        record["success"] = bool(fr.success and br is not None and br.points)
        record["reason"] = fr.reason
        figure = (lambda path: fr.plot(path)) if br is not None and br.points else None
    else:
        br = continuation(problem, name, a, b, method=method, steps=steps)
        record = _branch_record(args.problem, params, M, br)
        figure = None
        if args.switch_branch and br.points:
            record["switched"] = sw = _switch(problem, name, b, method, steps, br, int(args.switch_direction))
            record["success"] = record["success"] and sw["success"]
            if not sw["success"]:
                record["reason"] = sw["reason"]
            other = sw.pop("_branch", None)
            if other is not None:
                figure = lambda path: _plot_branches(problem, [br, other], path)
        if figure is None and br.points:
            figure = lambda path: _plot_branches(problem, [br], path)
    ok = bool(record["success"])
    bifs = record.get("bifurcations", [])
    desc = ", ".join(f"{d['type']} at {d['value']:.10g}" + ("" if d["refined"] else " (not confirmed)")
                     for d in bifs) or "no bifurcation"
    print(f"{args.problem}: branch in {name} with {len(record['branch'])} points; {desc}"
          + ("" if ok else f"; FAILED: {record['reason']}"))
    if "switched" in record:
        sw = record["switched"]
        print(f"  switched at {sw.get('at', {}).get('type')} {name} = {sw.get('at', {}).get('value')}: "
              f"{len(sw.get('branch', []))} points" + ("" if sw["success"] else f"; FAILED: {sw['reason']}"))
    if args.plot and figure is not None:
        figure(args.plot)
    if args.json is not None:
        with open(args.json, "w") as fh:
            json.dump(jsonable(record), fh, indent=1)
    return 0 if ok else 1


def _backbone_problem(problem, name):
    """The backbone problem of a forced problem continued in its forcing frequency, else None."""
    if name != "Omega":
        return None
    try:
        from problems.nnm import backbone_of
        return backbone_of(problem)
    except (ImportError, ValueError):
        return None


def _branch_record(problem_name, params, M, br) -> dict:
    recs = br.records()
    for r, p in zip(recs, br.points):
        r["problem"] = problem_name
        if p.problem.orbit.spatial and p.floquet is not None:  # CR3BP: stability indices along the family
            from problems.cr3bp import stability_indices
            r["stability_index"] = [float(v) for v in stability_indices(p.floquet)]
    return {"problem": problem_name, "params": params, "points": M, "continuation": br.parameter,
            "success": bool(br.success and br.points), "reason": br.reason,
            "folds": [recs[i]["params"][br.parameter] for i in br.folds],
            "bifurcations": [_bifurcation_record(p) for p in br.bifurcations],
            "branch": recs, "solve_time": br.solve_time}


def _bifurcation_record(point) -> dict:
    """``BifurcationPoint.to_dict()`` plus the orbit's state at t0 (``initial_state``)."""
    d = point.to_dict()
    d["initial_state"] = [float(v) for v in point.solution.x[0]]
    return d


def _switch(problem, name, stop, method, steps, br, direction) -> dict:
    """Continue the family that branches off ``br`` at its first branch point / period doubling."""
    from spectraltraj.periodic import continuation
    cands = [p for p in br.bifurcations if p.type in ("branch-point", "period-doubling")]
    at = next((p for p in cands if p.refined), None)
    if at is None:
        why = ("no branch point or period doubling on the branch to switch at" if not cands else
               f"the {cands[0].type} at {name} = {cands[0].value:.10g} is not confirmed by its multipliers "
               f"({cands[0].extra.get('note') or 'not refined'}): not switching there")
        return {"success": False, "reason": why, "branch": [], "bifurcations": []}
    try:
        new = continuation(problem, name, None, stop, method=method, steps=steps, switch_at=at,
                           switch_direction=direction)
    except ValueError as exc:  # the switch itself failed (e.g. no usable bifurcating direction)
        return {"success": False, "reason": f"switch at the {at.type} failed: {exc}", "branch": [],
                "bifurcations": [], "at": _bifurcation_record(at)}
    out = _branch_record(problem.name, {}, method.points, new)
    out.pop("params")
    out["at"] = _bifurcation_record(at)
    if problem.orbit.spatial and new.points:  # which halo family the switch went onto
        from problems.cr3bp import halo_class
        X = new.points[-1].x
        out["family"] = halo_class(X) if np.max(np.abs(X[:, 2])) > 1e-9 else "planar"
    out["_branch"] = new if new.points else None
    return out


def _cr3bp_keys(sol) -> dict:
    """Halo / spatial CR3BP keys: period, jacobi, the state at the x-z plane crossing (t = 0,
    where the phase condition puts y = 0), stability indices."""
    from problems.cr3bp import stability_indices
    out = {"period": float(sol.params["period"]) if "period" in sol.params else float(sol.period),
           "jacobi": float(sol.params["jacobi"]) if "jacobi" in sol.params else None,
           "initial_state": [float(v) for v in sol.x[0, :6]] if np.all(np.isfinite(sol.x)) else None,
           "stability_index": None}
    if sol.success and sol.floquet is not None:
        out["stability_index"] = [float(v) for v in np.atleast_1d(stability_indices(sol.floquet))]
    return out


def _largest_multiplier(sol, multipliers=None) -> float:
    """Largest modulus of the non-trivial Floquet multipliers (the ones nearest +1 removed: one
    for an autonomous orbit, one more per integral of a conservative family, the clock of a
    regularised one); below 1: stable, above: unstable."""
    from spectraltraj.periodic.stability import nontrivial_multipliers, trivial_multipliers
    m = np.asarray(sol.floquet if multipliers is None else multipliers, complex)
    if m.size == 0:
        return float("nan")
    return float(np.max(np.abs(nontrivial_multipliers(m, min(trivial_multipliers(sol), m.size - 1)))))


def _plot_branches(problem, branches, path) -> None:
    """Branch figure: the measure against the parameter (stable solid, unstable dashed, the
    bifurcations marked by ``Branch.plot``) and the largest non-trivial Floquet multiplier
    against the parameter with the bifurcations; for spatial orbits also the family in 3-D
    coloured by stability."""
    import matplotlib.pyplot as plt
    spatial = bool(problem.orbit.spatial)
    measure = problem.orbit.branch_measure
    n = 3 if spatial else 2
    fig = plt.figure(figsize=(5.2 * n, 4.3))
    ax = fig.add_subplot(1, n, n - 1)
    axs = fig.add_subplot(1, n, n)
    marks = {"fold": "kx", "branch-point": "ko", "period-doubling": "ms", "neimark-sacker": "c^"}
    seen = set()
    if spatial:  # CR3BP families: the stability index max |nu| of the non-trivial pairs
        from problems.cr3bp import stability_indices
        index = lambda sol, m=None: float(np.max(np.abs(stability_indices(sol.floquet if m is None else m))))
        ylabel = "stability index max |nu|, nu = (lambda + 1/lambda) / 2"
    else:
        index, ylabel = _largest_multiplier, "largest non-trivial |Floquet multiplier|"
    for k, br in enumerate(branches):
        br.plot(ax=ax, measure=measure)
        mu = np.array([index(p) if p.floquet is not None else np.nan for p in br.points])
        axs.semilogy(br.values, mu, "-", color=f"C{k}", lw=1, label="switched branch" if k else "branch")
        for b in br.bifurcations:
            axs.semilogy([b.value], [index(b.solution, b.multipliers)], marks.get(b.type, "k*"),
                         ms=8, label=None if b.type in seen else b.type)
            seen.add(b.type)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))  # one entry per label over the branches
    ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    axs.axhline(1.0, color="0.5", lw=0.8)
    axs.legend(fontsize=8)
    axs.set_xlabel(branches[0].parameter)
    axs.set_ylabel(ylabel)
    axs.grid(True, alpha=0.3, which="both")
    if spatial:
        ax3 = fig.add_subplot(1, n, 1, projection="3d")
        for br in branches:
            for p in br.points[:: max(1, len(br.points) // 25)]:
                t = p.problem.t0_value + np.linspace(0, p.period, 300)
                X = p(t)
                ax3.plot(X[:, 0], X[:, 1], X[:, 2], color="C0" if p.extra.get("stable") else "C3", lw=0.7)
        ax3.set_xlabel("x")
        ax3.set_ylabel("y")
        ax3.set_zlabel("z")
        ax3.set_title("family (blue stable, red unstable)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _print_single(r) -> None:
    if r["success"]:
        stab = {True: "stable", False: "unstable", None: "stability n/a"}[r.get("stable")]
        print(f"{r['problem']}: period {r['period']:.15g}, amplitude {r['amplitude']:.12g}, "
              f"residual {r['residual']:.1e}, closure {r['defect']:.1e}, {r['points']} points, {stab}")
    else:
        print(f"{r['problem']}: no periodic orbit: {r['reason']}")


def _plot_orbit(sol, path) -> None:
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


