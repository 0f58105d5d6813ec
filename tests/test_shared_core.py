"""What the optimal-control and the periodic solvers share: one IPOPT option merge, one
verification record."""
import numpy as np
import pytest

from spectraltraj.ocp import LagrangePS, Problem, solve
from spectraltraj.ocp.options import merge_ipopt_options
from spectraltraj.ocp.verification import Verification
from spectraltraj.periodic import FourierCollocation

from problems.periodic import periodic_tracking, vanderpol


def _double_integrator(umax=None):
    # x'' = u from rest at 0 to rest at 1 in t = 1, min int u^2: u* = 6 - 12 t (a polynomial)
    pr = Problem("di")
    x, v = pr.state("x"), pr.state("v")
    u = pr.control("u", lower=None if umax is None else -umax, upper=umax)
    pr.dynamics(x, v)
    pr.dynamics(v, u)
    pr.boundary(x, initial=0.0, final=1.0)
    pr.boundary(v, initial=0.0, final=0.0)
    pr.minimize_lagrange(u ** 2)
    pr.set_time(tf=1.0)
    return pr


def test_merge_order_and_prefix():
    d = {"tol": 1e-10, "max_iter": 1000, "print_level": 0}
    out = merge_ipopt_options(d, {"ipopt.max_iter": 3, "tol": 1e-6}, extra={"max_iter": 7, "mu_init": 1e-3})
    assert out == {"tol": 1e-6, "max_iter": 3, "print_level": 0, "mu_init": 1e-3}
    assert merge_ipopt_options(d, None, verbose=True)["print_level"] == 5
    assert d == {"tol": 1e-10, "max_iter": 1000, "print_level": 0}  # defaults untouched


@pytest.mark.parametrize("bad, needle", [([("tol", 1)], "Expected `ipopt_options` to be a dict, got list"),
                                         ({1: 2}, "keys to be option names")])
def test_bad_ipopt_options_rejected_by_both_solvers(bad, needle):
    with pytest.raises(ValueError, match=needle):
        FourierCollocation(points=15, solver="ipopt", ipopt_options=bad)
    with pytest.raises(ValueError, match=needle):
        solve(_double_integrator(umax=10.0), LagrangePS(nodes=6), ipopt_options=bad)


def test_periodic_ipopt_options_are_used():
    pr = periodic_tracking()
    full = FourierCollocation(points=15, solver="ipopt").solve(pr)
    assert full.success and abs(full.extra["objective"] - np.pi / 2) < 1e-9
    cut = FourierCollocation(points=15, solver="ipopt", ipopt_options={"max_iter": 1}).solve(pr)
    assert cut.status == "Maximum_Iterations_Exceeded" and not cut.success  # never a solution
    assert cut.iterations == 1 < full.iterations
    # the options survive a grid change (refinement, continuation)
    m = FourierCollocation(points=15, solver="ipopt", ipopt_options={"max_iter": 1}).with_points(31)
    assert m.points == 31 and m.ipopt_options == {"max_iter": 1} and m.solver == "ipopt"


def test_both_verify_return_the_same_record():
    orbit = FourierCollocation(points=81).solve(vanderpol(1.0))
    vp = orbit.verify()
    assert isinstance(vp, Verification)
    assert vp.success and vp.max_defect == vp.closure_defect == orbit.defect
    assert vp.tolerance == orbit.transcription.method.verify_tol
    assert vp.segment_errors.shape == (8,) and np.max(vp.segment_errors) == vp.max_defect
    # spectral convergence of the closure (measured 3.3e-5, 7.7e-11, 4.0e-13 on 41, 81, 121 points)
    coarse = FourierCollocation(points=41).solve(vanderpol(1.0)).verify()
    assert coarse.max_defect > 1e4 * vp.max_defect and vp.max_defect < 1e-9

    sol = solve(_double_integrator(), LagrangePS(nodes=6))
    vo = sol.verify()
    assert isinstance(vo, Verification)
    # the optimum u = 6 - 12 t is a polynomial of the grid: re-integration is exact
    assert vo.success and vo.max_defect < 1e-10 and vo["final_state_error"] < 1e-10
    assert set(vo) == set(vp) and dict(vo)["rtol"] == 1e-10
    with pytest.raises(TypeError):
        vo["max_defect"] = 0.0  # a record, not a scratch dict


def test_warm_start_from_the_same_nlp_is_exact():
    """A Solution used as the guess of its own NLP (same Problem, transcription and mesh) starts
    IPOPT at its decision vector, not at its dense output re-encoded: quaternion states have their
    norm imposed at one node only, so re-encoding renormalises them (measured here: up to
    ``quaternion_norm_error`` off; docking-min-time LGL 16 x 4: 4.3e-4; on 16 x 16 with an effort
    term the re-solve from the renormalised start left for another optimum 3e-4 longer)."""
    from problems.motion import build
    from spectraltraj.ocp._nlp import Transcribed

    case = build("decoupled")
    tr = LagrangePS(grid="lgl", nodes=8, segments=2)
    sol = solve(case.problem, tr, guess=case.guess)
    assert sol.success, sol.status
    tp = Transcribed(case.problem, tr)
    assert tp.same_nlp(sol._tp)
    lb, ub = tp.blocks.flat(tp.blocks.lb), tp.blocks.flat(tp.blocks.ub)
    np.testing.assert_array_equal(tp.initial_guess(sol), np.clip(sol._w, lb, ub))
    # the dense output re-encoded (what any other guess gets) is off by the norm drift
    dense = tp.initial_guess(lambda t: sol(t))
    drift = sol.quaternion_norm_error
    assert drift > 1e-6
    assert np.max(np.abs(dense - sol._w)) > 0.1 * drift
    # another mesh of the same problem is not the same NLP
    assert not Transcribed(case.problem, LagrangePS(grid="lgl", nodes=8, segments=3)).same_nlp(sol._tp)
    assert not Transcribed(build("decoupled").problem, tr).same_nlp(sol._tp)
    again = solve(case.problem, tr, guess=sol, warm_start=True)
    assert again.success and abs(again.objective - sol.objective) < 1e-9 * abs(sol.objective)
