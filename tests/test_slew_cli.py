"""``spectraltraj slew`` via subprocess: exit codes, JSON record, bad input, forced failures."""
import json
import math
import os
import subprocess
import sys

import pytest

REQUIRED_KEYS = {"problem", "transcription", "grid", "attitude", "nodes", "segments", "tf", "success",
                 "status", "iterations", "solve_time_s", "max_defect", "final_attitude_error_deg"}


#: the installed console script
SCRIPT = os.path.join(os.path.dirname(sys.executable), "spectraltraj")


def _run(*args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([SCRIPT, "slew", *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=300)


def test_default_bilimoria_wie_solves_and_writes_json_and_png(tmp_path):
    r = _run("--json", "out.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rec = json.loads((tmp_path / "out.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["problem"] == "bilimoria-wie" and rec["success"] is True
    assert abs(rec["tf"] - 3.2430) < 2e-3
    assert rec["final_attitude_error_deg"] < 1e-3
    assert "t_f" in r.stdout and "3.24" in r.stdout
    png = tmp_path / "slew.png"  # default plot path
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, needle", [
    (["--inertia", "1,-2,1"], "positive definite"),
    (["--inertia", "1,2"], "--inertia expects 3 or 9 values"),
    (["--umax", "0"], "umax"),
    (["--axis", "0,0,0", "--angle", "90"], "axis"),
    (["--axis", "1,0,0"], "--axis and --angle must be given together"),
    (["--target-quaternion", "1,0.2,0,0"], "not a unit quaternion"),
    (["--nodes", "1"], "too small"),
    (["--nodes", "ten"], "--nodes expects an integer"),
    (["--attitude", "euler"], "invalid choice"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    r = _run(*args, "--no-plot", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0] and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_normalize_accepts_non_unit_quaternion(tmp_path):
    # 90 deg about z, scaled by 2: accepted with --normalize
    r = _run("--target-quaternion", "1.41421356,0,0,1.41421356", "--normalize", "--nodes", "12",
             "--json", "q.json", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    rec = json.loads((tmp_path / "q.json").read_text())
    assert rec["success"] and rec["problem"] == "rest-to-rest"
    # interpreted as 90 deg about z: eigenaxis time 2 sqrt(pi/2) for J = I, |u| <= 1; optimum below it
    assert rec["eigenaxis_tf"] == pytest.approx(2 * math.sqrt(math.pi / 2), rel=1e-12)
    assert 0.9 * rec["eigenaxis_tf"] < rec["tf"] < rec["eigenaxis_tf"]


@pytest.mark.parametrize("args", [["--max-iter", "1"], ["--tf-max", "3.0"]])
def test_ipopt_failure_exit_1_json_success_false(tmp_path, args):
    # max_iter=1 cannot converge; t_f <= 3.0 is below the optimum 3.2430 (infeasible)
    r = _run(*args, "--nodes", "16", "--json", "fail.json", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    rec = json.loads((tmp_path / "fail.json").read_text())
    assert REQUIRED_KEYS <= set(rec)
    assert rec["success"] is False and rec["status"] and rec["tf"] is None
    assert "FAILED" in r.stdout and rec["status"] in r.stdout
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "slew.png").exists()


#: Bilimoria-Wie optimum (switch-time shooting), problems.slew.BILIMORIA_WIE_TF_STAR
TF_STAR = 3.2430832775


@pytest.mark.parametrize("segments, coarse_tf, verdict", [
    # default 4 x 12 coarse solve, t_f 3.243261: the refinement improves on it
    ("4", 3.243261, "improved on the coarse solve (t_f 3.24326"),
    # issue 11: on 8 segments the refined t_f (3.243211) was worse than the coarse one and the message claimed
    # knots at the switches with two knots 0.013-0.016 s away; the coarse t_f 3.2430522 lies *below* the
    # optimum, and the message now says why the higher, re-integrated t_f replaces it
    ("8", 3.243052, "against the coarse solve (t_f 3.24305"),
])
def test_refine_reaches_the_optimum_and_says_what_happened(tmp_path, segments, coarse_tf, verdict):
    r = _run("--refine", "--segments", segments, "--json", "r.json", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    rec = json.loads((tmp_path / "r.json").read_text())
    assert rec["success"] and rec["refined"] and rec["segments"] == 6 and rec["free_knots"]
    assert abs(rec["tf"] - TF_STAR) < 1e-8, rec["tf"] - TF_STAR   # measured 1e-10
    assert rec["final_attitude_error_deg"] < 1e-6
    line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith("refined   :"))
    # the measured switch-knot distance, not a claim
    assert "every detected switch on a knot (" in line and "t_f 3.24308327" in line, line
    assert verdict in line, line
    if segments == "8":
        assert "whose re-integration does not confirm it" in line
    assert f"{coarse_tf:.6f}" in line
    assert "pass 1 fixed knots" in r.stdout and "pass 1 free knots" in r.stdout
    assert "stopped   : pass 1: every switch of the best solution sits on a knot" in r.stdout


# ---------------------------------------------------------------------- transcription catalogue and tolerance
# (issue 11: the options of `spectraltraj motion`, one copy in spectraltraj/cli/_common.py)
HISTORY_KEYS = {"pass", "segments", "degrees", "knots", "free_knots", "objective", "tf", "success", "status",
                "iterations", "error_estimate", "reintegration_error", "accepted", "action", "note"}


def test_tolerance_1e8_reaches_the_optimum(tmp_path):
    # default problem and mesh (Bilimoria-Wie, Birkhoff CGL 12 x 4): hp refinement from the coarse solve
    # (t_f 3.243261) to the switch-time-shooting optimum; measured -3.5e-10 and -1.4e-10 (two library
    # versions), 5 solves, 6-12 s
    r = _run("--tolerance", "1e-8", "--json", "t.json", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    rec = json.loads((tmp_path / "t.json").read_text())
    assert rec["success"] is True and rec["tolerance"] == 1e-8
    assert abs(rec["tf"] - TF_STAR) <= 1e-8, rec["tf"] - TF_STAR
    assert rec["error_estimate"] <= 1e-8 and rec["reintegration_error"] <= 1e-8, rec
    assert rec["final_attitude_error_deg"] < 1e-7           # verify(): measured 3.8e-9 deg
    hist = rec["history"]
    assert len(hist) >= 2 and all(HISTORY_KEYS <= set(h) for h in hist), hist
    assert hist[0]["action"] == "initial mesh" and abs(hist[0]["tf"] - 3.243261) < 1e-6, hist[0]
    assert hist[-1]["accepted"] and abs(hist[-1]["tf"] - rec["tf"]) < 1e-12
    assert "refinement: tolerance 1e-08, " in r.stdout and "initial mesh" in r.stdout
    assert f"t_f       : {rec['tf']:.10f}" in r.stdout
    assert not (tmp_path / "slew.png").exists()


def test_hermite_simpson_40_intervals(tmp_path):
    # local method, K = 40 intervals: t_f - t_f* measured +3.564e-4 (the bang-bang switches fall inside
    # intervals); the default Birkhoff 12 x 4 is +1.8e-4, trapezoidal K = 40 +2.9e-3
    r = _run("--transcription", "hermite-simpson", "--segments", "40", "--json", "hs.json", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    rec = json.loads((tmp_path / "hs.json").read_text())
    assert rec["success"] is True
    assert (rec["transcription"], rec["grid"], rec["nodes"], rec["intervals"], rec["segments"]) == \
        ("hermite-simpson", None, None, 40, 40)
    assert 3.4e-4 < rec["tf"] - TF_STAR < 3.7e-4, rec["tf"] - TF_STAR
    assert rec["final_attitude_error_deg"] < 1e-4           # measured 3.5e-5 deg
    assert "slew bilimoria-wie: hermite-simpson K=40 intervals attitude=quaternion" in r.stdout
    assert (tmp_path / "slew.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_tolerance_not_reached_exit_1_json_keeps_error_and_history(tmp_path):
    # one Hermite-Simpson pass on 20 intervals: error estimate 3.4e-3 > 1e-6
    r = _run("--transcription", "hermite-simpson", "--segments", "20", "--tolerance", "1e-6", "--max-passes", "1",
             "--json", "f.json", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    rec = json.loads((tmp_path / "f.json").read_text())
    assert rec["success"] is False and rec["tf"] is None and rec["max_defect"] is None
    assert rec["tolerance"] == 1e-6 and rec["error_estimate"] > 1e-6 and rec["reintegration_error"] > 1e-6
    assert rec["ipopt_status"] == "Solve_Succeeded" and "not reached" in rec["status"]
    assert len(rec["history"]) == 1 and rec["history"][0]["success"] is True
    assert abs(rec["last_iterate_tf"] - rec["history"][0]["tf"]) < 1e-12
    assert 3.2431 < rec["last_iterate_tf"] < 3.2436               # measured 3.2434658
    assert "FAILED    : tolerance 1e-06 not reached" in r.stdout and "best pass : t_f 3.24346" in r.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.json"]  # no plot of a non-solution


# in-process: every case is rejected before the problem is transcribed (the subprocess cases are in
# tests/test_cli_errors.py)
BAD_CATALOGUE = [
    (["--transcription", "hermite"], "--transcription"),
    (["--grid", "radau"], "--grid 'radau'"),
    (["--transcription", "trapezoidal", "--grid", "lgl"], "--grid does not apply to trapezoidal"),
    (["--transcription", "hermite-simpson", "--nodes", "4"], "--nodes does not apply"),
    (["--transcription", "trapezoidal", "--segments", "0"], "--segments (intervals) must be >= 1"),
    (["--transcription", "multiple-shooting", "--segments", "1001"], "--segments (intervals) must be <= 1000"),
    (["--transcription", "multiple-shooting", "--integrator", "euler"], "--integrator 'euler'"),
    (["--transcription", "lagrange", "--integrator", "rk4"], "--integrator applies to multiple-shooting only"),
    (["--transcription", "multiple-shooting", "--attitude", "velocity"], "--attitude velocity with"),
    (["--transcription", "hermite-simpson", "--free-knots"], "--free-knots applies to the pseudo-spectral"),
    (["--transcription", "multiple-shooting", "--refine"], "--refine applies to the pseudo-spectral"),
    (["--refine", "--tolerance", "1e-6"], "--refine and --tolerance"),
    (["--max-passes", "3"], "--max-passes needs --tolerance"),
    (["--tolerance", "1e-6", "--max-passes", "two"], "--max-passes expects an integer"),
    (["--tolerance", "nan"], "--tolerance must be finite"),
    (["--tolerance", "1"], "--tolerance is a relative error"),
    (["--tolerance", "x"], "--tolerance expects a number"),
]


@pytest.mark.parametrize("argv, needle", BAD_CATALOGUE, ids=[" ".join(a)[:60] for a, _ in BAD_CATALOGUE])
def test_catalogue_bad_input_in_process(tmp_path, monkeypatch, capsys, argv, needle):
    from spectraltraj.cli import main

    monkeypatch.chdir(tmp_path)
    rc = main(["slew", *argv, "--json", "out.json"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "", (rc, out, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("spectraltraj: error: ") and needle in lines[0], err
    assert not list(tmp_path.iterdir())


def test_help_lists_the_catalogue():
    r = subprocess.run([SCRIPT, "slew", "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr == ""
    for option in ("--transcription", "hermite-simpson", "multiple-shooting", "--grid", "lgr-flipped",
                   "--integrator", "cvodes", "--tolerance", "--max-passes", "--refine"):
        assert option in r.stdout, option
