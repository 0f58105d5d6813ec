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


def test_no_orbit_exit_1(tmp_path, capsys):
    js = tmp_path / "c.json"
    rc = main(["periodic", "--problem", "cr3bp-lyapunov", "--param", "jacobi=3.5", "--json", str(js)])
    assert rc == 1
    r = json.loads(js.read_text())
    assert r["success"] is False and "C(L1)" in r["reason"]
    assert r["floquet_multipliers"] is None
    assert "no periodic orbit" in capsys.readouterr().out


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
