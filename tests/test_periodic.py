"""Harmonic balance (spectraltraj.periodic) against literature values, closed forms and
independent shooting solves."""
import numpy as np
import casadi as ca
import pytest

from problems.periodic import (VDP_MU1_MAX_X, VDP_MU1_PERIOD, _rhs_numeric, cr3bp_l1, cr3bp_lyapunov,
                               duffing, gravity_gradient, jacobi_constant, shoot_autonomous, shoot_forced,
                               shoot_lyapunov, torque_free, torque_free_period, vanderpol)
from spectraltraj.kinematics import matrix_to_quat
from spectraltraj.ocp import Problem
from spectraltraj.periodic import (FourierCollocation, continuation, find_orbit, floquet_multipliers,
                                   hill_exponents, is_stable)


# ----------------------------------------------------------------------------- Van der Pol
@pytest.fixture(scope="module")
def vdp1():
    return FourierCollocation(harmonics=30).solve(vanderpol(1.0))


def test_vanderpol_mu1_period_and_amplitude(vdp1):
    s = vdp1
    assert s.success and s.points == 61
    assert abs(s.period - VDP_MU1_PERIOD) / VDP_MU1_PERIOD < 1e-9
    assert abs(s.amplitude() - VDP_MU1_MAX_X) < 1e-8
    assert s.defect < 1e-6 and s.residual < 1e-10


def test_vanderpol_exponential_convergence():
    pr = vanderpol(1.0)
    Ms = np.array([9, 13, 17, 21, 25, 29])
    err = []
    for M in Ms:
        s = FourierCollocation(points=M).solve(pr, verify=False)
        assert s.status == "converged"
        err.append(abs(s.period - VDP_MU1_PERIOD) / VDP_MU1_PERIOD)
    err = np.array(err)
    slope, icpt = np.polyfit(Ms, np.log(err), 1)
    fit = np.exp(icpt + slope * Ms)
    # geometric decay: a straight line in (M, log err) with rate >= 0.55 per point
    # (measured ~0.66, a factor ~14 per 4 points), within a factor 3 of every error
    assert slope < -0.55
    assert np.all(np.abs(np.log(err / fit)) < np.log(3.0))
    # an algebraic rate would be straight in (log M, log err): it fits much worse
    res_alg = np.polyfit(np.log(Ms), np.log(err), 1, full=True)[1][0]
    res_exp = np.polyfit(Ms, np.log(err), 1, full=True)[1][0]
    assert res_exp < 0.2 * res_alg


def test_birkhoff_form_agrees(vdp1):
    s = FourierCollocation(points=61, form="birkhoff").solve(vanderpol(1.0))
    assert s.success
    assert abs(s.period - vdp1.period) < 1e-11
    assert np.max(np.abs(s.x - vdp1.x)) < 1e-9


@pytest.mark.parametrize("mu", [0.5, 2.0])
def test_vanderpol_other_mu_against_shooting(mu):
    pr = vanderpol(mu)
    s = find_orbit(pr)
    assert s.success
    x0, T, defect = shoot_autonomous(_rhs_numeric(pr), s.x[0] + [1e-3, 0.0], s.period * 1.002, fix_index=1)
    assert defect < 1e-10
    assert abs(s.period - T) / T < 1e-10


def test_known_period_forced_linear_exact():
    # q'' + 2 z q' + q = cos(W t): the periodic response is exactly a cos(W t - phi)
    z, W = 0.1, 1.3
    pr = Problem("linear")
    q = pr.state("q")
    v = pr.state("v")
    pr.dynamics(q, v)
    pr.dynamics(v, ca.cos(W * pr.t) - 2 * z * v - q)
    pr.set_time(tf=2 * np.pi / W)
    pr.periodic = True
    s = FourierCollocation(points=7).solve(pr)
    H = 1.0 / (1 - W ** 2 + 2j * z * W)
    t = s.t
    exact = np.real(H * np.exp(1j * W * t))
    assert s.success and s.period == pytest.approx(2 * np.pi / W, rel=1e-15)
    assert np.max(np.abs(s.x[:, 0] - exact)) < 1e-12
    assert abs(s.amplitude() - abs(H)) < 1e-10


# ----------------------------------------------------------------------------- Duffing
@pytest.mark.parametrize("Omega,branch", [(0.8, "upper"), (1.2, "upper"), (1.2, "middle"), (1.2, "lower"),
                                          (1.5, "lower")])
def test_duffing_against_shooting(Omega, branch):
    pr = duffing(Omega=Omega, branch=branch)
    s = FourierCollocation(points=31).solve(pr)
    assert s.success
    x0, defect, amp = shoot_forced(_rhs_numeric(pr), s.x[0] + 1e-3, 2 * np.pi / Omega)
    assert defect < 1e-10
    assert np.max(np.abs(s.x[0] - x0)) < 1e-8
    assert abs(s.amplitude() - amp) < 1e-5  # shooting amplitude is sampled on 4001 points
    s.floquet = floquet_multipliers(s)
    expected_stable = branch != "middle"
    assert is_stable(s.floquet, autonomous=False) == expected_stable


def test_duffing_three_distinct_branches_at_fold_frequency():
    amps = [FourierCollocation(points=31).solve(duffing(Omega=1.2, branch=b)).amplitude()
            for b in ("lower", "middle", "upper")]
    assert amps[0] < amps[1] - 0.5 and amps[1] < amps[2] - 0.1


# ----------------------------------------------------------------------------- stability
def test_floquet_vs_hill_and_liouville(vdp1):
    fm = floquet_multipliers(vdp1)
    ex, hm = hill_exponents(vdp1)
    assert np.allclose(np.sort(np.abs(fm)), np.sort(np.abs(hm)), rtol=1e-6, atol=1e-12)
    assert np.min(np.abs(fm - 1)) < 1e-8  # trivial multiplier of an autonomous system
    # Liouville: det(monodromy) = exp(int_0^T div f dt), div f = mu (1 - x^2)
    div = np.mean(1 - vdp1.x[:, 0] ** 2) * vdp1.period
    assert abs(np.prod(fm).real / np.exp(div) - 1) < 1e-7


@pytest.mark.parametrize("case", ["duffing-middle", "duffing-upper", "cr3bp", "gravity-gradient"])
def test_floquet_vs_hill(case):
    if case.startswith("duffing"):
        s = FourierCollocation(points=31).solve(duffing(Omega=1.2, branch=case.split("-")[1]))
    elif case == "cr3bp":
        s = FourierCollocation(points=61).solve(cr3bp_lyapunov(jacobi=3.17))
    else:
        s = FourierCollocation(points=33).solve(gravity_gradient(0.02))
    assert s.success
    fm = floquet_multipliers(s)
    _, hm = hill_exponents(s)
    def tol(m):  # the trivial pair of the conservative CR3BP is a Jordan block at 1: its
        # eigenvalues move by ~sqrt(perturbation) in both methods
        return 1e-4 if (case == "cr3bp" and abs(m - 1) < 1e-3) else 1e-6 * max(1.0, abs(m))
    for m in fm:  # every Floquet multiplier is found by Hill's method
        assert np.min(np.abs(hm - m)) < tol(m)
    for m in hm:
        assert np.min(np.abs(fm - m)) < tol(m)


def test_gravity_gradient_circular_orbit_pitch_frequency():
    # e = 0: Earth-pointing equilibrium; pitch libration frequency sqrt(3 (B - A) / C) per orbit
    A, B, C = 1.0, 1.6, 2.0
    s = FourierCollocation(points=15).solve(gravity_gradient(0.0, inertia=(A, B, C)))
    ex, _ = hill_exponents(s)
    w = np.sqrt(3 * (B - A) / C)
    fm = floquet_multipliers(s)
    target = np.exp(2j * np.pi * w)
    assert np.min(np.abs(fm - target)) < 1e-9
    w_strip = abs(w - np.round(w))  # Hill exponents are reported in the fundamental strip
    assert np.min(np.abs(np.abs(ex.imag) - w_strip)) < 1e-9


# ----------------------------------------------------------------------------- CR3BP
def test_cr3bp_lyapunov_period_against_shooting():
    C = 3.15
    s = FourierCollocation(points=61).solve(cr3bp_lyapunov(jacobi=C))
    assert s.success
    assert abs(s.params["lam"]) < 1e-10
    assert abs(jacobi_constant(s.x[0]) - C) < 1e-12
    x0, T = shoot_lyapunov(C, s.x[0] + [2e-3, 0, 0, 0])
    assert abs(s.period - T) / T < 1e-10
    assert np.max(np.abs(s.x[0] - x0)) < 1e-9
    fm = floquet_multipliers(s)
    assert abs(fm[0]) > 100 and not is_stable(fm, True)  # L1 Lyapunov orbits are unstable
    assert np.isclose(abs(fm[0] * fm[-1]), 1.0, rtol=1e-6)  # symplectic pair


def test_cr3bp_no_orbit_outside_family():
    _, cl1 = cr3bp_l1()
    s = FourierCollocation(points=21).solve(cr3bp_lyapunov(jacobi=cl1 + 0.01))
    assert not s.success and "C(L1)" in s.reason


def test_cr3bp_family_continuation_period_increases():
    br = continuation(cr3bp_lyapunov(jacobi=3.18), "jacobi", 3.18, 3.14, method=FourierCollocation(points=61),
                      steps=4, stability=None)
    assert br.success, br.reason
    C = br.values
    T = np.array([p.period for p in br.points])
    assert C[-1] == pytest.approx(3.14, abs=1e-12)
    assert np.all(np.diff(C) < 0) and np.all(np.diff(T) > 0)  # larger orbits, longer periods
    x0, Tref = shoot_lyapunov(3.14, br.points[-1].x[0] + [1e-3, 0, 0, 0])
    assert abs(T[-1] - Tref) / Tref < 1e-9


# ----------------------------------------------------------------------------- rigid bodies
@pytest.mark.parametrize("inertia,omega0", [((1.0, 2.0, 3.0), (1.0, 0.1, 0.5)),   # about the minor axis
                                            ((1.0, 2.0, 3.0), (0.3, 0.2, 1.0)),   # about the major axis
                                            ((3.0, 1.5, 2.2), (0.2, 1.0, 0.6))])  # unsorted inertia
def test_torque_free_period_closed_form(inertia, omega0):
    pr = torque_free(inertia, omega0, attitude=False)
    s = FourierCollocation(points=51).solve(pr)
    assert s.success
    T = torque_free_period(inertia, omega0)
    assert abs(s.period - T) / T < 1e-10
    assert np.max(np.abs(s.params["lam"])) < 1e-12
    I = np.array(inertia)
    E = np.sum(I * s.x ** 2, axis=1)  # energy conserved at every node
    assert np.ptp(E) < 1e-10


def test_torque_free_attitude_matrix_metric():
    I, w0 = (1.0, 2.0, 3.0), (1.0, 0.1, 0.5)
    s = FourierCollocation(points=51).solve(torque_free(I, w0))
    assert s.success
    h = np.array(I) * np.array(w0)
    assert np.max(np.abs(s.axis - h / np.linalg.norm(h))) < 1e-10  # precession about the momentum
    assert s.defect < 1e-10  # attitude re-integrated with DOP853 over the period
    R = s.attitude(np.array([0.0, 0.3 * s.period]))
    w = np.asarray(s(np.array([0.3 * s.period]))[0])
    hin = R[1] @ (np.array(I) * w)  # inertial angular momentum is constant
    assert np.max(np.abs(hin - h)) < 1e-9


@pytest.fixture(scope="module")
def gg_reference():
    pr = gravity_gradient(0.1)
    return FourierCollocation(points=65).solve(pr)


def test_gravity_gradient_full_revolution_quaternion_antiperiodic(gg_reference):
    s = gg_reference
    assert s.success and s.defect < 1e-10
    tt = np.linspace(0, 2 * np.pi, 301)
    q = np.array(matrix_to_quat(s.attitude(tt)))
    for j in range(1, len(q)):
        if q[j] @ q[j - 1] < 0:
            q[j] = -q[j]
    assert np.allclose(q[-1], -q[0], atol=1e-10)  # continuous quaternion field: q(T) = -q(0)


def test_gravity_gradient_matrix_vs_quaternion_metric(gg_reference):
    pr = gravity_gradient(0.1)
    err = {}
    for att in ("matrix", "quaternion", "quaternion2T"):
        for M in (16, 24, 32):
            s = FourierCollocation(points=M, attitude=att).solve(pr)
            e = np.max(np.abs(s.R - gg_reference.attitude(s.t)))
            err[att, M] = (e, s.success, s.defect)
    # matrix metric: exponential convergence, periodic to 1e-10 at 32 points
    e16, e24, e32 = (err["matrix", M][0] for M in (16, 24, 32))
    assert e24 < 1e-2 * e16 and e32 < 1e-2 * e24 and e32 < 1e-9
    assert err["matrix", 32][1] and err["matrix", 32][2] < 1e-9
    # quaternion metric on T: no periodic solution (q(T) = -q(0)); never reported as an orbit
    for M in (16, 24, 32):
        assert not err["quaternion", M][1]
        assert err["quaternion", M][0] > 1e-2
    # on 2T it converges, but much less accurately than the matrix metric with the same points
    q16, q24, q32 = (err["quaternion2T", M][0] for M in (16, 24, 32))
    assert q24 < 0.1 * q16 and q32 < 0.1 * q24
    assert q32 > 100 * e32


# ----------------------------------------------------------------------------- continuation
def test_duffing_continuation_folds_and_stability():
    br = continuation(duffing(Omega=0.9), "Omega", 0.9, 1.45, method=FourierCollocation(points=21), steps=12)
    assert br.success, br.reason
    assert len(br.folds) == 2
    folds = br.values[br.folds]
    assert 1.25 < folds.max() < 1.3 and 1.08 < folds.min() < 1.14
    st = br.stable
    i, j = sorted(br.folds)
    # stable upper branch, unstable between the folds, stable lower branch
    assert st[:i - 1].all() and not st[i + 1:j - 1].any() and st[j + 1:].all()
    # at a fold (saddle-node) one multiplier passes through 1
    for k in (i, j):
        near = min(np.min(np.abs(br.points[k + d].floquet - 1)) for d in (-1, 0))
        assert near < 0.1
    # a point on the unstable part against shooting
    p = br.points[(i + j) // 2]
    x0, defect, _ = shoot_forced(_rhs_numeric(p.problem, p=[p.params["Omega"]]), p.x[0] + 1e-4,
                                 2 * np.pi / p.params["Omega"])
    assert np.max(np.abs(p.x[0] - x0)) < 1e-8


def test_continuation_rejects_unknown_parameter():
    with pytest.raises(ValueError, match="valid"):
        continuation(vanderpol(1.0), "nope", 1.0, 2.0)


# ----------------------------------------------------------------------------- IPOPT, periodic OCP
def test_ipopt_feasibility_matches_newton(vdp1):
    s = FourierCollocation(points=61, solver="ipopt").solve(vanderpol(1.0))
    assert s.success
    assert abs(s.period - vdp1.period) < 1e-11


def test_periodic_optimal_control_tracking_closed_form():
    # min int_0^{2pi} (x - cos t)^2 + u^2 dt, x' = u, x periodic: Euler-Lagrange x'' = x - cos t
    # gives x* = cos(t) / 2, u* = -sin(t) / 2 and the optimal cost pi / 2
    from problems.periodic import periodic_tracking
    pr = periodic_tracking()
    s = FourierCollocation(points=15, solver="ipopt").solve(pr)
    assert s.success
    assert np.max(np.abs(s.x[:, 0] - 0.5 * np.cos(s.t))) < 1e-9
    assert np.max(np.abs(s.u[:, 0] + 0.5 * np.sin(s.t))) < 1e-9
    assert abs(s.extra["objective"] - np.pi / 2) < 1e-9
    with pytest.raises(ValueError, match="ipopt"):
        FourierCollocation(points=15).solve(pr)


def test_bad_sizes_and_rest_body_are_rejected():
    from spectraltraj.periodic import FourierCollocation
    from spectraltraj.periodic.collocation import MAX_POINTS
    from problems.periodic import torque_free

    with pytest.raises(ValueError, match="`points` <= "):
        FourierCollocation(points=MAX_POINTS + 1)
    with pytest.raises(ValueError, match="`omega0` must be non-zero"):
        torque_free(omega0=(0.0, 0.0, 0.0))


def test_continuation_refines_a_too_coarse_first_grid():
    """41 points do not resolve the mu = 1 cycle to the verification tolerance (closure 3.3e-5):
    the first point is refined (41 -> 83) instead of failing; with refine=0 it fails, saying why."""
    from problems.periodic import VDP_MU1_PERIOD
    br = continuation(vanderpol(1.0), "mu", 1.0, 1.2, method=FourierCollocation(points=41), steps=3)
    assert br.success, br.reason
    first = br.points[0]
    assert first.points == 83 and abs(first.period - VDP_MU1_PERIOD) < 1e-10
    stuck = continuation(vanderpol(1.0), "mu", 1.0, 1.2, method=FourierCollocation(points=41), steps=3, refine=0)
    assert not stuck.success and "misses closure" in stuck.reason and not stuck.points
