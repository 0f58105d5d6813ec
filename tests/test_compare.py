"""Comparison harness: sweeps, records, outputs, failure isolation, Dask, CLI."""
from __future__ import annotations

import json
import os
import signal
import time

import pytest

from spectraltraj.cli import main as cli_main
from spectraltraj.compare import RECORD_KEYS, compare, strip_timings
from spectraltraj.compare.builtin import double_integrator

PNG = b"\x89PNG\r\n\x1a\n"


def _direct(transcription, grid, nodes, **kw):
    from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve
    cls = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS}[transcription]
    return solve(double_integrator(), cls(grid=grid, nodes=nodes, **kw))


def test_small_sweep_outputs_equal_individual_solves(tmp_path, capsys):
    js, table, plots = tmp_path / "runs.json", tmp_path / "table.md", tmp_path / "figs"
    code = cli_main(["compare", "--problem", "double-integrator", "--transcriptions", "lagrange:cgl,birkhoff:lgl",
                     "--nodes", "8,12,16", "--json", str(js), "--table", str(table), "--plot-dir", str(plots),
                     "--quiet"])
    assert code == 0
    runs = json.loads(js.read_text())["runs"]
    assert [(r["transcription"], r["grid"], r["nodes"]) for r in runs] == \
        [("lagrange", "cgl", n) for n in (8, 12, 16)] + [("birkhoff", "lgl", n) for n in (8, 12, 16)]
    for r in runs:
        assert list(r)[:len(RECORD_KEYS)] == list(RECORD_KEYS)
        sol = _direct(r["transcription"], r["grid"], r["nodes"])
        ver = sol.verify()
        assert r["success"] is True and sol.success
        assert r["status"] == sol.status and r["iterations"] == sol.iterations
        assert r["tf"] == float(sol.tf) and r["objective"] == float(sol.objective)
        assert r["max_defect"] == pytest.approx(ver["max_defect"], rel=1e-9, abs=1e-14)
        stats = sol.nlp_stats
        assert (r["n_var"], r["n_con"], r["jac_nnz"], r["hess_nnz"]) == \
            (stats["n_var"], stats["n_con"], stats["jac_nnz"], stats["hess_nnz"])
        assert r["jacobian_condition"] == pytest.approx(sol.jacobian_condition(), rel=1e-9)
        # error against the analytic optimum t_f = 2 sqrt(distance / amax) = 2
        assert r["reference"] == 2.0 and r["reference_source"] == "problem"
        assert r["error"] == abs(r["tf"] - 2.0)
        assert r["attitude"] is None and r["segments"] == 1
    for k in (0, 3):  # the bang-bang optimum is approached as N grows: error(8) > error(12) > error(16)
        errs = [runs[k + j]["error"] for j in range(3)]
        assert errs[0] > errs[1] > errs[2] and errs[2] < 0.02
    text = table.read_text()
    assert text.count("\n") == 2 + len(runs)
    assert "| lagrange | cgl |" in text and "| birkhoff | lgl |" in text
    names = sorted(p.name for p in plots.iterdir())
    assert names == ["conditioning_vs_nodes.png", "error_vs_nodes.png", "error_vs_time.png", "histories.png"]
    for p in plots.iterdir():
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 5000


def _hook(problem, spec):
    """Guess hook of the failure test: crash or hang for selected N (runs in a child process)."""
    if spec.nodes == 9:
        os.kill(os.getpid(), signal.SIGKILL)  # like an out-of-memory kill
    if spec.nodes == 11:
        time.sleep(60)
    return None


def test_failures_in_the_middle_do_not_lose_the_others():
    # N=1: the transcription rejects it (ValueError); N=9: the worker is killed; N=11: hangs past the timeout
    res = compare(double_integrator, transcriptions="lagrange:cgl", nodes=[8, 1, 9, 11, 12], jobs=2,
                  timeout=2.0, guess=_hook, keep_trajectories=False)
    status = [(r["nodes"], r["success"], r["status"]) for r in res.runs]
    assert status[1] == (1, False, "error") and "nodes" in res.runs[1]["message"]
    assert status[2] == (9, False, "crashed") and "-9" in res.runs[2]["message"]
    assert status[3] == (11, False, "timeout") and "killed" in res.runs[3]["message"]
    assert res.runs[3]["wall_time_s"] >= 2.0
    for i in (0, 4):
        r, sol = res.runs[i], _direct("lagrange", "cgl", res.runs[i]["nodes"])
        assert r["success"] and r["tf"] == float(sol.tf) and r["iterations"] == sol.iterations
    assert all(r["error"] is None for r in res.failed)
    assert "FAILED crashed" in res.table()


def test_dask_local_gives_the_sequential_records():
    pytest.importorskip("distributed")
    kw = dict(transcriptions="lagrange:cgl,birkhoff:cgl", nodes=[8, 12], keep_trajectories=False)
    seq = compare("double-integrator", **kw)
    par = compare("double-integrator", dask="local", dask_workers=2, **kw)
    assert [strip_timings(r) for r in par.runs] == [strip_timings(r) for r in seq.runs]
    assert all(r["success"] for r in seq.runs)


def test_finest_converged_run_is_the_default_reference():
    res = compare("double-integrator", transcriptions="lagrange:cgl", nodes=[8, 16], params={"distance": 4.0},
                  reference=None, keep_trajectories=False)
    assert res.reference_source == "problem" and res.reference == 4.0  # 2 sqrt(4 / 1)
    import spectraltraj.compare.report as rep
    recs = [dict(r, reference=None, error=None) for r in res.runs]
    ref, src = rep.attach_errors(recs, res.specs)
    assert ref == res.runs[1]["tf"] and src == "finest: lagrange:cgl N=16"
    assert recs[1]["error"] == 0.0 and recs[0]["error"] == abs(recs[0]["tf"] - recs[1]["tf"])


def test_scaling_reaches_the_solves():
    # compare(..., scaling=) is solve's: the double integrator is well scaled ("auto" solves it as
    # given), True scales it -- same optimum t_f = 2 sqrt(d) = 4 either way (bang-bang, the switch on
    # the CGL 16 node t = 2)
    kw = dict(transcriptions="lagrange:cgl", nodes=[16], params={"distance": 4.0}, keep_trajectories=False)
    auto, on = compare("double-integrator", **kw), compare("double-integrator", scaling=True, **kw)
    assert auto.runs[0]["scaled"] is False and on.runs[0]["scaled"] is True
    assert abs(auto.runs[0]["tf"] - on.runs[0]["tf"]) < 1e-7 * 4.0
    with pytest.raises(ValueError, match="`scaling`"):
        compare("double-integrator", scaling="yes", **kw)


@pytest.mark.parametrize("argv, needle", [
    (["--problem", "no-such-problem"], "valid: "),
    (["--problem", "double-integrator", "--transcriptions", "hermite"],
     "valid: birkhoff, hermite-simpson, lagrange, multiple-shooting, trapezoidal"),
    (["--problem", "double-integrator", "--transcriptions", "hermite-simpson:lgl"],
     "transcription 'hermite-simpson' takes no grid"),
    (["--problem", "double-integrator", "--transcriptions", "trapezoidal:lgr,lagrange"], "drop ':lgr'"),
    (["--problem", "double-integrator", "--transcriptions", "birkhoff:radau"],
     "valid: cgl, lgl, lgr, lgr-flipped, lg"),
    (["--problem", "double-integrator", "--tolerance", "0"], "`--tolerance` in [1e-13, 1)"),
    (["--problem", "double-integrator", "--tolerance", "1e-14"], "`--tolerance` in [1e-13, 1)"),
    (["--problem", "double-integrator", "--tolerance", "nan"], "`--tolerance`"),
    (["--problem", "double-integrator", "--tolerance", "1e-6", "--max-passes", "0"], "`--max-passes`"),
    (["--problem", "double-integrator", "--max-passes", "2"], "--max-passes needs --tolerance"),
    (["--problem", "helix", "--transcriptions", "matrix", "--tolerance", "1e-6"],
     "applies to optimal-control problems only"),
    (["--problem", "double-integrator", "--transcriptions", "lagrange:gauss"], "valid: cgl, lgl"),
    (["--problem", "double-integrator", "--param", "mass=2"], "valid: distance, amax"),
    (["--problem", "double-integrator", "--nodes", "8,x"], "positive integers"),
    (["--problem", "double-integrator", "--attitude", "quaternion"], "has no attitude"),
    (["--problem", "double-integrator", "--motions", "dualquat"], "has no pose; drop `--motions`"),
    (["--problems", "double-integrator,double-integrator"], "listed twice in `--problems`"),
    (["--problem", "double-integrator", "--scaling", "maybe"], "--scaling"),
])
def test_cli_bad_input_exit_2(argv, needle, capsys, tmp_path):
    js = tmp_path / "out.json"
    assert cli_main(["compare", *argv, "--json", str(js), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not js.exists()


def test_cli_unknown_attitude_lists_valid(capsys):
    pytest.importorskip("problems.slew")
    assert cli_main(["compare", "--problem", "bilimoria-wie", "--attitude", "euler", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "valid: quaternion, matrix, velocity" in err


def test_cli_unreachable_dask_scheduler(capsys, tmp_path):
    pytest.importorskip("distributed")
    js, figs = tmp_path / "out.json", tmp_path / "figs"
    t0 = time.perf_counter()
    code = cli_main(["compare", "--problem", "double-integrator", "--nodes", "8", "--dask", "tcp://127.0.0.1:9",
                     "--dask-timeout", "1", "--json", str(js), "--plot-dir", str(figs), "--quiet"])
    assert code == 2 and time.perf_counter() - t0 < 30
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tcp://127.0.0.1:9" in err
    assert not js.exists() and not figs.exists()


def test_interp_sweep_equals_direct_error_measures():
    pc = pytest.importorskip("problems.paper_cases")
    res = compare("helix", transcriptions="matrix:chebyshev,velocity:chebyshev", nodes=[8, 16])
    assert res.kind == "interp" and res.reference is None
    for r in res.runs:
        direct = pc.run(pc.get_case("helix"), r["grid"], r["transcription"], r["nodes"])
        assert {k: r[k] for k in direct} == direct and r["error"] == direct["E_R"]
    for k in (0, 2):  # spectral convergence: N 8 -> 16 gains almost a decade in E_R
        assert res.runs[k + 1]["E_R"] < 0.2 * res.runs[k]["E_R"]


def test_cli_list_names_every_kind(capsys):
    assert cli_main(["compare", "--list"]) == 0
    out = capsys.readouterr().out
    assert "double-integrator" in out and "[params: distance, amax]" in out
    for name in ("bilimoria-wie", "helix"):
        assert name in out


def test_periodic_sweep_period_converges_to_the_literature_value():
    pytest.importorskip("problems.periodic")
    from problems.periodic import VDP_MU1_PERIOD, vanderpol
    from spectraltraj.periodic import FourierCollocation
    res = compare("vanderpol", transcriptions="differentiation", nodes=[17, 33], keep_trajectories=False)
    assert res.reference == VDP_MU1_PERIOD and res.reference_source == "problem"
    coarse, fine = res.runs
    for r in res.runs:
        direct = FourierCollocation(points=r["nodes"]).solve(vanderpol())
        assert r["tf"] == direct.period and r["max_defect"] == direct.defect
        assert r["success"] == direct.success and r["converged"]
    # spectral convergence of the period: 1e-3 at M = 17, < 1e-6 at M = 33
    assert 1e-4 < coarse["error"] < 1e-2 and fine["error"] < 1e-6
    assert not coarse["success"] and "not periodic" in coarse["message"]


def test_module_example_runs():
    import doctest
    import spectraltraj.compare as mod
    assert doctest.testmod(mod, raise_on_error=False).failed == 0


def test_user_problem_object_and_registered_builder_agree():
    from spectraltraj.compare import register_problem
    from spectraltraj.compare import registry
    obj = compare(double_integrator(distance=4.0), transcriptions="birkhoff:cgl", nodes=[8],
                  keep_trajectories=False)
    assert obj.reference == 4.0 and obj.runs[0]["success"]
    with pytest.raises(ValueError, match="cannot be sent to Dask"):
        compare(double_integrator(), nodes=[8], dask="local")
    register_problem("di-user", double_integrator, description="user copy", replace=True)
    try:
        with pytest.raises(ValueError, match="already registered"):
            register_problem("di-user", double_integrator)
        named = compare("di-user", transcriptions="birkhoff:cgl", nodes=[8], params={"distance": 4.0},
                        keep_trajectories=False)
    finally:
        registry._REGISTRY.pop("di-user", None)
    a, b = strip_timings(obj.runs[0]), strip_timings(named.runs[0])
    assert b.pop("problem") == "di-user" and b.pop("params") == "distance=4.0"
    a.pop("problem"), a.pop("params")
    assert a == b


def test_dask_local_matches_sequential_to_the_last_bit_on_a_slew():
    # large enough (307 variables) for multithreaded BLAS to round differently than a
    # single-threaded one: Dask workers must start with this process's BLAS settings
    pytest.importorskip("distributed")
    pytest.importorskip("problems.slew")
    kw = dict(transcriptions="birkhoff:cgl", attitudes="matrix", nodes=[16], keep_trajectories=False)
    seq = compare("bilimoria-wie", **kw)
    par = compare("bilimoria-wie", dask="local", dask_workers=1, **kw)
    assert strip_timings(par.runs[0]) == strip_timings(seq.runs[0])
    assert seq.runs[0]["success"] and seq.runs[0]["jacobian_condition"] > 0


def test_motion_sweep_problems_x_motions_x_nodes(tmp_path):
    """6-DOF: `--problems` x `--motions` x `--nodes`; the decoupled optimum is max(2 sqrt(d), 3.243) = 4."""
    motion = pytest.importorskip("problems.motion")
    from spectraltraj.ocp import LagrangePS, solve
    js, figs = tmp_path / "runs.json", tmp_path / "figs"
    # N = 20 and 28 on LGL: dualquat is off by 2e-5..5e-5 in t_f at N = 12, 16 (LGL) and at N = 20, 24 on CGL
    code = cli_main(["compare", "--problems", "double-integrator,decoupled", "--param", "distance=4",
                     "--transcriptions", "lagrange:lgl", "--motions", "quaternion+position,dualquat",
                     "--nodes", "20,28", "--segments", "2", "--condition-limit", "0", "--json", str(js),
                     "--plot-dir", str(figs), "--quiet"])
    assert code == 0
    runs = json.loads(js.read_text())["runs"]
    assert [(r["problem"], r["motion"], r["nodes"]) for r in runs] == \
        [("double-integrator", None, 20), ("double-integrator", None, 28)] + \
        [("decoupled", m, n) for m in ("quaternion+position", "dualquat") for n in (20, 28)]
    for r in runs:
        assert list(r)[:len(RECORD_KEYS)] == list(RECORD_KEYS)
        assert r["success"] and r["attitude"] is None and r["segments"] == 2
        assert r["reference"] == 4.0 and r["reference_source"] == "problem"   # both: t_f = 4 for distance 4
        # error = |objective - 4|, objective = t_f up to the rounding of the NLP's scaling
        assert abs(r["tf"] - 4.0) < 1e-6 and r["error"] == pytest.approx(abs(r["tf"] - 4.0), abs=1e-14)
    for r in runs[2:]:
        assert r["final_position_error"] < 1e-6 and r["final_attitude_error_deg"] < 1e-4
    assert runs[0]["final_position_error"] is None
    # the motion reaches the transcription: other variables, and the record equals a direct solve
    assert runs[2]["n_var"] != runs[4]["n_var"]
    case = motion.build("decoupled", distance=4.0)
    sol = solve(case.problem, LagrangePS(grid="lgl", nodes=20, segments=2, motion="quaternion+position"),
                guess=case.guess)
    assert runs[2]["tf"] == float(sol.tf) and runs[2]["iterations"] == sol.iterations
    assert runs[2]["final_position_error"] == sol.verify()["final_position_error"]
    # one figure directory per problem; the pose's quaternion and position in the histories
    assert sorted(p.name for p in figs.iterdir()) == ["decoupled", "double-integrator"]
    assert (figs / "decoupled" / "histories.png").read_bytes()[:8] == PNG


def test_motion_table_and_combined_result():
    pytest.importorskip("problems.motion")
    from spectraltraj.compare import SweepResult, plan_specs, resolve_targets
    resolved = resolve_targets("double-integrator,decoupled")
    specs = plan_specs(resolved, "lagrange:cgl,birkhoff:cgl", [8, 12], None, [1, 2], "dualquat,matrix")
    assert [len(s) for s in specs] == [2 * 2 * 2, 2 * 2 * 2 * 2]
    assert {s.motion for s in specs[0]} == {None} and specs[1][0].label == "lagrange:cgl/dualquat"
    assert [s.motion for s in specs[1][:8]] == ["dualquat"] * 4 + ["matrix"] * 4
    with pytest.raises(ValueError, match="none of the problems .* has a pose; drop `motions`"):
        plan_specs([resolved[0], resolved[0]], None, None, None, [1], "dualquat")
    # the default motion axis of a pose problem, and the table columns
    assert {s.motion for s in plan_specs(resolved[1:], "lagrange", [8])[0]} == {"quaternion+position"}
    recs = [dict(problem="a", transcription="lagrange", motion="dualquat", nodes=8, success=True, status="ok",
                 final_position_error=1e-3),
            dict(problem="b", transcription="lagrange", nodes=8, success=True, status="ok")]
    head = SweepResult.combine([SweepResult(recs[:1], [], [], 1.0, "problem", "ocp", "t_f"),
                                SweepResult(recs[1:], [], [], 2.0, "problem", "ocp", "t_f")])
    assert head.reference is None and head.reference_source == "per problem" and len(head.parts) == 2
    assert head.table().splitlines()[0] == "| problem | transcription | motion | N | status | pos err |"
    assert head.parts[0].table().splitlines()[0] == "| transcription | motion | N | status | pos err |"


def test_motion_names_match_the_library():
    from spectraltraj.compare import KINDS
    from spectraltraj.ocp.mesh import GRIDS
    from spectraltraj.ocp.transcription import MOTIONS, TRANSCRIPTIONS
    assert KINDS["ocp"].motions == tuple(MOTIONS)
    assert set(KINDS["ocp"].transcriptions) == set(TRANSCRIPTIONS)
    assert {n: g for n, g in KINDS["ocp"].transcriptions.items() if g} == {"lagrange": GRIDS, "birkhoff": GRIDS}


@pytest.mark.parametrize("argv, needle", [
    (["--problems", "decoupled", "--motions", "quaternion+position,dualquad"],
     "unknown motion 'dualquad' in `--motions`; valid: quaternion+position, dualquat, matrix"),
    (["--problems", "decoupled,docking", "--motions", ","], "`--motions`"),
    (["--problems", "decoupled", "--attitude", "matrix"], "has no attitude"),
    (["--problems", "decoupled,docking", "--param", "mass=2"],
     "mass for problems decoupled, docking; valid: distance"),
    (["--problems", "decoupled,docking", "--reference", "4"], "--reference applies to one problem"),
    (["--problems", "decoupled", "--transcriptions", "lagrange,multiple-shooting",
      "--motions", "quaternion+position,matrix"],
     "transcription 'multiple-shooting' cannot take motion 'matrix': MultipleShooting integrates"),
])
def test_cli_motion_bad_input_exit_2(argv, needle, capsys, tmp_path):
    pytest.importorskip("problems.motion")
    js = tmp_path / "out.json"
    assert cli_main(["compare", *argv, "--nodes", "8", "--json", str(js), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not js.exists()


def test_local_methods_read_n_as_intervals_and_agree_with_pseudo_spectral(tmp_path):
    """hermite-simpson, trapezoidal and lagrange:lgl on the double integrator (t_f* = 2, one switch at
    t = 1): N x S intervals for the local methods; objectives agree to their measured accuracy."""
    from spectraltraj.ocp import solve
    from spectraltraj.ocp.transcription import HermiteSimpson
    js = tmp_path / "runs.json"
    code = cli_main(["compare", "--problem", "double-integrator", "--transcriptions",
                     "hermite-simpson,trapezoidal,lagrange:lgl", "--nodes", "5,10", "--segments", "2",
                     "--condition-limit", "0", "--json", str(js), "--quiet"])
    assert code == 0
    runs = json.loads(js.read_text())["runs"]
    assert [(r["transcription"], r["grid"], r["nodes"], r["segments"], r["intervals"]) for r in runs] == \
        [("hermite-simpson", None, 5, 2, 10), ("hermite-simpson", None, 10, 2, 20),
         ("trapezoidal", None, 5, 2, 10), ("trapezoidal", None, 10, 2, 20),
         ("lagrange", "lgl", 5, 2, None), ("lagrange", "lgl", 10, 2, None)]
    assert all(r["success"] and r["reference"] == 2.0 for r in runs)
    hs, trap, lag = runs[0:2], runs[2:4], runs[4:6]
    # the switch sits on a knot: Hermite-Simpson and Lagrange are exact up to IPOPT's bound
    # relaxation (measured |t_f - 2| <= 1.5e-8 for all four)
    for r in hs + lag:
        assert r["error"] < 5e-8, r
    for a, b in zip(hs, lag):
        assert abs(a["objective"] - b["objective"]) < 5e-8
    # trapezoidal: second order, measured t_f - 2 = 0.020305 (K = 10) and 0.005019 (K = 20)
    assert 0.0200 < trap[0]["tf"] - 2.0 < 0.0206 and 0.00495 < trap[1]["tf"] - 2.0 < 0.00510
    assert 3.9 < trap[0]["error"] / trap[1]["error"] < 4.2
    # the record is the direct solve on N x S intervals
    sol = solve(double_integrator(), HermiteSimpson(intervals=10))
    assert hs[0]["tf"] == float(sol.tf) and hs[0]["iterations"] == sol.iterations
    assert hs[0]["n_var"] == sol.nlp_stats["n_var"]


def test_radau_gauss_and_local_specs_in_one_sweep():
    res = compare("double-integrator", transcriptions="hermite-simpson,lagrange:lgr,birkhoff:lg,lagrange:lgr-flipped",
                  nodes=[8], segments=[2], condition_limit=0, keep_trajectories=False)
    assert [(r["transcription"], r["grid"], r["intervals"]) for r in res.runs] == \
        [("hermite-simpson", None, 16), ("lagrange", "lgr", None), ("birkhoff", "lg", None),
         ("lagrange", "lgr-flipped", None)]
    # the switch on the knot: all exact up to IPOPT's bound relaxation (measured 1.4e-8 on the three grids)
    assert all(r["success"] and r["error"] < 5e-8 for r in res.runs), [r["error"] for r in res.runs]
    assert len({r["n_var"] for r in res.runs[:3]}) == 3   # three different NLPs


def test_multiple_shooting_options_reach_the_transcription():
    res = compare("double-integrator", transcriptions="multiple-shooting:steps=2", nodes=[8],
                  condition_limit=0, keep_trajectories=False)
    (r,) = res.runs
    assert r["success"] and r["intervals"] == 8 and r["options"] == "steps=2" and r["steps"] == 2
    assert r["integrator"] == "rk4" and r["error"] < 5e-8   # switch on a knot (measured 1.6e-8)
    with pytest.raises(ValueError, match="`integrator`"):
        compare("double-integrator", transcriptions="multiple-shooting:integrator=euler", nodes=[8])


def test_tolerance_runs_carry_error_estimate_and_history(tmp_path):
    """--tolerance: Lagrange LGL 2 x 8 on the double integrator confirms 1e-6 (the switch on the knot,
    measured t_f - 2 = -4.6e-8); Hermite-Simpson K = 10 in 2 passes does not (measured estimate 1.5e-3):
    not a success, but converged, with its reached error and history in the record."""
    js = tmp_path / "runs.json"
    code = cli_main(["compare", "--problem", "double-integrator", "--transcriptions", "lagrange:lgl",
                     "--nodes", "8", "--segments", "2", "--tolerance", "1e-6", "--condition-limit", "0",
                     "--json", str(js), "--quiet"])
    assert code == 0
    (ok,) = json.loads(js.read_text())["runs"]
    assert ok["success"] is True and ok["tolerance"] == 1e-6
    assert ok["error_estimate"] <= 1e-6 and ok["reintegration_error"] <= 1e-6
    assert ok["error"] < 2e-7 and ok["passes"] == len(ok["history"]) >= 1
    assert ok["history"][-1]["objective"] == pytest.approx(ok["objective"], abs=1e-12)
    res = compare("double-integrator", transcriptions="hermite-simpson", nodes=[10], tolerance=1e-6,
                  max_passes=2, condition_limit=0, keep_trajectories=False)
    (hs,) = res.runs
    assert hs["success"] is False and hs["converged"] is True and "1e-06" in hs["message"]
    assert hs["error_estimate"] > 1e-6 and hs["error"] < 1e-6 and hs["intervals"] == 10
    assert 2 <= len(hs["history"]) and hs["final_segments"] >= 10
    assert "| err est |" in res.table() and "FAILED" in res.table()
    assert strip_timings(hs)["history"][0].get("solve_time") is None
