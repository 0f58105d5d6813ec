"""Automatic NLP scaling (``solve(..., scaling=...)``) against the unscaled NLP, in the same process.

Usage::

    MPLBACKEND=Agg python scripts/bench_scaling.py [--starts 36] [--variants unscaled,default,scaled]
                                                   [--problems betts,bw] [--forms lagrange,birkhoff]

For each problem (the Betts slew J = diag(5621, 4547, 2364), 150 deg about x, |u_i| <= 50,
and Bilimoria-Wie) and form (Lagrange / Birkhoff, LGL 4 x 12), the problem is solved from
``--starts`` perturbed eigenaxis guesses (start k: perturbation (0.05, 0.1, 0.2)[k % 3] rad,
seed k) with every variant of the scaling, and from the library's default guess
(``eigenaxis_guess(problem)``) on LGL and CGL.  "best" counts the runs of a row that end
within 1e-6 relative of the smallest t_f any run of that row reached (the best local optimum
of the grid) with ``Solve_Succeeded``; iterations are medians over all starts.

Variants: ``unscaled`` (``scaling=False``), ``default`` (``scaling="auto"``, the library's
default: unscaled on well-scaled problems), ``scaled`` (``scaling=True``), and dicts of
:class:`~spectraltraj.ocp.scaling.NLPScaling` options given as ``name=key:value;key:value``
(e.g. ``grad1=objective:1.0``: the objective scaled to a unit gradient, ``sf1=objective:0``:
not scaled).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np  # noqa: E402

from problems.slew import bilimoria_wie, eigenaxis_guess, rest_to_rest  # noqa: E402
from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve  # noqa: E402

PERTURBATIONS = (0.05, 0.1, 0.2)


def betts():
    return rest_to_rest(inertia=(5621, 4547, 2364), axis=(1, 0, 0), angle=np.deg2rad(150), umax=50.0)


PROBLEMS = {"betts": ("Betts", betts), "bw": ("Bilimoria-Wie", bilimoria_wie)}
FORMS = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS}


def parse_variant(text):
    if text == "unscaled":
        return text, False
    if text == "default":
        return text, "auto"
    if text == "scaled":
        return text, True
    name, _, spec = text.partition("=")
    opts = {}
    for item in filter(None, spec.split(";")):
        k, _, v = item.partition(":")
        try:
            opts[k] = float(v) if "." in v or "e" in v else bool(int(v))
        except ValueError:
            opts[k] = v
    return name, opts


def run(problem, tr, guess, scaling):
    t = time.perf_counter()
    sol = solve(problem, tr, guess=guess, scaling=scaling)
    return dict(tf=float(sol.tf), status=sol.status, it=int(sol.iterations), wall=time.perf_counter() - t)


def best_of(runs):
    tfs = [r["tf"] for r in runs if r["status"] == "Solve_Succeeded"]
    return min(tfs) if tfs else np.nan


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=36)
    ap.add_argument("--variants", default="unscaled,default,scaled,grad1=objective:1.0")
    ap.add_argument("--problems", default="betts,bw")
    ap.add_argument("--forms", default="lagrange,birkhoff")
    ap.add_argument("--no-default-guess", action="store_true")
    ap.add_argument("--no-starts", action="store_true")
    args = ap.parse_args(argv)
    variants = [parse_variant(v) for v in args.variants.split(",")]
    print(f"variants: {variants}", flush=True)
    for key in args.problems.split(","):
        label, make = PROBLEMS[key]
        p = make()
        for form in args.forms.split(","):
            Tr = FORMS[form]
            if not args.no_default_guess:
                for grid in ("lgl", "cgl"):
                    tr = Tr(grid=grid, nodes=12, segments=4)
                    cells = []
                    for name, sc in variants:
                        r = run(p, tr, eigenaxis_guess(p), sc)
                        cells.append(f"{name}: t_f {r['tf']:.6f} {r['status']} {r['it']} it {r['wall']:.1f} s")
                    print(f"default guess  {label:13s} {form:8s} {grid} 4 x 12 | " + " | ".join(cells), flush=True)
            if args.no_starts:
                continue
            tr = Tr(grid="lgl", nodes=12, segments=4)
            runs = {name: [] for name, _ in variants}
            for k in range(args.starts):
                g = eigenaxis_guess(p, perturbation=PERTURBATIONS[k % 3], seed=k)
                for name, sc in variants:     # alternating: same process, same load
                    runs[name].append(run(p, tr, g, sc))
            best = min(best_of(r) for r in runs.values())
            cells = []
            for name, _ in variants:
                rs = runs[name]
                nb = sum(r["status"] == "Solve_Succeeded" and abs(r["tf"] - best) <= 1e-6 * best for r in rs)
                ok = sum(r["status"] == "Solve_Succeeded" for r in rs)
                others = sorted({round(r["tf"], 3) for r in rs if abs(r["tf"] - best) > 1e-6 * best})
                cells.append(f"{name}: best {nb}/{len(rs)} succeeded {ok} median it "
                             f"{np.median([r['it'] for r in rs]):.1f} wall {sum(r['wall'] for r in rs):.0f} s "
                             f"others {others}")
            print(f"starts {args.starts:3d}     {label:13s} {form:8s} lgl 4 x 12 best t_f {best:.6f} | "
                  + " | ".join(cells), flush=True)


if __name__ == "__main__":
    main()
