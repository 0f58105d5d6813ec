"""Harmonic balance (FourierCollocation + Newton) against single shooting (solve_ivp DOP853 +
scipy fsolve / least_squares), both started from the same guess.

For every case the reference is computed first (HB on a fine grid, checked against a
tight-tolerance shooting solve); then each method is run on a ladder of resolutions
(HB: number of points M; shooting: integrator tolerance) and the cheapest run whose
result is within 1e-10 of the reference is timed (best of 5).  Accuracy: the period for
autonomous cases, max |x(0) - x_ref(0)| for the forced Duffing response (its period is
known).  Writes section "periodic" of docs/benchmarks.md.

Frequency response (issue 12): the forced Duffing response over Omega 0.8 -> 2.2 (both folds)
with ~200 curve points by harmonic-balance continuation
(:func:`spectraltraj.periodic.response.frequency_response`: pseudo-arclength, Hill stability,
folds detected and refined) against shooting-based pseudo-arclength continuation in
(q0, v0, Omega) (variational equations for the monodromy matrix and the Omega-sensitivity,
same number of points, monodromy stability, folds refined by
:func:`problems.shooting.shoot_bifurcation_forced`), both run in the same process; each refined
fold against a tight shooting fold (rtol 1e-13).

    MPLBACKEND=Agg python scripts/bench_periodic.py [--no-write] [--frequency-response-only] [--no-families]
"""
from __future__ import annotations

import pathlib
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _benchdoc import write_section  # noqa: E402

from problems.periodic import cr3bp_lyapunov, duffing, jacobi_constant, vanderpol  # noqa: E402
from spectraltraj.periodic import FourierCollocation  # noqa: E402

try:  # absent in older versions (the script also times them, with --no-write)
    from spectraltraj.periodic.collocation import clear_cache  # noqa: E402
except ImportError:  # pragma: no cover
    clear_cache = None

TARGET = 1e-10
RTOLS = [1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13]


def best_time(fn, repeat=5):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# ------------------------------------------------------------------ plain numpy right-hand sides
def vdp_rhs(mu):
    return lambda t, y: np.array([y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]])


def duffing_rhs(zeta=0.05, kappa=1.0, gamma=0.1, P=0.18, Omega=1.2):
    return lambda t, y: np.array([y[1], P * np.cos(Omega * t) - zeta * y[1] - kappa * y[0] - gamma * y[0] ** 3])


def cr3bp_rhs(mu):
    def f(t, s):
        x, y, vx, vy = s
        r1 = ((x + mu) ** 2 + y ** 2) ** 1.5
        r2 = ((x - 1 + mu) ** 2 + y ** 2) ** 1.5
        return np.array([vx, vy, x - (1 - mu) * (x + mu) / r1 - mu * (x - 1 + mu) / r2 + 2 * vy,
                         y - (1 - mu) * y / r1 - mu * y / r2 - 2 * vx])
    return f


# ------------------------------------------------------------------ single shooting (baseline)
def shoot(case, rtol):
    pr = case["problem"]
    rhs = case["rhs"]
    x0 = np.asarray(pr.orbit.guess_state(np.array([0.0])), float)[0]
    T0 = float(pr.orbit.period_guess)
    flow = lambda x, T: solve_ivp(rhs, (0.0, T), x, method="DOP853", rtol=rtol, atol=rtol).y[:, -1]
    kind = case["kind"]
    if kind == "forced":
        T = 2 * np.pi / pr.orbit.param_values["Omega"]
        x = fsolve(lambda x: flow(x, T) - x, x0, xtol=1e-13)
        return {"x0": x, "period": T}
    fix = case["fix"]
    free = [i for i in range(len(x0)) if i != fix]

    def state(zz):
        x = x0.copy()
        x[free] = zz[:-1]
        return x
    if kind == "autonomous":
        zz = fsolve(lambda zz: flow(state(zz), zz[-1]) - state(zz), np.r_[x0[free], T0], xtol=1e-13)
    else:  # conservative: prescribed Jacobi constant; vy(T) = vy(0) follows from C -> square system
        C = pr.orbit.param_values["jacobi"]
        mu = pr.constants["mu"]

        def res(zz):
            x = state(zz)
            d = flow(x, zz[-1]) - x
            return np.r_[d[0], d[1], d[2], jacobi_constant(x, mu) - C]
        zz = fsolve(res, np.r_[x0[free], T0], xtol=1e-13)
    return {"x0": state(zz), "period": float(zz[-1])}


def shoot_symmetric(case, rtol):
    """CR3BP baseline exploiting the symmetry: perpendicular x-axis crossings, half period,
    one unknown (x0; vy0 from the Jacobi constant), residual vx at the next crossing."""
    pr = case["problem"]
    rhs = case["rhs"]
    C, mu = pr.orbit.param_values["jacobi"], pr.constants["mu"]
    g = np.asarray(pr.orbit.guess_state(np.array([0.0])), float)[0]
    sgn = np.sign(g[3])

    def start(x):
        v2 = jacobi_constant(np.array([x, 0.0, 0.0, 0.0]), mu) - C
        return np.array([x, 0.0, 0.0, sgn * np.sqrt(max(v2, 0.0))])

    def ev(t, y):
        return y[1]
    ev.terminal, ev.direction = True, -sgn

    def half(x):
        sol = solve_ivp(rhs, (0.0, 3 * pr.orbit.period_guess), start(x), method="DOP853", rtol=rtol,
                        atol=rtol, events=ev)
        if not sol.t_events[0].size:
            return np.nan, np.nan
        return sol.y_events[0][0][2], sol.t_events[0][0]
    x = fsolve(lambda z: [half(z[0])[0]], [g[0]], xtol=1e-13)[0]
    return {"x0": start(x), "period": 2 * half(x)[1]}


def hb(case, M, cold=True):
    """One harmonic-balance solve; ``cold``: forget every cached function first, so the time
    includes building the transcription from scratch."""
    if cold and clear_cache is not None:
        clear_cache()
    s = FourierCollocation(points=M).solve(case["problem"], verify=False)
    return {"x0": s.x[0], "period": s.period, "status": s.status}


def error(case, out, ref):
    if case["kind"] == "forced":
        return float(np.max(np.abs(out["x0"] - ref["x0"])))
    return abs(out["period"] - ref["period"]) / ref["period"]


MU_EM = 0.012150585609624
CASES = [
    {"name": "Van der Pol mu=1", "problem": vanderpol(1.0), "rhs": vdp_rhs(1.0), "kind": "autonomous", "fix": 1,
     "ladder": [21, 25, 29, 33, 37, 41, 45, 51, 61]},
    {"name": "Van der Pol mu=3", "problem": vanderpol(3.0), "rhs": vdp_rhs(3.0), "kind": "autonomous", "fix": 1,
     "ladder": [61, 81, 101, 121, 141, 161, 201, 241]},
    {"name": "Duffing Omega=1.2 (upper)", "problem": duffing(Omega=1.2, branch="upper"), "rhs": duffing_rhs(),
     "kind": "forced", "ladder": [13, 15, 17, 19, 21, 25, 31]},
    {"name": "CR3BP L1 Lyapunov C=3.15, full-period shooting", "problem": cr3bp_lyapunov(jacobi=3.15),
     "rhs": cr3bp_rhs(MU_EM), "kind": "conservative", "fix": 1, "ladder": [31, 41, 51, 61, 71, 81],
     "rtols": [1e-11], "check": shoot_symmetric},
    {"name": "CR3BP L1 Lyapunov C=3.15, symmetric half-period shooting", "problem": cr3bp_lyapunov(jacobi=3.15),
     "rhs": cr3bp_rhs(MU_EM), "kind": "conservative", "fix": 1, "ladder": [31, 41, 51, 61, 71, 81],
     "shooting": shoot_symmetric},
]


def reference(case):
    fine = 2 * case["ladder"][-1] + 1
    s = FourierCollocation(points=fine).solve(case["problem"])
    ref = {"x0": s.x[0], "period": s.period}
    chk = case.get("check", case.get("shooting", shoot))(case, 1e-13)
    agree = error(case, chk, ref)
    return ref, agree, s.success


def run_case(case):
    ref, agree, ok = reference(case)
    row = {"name": case["name"], "agree": agree, "ref_ok": ok}
    for M in case["ladder"]:
        out = hb(case, M)
        if out["status"] == "converged" and error(case, out, ref) < TARGET:
            t, out = best_time(lambda: hb(case, M))
            row["hb"] = (t, M, error(case, out, ref))
            hb(case, M, cold=False)
            row["hb_warm"] = best_time(lambda: hb(case, M, cold=False))[0]  # cached build
            tr = FourierCollocation(points=M).transcribe(case["problem"])  # reused transcription
            z0 = tr.initial_guess()
            row["hb_newton"] = best_time(lambda: tr.newton(z0))[0]
            break
    method = case.get("shooting", shoot)
    for rtol in case.get("rtols", RTOLS):
        try:
            t0 = time.perf_counter()
            out = method(case, rtol)
            t1 = time.perf_counter() - t0
        except Exception:  # pragma: no cover
            continue
        err = error(case, out, ref)
        row["shoot_last"] = (t1, rtol, err)
        if err < TARGET:
            t, out = best_time(lambda: method(case, rtol))
            row["shoot"] = (t, rtol, error(case, out, ref))
            break
    return row


# ------------------------------------------------------------------ frequency response (issue 12)
FR_RANGE = (0.8, 2.2)
FR_POINTS = 200     # target number of curve points
FR_M = 25           # HB grid: max |q| resolved to ~1e-11 up to the resonance peak
FR_RTOL = 1e-11     # shooting integrator tolerance (comparable accuracy)


def _duffing_variational(Om, zeta=0.05, kappa=1.0, gamma=0.1, P=0.18):
    """numpy right-hand side of (x, Phi, s): the flow, the monodromy matrix and the sensitivity
    ``s = dx/dOmega`` at fixed time of the forced Duffing oscillator."""
    def f(t, y):
        q, v = y[0], y[1]
        A = np.array([[0.0, 1.0], [-kappa - 3 * gamma * q ** 2, -zeta]])
        Phi = y[2:6].reshape(2, 2)
        sv = y[6:8]
        fx = np.array([v, P * np.cos(Om * t) - zeta * v - kappa * q - gamma * q ** 3])
        fO = np.array([0.0, -P * t * np.sin(Om * t)])
        return np.r_[fx, (A @ Phi).ravel(), A @ sv + fO]
    return f


def shooting_map(y, rtol=FR_RTOL):
    """``F(q0, v0, Omega) = phi_T(x0) - x0`` (T = 2 pi / Omega), its Jacobian (2, 3) and the
    monodromy matrix."""
    Om = y[2]
    T = 2 * np.pi / Om
    f = _duffing_variational(Om)
    sol = solve_ivp(f, (0.0, T), np.r_[y[:2], 1.0, 0.0, 0.0, 1.0, 0.0, 0.0], method="DOP853", rtol=rtol,
                    atol=rtol)
    e = sol.y[:, -1]
    Phi = e[2:6].reshape(2, 2)
    dT = -2 * np.pi / Om ** 2
    dF = e[6:8] + f(T, e)[:2] * dT
    return e[:2] - y[:2], np.hstack([Phi - np.eye(2), dF[:, None]]), Phi


def shooting_continuation(x0, start, stop, ds, rtol=FR_RTOL, tol=1e-10, max_points=2000):
    """Pseudo-arclength continuation of the shooting equations in y = (q0, v0, Omega), fixed
    step ``ds`` (halved on a failed corrector), tangent = null vector of the 2 x 3 Jacobian
    (cross product of its rows), folds = sign change of the Omega component of the tangent,
    refined by :func:`problems.shooting.shoot_bifurcation_forced`; stability from the monodromy
    eigenvalues.  Returns dict(values, x0 (n, 2), stable, folds (refined dicts), success)."""
    from problems.shooting import duffing_system, shoot_bifurcation_forced
    direction = np.sign(stop - start)
    x = fsolve(lambda z: shooting_map(np.r_[z, start], rtol)[0], x0, xtol=1e-13)
    y = np.r_[x, start]
    F, J, Phi = shooting_map(y, rtol)
    t = np.cross(J[0], J[1])
    t *= direction * np.sign(t[2]) / np.linalg.norm(t)
    Y, stab, brackets = [y], [bool(np.all(np.abs(np.linalg.eigvals(Phi)) <= 1 + 1e-5))], []
    success = False
    while len(Y) < max_points:
        h = ds
        while h > 1e-6 * ds:
            yp = y + h * t
            yc, ok = yp.copy(), False
            for _ in range(8):
                F, J, Phi = shooting_map(yc, rtol)
                g = np.r_[F, t @ (yc - yp)]
                if np.max(np.abs(g)) < tol:
                    ok = True
                    break
                yc = yc + np.linalg.solve(np.vstack([J, t]), -g)
            if ok:
                break
            h *= 0.5
        if not ok:
            break
        if (yc[2] - stop) * direction >= 0:  # natural-parameter solve exactly at stop
            xs = fsolve(lambda z: shooting_map(np.r_[z, stop], rtol)[0], yc[:2], xtol=1e-13)
            yc = np.r_[xs, stop]
            F, J, Phi = shooting_map(yc, rtol)
            success = True
        tn = np.cross(J[0], J[1])
        tn /= np.linalg.norm(tn)
        if tn @ t < 0:
            tn = -tn
        if np.sign(tn[2]) != np.sign(t[2]):
            brackets.append(len(Y))
        Y.append(yc)
        stab.append(bool(np.all(np.abs(np.linalg.eigvals(Phi)) <= 1 + 1e-5)))
        y, t = yc, tn
        if success:
            break
    Y = np.array(Y)
    folds = [shoot_bifurcation_forced(duffing_system(), Y[i, :2], Y[i, 2], lambda Om: 2 * np.pi / Om,
                                      rtol=rtol, atol=rtol) for i in brackets]
    return {"values": Y[:, 2], "x0": Y[:, :2], "stable": np.array(stab), "folds": folds, "indices": brackets,
            "success": success}


def _arclength(x0, values):
    Y = np.column_stack([x0, values])
    return float(np.sum(np.linalg.norm(np.diff(Y, axis=0), axis=1)))


def bench_frequency_response(points=FR_POINTS, repeat=2):
    """HB frequency response (~``points`` curve points) vs shooting continuation (same count),
    alternating, best of ``repeat`` each (the machine is shared: single runs vary by 1.5x)."""
    from problems.shooting import duffing_system, shoot_bifurcation_forced
    from spectraltraj.periodic.response import frequency_response
    from spectraltraj.periodic.solution import PeriodicSolution
    a, b = FR_RANGE
    method = FourierCollocation(points=FR_M)
    # the continuation's step control puts ~2.5 curve points per initial step on this curve
    steps = max(2, int(round(points / 2.45)))
    # instrumentation only: time spent in the per-point re-integration check (PeriodicSolution.verify)
    verify, spent = PeriodicSolution.verify, [0.0]

    def timed_verify(self, *args, **kw):
        t = time.perf_counter()
        try:
            return verify(self, *args, **kw)
        finally:
            spent[0] += time.perf_counter() - t
    t_hb = t_sh = t_verify = np.inf
    for _ in range(max(1, int(repeat))):
        PeriodicSolution.verify = timed_verify
        spent[0] = 0.0
        try:
            t0 = time.perf_counter()
            fr = frequency_response(duffing(Omega=a), "Omega", a, b, points=steps, method=method)
            t = time.perf_counter() - t0
        finally:
            PeriodicSolution.verify = verify
        if t < t_hb:
            t_hb, t_verify = t, spent[0]
        x0_hb = np.array([p.x[0] for p in fr.branch.points])
        n = fr.values.size
        ds = _arclength(x0_hb, fr.values) / (n - 1)
        t0 = time.perf_counter()
        sh = shooting_continuation(x0_hb[0] + 1e-3, a, b, ds)
        t_sh = min(t_sh, time.perf_counter() - t0)
    # tight shooting folds: the reference of both
    refs = [shoot_bifurcation_forced(duffing_system(), f["x0"], f["value"], lambda Om: 2 * np.pi / Om,
                                     rtol=1e-13, atol=1e-13) for f in sh["folds"]]
    return {"hb_time": t_hb, "hb_verify_time": t_verify, "hb_points": n, "hb_success": fr.success,
            "hb_reason": fr.reason, "hb_stable_changes": (np.flatnonzero(np.diff(fr.stable.astype(int))) + 1).tolist(),
            "hb_fold_indices": [f.index for f in fr.folds], "steps": steps, "repeat": repeat,
            "hb_folds": [(f.value, f.refined, f.amplitude) for f in fr.folds],
            "shoot_time": t_sh, "shoot_points": len(sh["values"]), "shoot_success": sh["success"],
            "shoot_folds": [f["value"] for f in sh["folds"]], "ref_folds": [r["value"] for r in refs],
            "ref_residual": [r["residual"] for r in refs], "ds": ds}


def frequency_response_text(r) -> str:
    lines = [f"Forced Duffing (zeta 0.05, kappa 1, gamma 0.1, P 0.18), Omega {FR_RANGE[0]} -> {FR_RANGE[1]}: "
             f"harmonic-balance continuation (`frequency_response(..., points={r['steps']})`, "
             f"`FourierCollocation(points={FR_M})`, Hill stability, every point re-integrated once, folds "
             f"detected and refined) against shooting-based pseudo-arclength continuation in (q0, v0, Omega) "
             f"(DOP853 rtol {FR_RTOL:.0e} on a numpy right-hand side with the variational equations, fixed "
             f"step {r['ds']:.3g} = the HB curve's length in (q0, v0, Omega) / (points - 1), monodromy stability, "
             f"folds refined by `shoot_bifurcation_forced`); same process, alternating, best of {r['repeat']} each.", "",
             "| method | curve points | reached 2.2 | time [s] | time / point [ms] | fold 1 | fold 2 "
             "| fold errors vs shooting rtol 1e-13 |", "|---|---|---|---|---|---|---|---|"]
    ref = r["ref_folds"]

    def errs(vals):
        if len(vals) != len(ref):
            return "fold count differs"
        return ", ".join(f"{abs(v - w):.1e}" for v, w in zip(vals, ref))
    hbv = [f[0] for f in r["hb_folds"]]
    for name, t, n, ok, vals in (("HB continuation", r["hb_time"], r["hb_points"], r["hb_success"], hbv),
                                 ("shooting continuation", r["shoot_time"], r["shoot_points"],
                                  r["shoot_success"], r["shoot_folds"])):
        fv = " | ".join(f"{v:.12f}" for v in vals) if len(vals) == 2 else " | ".join(["-", "-"])
        lines.append(f"| {name} | {n} | {ok} | {t:.2f} | {1e3 * t / max(n, 1):.1f} | {fv} | {errs(vals)} |")
    lines += ["", f"shooting / HB time: {r['shoot_time'] / r['hb_time']:.2f}x (same process). Of the HB time, "
              f"{r['hb_verify_time']:.2f} s ({100 * r['hb_verify_time'] / r['hb_time']:.0f}%) is the re-integration "
              f"check of every point (`PeriodicSolution.verify`, DOP853 on the CasADi right-hand side); without it "
              f"the ratio would be {r['shoot_time'] / max(r['hb_time'] - r['hb_verify_time'], 1e-9):.2f}x. "
              f"Reference folds (shooting rtol 1e-13): {', '.join(f'{v:.12f}' for v in ref)}; HB stability "
              f"changes at curve points {r['hb_stable_changes']}, refined folds between points "
              f"{r['hb_fold_indices']} (index: between points index-1 and index)."]
    return "\n".join(lines)


def main():
    if "--frequency-response-only" in sys.argv:
        r = bench_frequency_response()
        print(r, flush=True)
        print(frequency_response_text(r))
        return
    rows = []
    for case in CASES:
        r = run_case(case)
        rows.append(r)
        print(r, flush=True)
    lines = ["Time to reach 1e-10 accuracy (period, relative; Duffing: initial state), best of 5, same "
             "guess for both methods. HB = `FourierCollocation(points=M).solve` (sparse/dense Newton); "
             "**HB cold** includes building the transcription from scratch (every cache cleared), "
             "**HB repeated** is the same call with the built functions cached (a second solve of the same "
             "problem and grid), **Newton only** reuses one transcription object. Shooting = "
             "`solve_ivp(DOP853)` on a plain numpy right-hand side + `fsolve` over one full "
             "period (CR3BP: y(0) = 0 fixed, residuals x, y, vx at T and the Jacobi constant), "
             "loosest integrator tolerance that reaches the target.", "",
             "| case | HB points | HB cold [s] | HB error | shooting rtol | shooting time [s] | shooting error "
             "| shooting / HB cold | HB repeated [s] | shooting / HB repeated | HB Newton only [s] "
             "| shooting / HB Newton | ref check |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        h, s = r.get("hb"), r.get("shoot")
        hs = f"{h[1]} | {h[0]:.4f} | {h[2]:.1e}" if h else "not reached | - | -"
        if s:
            ss = f"{s[1]:.0e} | {s[0]:.3f} | {s[2]:.1e}"
        elif r.get("shoot_last"):
            last = r["shoot_last"]
            ss = f"not reached ({last[1]:.0e}) | {last[0]:.3f} | {last[2]:.1e}"
        else:
            ss = "not reached | - | -"
        cells = []
        for key in ("hb_warm", "hb_newton"):
            v = r.get(key)
            cells.append(f"{v:.4f} | {s[0] / v:.1f}x" if v and s else (f"{v:.4f} | -" if v else "- | -"))
        ratio = f"{s[0] / h[0]:.1f}x" if h and s else "-"
        lines.append(f"| {r['name']} | {hs} | {ss} | {ratio} | {cells[0]} | {cells[1]} | {r['agree']:.1e} |")
    lines += ["", "`ref check`: the fine-grid HB reference against shooting at rtol 1e-13.",
              "", "Command: `MPLBACKEND=Agg python scripts/bench_periodic.py`"]
    fr = bench_frequency_response()
    print(fr, flush=True)
    lines += ["", "### frequency response: harmonic-balance vs shooting continuation", "", frequency_response_text(fr)]
    if "--no-families" not in sys.argv:  # whole halo families (Lyapunov -> halo -> NRHO): scripts/bench_halo.py
        import bench_halo
        halo = bench_halo.main(["--no-write"])  # its table goes into this section
        lines += ["", "### whole families: Lyapunov -> halo -> NRHO (scripts/bench_halo.py, same process)", "", halo]
    text = "\n".join(lines)
    print(text)
    if "--no-write" in sys.argv:
        return
    write_section("periodic", "## periodic: harmonic balance vs single shooting\n\n" + text + "\n\n" + NOTES)


NOTES = """Findings (shared, loaded machine: seconds vary between runs, read the ratios; six runs of the
final code gave cold ratios 7.9-9.1x, 8.5-9.9x, 5.3-6.0x and 4.1-9.5x for the four timed cases):

* The 5x target is met end to end, cold build included, on the smooth cases (Van der Pol
  mu = 1, Duffing) and on the stiffer mu = 3; against the symmetric half-period CR3BP shooting
  it is at the limit (4-10x, one run of six below 5x, when a load spike hit the HB timings:
  its Newton-only time doubled in that run).  Since the build
  rewrite the state-collocation Jacobian ``kron(D, I) - c blockdiag(df/dx)`` plus the
  period/parameter columns is assembled numerically from one small SX function of one node
  lifted with ``map(M)``; CasADi differentiates only the few remaining rows (events, fixed
  values, phase condition); small grids use dense single-threaded LU; built functions are
  cached per problem content, grid and form ("HB repeated").  Before the rewrite (same script,
  same session, previous `collocation.py`, best of 3) the cold ratios were 2.3x (Van der Pol mu = 1), 0.6x
  (mu = 3), 4.5x (Duffing) and 1.1x (CR3BP symmetric): ``ca.jacobian`` on the whole MX
  collocation graph was ~2/3 of the time, and on the loaded machine multi-threaded OpenBLAS
  occasionally made a single solve 10x slower.
* Closest to the limit: Duffing (5.3-6x) and the symmetric CR3BP shooting, where the
  baselines are cheap (one period of a mildly nonlinear forced oscillator; a half period with
  one unknown).  A cold build still costs ~3 ms (Problem.functions, the MX residual graph that
  IPOPT, continuation and the compare harness also use, the node derivative function), about
  as much as the Newton solve itself.  The shooting baseline uses a hand-written numpy
  right-hand side; with the library's CasADi right-hand side each shooting evaluation costs
  ~10x more.
* Full-period single shooting of the unstable Lyapunov orbit (largest multiplier ~2e3) from the
  same linearised guess does not converge; harmonic balance converges from it in 4 Newton steps.
* Frequency response (203 curve points each; shared machine at load 3.5-5 on 2 cores, so the
  five runs spread widely): HB continuation 7.7-20.7 s against shooting-based continuation
  13.4-31.3 s, ratio 1.37-2.56x (the two best-of-2 runs: 1.37x and 2.20x) in favour of harmonic balance (before f7ccc7f, which stacks the
  8 re-integration pieces of ``PeriodicSolution.verify`` into one DOP853 system, HB took 44-56 s
  and lost, 0.72-0.75x).  35-40% of the HB time is still that re-integration check of every
  curve point; without it the ratio would be 2.3-4.1x.  Both find the same folds; the HB
  refined folds agree with the tight shooting folds to 2e-14 (shooting at rtol 1e-11: 3e-12),
  and the HB stability changes exactly at the refined folds.
* Whole families (`scripts/bench_halo.py`, same process, load 3.6-4.7; three runs): from the
  Lyapunov branch point to the end of the family HB is 1.5-2.1x faster than shooting-based
  continuation without stability (1.9x in the run above, both families), and with stability at
  every orbit 1.5-2.3x on L1 but 0.76-0.96x on L2: Hill's method takes the dense eigenvalues of the
  (7 x 101)^2 Hill matrix of every Sundman-regularised orbit (30.6 s of 37.1 s), while shooting's
  monodromy costs one variational integration per orbit.  Locating the branch point is slower by
  HB (0.54-0.92x): the Lyapunov family is continued with detection on 61-101 points, while
  shooting bisects one scalar (the vertical trace) on symmetric half orbits.  Both routes agree:
  branch points to 2.9e-13 (L1) and 1.6e-12 (L2) in C, the end orbits to 1.9e-10 and 4.0e-11.
* The 9:2 NRHO: Sundman-regularised HB closes on 101 points (defect 2.4e-10, 0.18 s from the
  shooting orbit); plain Fourier collocation does not close even on 801 points (6.6e-6, 12.8 s).
* The halo symmetry (y, vx, vz odd in t) is not used to halve the unknowns: the Newton solves and
  re-integration checks are 14-22 % of the whole-family time (column "family"), so halving the
  harmonic-balance system would save at most that, while the dominant cost (Hill's method) does
  not shrink with it."""

if __name__ == "__main__":
    main()
