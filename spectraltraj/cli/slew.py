"""``spectraltraj slew``: minimum-time spacecraft slews from the command line.

Without options it solves the Bilimoria-Wie benchmark (J = I, |u_i| <= 1,
180 deg about the body z axis) with the recommended defaults, prints a summary
and writes ``slew.png`` (attitude, rates, torques, switching functions).

Examples::

    spectraltraj slew
    spectraltraj slew --tolerance 1e-8
    spectraltraj slew --transcription hermite-simpson --segments 40
    spectraltraj slew --transcription lagrange --grid lgr --nodes 10 --segments 6

Transcriptions, as for ``spectraltraj motion`` (one copy of the options in
:mod:`spectraltraj.cli._common`): the pseudo-spectral ``birkhoff`` (default) and
``lagrange`` on ``--grid`` cgl (default), lgl, lgr, lgr-flipped or lg with ``--nodes``
N per segment and ``--segments`` S; the local methods ``trapezoidal``,
``hermite-simpson`` and ``multiple-shooting`` (``--integrator`` rk4 or cvodes) on
``--segments`` K intervals (default 50).  Their grid and degree are fixed, so
``--grid``, ``--nodes``, ``--free-knots`` and ``--refine`` are usage errors with them,
as is an ``--attitude`` that multiple shooting cannot integrate (quaternion only).
Their JSON records have ``grid`` and ``nodes`` null and ``intervals`` = K.

``--tolerance TOL`` solves with hp mesh refinement (:func:`spectraltraj.ocp.solve`,
at most ``--max-passes`` passes, default 10; it places knots on the torque switches
itself, so it does not combine with ``--refine``); the pass history is printed and
written to the JSON (``history``, ``error_estimate``, ``reintegration_error``).  A
refinement that does not confirm the tolerance is a failure (exit 1) whose JSON
keeps the reached error, the history and the best pass's t_f (``last_iterate_tf``).

Exit codes: 0 converged (with ``--tolerance``: and the tolerance confirmed), 1 IPOPT
failed or the tolerance was not reached (JSON still written with ``success: false``),
2 bad input (one line on stderr).
"""
from __future__ import annotations

import math
import sys

import numpy as np

from spectraltraj.cli import UsageError, check_output, jsonable, parse_floats, parse_int as _int, write_json
from spectraltraj.cli._common import (LOCAL, add_transcription_arguments, MIN_TOLERANCE, PSEUDO_SPECTRAL, SCALING,
                                      add_scaling_argument, build_transcription, first_line, local_fields, mesh_text,
                                      print_history, refinement_fields, refinement_options)

#: sizes beyond these are user mistakes on a workstation, not problems (a single dense Birkhoff
#: segment of 2048 nodes already needs minutes per IPOPT iteration; see docs/design.md)
MAX_NODES = 2048
MAX_SEGMENTS = 1000
MAX_ITER = 2 ** 31 - 1

#: recommended defaults, chosen by measurement (scripts/bench_slew.py, docs/benchmarks.md): four
#: segments of degree 12 (Birkhoff, quaternion) reach t_f within 1e-4 relative of the Hermite-Simpson
#: K = 400 answer on every catalogue slew, more accurately and faster than one segment of degree 40
#: (bang-bang torques: shorter segments localise the Gibbs ringing).  Local methods: 50 intervals
#: (as ``spectraltraj motion``), multiple shooting with RK4; at most 10 refinement passes.
DEFAULTS = dict(transcription="birkhoff", grid="cgl", nodes=12, segments=4, attitude="quaternion",
                intervals=50, integrator="rk4", max_passes=10)

_PROBLEM_OPTIONS = ("inertia", "axis", "angle", "target_quaternion", "initial_quaternion",
                    "initial_rate", "umax", "rate_max")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "slew", help="minimum-time rigid-body slew (default: Bilimoria-Wie benchmark)",
        description="Minimum-time rest-to-rest / motion-to-rest slew with box torque bounds, "
                    "solved by a pseudo-spectral transcription and IPOPT. Without problem "
                    "options: the Bilimoria-Wie benchmark (J = I, |u_i| <= 1, 180 deg about z).")
    g = p.add_argument_group("problem")
    g.add_argument("--inertia", metavar="J1,J2,J3|9 values",
                   help="principal moments or the full 3x3 inertia, row major (default 1,1,1)")
    g.add_argument("--axis", metavar="x,y,z", help="body rotation axis (with --angle)")
    g.add_argument("--angle", metavar="DEG", help="rotation angle in degrees (with --axis)")
    g.add_argument("--target-quaternion", metavar="q0,q1,q2,q3",
                   help="final attitude, scalar first (instead of --axis/--angle)")
    g.add_argument("--initial-quaternion", metavar="q0,q1,q2,q3", help="initial attitude (default identity)")
    g.add_argument("--initial-rate", metavar="wx,wy,wz",
                   help="initial body rates [rad/s] (motion-to-rest; default at rest)")
    g.add_argument("--normalize", action="store_true", help="normalise non-unit quaternions")
    g.add_argument("--umax", metavar="U|U1,U2,U3", help="torque bound(s) |u_i| <= U (default 1)")
    g.add_argument("--rate-max", metavar="W|W1,W2,W3", help="angular-rate bound(s) |w_i| <= W")
    g.add_argument("--tf-max", metavar="T", help="upper bound of the final time (default 2x eigenaxis time)")
    t = p.add_argument_group("transcription")
    add_transcription_arguments(t, DEFAULTS, "birkhoff", "cgl")
    t.add_argument("--free-knots", action="store_true",
                   help="interior segment boundaries as decision variables (pseudo-spectral)")
    t.add_argument("--attitude", choices=("quaternion", "matrix", "velocity"), default=DEFAULTS["attitude"],
                   help="attitude representation (default quaternion; multiple shooting: quaternion only)")
    t.add_argument("--refine", action="store_true",
                   help="after the solve, put segment knots at the detected torque switches and re-solve "
                        "(fixed, then free knots; spectrally accurate for bang-bang slews; pseudo-spectral)")
    t.add_argument("--refine-nodes", metavar="N", default="12", help="degree per segment of the refined solve")
    r = p.add_argument_group("mesh refinement")
    r.add_argument("--tolerance", metavar="TOL",
                   help=f"solve to this accuracy by hp mesh refinement (relative error estimate, "
                        f">= {MIN_TOLERANCE:g}; knots on the torque switches, not with --refine); the pass "
                        f"history is printed and in the JSON")
    r.add_argument("--max-passes", metavar="K",
                   help=f"refinement passes at most (with --tolerance; default {DEFAULTS['max_passes']})")
    s = p.add_argument_group("solver and output")
    s.add_argument("--perturbation", metavar="RAD",
                   help="size of the random perturbation of the eigenaxis guess (default: problem's)")
    s.add_argument("--seed", metavar="K", default="0", help="seed of the guess perturbation")
    s.add_argument("--max-iter", metavar="K", help="IPOPT max_iter")
    add_scaling_argument(s)
    s.add_argument("--verbose", action="store_true", help="print IPOPT's log")
    s.add_argument("--json", metavar="PATH", help="write the result record as JSON")
    s.add_argument("--plot", metavar="PATH", default="slew.png", help="PNG output (default slew.png)")
    s.add_argument("--no-plot", action="store_true", help="do not write a PNG")
    p.set_defaults(func=run)


# ----------------------------------------------------------------------------- argument parsing
def _floats(text, option, sizes):
    return np.array(parse_floats(text, option, sizes))


def _build_problem(args):
    from problems import slew

    if not any(getattr(args, k) is not None for k in _PROBLEM_OPTIONS):
        tf_max = None if args.tf_max is None else float(_floats(args.tf_max, "--tf-max", (1,))[0])
        return slew.bilimoria_wie(tf_max=tf_max)
    if (args.axis is None) != (args.angle is None):
        raise UsageError("--axis and --angle must be given together")
    if args.target_quaternion is not None and args.axis is not None:
        raise UsageError("give either --axis/--angle or --target-quaternion, not both")
    kw = dict(
        inertia=np.ones(3) if args.inertia is None else _floats(args.inertia, "--inertia", (3, 9)),
        umax=1.0 if args.umax is None else _floats(args.umax, "--umax", (1, 3)),
        rate_max=None if args.rate_max is None else _floats(args.rate_max, "--rate-max", (1, 3)),
        tf_max=None if args.tf_max is None else float(_floats(args.tf_max, "--tf-max", (1,))[0]),
        normalize=args.normalize,
        initial_quaternion=(None if args.initial_quaternion is None
                            else _floats(args.initial_quaternion, "--initial-quaternion", (4,))),
        perturbation=0.05,
    )
    if args.target_quaternion is not None:
        kw["target_quaternion"] = _floats(args.target_quaternion, "--target-quaternion", (4,))
    elif args.axis is not None:
        kw["axis"] = _floats(args.axis, "--axis", (3,))
        kw["angle"] = math.radians(float(_floats(args.angle, "--angle", (1,))[0]))
    if args.initial_rate is not None:
        w0 = _floats(args.initial_rate, "--initial-rate", (3,))
        if np.max(np.abs(w0)) > 1e6:
            raise UsageError(f"--initial-rate entries must be below 1e6 rad/s in magnitude, got {args.initial_rate}")
        return slew.motion_to_rest(initial_rate=w0, **kw)
    if "axis" not in kw and "target_quaternion" not in kw:
        kw["axis"], kw["angle"] = (0.0, 0.0, 1.0), math.pi
    return slew.rest_to_rest(**kw)


def _build_transcription(args, problem=None):
    """The transcription of the command line (:func:`spectraltraj.cli._common.build_transcription`);
    ``problem`` lets the attitude be checked against the method before anything is solved."""
    name = args.transcription
    if name in LOCAL:
        for option, given in (("--free-knots", args.free_knots), ("--refine", args.refine)):
            if given:
                raise UsageError(f"{option} applies to the pseudo-spectral transcriptions "
                                 f"({', '.join(PSEUDO_SPECTRAL)}), not to {name}")
    if args.refine and args.tolerance is not None:
        raise UsageError("--refine and --tolerance: give one (the mesh refinement of --tolerance places "
                         "knots on the torque switches itself)")
    # --nodes 1 reaches the constructor, which says why it is too small
    return build_transcription(args, defaults=DEFAULTS, rep_option="--attitude", rep_keyword="attitude",
                               rep_value=args.attitude, bodies=problem.bodies if problem is not None else (),
                               min_nodes=1, max_nodes=MAX_NODES, max_segments=MAX_SEGMENTS,
                               extra=dict(free_knots=args.free_knots))


def _usage(exc: Exception) -> UsageError:
    return UsageError(first_line(exc))


# ----------------------------------------------------------------------------- run
def run(args) -> int:
    # every output path is checked before any work, so a typo never costs a solve
    check_output(args.json, "--json")
    if not args.no_plot:
        check_output(args.plot, "--plot", figure=True)
    try:
        with np.errstate(all="ignore"):  # absurd magnitudes end in one ValueError below, not warnings
            problem = _build_problem(args)
        transcription = _build_transcription(args, problem)
        refinement = refinement_options(args, DEFAULTS["max_passes"])
        perturbation = None
        if args.perturbation is not None:
            perturbation = float(_floats(args.perturbation, "--perturbation", (1,))[0])
            if not 0.0 <= perturbation <= math.pi:
                raise UsageError(f"--perturbation must be in [0, pi] rad, got {args.perturbation}")
        seed = _int(args.seed, "--seed", 0, 2 ** 32 - 1)
        opts = {} if args.max_iter is None else {"max_iter": _int(args.max_iter, "--max-iter", 0, MAX_ITER)}
        refine_nodes = _int(args.refine_nodes, "--refine-nodes", 2, MAX_NODES)
    except ValueError as exc:
        raise _usage(exc) from None
    from problems.slew import eigenaxis_guess
    from spectraltraj.ocp import solve

    tolerance = refinement.get("tolerance")
    guess = eigenaxis_guess(problem, perturbation=perturbation, seed=seed)
    try:
        sol = solve(problem, transcription, guess=guess, ipopt_options=opts, verbose=args.verbose,
                    scaling=SCALING[args.scaling], **refinement)
    except ValueError as exc:  # inconsistent data detected while transcribing (e.g. N too small)
        raise _usage(exc) from None
    except RuntimeError as exc:  # CasADi/IPOPT internal error: a failed solve, not a traceback
        record = failure_record(problem, transcription, f"solver error: {first_line(exc)}", tolerance)
        _print_summary(record)
        if args.json:
            write_json(args.json, record)
        return 1

    notes, refined = [], False
    if args.refine and sol.success:
        from spectraltraj.ocp import refine_switches
        try:
            fine = refine_switches(problem, sol, transcription=args.transcription, nodes=refine_nodes,
                                   grid=transcription.grid, attitude=args.attitude, ipopt_options=opts)
        except ValueError as exc:  # e.g. switches too close to place knots
            fine = None
            notes = [f"refined   : not possible ({str(exc).splitlines()[0]}); unrefined solution"]
        if fine is not None:
            notes = refine_notes(sol, fine)
            refined = any(e["best"] and e["pass"] > 0 for e in fine.history)
            sol = fine
    record = result_record(problem, sol, tolerance)
    record["refined"] = refined
    _print_summary(record)
    for line in notes:
        print("  " + line)
    if args.json:
        write_json(args.json, record)
    if record["success"] and not args.no_plot:
        plot_slew(problem, sol, args.plot)
        print(f"  plot      : {args.plot}")
    return 0 if record["success"] else 1


def refine_notes(coarse, fine) -> list[str]:
    """What the switch refinement did, in lines: the solution kept, then every solve.

    Reports the largest measured distance between a detected torque switch and
    its nearest knot, and whether the kept solution improved on the coarse
    solve (or why a higher t_f replaced it), from ``fine.history``.
    """
    log = fine.history
    best = next(e for e in log if e["best"])
    first = log[0]
    lines = []
    if best["pass"] == 0:
        lines.append(f"refined   : no refinement solve was kept ({len(log) - 1} tried); reporting the "
                     f"coarse solve, t_f {coarse.tf:.9f}")
    else:
        d = best["tf"] - first["tf"]
        if best["objective"] < first["objective"]:
            verdict = f"improved on the coarse solve (t_f {first['tf']:.9f}) by {-d:.2e}"
        elif first["verified"] is False and best["verified"]:
            verdict = (f"{d:+.2e} against the coarse solve (t_f {first['tf']:.9f}), whose re-integration "
                       f"does not confirm it (relative defect {first['reintegration_defect']:.1e}; "
                       f"refined {best['reintegration_defect']:.1e})")
        else:
            verdict = f"{d:+.2e} against the coarse solve (t_f {first['tf']:.9f})"
        dist = best["switch_knot_distance"]
        where = ("every detected switch on a knot" if dist <= 1e-9 * max(1.0, abs(best["tf"]))
                 else "largest switch-knot distance")
        lines.append(f"refined   : {best['segments']} segments, {best['stage']} (pass {best['pass']}), "
                     f"{where} ({dist:.1e} s); t_f {best['tf']:.9f}, {verdict}")
    for e in log[1:]:
        tf = f"t_f {e['tf']:.9f}" if e["success"] else "no t_f"
        dist = "" if e["switch_knot_distance"] is None else f", switch-knot {e['switch_knot_distance']:.1e} s"
        lines.append(f"  pass {e['pass']} {e['stage']:<11}: S={e['segments']}, {tf}, {e['iterations']} it"
                     f"{dist}; {e['reason']}")
    stop = getattr(fine, "refine_stop", None)
    if stop:
        lines.append(f"  stopped   : {stop}")
    return lines


def result_record(problem, sol, tolerance=None) -> dict:
    """The JSON record of one slew solve; an unconverged solve has ``tf = None``.

    With ``tolerance`` (hp mesh refinement) the record also holds ``tolerance``,
    ``error_estimate``, ``reintegration_error`` (the reached errors) and ``history`` (one dict
    per solve), whatever the outcome; a refinement that did not confirm the tolerance has
    ``success: false``, the refinement's message as ``status`` and the best pass's t_f as
    ``last_iterate_tf``.  ``ipopt_status`` is IPOPT's status of the (best) solve.

    Parameters
    ----------
    problem : Problem
    sol : spectraltraj.ocp.Solution
    tolerance : float, optional

    Returns
    -------
    dict
        ``Solution.to_dict()`` keys plus ``reference_tf``, ``tf_error``, ``eigenaxis_tf``; for a
        local method ``grid`` and ``nodes`` are None and ``intervals`` = K.
    """
    rec = dict(sol.to_dict(verify=bool(sol.success)))
    local_fields(rec)
    rec["ipopt_status"] = sol.status
    refinement_fields(rec, sol, tolerance)
    rec["problem"] = problem.name
    rec["success"] = bool(sol.success)
    rec["eigenaxis_tf"] = problem.reference.eigenaxis_tf
    ref = problem.reference.tf
    rec["reference_tf"] = ref
    if rec["success"]:
        if rec.get("max_defect") is None or rec.get("final_attitude_error_deg") is None:
            ver = sol.verify()
            rec["max_defect"] = float(ver["max_defect"])
            rec["final_attitude_error_deg"] = float(ver["final_attitude_error_deg"])
        rec["tf_error"] = None if ref is None else float(rec["tf"]) - ref
    else:  # never report an unconverged iterate as a solution
        rec["last_iterate_tf"] = rec.get("tf")
        rec["tf"] = None
        rec["tf_error"] = None
        rec["max_defect"] = None
        rec["final_attitude_error_deg"] = None
    return jsonable(rec)


def failure_record(problem, transcription, status, tolerance=None) -> dict:
    """The record of a solve that raised before returning a Solution."""
    rec = dict(problem=problem.name, **transcription.describe())
    local_fields(rec)
    if tolerance is not None:
        rec.update(tolerance=tolerance, error_estimate=None, reintegration_error=None, history=[])
    rec.update(tf=None, last_iterate_tf=None, objective=None, success=False, status=status, ipopt_status=None,
               iterations=None, solve_time_s=None, build_time_s=None, max_defect=None,
               final_attitude_error_deg=None, eigenaxis_tf=problem.reference.eigenaxis_tf,
               reference_tf=problem.reference.tf, tf_error=None, refined=False)
    return jsonable(rec)


def _print_summary(rec) -> None:
    print(f"slew {rec['problem']}: {mesh_text(rec)} attitude={rec.get('attitude')}")
    print_history(rec)
    if not rec["success"]:
        ipopt = rec.get("ipopt_status")
        if ipopt is not None and ipopt == rec.get("status"):   # IPOPT's failure
            print(f"  FAILED    : IPOPT status {rec.get('status')!r} after {rec.get('iterations')} iterations "
                  f"({rec.get('solve_time_s') or float('nan'):.2f} s); no solution reported")
        else:  # the refinement's account (tolerance not reached), or a solver error
            print(f"  FAILED    : {rec['status']}; no solution reported")
            if rec.get("last_iterate_tf") is not None:
                print(f"  best pass : t_f {rec['last_iterate_tf']:.10f}, IPOPT {ipopt}")
        return
    digits = 6 if rec.get("tolerance") is None else 10  # a refined t_f is accurate to its tolerance
    line = f"  t_f       : {rec['tf']:.{digits}f}"
    if rec.get("reference_tf") is not None:
        line += f"  (reference {rec['reference_tf']:.4f}, error {rec['tf_error']:+.2e})"
    elif rec.get("eigenaxis_tf") is not None:
        line += f"  (closed-form eigenaxis guess: {rec['eigenaxis_tf']:.4f})"
    print(line)
    print(f"  status    : {rec.get('status')}, {rec.get('iterations')} iterations, "
          f"{rec.get('solve_time_s', float('nan')):.2f} s")
    print(f"  verify    : max re-integration defect {rec['max_defect']:.2e}, "
          f"final attitude error {rec['final_attitude_error_deg']:.2e} deg")


# ----------------------------------------------------------------------------- plot
def plot_slew(problem, sol, path) -> None:
    """PNG with attitude (quaternion), rates, torques and switching functions.

    Parameters
    ----------
    problem : Problem
    sol : spectraltraj.ocp.Solution
    path : str
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from problems.slew import switching_functions
    from spectraltraj.kinematics import matrix_to_quat

    t = np.linspace(float(sol.t[0]), float(sol.t[-1]), 400)
    dense = sol(t)
    q = np.asarray(matrix_to_quat(np.asarray(dense["R"])))
    from problems.slew import slew_data

    umax = slew_data(problem).umax
    fig, ax = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
    ax[0].plot(t, q)
    ax[0].set_ylabel("quaternion")
    ax[0].legend(["q0", "q1", "q2", "q3"], ncol=4, fontsize=8)
    w = np.asarray(dense["x"])[:, problem.state_slice("w")]
    ax[1].plot(t, w)
    ax[1].set_ylabel("rate [rad/s]")
    ax[2].step(sol.t, np.asarray(sol.u) / umax, where="mid")
    ax[2].set_ylabel("u / umax")
    lam = _costates_w(problem, sol)
    if lam is not None:
        sig = switching_functions(problem, lam)
        ax[3].plot(sol.t, sig / np.maximum(np.abs(sig).max(axis=0), 1e-300))
        ax[3].axhline(0.0, color="k", lw=0.5)
        ax[3].set_ylabel("switching fn (scaled)")
    else:
        ax[3].text(0.5, 0.5, "costates not available", ha="center", transform=ax[3].transAxes)
    ax[3].set_xlabel("t [s]")
    for a, name in zip(ax[:3], ("", "w", "u")):
        if name:
            a.legend([f"{name}1", f"{name}2", f"{name}3"], ncol=3, fontsize=8)
    fig.suptitle(f"{problem.name}: t_f = {sol.tf:.5f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _costates_w(problem, sol):
    """Costates of the rate state ``w`` at the solution nodes, (n, 3), or None."""
    try:
        lam = sol.costates
    except (AttributeError, NotImplementedError):
        return None
    if lam is None:
        return None
    if isinstance(lam, dict):
        lam = lam.get("x", lam.get("w"))
        if lam is None:
            return None
    lam = np.asarray(lam)
    return lam[:, problem.state_slice("w")] if lam.shape[-1] == problem.nx else None


if __name__ == "__main__":  # pragma: no cover
    from spectraltraj.cli import main
    sys.exit(main(["slew", *sys.argv[1:]]))
