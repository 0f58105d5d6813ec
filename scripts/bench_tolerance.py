"""Benchmark: time to reach |t_f - t_f*| <= 1e-4, 1e-6, 1e-8 -- `solve(tolerance=)` vs fixed grids vs rockit.

Issue 11, "Benchmark (not a test)".  One process, two minimum-time problems with a known t_f*:

* Bilimoria-Wie (bang-bang, 5 switches): t_f* = problems.slew.BILIMORIA_WIE_TF_STAR (switch-time
  shooting, 3.2430832775), the perturbed eigenaxis guess everywhere;
* the brachistochrone (smooth, closed-form t_f*; its control is singular at t = 0 where v = 0),
  the same simple guess everywhere (straight line, v = sqrt(2 g y), theta = 1, t_f = 1.2 t_f*).

Methods:

(a) spectraltraj ``solve(..., tolerance=eps)`` with eps = the target, from a few start meshes;
(b) every fixed transcription with its grid doubled until every target is met or a cap is hit:
    LagrangePS / BirkhoffPS lgl and lgr (+ Lagrange lg) -- on Bilimoria-Wie segments doubled at
    degree 8 (h), on the brachistochrone the degree doubled on one segment (p) --, Trapezoidal,
    HermiteSimpson, MultipleShooting rk4 and cvodes with K doubled;
(c) rockit (``rockit-meco``, the ``bench`` extra) DirectCollocation (Radau, degree 4) and
    MultipleShooting (RK4, one step per interval) with N doubled, the problems written here from
    rockit's documented API; skipped with a note when rockit is not importable.

A fixed-grid series is charged the cumulative wall time of its doubling sequence up to the first
run within the target (a user doubling N until it gets there); every run is cold-started from the
same guess.  Ratios are against the best rockit series at 1e-6 of the same problem, in this process.
Then the build/solve scaling table: BirkhoffPS lgl, 24 nodes per segment, 4 / 40 / 400 segments
(~1e2, 1e3, 1e4 nodes) on Bilimoria-Wie.  Writes section "tolerance" of docs/benchmarks.md and
docs/figures/bench_tolerance.png.

    /work/venv/bin/python scripts/bench_tolerance.py --json /tmp/bench_tolerance.json  # full, ~15 min
    /work/venv/bin/python scripts/bench_tolerance.py --quick    # smoke run (~4 min), writes no doc
    /work/venv/bin/python scripts/bench_tolerance.py --report /tmp/bench_tolerance.json  # re-render only
    /work/venv/bin/python scripts/bench_tolerance.py --scaling-only --baseline-root /work/main  # ~8 min

``--scaling-only`` measures only the build/solve scaling table, each row in a fresh process, and with
``--baseline-root`` the same rows of another checkout (e.g. the code before a change), alternating
row by row on the same (loaded) machine; it rewrites only that table's subsection of the section.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time

import casadi as ca
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)   # this checkout's spectraltraj and problems, before any installed copy
sys.path.insert(0, HERE)
from _benchdoc import write_section  # noqa: E402

from problems.slew import BILIMORIA_WIE_TF_STAR, bilimoria_wie, eigenaxis_guess, slew_data  # noqa: E402
from problems.smooth import G, brachistochrone, brachistochrone_time  # noqa: E402
from spectraltraj.kinematics import matrix_to_quat  # noqa: E402
from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve  # noqa: E402
from spectraltraj.ocp.transcription import HermiteSimpson, MultipleShooting, Trapezoidal  # noqa: E402
from spectraltraj.ocp.solve import DEFAULT_IPOPT_OPTIONS  # noqa: E402

TARGETS = (1e-4, 1e-6, 1e-8)
BASE_TARGET = 1e-6
SPEED_TARGET = 10.0     # issue 11: >= 10x faster than the best rockit run at 1e-6

try:
    import rockit
except ImportError as exc:  # benchmark-only dependency (pip install -e .[bench])
    rockit = None
    ROCKIT_ERROR = f"{type(exc).__name__}: {exc}"
else:
    ROCKIT_ERROR = None


# ----------------------------------------------------------------------------- problems
class BrachGuess:
    """Straight line to the end point, v = sqrt(2 g y) (energy), theta = 1, over the problem's tf guess."""

    def __init__(self, problem, xf=1.0, yf=0.4):
        self.T, self.xf, self.yf = float(problem.tf_guess), xf, yf

    def __call__(self, t):
        s = min(max(float(t) / self.T, 0.0), 1.0)
        y = self.yf * s
        return {"x": np.array([self.xf * s, y, math.sqrt(2 * G * y)]), "u": np.array([1.0])}


def _problems():
    bw = bilimoria_wie()
    br = brachistochrone()
    return {
        "bw": dict(name="Bilimoria–Wie", build=bilimoria_wie, guess=lambda pr: eigenaxis_guess(pr),
                   tf_star=BILIMORIA_WIE_TF_STAR, tf_guess=float(bw.tf_guess), tf_bounds=bw.tf_bounds),
        "brach": dict(name="brachistochrone", build=brachistochrone, guess=lambda pr: BrachGuess(pr),
                      tf_star=brachistochrone_time(), tf_guess=float(br.tf_guess), tf_bounds=br.tf_bounds),
    }


# ----------------------------------------------------------------------------- rockit versions
def _qmul(a, b):
    """Hamilton product of scalar-first quaternions (CasADi expressions)."""
    return ca.vertcat(a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def _guess_values(ocp, ts, values, N, numeric):
    """A sampled guess (rows: times ``ts``) for rockit: on the N + 1 control-grid points of the guess's
    horizon when ``numeric``, else as piecewise-linear CasADi interpolants of ``ocp.t``."""
    if numeric:
        tk = np.linspace(0.0, ts[-1], N + 1)
        return np.array([np.interp(tk, ts, values[:, i]) for i in range(values.shape[1])])
    t = ca.fmin(ocp.t, ts[-1])
    return ca.vertcat(*[ca.interpolant(f"g{i}", "linear", [ts], np.ascontiguousarray(values[:, i]))(t)
                        for i in range(values.shape[1])])


def rockit_bilimoria_wie(ocp, spec, N, numeric):
    """Bilimoria-Wie in rockit: J = I, |u_i| <= 1, one state vector (quaternion q, rate w), free T,
    180 deg about z.  Like the library's quaternion attitude: no norm constraint, the target imposed
    sign-free as vect(conj(q_f) q(T)) = 0.  Initial guess: the perturbed eigenaxis guess, sampled."""
    pr = bilimoria_wie()
    g = eigenaxis_guess(pr)
    data = slew_data(pr)
    q0 = np.asarray(matrix_to_quat(data.R0), float)
    qf = np.asarray(matrix_to_quat(data.Rf), float)
    J = data.inertia
    umax = data.umax
    ts = np.linspace(0.0, g.T, 801)
    Gs = g(ts)
    q = np.asarray(matrix_to_quat(Gs["R"]), float)
    for k in range(1, len(q)):
        if q[k] @ q[k - 1] < 0:
            q[k] = -q[k]
    X, u = ocp.state(7), ocp.control(3)
    qs, w = X[:4], X[4:]
    Jd, Ji = ca.DM(J), ca.DM(np.linalg.inv(J))
    ocp.set_der(X, ca.vertcat(0.5 * _qmul(qs, ca.vertcat(0, w)), ca.mtimes(Ji, u - ca.cross(w, ca.mtimes(Jd, w)))))
    ocp.subject_to(ca.DM(-umax) <= (u <= ca.DM(umax)))
    ocp.subject_to(ocp.at_t0(X) == ca.DM(np.r_[q0, data.initial_rate]))
    ocp.subject_to(ocp.at_tf(w) == 0)
    qfc = ca.DM([qf[0], -qf[1], -qf[2], -qf[3]])
    ocp.subject_to(ocp.at_tf(_qmul(qfc, qs)[1:]) == 0)
    lo, hi = spec["tf_bounds"]
    ocp.subject_to(lo <= (ocp.T <= hi))
    ocp.set_initial(X, _guess_values(ocp, ts, np.c_[q, Gs["x"]], N, numeric))
    uk = _guess_values(ocp, ts, Gs["u"], N, numeric)
    ocp.set_initial(u, uk[:, :-1] if numeric else uk)
    ocp.add_objective(ocp.T)


def rockit_brachistochrone(ocp, spec, N, numeric, xf=1.0, yf=0.4):
    """The brachistochrone in rockit: one state vector (x, y down, v), control theta in [0, pi], free
    T; the guess of :class:`BrachGuess`."""
    X, th = ocp.state(3), ocp.control()
    ocp.set_der(X, ca.vertcat(X[2] * ca.sin(th), X[2] * ca.cos(th), G * ca.cos(th)))
    ocp.subject_to(0 <= (th <= math.pi))
    ocp.subject_to(X[2] >= 0)
    ocp.subject_to(ocp.at_t0(X) == 0)
    ocp.subject_to(ocp.at_tf(X[:2]) == ca.DM([xf, yf]))
    lo, hi = spec["tf_bounds"]
    ocp.subject_to(lo <= (ocp.T <= hi))
    ts = np.linspace(0.0, spec["tf_guess"], 201)
    s = ts / ts[-1]
    ocp.set_initial(X, _guess_values(ocp, ts, np.c_[xf * s, yf * s, np.sqrt(2 * G * yf * s)], N, numeric))
    ocp.set_initial(th, 1.0)
    ocp.add_objective(ocp.T)


ROCKIT_BUILDERS = {"bw": rockit_bilimoria_wie, "brach": rockit_brachistochrone}


def rockit_run(key, spec, method, N, run_cap):
    """Build and solve one rockit OCP; wall time from Ocp() to the solution (transcription,
    nlpsol construction and IPOPT)."""
    opts = {"expand": True, "print_time": False, "ipopt": dict(DEFAULT_IPOPT_OPTIONS, max_wall_time=float(run_cap))}
    t0 = time.perf_counter()
    ocp = rockit.Ocp(T=rockit.FreeTime(spec["tf_guess"]))
    # guesses: numeric on the control grid for MultipleShooting (rockit's set_initial with expressions
    # of ocp.t evaluates them node by node: 14 of 16 s at N = 128, measured); expressions for
    # DirectCollocation (a numeric state guess raises NameError 'kron' in rockit-meco 0.6.7's
    # DirectCollocation.set_initial)
    ROCKIT_BUILDERS[key](ocp, spec, N, method == "ms")
    ocp.solver("ipopt", opts)
    ocp.method(rockit.DirectCollocation(N=N, degree=4, scheme="radau") if method == "dc"
               else rockit.MultipleShooting(N=N, intg="rk"))
    sol = ocp.solve_limited()
    wall = time.perf_counter() - t0
    st = sol.stats
    tf = float(sol.value(ocp.T))
    try:
        n_var = int(ocp._method.opti.nx)   # rockit keeps its casadi.Opti there
    except Exception:  # noqa: BLE001 - internal attribute of another package
        n_var = None
    return dict(tf=tf, err=tf - spec["tf_star"], success=bool(st["success"]), status=st["return_status"],
                iterations=int(st["iter_count"]), wall=wall, ipopt=None, n_var=n_var, N=int(N))


# ----------------------------------------------------------------------------- spectraltraj runs
def st_run(spec, tr, run_cap, tolerance=None):
    pr = spec["build"]()
    guess = spec["guess"](pr)
    opts = {"max_wall_time": float(run_cap)}
    t0 = time.perf_counter()
    sol = solve(pr, tr, guess=guess, ipopt_options=opts, tolerance=tolerance)
    wall = time.perf_counter() - t0
    r = dict(tf=float(sol.tf), err=float(sol.tf) - spec["tf_star"], success=bool(sol.success), status=sol.status,
             iterations=int(sol.iterations), wall=wall, ipopt=float(sol.solve_time),
             n_var=int(sol.nlp_stats["n_var"]))
    if tolerance is not None:
        h = sol.history
        r.update(iterations=int(sum(x["iterations"] for x in h)), solves=len(h),
                 passes=int(max(x["pass"] for x in h)), tolerance_met=bool(sol.tolerance_met),
                 segments=int(sol.transcription.segments), degrees=[int(d) for d in sol.transcription.degrees],
                 estimate=sol.error_estimate, message=sol.message, converged=bool(sol.status in (
                     "Solve_Succeeded", "Solved_To_Acceptable_Level")))
        r["ipopt"] = float(sum(x["solve_time"] for x in h))
    return r


def _mesh(r):
    d = r["degrees"]
    return f"{r['segments']} × {d[0]}" if len(set(d)) == 1 else f"{r['segments']} × ({min(d)}–{max(d)})"


def _series_specs(key, q):
    """(label, refinement, [(size label, make)]) of the fixed-grid series of problem ``key``."""
    out = []
    if key == "bw":
        segs = [2, 4, 8, 16, 32] if q else [2, 4, 8, 16, 32, 64, 128]
        for cls, grids in ((LagrangePS, ("lgl", "lgr", "lg")), (BirkhoffPS, ("lgl", "lgr"))):
            for grid in grids:
                out.append((f"{cls.__name__} {grid}", "segments doubled, degree 8",
                            [(f"{S} × 8", (lambda S=S, cls=cls, grid=grid: cls(grid=grid, nodes=8, segments=S)))
                             for S in segs]))
        K0 = [16, 32, 64, 128, 256] if q else [16, 32, 64, 128, 256, 512, 1024, 2048]
    else:
        Ns = [4, 8, 16, 32] if q else [4, 8, 16, 32, 64, 128]
        for cls, grids in ((LagrangePS, ("lgl", "lgr", "lg")), (BirkhoffPS, ("lgl", "lgr"))):
            for grid in grids:
                out.append((f"{cls.__name__} {grid}", "1 segment, degree doubled",
                            [(f"1 × {N}", (lambda N=N, cls=cls, grid=grid: cls(grid=grid, nodes=N, segments=1)))
                             for N in Ns]))
        K0 = [8, 16, 32, 64, 128] if q else [8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096]
    out.append(("Trapezoidal", "K doubled", [(f"K = {K}", (lambda K=K: Trapezoidal(intervals=K))) for K in K0]))
    out.append(("HermiteSimpson", "K doubled", [(f"K = {K}", (lambda K=K: HermiteSimpson(intervals=K))) for K in K0]))
    out.append(("MultipleShooting rk4 (4 steps)", "K doubled",
                [(f"K = {K}", (lambda K=K: MultipleShooting(intervals=K, integrator="rk4"))) for K in K0]))
    out.append(("MultipleShooting cvodes", "K doubled",
                [(f"K = {K}", (lambda K=K: MultipleShooting(intervals=K, integrator="cvodes"))) for K in K0]))
    return out


def run_series(sizes, runner, run_cap, series_cap, log):
    """Double until every target is met; stop at the series budget, a capped/failed run, or when the
    next size would be predicted above the per-run cap.  Returns (runs, stop reason)."""
    runs, spent, stop = [], 0.0, "sizes exhausted"
    for label, arg in sizes:
        if spent >= series_cap:
            stop = f"series cap {series_cap:g} s"
            break
        try:
            r = runner(arg)
        except Exception as exc:   # a failed build counts as a failed run, reported
            r = dict(tf=float("nan"), err=float("nan"), success=False, status=f"{type(exc).__name__}: {exc}"[:80],
                     iterations=0, wall=0.0, ipopt=0.0, n_var=None)
        spent += r["wall"]
        r.update(size=label, cum=spent)
        runs.append(r)
        log(f"    {label:>10}: tf - tf* = {r['err']:+.2e} {r['status']} it={r['iterations']} "
            f"{r['wall']:.2f} s (cum {spent:.1f} s)")
        if all(any(x["success"] and abs(x["err"]) <= eps for x in runs) for eps in TARGETS):
            stop = "all targets met"
            break
        if "WallTime" in str(r["status"]) or "Maximum_CpuTime" in str(r["status"]):
            stop = f"run cap {run_cap:g} s hit"
            break
        if r["wall"] > run_cap / 2.5 and label != sizes[-1][0]:
            stop = f"next size predicted above the {run_cap:g} s run cap"
            break
    return runs, stop


def first_hit(runs, eps):
    for r in runs:
        if r["success"] and abs(r["err"]) <= eps:
            return r
    return None


def extrapolate(runs, eps):
    """Power-law fits (last 3 converged runs) of |error| and wall time against N; the doubling
    sequence continued until the fitted error is below ``eps``.  Returns (N, cumulative s, order)
    or None.  An estimate, not a measurement."""
    ok = [r for r in runs if r["success"] and r.get("N") and np.isfinite(r["err"]) and r["err"] != 0][-3:]
    if len(ok) < 3:
        return None
    lN = np.log([r["N"] for r in ok])
    a, b = np.polyfit(lN, np.log([abs(r["err"]) for r in ok]), 1)
    c, d = np.polyfit(lN, np.log([r["wall"] for r in ok]), 1)
    if a >= 0:
        return None
    N, cum = ok[-1]["N"], runs[-1]["cum"]
    while math.exp(b) * N ** a > eps and N < 1e7:
        N *= 2
        cum += math.exp(d) * N ** c
    return int(N), float(cum), float(-a)


# ----------------------------------------------------------------------------- scaling table
class _Timed:
    """Time the steps of one `solve()` call: Transcribed(), its initial_guess() and
    derivative_functions() and casadi.nlpsol() are wrapped in the module `spectraltraj.ocp.solve` for the duration of the call."""

    def __init__(self):
        self.times = {}

    def __enter__(self):
        mod = sys.modules["spectraltraj.ocp.solve"]
        self.mod, self.orig_T, self.orig_ca = mod, mod.Transcribed, mod.ca
        times, base = self.times, mod.Transcribed

        class Transcribed(base):
            def __init__(self, *a, **k):
                t = time.perf_counter()
                super().__init__(*a, **k)
                times["transcription"] = time.perf_counter() - t

            def initial_guess(self, *a, **k):
                t = time.perf_counter()
                out = super().initial_guess(*a, **k)
                times["guess"] = time.perf_counter() - t
                return out

            def derivative_functions(self, *a, **k):
                t = time.perf_counter()
                out = super().derivative_functions(*a, **k)
                times["derivatives"] = time.perf_counter() - t
                return out

        class CasadiProxy:
            def __getattr__(self, name):
                return getattr(ca, name)

            @staticmethod
            def nlpsol(*a, **k):
                t = time.perf_counter()
                out = ca.nlpsol(*a, **k)
                times["nlpsol"] = time.perf_counter() - t
                return out

        mod.Transcribed, mod.ca = Transcribed, CasadiProxy()
        return self

    def __exit__(self, *exc):
        self.mod.Transcribed, self.mod.ca = self.orig_T, self.orig_ca
        return False


def scaling_row(segments, cap):
    pr = bilimoria_wie()
    guess = eigenaxis_guess(pr)
    tr = BirkhoffPS(grid="lgl", nodes=24, segments=segments)
    t0 = time.perf_counter()
    with _Timed() as tm:
        sol = solve(pr, tr, guess=guess, ipopt_options={"max_wall_time": float(cap)})
    wall = time.perf_counter() - t0
    st = sol.nlp_stats
    return dict(segments=segments, nodes=segments * 24 + 1, n_var=int(st["n_var"]), jac_nnz=int(st["jac_nnz"]),
                build=float(sol.build_time), solve=float(sol.solve_time), wall=wall,
                iterations=int(sol.iterations), status=sol.status, err=float(sol.tf) - BILIMORIA_WIE_TF_STAR,
                **{k: tm.times.get(k, float("nan")) for k in ("transcription", "guess", "derivatives", "nlpsol")})


SCALING_SEGMENTS = (4, 40, 400)


def _scaling_row_subprocess(root, segments, cap):
    """:func:`scaling_row` of the checkout ``root`` in a fresh process (its own code and caches)."""
    code = ("import json, sys; sys.path.insert(0, 'scripts'); import bench_tolerance as b; "
            f"print('ROW' + json.dumps(b.scaling_row({int(segments)}, {float(cap)!r}), default=str))")
    env = dict(os.environ, PYTHONPATH=root, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True)
    for line in out.stdout.splitlines():
        if line.startswith("ROW"):
            row = json.loads(line[3:])
            row.setdefault("derivatives", float("nan"))
            return row
    raise RuntimeError(f"scaling row in {root} failed:\n{out.stderr[-2000:]}")


def measure_scaling(cap, baseline_root=None, log=print):
    """The scaling rows of this checkout and, alternating, of ``baseline_root``."""
    rows, base = [], []
    for S in SCALING_SEGMENTS:
        rows.append(_scaling_row_subprocess(ROOT, S, cap))
        log(f"  {S} segments: build {rows[-1]['build']:.2f} s, solve {rows[-1]['solve']:.2f} s, "
            f"{rows[-1]['iterations']} it, {rows[-1]['status']}")
        if baseline_root:
            base.append(_scaling_row_subprocess(baseline_root, S, cap))
            log(f"  baseline {S} segments: build {base[-1]['build']:.2f} s, solve {base[-1]['solve']:.2f} s, "
                f"{base[-1]['iterations']} it, {base[-1]['status']}")
    return rows, base


# ----------------------------------------------------------------------------- report
def _e(v):
    return "—" if v is None or not np.isfinite(v) else f"{v:+.1e}"


def _s(v):
    return "—" if v is None else f"{v:.2f}"


def _ratio(base, t, lower=False):
    if base is None or t is None:
        return "—"
    r = base / t
    txt = f"{r:.3g}×" if r < 100 else f"{r:.0f}×"
    return ("≥ " if lower else "") + txt


def _version(dist):
    try:
        from importlib.metadata import version
        return version(dist)
    except Exception:  # noqa: BLE001
        return "?"


def _git_at(root):
    """``<root> at <short head>`` of another checkout."""
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=20).stdout.strip()
    except Exception:  # noqa: BLE001
        head = "?"
    return f"{root} at {head}"


def _git(*args):
    try:
        return subprocess.run(["git", "-C", ROOT, *args], capture_output=True, text=True, timeout=20).stdout.strip()
    except Exception:
        return ""


def figure(results, path, problems):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(13, 7.5))
    colors = plt.get_cmap("tab20").colors
    stars = (("*", "k"), ("P", "darkred"), ("X", "purple"))
    for ax, key in zip(axes, ("bw", "brach")):
        if key not in results:
            continue
        res = results[key]
        for i, (name, (refine, runs, stop)) in enumerate(res["series"].items()):
            pts = [(r["cum"], max(abs(r["err"]), 1e-13)) for r in runs if r["success"] and np.isfinite(r["err"])]
            if pts:
                x, y = zip(*pts)
                style = "s--" if name.startswith("rockit") else ".-"
                ax.loglog(x, y, style, label=name, lw=1, ms=4, color=colors[i % len(colors)])
        for (lab, runs), (mk, col) in zip(res["tolerance"].items(), stars):
            x = [r["wall"] for r in runs]
            y = [max(abs(r["err"]), 1e-13) for r in runs]
            ax.loglog(x, y, mk, ms=11, color=col, mfc="none" if mk != "*" else col, mew=1.5,
                      label=f"tolerance=1e-4/1e-6/1e-8 from {lab}")
        for eps in TARGETS:
            ax.axhline(eps, color="k", lw=0.6, ls=":")
        ax.set_xlabel("wall time [s] (fixed grids, rockit: cumulative over the doubling sequence)")
        ax.set_ylabel("|t_f − t_f*| (below 1e-13 drawn at 1e-13)")
        ax.set_title(problems[key]["name"])
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _parser():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short smoke run (smaller grids and caps); no doc")
    ap.add_argument("--no-doc", action="store_true", help="do not write docs/benchmarks.md and the figure")
    ap.add_argument("--run-cap", type=float, default=None, help="IPOPT wall-time cap per solve [s]")
    ap.add_argument("--series-cap", type=float, default=None, help="wall-time budget of one doubling series [s]")
    ap.add_argument("--baseline-cap", type=float, default=None,
                    help="wall-time budget of one rockit series [s] (its per-solve cap: half of it)")
    ap.add_argument("--scaling-cap", type=float, default=None, help="IPOPT wall-time cap of the scaling solves [s]")
    ap.add_argument("--scaling-only", action="store_true",
                    help="measure only the build/solve scaling table (rewrites only its subsection)")
    ap.add_argument("--baseline-root", default=None,
                    help="with --scaling-only: also measure the scaling rows of this checkout (ratios)")
    ap.add_argument("--json", default=None, help="also write every record (and the run's metadata) to this JSON file")
    ap.add_argument("--report", default=None, metavar="JSON",
                    help="measure nothing: re-render the tables, the doc section and the figure from a --json file")
    ap.add_argument("--note", action="append", default=[],
                    help="with --report: a finding to add to the records' notes (stored back into the JSON)")
    return ap


def measure(args):
    """Run every measurement; returns the records and the run's metadata (JSON-serialisable)."""
    q = args.quick
    run_cap = args.run_cap or (8.0 if q else 30.0)
    series_cap = args.series_cap or (10.0 if q else 40.0)
    baseline_cap = args.baseline_cap or (10.0 if q else 90.0)
    rockit_run_cap = baseline_cap / 2
    scaling_cap = args.scaling_cap or (20.0 if q else 120.0)
    problems = _problems()
    cmd = "/work/venv/bin/python scripts/bench_tolerance.py" + (" --quick" if q else "") + "".join(
        f" --{k.replace('_', '-')} {v:g}" for k, v in (("run_cap", args.run_cap), ("series_cap", args.series_cap),
                                                       ("baseline_cap", args.baseline_cap),
                                                       ("scaling_cap", args.scaling_cap)) if v) + (
        f" --json {args.json}" if args.json else "")
    t_start = time.perf_counter()
    load0 = os.getloadavg()

    def log(s):
        print(s, flush=True)

    # warm-up (library loading, IPOPT plugin): not timed
    solve(brachistochrone(), LagrangePS(grid="lg", nodes=4))
    if rockit is not None:
        rockit_run("brach", problems["brach"], "ms", 4, rockit_run_cap)

    results = {}
    starts = {"bw": [("LagrangePS lgl 4 × 8", lambda: LagrangePS(grid="lgl", nodes=8, segments=4)),
                     ("LagrangePS lgr 4 × 8", lambda: LagrangePS(grid="lgr", nodes=8, segments=4)),
                     ("BirkhoffPS lgl 4 × 8", lambda: BirkhoffPS(grid="lgl", nodes=8, segments=4))],
              "brach": [("LagrangePS lg 2 × 8", lambda: LagrangePS(grid="lg", nodes=8, segments=2)),
                        ("LagrangePS lgr 2 × 8", lambda: LagrangePS(grid="lgr", nodes=8, segments=2)),
                        ("LagrangePS lgl 2 × 8", lambda: LagrangePS(grid="lgl", nodes=8, segments=2))]}
    for key, spec in problems.items():
        log(f"== {spec['name']} (t_f* = {spec['tf_star']:.10f})")
        res = {"tolerance": {}, "series": {}}
        for lab, make in starts[key]:
            rows = []
            for eps in TARGETS:
                r = st_run(spec, make(), run_cap, tolerance=eps)
                r["eps"] = eps
                rows.append(r)
                log(f"  tolerance={eps:g} from {lab}: tf - tf* = {r['err']:+.2e}, met={r['tolerance_met']}, "
                    f"{r['passes']} passes / {r['solves']} solves, final {_mesh(r)}, {r['wall']:.2f} s")
            res["tolerance"][lab] = rows
        for name, refine, sizes in _series_specs(key, q):
            log(f"  {name} ({refine})")
            runs, stop = run_series(sizes, lambda make: st_run(spec, make(), run_cap), run_cap, series_cap, log)
            res["series"][name] = (refine, runs, stop)
        if rockit is not None:
            Ns = [8, 16, 32, 64, 128] if q else [8, 16, 32, 64, 128, 256, 512, 1024, 2048]
            for m, name, refine in (("dc", "rockit DirectCollocation", "N doubled, Radau degree 4"),
                                    ("ms", "rockit MultipleShooting", "N doubled, RK4 1 step")):
                log(f"  {name} ({refine})")
                sizes = [(f"N = {N}", N) for N in Ns]
                runs, stop = run_series(sizes, lambda N, m=m: rockit_run(key, spec, m, N, rockit_run_cap),
                                        rockit_run_cap, baseline_cap, log)
                res["series"][name] = (refine, runs, stop)
        results[key] = res

    log("== scaling (BirkhoffPS lgl, 24 nodes per segment, Bilimoria–Wie)")
    scaling = []
    for S in ([4, 40] if q else [4, 40, 400]):
        row = scaling_row(S, scaling_cap)
        scaling.append(row)
        log(f"  {S} segments: transcription {row['transcription']:.2f} s, guess {row['guess']:.2f} s, nlpsol "
            f"{row['nlpsol']:.2f} s, solve {row['solve']:.2f} s, {row['iterations']} it, {row['status']}")
    total = time.perf_counter() - t_start
    load1 = os.getloadavg()
    import scipy
    meta = dict(command=cmd, total=total, load0=load0[0], load1=load1[0], date=datetime.date.today().isoformat(),
                head=_git("rev-parse", "--short", "HEAD"),
                dirty=bool(_git("status", "--porcelain", "--", "spectraltraj", "problems")),
                python=platform.python_version(), casadi=ca.__version__, numpy=np.__version__,
                scipy=scipy.__version__, rockit=_version("rockit-meco") if rockit else None,
                rockit_error=ROCKIT_ERROR, run_cap=run_cap, series_cap=series_cap, baseline_cap=baseline_cap,
                rockit_run_cap=rockit_run_cap, scaling_cap=scaling_cap, quick=bool(q))
    return dict(meta=meta, results=results, scaling=scaling)


def _errs(runs):
    return ", ".join(f"{r['size'].replace('K = ', '').replace('N = ', '')}: {_e(r['err'])}" for r in runs
                     if r["success"])


def _findings(results, scaling, problems):
    """Observations computed from the records (numbers quoted from this run)."""
    out = ["### Findings", ""]
    if "bw" in results:
        res = results["bw"]
        hs = res["series"].get("HermiteSimpson")
        if hs:
            out.append(f"* Bilimoria–Wie is bang-bang: a fixed grid leaves the switches inside intervals and its "
                       f"error is erratic in N, e.g. HermiteSimpson t_f − t_f* by K: {_errs(hs[1])}; the spectral "
                       f"h series are algebraic at best (BirkhoffPS lgl, S × 8: {_errs(res['series']['BirkhoffPS lgl'][1])}"
                       f"). `tolerance=` puts free knots on the detected switches and then optimises the switch "
                       f"times with the saturated controls held at their bounds: that is what reaches 1e-8.")
    for key, res in results.items():
        bad = [(lab, r) for lab, rows in res["tolerance"].items() for r in rows if not r["tolerance_met"]]
        for lab, r in bad:
            out.append(f"* {problems[key]['name']}, `tolerance={r['eps']:g}` from {lab}: not claimed "
                       f"({r['message']}); t_f − t_f* = {_e(r['err'])}"
                       f"{' — within eps all the same' if abs(r['err']) <= r['eps'] else ''}.")
    if "brach" in results:
        res = results["brach"]
        rk = [(n, v[1]) for n, v in res["series"].items() if n.startswith("rockit")]
        if len(rk) == 2:
            (n1, r1), (n2, r2) = rk
            common = [(a, b) for a in r1 for b in r2 if a.get("N") == b.get("N") and a["success"] and b["success"]]
            same = common and all(abs(a["err"] - b["err"]) <= 0.01 * abs(b["err"]) for a, b in common)
            ok = [r for r in r2 if r["success"] and r["err"] != 0][-3:]
            order = -np.polyfit(np.log([r["N"] for r in ok]), np.log([abs(r["err"]) for r in ok]), 1)[0] \
                if len(ok) >= 2 else float("nan")
            out.append(f"* rockit's controls are piecewise constant per interval in both methods; on the "
                       f"brachistochrone its t_f error is {'the same (within 1 %) for' if same else 'different for'} "
                       f"DirectCollocation and MultipleShooting at each N ({n1}: {_errs(r1)}; {n2}: {_errs(r2)}), "
                       f"order {order:.2f} in N" + (", so the degree-4 collocation buys nothing there." if same else "."))
        sp = [(n, v[1]) for n, v in res["series"].items() if v[0].startswith("1 segment")]
        tol_fast = min((r["wall"] for rows in res["tolerance"].values() for r in rows if r["tolerance_met"]),
                       default=None)
        if sp:
            hits = [first_hit(runs, 1e-8) for _, runs in sp]
            slowest = max((h["cum"] for h in hits if h), default=None)
            cmp = ("" if tol_fast is None or slowest is None or len([h for h in hits if h]) < len(hits) else
                   (f"; each of these series reached 1e-8 in ≤ {slowest:.2f} s cumulative, "
                    + ("faster than" if slowest < tol_fast else "not faster than")
                    + f" the fastest claimed `tolerance=` call ({tol_fast:.2f} s), which solves at least twice and "
                      f"re-integrates"))
            out.append("* The brachistochrone is smooth except at t = 0 (v = 0, the control is singular; LG does "
                       "not collocate that point, the Lobatto and Radau grids do). Single segment, largest degree "
                       "run: " + "; ".join(f"{n} {runs[-1]['size']}: {_e(runs[-1]['err'])}" for n, runs in sp if runs)
                       + cmp + ".")
    if len(scaling) >= 2:
        out.append(_scaling_finding(scaling))
    return out


def _scaling_finding(scaling):
    """The findings line of the scaling table (its last two rows)."""
    a, b = scaling[-2], scaling[-1]
    pa, pb = a["solve"] / max(a["iterations"], 1), b["solve"] / max(b["iterations"], 1)
    unfinished = "" if b["status"] == "Solve_Succeeded" else (
        f"; the {b['nodes']}-node solve did not finish within the cap ({b['status']} after "
        f"{b['iterations']} iterations)")
    d = lambda r: r.get("derivatives", float("nan"))  # noqa: E731
    derivs = "" if not np.isfinite(d(b)) else f", the derivatives {d(a):.2f} s → {d(b):.2f} s"
    return (f"* Scaling: NLP construction (`nlpsol`) {a['nlpsol']:.2f} s → {b['nlpsol']:.2f} s{derivs} and the guess "
            f"{a['guess']:.2f} s → {b['guess']:.2f} s from {a['nodes']} to {b['nodes']} nodes; IPOPT "
            f"{pa:.2f} → {pb:.2f} s per iteration ({pb / pa:.0f}× for {b['nodes'] / a['nodes']:.0f}× the "
            f"nodes){unfinished}. Build total at {b['nodes']} nodes: {b['build']:.1f} s (issue 11's target: "
            f"under 10 s for 10^4 nodes — {'met' if b['build'] < 10 else 'missed'} in this run).")


def report(data, with_figure):
    """Markdown of section "tolerance" from the records of :func:`measure`."""
    meta, results, scaling = data["meta"], data["results"], data["scaling"]
    problems = _problems()
    cmd, total = meta["command"], meta["total"]
    run_cap, series_cap, scaling_cap = meta["run_cap"], meta["series_cap"], meta["scaling_cap"]
    baseline_cap, rockit_run_cap = meta["baseline_cap"], meta["rockit_run_cap"]
    out = []

    def say(s=""):
        out.append(s)

    say("## Solving to a tolerance (issue 11)")
    say()
    say(f"Command: `{cmd}` (one process, {total / 60:.1f} min). Date {meta['date']}, "
        f"code {meta['head']}{' plus uncommitted edits in spectraltraj/ or problems/' if meta['dirty'] else ' (clean tree)'}; "
        f"Python {meta['python']}, CasADi {meta['casadi']}, numpy {meta['numpy']}, scipy "
        f"{meta['scipy']}, rockit-meco {meta['rockit'] or 'not installed'}. "
        f"Machine: shared 2-core box, load average {meta['load0']:.1f} at the start and {meta['load1']:.1f} at "
        f"the end (other engineers' jobs): single runs, times noisy to ~±30 %, compare ratios.")
    say()
    say(f"Problems: Bilimoria–Wie (t_f* = {problems['bw']['tf_star']:.10f}, bang-bang, 5 switches; the "
        f"perturbed eigenaxis guess everywhere) and the brachistochrone to (1, 0.4) (closed-form t_f* = "
        f"{problems['brach']['tf_star']:.10f}; guess: straight line, v = √(2gy), θ = 1, t_f = 1.2 t_f* "
        f"everywhere). \"Reached\" means |t_f − t_f*| ≤ eps against that known answer. IPOPT: the library "
        f"defaults (`DEFAULT_IPOPT_OPTIONS`, tol 1e-10, MUMPS) for every solve, rockit's included, plus "
        f"`max_wall_time` = {run_cap:g} s per solve. Times are wall clock of the whole call (transcription, "
        f"guess, NLP construction, IPOPT; rockit: from `Ocp()` to the solution). A fixed-grid series is cold "
        f"started at every size from the same guess and charged its cumulative time up to the first run "
        f"within eps (the user doubling N until it gets there); it stops when every target is met, after "
        f"{series_cap:g} s of runs, on a capped run, or when the last run took more than {run_cap / 2.5:g} s "
        f"(the next doubling predicted above the run cap). rockit series (the baseline) get more: "
        f"{baseline_cap:g} s per series, {rockit_run_cap:g} s per solve. rockit: DirectCollocation(N, degree=4, "
        f"scheme=\"radau\") and MultipleShooting(N, intg=\"rk\") (one RK4 step per interval; both with "
        f"piecewise-constant controls), expand=True; the problems written in `scripts/bench_tolerance.py` from "
        f"rockit's API (one state vector; BW: quaternion + rate, sign-free target like the library's). "
        f"spectraltraj MultipleShooting: 4 RK4 steps per interval, or CVODES. `n_var`: NLP variables.")
    say()
    if meta["rockit"] is None:
        say(f"**rockit not importable ({meta['rockit_error']}): its rows are missing and the baseline is the fastest "
            f"fixed spectraltraj series at 1e-6.** Install with `pip install -e .[bench]`.")
        say()
    verdict = {}
    for key, res in results.items():
        spec = problems[key]
        say(f"### {spec['name']}")
        say()
        # baseline
        base, base_lower, base_name = None, False, "—"
        rk = {n: v for n, v in res["series"].items() if n.startswith("rockit")}
        pool = rk if rk else {n: v for n, v in res["series"].items()}
        hits = [(first_hit(runs, BASE_TARGET)["cum"], n) for n, (_, runs, _) in pool.items()
                if first_hit(runs, BASE_TARGET)]
        if hits:
            base, base_name = min(hits)
        elif pool:
            spent = [(runs[-1]["cum"] if runs else 0.0, n) for n, (_, runs, _) in pool.items()]
            base, base_name = min(spent)
            base_lower = True
        say("Time to reach |t_f − t_f*| ≤ eps. `tolerance=`: one `solve(..., tolerance=eps)` call; fixed "
            "grids and rockit: cumulative over the doubling sequence, with the size that got there. "
            f"Ratio = baseline / time (> 1: faster than the baseline); baseline = {base_name} at "
            f"{BASE_TARGET:g}: " + (f"{base:.2f} s" if base is not None and not base_lower else
                                    (f"not reached within the cap after {base:.2f} s, so every ratio is a "
                                     f"lower bound (≥)" if base is not None else "none")) + ".")
        say()
        say("| method | refinement | " + " | ".join(f"≤ {eps:g} [s] | ratio" for eps in TARGETS) + " |")
        say("|---|---|" + "---|---|" * len(TARGETS))
        best = {}
        for lab, rows in res["tolerance"].items():
            cells = []
            for r in rows:
                ok = r["success"] or r.get("converged")
                if ok and abs(r["err"]) <= r["eps"]:
                    t = r["wall"]
                    flag = "" if r["tolerance_met"] else " (not claimed)"
                    cells += [f"{t:.2f}{flag}", _ratio(base, t, base_lower)]
                    if r["tolerance_met"]:
                        best.setdefault(r["eps"], []).append(("tol", t, lab))
                else:
                    cells += [f"✗ ({_e(r['err'])})", "—"]
            say(f"| `tolerance=eps` from {lab} | hp, one call per eps | " + " | ".join(cells) + " |")
        for name, (refine, runs, stop) in res["series"].items():
            cells = []
            for eps in TARGETS:
                h = first_hit(runs, eps)
                if h:
                    cells += [f"{h['cum']:.2f} ({h['size']})", _ratio(base, h["cum"], base_lower)]
                    best.setdefault(eps, []).append(("fixed" if not name.startswith("rockit") else "rockit",
                                                     h["cum"], name))
                else:
                    cells += [f"not reached ({stop})" if runs else "not run", "—"]
            say(f"| {name} | {refine} | " + " | ".join(cells) + " |")
        say()
        fast = []
        for eps in TARGETS:
            c = sorted(best.get(eps, []), key=lambda e: e[1])
            fast.append(f"≤ {eps:g}: " + (f"{c[0][2]}{' (tolerance=)' if c[0][0] == 'tol' else ''} {c[0][1]:.2f} s"
                                          if c else "nothing within the caps"))
        say("Fastest to each target (claimed `tolerance=` runs, fixed grids, rockit): " + "; ".join(fast) + ".")
        say()
        say("`tolerance=` runs:")
        say()
        say("| start mesh | eps | t_f − t_f* | reached | tolerance met | passes / solves | final mesh | "
            "error estimate | IPOPT it | IPOPT [s] | wall [s] | message |")
        say("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for lab, rows in res["tolerance"].items():
            for r in rows:
                say(f"| {lab} | {r['eps']:g} | {_e(r['err'])} | {'yes' if abs(r['err']) <= r['eps'] else 'no'} | "
                    f"{'yes' if r['tolerance_met'] else 'no'} | {r['passes']} / {r['solves']} | {_mesh(r)} | "
                    f"{'—' if r['estimate'] is None else format(r['estimate'], '.1e')} | {r['iterations']} | "
                    f"{r['ipopt']:.2f} | {r['wall']:.2f} | {r['message']} |")
        say()
        say("<details><summary>every fixed-grid and rockit run</summary>")
        say()
        say("| method | size | n_var | t_f − t_f* | status | iter | IPOPT [s] | wall [s] | cumulative [s] |")
        say("|---|---|---|---|---|---|---|---|---|")
        for name, (refine, runs, stop) in res["series"].items():
            for r in runs:
                say(f"| {name} | {r['size']} | {r['n_var'] if r['n_var'] is not None else '—'} | {_e(r['err'])} | {r['status']} | {r['iterations']} | "
                    f"{'—' if r['ipopt'] is None else format(r['ipopt'], '.2f')} | {r['wall']:.2f} | {r['cum']:.2f} |")
            say(f"| {name} | stop: {stop} | | | | | | | |")
        say()
        say("</details>")
        say()
        tol_t = {eps: min((t for k, t, _ in best.get(eps, []) if k == "tol"), default=None) for eps in TARGETS}
        fixed_hit8 = [n for k, _, n in best.get(1e-8, []) if k != "tol"]
        extra = {}
        for n, (_, runs, _) in rk.items():
            if not first_hit(runs, BASE_TARGET):
                ex = extrapolate(runs, BASE_TARGET)
                if ex:
                    extra[n] = ex
        verdict[key] = dict(base=base, base_lower=base_lower, base_name=base_name, tol=tol_t, fixed8=fixed_hit8,
                            extra=extra)

    say("### Targets of issue 11")
    say()
    for key, v in verdict.items():
        nm = problems[key]["name"]
        t6 = v["tol"][BASE_TARGET]
        if t6 is None or v["base"] is None:
            s1 = f"no claimed `tolerance=` run reached {BASE_TARGET:g}" if t6 is None else "no baseline"
        else:
            r = v["base"] / t6
            s1 = (f"fastest claimed `tolerance={BASE_TARGET:g}` run {t6:.2f} s vs {v['base_name']} "
                  f"{'≥ ' if v['base_lower'] else ''}{v['base']:.2f} s: {'≥ ' if v['base_lower'] else ''}"
                  f"{r:.3g}× ({'meets' if r >= SPEED_TARGET else ('not shown to meet' if v['base_lower'] else 'misses')}"
                  f" the ≥ {SPEED_TARGET:g}× target)")
        t8 = v["tol"][1e-8]
        s2 = (f"`tolerance=1e-8` reached 1e-8 in {t8:.2f} s" if t8 is not None else
              "no claimed `tolerance=1e-8` run reached 1e-8")
        s3 = ("no fixed grid or rockit series reached 1e-8 within its cap" if not v["fixed8"] else
              "fixed grids that also reached 1e-8 within the cap: " + ", ".join(v["fixed8"]))
        say(f"* **{nm}**: {s1}; {s2}; {s3}.")
        for n, (Ne, te, order) in v["extra"].items():
            say(f"  * {n} did not reach {BASE_TARGET:g} within its cap; a power-law fit of its last three runs "
                f"(error ~ N^-{order:.2f}) extrapolates to N ≈ {Ne} and ≈ {te:.0f} s cumulative"
                + (f", i.e. ≈ {te / t6:.0f}× the claimed `tolerance={BASE_TARGET:g}` run" if t6 else "")
                + " (an estimate, not a measurement).")
    say(f"* The issue's \"no fixed grid within 10 minutes\" is not what this run measures: the caps are "
        f"{series_cap:g} s per series and {run_cap:g} s per solve ({baseline_cap:g} / {rockit_run_cap:g} s "
        f"for rockit), so \"not reached\" means not within those.")
    say()
    for line in _findings(results, scaling, problems):
        say(line)
    for line in meta.get("notes", []):
        say(f"* {line}")
    say()
    for line in scaling_lines(scaling, scaling_cap, data.get("scaling_baseline"), data.get("scaling_meta")):
        say(line)
    if with_figure:
        say("![time to tolerance](figures/bench_tolerance.png)")
        say()
        say("|t_f − t_f*| of every converged run against its cumulative wall time (dotted: the targets); stars: "
            "the `tolerance=` runs.")
    return "\n".join(out)


SCALING_HEADING = "### Build/solve scaling (BirkhoffPS lgl, 24 nodes per segment, Bilimoria–Wie, eigenaxis guess)"


def scaling_lines(scaling, cap, baseline=None, meta=None):
    """Markdown of the build/solve scaling subsection (heading, table, and the comparison with a
    baseline checkout when measured)."""
    out = [SCALING_HEADING, ""]
    f = lambda v: "—" if v is None or not np.isfinite(float(v)) else f"{float(v):.2f}"  # noqa: E731
    out.append("Steps of one `solve()` call, timed by wrapping `Transcribed`, its `initial_guess` and "
               "`derivative_functions` (the per-segment-type derivatives) and `casadi.nlpsol` inside "
               f"`spectraltraj.ocp.solve`; IPOPT capped at {cap:g} s (`max_wall_time`).")
    if meta:
        out.append("")
        out.append(f"Measured by `{meta['command']}` at {meta['head']}{' (uncommitted edits)' if meta['dirty'] else ''}, "
                   f"{meta['date']}, each row in a fresh process; 1-minute load average {meta['load0']:.1f} → "
                   f"{meta['load1']:.1f} on {os.cpu_count()} cores (other jobs were running: the ratios, measured "
                   f"alternately, are the comparison, not the absolute times).")
    out.append("")
    out.append("| segments | nodes | NLP variables | Jacobian nnz | transcription [s] | guess [s] | derivatives [s] | "
               "nlpsol [s] | build total [s] | solve [s] | iterations | s / iteration | status | t_f − t_f* |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in scaling:
        out.append(f"| {r['segments']} | {r['nodes']} | {r['n_var']} | {r['jac_nnz']} | {f(r['transcription'])} | "
                   f"{f(r['guess'])} | {f(r.get('derivatives'))} | {f(r['nlpsol'])} | {f(r['build'])} | "
                   f"{f(r['solve'])} | {r['iterations']} | {r['solve'] / max(r['iterations'], 1):.2f} | "
                   f"{r['status']} | {_e(r['err'])} |")
    if baseline:
        out.append("")
        out.append(f"Against the baseline checkout ({meta.get('baseline', '?') if meta else '?'}; its `derivative_functions` "
                   "is not timed: its derivatives are built inside `nlpsol`), row by row; ratio = baseline / this:")
        out.append("")
        out.append("| segments | build baseline [s] | build [s] | ratio | s / iteration baseline | s / iteration | ratio | "
                   "iterations (baseline / this) | t_f difference |")
        out.append("|---|---|---|---|---|---|---|---|---|")
        for r, b in zip(scaling, baseline):
            pa, pb = b["solve"] / max(b["iterations"], 1), r["solve"] / max(r["iterations"], 1)
            out.append(f"| {r['segments']} | {f(b['build'])} | {f(r['build'])} | {b['build'] / r['build']:.1f}× | "
                       f"{pa:.2f} | {pb:.2f} | {pa / pb:.2f}× | {b['iterations']} / {r['iterations']} | "
                       f"{abs(r['err'] - b['err']):.1e} |")
    out.append("")
    return out


def _replace_scaling_subsection(lines, finding=None):
    """Rewrite the scaling subsection inside the tolerance section of docs/benchmarks.md."""
    from _benchdoc import DOC
    doc = DOC.read_text()
    a = doc.index(SCALING_HEADING)
    ends = [i for i in (doc.find("![time to tolerance]", a), doc.find("<!-- /bench:tolerance -->", a)) if i >= 0]
    doc = doc[:a] + "\n".join(lines) + "\n" + doc[min(ends):]
    if finding:                 # the findings line of the same table, above it in the section
        import re
        doc = re.sub(r"^\* Scaling: NLP construction.*$", lambda _: finding, doc, count=1, flags=re.M)
    DOC.write_text(doc)


def main(argv=None):
    args = _parser().parse_args(argv)
    if args.scaling_only and args.report:          # re-render the scaling subsection from its JSON
        with open(args.report) as fh:
            data = json.load(fh)
        rows, base, meta = data["scaling"], data["scaling_baseline"], data["scaling_meta"]
        cap = data.get("scaling_cap", args.scaling_cap or 120.0)
    elif args.scaling_only:
        cap = args.scaling_cap or 120.0
        load0 = os.getloadavg()[0]
        rows, base = measure_scaling(cap, args.baseline_root)
        cmd = "/work/venv/bin/python scripts/bench_tolerance.py --scaling-only" + (
            f" --scaling-cap {args.scaling_cap:g}" if args.scaling_cap else "") + (
            f" --baseline-root {args.baseline_root}" if args.baseline_root else "")
        meta = dict(command=cmd, head=_git("rev-parse", "--short", "HEAD"),
                    dirty=bool(_git("status", "--porcelain", "--", "spectraltraj", "problems")),
                    date=datetime.date.today().isoformat(), load0=load0, load1=os.getloadavg()[0],
                    baseline=(_git_at(args.baseline_root) if args.baseline_root else None))
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(dict(scaling=rows, scaling_baseline=base, scaling_meta=meta, scaling_cap=cap), fh,
                          default=str, indent=1)
    if args.scaling_only:
        lines = scaling_lines(rows, cap, base, meta)
        print("\n".join(lines))
        if not args.no_doc:
            _replace_scaling_subsection(lines, _scaling_finding(rows) + " (Measured by the scaling-only run of the "
                                        "table below, not by the run of the rest of this section.)")
        return
    if args.report:
        with open(args.report) as fh:
            data = json.load(fh)
        if args.note:
            data["meta"].setdefault("notes", []).extend(args.note)
            with open(args.report, "w") as fh:
                json.dump(data, fh, default=str, indent=1)
        write_doc = not args.no_doc
    else:
        data = measure(args)
        write_doc = not (args.quick or args.no_doc)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(data, fh, default=str, indent=1)
    text = report(data, write_doc)
    print()
    print(text)
    if write_doc:
        figure(data["results"], os.path.join(ROOT, "docs", "figures", "bench_tolerance.png"), _problems())
        write_section("tolerance", text)


if __name__ == "__main__":
    main()
