"""``spectraltraj periodic`` command line: results, JSON keys, bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest

from problems.periodic import VDP_MU1_PERIOD, torque_free_period
from spectraltraj.cli import main

KEYS = {"problem", "params", "points", "period", "amplitude", "residual", "success", "floquet_multipliers",
        "stable"}


def test_vanderpol_json_and_plot(tmp_path, capsys):
    js, png = tmp_path / "v.json", tmp_path / "v.png"
    rc = main(["periodic", "--problem", "vanderpol", "--param", "mu=1", "--harmonics", "30",
               "--json", str(js), "--plot", str(png)])
    assert rc == 0
    r = json.loads(js.read_text())
    assert KEYS <= set(r)
    assert r["success"] is True and r["points"] == 61 and r["problem"] == "vanderpol"
    assert abs(r["period"] - VDP_MU1_PERIOD) / VDP_MU1_PERIOD < 1e-9
    assert abs(r["amplitude"] - 2.00861986087484) < 1e-8
    mult = np.array([complex(a, b) for a, b in r["floquet_multipliers"]])
    assert np.min(np.abs(mult - 1)) < 1e-8 and r["stable"] is True
    assert png.stat().st_size > 1000
    assert "period 6.6632868593" in capsys.readouterr().out


def test_torque_free_params(tmp_path):
    js = tmp_path / "t.json"
    rc = main(["periodic", "--problem", "torque-free", "--param", "inertia=1,2,3", "--param", "omega0=0.3,0.2,1",
               "--points", "51", "--json", str(js)])
    assert rc == 0
    r = json.loads(js.read_text())
    T = torque_free_period((1, 2, 3), (0.3, 0.2, 1))
    assert r["success"] and abs(r["period"] - T) / T < 1e-10


def test_duffing_continuation_branch(tmp_path):
    js, png = tmp_path / "d.json", tmp_path / "d.png"
    rc = main(["periodic", "--problem", "duffing", "--continue", "Omega=1.0:1.4", "--steps", "8",
               "--points", "21", "--json", str(js), "--plot", str(png)])
    assert rc == 0
    r = json.loads(js.read_text())
    assert r["success"] and len(r["folds"]) == 2
    br = r["branch"]
    assert len(br) > 10 and all(KEYS <= set(p) for p in br)
    om = [p["params"]["Omega"] for p in br]
    assert om[0] == 1.0 and abs(om[-1] - 1.4) < 1e-12
    assert {p["stable"] for p in br} == {True, False}
    assert png.stat().st_size > 1000


def test_jacobi_without_orbit_on_the_family_exit_2(tmp_path, capsys):
    # the issue: "a Jacobi constant with no orbit on the requested family: one line naming the argument, exit 2"
    js = tmp_path / "c.json"
    rc = main(["periodic", "--problem", "cr3bp-lyapunov", "--param", "jacobi=3.5", "--json", str(js)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "`jacobi` = 3.5" in err and "C(L1)" in err
    assert not js.exists()  # nothing written for a usage error


@pytest.mark.parametrize("argv,needle", [
    (["--problem", "nope"], "valid: vanderpol, duffing, cr3bp-lyapunov, torque-free, gravity-gradient"),
    (["--problem", "duffing", "--param", "foo=1"], "valid: zeta, kappa, gamma, P, Omega, branch"),
    (["--problem", "vanderpol", "--param", "mu"], "NAME=VALUE"),
    (["--problem", "vanderpol", "--param", "mu=-1"], "mu"),
    (["--problem", "vanderpol", "--continue", "zeta=1:2"], "valid: mu"),
    (["--problem", "vanderpol", "--continue", "mu=1"], "NAME=START:STOP"),
    (["--problem", "vanderpol", "--points", "x"], "integer"),
    (["--problem", "vanderpol", "--points", "5", "--harmonics", "2"], "not allowed"),
])
def test_bad_input_exit_2(argv, needle, capsys):
    rc = main(["periodic"] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err


def test_console_script_no_traceback():
    r = subprocess.run([sys.executable, "-m", "spectraltraj.cli", "periodic", "--problem", "torque-free",
                        "--param", "inertia=1,1,2"], capture_output=True, text=True)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and "no periodic orbit" in r.stdout


# ----------------------------------------------------------------------------- families (issue 12)
def test_duffing_frequency_response_folds_and_backbone(tmp_path, capsys):
    """``--continue Omega=...`` on the forced Duffing: the frequency response with both folds refined
    (equal to shooting-based fold refinement to 1e-8), stability changing at them, the backbone."""
    from problems.periodic import shoot_forced
    from problems.shooting import duffing_system, shoot_bifurcation_forced

    js, png = tmp_path / "f.json", tmp_path / "f.png"
    rc = main(["periodic", "--problem", "duffing", "--continue", "Omega=0.8:2.2", "--steps", "30",
               "--points", "21", "--json", str(js), "--plot", str(png)])
    assert rc == 0
    r = json.loads(js.read_text())
    folds = [b for b in r["bifurcations"] if b["type"] == "fold"]
    assert len(folds) == 2 and all(b["refined"] for b in folds)
    for b in folds:  # independent: single shooting + det(Phi - I) = 0 in (x0, Omega)
        ref = shoot_bifurcation_forced(duffing_system(), b["initial_state"], b["value"] + 1e-3,
                                       lambda w: 2 * np.pi / w, kind="fold")
        assert ref["residual"] < 1e-9
        assert abs(ref["value"] - b["value"]) < 1e-10, (ref["value"], b["value"])  # measured ~1e-13
    stable = np.array([p["stable"] for p in r["branch"]])
    changes = np.flatnonzero(stable[1:] != stable[:-1])
    assert len(changes) == 2  # the middle branch between the folds, and nowhere else
    for i, b in zip(changes, sorted(folds, key=lambda b: b["index"])):
        assert b["index"] == i + 1  # the refined fold lies between the two points where stability changes
    fr = r["frequency_response"]
    assert fr["backbone_success"] and len(fr["backbone"]) > 3
    # a response point against single shooting: max |q| to 1e-8
    p = r["branch"][len(r["branch"]) // 4]
    w = p["params"]["Omega"]
    rhs = lambda t, x: [x[1], 0.18 * np.cos(w * t) - 0.05 * x[1] - x[0] - 0.1 * x[0] ** 3]
    x0, defect, amax = shoot_forced(rhs, [p["amplitude"], 0.0], 2 * np.pi / w)
    # shoot_forced samples max |q| on 4001 points (low by ~5e-7 here): maximise the dense output
    from scipy.integrate import solve_ivp
    from scipy.optimize import minimize_scalar
    orbit = solve_ivp(rhs, (0, 2 * np.pi / w), x0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
    tt = np.linspace(0, 2 * np.pi / w, 4001)
    k = int(np.argmax(np.abs(orbit.sol(tt)[0])))
    best = minimize_scalar(lambda t: -abs(orbit.sol(t)[0]), bounds=(tt[max(k - 1, 0)], tt[min(k + 1, 4000)]),
                           method="bounded", options={"xatol": 1e-12})
    assert defect < 1e-10 and abs(-best.fun - p["amplitude"]) < 1e-8 and amax <= -best.fun + 1e-15
    assert png.stat().st_size > 1000
    assert "fold at" in capsys.readouterr().out


@pytest.mark.parametrize("argv,needle", [
    (["--problem", "vanderpol", "--switch-branch"], "--switch-branch needs --continue"),
    (["--problem", "vanderpol", "--continue", "mu=1:-1"], "--continue STOP mu=-1.0: Expected `mu` > 0"),
    (["--problem", "cr3bp-lyapunov", "--continue", "jacobi=3.17:3.20"], "--continue STOP jacobi=3.2 leaves the family"),
    (["--problem", "cr3bp-halo", "--param", "jacobi=3.18", "--continue", "jacobi=3.18:3.15"], "`jacobi` < 3.17435"),
    (["--problem", "duffing", "--continue", "Omega=-1:2"], "Omega"),
    (["--problem", "cr3bp-lyapunov", "--param", "libration=L3"], "libration"),
    (["--problem", "cr3bp-halo", "--param", "family=eastern", "--param", "jacobi=3.1"], "family"),
    (["--problem", "cr3bp-halo", "--param", "jacobi=3.1", "--param", "period=2.7"], "exactly one"),
])
def test_family_bad_input_exit_2(argv, needle, capsys):
    rc = main(["periodic"] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and needle in err


def test_switch_without_branch_point_exit_1_branch_kept(tmp_path, capsys):
    js = tmp_path / "v.json"
    rc = main(["periodic", "--problem", "vanderpol", "--continue", "mu=1:1.2", "--steps", "3", "--points", "81",
               "--switch-branch", "--json", str(js)])
    assert rc == 1
    r = json.loads(js.read_text())
    assert r["success"] is False and "no branch point or period doubling" in r["reason"]
    assert len(r["branch"]) >= 3 and abs(r["branch"][-1]["params"]["mu"] - 1.2) < 1e-12
    assert "FAILED" in capsys.readouterr().out


def test_halo_orbit_json_against_differential_correction(tmp_path):
    """``--problem cr3bp-halo``: the orbit the HB route gives (Lyapunov family, branch point,
    switch, continuation) against differential correction at the x-z crossing."""
    from problems.cr3bp import shoot_halo
    js = tmp_path / "h.json"
    rc = main(["periodic", "--problem", "cr3bp-halo", "--param", "libration=L1", "--param", "family=northern",
               "--param", "jacobi=3.15", "--json", str(js)])
    assert rc == 0
    r = json.loads(js.read_text())
    assert {"period", "jacobi", "initial_state", "stability_index", "floquet_multipliers", "success"} <= set(r)
    assert r["success"] is True and r["jacobi"] == 3.15
    s0 = np.array(r["initial_state"])
    assert s0.shape == (6,) and abs(s0[1]) < 1e-12  # the x-z plane crossing
    ref, T = shoot_halo(s0, jacobi=3.15)
    assert abs(T - r["period"]) < 1e-9 and np.max(np.abs(ref - s0)) < 1e-9
    nu = np.array(r["stability_index"])
    assert nu[0] > 100 and abs(nu[1]) < 1  # one hyperbolic, one elliptic pair (L1 halo at C = 3.15)


def test_halo_family_by_switching_from_the_command_line(tmp_path):
    """``--switch-branch`` on the spatial L1 Lyapunov family: the branch point against the
    shooting monodromy value (trace of the vertical block = 2), the switched family is a halo."""
    from problems.cr3bp import lyapunov_halo_bifurcation
    js = tmp_path / "h.json"
    rc = main(["periodic", "--problem", "cr3bp-lyapunov", "--param", "libration=L1", "--param", "spatial=1",
               "--continue", "jacobi=3.18:3.16", "--steps", "6", "--switch-branch", "--json", str(js)])
    assert rc == 0
    r = json.loads(js.read_text())
    bp = [b for b in r["bifurcations"] if b["type"] == "branch-point"]
    assert len(bp) == 1 and bp[0]["refined"]
    ref = lyapunov_halo_bifurcation(libration="L1")["jacobi"]
    assert abs(bp[0]["value"] - ref) < 1e-10  # measured 2.9e-13
    sw = r["switched"]
    assert sw["success"] and sw["family"] in ("northern", "southern")
    assert abs(sw["branch"][-1]["params"]["jacobi"] - 3.16) < 1e-12 and len(sw["branch"][-1]["stability_index"]) == 2


def test_halo_jacobi_above_the_branch_point_exit_2(capsys):
    rc = main(["periodic", "--problem", "cr3bp-halo", "--param", "libration=L1", "--param", "jacobi=3.18"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "`jacobi` < 3.17435195" in err


def test_rossler_period_doubling_and_doubled_branch(tmp_path):
    """``--switch-branch`` at the Rossler period doubling: the point against shooting
    (det(Phi + I) = 0), the switched branch has twice the period."""
    from problems.rossler import rossler_period_doubling
    js, png = tmp_path / "r.json", tmp_path / "r.png"
    rc = main(["periodic", "--problem", "rossler", "--param", "c=2.6", "--continue", "c=2.6:3.0", "--steps", "8",
               "--switch-branch", "--json", str(js), "--plot", str(png)])
    assert rc == 0
    r = json.loads(js.read_text())
    pd = [b for b in r["bifurcations"] if b["type"] == "period-doubling"]
    assert len(pd) == 1 and pd[0]["refined"]
    c, _, T, mult, res = rossler_period_doubling(pd[0]["initial_state"], pd[0]["period"], pd[0]["value"] + 1e-3)
    assert res < 1e-9 and abs(c - pd[0]["value"]) < 1e-8 and abs(T - pd[0]["period"]) < 1e-8
    sw = r["switched"]
    assert sw["success"] and sw["at"]["type"] == "period-doubling"
    doubled = sw["branch"][-1]
    assert abs(doubled["params"]["c"] - 3.0) < 1e-12
    assert abs(sw["branch"][0]["period"] / pd[0]["period"] - 2) < 1e-3  # starts as the doubled orbit
    assert png.stat().st_size > 1000
