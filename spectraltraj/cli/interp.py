"""``spectraltraj interp``: the paper's interpolation examples (§7) from the command line."""
from __future__ import annotations

import json
import sys

from spectraltraj.cli import UsageError, check_output

MEASURES = ("E_R", "E_omega", "E_r", "E_v")


def register(subparsers):
    from problems.paper_cases import BASES, CASES, QUATERNION_MODES
    from spectraltraj.interpolation import SCHEMES
    p = subparsers.add_parser(
        "interp", help="interpolate the paper's rotation / motion examples and print the errors",
        description="Interpolate one of the seed paper's examples (§7) for several N and print "
                    "the error measures E_R, E_omega (eq. 67), E_r, E_v (eq. 68) with the "
                    "algebraic rate -dlogE/dlogN fitted by least squares over the given N.")
    p.add_argument("--case", required=True, choices=list(CASES), metavar="CASE",
                   help="one of: " + ", ".join(CASES))
    p.add_argument("--basis", required=True, choices=list(BASES), metavar="BASIS",
                   help="one of: " + ", ".join(BASES))
    p.add_argument("--scheme", required=True, choices=list(SCHEMES), metavar="SCHEME",
                   help="one of: " + ", ".join(SCHEMES))
    p.add_argument("--nodes", default=None,
                   help="comma-separated N (basis size), default: the paper's list for the case")
    p.add_argument("--quadrature", choices=["paper", "uniform"], default=None,
                   help="error quadrature: 'paper' (Chebyshev-weighted rule as printed, default "
                        "for the helix) or 'uniform' (true RMS, default for periodic cases)")
    p.add_argument("--quaternion-mode", choices=list(QUATERNION_MODES), default=None,
                   help="quaternion metric on a periodic case: double period (default), "
                        "continuous signs on T, or Klumpp-Shepperd signs on T")
    p.add_argument("--family", default=None, help="vector metric family: sine or tangent")
    p.add_argument("--m", type=int, default=None, help="vector metric parameter m")
    p.add_argument("--json", default=None, metavar="PATH", help="write the results as JSON")
    p.add_argument("--plot", default=None, metavar="PATH", help="write a log-log PNG plot")
    p.set_defaults(func=main)
    return p


def _parse_nodes(text, default):
    if text is None:
        return list(default)
    try:
        Ns = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise UsageError(f"--nodes must be comma-separated integers, got {text!r}") from None
    if not Ns or any(n < 1 for n in Ns):
        raise UsageError(f"--nodes must be positive integers, got {text!r}")
    return Ns


def main(args) -> int:
    from problems.paper_cases import fitted_rate, get_case, run
    from spectraltraj.interpolation import InterpolationError
    case = get_case(args.case)
    Ns = _parse_nodes(args.nodes, case.default_nodes)
    check_output(args.json, "--json")
    check_output(args.plot, "--plot", figure=True)
    opts = {}
    if args.scheme != "vector" and (args.family is not None or args.m is not None):
        raise UsageError(f"--family and --m apply to --scheme vector only, got --scheme {args.scheme}")
    if args.scheme == "vector":
        if args.family is not None:
            opts["family"] = args.family
        if args.m is not None:
            opts["m"] = args.m
    results, failed = [], False
    for N in Ns:
        row = {"nodes": N}
        try:
            row.update(run(case, args.basis, args.scheme, N, quadrature=args.quadrature,
                           quaternion_mode=args.quaternion_mode, **opts))
        except InterpolationError as exc:
            failed = True
            row.update({k: None for k in MEASURES})
            row["error"] = str(exc)
        except ValueError as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise UsageError(f"{args.case}/{args.basis}/{args.scheme}, N = {N}: {msg}") from None
        results.append(row)
    rates = {k: fitted_rate(Ns, [r[k] for r in results]) for k in MEASURES}
    out = {"case": args.case, "basis": args.basis, "scheme": args.scheme, "results": results,
           "rates": rates}
    _print_table(out)
    if args.json is not None:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    if args.plot is not None:
        _plot(out, args.plot)
    return 1 if failed else 0


def _fmt(x):
    return "       -" if x is None else f"{x:8.2e}"


def _print_table(out):
    print(f"case {out['case']}, basis {out['basis']}, scheme {out['scheme']}")
    print(f"{'N':>5}  " + "  ".join(f"{k:>8}" for k in MEASURES))
    for r in out["results"]:
        print(f"{r['nodes']:>5}  " + "  ".join(_fmt(r[k]) for k in MEASURES))
        if "error" in r:
            print(f"       failed: {r['error']}")
    rt = out["rates"]
    print(f"{'rate':>5}  " + "  ".join("       -" if rt[k] is None else f"{rt[k]:8.2f}"
                                        for k in MEASURES))
    sys.stdout.flush()


def _plot(out, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=90)
    Ns = [r["nodes"] for r in out["results"]]
    for k, style in zip(MEASURES, ["-o", "--o", "-.s", ":s"]):
        E = [r[k] for r in out["results"]]
        if all(e is None for e in E):
            continue
        ax.loglog(Ns, [float("nan") if e is None else e for e in E], style, label=k, ms=4)
    ax.set_xlabel("N")
    ax.set_ylabel("error")
    ax.set_title(f"{out['case']} / {out['basis']} / {out['scheme']}", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
