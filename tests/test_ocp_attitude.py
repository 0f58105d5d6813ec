"""Attitude representations (quaternion, matrix, velocity) in both transcriptions.

Smooth rest-to-rest slew with J = I, min 1/2 int |u|^2, T = 1, angle theta about axis n:
by symmetry the eigenaxis cubic theta(t) = theta (3 t^2 - 2 t^3) is the solution
(omega is a quadratic polynomial, so every error comes from the attitude scheme),
with cost 6 theta^2 and R(t) = exp(theta(t) n).
"""
import numpy as np
import pytest

from spectraltraj.kinematics import exp_so3
from spectraltraj.ocp import BirkhoffPS, LagrangePS, Problem, solve

AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
THETA = np.pi / 2


def smooth_slew(theta=THETA):
    ocp = Problem("smooth-slew")
    w = ocp.state("omega", 3)
    u = ocp.control("u", 3)
    ocp.attitude("R", w, initial=np.eye(3), final=exp_so3(theta * AXIS))
    ocp.dynamics(w, u)
    ocp.boundary(w, initial=0.0, final=0.0)
    ocp.set_time(tf=1.0)
    ocp.minimize_lagrange(0.5 * (u.T @ u))
    return ocp


def R_exact(t, theta=THETA):
    return exp_so3((theta * (3 * t ** 2 - 2 * t ** 3))[..., None] * AXIS)


CASES = [(Tr, att) for Tr in (LagrangePS, BirkhoffPS)
         for att in ("quaternion", "matrix", "velocity", "quaternion-metric")]


@pytest.mark.parametrize("Tr,att", CASES)
def test_smooth_slew_every_representation(Tr, att):
    kw = dict(velocity_steps=8) if att == "velocity" else {}
    sol = solve(smooth_slew(), Tr(grid="lgl", nodes=14, attitude=att, **kw))
    assert sol.success, sol.status
    assert abs(sol.objective / (6 * THETA ** 2) - 1) < 1e-7
    tt = np.linspace(0, 1, 23)
    Rd = sol(tt)["R"]
    assert np.max(np.linalg.norm(Rd - R_exact(tt), axis=(1, 2))) < 1e-6
    np.testing.assert_allclose(sol.R, R_exact(sol.t), atol=1e-7)
    v = sol.verify()
    assert v["final_attitude_error_deg"] < 1e-6
    assert v["max_defect"] < 1e-8
    d = sol.to_dict()
    assert d["attitude"] == att and d["final_attitude_error_deg"] < 1e-6


@pytest.mark.parametrize("Tr", [LagrangePS, BirkhoffPS])
@pytest.mark.parametrize("att", ["quaternion", "matrix", "quaternion-metric"])
def test_attitude_spectral_convergence(Tr, att):
    errs = []
    for N in (6, 8, 10):
        sol = solve(smooth_slew(), Tr(grid="lgl", nodes=N, attitude=att))
        errs.append(abs(sol.objective / (6 * THETA ** 2) - 1))
    # measured: quaternion 4e-4, 1e-6, 2e-9; matrix 4e-3, 4e-5, 4e-7 (factor >= 30 per +2 nodes)
    assert errs[1] < errs[0] / 30 and errs[2] < errs[1] / 30, errs


def test_velocity_scheme_rk4_order():
    # the velocity scheme's attitude error is the RK4 error of eq. 66: 4th order in the step
    errs = []
    for steps in (1, 2):
        sol = solve(smooth_slew(), LagrangePS(grid="lgl", nodes=10, attitude="velocity", velocity_steps=steps))
        errs.append(np.max(np.linalg.norm(sol.R - R_exact(sol.t), axis=(1, 2))))
    assert 10 < errs[0] / errs[1] < 25, errs


@pytest.mark.parametrize("att", ["quaternion", "matrix", "quaternion-metric"])
def test_attitude_costate_hamiltonian_constant(att):
    # autonomous, fixed T: H = 1/2 |u|^2 + lambda_w^T u + pi^T omega is constant
    sol = solve(smooth_slew(), LagrangePS(grid="lgl", nodes=16, attitude=att))
    H = sol.hamiltonian
    # measured relative spread at N = 16: quaternion 7e-8, matrix 5e-6
    assert np.ptp(H) / np.max(np.abs(H)) < (1e-6 if att == "quaternion" else 2e-5)
    # Pontryagin: u = -lambda_omega
    np.testing.assert_allclose(sol.u, -sol.costates, atol=1e-8)
    # eigenaxis slew: the body-frame attitude costate is constant and parallel to the axis
    pi = sol.attitude_costate
    np.testing.assert_allclose(pi, np.outer(np.ones(len(pi)), pi.mean(0)), rtol=2e-5)
    assert np.linalg.norm(np.cross(pi.mean(0), AXIS)) < 1e-6 * np.linalg.norm(pi.mean(0))
    # analytic: lambda_w = -u = -theta''(t) n and lambda_w' = -pi, so pi = theta'''(t) n = -12 theta n
    np.testing.assert_allclose(pi.mean(0), -12 * THETA * AXIS, rtol=1e-5)


def test_quaternion_sign_free_final_constraint():
    # a 270 deg target reached the short way (90 deg about -n) without sign bookkeeping
    sol = solve(smooth_slew(theta=1.5 * np.pi), LagrangePS(nodes=14, attitude="quaternion"),
                guess=lambda t: dict(R=exp_so3(-0.5 * np.pi * t * AXIS)))
    assert sol.success
    assert abs(sol.objective - 6 * (0.5 * np.pi) ** 2) < 1e-6
    assert sol.verify()["final_attitude_error_deg"] < 1e-6


def test_multisegment_attitude_matches_analytic_solution():
    """3 matrix-attitude segments: the attitude at every node and between them against the analytic R(t), and
    the re-integration of the interpolated torque across the junctions.

    (Replaces a comparison of both sides of each junction: they are one shared NLP variable, so it could not
    fail.)  Measured: objective -1.3e-10 relative, attitude error 3.7e-8 (nodes and dense), re-integration
    attitude defect 6.0e-7 deg, rate defect 6.9e-10, final attitude error 2.0e-8 deg.
    """
    sol = solve(smooth_slew(), BirkhoffPS(grid="cgl", nodes=8, segments=3, attitude="matrix"))
    assert sol.success
    assert abs(sol.objective / (6 * THETA ** 2) - 1) < 1e-8
    np.testing.assert_allclose(sol.knot_times, [0.0, 1 / 3, 2 / 3, 1.0], atol=1e-14)
    assert np.max(np.linalg.norm(sol.R - R_exact(sol.t), axis=(1, 2))) < 2e-7
    tt = np.linspace(0, 1, 61)
    assert np.max(np.linalg.norm(sol(tt)["R"] - R_exact(tt), axis=(1, 2))) < 2e-7
    v = sol.verify()
    assert v["max_attitude_defect_deg"] < 5e-6 and v["max_defect"] < 1e-8
    assert v["final_attitude_error_deg"] < 1e-6
