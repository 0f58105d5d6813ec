"""``spectraltraj motion``: six-degree-of-freedom rigid-body problems on SE(3) from the command line.

Solves one problem of :mod:`problems.motion` (``decoupled``, ``body-thrust``, ``docking``,
``docking-min-time``, ``helix-tracking``) with a pose representation (``--motion``), prints a
summary and writes ``motion.png`` (3-D path with body triads, positions, velocities, forces,
torques and, for docking, the approach-cone and line-of-sight margins).

Examples::

    spectraltraj motion --problem decoupled --param distance=4 --nodes 20
    spectraltraj motion --problem docking --param tf=400 --motion dualquat --json docking.json
    spectraltraj motion --problem decoupled --transcription hermite-simpson --segments 20
    spectraltraj motion --problem decoupled --transcription lagrange --grid lgr --tolerance 1e-6
    spectraltraj motion --problem docking-min-time --param los_backoff_deg=1 --segments 4
    spectraltraj motion --problem docking-min-time --param los_backoff_deg=0.1 --segments 4 --path-points 4

Transcriptions: the pseudo-spectral ``lagrange`` and ``birkhoff`` on ``--grid`` cgl, lgl (default),
lgr, lgr-flipped or lg with ``--nodes`` N per segment and ``--segments`` S; the local methods
``trapezoidal``, ``hermite-simpson`` and ``multiple-shooting`` (``--integrator`` rk4 or cvodes) on
``--segments`` K intervals (default 50) -- their grid and degree are fixed, so ``--grid`` and
``--nodes`` are usage errors with them, as is a ``--motion`` that multiple shooting cannot
integrate (it takes quaternion+position and dualquat).  Their JSON records have ``grid`` and
``nodes`` null and ``intervals`` = K.

``--tolerance TOL`` solves with hp mesh refinement (:func:`spectraltraj.ocp.solve`, at most
``--max-passes`` passes, default 10); the pass history is printed and written to the JSON
(``history``, ``error_estimate``, ``reintegration_error``).  A refinement that does not confirm
the tolerance is a failure (exit 1) whose JSON keeps the reached error and the history.

Path constraints are imposed at the nodes (and, with ``--path-points K``, at K more points inside
every interval between nodes, on each representation's own dense output); after the solve the
cone and line-of-sight margins are re-checked on a fine grid of the dense output, and a margin
below ``-MARGIN_TOL_DEG`` there makes the result a failure ("path constraint violated between
nodes").

Exit codes: 0 converged (and every margin holds between the nodes), 1 IPOPT failed or a path
constraint is violated between the nodes (JSON still written with ``success: false``),
2 bad input (one line on stderr).
"""
from __future__ import annotations

import math
import sys

import numpy as np

from spectraltraj.cli import UsageError, check_output, jsonable, parse_int as _int, write_json
from spectraltraj.cli._common import (SCALING, add_scaling_argument, add_transcription_arguments, MIN_TOLERANCE,
                                     build_transcription,
                                     first_line as _first_line, fmt_e as _e, local_fields as _local_fields,
                                     mesh_text as _mesh_text, print_history as _print_history, refinement_fields,
                                     refinement_options)

#: sizes beyond these are user mistakes on a workstation, not problems (as for ``slew``)
MAX_NODES = 2048
MAX_SEGMENTS = 1000
MAX_ITER = 2 ** 31 - 1

DEFAULTS = dict(motion="quaternion+position", transcription="lagrange", grid="lgl", nodes=16, segments=2,
                intervals=50, integrator="rk4", max_passes=10, path_points=0)
#: PSEUDO_SPECTRAL, LOCAL, MIN_TOLERANCE, MAX_PASSES: spectraltraj.cli._common (shared with slew)

#: points of the uniform grid (plus the nodes) on which the path margins are re-checked
MARGIN_POINTS = 2001
#: a margin below -MARGIN_TOL_DEG on that grid is a violated path constraint (the nodes satisfy
#: the constraints to IPOPT's tolerance, a few 1e-7 deg measured on docking-min-time)
MARGIN_TOL_DEG = 1e-6
#: verification limits (above them the result is not a solution): re-integrated final position
#: error above this fraction of the problem's
#: length scale, or final attitude error above WARN_ATTITUDE_DEG
WARN_POSITION_REL = 1e-3
WARN_ATTITUDE_DEG = 0.1
#: body triads drawn along the 3-D path
TRIADS = 6

def register(subparsers) -> None:
    p = subparsers.add_parser(
        "motion", help="6-DOF rigid-body problems on SE(3) (decoupled, body-thrust, docking, ...)",
        description="Six-degree-of-freedom rigid-body optimal control on SE(3): position and attitude "
                    "with one pose representation, solved by a pseudo-spectral transcription and "
                    "IPOPT. Path constraints (docking approach cone, line of sight) are re-checked "
                    "between the nodes after the solve.")
    p.add_argument("--problem", required=True, metavar="NAME", help="decoupled, body-thrust, docking, docking-min-time, helix-tracking")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="problem parameter (repeatable), e.g. distance=4 (decoupled, body-thrust), "
                        "tf=400 (docking), los_backoff_deg=1 (docking-min-time: the NLP imposes the line of sight "
                        "that much tighter, margins measured against 20 deg), amax=50 (helix-tracking); an "
                        "unknown name lists the valid ones")
    t = p.add_argument_group("transcription")
    t.add_argument("--motion", metavar="M", default=DEFAULTS["motion"],
                   help="pose representation: quaternion+position (default), dualquat, matrix, "
                        "quaternion-metric, vector[:FAMILY:M], geodesic, velocity")
    add_transcription_arguments(t, DEFAULTS, "lagrange", "lgl")
    t.add_argument("--path-points", metavar="K",
                   help=f"impose the path constraints also at K points inside every interval between "
                        f"nodes, on the dense output (lagrange/birkhoff; default {DEFAULTS['path_points']}: "
                        f"nodes only, re-checked afterwards)")
    r = p.add_argument_group("mesh refinement")
    r.add_argument("--tolerance", metavar="TOL",
                   help=f"solve to this accuracy by hp mesh refinement (relative error estimate, "
                        f">= {MIN_TOLERANCE:g}); the pass history is printed and in the JSON")
    r.add_argument("--max-passes", metavar="K",
                   help=f"refinement passes at most (with --tolerance; default {DEFAULTS['max_passes']})")
    s = p.add_argument_group("solver and output")
    add_scaling_argument(s)
    s.add_argument("--max-iter", metavar="K", help="IPOPT max_iter")
    s.add_argument("--verbose", action="store_true", help="print IPOPT's log")
    s.add_argument("--json", metavar="PATH", help="write the result record as JSON")
    s.add_argument("--plot", metavar="PATH", default="motion.png", help="PNG output (default motion.png)")
    s.add_argument("--no-plot", action="store_true", help="do not write a PNG")
    p.set_defaults(func=run)


# ----------------------------------------------------------------------------- argument parsing
def _params(problem, items) -> dict:
    """``--param NAME=VALUE`` items -> keyword arguments of the problem's builder."""
    from problems.motion import PARAMETERS

    valid = PARAMETERS[problem]
    out = {}
    for item in items:
        if "=" not in item:
            raise UsageError(f"--param expects NAME=VALUE, got {item!r}")
        name, text = (s.strip() for s in item.split("=", 1))
        if name not in valid:
            raise UsageError(f"--param {item}: unknown parameter {name!r} for {problem}; "
                             f"valid: {', '.join(valid) or 'none'}")
        if name in out:
            raise UsageError(f"--param {name} given twice")
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"--param {item}: expected one number for {name!r}") from None
        if not math.isfinite(value):
            raise UsageError(f"--param {item}: {name!r} must be finite")
        out[name] = value
    return out


def _build_case(args):
    from problems.motion import PROBLEMS, build

    if args.problem not in PROBLEMS:
        raise UsageError(f"unknown --problem {args.problem!r}; valid: {', '.join(PROBLEMS)}")
    params = _params(args.problem, args.param)
    try:
        with np.errstate(all="ignore"):
            return build(args.problem, **params)
    except (ValueError, TypeError) as exc:  # the builders name the offending argument
        raise UsageError(f"--param {' '.join(args.param)}: {_first_line(exc)}") from None


def _build_transcription(args, case=None):
    """The transcription object of the command line; every inconsistency is a :class:`UsageError`.

    ``case`` (the built problem) lets the representation be checked against the method (multiple
    shooting integrates only state-kind representations) before anything is solved.
    """
    from spectraltraj.cli._common import LOCAL
    from spectraltraj.ocp.transcription import MAX_PATH_POINTS, MIN_NODES, MOTIONS

    if not isinstance(args.motion, str) or args.motion.lower().split(":")[0] not in MOTIONS:
        raise UsageError(f"unknown --motion {args.motion!r}; valid: {', '.join(MOTIONS)}")
    extra = None
    text = getattr(args, "path_points", None)
    if text is not None:
        if args.transcription in LOCAL:
            raise UsageError(f"--path-points applies to lagrange and birkhoff, not to {args.transcription}")
        extra = dict(path_points=_int(text, "--path-points", 0, MAX_PATH_POINTS))
    return build_transcription(args, defaults=DEFAULTS, rep_option="--motion", rep_keyword="motion",
                               rep_value=args.motion, bodies=case.problem.bodies if case is not None else (),
                               min_nodes=MIN_NODES, max_nodes=MAX_NODES, max_segments=MAX_SEGMENTS,
                               construct_prefix=f"--motion {args.motion}: ", extra=extra)


def _refinement(args) -> dict:
    """``tolerance`` / ``max_passes`` keyword arguments of ``solve`` (empty without --tolerance)."""
    return refinement_options(args, DEFAULTS["max_passes"])


# ----------------------------------------------------------------------------- run
def run(args) -> int:
    # every output path is checked before any work, so a typo never costs a solve
    check_output(args.json, "--json")
    if not args.no_plot:
        check_output(args.plot, "--plot", figure=True)
    case = _build_case(args)
    transcription = _build_transcription(args, case)
    refine = _refinement(args)
    opts = {} if args.max_iter is None else {"max_iter": _int(args.max_iter, "--max-iter", 0, MAX_ITER)}

    from spectraltraj.ocp import solve

    try:
        sol = solve(case.problem, transcription, guess=case.guess, ipopt_options=opts, verbose=args.verbose,
                    scaling=SCALING[args.scaling], **refine)
    except ValueError as exc:  # inconsistent data detected while transcribing
        raise UsageError(_first_line(exc)) from None
    except RuntimeError as exc:  # CasADi/IPOPT internal error: a failed solve, not a traceback
        record = failure_record(case, transcription, f"solver error: {_first_line(exc)}",
                                tolerance=refine.get("tolerance"))
        _print_summary(record)
        if args.json:
            write_json(args.json, record)
        return 1

    record, dense = result_record(case, sol, transcription, tolerance=refine.get("tolerance"))
    _print_summary(record)
    if args.json:
        write_json(args.json, record)
    if record["success"] and not args.no_plot:
        plot_motion(case, sol, dense, args.plot)
        print(f"  plot      : {args.plot}")
    return 0 if record["success"] else 1


def _base_record(case, transcription, tolerance=None) -> dict:
    rec = dict(problem=case.name, body=case.body, params=dict(case.params))
    rec.update(transcription.describe())
    rec.pop("attitude", None)  # SO(3)-only bodies: none in these problems
    _local_fields(rec)
    if tolerance is not None:
        rec.update(tolerance=tolerance, error_estimate=None, reintegration_error=None, history=[])
    rec.update(tf_fixed=case.problem.tf_value is not None, reference_tf=case.reference_tf,
               length_scale=case.length_scale,
               cone_half_angle_deg=case.cone_half_angle_deg, los_half_angle_deg=case.los_half_angle_deg,
               min_cone_margin_deg=None, min_los_margin_deg=None)
    return rec


def failure_record(case, transcription, status, tolerance=None) -> dict:
    """The record of a solve that raised before returning a Solution."""
    rec = _base_record(case, transcription, tolerance)
    rec.update(tf=None, objective=None, success=False, status=status, ipopt_status=None, iterations=None,
               solve_time_s=None, build_time_s=None, max_defect=None, final_position_error=None,
               final_attitude_error_deg=None, tf_error=None, warning=None)
    return jsonable(rec)


def path_margins(case, sol, points=MARGIN_POINTS):
    """Cone and line-of-sight margins on a fine grid of the dense output.

    Parameters
    ----------
    case : problems.motion.MotionCase
    sol : spectraltraj.ocp.Solution
    points : int
        Uniform points over ``[t0, tf]``; the nodes are added.

    Returns
    -------
    dict
        ``t`` (m,), ``dense`` (the dense output at ``t``), ``cone`` and ``los`` ((m,) margins in
        degrees, or None for a problem without that constraint), ``cone_nodes`` / ``los_nodes``
        (smallest margin at the nodes, or None).
    """
    from problems.motion import cone_margin_deg, los_margin_deg

    t = np.union1d(np.linspace(float(sol.t[0]), float(sol.t[-1]), points), np.asarray(sol.t, float))
    dense = sol(t)
    R, r = dense[case.body]
    P = sol.poses[case.body]
    out = dict(t=t, dense=dense, cone=None, los=None, cone_nodes=None, los_nodes=None)
    if case.cone_half_angle_deg is not None:
        out["cone"] = cone_margin_deg(r, case.cone_half_angle_deg)
        out["cone_nodes"] = float(np.min(cone_margin_deg(P["r"], case.cone_half_angle_deg)))
    if case.los_half_angle_deg is not None:
        out["los"] = los_margin_deg(R, r, case.los_half_angle_deg)
        out["los_nodes"] = float(np.min(los_margin_deg(P["R"], P["r"], case.los_half_angle_deg)))
    return out


def _violation(margins):
    """The status text of violated margins, or None."""
    parts, at_nodes = [], False
    for key, label in (("cone", "cone"), ("los", "LOS")):
        m = margins[key]
        if m is None or np.min(m) >= -MARGIN_TOL_DEG:
            continue
        k = int(np.argmin(m))
        parts.append(f"{label} margin {m[k]:.3g} deg at t = {margins['t'][k]:.4g}")
        at_nodes = at_nodes or margins[f"{key}_nodes"] < -MARGIN_TOL_DEG
    if not parts:
        return None
    where = "at the nodes" if at_nodes else "between nodes"
    return f"path constraint violated {where} ({', '.join(parts)})"


def result_record(case, sol, transcription, tolerance=None):
    """The JSON record of one solve and the dense output used for the margins (or None).

    A result that is not a solution (IPOPT failed, a path margin below ``-MARGIN_TOL_DEG``
    between the nodes, a re-integration that disagrees with the trajectory, or, with
    ``tolerance``, a refinement that did not confirm it) has ``success: false`` and ``tf``,
    ``objective``, ``max_defect``, ``final_*_error`` set to None; the iterate's values (with a
    tolerance: the best pass's) are kept as ``last_iterate_tf`` and ``last_iterate_objective``,
    the solver's own status as ``ipopt_status``.  With ``tolerance`` the record also holds
    ``tolerance``, ``error_estimate``, ``reintegration_error`` (the reached errors) and
    ``history`` (one dict per pass), whatever the outcome.

    Parameters
    ----------
    case : problems.motion.MotionCase
    sol : spectraltraj.ocp.Solution
    transcription : LagrangePS or BirkhoffPS

    Returns
    -------
    (dict, dict or None)
    """
    rec = _base_record(case, transcription, tolerance)
    full = sol.to_dict(verify=False)
    rec.update({k: v for k, v in full.items() if k not in ("problem", "attitude")})
    _local_fields(rec)  # the solution's (possibly refined) mesh, described like the input's
    rec.update(tf=sol.tf, objective=sol.objective, success=bool(sol.success), status=sol.status,
               ipopt_status=sol.status, margin_points=MARGIN_POINTS, warning=None)
    refinement_fields(rec, sol, tolerance)  # reached errors, history; a failure's own account
    dense = None
    if sol.success:
        try:
            margins = path_margins(case, sol)
            dense = margins
            rec["min_cone_margin_deg"] = None if margins["cone"] is None else float(np.min(margins["cone"]))
            rec["min_los_margin_deg"] = None if margins["los"] is None else float(np.min(margins["los"]))
            violated = _violation(margins)
            if violated:
                rec["success"], rec["status"] = False, violated
        except (ValueError, ArithmeticError, RuntimeError) as exc:  # e.g. a vector-metric Newton failure
            rec["success"], rec["status"] = False, f"dense output failed: {_first_line(exc)}"
    if rec["success"]:
        ver = sol.verify()
        for key in ("max_defect", "final_position_error", "final_attitude_error_deg",
                    "max_position_defect", "max_attitude_defect_deg", "final_state_error"):
            rec[key] = ver[key]
        rec["tf_error"] = None if case.reference_tf is None else sol.tf - case.reference_tf
        bad = _verify_warning(case, ver)
        if bad:   # a converged NLP whose trajectory the dynamics do not reproduce is not a solution
            rec["success"], rec["status"] = False, bad
    if not rec["success"]:  # never report a non-solution as a solution
        rec["last_iterate_tf"], rec["last_iterate_objective"] = sol.tf, sol.objective
        rec.update(tf=None, objective=None, tf_error=None, max_defect=None, final_position_error=None,
                   final_attitude_error_deg=None)
    return jsonable(rec), dense


def _verify_warning(case, ver):
    pos, att = ver.get("final_position_error"), ver.get("final_attitude_error_deg")
    bad = []
    if not ver.get("success", True) or not math.isfinite(ver["max_defect"]):
        bad.append("re-integration failed")
    if pos is not None and pos > WARN_POSITION_REL * case.length_scale:
        bad.append(f"final position error {pos:.3g} (length scale {case.length_scale:.3g})")
    if att is not None and att > WARN_ATTITUDE_DEG:
        bad.append(f"final attitude error {att:.3g} deg")
    return None if not bad else "re-integration disagrees with the solution: " + ", ".join(bad)


def _print_summary(rec) -> None:
    print(f"motion {rec['problem']}: {_mesh_text(rec)} motion={rec.get('motion')}")
    _print_history(rec)
    if not rec["success"]:
        ipopt = rec.get("ipopt_status")
        if ipopt is not None and ipopt != rec["status"]:  # IPOPT converged, a check afterwards failed
            print(f"  FAILED    : {rec['status']}; no solution reported")
            hint = ("; more --nodes/--segments or --path-points tighten the path between the nodes"
                    if rec["status"].startswith("path constraint violated between") else "")
            which = "best pass" if rec.get("tolerance") is not None else "last iterate"
            print(f"  ipopt     : {ipopt}, {rec.get('iterations')} iterations "
                  f"({which} t_f {rec['last_iterate_tf']:.6f}){hint}")
        elif ipopt is not None:
            print(f"  FAILED    : IPOPT status {ipopt!r} after {rec.get('iterations')} iterations "
                  f"({rec.get('solve_time_s') or float('nan'):.2f} s); no solution reported")
        else:
            print(f"  FAILED    : {rec['status']}; no solution reported")
        return
    line = f"  t_f       : {rec['tf']:.6f}"
    if rec.get("reference_tf") is not None:
        line += f"  (reference {rec['reference_tf']:.4f}, error {rec['tf_error']:+.2e})"
    elif rec.get("tf_fixed"):
        line += "  (fixed)"
    print(line)
    print(f"  objective : {rec['objective']:.9g}")
    print(f"  status    : {rec.get('status')}, {rec.get('iterations')} iterations, "
          f"{rec.get('solve_time_s', float('nan')):.2f} s")
    print(f"  verify    : max re-integration defect {_e(rec['max_defect'])}, final position error "
          f"{_e(rec['final_position_error'])}, final attitude error {_e(rec['final_attitude_error_deg'])} deg")
    margins = [f"{label} >= {rec[key]:.2f} deg" for key, label in
               (("min_cone_margin_deg", "cone"), ("min_los_margin_deg", "line of sight")) if rec.get(key) is not None]
    if margins:
        print(f"  margins   : {', '.join(margins)} (checked at {rec['margin_points']} points and the nodes)")
    if rec.get("warning"):
        print(f"  WARNING   : {rec['warning']}")


# ----------------------------------------------------------------------------- plot
def _controls(problem):
    """(force label, force slice, torque label, torque slice) of the problem's controls."""
    names = [c.name for c in problem.controls]
    force = torque = None
    for name, label in (("F", "force F (reference frame)"), ("f", "force f (body axes)")):
        if name in names:
            force = (label, problem.control_slice(name))
    if "tau" in names:
        torque = ("torque tau (body axes)", problem.control_slice("tau"))
    if "a" in names and force is None and torque is None:  # helix-tracking: body accelerations
        a = problem.control_slice("a")
        torque = ("angular acc. a[0:3]", slice(a.start, a.start + 3))
        force = ("linear acc. a[3:6]", slice(a.start + 3, a.start + 6))
    return force, torque


def plot_motion(case, sol, margins, path) -> None:
    """PNG: 3-D path with body triads, positions, velocities, forces, torques, path margins.

    Parameters
    ----------
    case : problems.motion.MotionCase
    sol : spectraltraj.ocp.Solution
    margins : dict or None
        :func:`path_margins` of the solution (computed here when None).
    path : str
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.gridspec import GridSpec

    if margins is None:
        margins = path_margins(case, sol)
    problem = case.problem
    t, dense = margins["t"], margins["dense"]
    R, r = (np.asarray(a) for a in dense[case.body])
    x, u = np.asarray(dense["x"]), np.asarray(dense["u"])
    has_margins = margins["cone"] is not None or margins["los"] is not None
    rows = 5 if has_margins else 4
    fig = plt.figure(figsize=(12, 2.0 * rows + 0.6))
    gs = GridSpec(rows, 2, figure=fig, width_ratios=[1.15, 1.0])

    ax = fig.add_subplot(gs[:, 0], projection="3d")
    ax.plot(r[:, 0], r[:, 1], r[:, 2], color="0.3", lw=1.2, label="path")
    ax.scatter(*r[0], color="k", s=18, label="start")
    ax.scatter(*r[-1], color="k", marker="x", s=30, label="end")
    span = float(np.max(np.ptp(r, axis=0)))
    span = span if span > 0 else float(case.length_scale)
    lo, hi = r.min(axis=0), r.max(axis=0)
    if case.cone_half_angle_deg is not None:  # approach cone about -y, apex at the target
        depth = float(max(-lo[1], 0.0))
        width = depth * math.tan(math.radians(case.cone_half_angle_deg))
        _draw_cone(ax, case.cone_half_angle_deg, depth)
        ax.scatter(0.0, 0.0, 0.0, color="tab:red", marker="*", s=60, label="target")
        lo = np.minimum(lo, [-width, -depth, -width])
        hi = np.maximum(hi, [width, 0.0, width])
    L = 0.12 * span
    centre, span = 0.5 * (lo + hi), max(span, float(np.max(hi - lo)))
    idx = np.unique(np.searchsorted(t, np.linspace(t[0], t[-1], TRIADS)).clip(0, t.size - 1))
    for j, (col, name) in enumerate(zip(("tab:red", "tab:green", "tab:blue"), ("x", "y", "z"))):
        ax.quiver(r[idx, 0], r[idx, 1], r[idx, 2], R[idx, 0, j], R[idx, 1, j], R[idx, 2, j], length=L,
                  color=col, lw=1.3, label=f"body {name}")
    half = 0.55 * span
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=7, loc="upper center", ncol=4, bbox_to_anchor=(0.5, 1.02))

    axes = [fig.add_subplot(gs[0, 1])]
    axes += [fig.add_subplot(gs[i, 1], sharex=axes[0]) for i in range(1, rows)]
    axes[0].plot(t, r)
    axes[0].set_ylabel("position r")
    axes[0].legend(["x", "y", "z"], ncol=3, fontsize=7)
    axes[1].plot(t, x[:, problem.state_slice("v")])
    axes[1].set_ylabel("velocity v")
    force, torque = _controls(problem)
    for a, item in ((axes[2], force), (axes[3], torque)):
        if item is None:
            a.text(0.5, 0.5, "no such control", ha="center", transform=a.transAxes)
            continue
        label, sl = item
        a.plot(t, u[:, sl])
        a.plot(sol.t, np.asarray(sol.u)[:, sl], ".", ms=2.5, color="k")
        a.set_ylabel(label, fontsize=8)
        a.legend(["1", "2", "3"], ncol=3, fontsize=7)
    if has_margins:
        a = axes[4]
        for key, label in (("cone", "approach cone"), ("los", "line of sight")):
            if margins[key] is not None:
                a.plot(t, margins[key], label=f"{label} (min {np.min(margins[key]):.2f})")
        a.axhline(0.0, color="k", lw=0.6)
        a.set_ylabel("margin [deg]")
        a.legend(fontsize=7)
    axes[-1].set_xlabel("t")
    for a in axes[:-1]:
        a.tick_params(labelbottom=False)
    tr = sol.transcription
    fig.suptitle(f"{case.name}: {tr.motion}, {tr.kind} {tr.grid} N={tr.nodes} S={tr.segments}; "
                 f"t_f = {sol.tf:.6g}, objective = {sol.objective:.6g}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _draw_cone(ax, half_angle_deg, depth, generators=8) -> None:
    """Wireframe of the cone ``-y >= cos(half) |r|``, apex at the origin, down to ``-y = depth``."""
    k = math.tan(math.radians(half_angle_deg))
    y1 = depth
    phi = np.linspace(0.0, 2 * math.pi, 61)
    ax.plot(k * y1 * np.cos(phi), -y1 * np.ones_like(phi), k * y1 * np.sin(phi), color="0.6", lw=0.7)
    for p in np.linspace(0.0, 2 * math.pi, generators, endpoint=False):
        ax.plot([0.0, k * y1 * math.cos(p)], [0.0, -y1], [0.0, k * y1 * math.sin(p)], color="0.6", lw=0.5,
                label="approach cone" if p == 0.0 else None)


if __name__ == "__main__":  # pragma: no cover
    from spectraltraj.cli import main
    sys.exit(main(["motion", *sys.argv[1:]]))
