"""User mistakes on the command line: one line on stderr naming the argument, exit 2, no traceback.

Every case runs the real program in a subprocess (alternately ``python -m spectraltraj.cli`` and
the installed ``spectraltraj`` console script) in an empty directory and checks: exit code 2,
exactly one non-empty stderr line that starts with ``spectraltraj: error:`` and names the offending
argument, nothing that looks like a traceback, and no file left behind.  All cases are rejected
before any solve, so the table runs in a few tens of seconds.
"""
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

SCRIPT = pathlib.Path(sys.executable).with_name("spectraltraj")
LAUNCHERS = {"module": [sys.executable, "-m", "spectraltraj.cli"], "script": [str(SCRIPT)]}
DI = ["compare", "--problem", "double-integrator", "--transcriptions", "lagrange:cgl", "--nodes", "8"]
BW = ["compare", "--problem", "bilimoria-wie", "--transcriptions", "lagrange:cgl", "--nodes", "8"]
VDP = ["periodic", "--problem", "vanderpol"]
HELIX = ["interp", "--case", "helix", "--basis", "chebyshev", "--scheme", "matrix"]
MISSING = "{tmp}/no-such-dir/out"  # a path inside a directory that does not exist

# (argv, text the single error line must contain: the offending argument or value)
CASES = [
    (["foo"], "foo"),
    # ---- slew (all rejected before the solve)
    (["slew", "--nodes", "100000"], "--nodes"),
    (["slew", "--max-iter", "100000000000000000000"], "--max-iter"),
    (["slew", "--perturbation=-0.1"], "--perturbation"),
    (["slew", "--perturbation", "1e300"], "--perturbation"),
    (["slew", "--initial-rate", "1e300,0,0"], "--initial-rate"),
    (["slew", "--nodes", "8,x"], "--nodes"),
    (["slew", "--nodes", "0"], "--nodes"),
    (["slew", "--nodes", "1"], "nodes"),
    (["slew", "--segments", "0"], "--segments"),
    (["slew", "--inertia", "1,2"], "--inertia"),
    (["slew", "--inertia", "1,2,x"], "--inertia"),
    (["slew", "--inertia=-1,1,1"], "inertia"),
    (["slew", "--inertia", "1,2,3,4,5,6,7,8,9"], "inertia"),
    (["slew", "--inertia", "é,ü,ß"], "--inertia"),
    (["slew", "--axis", "1,0,0"], "--angle"),
    (["slew", "--axis", "0,0,0", "--angle", "90"], "axis"),
    (["slew", "--axis", "1,0", "--angle", "90"], "--axis"),
    (["slew", "--axis", "1,0,0", "--angle", "inf"], "--angle"),
    (["slew", "--axis", "1,0,0", "--angle", "90", "--target-quaternion", "1,0,0,0"], "--target-quaternion"),
    (["slew", "--target-quaternion", "1,1,1,1"], "target_quaternion"),
    (["slew", "--target-quaternion", "0,0,0,0", "--normalize"], "target_quaternion"),
    (["slew", "--initial-quaternion", "1,0,0"], "--initial-quaternion"),
    (["slew", "--initial-rate", "nan,0,0"], "--initial-rate"),
    (["slew", "--umax", "0"], "umax"),
    (["slew", "--rate-max", "-1"], "rate_max"),
    (["slew", "--tf-max", "0"], "tf_max"),
    (["slew", "--transcription", "foo"], "--transcription"),
    (["slew", "--attitude", "foo"], "--attitude"),
    (["slew", "--refine-nodes", "1"], "--refine-nodes"),
    (["slew", "--seed", "-1"], "--seed"),
    (["slew", "--max-iter", "x"], "--max-iter"),
    (["slew", "--json", MISSING + ".json", "--nodes", "0"], "--json"),  # paths are checked first
    (["slew", "--json", "/proc/x.json", "--max-iter", "0"], "--json"),  # one line, but after the solve
    (["slew", "--bogus"], "--bogus"),
    # ---- periodic
    (["periodic"], "--problem"),
    (["periodic", "--problem", "foo"], "vanderpol"),
    (["periodic", "--problem", ""], "unknown problem"),
    (VDP + ["--param", "mu"], "--param"),
    (VDP + ["--param", "nu=1"], "nu"),
    (VDP + ["--param", "mu=abc"], "mu=abc"),
    (VDP + ["--param", "mu=1,2"], "mu=1,2"),
    (VDP + ["--param", "mu=-1"], "mu"),
    (["periodic", "--problem", "torque-free", "--param", "inertia=1,2"], "inertia"),
    (["periodic", "--problem", "torque-free", "--param", "omega0=0,0,0"], "omega0"),
    (["periodic", "--problem", "gravity-gradient", "--param", "e=1.5"], "`e`"),
    (VDP + ["--harmonics", "0"], "--harmonics"),
    (VDP + ["--points", "8,x"], "--points"),
    (VDP + ["--points", "2"], "points"),
    (VDP + ["--points", "100000000000000000000"], "--points"),
    (VDP + ["--harmonics", "3", "--points", "7"], "--points"),
    (VDP + ["--continue", "mu=1"], "--continue"),
    (VDP + ["--continue", "mu=1:inf"], "--continue"),
    (VDP + ["--continue", "nu=1:2"], "nu"),
    (VDP + ["--continue", "mu=1:2", "--steps", "0"], "--steps"),
    (VDP + ["--form", "foo"], "--form"),
    (VDP + ["--json", MISSING + ".json"], "--json"),
    (VDP + ["--json", "/proc/x.json"], "--json"),
    (VDP + ["--json", ""], "--json"),
    (VDP + ["--plot", MISSING + ".png"], "--plot"),
    (VDP + ["--plot", "out.foo"], "--plot"),
    (VDP + ["--continue", "mu=1:1.2", "--plot", "/proc/x.png", "--json", "out.json"], "--plot"),
    # ---- interp
    (["interp"], "--case"),
    (["interp", "--case", "foo", "--basis", "chebyshev", "--scheme", "matrix"], "--case"),
    (["interp", "--case", "helix", "--basis", "foo", "--scheme", "matrix"], "--basis"),
    (["interp", "--case", "helix", "--basis", "chebyshev", "--scheme", "foo"], "--scheme"),
    (HELIX + ["--nodes", "8,x"], "--nodes"),
    (HELIX + ["--nodes", "100000000000000000000"], "N = 100000000000000000000"),
    (HELIX + ["--nodes", "8", "--family", "sine"], "--family"),
    (HELIX[:-1] + ["vector", "--nodes", "8", "--family", "foo"], "family"),
    (HELIX[:-1] + ["vector", "--nodes", "8", "--m", "0"], "`m`"),
    (["interp", "--case", "helix", "--basis", "fourier", "--scheme", "matrix", "--nodes", "8"], "fourier"),
    (["interp", "--case", "helix", "--basis", "bspline", "--scheme", "matrix", "--nodes", "2"], "degree"),
    (HELIX + ["--nodes", "8", "--json", MISSING + ".json"], "--json"),
    (HELIX + ["--nodes", "8", "--json", "/proc/x.json"], "--json"),
    (HELIX + ["--nodes", "8", "--plot", "/proc/x.png", "--json", "out.json"], "--plot"),
    (HELIX + ["--nodes", "8", "--plot", "out.foo"], "--plot"),
    (HELIX + ["--nodes", "8", "--json", ""], "--json"),
    # ---- compare
    (["compare"], "--problem"),
    (["compare", "--problem", "foo"], "double-integrator"),
    (DI[:4] + ["foo"] + DI[5:], "foo"),
    (DI[:4] + ["lagrange:foo"] + DI[5:], "foo"),
    (DI[:4] + [","] + DI[5:], "transcriptions"),
    (DI[:-1] + ["8,x"], "nodes"),
    (DI + ["--attitude", "quaternion"], "attitude"),
    (BW + ["--attitude", "foo"], "attitude"),
    (DI + ["--param", "foo=1"], "foo"),
    (DI + ["--param", "distance"], "--param"),
    (DI + ["--param", "=1"], "--param"),
    (DI + ["--param", "distance=abc"], "distance=abc"),
    (DI + ["--param", "amax=0"], "amax"),
    (["compare", "--problem", "torque-free", "--param", "omega0=[0,0,0]"], "omega0"),
    (DI + ["--jobs", "0"], "--jobs"),
    (DI + ["--jobs", "2", "--dask", "local"], "--dask"),
    (DI + ["--workers", "0", "--dask", "local"], "--workers"),
    (DI + ["--timeout", "nan"], "--timeout"),
    (DI + ["--reference", "inf"], "--reference"),
    (DI + ["--dask", "tcp://127.0.0.1:1", "--dask-timeout", "-1"], "--dask-timeout"),
    (DI + ["--dask", "tcp://127.0.0.1:1", "--dask-timeout", "1", "--json", "out.json", "--table", "t.md",
           "--plot-dir", "figs"], "tcp://127.0.0.1:1"),
    (DI + ["--dask", "", "--json", "out.json"], "Dask"),
    (DI + ["--json", "/proc/x.json"], "--json"),
    (DI + ["--json", "out.json", "--table", "/proc/x.md"], "--table"),
    (DI + ["--plot-dir", "/proc/figs"], "--plot-dir"),
    (DI + ["--json", ""], "--json"),
    (DI[:4] + ["hermite-simpson:lgl"] + DI[5:], "hermite-simpson"),
    (DI + ["--tolerance", "-1"], "--tolerance"),
    # ---- motion: transcription catalogue and mesh refinement
    # (the other motion cases run in-process in test_motion_cli.py)
    (["motion", "--problem", "decoupled", "--tolerance", "1e-14", "--json", "out.json"], "--tolerance"),
    # ---- slew: transcription catalogue and mesh refinement (more cases in-process in test_slew_cli.py)
    (["slew", "--tolerance", "0", "--json", "out.json"], "--tolerance"),
    (["slew", "--tolerance", "1e-14"], "--tolerance"),
    (["slew", "--tolerance", "1e-6", "--max-passes", "0", "--json", "out.json"], "--max-passes"),
    (["slew", "--transcription", "hermite-simpson", "--grid", "lg"], "--grid"),
    (["slew", "--integrator", "cvodes", "--json", "out.json"], "--integrator"),
    (["slew", "--transcription", "multiple-shooting", "--attitude", "matrix"], "--attitude matrix"),
]

# Known bugs of spectraltraj/cli/slew.py (reported; remove the mark when fixed): an output path
# is only used after the solve, so a bad one gives a traceback (or a silently wrong file).
SLEW_BUGS = [
    (["slew", "--plot", MISSING + ".png", "--json", "out.json"], "--plot"),
    (["slew", "--plot", "out.foo"], "--plot"),
    (["slew", "--json", ""], "--json"),
]


def _run(launcher, argv, cwd, timeout=60):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(LAUNCHERS[launcher] + argv, capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout)


def _check_usage_error(res, needle, cwd):
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr and 'File "' not in res.stderr, res.stderr
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("spectraltraj: error: "), lines[0]
    assert needle in lines[0], (needle, lines[0])
    assert sorted(p.name for p in pathlib.Path(cwd).iterdir()) == [], "output written despite the error"


def _ids(cases):
    return [" ".join(a)[:70] or "<empty>" for a, _ in cases]


@pytest.mark.parametrize("index, argv, needle", [(i, a, n) for i, (a, n) in enumerate(CASES)],
                         ids=_ids(CASES))
def test_usage_error_is_one_line_exit_2(tmp_path, index, argv, needle):
    launcher = "module" if index % 2 == 0 else "script"  # both entry points, half the cost each
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    res = _run(launcher, argv, tmp_path)
    _check_usage_error(res, needle, tmp_path)


@pytest.mark.parametrize("argv, needle", SLEW_BUGS, ids=_ids(SLEW_BUGS))
def test_slew_output_paths_checked_before_solve(tmp_path, argv, needle):
    # --max-iter 0: no real solve; a fixed CLI rejects the path before building the NLP
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv] + ["--max-iter", "0"]
    res = _run("module", argv, tmp_path)
    _check_usage_error(res, needle, tmp_path)


@pytest.mark.parametrize("launcher", sorted(LAUNCHERS))
@pytest.mark.parametrize("command", [[], ["slew"], ["periodic"], ["interp"], ["compare"]])
def test_help_exits_0(tmp_path, launcher, command):
    res = _run(launcher, command + ["--help"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert res.stdout.startswith("usage: spectraltraj " + " ".join(command)), res.stdout[:200]
    for option in {"slew": "--target-quaternion", "periodic": "--continue", "interp": "--scheme",
                   "compare": "--dask", "": "compare"}[" ".join(command)].split():
        assert option in res.stdout


def test_failed_solve_is_exit_1_and_never_a_solution(tmp_path):
    """The one real (tiny) solve: IPOPT stopped at max_iter 0 is reported as a failure, not an answer."""
    res = _run("module", ["slew", "--nodes", "4", "--segments", "1", "--max-iter", "0", "--json", "out.json"],
               tmp_path)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert "FAILED" in res.stdout and "t_f       :" not in res.stdout
    import json
    rec = json.loads((tmp_path / "out.json").read_text())
    assert rec["success"] is False and rec["tf"] is None and rec["max_defect"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]  # no plot of a non-solution


def test_check_output_leaves_nothing_behind(tmp_path):
    from spectraltraj.cli import UsageError, check_output
    check_output(str(tmp_path / "a.json"), "--json")
    check_output(str(tmp_path / "d" / "e" / "t.md"), "--table", make_parents=True)
    check_output(str(tmp_path / "figs"), "--plot-dir", directory=True, make_parents=True)
    assert list(tmp_path.iterdir()) == []
    existing = tmp_path / "keep.json"
    existing.write_text("old")
    check_output(str(existing), "--json")
    assert existing.read_text() == "old"
    with pytest.raises(UsageError, match="--plot-dir .*not a directory"):
        check_output(str(existing), "--plot-dir", directory=True)
    with pytest.raises(UsageError, match="--json .*is a directory"):
        check_output(str(tmp_path), "--json")
    with pytest.raises(UsageError, match="--json .*does not exist"):
        check_output(str(tmp_path / "x" / "a.json"), "--json")
    with pytest.raises(UsageError, match="--plot .*unsupported figure format '.foo'"):
        check_output(str(tmp_path / "a.foo"), "--plot", figure=True)
    if os.geteuid() != 0:  # root may write anywhere; /proc below still refuses it
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        with pytest.raises(UsageError, match="--json"):
            check_output(str(ro / "a.json"), "--json")
        shutil.rmtree(ro, ignore_errors=True)
    with pytest.raises(UsageError, match="cannot write --json /proc/x.json"):
        check_output("/proc/x.json", "--json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.json"]
