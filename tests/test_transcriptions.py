"""The transcription catalogue of issue 11 against independent answers.

* Pseudo-spectral grids (lgl, lgr, lgr-flipped, lg; Lagrange and Birkhoff forms, 1 and 3
  segments): costates from the covector mapping against the analytic LQ costates at *every*
  state point, including the points where nothing is collocated (a Radau segment's end, a
  Gauss segment's start and end); the Pontryagin relation ``u = -lambda``, a constant
  Hamiltonian and the analytic cost.
* CGL: its costates are only algebraically accurate (documented, bounded, converging).
* Local methods on LQ: measured convergence orders (trapezoidal 2, Hermite-Simpson 4, multiple
  shooting with a piecewise-constant control 2 in the cost, integrator-independent).
* Hermite-Simpson and trapezoidal node values satisfy the *textbook* equations, evaluated here
  with an own numpy right-hand side (the library builds them as Birkhoff rows on LGL N = 2 / 1).
* Radau/Gauss point and NLP sizes, and their nodes against numpy's Legendre polynomials.
* Gauss segments refuse node-data attitude representations.

Values the NLP imposes as bounds (``x(0) = 1``) are never checked.  Numbers in comments were
measured on the dev machine (2 cores).
"""
import numpy as np
import pytest
from numpy.polynomial import legendre as npleg

from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve
from spectraltraj.ocp._nlp import Transcribed
from spectraltraj.ocp.mesh import segment_grid
from spectraltraj.ocp.transcription import HermiteSimpson, MultipleShooting, Trapezoidal

from test_ocp import J_LQ, lam_lq, lq, van_der_pol, x_lq

FORMS = (LagrangePS, BirkhoffPS)
H_LQ = 0.5 * (lam_lq(0.0) ** 2 + x_lq(0.0) ** 2) - lam_lq(0.0) ** 2     # H = L + lambda u, u = -lambda


# ---------------------------------------------------------------------- LQ costates, every grid
@pytest.mark.parametrize("segments", [1, 3])
@pytest.mark.parametrize("grid", ["lgl", "lgr", "lgr-flipped", "lg"])
@pytest.mark.parametrize("Tr", FORMS)
def test_lq_costates_exact_at_every_state_point(Tr, grid, segments):
    sol = solve(lq(), Tr(grid=grid, nodes=12, segments=segments))
    assert sol.success, sol.status
    # the non-collocated state points are really there (and checked below): Radau has one per
    # segment (its end / its start), Gauss two (start and end), Lobatto none
    n_free = {"lgl": 0, "lgr": 1, "lgr-flipped": 1, "lg": 2}[grid]
    assert int(np.sum(~sol.collocated)) == n_free * segments
    lam = sol.costates[:, 0]
    err = np.abs(lam - lam_lq(sol.t))
    # measured <= 3.4e-15 over all 16 cases (non-collocated points included)
    assert np.max(err) < 1e-13, (np.max(err), sol.t[np.argmax(err)])
    if n_free:
        assert np.max(err[~sol.collocated]) < 1e-13
    # Pontryagin (not imposed by the NLP): u = -lambda, H constant and equal to the analytic value
    np.testing.assert_allclose(sol.u[:, 0], -lam, atol=1e-13)          # measured <= 7e-15
    assert np.ptp(sol.hamiltonian) < 1e-13                            # measured <= 3.4e-15
    np.testing.assert_allclose(sol.hamiltonian, H_LQ, atol=1e-13)
    np.testing.assert_allclose(sol.x[:, 0], x_lq(sol.t), atol=1e-13)  # measured <= 6.7e-16
    assert abs(sol.objective - J_LQ) < 1e-14                          # measured <= 3.3e-16


@pytest.mark.parametrize("Tr,bound", [(LagrangePS, 1e-3), (BirkhoffPS, 3e-3)])
def test_lq_cgl_costates_algebraic_only(Tr, bound):
    """CGL's Clenshaw-Curtis weights have no summation by parts (W D + D^T W is not
    diag(-1, 0, .., 1)), so ``nu_j / w_j`` is not a consistent costate: at N = 12 it is off by
    2.9e-4 (Lagrange) and 1.04e-3 (Birkhoff) where every Legendre grid is exact to 1e-15.  It
    still converges: 3 segments measured 1.3e-5 and 1.6e-4."""
    errs = []
    for S in (1, 3):
        sol = solve(lq(), Tr(grid="cgl", nodes=12, segments=S))
        assert sol.success
        errs.append(np.max(np.abs(sol.costates[:, 0] - lam_lq(sol.t))))
    assert errs[0] < bound, errs
    assert errs[1] < errs[0] / 5, errs


# ---------------------------------------------------------------------- local methods: orders
def _lq_objective_error(tr):
    sol = solve(lq(), tr)
    assert sol.success, (tr, sol.status)
    return abs(sol.objective - J_LQ)


def test_trapezoidal_is_second_order():
    e20, e40 = (_lq_objective_error(Trapezoidal(intervals=K)) for K in (20, 40))
    # measured 2.7083e-4 and 6.906e-5: ratio 3.92
    assert 2e-4 < e20 < 4e-4, e20
    assert 3.7 < e20 / e40 < 4.2, (e20, e40)


def test_hermite_simpson_is_fourth_order():
    e10, e20 = (_lq_objective_error(HermiteSimpson(intervals=K)) for K in (10, 20))
    # measured 7.335e-8 and 4.587e-9: ratio 16.0
    assert 5e-8 < e10 < 1e-7, e10
    assert 14.0 < e10 / e20 < 18.0, (e10, e20)


XF_LQ = 0.5
B_LQ = (XF_LQ - np.cosh(1.0)) / np.sinh(1.0)


def lq_fixed_end():
    """min 1/2 int_0^1 (x^2 + u^2), x' = u, x(0) = 1, x(1) = 1/2: both end costates nonzero.

    Analytic: x = cosh t + B sinh t, B = (1/2 - cosh 1) / sinh 1, lambda = -u = -(sinh t + B cosh t).
    """
    from spectraltraj.ocp import Problem
    ocp = Problem("lq-fixed-end")
    x = ocp.state("x")
    u = ocp.control("u")
    ocp.dynamics(x, u)
    ocp.boundary(x, initial=1.0, final=XF_LQ)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(0.5 * (x ** 2 + u ** 2))
    return ocp


def _boundary_costate_errors(tr):
    """|lambda - lambda*| at t0, tf and (largest) at the interior interval boundaries."""
    sol = solve(lq_fixed_end(), tr)
    assert sol.success, (tr, sol.status)
    e = np.abs(sol.costates[:, 0] + np.sinh(sol.t) + B_LQ * np.cosh(sol.t))
    m = np.asarray(sol._tp.m)
    first = np.concatenate([[0], np.cumsum(m)[:-1]])            # first state point of each interval
    return e[0], e[-1], np.max(e[first[1:]]) if first.size > 1 else 0.0


@pytest.mark.parametrize("Tr, K, lo, hi, bound", [
    # measured e0 5.050e-4 -> 1.281e-4 (3.94), ef 7.988e-6 -> 2.118e-6 (3.77) at K = 20 -> 40 / 40 -> 80,
    # junctions 4.800e-4 -> 1.250e-4 (3.84); before (nu / w at the end node, first order): e0 2.45e-2 -> 1.24e-2,
    # ef 6.24e-3 -> 3.12e-3 (the junctions were already second order, unchanged)
    (Trapezoidal, (20, 40), 3.7, 4.3, 6e-4),      # ratio 2^2
    # measured e0 1.482e-7 -> 9.270e-9 (15.99), ef 7.455e-9 -> 4.692e-10 (15.89), junctions
    # 1.284e-7 -> 8.635e-9 (14.87) at K = 10 -> 20; before: second order everywhere, e0 7.19e-4 ->
    # 1.82e-4, ef 1.72e-4 -> 4.18e-5, junctions 6.60e-4 -> 1.75e-4
    (HermiteSimpson, (10, 20), 14.5, 17.0, 2e-7),  # ratio 2^4
], ids=["trapezoidal", "hermite-simpson"])
def test_local_method_boundary_costates_have_the_method_order(Tr, K, lo, hi, bound):
    """Costates of the local methods at the interval boundaries (t0, junctions, tf) from the
    discrete adjoint (the stationarity of the NLP's Lagrangian in the boundary state,
    Solution._adjoint_costates) against the analytic costate of an LQ problem with both ends
    fixed: the order of the method (2 trapezoidal, 4 Hermite-Simpson), measured from K and 2K.
    (Hermite-Simpson's interval-midpoint costates, nu / w, stay second order.)"""
    a0, af, aj = _boundary_costate_errors(Tr(intervals=K[0]))
    b0, bf, bj = _boundary_costate_errors(Tr(intervals=K[1]))
    assert max(a0, af, aj) < bound, (a0, af, aj)
    assert lo < a0 / b0 < hi, (a0, b0)
    assert lo < aj / bj < hi, (aj, bj)
    if Tr is Trapezoidal:          # tf: pre-asymptotic at K = 20 (ratio 3.52), measured 3.77 from 40 -> 80
        af, bf = bf, _boundary_costate_errors(Tr(intervals=2 * K[1]))[1]
    assert lo < af / bf < hi, (af, bf)


def test_multiple_shooting_error_is_the_control_parametrisation():
    rk10, rk20 = (solve(lq(), MultipleShooting(intervals=K)) for K in (10, 20))
    cv10 = solve(lq(), MultipleShooting(intervals=10, integrator="cvodes"))
    assert rk10.success and rk20.success and cv10.success
    e10, e20 = abs(rk10.objective - J_LQ), abs(rk20.objective - J_LQ)
    # measured 2.462e-4 and 6.154e-5 (ratio 4.0): piecewise-constant control
    assert 1.5e-4 < e10 < 4e-4, e10
    assert 3.7 < e10 / e20 < 4.3, (e10, e20)
    # adaptive CVODES gives the RK4 answer (measured difference 6.9e-13): the integrator is not
    # what limits the accuracy
    assert abs(cv10.objective - rk10.objective) < 1e-10
    np.testing.assert_allclose(cv10.x, rk10.x, atol=1e-9)


# ---------------------------------------------------------------------- textbook equations
def _vdp_f(x, u):
    """Own numpy right-hand side of test_ocp.van_der_pol (independent of the CasADi graph)."""
    return np.array([x[1], -x[0] + (1.0 - x[0] ** 2) * x[1] + u[0]])


def test_hermite_simpson_satisfies_the_textbook_equations():
    K = 10
    sol = solve(van_der_pol(), HermiteSimpson(intervals=K))
    assert sol.success, sol.status
    h_all = np.diff(sol.knot_times)
    np.testing.assert_allclose(h_all, 2.0 / K, rtol=1e-12)              # equal intervals
    mid = jump = 0.0
    simpson = 0.0
    for s in range(K):
        X, U, h = sol._Xs[s], sol._Us[s], h_all[s]
        assert X.shape == (3, 2) and U.shape == (3, 1)
        np.testing.assert_allclose(sol._seg_ts[s], sol.knot_times[s] + h * np.array([0.0, 0.5, 1.0]),
                                   atol=1e-14)
        f0, fm, f1 = (_vdp_f(X[i], U[i]) for i in range(3))
        mid = max(mid, np.max(np.abs(X[1] - ((X[0] + X[2]) / 2 + h * (f0 - f1) / 8))))
        simpson = max(simpson, np.max(np.abs(X[2] - (X[0] + h * (f0 + 4 * fm + f1) / 6))))
        if s < K - 1:
            jump = max(jump, np.max(np.abs(U[-1] - sol._Us[s + 1][0])))
    # measured 1.1e-16 each
    assert mid < 1e-11 and simpson < 1e-11, (mid, simpson)
    # controls continuous at the interval boundaries (measured 0) -- what makes it Hermite-Simpson
    # rather than Birkhoff LGL N = 2 segments, whose controls jump there (measured 1.0e-3)
    assert jump < 1e-12
    b2 = solve(van_der_pol(), BirkhoffPS(grid="lgl", nodes=2, segments=K))
    assert max(np.max(np.abs(b2._Us[s][-1] - b2._Us[s + 1][0])) for s in range(K - 1)) > 1e-5


def test_trapezoidal_satisfies_the_textbook_equation():
    K = 20
    sol = solve(van_der_pol(), Trapezoidal(intervals=K))
    assert sol.success, sol.status
    h_all = np.diff(sol.knot_times)
    res = jump = 0.0
    for s in range(K):
        X, U, h = sol._Xs[s], sol._Us[s], h_all[s]
        assert X.shape == (2, 2) and U.shape == (2, 1)
        res = max(res, np.max(np.abs(X[1] - (X[0] + h * (_vdp_f(X[0], U[0]) + _vdp_f(X[1], U[1])) / 2))))
        if s < K - 1:
            jump = max(jump, np.max(np.abs(U[-1] - sol._Us[s + 1][0])))
    assert res < 1e-11, res          # measured 1.1e-16
    assert jump < 1e-12


# ---------------------------------------------------------------------- Radau / Gauss structure
def _lgr_nodes(N):
    """Legendre-Gauss-Radau points on [0, 1] (-1 included): roots of P_{N-1} + P_N."""
    c = np.zeros(N + 1)
    c[N - 1] = c[N] = 1.0
    return np.sort((npleg.legroots(c) + 1.0) / 2.0)


@pytest.mark.parametrize("Tr", FORMS)
@pytest.mark.parametrize("grid", ["lgr", "lgr-flipped", "lg"])
def test_radau_gauss_point_counts_and_nodes(Tr, grid):
    N, S = 5, 3
    sol = solve(lq(), Tr(grid=grid, nodes=N, segments=S))
    assert sol.success
    tp = sol._tp
    gauss = grid == "lg"
    n_states = S * (N + 1) + 1 if gauss else S * N + 1
    assert tp.nun == n_states
    assert tp.nuc == S * N
    # node arrays repeat every junction once per segment
    assert sol.t.size == n_states + S - 1
    st = sol.nlp_stats
    birkhoff = Tr is BirkhoffPS
    # variables: states + controls (+ derivative values V at the collocation points)
    assert st["n_var"] == n_states + S * N + (S * N if birkhoff else 0)
    # constraints: collocation (S N) + Gauss end quadrature (S) | V = h F (S N) + integration rows
    assert st["n_con"] == (S * N + (S * (N + 1) if gauss else S * N) if birkhoff
                           else S * N + (S if gauss else 0))
    # collocation points from numpy's Legendre polynomials
    if grid == "lg":
        ref = (npleg.leggauss(N)[0] + 1.0) / 2.0
    elif grid == "lgr":
        ref = _lgr_nodes(N)
    else:
        ref = np.sort(1.0 - _lgr_nodes(N))
    h = sol.knot_times[1] - sol.knot_times[0]
    np.testing.assert_allclose((sol._seg_t[0] - sol.knot_times[0]) / h, ref, atol=1e-13)
    # both ends of every segment are state points
    for s in range(S):
        np.testing.assert_allclose(sol._seg_ts[s][[0, -1]], sol.knot_times[s:s + 2], atol=1e-14)
    # quadrature weights: Gauss from numpy; Radau w_0 = 2/N^2, w_i = (1 - x_i)/(N P_{N-1}(x_i))^2
    g = segment_grid(grid, N)
    if grid == "lg":
        np.testing.assert_allclose(g.weights, npleg.leggauss(N)[1] / 2.0, atol=1e-14)
    else:
        x = 2.0 * _lgr_nodes(N) - 1.0
        cN1 = np.zeros(N)
        cN1[N - 1] = 1.0
        w = (1.0 - x) / (N * npleg.legval(x, cN1)) ** 2
        w[0] = 2.0 / N ** 2
        np.testing.assert_allclose(g.weights, (w if grid == "lgr" else w[::-1]) / 2.0, atol=1e-14)


# ---------------------------------------------------------------------- representations with LG
@pytest.mark.parametrize("Tr", FORMS)
@pytest.mark.parametrize("attitude", ["matrix", "quaternion-metric"])
def test_gauss_refuses_node_data_attitudes(Tr, attitude):
    from problems.slew import bilimoria_wie
    pr = bilimoria_wie()
    with pytest.raises(ValueError, match="'lg'"):
        solve(pr, Tr(grid="lg", nodes=6, segments=2, attitude=attitude))
    # the same representation on Radau, and quaternion states on Gauss, are accepted
    Transcribed(pr, Tr(grid="lgr", nodes=6, segments=2, attitude=attitude))
    Transcribed(pr, Tr(grid="lg", nodes=6, segments=2, attitude="quaternion"))


# ---------------------------------------------------------------------- assembled derivatives
def _casadi_derivatives(tp, w, lam_f, lam_g):
    """CasADi's own derivatives of the whole NLP graph (the reference)."""
    import casadi as ca
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", tp.gsym.numel())
    Lag = lf * tp.J + ca.dot(lg, tp.gsym)
    F = ca.Function("ref", [tp.wsym, lf, lg], [ca.gradient(tp.J, tp.wsym), ca.jacobian(tp.gsym, tp.wsym),
                                               ca.triu(ca.hessian(Lag, tp.wsym)[0])])
    return [np.asarray(ca.DM(v).full()) for v in F(w, lam_f, lam_g)]


@pytest.mark.parametrize("make", [
    lambda: (van_der_pol(), LagrangePS(grid="lgl", nodes=6, segments=3, free_knots=True)),
    lambda: (van_der_pol(), BirkhoffPS(grid="lgr", nodes=[5, 7, 5], segments=3)),
    lambda: (van_der_pol(), HermiteSimpson(intervals=6)),
    lambda: (van_der_pol(), MultipleShooting(intervals=4)),
    lambda: (__import__("problems.motion", fromlist=["build"]).build("docking-min-time").problem,
             LagrangePS(grid="lgl", nodes=5, segments=2, free_knots=True, motion="velocity", velocity_steps=2)),
    lambda: (__import__("problems.motion", fromlist=["build"]).build("body-thrust").problem,
             LagrangePS(grid="lgl", nodes=5, segments=3, motion="matrix")),
], ids=["lagrange-free-knots", "birkhoff-lgr-mixed-degrees", "hermite-simpson", "multiple-shooting",
        "docking-velocity-free-knots", "body-thrust-matrix"])
def test_segment_type_derivatives_equal_casadis(make):
    """Transcribed.derivative_functions (each segment type's derivatives, cached and scattered)
    against CasADi's gradient, Jacobian and Lagrangian Hessian of the whole NLP at a random point
    (measured agreement 1e-13 relative or better)."""
    problem, tr = make()
    tp = Transcribed(problem, tr)
    d = tp.derivative_functions()
    rng = np.random.default_rng(3)
    w = rng.uniform(0.2, 0.8, tp.wsym.numel())
    lam_g = rng.normal(size=tp.gsym.numel())
    g_ref, j_ref, h_ref = _casadi_derivatives(tp, w, 0.7, lam_g)
    f, g = d["grad_f"](w, np.zeros(0))
    gv, jac = d["jac_g"](w, np.zeros(0))
    hess = d["hess_lag"](w, np.zeros(0), 0.7, lam_g)
    for got, ref in ((g, g_ref), (jac, j_ref), (hess, h_ref)):
        got = np.asarray(got.full())
        assert got.shape == ref.shape
        assert np.max(np.abs(got - ref)) <= 1e-11 * (1.0 + np.max(np.abs(ref)))
    import casadi as ca
    J0, g0 = ca.Function("o", [tp.wsym], [tp.J, tp.gsym])(w)
    assert abs(float(f) - float(J0)) <= 1e-12 * (1 + abs(float(J0)))
    assert np.allclose(np.asarray(gv).ravel(), np.asarray(g0).ravel(), rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- path constraints between nodes
def _touch_point():
    """min 1/2 int_0^1 u^2, x'' = u, x(0) = 0, x'(0) = 1, x(1) = 0, x'(1) = -1, x <= 0.2.

    Unconstrained optimum x = t - t^2 (max 0.25, J = 2).  With the constraint the optimum touches
    x = 0.2 at t = 1/2 (a second-order constraint): two cubics x = t - 1.6 t^2 + 0.8 t^3 mirrored,
    u = -3.2 + 4.8 t on [0, 1/2], J = 2.24 exactly; u has a kink at the touch point.
    """
    from spectraltraj.ocp import Problem
    ocp = Problem("touch")
    x, v, u = ocp.state("x"), ocp.state("v"), ocp.control("u")
    ocp.dynamics(x, v)
    ocp.dynamics(v, u)
    ocp.boundary(x, initial=0.0, final=0.0)
    ocp.boundary(v, initial=1.0, final=-1.0)
    ocp.path_constraint(x, upper=0.2)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(0.5 * u ** 2)
    return ocp


@pytest.mark.parametrize("cls", [LagrangePS, BirkhoffPS])
def test_path_points_between_nodes(cls):
    """``path_points``: the constraint between the nodes (LGL 9, one segment, no node at the
    touch point t = 1/2).  Measured (Lagrange / Birkhoff): k = 0 violates it by 3.9e-3 between the
    nodes and undercuts the optimum (J - 2.24 = -3.4e-2); k = 8 leaves 4.2e-5 between its points
    (J - 2.24 = +1.1e-3 / +8.1e-4); k = 3 has t = 1/2 among its points: feasible to IPOPT's bound
    relaxation (1e-8), J 1.5e-3 / 1.2e-3 above (the polynomial cannot kink); a knot on the touch
    point (2 x 5) resolves it: J = 2.24 - 9.6e-8 whatever k."""
    t = np.linspace(0.0, 1.0, 20001)

    def run(k, N=9, S=1):
        sol = solve(_touch_point(), cls(grid="lgl", nodes=N, segments=S, path_points=k))
        assert sol.success, sol.status
        return sol.objective - 2.24, float(np.max(sol(t)["x"][:, 0])) - 0.2

    dJ, over = run(0)
    assert over > 3e-3 and dJ < -3e-2
    dJ, over = run(8)
    assert 1e-5 < over < 5e-5 and 5e-4 < dJ < 1.2e-3
    dJ, over = run(3)
    assert over < 2e-8 and 1e-3 < dJ < 2e-3
    for k in (0, 3):
        dJ, over = run(k, N=5, S=2)
        assert abs(dJ) < 2e-7 and over < 2e-8
