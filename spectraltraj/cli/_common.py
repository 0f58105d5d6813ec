"""Helpers shared by the sub-commands that solve an optimal control problem (``slew``, ``motion``).

One copy of: the transcription catalogue on the command line (``--transcription``, ``--grid``,
``--nodes``, ``--segments``, ``--integrator``: :func:`build_transcription`), the mesh-refinement
options (``--tolerance``, ``--max-passes``: :func:`parse_tolerance`, :func:`refinement_options`),
the NLP scaling option (``--scaling``: :func:`add_scaling_argument`), the description of a solve's mesh in records and summaries (:func:`local_fields`,
:func:`mesh_text`) and the pass-history table (:func:`print_history`).

A module starting with ``_``: not a sub-command (``tests/test_layering.py``).
"""
from __future__ import annotations

import math

from spectraltraj.cli import UsageError, parse_int

#: the pseudo-spectral transcriptions (``--grid``, ``--nodes``); the others are local methods whose
#: ``--segments`` is the number of intervals
PSEUDO_SPECTRAL = ("lagrange", "birkhoff")
LOCAL = ("trapezoidal", "hermite-simpson", "multiple-shooting")
#: smallest ``--tolerance`` (``spectraltraj.ocp.solve`` refuses tighter ones: below double-precision
#: re-integration accuracy)
MIN_TOLERANCE = 1e-13
MAX_PASSES = 1000
INTEGRATORS = ("rk4", "cvodes")


def add_transcription_arguments(group, defaults, default_form: str, default_grid: str) -> None:
    """``--transcription``, ``--grid``, ``--nodes``, ``--segments``, ``--integrator`` (motion and slew)."""
    other = [f for f in PSEUDO_SPECTRAL if f != default_form][0]
    group.add_argument("--transcription", choices=(default_form, other) + LOCAL, default=defaults["transcription"],
                       help=f"pseudo-spectral {default_form} (default) or {other}; local methods trapezoidal, "
                            "hermite-simpson (separated), multiple-shooting")
    grids = ", ".join(f"{g} (default)" if g == default_grid else g for g in ("cgl", "lgl"))
    group.add_argument("--grid", metavar="G",
                       help=f"pseudo-spectral grid: {grids}, lgr (Radau, GPOPS-II), lgr-flipped, lg (Gauss); "
                            "not with the local methods")
    group.add_argument("--nodes", metavar="N",
                       help=f"polynomial degree per segment (pseudo-spectral; default {defaults['nodes']})")
    group.add_argument("--segments", metavar="S",
                       help=f"segments (pseudo-spectral, default {defaults['segments']}) or intervals K "
                            f"(local methods, default {defaults['intervals']})")
    group.add_argument("--integrator", metavar="I",
                       help="multiple-shooting integrator: rk4 (default, 4 steps per interval) or cvodes")


#: ``--scaling`` values and the ``solve(..., scaling=)`` argument of each
SCALING = {"auto": "auto", "on": True, "off": False}


def add_scaling_argument(group) -> None:
    """``--scaling auto|on|off`` (``solve``'s ``scaling``: :mod:`spectraltraj.ocp.scaling`)."""
    group.add_argument("--scaling", choices=tuple(SCALING), default="auto",
                       help="NLP scaling (Betts' rules): auto (default: only problems whose variables exceed 10 "
                            "or whose objective sensitivity is outside 0.1-10 in their own units), on, off")


def first_line(exc: Exception) -> str:
    """The first line of an exception's message (its type's name when empty)."""
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


# ----------------------------------------------------------------------------- transcription
def build_transcription(args, *, defaults, rep_option, rep_keyword, rep_value, bodies=(), min_nodes,
                        max_nodes, max_segments, construct_prefix="", extra=None):
    """The transcription object of the command line; every inconsistency is a :class:`UsageError`.

    Parameters
    ----------
    args : argparse.Namespace
        With ``transcription``, ``grid``, ``nodes``, ``segments``, ``integrator`` (the last four
        None when not given, so that their use with a method they do not apply to is detected).
    defaults : dict
        ``grid``, ``nodes``, ``segments`` (pseudo-spectral), ``intervals``, ``integrator``.
    rep_option, rep_keyword, rep_value : str
        The representation's option (``"--motion"``), the transcription's keyword
        (``"motion"``) and the user's value.
    bodies : iterable of Body
        The built problem's bodies: the representation is checked against the method
        (multiple shooting integrates only state-kind representations) before anything is solved.
    min_nodes, max_nodes, max_segments : int
        Bounds of ``--nodes`` and ``--segments``.
    construct_prefix : str
        Prefix of the message when the constructor refuses its arguments.
    extra : dict, optional
        More keyword arguments of the pseudo-spectral constructors (e.g. ``free_knots``).
    """
    from spectraltraj.ocp.mesh import GRIDS
    from spectraltraj.ocp.transcription import TRANSCRIPTIONS

    name = args.transcription
    local = name in LOCAL
    if local:
        for option, value in (("--grid", args.grid), ("--nodes", args.nodes)):
            if value is not None:
                raise UsageError(f"{option} does not apply to {name} (a local method of fixed degree): "
                                 f"drop it and set the intervals with --segments")
    if args.integrator is not None and name != "multiple-shooting":
        raise UsageError(f"--integrator applies to multiple-shooting only, not to {name}")
    if local:
        intervals = parse_int(defaults["intervals"] if args.segments is None else args.segments,
                              "--segments (intervals)", 1, max_segments)
        kwargs = dict(intervals=intervals)
        if name == "multiple-shooting":
            integrator = defaults["integrator"] if args.integrator is None else args.integrator
            if integrator not in INTEGRATORS:
                raise UsageError(f"unknown --integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}")
            kwargs["integrator"] = integrator
    else:
        grid = defaults["grid"] if args.grid is None else args.grid
        if grid not in GRIDS:
            raise UsageError(f"unknown --grid {grid!r} for {name}; valid: {', '.join(GRIDS)}")
        nodes = parse_int(defaults["nodes"] if args.nodes is None else args.nodes, "--nodes", min_nodes,
                          max_nodes)
        segments = parse_int(defaults["segments"] if args.segments is None else args.segments, "--segments",
                             1, max_segments)
        kwargs = dict(grid=grid, nodes=nodes, segments=segments, **(extra or {}))
    kwargs[rep_keyword] = rep_value
    try:
        transcription = TRANSCRIPTIONS[name](**kwargs)
    except ValueError as exc:  # e.g. a bad vector family "vector:foo:2", N too small for the grid
        raise UsageError(f"{construct_prefix}{first_line(exc)}") from None
    if not local:
        try:  # the grid's operators (a grid family the basis library cannot build is a usage error)
            transcription.segment_grids()
        except ValueError as exc:
            raise UsageError(f"--grid {transcription.grid} for {name}: {first_line(exc)}") from None
    for body in bodies:
        try:
            transcription.representation(body)
        except ValueError as exc:
            raise UsageError(f"{rep_option} {rep_value} with --transcription {name}: {first_line(exc)}") from None
    return transcription


# ----------------------------------------------------------------------------- mesh refinement
def parse_tolerance(text, option="--tolerance") -> float:
    """A refinement tolerance: a finite number in ``[MIN_TOLERANCE, 1)``."""
    try:
        tol = float(str(text))
    except ValueError:
        raise UsageError(f"{option} expects a number, got {text!r}") from None
    if not math.isfinite(tol) or tol <= 0:
        raise UsageError(f"{option} must be finite and > 0, got {text}")
    if tol < MIN_TOLERANCE:
        raise UsageError(f"{option} must be >= {MIN_TOLERANCE:g} (double-precision limit), got {text}")
    if tol >= 1:
        raise UsageError(f"{option} is a relative error and must be < 1, got {text}")
    return tol


def refinement_options(args, default_passes) -> dict:
    """``tolerance`` / ``max_passes`` keyword arguments of ``solve`` (empty without --tolerance)."""
    if args.tolerance is None:
        if args.max_passes is not None:
            raise UsageError("--max-passes needs --tolerance (it bounds the refinement passes)")
        return {}
    tol = parse_tolerance(args.tolerance)
    passes = parse_int(default_passes if args.max_passes is None else args.max_passes, "--max-passes", 1,
                       MAX_PASSES)
    return dict(tolerance=tol, max_passes=passes)


def refinement_fields(rec, sol, tolerance) -> None:
    """With ``tolerance``: the reached errors and the pass history of ``sol`` in ``rec``; a failed
    refinement's ``status`` is its own account of what happened (else: tolerance not reached)."""
    if tolerance is None:
        return
    rec.update(tolerance=tolerance, error_estimate=getattr(sol, "error_estimate", None),
               reintegration_error=getattr(sol, "reintegration_error", None),
               history=list(getattr(sol, "history", None) or []))
    if not sol.success:
        message = getattr(sol, "message", None)
        if message:
            rec["status"] = str(message)
        elif converged_pass(rec["history"]):
            rec["status"] = not_reached(rec)


def converged_pass(history) -> bool:
    """Some pass of the refinement converged (its failure is then the tolerance, not IPOPT)."""
    return any(h.get("success") for h in history)


def not_reached(rec) -> str:
    passes = len(rec["history"])
    return (f"tolerance {rec['tolerance']:g} not reached in {passes} pass{'es' if passes != 1 else ''} "
            f"(error estimate {fmt_e(rec['error_estimate'])}, re-integration error "
            f"{fmt_e(rec['reintegration_error'])})")


# ----------------------------------------------------------------------------- records and output
def local_fields(rec) -> None:
    """A local method's record: no grid, no degree (both fixed by the method), ``intervals`` = K."""
    if rec.get("transcription") in LOCAL:
        rec.update(grid=None, nodes=None)
        rec.pop("pure", None)
        rec["intervals"] = rec.get("segments")


def mesh_text(rec) -> str:
    """``birkhoff cgl N=12 S=4`` or ``hermite-simpson K=40 intervals``."""
    if rec.get("transcription") in LOCAL:
        extra = f", {rec['integrator']}" if rec.get("integrator") else ""
        return f"{rec.get('transcription')} K={rec.get('intervals')} intervals{extra}"
    return f"{rec.get('transcription')} {rec.get('grid')} N={degrees_text(rec.get('nodes'))} S={rec.get('segments')}"


def degrees_text(nodes) -> str:
    if isinstance(nodes, (list, tuple)):
        return ",".join(str(n) for n in nodes) if len(nodes) <= 8 else \
            f"{min(nodes)}..{max(nodes)} ({len(nodes)} segments)"
    return str(nodes)


def fmt_e(v) -> str:
    return "n/a" if v is None else f"{v:.2e}"


def print_history(rec) -> None:
    """The refinement passes, one line each (with ``--tolerance``)."""
    if rec.get("tolerance") is None:
        return
    hist = rec.get("history") or []
    print(f"  refinement: tolerance {rec['tolerance']:g}, {len(hist)} pass{'es' if len(hist) != 1 else ''}, "
          f"reached error estimate {fmt_e(rec.get('error_estimate'))}, re-integration error "
          f"{fmt_e(rec.get('reintegration_error'))}")
    if not hist:
        return
    print("    pass  segs  degrees        objective         error est  re-int err  iter  solve [s]  action")
    for h in hist:
        obj = h.get("objective")
        obj = f"{obj:.12g}" if isinstance(obj, (int, float)) and math.isfinite(obj) else "n/a"
        deg = h.get("degrees")
        deg = degrees_text(list(deg)) if isinstance(deg, (list, tuple)) else str(deg)
        ok = "" if h.get("success", True) else " (unconverged)"
        acc = "" if h.get("accepted", True) else " [rejected]"
        action = " ".join(str(v) for v in (h.get("action"), h.get("note")) if v)
        st = h.get("solve_time")
        st = f"{st:9.2f}" if isinstance(st, (int, float)) else f"{'n/a':>9s}"
        print(f"    {h.get('pass', h.get('pass_', '?'))!s:>4}  {h.get('segments', '?')!s:>4}  {deg[:13]:13s}  {obj:>17s}  "
              f"{fmt_e(h.get('error_estimate')):>9s}  {fmt_e(h.get('reintegration_error')):>10s}  "
              f"{h.get('iterations', '?')!s:>4}  {st}  {action}{ok}{acc}")
