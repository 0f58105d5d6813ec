"""Optimal-control core: transcriptions, solve, Solution (problems with analytic answers)."""
import json

import casadi as ca

import numpy as np
import pytest

from spectraltraj.ocp import BirkhoffPS, LagrangePS, Problem, Solution, solve

TRANSCRIPTIONS = (LagrangePS, BirkhoffPS)


def double_integrator(t0=0.0, x0=0.0, by_event=False):
    """Min-time rest-to-rest, |a| <= 1, x: x0 -> x0 + 1. Analytic: tf - t0 = 2, switch halfway.

    ``by_event``: the final position as the event ``x(tf) - x(t0) = 1`` instead of a bound.
    """
    ocp = Problem("double-integrator")
    x = ocp.state("x", 1)
    v = ocp.state("v", 1)
    a = ocp.control("a", 1, lower=-1, upper=1)
    ocp.set_time(t0=t0, tf=None, tf_bounds=(t0 + 0.1, t0 + 10.0), tf_guess=t0 + 2.5)
    ocp.dynamics(x, v)
    ocp.dynamics(v, a)
    ocp.boundary(x, initial=x0, final=None if by_event else x0 + 1.0)
    ocp.boundary(v, initial=0.0, final=0.0)
    if by_event:
        ocp.event_constraint(ocp.final(x) - ocp.initial(x), 1.0, 1.0)
    ocp.minimize_mayer(ocp.tf)
    return ocp


def lq():
    """min 1/2 int_0^1 (x^2 + u^2), x' = u, x(0) = 1, x(1) free.

    Analytic: x = cosh(1 - t)/cosh 1, lambda = -u = sinh(1 - t)/cosh 1,
    J = tanh(1)/2, H = (u^2 + x^2)/2 + lambda u constant.
    """
    ocp = Problem("lq")
    x = ocp.state("x")
    u = ocp.control("u")
    ocp.dynamics(x, u)
    ocp.boundary(x, initial=1.0)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(0.5 * (x ** 2 + u ** 2))
    return ocp


def x_lq(t):
    return np.cosh(1 - t) / np.cosh(1.0)


def lam_lq(t):
    return np.sinh(1 - t) / np.cosh(1.0)


J_LQ = 0.5 * np.tanh(1.0)


def van_der_pol(extra_cost=0.0):
    """Smooth nonlinear problem (no closed form): min-energy Van der Pol regulation.

    ``extra_cost``: a constant added to the running cost (J + 2 c), a costlier copy of the problem.
    """
    ocp = Problem("vdp")
    x = ocp.state("x", 2)
    u = ocp.control("u")
    ocp.dynamics(x, _vdp_rhs(x, u))
    ocp.boundary(x, initial=[1.0, 0.0])
    ocp.set_time(tf=2.0)
    ocp.minimize_lagrange(0.5 * (x[0] ** 2 + x[1] ** 2 + u ** 2) + extra_cost)
    return ocp


def _vdp_rhs(x, u):
    import casadi as ca
    return ca.vertcat(x[1], -x[0] + (1 - x[0] ** 2) * x[1] + u)


# ---------------------------------------------------------------------- double integrator
@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
@pytest.mark.parametrize("grid", ["cgl", "lgl"])
def test_double_integrator_free_knot_resolves_switch(Tr, grid):
    # recommended pipeline: coarse single segment -> switching times -> free knots (warm start)
    coarse = solve(double_integrator(), LagrangePS(grid="lgl", nodes=12))
    sw = coarse.switching_times()
    assert sw.shape == (1,) and abs(sw[0] - 1.0) < 0.05
    kw = dict(pure=False) if Tr is BirkhoffPS else {}   # see test_pure_birkhoff_undercuts_min_time
    sol = solve(double_integrator(), Tr(grid=grid, nodes=6, segments=2, free_knots=True,
                                        knots=sw / coarse.tf, **kw), guess=coarse)
    assert sol.success, sol.status
    # analytic optimum tf = 2 (IPOPT relaxes bounds by 1e-8, hence the tolerance)
    assert abs(sol.tf - 2.0) < 1e-6
    assert abs(sol.knot_times[1] - 1.0) < 1e-5
    # interior controls exactly bang-bang
    left, right = sol.u[1:6, 0], sol.u[8:-1, 0]
    np.testing.assert_allclose(left, 1.0, atol=1e-6)
    np.testing.assert_allclose(right, -1.0, atol=1e-6)
    v = sol.verify()   # polynomial controls are constant per segment: exact re-integration
    assert v["max_defect"] < 1e-9
    assert v["final_state_error"] < 1e-9


def test_pure_birkhoff_undercuts_min_time():
    # the textbook Birkhoff form leaves the top mode of V free; with node-wise control
    # bounds it relaxes them and the minimum time comes out below the analytic optimum
    coarse = solve(double_integrator(), LagrangePS(grid="lgl", nodes=12))
    kw = dict(grid="cgl", nodes=6, segments=2, free_knots=True, knots=[0.3])
    pure = solve(double_integrator(), BirkhoffPS(pure=True, **kw))
    assert pure.success and pure.tf < 2.0 - 1e-3
    assert pure.verify()["max_defect"] > 1e-4
    fixed = solve(double_integrator(), BirkhoffPS(pure=False, **dict(kw, knots=[0.5])), guess=coarse)
    assert abs(fixed.tf - 2.0) < 1e-6


@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_double_integrator_single_segment_gibbs(Tr):
    # without knots the switch is smeared: tf close to, but not at, the optimum
    sol = solve(double_integrator(), Tr(grid="lgl", nodes=20))
    assert sol.success
    assert 1e-6 < abs(sol.tf - 2.0) < 2e-2


# ---------------------------------------------------------------------- LQ: convergence
@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_lq_spectral_convergence_lgl(Tr):
    errs = []
    for N in (3, 4, 5, 6, 7, 8):
        sol = solve(lq(), Tr(grid="lgl", nodes=N))
        assert sol.success
        errs.append(max(np.max(np.abs(sol.x[:, 0] - x_lq(sol.t))), abs(sol.objective - J_LQ)))
    errs = np.array(errs)
    # geometric (spectral) decay: each added node gains more than a factor 15
    assert np.all(errs[1:] / errs[:-1] < 1 / 15), errs
    assert errs[-1] < 1e-11


@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_lq_convergence_cgl_measured_rate(Tr):
    # CGL with diagonal Clenshaw-Curtis weights lacks summation by parts (W D + D^T W is not
    # diag(-1, 0.., 1)), so the discrete adjoint is inconsistent and the primal converges
    # algebraically; the measured rate is ~N^-4.6 on this problem.
    Ns = np.array([4, 8, 16])
    errs = []
    for N in Ns:
        sol = solve(lq(), Tr(grid="cgl", nodes=int(N)))
        assert sol.success
        errs.append(np.max(np.abs(sol.x[:, 0] - x_lq(sol.t))))
    slope = np.polyfit(np.log(Ns), np.log(errs), 1)[0]
    assert -6.0 < slope < -4.0, (slope, errs)


def test_lgl_birkhoff_equals_lagrange_on_lq():
    a = solve(lq(), LagrangePS(grid="lgl", nodes=6))
    b = solve(lq(), BirkhoffPS(grid="lgl", nodes=6))
    np.testing.assert_allclose(a.x, b.x, atol=1e-12)
    np.testing.assert_allclose(a.u, b.u, atol=1e-11)


@pytest.mark.parametrize("grid,N,tol", [("lgl", 20, 1e-9), ("cgl", 24, 1e-5)])
def test_birkhoff_lagrange_agree_nonlinear(grid, N, tol):
    a = solve(van_der_pol(), LagrangePS(grid=grid, nodes=N))
    b = solve(van_der_pol(), BirkhoffPS(grid=grid, nodes=N))
    ref = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=30))
    assert a.success and b.success and ref.success
    assert abs(a.objective - b.objective) < tol
    tt = np.linspace(0, 2, 41)
    for s in (a, b):
        np.testing.assert_allclose(s(tt)["x"], ref(tt)["x"], atol=10 * tol)
        assert abs(s.objective - ref.objective) < tol


# ---------------------------------------------------------------------- costates, H
@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_costates_match_analytic(Tr):
    sol = solve(lq(), Tr(grid="lgl", nodes=12))
    np.testing.assert_allclose(sol.costates[:, 0], lam_lq(sol.t), atol=1e-12)
    # Pontryagin: u = -lambda and H constant (autonomous, fixed tf)
    np.testing.assert_allclose(sol.u[:, 0], -sol.costates[:, 0], atol=1e-12)
    H_exact = 0.5 * (lam_lq(0.0) ** 2 + x_lq(0.0) ** 2) - lam_lq(0.0) ** 2
    np.testing.assert_allclose(sol.hamiltonian, H_exact, atol=1e-12)


def brachistochrone():
    import casadi as ca
    ocp = Problem("brachistochrone")
    x = ocp.state("x", 3)          # x, y (down), speed
    th = ocp.control("theta", lower=0.0, upper=np.pi)
    ocp.dynamics(x, ca.vertcat(x[2] * ca.sin(th), x[2] * ca.cos(th), 9.81 * ca.cos(th)))
    ocp.boundary(x, initial=[0.0, 0.0, 0.0], final=[2.0, 1.0, np.nan])
    ocp.set_time(tf=None, tf_bounds=(0.1, 5.0), tf_guess=1.0)
    ocp.minimize_mayer(ocp.tf)
    return ocp


@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_min_time_hamiltonian_is_minus_one(Tr):
    # free tf with cost tf: transversality gives H = lambda^T f = -1 along the whole trajectory;
    # free final speed: lambda_v(tf) = 0
    sol = solve(brachistochrone(), Tr(grid="lgl", nodes=24))
    assert sol.success
    np.testing.assert_allclose(sol.hamiltonian, -1.0, atol=1e-6)
    assert abs(sol.costates[-1, 2]) < 1e-6
    # cycloid through the origin: x = a (phi - sin phi), y = a (1 - cos phi) reaching (2, 1)
    from scipy.optimize import brentq
    phi = brentq(lambda p: (p - np.sin(p)) / (1 - np.cos(p)) - 2.0, 0.1, 2 * np.pi - 0.1)
    a = 1.0 / (1 - np.cos(phi))
    assert abs(sol.tf - phi * np.sqrt(a / 9.81)) < 1e-8


# ---------------------------------------------------------------------- dense output, verification
@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_dense_output_and_verify(Tr):
    sol = solve(lq(), Tr(grid="lgl", nodes=14))
    tt = np.random.default_rng(0).uniform(0, 1, 25)
    out = sol(tt)
    np.testing.assert_allclose(out["x"][:, 0], x_lq(tt), atol=1e-12)
    np.testing.assert_allclose(out["u"][:, 0], -lam_lq(tt), atol=1e-12)
    one = sol(0.25)
    assert one["x"].shape == (1,) and one["u"].shape == (1,) and one["R"] is None
    v = sol.verify()
    assert v["success"] and v["max_defect"] < 1e-10


def test_verify_detects_bad_control_interpolation():
    # single-segment bang-bang: the polynomial control rings beyond the bounds between nodes.
    # Linear dynamics: the unclipped interpolant reproduces the collocated states exactly,
    # the physically admissible (clipped) control does not.
    sol = solve(double_integrator(), LagrangePS(grid="lgl", nodes=16))
    assert np.max(np.abs(sol(np.linspace(0, sol.tf, 401))["u"])) > 1.05
    assert sol.verify()["max_defect"] < 1e-9
    assert sol.verify(clip_controls=True)["max_defect"] > 1e-4


# ---------------------------------------------------------------------- guesses, failures
def test_warm_start_continuation_in_N():
    coarse = solve(lq(), LagrangePS(grid="lgl", nodes=5))
    cold = solve(lq(), BirkhoffPS(grid="cgl", nodes=20))
    warm = solve(lq(), BirkhoffPS(grid="cgl", nodes=20), guess=coarse)
    assert warm.success and cold.success
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-9)
    # a callable and a table guess give the same solution
    f = solve(lq(), LagrangePS(nodes=10), guess=lambda t: dict(x=[x_lq(t)], u=[-lam_lq(t)]))
    tt = np.linspace(0, 1, 11)
    d = solve(lq(), LagrangePS(nodes=10), guess=dict(t=tt, x=x_lq(tt)[:, None], u=-lam_lq(tt)[:, None]))
    np.testing.assert_allclose(f.x, d.x, atol=1e-10)
    assert f.iterations <= 2


def test_ipopt_failure_is_reported_not_raised():
    sol = solve(van_der_pol(), LagrangePS(nodes=10), ipopt_options={"max_iter": 1})
    assert not sol.success
    assert sol.status == "Maximum_Iterations_Exceeded"
    infeasible = double_integrator()
    infeasible.set_time(tf=None, tf_bounds=(0.1, 1.0))   # x: 0 -> 1 needs tf >= 2
    sol = solve(infeasible, LagrangePS(nodes=8))
    assert not sol.success
    assert sol.constraint_violation > 1e-3
    d = sol.to_dict()
    assert d["success"] is False and d["status"] == sol.status


def test_to_dict_json_and_stats():
    sol = solve(lq(), BirkhoffPS(grid="cgl", nodes=8))
    d = sol.to_dict()
    json.dumps(d)
    for key in ("problem", "transcription", "grid", "attitude", "nodes", "segments", "tf", "success",
                "status", "iterations", "solve_time_s", "max_defect", "final_attitude_error_deg"):
        assert key in d
    assert d["transcription"] == "birkhoff" and d["nodes"] == 8 and d["problem"] == "lq"
    st = sol.nlp_stats
    # variables: X (9) + U (9) + V (9) - the count is exact
    assert st["n_var"] == 27
    # constraints: V = h F (9), X = x_a + B V (8 rows); pure=False adds the top mode of V (1)
    assert st["n_con"] == 17
    assert solve(lq(), BirkhoffPS(grid="cgl", nodes=8, pure=False)).nlp_stats["n_con"] == 18
    assert st["jac_nnz"] > 0 and st["hess_nnz"] > 0
    assert isinstance(sol, Solution)


def test_jacobian_conditioning_birkhoff_flat_lagrange_grows():
    cl = [solve(lq(), LagrangePS(grid="lgl", nodes=N)).jacobian_condition() for N in (8, 32)]
    cb = [solve(lq(), BirkhoffPS(grid="lgl", nodes=N)).jacobian_condition() for N in (8, 32)]
    # Lagrange ~ N^2 (measured 67 -> 967); Birkhoff flat (measured 1.6 -> 1.6), with the
    # top-mode equation (pure=False) nearly flat (measured 2.8 -> 4.8)
    assert cl[1] / cl[0] > 10
    assert cb[1] / cb[0] < 1.1 and cb[1] < 3
    cp = [solve(lq(), BirkhoffPS(grid="lgl", nodes=N, pure=False)).jacobian_condition() for N in (8, 32)]
    assert cp[1] / cp[0] < 2 and cp[1] < 10


# ---------------------------------------------------------------------- bad arguments
@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_bad_arguments(Tr):
    with pytest.raises(ValueError, match="grid.*cgl, lgl"):
        Tr(grid="gauss")
    with pytest.raises(ValueError, match="`nodes`.*too small"):
        Tr(nodes=1)
    with pytest.raises(ValueError, match="`nodes`"):
        Tr(nodes=4.5)
    with pytest.raises(ValueError, match="attitude.*quaternion, matrix, quaternion-metric, vector, geodesic, velocity"):
        Tr(attitude="euler")
    with pytest.raises(ValueError, match="`segments`"):
        Tr(segments=0)
    with pytest.raises(ValueError, match="`free_knots`"):
        Tr(free_knots=True)
    with pytest.raises(ValueError, match="`knots`"):
        Tr(segments=3, knots=[0.5])
    with pytest.raises(ValueError, match="`knots`"):
        Tr(segments=3, knots=[0.6, 0.4])
    with pytest.raises(ValueError, match="`velocity_steps`"):
        Tr(velocity_steps=0)


def test_bad_solve_arguments():
    with pytest.raises(ValueError, match="`transcription`"):
        solve(lq(), "lagrange")
    with pytest.raises(ValueError, match="`guess`"):
        solve(lq(), LagrangePS(), guess=3.0)
    with pytest.raises(ValueError, match="`ipopt_options`"):
        solve(lq(), LagrangePS(), ipopt_options=[1])


@pytest.mark.parametrize("kind", ["lagrange", "birkhoff"])
def test_refine_switches_pipeline(kind):
    from spectraltraj.ocp import refine_switches
    coarse = solve(double_integrator(), LagrangePS(grid="cgl", nodes=10))
    sol = refine_switches(double_integrator(), coarse, transcription=kind, nodes=5)
    assert [s.transcription.segments for s in sol.refine_solutions] == [1, 2, 2]
    assert sol.transcription.free_knots and sol.success
    assert abs(sol.tf - 2.0) < 1e-6 and abs(sol.knot_times[1] - 1.0) < 1e-5
    assert sol.verify()["max_defect"] < 1e-9
    with pytest.raises(ValueError, match="`transcription`"):
        refine_switches(double_integrator(), coarse, transcription="euler")


@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_parameter_without_controls(Tr):
    # x' = -k x, x(0) = 1, x(1) = exp(-2): the static parameter k = 2 (no controls at all).
    # Birkhoff is square (N + n equations, 2n - 1 unknowns); Lagrange collocates D X = h F at all
    # n nodes plus both boundary values: one equation too many without controls, so it only
    # matches to the discretization level (CasADi warns "NLP is overconstrained").
    ocp = Problem("decay")
    x = ocp.state("x")
    k = ocp.parameter("k", lower=0.0, upper=10.0, guess=1.0)
    ocp.dynamics(x, -k * x)
    ocp.boundary(x, initial=1.0, final=np.exp(-2.0))
    ocp.set_time(tf=1.0)
    sol = solve(ocp, Tr(grid="lgl", nodes=16))
    assert sol.success and sol.u.shape == (17, 0)
    tol = 1e-10 if Tr is BirkhoffPS else 1e-7
    assert abs(sol.p[0] - 2.0) < tol
    np.testing.assert_allclose(sol.x[:, 0], np.exp(-2.0 * sol.t), atol=tol)


def test_problem_validation_messages():
    """Problem declarations: each mistake is a ValueError naming the argument."""
    ocp = Problem("v")
    x = ocp.state("x", 2)
    with pytest.raises(ValueError, match="`name` 'x' is already used"):
        ocp.control("x", 1)
    ocp.attitude("att", omega=ca.SX.zeros(3, 1))
    with pytest.raises(ValueError, match="`name` 'att' is already used"):
        ocp.state("att", 1)
    with pytest.raises(ValueError, match="`lower` > `upper` for 'u'"):
        ocp.control("u", 2, lower=[0.0, 1.0], upper=[1.0, 0.0])
    with pytest.raises(ValueError, match="Expected `lower` to have 3 entries, got 2"):
        ocp.control("w", 3, lower=[0.0, 1.0])
    with pytest.raises(ValueError, match="Expected `n` >= 1 for 'z'"):
        ocp.state("z", 0)
    with pytest.raises(ValueError, match="Expected `n` to be an integer for 'z'"):
        ocp.state("z", 1.5)
    with pytest.raises(ValueError, match="Expected `rhs` for state 'x' to have shape \\(2, 1\\)"):
        ocp.dynamics(x, ca.SX.zeros(3, 1))
    with pytest.raises(ValueError, match="Expected `omega` to have shape \\(3, 1\\)"):
        ocp.attitude("att2", omega=ca.SX.zeros(2, 1))
    with pytest.raises(ValueError, match="`tf_bounds` must be increasing"):
        ocp.set_time(tf=None, tf_bounds=(2.0, 1.0))
    with pytest.raises(ValueError, match="`tf` must be finite and > t0"):
        ocp.set_time(t0=1.0, tf=0.5)
    with pytest.raises(ValueError, match="no dynamics given for states \\['x'\\]"):
        ocp.functions()
    ocp.dynamics(x, ca.SX.zeros(2, 1))
    assert ocp.functions().f.size1_out(0) == 2


@pytest.mark.parametrize("Tr", TRANSCRIPTIONS)
def test_nonzero_t0_and_event_constraint(Tr):
    """t0 = 1.5 and the final position given by an event x(tf) - x(t0) = 1 instead of a bound:
    the double integrator still takes 2 (switch at the knot of 2 segments), so tf = 3.5."""
    ocp = double_integrator(t0=1.5, x0=0.25, by_event=True)
    # Birkhoff in its non-pure form: the switch sits on the knot (see BirkhoffPS: the pure form's
    # invisible top mode relaxes the bounds; measured here max_defect 2.8e-4)
    kw = dict(pure=False) if Tr is BirkhoffPS else {}
    sol = solve(ocp, Tr(grid="lgl", nodes=6, segments=2, **kw))
    assert sol.success, sol.status
    assert abs(sol.tf - 3.5) < 1e-7
    # re-integration from t0 = 1.5 with the interpolated control reproduces every node state
    assert sol.verify()["max_defect"] < 1e-8


@pytest.mark.parametrize("attitude", ["quaternion", "matrix"])
def test_free_initial_attitude_found_by_the_optimiser(attitude):
    """Free initial attitude, fixed final attitude, minimise int |w|^2 with w a control:
    the optimum starts at the final attitude and never moves (cost 0, R(t0) = R_f)."""
    from scipy.spatial.transform import Rotation
    Rf = Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix()
    ocp = Problem("free-start")
    w = ocp.control("w", 3, lower=-2, upper=2)
    ocp.attitude("R", omega=w, final=Rf)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(ca.sumsqr(w))
    sol = solve(ocp, LagrangePS(grid="lgl", nodes=6, attitude=attitude))
    assert sol.success and sol.objective < 1e-14
    ang = np.degrees(np.linalg.norm(Rotation.from_matrix(sol.R[0].T @ Rf).as_rotvec()))
    assert ang < 1e-6          # R(t0) was free: the optimiser put it on R_f
