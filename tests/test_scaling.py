"""Automatic NLP scaling (spectraltraj.ocp.scaling; issue 11, item 3)."""
import casadi as ca
import numpy as np
import pytest

from problems.slew import bilimoria_wie, eigenaxis_guess, rest_to_rest
from spectraltraj.ocp import BirkhoffPS, LagrangePS, Problem, solve
from spectraltraj.ocp._nlp import Transcribed
from spectraltraj.ocp.scaling import AUTO_RANGE, NLPScaling, automatic_scaling

#: no bound relaxation: IPOPT relaxes bounds by 1e-8 of the (scaled) variable, which differs
#: between the scaled and the unscaled NLP and moves a bang-bang t_f by ~1e-8 relative
EXACT = {"bound_relax_factor": 0.0}


def betts(umax=50.0):
    """Betts' 150 deg slew: inertia ~1e3-1e4 kg m^2, |u_i| <= 50 N m, t_f ~ 28.6 s."""
    return rest_to_rest(inertia=(5621, 4547, 2364), axis=(1, 0, 0), angle=np.deg2rad(150), umax=umax)


def bounded_lq():
    """min 1/2 int_0^1 (x^2 + u^2), x' = u, x(0) = 1000, u >= -500.

    Unbounded, u(0) = -1000 tanh(1) = -762: the control bound is active on an initial arc,
    so the bound multipliers (lam_x) are nonzero.
    """
    ocp = Problem("bounded-lq")
    x = ocp.state("x")
    u = ocp.control("u", lower=-500.0)
    ocp.dynamics(x, u)
    ocp.boundary(x, initial=1000.0)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(0.5 * (x ** 2 + u ** 2))
    return ocp


def _solver(nlp):
    return ca.nlpsol("solver", "ipopt", nlp, {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10, **EXACT},
                                                "print_time": False})


def test_scaled_nlp_is_the_original_one_in_scaled_variables():
    p = betts()
    tp = Transcribed(p, BirkhoffPS(grid="lgl", nodes=6, segments=2))
    w0 = tp.initial_guess(eigenaxis_guess(p, 0.1, 1))
    sc = NLPScaling(tp, w0, shift=True, objective=True)
    solver = _solver(sc.nlp)
    lbx, ubx = tp.bounds()
    args = sc.arguments(solver, w0, lbx, ubx, tp.lbg_v, tp.ubg_v)
    assert np.all(sc.d > 0) and np.all(sc.dg > 0) and sc.sf > 0
    # IPOPT's barrier floor min(1e-11, tol / 2), in units of the scaled objective
    assert sc.ipopt_options({"tol": 1e-10})["mu_min"] == pytest.approx(1e-11 * sc.sf)
    assert sc.ipopt_options({"tol": 1e-12})["mu_min"] == pytest.approx(5e-13 * sc.sf)
    # round trip of the variable map, bounds mapped with it (fixed stay fixed, infinite infinite)
    w = w0 + np.random.default_rng(0).standard_normal(w0.size)
    np.testing.assert_allclose(sc.unscale_x(sc.scale_x(w)), w, rtol=1e-15, atol=1e-13)
    assert np.all(args["lbx"][lbx == ubx] == args["ubx"][lbx == ubx])
    np.testing.assert_array_equal(np.isinf(args["lbx"]), np.isinf(lbx))
    assert np.all(args["lbx"] <= args["x0"]) and np.all(args["x0"] <= args["ubx"])
    # f_hat = sf f, g_hat = dg g at any point
    f, g = ca.Function("F", [tp.wsym], [tp.J, tp.gsym])(w)
    fh, gh = ca.Function("Fh", [sc.nlp["x"], sc.nlp["p"]], [sc.nlp["f"], sc.nlp["g"]])(sc.scale_x(w), sc.parameters)
    assert float(fh) == pytest.approx(sc.sf * float(f), rel=1e-13)
    g, gh = np.asarray(g).ravel(), np.asarray(gh).ravel()
    np.testing.assert_allclose(gh, sc.dg * g, rtol=1e-12, atol=1e-12 * np.max(np.abs(sc.dg * g)))
    # one scale per named vector over all nodes; torque by its range; V = h F like its state
    d = tp.blocks.split(sc.d)
    np.testing.assert_array_equal(d["X"][:3], d["X"][0, 0])                 # the rate vector w
    np.testing.assert_array_equal(d["X"][3:], 1.0)                          # quaternion, |q_i| <= 1
    np.testing.assert_array_equal(d["U"], 100.0)                             # |u_i| <= 50
    np.testing.assert_array_equal(d["V"], np.broadcast_to(d["X"][:, :1], d["V"].shape))
    assert d["tf"][0, 0] == pytest.approx(np.diff(p.tf_bounds)[0])
    # collocation defects in their states' own units (factor exactly 1), the final-attitude residual
    # to a unit row maximum
    for tag in (("dyn", 0), ("int", 1)):
        np.testing.assert_array_equal(tp.constraint_block(sc.dg, tag), 1.0)
    Jh = ca.DM(solver.get_function("nlp_jac_g")(args["x0"], sc.parameters)[1]).full()
    off, shape = tp.tags[("pose_final", 0)]
    np.testing.assert_allclose(np.abs(Jh[off:off + shape[0] * shape[1]]).max(axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("Tr", [LagrangePS, BirkhoffPS])
def test_costates_and_multipliers_equal_the_unscaled_ones(Tr):
    p, tr = bounded_lq(), Tr(grid="lgl", nodes=10, segments=2)
    ref = solve(p, tr, scaling=False, ipopt_options=EXACT)
    assert ref.status == "Solve_Succeeded" and np.min(ref.u) == pytest.approx(-500.0, abs=1e-6)
    # default scaling (objective factor sf != 1), with the shift, without the objective factor
    for scaling in (True, dict(shift=True), dict(objective=False)):
        sol = solve(p, tr, scaling=scaling, ipopt_options=EXACT)
        assert sol.status == "Solve_Succeeded"
        assert abs(sol.objective - ref.objective) <= 1e-9 * abs(ref.objective)
        lam = np.max(np.abs(ref.costates))
        np.testing.assert_allclose(sol.costates, ref.costates, rtol=0, atol=1e-7 * lam)
        np.testing.assert_allclose(sol.hamiltonian, ref.hamiltonian, rtol=0, atol=1e-7 * lam * 1000)
        np.testing.assert_allclose(sol.x, ref.x, rtol=0, atol=1e-8 * 1000)
    # bound multipliers of the raw NLP (Solution does not keep lam_x): lam_x = lam_x_hat / (d sf)
    tp = Transcribed(p, tr)
    w0 = tp.initial_guess(None)
    lbx, ubx = tp.bounds()
    raw = _solver({"x": tp.wsym, "f": tp.J, "g": tp.gsym})(x0=w0, lbx=lbx, ubx=ubx, lbg=tp.lbg_v, ubg=tp.ubg_v)
    sc = NLPScaling(tp, w0, shift=True, objective=True)
    solver = _solver(sc.nlp)
    res = sc.unscale(solver(**sc.arguments(solver, w0, lbx, ubx, tp.lbg_v, tp.ubg_v)))
    assert solver.stats()["return_status"] == "Solve_Succeeded" and sc.sf != 1.0
    # x: measured 3.2e-5 (Lagrange) / 1.7e-5 (Birkhoff) of 1000, on the controls next to the bound
    # (IPOPT's tol acts on sf f, sf = 0.1 / max grad f_hat: OBJECTIVE_GRADIENT)
    for key, tol in (("x", 4e-8), ("lam_g", 1e-7), ("lam_x", 1e-7)):
        a, b = np.asarray(res[key]).ravel(), np.asarray(raw[key]).ravel()
        np.testing.assert_allclose(a, b, rtol=0, atol=tol * np.max(np.abs(b)), err_msg=key)
    assert np.max(np.abs(np.asarray(res["g"]))) < 1e-9 * 1000       # the (equality) constraints hold
    active = np.asarray(raw["lam_x"]).ravel()
    assert np.sum(np.abs(active) > 1e-3 * np.max(np.abs(active))) >= 2      # the bound is active
    assert float(res["f"]) == pytest.approx(float(raw["f"]), rel=2e-10)    # measured 1.07e-10 / 1.07e-10


def test_betts_slew_converges_fully_to_the_unscaled_optimum():
    p = betts()
    tr = BirkhoffPS(grid="lgl", nodes=12, segments=4)
    guess = eigenaxis_guess(p, perturbation=0.1, seed=1)
    sol = solve(p, tr, guess=guess, scaling=True)
    assert sol.status == "Solve_Succeeded"
    assert 28.63 < sol.tf < 28.64                      # not the eigenaxis saddle (34.31)
    exact = solve(p, tr, guess=guess, scaling=True, ipopt_options=EXACT)
    ref = solve(p, tr, guess=guess, scaling=False, ipopt_options=EXACT)
    assert exact.status == ref.status == "Solve_Succeeded"
    assert abs(exact.tf - ref.tf) <= 1e-9 * ref.tf      # measured 1e-11 relative
    assert abs(sol.tf - ref.tf) <= 2e-8 * ref.tf        # relaxed bounds: 1e-8 of the torque range


def test_scaled_slew_is_independent_of_units():
    # time in units 10x smaller (torque 100x larger): the same point in the new units.  The scaled NLP
    # is no longer exactly the same (MIN_SCALE: no variable scale below 1, so the rates, 10x larger,
    # are scaled differently): measured 33 vs 29 iterations (unscaled 51 vs 71)
    tr = BirkhoffPS(grid="lgl", nodes=12, segments=4)
    sols = []
    for umax in (50.0, 5000.0):
        p = betts(umax)
        sols.append(solve(p, tr, guess=eigenaxis_guess(p, perturbation=0.1, seed=1), scaling=True))
    a, b = sols
    assert a.status == b.status == "Solve_Succeeded"
    assert b.tf * 10 == pytest.approx(a.tf, rel=1e-9)
    np.testing.assert_allclose(b.costates * 100, a.costates, rtol=0, atol=1e-6 * np.max(np.abs(a.costates)))


def test_auto_scales_the_betts_slew_and_leaves_bilimoria_wie_alone():
    # the rule of scaling="auto": unscaled when every variable scale and the objective gradient in
    # the scaled variables are within AUTO_RANGE = 10 of 1
    tr = BirkhoffPS(grid="lgl", nodes=12, segments=4)
    for p, scaled in ((betts(), True), (bilimoria_wie(), False)):
        tp = Transcribed(p, tr)
        w0 = tp.initial_guess(eigenaxis_guess(p))
        sc = NLPScaling(tp, w0)
        assert sc.well_scaled is (not scaled)
        assert (automatic_scaling(tp, w0, "auto") is not None) is scaled
        assert automatic_scaling(tp, w0, False) is None and automatic_scaling(tp, w0, True) is not None
        d = tp.blocks.split(sc.d)
        if scaled:      # torque range 100 N m, objective gradient = t_f range 68.6 s
            assert d["U"][0, 0] == 100.0 > AUTO_RANGE
            assert sc.objective_gradient == pytest.approx(np.diff(p.tf_bounds)[0]) and sc.objective_gradient > AUTO_RANGE
        else:           # Bilimoria-Wie: what the rule reads -- value magnitudes and the objective's
            # sensitivity -- within [1 / AUTO_RANGE, AUTO_RANGE]
            assert 1.0 / AUTO_RANGE <= sc.magnitude.min() and sc.magnitude.max() <= AUTO_RANGE
            assert 1.0 / AUTO_RANGE <= sc.objective_sensitivity <= AUTO_RANGE
    with pytest.raises(ValueError, match="`scaling`"):
        solve(betts(), tr, scaling="yes")
    with pytest.raises(ValueError, match="`scaling`"):
        solve(betts(), tr, scaling="on")
    with pytest.raises(ValueError, match="`scaling`"):
        solve(betts(), tr, scaling=dict(shfit=True))


def test_auto_rule_reads_the_floored_magnitudes_and_a_flat_objective():
    # what "auto" decides is what the floors let scaling do: a group of magnitude below 1 keeps scale 1,
    # so body-thrust (rates perturbed by 0.015 rad/s in its guess, positions up to 10, t_f ~ 5.3) is
    # solved unscaled; docking (positions 100 m) is scaled.  helix-tracking starts on the exact helix
    # (J = 0, gradient ~1e-15): no objective unit there, sf = 1 (it was clipped to 1e6)
    from problems.motion import build
    tr = LagrangePS(grid="lgl", nodes=8, segments=2)
    for name, well in (("body-thrust", True), ("docking", False), ("helix-tracking", False)):
        case = build(name)
        tp = Transcribed(case.problem, tr)
        w0 = tp.initial_guess(case.guess)
        sc = NLPScaling(tp, w0)
        assert sc.well_scaled is well, name
        if name == "body-thrust":
            assert 0 < sc.magnitude.min() < 1.0 / AUTO_RANGE and 1.0 < sc.magnitude.max() <= AUTO_RANGE
            assert automatic_scaling(tp, w0, "auto") is None
        if name == "docking":
            assert sc.magnitude.max() == 100.0
        if name == "helix-tracking":
            assert 0 < sc.objective_gradient < 1e-12 and sc.sf == 1.0


def test_docking_scales_rows_down_and_tightens_constr_viol_tol():
    # docking (positions 100 m, zero-force guess inside the 2 N box): the force keeps scale 1 (a box is
    # not a unit), the position states get 100; defect rows keep factor 1, the other rows 1 / max |J|
    # down to MIN_ROW_FACTOR (rows with large entries in the scaled positions reach it), and IPOPT's
    # constr_viol_tol becomes tol unless the user gives one
    from problems.motion import build
    from spectraltraj.ocp.options import merge_ipopt_options
    from spectraltraj.ocp.scaling import MIN_ROW_FACTOR
    from spectraltraj.ocp.solve import DEFAULT_IPOPT_OPTIONS
    case = build("docking")
    tp = Transcribed(case.problem, LagrangePS(grid="lgl", nodes=8, segments=2))
    w0 = tp.initial_guess(case.guess)
    sc = NLPScaling(tp, w0)
    d = tp.blocks.split(sc.d)
    assert not sc.well_scaled and sc.sf == 1.0                 # zero controls: the objective is flat
    np.testing.assert_array_equal(d["U"], 1.0)                  # force and torque boxes, zero guess
    assert np.max(d["X"]) == 100.0                              # |r0| ~ 100 m (position states)
    solver = ca.nlpsol("s", "ipopt", sc.nlp, {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False})
    sc.calibrate(solver, w0)
    np.testing.assert_array_equal(sc.dg[sc._defects], 1.0)
    other = sc.dg[~sc._defects]
    assert other.min() == MIN_ROW_FACTOR and np.any(other < 1.0)
    for user, expect in (({}, 1e-10), ({"ipopt.constr_viol_tol": 1e-3}, 1e-3), ({"tol": 1e-6}, 1e-6)):
        opts = merge_ipopt_options(DEFAULT_IPOPT_OPTIONS, user)
        assert sc.ipopt_options(opts)["constr_viol_tol"] == expect
    assert "constr_viol_tol" not in NLPScaling(tp, w0, constraints=False).ipopt_options(
        merge_ipopt_options(DEFAULT_IPOPT_OPTIONS))


def test_multipliers_map_back_with_non_unit_row_factors():
    # Betts slew, Birkhoff LGL 8 x 2: non-defect row factors != 1 (measured 1.035); the mapped
    # multipliers make the *unscaled* Lagrangian stationary at the unscaled point (measured 7e-15
    # of the gradient; with lam_g / dg instead of dg lam_g / sf it is 0.28)
    p = betts()
    tp = Transcribed(p, BirkhoffPS(grid="lgl", nodes=8, segments=2))
    w0 = tp.initial_guess(eigenaxis_guess(p, 0.1, 1))
    lbx, ubx = tp.bounds()
    sc = NLPScaling(tp, w0)
    solver = _solver(sc.nlp)
    res = sc.unscale(solver(**sc.arguments(solver, w0, lbx, ubx, tp.lbg_v, tp.ubg_v)))
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    assert np.any(np.abs(sc.dg[~sc._defects] - 1.0) > 1e-3) and sc.sf != 1.0
    G = ca.Function("G", [tp.wsym], [ca.gradient(tp.J, tp.wsym), ca.jacobian(tp.gsym, tp.wsym)])
    gf, J = G(res["x"])
    gf = np.asarray(gf).ravel()
    st = gf + ca.DM(J).full().T @ np.asarray(res["lam_g"]).ravel() + np.asarray(res["lam_x"]).ravel()
    assert np.abs(st).max() < 1e-10 * np.abs(gf).max()


@pytest.mark.parametrize("Tr", [LagrangePS, BirkhoffPS])
def test_betts_slew_from_the_default_guess_reaches_the_best_optimum(Tr):
    # issue 11, item 3: the library's default guess (eigenaxis, perturbation 0.05, seed 0),
    # scaling="auto" (scaled here) -> Solve_Succeeded on the grid's best optimum, the same
    # point as the unscaled NLP in fewer iterations (unit-gradient objective scaling ended on
    # Birkhoff at 29.43)
    p = betts()
    for grid, best in (("lgl", {LagrangePS: 28.660745, BirkhoffPS: 28.637025}),
                       ("cgl", {LagrangePS: 28.658547, BirkhoffPS: 28.636669})):
        tr = Tr(grid=grid, nodes=12, segments=4)
        sol = solve(p, tr, guess=eigenaxis_guess(p), scaling="auto")
        ref = solve(p, tr, guess=eigenaxis_guess(p), scaling=False)
        assert sol.status == ref.status == "Solve_Succeeded"
        assert sol.tf == pytest.approx(best[Tr], abs=1e-6)          # the best of 36 perturbed starts
        # measured 5.0e-9 on all four: IPOPT's bound relaxation (1e-8) acts on the scaled torque
        assert abs(sol.tf - ref.tf) <= 1e-8 * ref.tf
        # measured 48 / 97, 49 / 80 (Lagrange LGL, CGL), 31 / 99, 32 / 110 (Birkhoff)
        assert sol.iterations <= 0.65 * ref.iterations


@pytest.mark.parametrize("Tr", [LagrangePS, BirkhoffPS])
def test_bilimoria_wie_not_worse(Tr):
    # the problem's own guess (perturbation 0.2, seed 0), the CLI's grid: scaling="auto" is
    # the unscaled NLP itself (forced scaling, scaling=True, ends on Lagrange CGL 4 x 12 in the 3.2855
    # local optimum -- measured; the reason "auto" leaves well-scaled problems alone)
    p = bilimoria_wie()
    tr = Tr(grid="cgl", nodes=12, segments=4)
    auto = solve(p, tr, guess=eigenaxis_guess(p), scaling="auto", ipopt_options=EXACT)
    ref = solve(p, tr, guess=eigenaxis_guess(p), scaling=False, ipopt_options=EXACT)
    assert ref.status == auto.status == "Solve_Succeeded"
    assert auto.tf == ref.tf and auto.iterations == ref.iterations
    assert abs(auto.tf - 3.2430832775) < 4e-3                   # the 4 x 12 grid's own error


def test_cli_scaling_option(tmp_path, capsys):
    # `slew --scaling auto|on|off` on the Betts slew (Birkhoff LGL 4 x 12, default guess): auto the
    # scaled solve and the default, off the unscaled one; both at the best optimum; a bad value is a usage error
    import json

    from spectraltraj.cli import main as cli_main
    base = ["slew", "--inertia", "5621,4547,2364", "--axis", "1,0,0", "--angle", "150", "--umax", "50",
            "--transcription", "birkhoff", "--grid", "lgl", "--nodes", "12", "--segments", "4", "--no-plot"]
    recs = {}
    for mode in ("auto", "off", None):
        js = tmp_path / f"{mode}.json"
        assert cli_main(base + (["--scaling", mode] if mode else []) + ["--json", str(js)]) == 0
        recs[mode] = json.loads(js.read_text())
    assert recs[None]["tf"] == recs["auto"]["tf"] and recs[None]["iterations"] == recs["auto"]["iterations"]
    assert recs["auto"]["tf"] == pytest.approx(28.637025, abs=1e-6)
    assert abs(recs["auto"]["tf"] - recs["off"]["tf"]) <= 2e-8 * recs["off"]["tf"]
    assert recs["auto"]["iterations"] < recs["off"]["iterations"]
    assert cli_main(base + ["--scaling", "maybe"]) == 2
