"""Halo families of the Earth-Moon CR3BP: harmonic balance (HB) against shooting-based
continuation, whole family, in the same process (issue 12, item 3).

For each family the HB route is

  spatial Lyapunov family continued in ``jacobi`` with branch-point detection ->
  refined branch point -> branch switch (``switch_at``) -> halo family continued with
  Hill stability at every point and bifurcation detection (``detect=True``),

and the shooting route (plain scipy DOP853, rtol = atol = 1e-13) is

  symmetric Lyapunov shooting + the vertical monodromy block, brentq on trace 2 ->
  pseudo-arclength differential correction of the halo family at the x-z plane crossing ->
  final correction at the target -> the monodromy (state transition matrix over one period)
  of every orbit for its stability indices.

Families: L1 northern from the branch point to C = 3.03 (plain Fourier, 61 points), L2 southern
from the branch point to the 9:2 NRHO (period 1.5111; Sundman-regularised, 101 points).  Every
cache (transcriptions, branch points, shooting families) is cleared before each timed run.

Usage::

    python scripts/bench_halo.py [--quick] [--figure docs/figures/halo_family.png]

Prints a table (times in s, ratio = shooting / HB) and the agreement of the two routes, and
writes the figure: the families in 3-D coloured by their largest stability index, and the
stability indices against the Jacobi constant with the bifurcations marked.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

from problems import cr3bp as c  # noqa: E402
from spectraltraj.periodic import FourierCollocation  # noqa: E402
from spectraltraj.periodic.collocation import clear_cache  # noqa: E402

MU = c.EARTH_MOON_MU
OUT: list = []  # every printed line, for docs/benchmarks.md


def say(text: str, **_) -> None:
    print(text, flush=True)
    OUT.append(text)

CASES = [  # libration, family, parameter, stop, sundman, points
    ("L1", "northern", "jacobi", 3.03, False, 61),
    ("L2", "southern", "period", 1.5111, True, 101),
]


def _clear():
    clear_cache()
    for f in (c._branch_point, c._switch, c._family, c.lyapunov_halo_bifurcation):
        f.cache_clear()


def hb_route(lib, fam, par, stop, sundman, points, steps):
    _clear()
    t0 = time.perf_counter()
    bp = c.halo_branch_point(MU, lib)
    t_bp = time.perf_counter() - t0
    t0 = time.perf_counter()
    c._switch(MU, lib, fam, 61)
    t_switch = time.perf_counter() - t0
    kw = dict(method=FourierCollocation(points=points), sundman=sundman, steps=steps)
    t0 = time.perf_counter()
    c.halo_family(MU, lib, fam, par, stop, stability=None, detect=False, **kw)
    t_cont = time.perf_counter() - t0
    t0 = time.perf_counter()
    br = c.halo_family(MU, lib, fam, par, stop, stability="hill", detect=True, **kw)
    t_stab = time.perf_counter() - t0
    rows = []
    for p in br.points:
        rows.append({"jacobi": p.params["jacobi"], "period": c.physical_period(p),
                     "nu": c.stability_indices(p.floquet), "sol": p})
    return {"bp": bp, "t_bp": t_bp, "t_switch": t_switch, "t_cont": t_cont, "t_stab": t_stab,
            "branch": br, "rows": rows}


def _monodromy(s0, T):
    sol = c._integrate(MU, s0, T, stm=True)
    return sol.y[6:, -1].reshape(6, 6, order="F")


def shooting_route(lib, fam, par, stop, ds):
    _clear()
    t0 = time.perf_counter()
    b = c.lyapunov_halo_bifurcation(MU, lib)
    t_bp = time.perf_counter() - t0
    if par == "jacobi":
        crit = lambda s, T: c.jacobi_constant(s, MU) <= stop
    else:
        crit = lambda s, T: T <= stop
    t0 = time.perf_counter()
    famlist = c.shoot_halo_family(MU, lib, fam, stop=crit, ds=ds)
    # the target between the last two orbits: linear interpolation of the crossing, then correction
    (sa, Ta), (sb, Tb) = famlist[-2], famlist[-1]
    ga, gb = (c.jacobi_constant(sa, MU), c.jacobi_constant(sb, MU)) if par == "jacobi" else (Ta, Tb)
    w = (stop - ga) / (gb - ga)
    s_end, T_end = c.shoot_halo(sa + w * (sb - sa), **{par: stop}, mu=MU)
    orbits = famlist[1:-1] + [(s_end, T_end)]
    t_family = time.perf_counter() - t0
    t0 = time.perf_counter()
    rows = []
    for s0, T in orbits:
        m = np.linalg.eigvals(_monodromy(s0, T))
        rows.append({"jacobi": float(c.jacobi_constant(s0, MU)), "period": T, "nu": c.stability_indices(m, 2),
                     "state": s0})
    t_mono = time.perf_counter() - t0
    return {"bp": b, "t_bp": t_bp, "t_family": t_family, "t_mono": t_mono, "rows": rows}


def nrho_grids():
    """The 9:2 NRHO on plain and regularised grids: closure defect, spectral tail, time."""
    lit = c.nrho_9_2_reference()
    ref, T = c.shoot_halo([lit["x0"], 0, lit["z0"], 0, lit["vy0"], 0], period=lit["period"], mu=MU)
    say("9:2 NRHO (period 1.5111) from the shooting orbit as guess: grid, closure defect (DOP853 re-integration), "
          "spectral tail, |x0 - shooting|, solve time")
    for sundman, M in ((True, 61), (True, 101), (False, 201), (False, 401), (False, 801)):
        clear_cache()
        pr = c.cr3bp_halo(MU, "L2", "southern", period=lit["period"], sundman=sundman)
        g = c.orbit_guess(ref, T, mu=MU, sundman=sundman)
        t0 = time.perf_counter()
        sol = FourierCollocation(points=M).solve(pr, guess=g)
        dt = time.perf_counter() - t0
        dx = float(np.max(np.abs(sol.x[0][[0, 2, 4]] - ref[[0, 2, 4]])))
        say(f"  {'Sundman' if sundman else 'plain':<8} M = {M:>4d}: defect {sol.defect:.1e}, tail "
              f"{sol.spectral_tail:.1e}, |dx0| {dx:.1e}, {dt:.2f} s, success {sol.success}", flush=True)


def figure(results, path):
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors
    fig = plt.figure(figsize=(15, 5.2))
    norm = colors.LogNorm(vmin=1.0, vmax=2e3)
    cmap = matplotlib.colormaps["viridis"]
    for k, (case, hb, sh) in enumerate(results):
        lib, fam = case[0], case[1]
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        for row in hb["rows"][::max(1, len(hb["rows"]) // 18)] + [hb["rows"][-1]]:
            sol = row["sol"]
            tt = np.linspace(0, sol.period, 600)
            X = sol(tt)
            nu = max(1.0, float(np.max(np.abs(row["nu"]))))
            ax.plot(X[:, 0], X[:, 1], X[:, 2], color=cmap(norm(nu)), lw=0.9)
        ax.scatter([1 - MU], [0], [0], color="0.4", s=25)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.set_title(f"{lib} {fam} halo family (HB)")
        fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.6, pad=0.1,
                     label="largest |stability index|")
    ax = fig.add_subplot(1, 3, 3)
    for k, (case, hb, sh) in enumerate(results):
        lib, fam = case[0], case[1]
        C = np.array([r["jacobi"] for r in hb["rows"]])
        nu = np.array([r["nu"] for r in hb["rows"]])
        for j in range(nu.shape[1]):
            ax.plot(C, nu[:, j], "-", color=f"C{k}", lw=1.2, label=f"{lib} {fam}: HB (Hill)" if j == 0 else None)
        Cs = np.array([r["jacobi"] for r in sh["rows"]])
        nus = np.array([r["nu"] for r in sh["rows"]])
        ax.plot(np.repeat(Cs, nus.shape[1]), nus.ravel(), ".", color=f"C{k}", ms=3,
                label=f"{lib} {fam}: shooting (monodromy)")
        ax.plot([hb["bp"].value], [1.0], "k*", ms=10, label="Lyapunov -> halo branch point" if k == 0 else None)
        for b in hb["branch"].bifurcations:
            ax.plot([b.solution.params["jacobi"]], [1.0 if b.type != "period-doubling" else -1.0],
                    "rv" if b.type == "period-doubling" else "ks", ms=7,
                    label=f"{b.type} ({lib})")
    ax.axhline(1, color="0.6", lw=0.6)
    ax.axhline(-1, color="0.6", lw=0.6)
    ax.set_yscale("symlog", linthresh=2)
    ax.set_xlabel("Jacobi constant C")
    ax.set_ylabel("stability indices (lambda + 1/lambda)/2")
    ax.set_title("stability along the halo families")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    try:  # 256-colour PNG: the README keeps its figures under 200 kB (Pillow comes with matplotlib)
        from PIL import Image
        Image.open(path).convert("RGB").quantize(colors=256).save(path, optimize=True)
    except ImportError:  # pragma: no cover
        pass


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarser steps (smoke run)")
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "halo_family.png"))
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args(argv)
    steps = 8 if args.quick else 20
    ds = 0.03 if args.quick else 0.01
    results = []
    hdr = (f"{'family':<12} {'route':<9} {'branch pt':>9} {'switch':>7} {'family':>7} {'+stab.':>7} "
           f"{'total':>7} {'total+stab.':>11} {'orbits':>6}")
    say("times in s; 'family': continuation of the halo family (shooting: + final correction), '+stab.': "
          "family with stability at every orbit (HB: Hill + bifurcation detection; shooting: monodromy)")
    say(hdr)
    for case in CASES:
        lib, fam, par, stop, sundman, points = case
        hb = hb_route(lib, fam, par, stop, sundman, points, steps)
        sh = shooting_route(lib, fam, par, stop, ds)
        results.append((case, hb, sh))
        name = f"{lib} {fam[0].upper()}"
        nh, ns = len(hb["rows"]), len(sh["rows"])
        h_tot = hb["t_bp"] + hb["t_switch"] + hb["t_cont"]
        h_stab = hb["t_bp"] + hb["t_switch"] + hb["t_stab"]
        s_tot = sh["t_bp"] + sh["t_family"]
        s_stab = s_tot + sh["t_mono"]
        lines = [
            f"{name:<12} {'HB':<9} {hb['t_bp']:>9.2f} {hb['t_switch']:>7.2f} {hb['t_cont']:>7.2f} "
            f"{hb['t_stab']:>7.2f} {h_tot:>7.2f} {h_stab:>11.2f} {nh:>6d}",
            f"{'':<12} {'shooting':<9} {sh['t_bp']:>9.2f} {'-':>7} {sh['t_family']:>7.2f} "
            f"{sh['t_family'] + sh['t_mono']:>7.2f} {s_tot:>7.2f} {s_stab:>11.2f} {ns:>6d}",
            f"{'':<12} {'ratio':<9} {sh['t_bp'] / hb['t_bp']:>9.2f} {'':>7} "
            f"{sh['t_family'] / (hb['t_switch'] + hb['t_cont']):>7.2f} "
            f"{(sh['t_family'] + sh['t_mono']) / (hb['t_switch'] + hb['t_stab']):>7.2f} {s_tot / h_tot:>7.2f} "
            f"{s_stab / h_stab:>11.2f}",
        ]
        end_hb = hb["rows"][-1]["sol"]
        end_sh = sh["rows"][-1]["state"]
        dx = float(np.max(np.abs(end_hb.x[0][[0, 2, 4]] - end_sh[[0, 2, 4]])))
        lines.append(f"  {lib} {fam}, grid {points}{' (Sundman)' if sundman else ''}: C_bp HB "
                     f"{hb['bp'].value:.13f} / shooting {sh['bp']['jacobi']:.13f} "
                     f"(|d| = {abs(hb['bp'].value - sh['bp']['jacobi']):.1e})")
        lines.append(f"  end {par} = {stop}: HB (x0, z0, vy0) = {np.array2string(end_hb.x[0][[0, 2, 4]], precision=10)}"
                     f", |HB - shooting| = {dx:.1e}, period {c.physical_period(end_hb):.10f}, "
                     f"C = {end_hb.params['jacobi']:.10f}; stability indices HB "
                     f"{np.array2string(hb['rows'][-1]['nu'], precision=6)} / shooting "
                     f"{np.array2string(sh['rows'][-1]['nu'], precision=6)}")
        bifs = ", ".join(f"{b.type} at {b.parameter} = {b.value:.10f} (C = {b.solution.params['jacobi']:.10f})"
                         for b in hb["branch"].bifurcations)
        lines.append(f"  bifurcations on the HB halo branch: {bifs or 'none'}")
        say("\n".join(lines))
    nrho_grids()
    figure(results, args.figure)
    print(f"figure: {args.figure}")
    load = os.getloadavg()[0]
    text = ("```\n" + "\n".join(OUT) + "\n```\n\nCommand: `MPLBACKEND=Agg python scripts/bench_halo.py` "
            f"(also run by `scripts/bench_periodic.py`); 1-minute load average at the end {load:.1f} on 2 cores.  "
            "Figure: `docs/figures/halo_family.png`.")
    if not args.no_write:
        sys.path.insert(0, str(ROOT / "scripts"))
        from _benchdoc import write_section
        write_section("halo", "## halo families: harmonic balance vs shooting continuation (issue 12)\n\n" + text)
    return text


if __name__ == "__main__":
    main()
