"""Reproduce the numerical examples of the seed paper (§7): figures (PNG) and one JSON table.

Usage::

    MPLBACKEND=Agg python scripts/reproduce_paper.py [--out docs/figures] [--quick]
    python scripts/reproduce_paper.py --tables          # markdown tables from the JSON
    python scripts/reproduce_paper.py --figures-only    # redraw the PNGs from the JSON

Writes ``paper_results.json`` (every run: case, basis, scheme, N, the four error measures,
failures with their message) and the figures ``fig04_05_helix_chebyshev.png``,
``fig06_07_helix_bspline.png``, ``fig08_10_periodic_quaternion.png``,
``fig11_periodic_rotation.png``, ``fig12_13_periodic_motion_fourier.png``,
``fig14_15_periodic_motion_bspline.png``.  Rates are least-squares slopes of log E against
log N over stated ranges (see ``docs/paper.md``).  Nothing here is tuned to the paper.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from problems.paper_cases import fitted_rate, get_case, make_case_basis, run  # noqa: E402
from spectraltraj.interpolation import InterpolationError, interpolate  # noqa: E402
from spectraltraj.interpolation._common import node_quaternions  # noqa: E402

MEASURES = ("E_R", "E_omega", "E_r", "E_v")
PAPER_N = (8, 16, 32, 64, 128)
PERIODIC_N = (4, 8, 16, 32, 64, 128)

#: (figure key, case, basis, schemes, N list, extra)
STUDIES = [
    ("helix_chebyshev", "helix", "chebyshev", ["matrix", "quaternion", "velocity", "geodesic"],
     PAPER_N),
    ("helix_bspline", "helix", "bspline", ["matrix", "quaternion", "velocity", "vector",
                                            "geodesic"], PAPER_N + (256,)),
    ("periodic_rotation_fourier", "periodic-rotation", "fourier",
     ["matrix", "quaternion", "quaternion:continuous", "quaternion:extracted", "velocity"],
     PERIODIC_N),
    ("periodic_motion_fourier", "periodic-motion", "fourier", ["matrix", "velocity"], PERIODIC_N),
    ("periodic_motion_bspline", "periodic-motion", "bspline", ["matrix", "velocity"],
     PERIODIC_N + (256,)),
]


def run_study(case_name, kind, scheme_spec, Ns, log):
    case = get_case(case_name)
    scheme, _, mode = scheme_spec.partition(":")
    rows = []
    for N in Ns:
        t0 = time.perf_counter()
        row = {"nodes": N}
        try:
            row.update(run(case, kind, scheme, N, quaternion_mode=mode or None))
        except InterpolationError as exc:
            row.update({k: None for k in MEASURES})
            row["error"] = str(exc)
        row["seconds"] = round(time.perf_counter() - t0, 3)
        rows.append(row)
        log(f"  {case_name:18s} {kind:9s} {scheme_spec:22s} N={N:4d} "
            + " ".join("-" if row[k] is None else f"{row[k]:.2e}" for k in MEASURES)
            + (" FAILED" if "error" in row else ""))
    return rows


def rates(rows, lo=None, hi=None):
    sel = [r for r in rows if (lo is None or r["nodes"] >= lo) and (hi is None or r["nodes"] <= hi)]
    Ns = [r["nodes"] for r in sel]
    return {k: fitted_rate(Ns, [r[k] for r in sel]) for k in MEASURES}


# ------------------------------------------------------------------------------------ figures
def _plot_pair(plt, study, schemes, path, title, pairs=(("E_R", "E_omega"), ("E_r", "E_v"))):
    markers = {"matrix": "o", "quaternion": "s", "velocity": "x", "vector": "^", "geodesic": "v",
               "quaternion:continuous": "+", "quaternion:extracted": "*"}
    ncol = len(pairs)
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol if ncol > 1 else 6.0, 3.6), dpi=80,
                             squeeze=False)
    for ax, pair in zip(axes[0], pairs):
        for sch in schemes:
            rows = study[sch]
            Ns = [r["nodes"] for r in rows]
            for k, ls in zip(pair, ("-.", "--")):
                E = [np.nan if r[k] is None else r[k] for r in rows]
                if np.all(np.isnan(E)):
                    continue
                ax.loglog(Ns, E, ls, marker=markers.get(sch, "."), ms=4, lw=1,
                          label=f"{sch} {k}")
        ax.set_xlabel("N")
        ax.set_ylabel(" / ".join(pair))
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=6)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _plot_periodic_quaternion(plt, path, M=63):
    """Figs. 8-10: quaternion component and v3 interpolated with M points on T (both sign
    choices) and on 2T, against the exact field."""
    case = get_case("periodic-rotation")
    T = case.T
    t = np.linspace(0, T, 1200)
    Qe = node_quaternions(case.rotation(t), "extracted")
    Qc = node_quaternions(case.rotation(t), "continuous")
    fig, axes = plt.subplots(1, 3, figsize=(12.5, 3.3), dpi=80)
    ax = axes[0]
    for j, lab in ((1, "e1"), (3, "e3")):
        ax.plot(case.Omega * t / np.pi, Qe[:, j], "-", lw=1, label=f"{lab} Shepperd")
        ax.plot(case.Omega * t / np.pi, Qc[:, j], "--", lw=1, label=f"{lab} continuous")
    ax.set_xlabel("φ / π")
    ax.set_title("Fig. 8: extracted quaternion components", fontsize=8)
    ax.legend(fontsize=6)
    for label, factor, signs in (("T, continuous (non-periodic)", 1, "continuous"),
                                 ("T, Shepperd (discontinuous)", 1, "extracted"),
                                 ("2T, continuous", 2, "continuous")):
        b = make_case_basis(case, "fourier", M if factor == 1 else 2 * M, factor)
        f = interpolate(b, case.rotation(b.nodes), "quaternion", quaternion_signs=signs)
        # the interpolated quaternion itself, eq. 44 (its sign is what the figure is about)
        g = b.interpolation_matrix(t) @ node_quaternions(case.rotation(b.nodes), signs)
        q = g / np.linalg.norm(g, axis=1, keepdims=True)
        axes[1].plot(case.Omega * t / np.pi, q[:, 3], lw=1, label=label)
        axes[2].plot(case.Omega * t / np.pi, f.angular_velocity(t)[:, 2], lw=1, label=label)
    ex_q = Qc
    axes[1].plot(case.Omega * t / np.pi, ex_q[:, 3], "k:", lw=1.5, label="exact (continuous)")
    axes[1].plot(case.Omega * t / np.pi, Qe[:, 3], color="0.5", ls=":", lw=1,
                 label="exact (Shepperd)")
    axes[2].plot(case.Omega * t / np.pi, case.angular_velocity(t)[:, 2], "k:", lw=1.5,
                 label="exact")
    axes[1].set_title(f"Fig. 9: interpolated e3 ({M} points per period)", fontsize=8)
    axes[2].set_title("Fig. 10: interpolated ω3", fontsize=8)
    axes[2].set_ylim(-10, 40)
    for ax in axes[1:]:
        ax.set_xlabel("φ / π")
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown_tables(table):
    """Markdown tables (errors and fitted rates) of a ``paper_results.json`` table."""
    fmt = lambda x: "—" if x is None else f"{x:.2e}"  # noqa: E731
    rfmt = lambda x: "—" if x is None else f"{x:.2f}"  # noqa: E731
    lines = []
    for key, st in table["studies"].items():
        lines += [f"#### {st['case']}, {st['basis']}", "",
                  "| scheme | N | E_R | E_ω | E_r | E_v |", "|---|---|---|---|---|---|"]
        for sch, ent in st["schemes"].items():
            for r in ent["results"]:
                note = " (failed)" if "error" in r else ""
                lines.append(f"| {sch}{note} | {r['nodes']} | " + " | ".join(fmt(r[k]) for k in MEASURES)
                             + " |")
        if st["basis"] != "bspline":   # algebraic rates mean nothing for geometric decay
            lines.append("")
            continue
        lines += ["", "| scheme | rate fit over N | E_R | E_ω | E_r | E_v |",
                  "|---|---|---|---|---|---|"]
        for sch, ent in st["schemes"].items():
            for rng, rt in ent["rates"].items():
                if all(v is None for v in rt.values()):
                    continue
                lines.append(f"| {sch} | {rng} | " + " | ".join(rfmt(rt[k]) for k in MEASURES)
                             + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--quick", action="store_true", help="N up to 32 only (smoke run)")
    ap.add_argument("--tables", action="store_true",
                    help="only print markdown tables of an existing paper_results.json")
    ap.add_argument("--figures-only", action="store_true",
                    help="only redraw the figures from an existing paper_results.json")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    if args.tables:
        print(markdown_tables(json.loads((out / "paper_results.json").read_text())))
        return
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if args.figures_only:
        table = json.loads((out / "paper_results.json").read_text())
    else:
        table = compute(args.quick)
        (out / "paper_results.json").write_text(json.dumps(table, indent=1))
    draw(plt, table, out)
    print(f"wrote {out}/paper_results.json and 6 figures")


def compute(quick):
    t0 = time.perf_counter()
    table = {"command": "MPLBACKEND=Agg python scripts/reproduce_paper.py"
                        + (" --quick" if quick else ""),
             "quadrature": {"helix": "paper (Chebyshev-weighted CGL rule of eq. 80, as printed)",
                            "periodic": "uniform (periodic trapezoid, eq. 85)"},
             "studies": {}}
    for key, case, kind, schemes, Ns in STUDIES:
        if quick:
            Ns = tuple(n for n in Ns if n <= 32)
        entry = {"case": case, "basis": kind, "schemes": {}}
        for sch in schemes:
            rows = run_study(case, kind, sch, Ns, print)
            ranges = {"all": rates(rows), "16-64": rates(rows, 16, 64),
                      "64-128": rates(rows, 64, 128), "128-256": rates(rows, 128, 256)}
            entry["schemes"][sch] = {"results": rows, "rates": ranges}
        table["studies"][key] = entry
    table["seconds"] = round(time.perf_counter() - t0, 1)
    return table


def draw(plt, table, out):
    data = {key: {sch: ent["results"] for sch, ent in st["schemes"].items()}
            for key, st in table["studies"].items()}
    _plot_pair(plt, data["helix_chebyshev"], ["matrix", "quaternion", "velocity"],
               out / "fig04_05_helix_chebyshev.png", "Helix, Chebyshev (paper Figs. 4-5)")
    _plot_pair(plt, data["helix_bspline"], ["matrix", "quaternion", "velocity", "vector",
                                            "geodesic"],
               out / "fig06_07_helix_bspline.png", "Helix, cubic B-spline (paper Figs. 6-7)")
    _plot_pair(plt, data["periodic_rotation_fourier"],
               ["matrix", "quaternion", "quaternion:continuous", "quaternion:extracted",
                "velocity"], out / "fig11_periodic_rotation.png",
               "Periodic rotation, Fourier (Fig. 11; quaternion = double period)",
               pairs=(("E_R", "E_omega"),))
    _plot_pair(plt, data["periodic_motion_fourier"], ["matrix", "velocity"],
               out / "fig12_13_periodic_motion_fourier.png",
               "Periodic motion, Fourier (paper Figs. 12-13)")
    _plot_pair(plt, data["periodic_motion_bspline"], ["matrix", "velocity"],
               out / "fig14_15_periodic_motion_bspline.png",
               "Periodic motion, periodic cubic B-spline (paper Figs. 14-15)")
    _plot_periodic_quaternion(plt, out / "fig08_10_periodic_quaternion.png")


if __name__ == "__main__":
    main()
