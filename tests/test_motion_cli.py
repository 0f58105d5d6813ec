"""``spectraltraj motion``: exit codes, JSON record, PNG, path margins between nodes, bad input.

Most runs call :func:`spectraltraj.cli.main` in-process (no interpreter start-up per case);
the forced failure and one bad input go through the installed console script, so the real
program is covered end to end (exit code, no traceback).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from spectraltraj.cli import main

REQUIRED_KEYS = {"problem", "motion", "transcription", "grid", "nodes", "segments", "params", "tf",
                 "objective", "success", "status", "iterations", "solve_time_s", "build_time_s",
                 "max_defect", "final_position_error", "final_attitude_error_deg", "min_cone_margin_deg",
                 "min_los_margin_deg", "reference_tf"}

SCRIPT = os.path.join(os.path.dirname(sys.executable), "spectraltraj")
PNG = b"\x89PNG\r\n\x1a\n"


def _main(argv, capsys):
    rc = main(["motion", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _run(*args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([SCRIPT, "motion", *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300)


def test_decoupled_minimum_time_is_4(tmp_path, monkeypatch, capsys):
    # d = 4: translation 2 sqrt(d) = 4 > Bilimoria-Wie 3.2431, so t_f* = 4 exactly
    monkeypatch.chdir(tmp_path)
    rc, out, err = _main(["--problem", "decoupled", "--param", "distance=4", "--nodes", "20",
                          "--segments", "2", "--json", "dec.json"], capsys)
    assert rc == 0, out + err
    rec = json.loads((tmp_path / "dec.json").read_text())
    assert REQUIRED_KEYS <= set(rec), REQUIRED_KEYS - set(rec)
    assert rec["success"] is True and rec["problem"] == "decoupled"
    assert abs(rec["tf"] - 4.0) < 1e-6 and rec["reference_tf"] == 4.0
    assert rec["params"]["distance"] == 4.0
    assert (rec["motion"], rec["transcription"], rec["grid"], rec["nodes"], rec["segments"]) == \
        ("quaternion+position", "lagrange", "lgl", 20, 2)
    assert rec["min_cone_margin_deg"] is None and rec["min_los_margin_deg"] is None
    assert rec["max_defect"] < 1e-6 and rec["final_position_error"] < 1e-6
    assert "t_f       : 4.000000" in out and "plot      : motion.png" in out and err == ""
    png = tmp_path / "motion.png"  # default plot path
    assert png.read_bytes()[:8] == PNG and png.stat().st_size > 10_000


def test_docking_margins_and_representations_agree(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    recs = {}
    for motion, plot in (("quaternion+position", ["--plot", "dock.png"]), ("dualquat", ["--no-plot"])):
        rc, out, err = _main(["--problem", "docking", "--param", "tf=400", "--nodes", "16", "--segments", "2",
                              "--motion", motion, "--json", f"{motion}.json", *plot], capsys)
        assert rc == 0, out + err
        rec = recs[motion] = json.loads((tmp_path / f"{motion}.json").read_text())
        assert REQUIRED_KEYS <= set(rec)
        assert rec["success"] is True and rec["motion"] == motion   # (t_f = 400 is fixed: not checked)
        assert rec["min_cone_margin_deg"] >= 0.0 and rec["min_los_margin_deg"] >= 0.0
        assert rec["final_position_error"] < 1e-6 and rec["final_attitude_error_deg"] < 1e-6
        assert "margins   : cone >=" in out
    a, b = recs["quaternion+position"]["objective"], recs["dualquat"]["objective"]
    assert abs(a - b) <= 1e-5 * abs(a)
    assert a == pytest.approx(384.676163, rel=1e-8)  # measured, all seven representations agree to 1e-9
    assert (tmp_path / "dock.png").read_bytes()[:8] == PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dock.png", "dualquat.json",
                                                         "quaternion+position.json"]


def test_margin_violated_between_nodes_is_not_a_solution(tmp_path, monkeypatch, capsys):
    # minimum-time docking rides the line-of-sight bound: with the defaults (path constraints at
    # the nodes only, --path-points 0, no back-off) satisfied at the 16 x 2 nodes, violated by
    # 3.81 deg between them (measured, scaled by the default "auto"; 2.2 deg unscaled) -> a failure, not an answer
    monkeypatch.chdir(tmp_path)
    rc, out, err = _main(["--problem", "docking-min-time", "--json", "m.json"], capsys)
    assert rc == 1, out + err
    rec = json.loads((tmp_path / "m.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["success"] is False and rec["ipopt_status"] == "Solve_Succeeded"
    assert rec["status"].startswith("path constraint violated between nodes (LOS margin -")
    assert rec["min_los_margin_deg"] < -1e-6 and rec["min_cone_margin_deg"] >= 0.0
    assert rec["tf"] is None and rec["objective"] is None and rec["last_iterate_tf"] > 0
    assert "FAILED" in out and rec["status"] in out and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]  # no plot of a non-solution


@pytest.mark.slow
def test_docking_min_time_with_backoff_is_a_solution(tmp_path, monkeypatch, capsys):
    """With a 1 deg line-of-sight design margin (the NLP imposes 19 deg) on LGL 16 x 4 the
    between-node dips (below 0.6 deg measured without it) stay inside the specified 20 deg: a
    solution (measured with the default scaling="auto", which scales docking: t_f 255.761142, LOS
    margin >= 0.46 deg, cone >= 5.87 deg on the 2001-point re-check, final position error 2.1e-3 m,
    attitude 8.1e-3 deg; 108 iterations, about 25 s; unscaled another local optimum, 259.126112 in
    228 iterations)."""
    monkeypatch.chdir(tmp_path)
    rc, out, err = _main(["--problem", "docking-min-time", "--param", "los_backoff_deg=1", "--segments", "4",
                          "--json", "b.json", "--no-plot"], capsys)
    assert rc == 0, out + err
    rec = json.loads((tmp_path / "b.json").read_text())
    assert rec["success"] is True and rec["params"]["los_backoff_deg"] == 1.0
    assert rec["tf"] == pytest.approx(255.761142, rel=1e-6)
    assert 0.0 < rec["min_los_margin_deg"] < 1.0          # measured 0.46: the dips eat 0.54 deg of the 1
    assert rec["min_cone_margin_deg"] == pytest.approx(5.87, abs=0.01)
    assert rec["final_position_error"] < 1e-4 * rec["length_scale"]   # measured 2.1e-3 m of 98.6 m
    assert rec["final_attitude_error_deg"] < 0.01                       # measured 8.1e-3 deg


BW_TF = 3.2430832775   # Bilimoria-Wie optimum: the decoupled answer for 2 sqrt(d) below it


@pytest.mark.parametrize("distance, reference, bound, measured", [
    # d = 4: translation-limited, the one switch (t = 2) on a knot of K = 20: exact up to IPOPT's
    # bound relaxation (measured -1.7e-8); d = 1: Bilimoria-Wie's five switches between knots
    # (measured +3.8e-4 at K = 20; -2.4e-4 at K = 16, +3.6e-4 at K = 40: switch placement, not rate)
    (4.0, 4.0, 1e-7, -1.7e-8),
    (1.0, BW_TF, 1e-3, 3.8e-4),
])
def test_hermite_simpson_decoupled(tmp_path, monkeypatch, capsys, distance, reference, bound, measured):
    monkeypatch.chdir(tmp_path)
    rc, out, err = _main(["--problem", "decoupled", "--param", f"distance={distance}", "--transcription",
                          "hermite-simpson", "--segments", "20", "--json", "hs.json", "--no-plot"], capsys)
    assert rc == 0, out + err
    rec = json.loads((tmp_path / "hs.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["success"] is True and rec["reference_tf"] == reference
    assert abs(rec["tf"] - reference) < bound, rec["tf"] - reference
    assert (rec["transcription"], rec["grid"], rec["nodes"], rec["segments"], rec["intervals"]) == \
        ("hermite-simpson", None, None, 20, 20)
    assert "hermite-simpson K=20 intervals" in out and err == ""


def test_radau_and_gauss_grids_decoupled_d4(tmp_path, monkeypatch, capsys):
    # the switch (t = 2) on the knot of 2 x 16: both exact up to IPOPT's bound relaxation (measured
    # t_f - 4 = -2.7e-8 on both); the grid reaches the NLP (LGR: N collocation points per segment)
    monkeypatch.chdir(tmp_path)
    recs = {}
    for name, grid in (("lagrange", "lgr"), ("birkhoff", "lg")):
        rc, out, err = _main(["--problem", "decoupled", "--transcription", name, "--grid", grid,
                              "--json", f"{grid}.json", "--no-plot"], capsys)
        assert rc == 0, out + err
        rec = recs[grid] = json.loads((tmp_path / f"{grid}.json").read_text())
        assert (rec["transcription"], rec["grid"], rec["nodes"], rec["segments"]) == (name, grid, 16, 2)
        assert rec["success"] and abs(rec["tf"] - 4.0) < 1e-7, rec["tf"] - 4.0
        assert rec["final_position_error"] < 1e-9 and rec["final_attitude_error_deg"] < 1e-5
        assert f"{name} {grid} N=16 S=2" in out
    # 13 states (v, w, q, r), 6 controls, t_f; N = 16, S = 2.  Lagrange LGR: states at the N Radau
    # points and the end of each segment (2N + 1 in all), controls at the N collocation points;
    # Birkhoff LG: states at 0, the N Gauss points and 1 (2(N + 1) + 1), derivatives V and controls at
    # the N Gauss points
    assert recs["lgr"]["n_var"] == 13 * (2 * 16 + 1) + 6 * 2 * 16 + 1 == 622
    assert recs["lg"]["n_var"] == 13 * (2 * 17 + 1) + (13 + 6) * 2 * 16 + 1 == 1064


def test_local_methods_decoupled_d4(tmp_path, monkeypatch, capsys):
    # trapezoidal: second order in t_f (measured t_f - 4 = 0.040610 at K = 10, 0.010038 at K = 20) but
    # its re-integrated attitude misses the target by 2.02 / 0.52 deg (> 0.1): a failure, exit 1, the
    # iterate kept as last_iterate_tf; multiple shooting (RK4, 4 steps, piecewise-constant control):
    # the switch on a knot, exact up to IPOPT's bound relaxation (measured -3.6e-8 at K = 10)
    monkeypatch.chdir(tmp_path)
    errs = {}
    for name, k in (("trapezoidal", 10), ("trapezoidal", 20), ("multiple-shooting", 10)):
        rc, out, err = _main(["--problem", "decoupled", "--transcription", name, "--segments", str(k),
                              "--json", "r.json", "--no-plot"], capsys)
        rec = json.loads((tmp_path / "r.json").read_text())
        assert rec["intervals"] == k and rec["grid"] is None and rec["nodes"] is None
        if name == "trapezoidal":
            assert rc == 1 and rec["success"] is False and rec["tf"] is None, out + err
            assert rec["status"].startswith("re-integration disagrees with the solution: ")
            assert "final attitude error" in rec["status"] and "FAILED" in out
            errs[name, k] = rec["last_iterate_tf"] - 4.0
        else:
            assert rc == 0 and rec["success"] is True, out + err
            errs[name, k] = rec["tf"] - 4.0
    assert 0.0400 < errs["trapezoidal", 10] < 0.0412 and 0.0099 < errs["trapezoidal", 20] < 0.0102
    assert 3.9 < errs["trapezoidal", 10] / errs["trapezoidal", 20] < 4.2
    assert abs(errs["multiple-shooting", 10]) < 2e-7
    assert rec["integrator"] == "rk4" and "multiple-shooting K=10 intervals, rk4" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_tolerance_not_reached_exit_1_keeps_error_and_history(tmp_path, monkeypatch, capsys):
    # one pass cannot reach 1e-12 (the 2 x 16 LGL error estimate is ~1e-6): success false, the
    # reached errors and the pass history in the JSON and on stdout, exit 1, no plot
    monkeypatch.chdir(tmp_path)
    rc, out, err = _main(["--problem", "decoupled", "--tolerance", "1e-12", "--max-passes", "1",
                          "--json", "tol.json"], capsys)
    assert rc == 1, out + err
    rec = json.loads((tmp_path / "tol.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["success"] is False and rec["tf"] is None and rec["tolerance"] == 1e-12
    assert "tolerance" in rec["status"] and "1e-12" in rec["status"]
    assert 1e-12 < rec["error_estimate"] < 1e-3 and rec["reintegration_error"] > 1e-12
    (h,) = rec["history"]
    assert h["success"] is True and h["error_estimate"] == rec["error_estimate"]
    assert abs(rec["last_iterate_tf"] - 4.0) < 1e-6 and h["objective"] == pytest.approx(rec["last_iterate_tf"])
    assert "refinement: tolerance 1e-12, 1 pass" in out and "initial mesh" in out and "FAILED" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tol.json"]


def test_violation_text():
    from spectraltraj.cli.motion import _violation

    t = np.linspace(0.0, 10.0, 11)
    ok = dict(t=t, cone=np.ones(11), los=None, cone_nodes=1.0, los_nodes=None)
    assert _violation(ok) is None
    assert _violation(dict(ok, cone=np.full(11, -5e-7))) is None  # within the node tolerance
    cone = np.ones(11)
    cone[3] = -2.1
    assert _violation(dict(ok, cone=cone)) == "path constraint violated between nodes (cone margin -2.1 deg at t = 3)"
    assert "at the nodes" in _violation(dict(ok, cone=cone, cone_nodes=-2.1))


def test_ipopt_failure_exit_1_json_success_false(tmp_path):
    r = _run("--problem", "docking", "--max-iter", "1", "--json", "fail.json", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    rec = json.loads((tmp_path / "fail.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["success"] is False and rec["status"] == "Maximum_Iterations_Exceeded" and rec["tf"] is None
    assert rec["max_defect"] is None and rec["min_cone_margin_deg"] is None
    assert "FAILED" in r.stdout and rec["status"] in r.stdout
    assert "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fail.json"]


MISSING = "{tmp}/no-such-dir/out"
DEC = ["--problem", "decoupled"]
BAD = [
    ([], "--problem"),
    (["--problem", "foo"], "--problem 'foo'"),
    (["--problem", ""], "--problem"),
    (DEC + ["--param", "distance"], "--param"),
    (DEC + ["--param", "mass=1"], "'mass'"),
    (["--problem", "docking-min-time", "--param", "tf=300"], "'tf'"),
    (DEC + ["--param", "distance=abc"], "distance=abc"),
    (DEC + ["--param", "distance=1,2"], "distance=1,2"),
    (DEC + ["--param", "distance=inf"], "distance"),
    (DEC + ["--param", "distance=-1"], "`distance`"),
    (DEC + ["--param", "distance=1e9"], "`distance`"),
    (DEC + ["--param", "distance=4", "--param", "distance=5"], "distance"),
    (["--problem", "docking", "--param", "tf=10"], "`tf`"),
    (["--problem", "helix-tracking", "--param", "amax=0"], "`amax`"),
    (DEC + ["--nodes", "1"], "--nodes"),
    (DEC + ["--nodes", "x"], "--nodes"),
    (DEC + ["--nodes", "100000"], "--nodes"),
    (DEC + ["--segments", "0"], "--segments"),
    (DEC + ["--motion", "foo"], "--motion"),
    (DEC + ["--motion", "vector:foo:2"], "--motion"),
    (DEC + ["--grid", "foo"], "--grid"),
    (DEC + ["--transcription", "foo"], "--transcription"),
    (DEC + ["--max-iter", "x"], "--max-iter"),
    (DEC + ["--path-points", "-1"], "--path-points"),
    (DEC + ["--path-points", "65"], "--path-points"),
    (DEC + ["--path-points", "x"], "--path-points"),
    (DEC + ["--transcription", "trapezoidal", "--path-points", "2"], "--path-points"),
    (["--problem", "docking-min-time", "--param", "los_backoff_deg=6"], "`los_backoff_deg`"),
    (DEC + ["--json", MISSING + ".json"], "--json"),
    (DEC + ["--json", ""], "--json"),
    (DEC + ["--plot", MISSING + ".png", "--json", "out.json"], "--plot"),
    (DEC + ["--plot", "out.foo"], "--plot"),
    (DEC + ["--json", MISSING + ".json", "--nodes", "1"], "--json"),  # paths are checked first
    # ---- transcription catalogue and mesh refinement (issue 11)
    (DEC + ["--transcription", "hermite"], "--transcription"),
    (DEC + ["--transcription", "trapezoidal", "--grid", "lgl"], "--grid"),
    (DEC + ["--transcription", "hermite-simpson", "--grid", "lgr"], "--grid"),
    (DEC + ["--transcription", "hermite-simpson", "--nodes", "4"], "--nodes"),
    (DEC + ["--transcription", "trapezoidal", "--segments", "0"], "--segments"),
    (DEC + ["--transcription", "multiple-shooting", "--segments", "-3"], "--segments"),
    (DEC + ["--transcription", "multiple-shooting", "--motion", "matrix"], "--motion matrix"),
    (DEC + ["--transcription", "multiple-shooting", "--motion", "velocity"], "--motion velocity"),
    (DEC + ["--transcription", "multiple-shooting", "--integrator", "euler"], "--integrator"),
    (DEC + ["--transcription", "lagrange", "--integrator", "rk4"], "--integrator"),
    (DEC + ["--grid", "radau"], "--grid"),
    (DEC + ["--transcription", "birkhoff", "--grid", "lgg"], "--grid"),
    (DEC + ["--tolerance", "0"], "--tolerance"),
    (DEC + ["--tolerance=-1e-6"], "--tolerance"),
    (DEC + ["--tolerance", "1e-14"], "--tolerance"),
    (DEC + ["--tolerance", "nan"], "--tolerance"),
    (DEC + ["--tolerance", "x"], "--tolerance"),
    (DEC + ["--tolerance", "1e-6", "--max-passes", "0"], "--max-passes"),
    (DEC + ["--tolerance", "1e-6", "--max-passes", "two"], "--max-passes"),
    (DEC + ["--max-passes", "3"], "--max-passes"),
    (DEC + ["--json", MISSING + ".json", "--tolerance", "0"], "--json"),
]


@pytest.mark.parametrize("argv, needle", BAD, ids=[" ".join(a)[:60] or "<none>" for a, _ in BAD])
def test_bad_input_one_line_exit_2(tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    rc, out, err = _main(argv, capsys)
    assert rc == 2, (rc, out, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("spectraltraj: error: "), err
    assert needle in lines[0], (needle, lines[0])
    assert out == "" and not list(tmp_path.iterdir())  # nothing solved, nothing written


def test_bad_input_console_script(tmp_path):
    r = _run("--problem", "decoupled", "--param", "distance=0", "--json", "x.json", cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().count("\n") == 0 and "`distance`" in r.stderr and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())


def test_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["motion", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: spectraltraj motion")
    for option in ("--problem", "--param", "--motion", "--no-plot", "docking-min-time", "--tolerance",
                   "--max-passes", "--integrator", "hermite-simpson", "multiple-shooting", "lgr-flipped",
                   "--path-points"):
        assert option in out
