"""Minimum-time slews solved end to end: Bilimoria-Wie, analytic eigenaxis solutions, Pontryagin checks,
and every slew problem through every compatible transcription against one answer (rockit's pattern)."""
import math
import warnings

import numpy as np
import pytest

from problems import slew
from spectraltraj.kinematics import log_so3
from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve

TRANSCRIPTIONS = {"birkhoff": BirkhoffPS, "lagrange": LagrangePS}

#: Independent answers: separated Hermite-Simpson with quaternion states (scripts/bench_slew.py,
#: ``hermite_simpson(problem, K, eigenaxis_guess(problem))``) at K = 200 and 400 intervals; the
#: two agree to < 2e-5 (motion-to-rest: K = 200 only). Bilimoria-Wie: switch-time shooting.
REFERENCE_TF = {
    "bilimoria-wie": slew.BILIMORIA_WIE_TF_STAR,
    "rest-to-rest-full-inertia": 2.78030,
    "motion-to-rest": 2.24281,
    "rest-to-rest-rate-limited": 2.59388,
    "rest-to-rest-keep-out": 2.42341,
}


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _angle_deg(Ra, Rb):
    return math.degrees(float(np.linalg.norm(np.asarray(log_so3(np.asarray(Ra).T @ np.asarray(Rb))))))


_CACHE = {}


def _solve(name, kind, attitude, nodes, segments, warm=True):
    """Solve catalogue problem ``name``, warm-started from a coarse Birkhoff/quaternion solution."""
    key = (name, kind, attitude, nodes, segments, warm)
    if key not in _CACHE:
        problem = slew.catalog()[name]()
        guess = slew.eigenaxis_guess(problem)
        if warm:
            guess = _solve(name, "birkhoff", "quaternion", 24, 1, warm=False)[1]
        tr = TRANSCRIPTIONS[kind](grid="cgl", nodes=nodes, segments=segments, attitude=attitude)
        _CACHE[key] = (problem, solve(problem, tr, guess=guess))
    return _CACHE[key]


@pytest.mark.parametrize("attitude", ["quaternion", "matrix", "velocity"])
def test_bilimoria_wie_final_time(attitude):
    """4 segments of degree 12, Birkhoff: within 2e-3 of t_f* = 3.2430832775 (measured +1.8e-4 quaternion and
    velocity, +1.4e-3 matrix), clear of the other stationary points (3.2855, the eigenaxis time 3.5449).

    The switch-refined optimum to 1e-8, from 4, 6 and 8 coarse segments: tests/test_ocp_refine.py.
    """
    problem, sol = _solve("bilimoria-wie", "birkhoff", attitude, 12, 4)
    assert sol.success, sol.status
    assert abs(sol.tf - slew.BILIMORIA_WIE_TF_STAR) < 2e-3
    assert sol.tf < problem.reference.eigenaxis_tf - 0.25  # the nutating optimum, not the eigenaxis


def test_bilimoria_wie_lagrange_quaternion():
    problem, sol = _solve("bilimoria-wie", "lagrange", "quaternion", 20, 2)
    assert sol.success, sol.status
    assert abs(sol.tf - slew.BILIMORIA_WIE_TF_STAR) < 2e-3   # measured +1.8e-3 (switches inside the 2 segments)


def test_betts_slew_default_guess_leaves_the_eigenaxis_saddle():
    """issue 11: J = diag(5621, 4547, 2364) kg m^2, 150 deg about x, |u_i| <= 50 N m (Betts).  From the bare
    eigenaxis guess IPOPT stops after 1000 iterations at the eigenaxis time 34.31 s; the library default guess
    (perturbation DEFAULT_PERTURBATION = 0.05 rad) reaches the optimum of this grid.

    Optimum 28.63067: switch refinement (knots at the switches, Lagrange LGL 6 x 12) 28.6306685, Birkhoff
    CGL 16 x 20 28.630675; this 4 x 12 grid, with switches inside segments, measured 28.660745 (+1.1e-3).
    """
    problem = slew.rest_to_rest(inertia=(5621, 4547, 2364), axis=(1, 0, 0), angle=np.deg2rad(150), umax=50)
    assert problem.reference.eigenaxis_tf == pytest.approx(34.3112, abs=1e-4)
    sol = solve(problem, LagrangePS(grid="lgl", nodes=12, segments=4), guess=slew.eigenaxis_guess(problem))
    assert sol.success, sol.status
    assert sol.tf == pytest.approx(28.63067, rel=1.5e-3)
    assert sol.tf > 28.63067   # a coarse grid cannot do better than the optimum here (measured +0.030)
    ver = sol.verify()          # rates ~0.1 rad/s: re-integration confirms the trajectory
    assert ver["max_defect"] < 1e-6 and ver["final_attitude_error_deg"] < 1e-4


def test_symmetric_eigenaxis_guess_stays_on_eigenaxis_solution():
    """Why the guess is perturbed: from the unperturbed guess IPOPT returns the eigenaxis time 2 sqrt(pi)."""
    problem = slew.bilimoria_wie()
    sol = solve(problem, LagrangePS(nodes=10, segments=2), guess=slew.eigenaxis_guess(problem, perturbation=0.0))
    assert sol.success, sol.status
    assert sol.tf == pytest.approx(2 * math.sqrt(math.pi), abs=1e-6)
    np.testing.assert_allclose(sol.u[:, :2], 0.0, atol=1e-8)  # no torque off the eigenaxis


@pytest.mark.parametrize("kind, kw", [
    ("birkhoff", dict(pure=False)),
    pytest.param("birkhoff", dict(pure=True), marks=pytest.mark.xfail(
        strict=True, reason="pure Birkhoff: the top mode of V is (nearly) invisible in X, the exactly resolved "
                            "optimum is non-isolated; IPOPT crawls to tf = 5.8553995 < analytic and stops at "
                            "Maximum_Iterations_Exceeded (see BirkhoffPS docstring)")),
    ("lagrange", {}),
])
def test_rest_to_rest_principal_axis_reintegration(kind, kw):
    """Rotation about a principal axis from the symmetric guess: the eigenaxis solution, analytic.

    (A stationary point, not the optimum: from the default perturbed guess IPOPT finds t_f = 5.131 < 5.855.)

    J = diag(1, 2, 3), 2 rad about z, |u| <= (0.5, 0.5, 0.7): the body-z manoeuvre is bang-bang with
    acceleration 0.7/3 and t_f = 2 sqrt(2 / (0.7/3)); with 2 segments the switch sits on the knot, the
    solution is smooth per segment and re-integration (DOP853, rtol 1e-10) reproduces it.  The switch
    sits on the knot, so ``pure=False`` (exact top-mode equation) is the right Birkhoff form here.
    """
    problem = slew.rest_to_rest((1.0, 2.0, 3.0), axis=(0, 0, 1), angle=2.0, umax=(0.5, 0.5, 0.7))
    sol = solve(problem, TRANSCRIPTIONS[kind](nodes=10, segments=2, **kw),
                guess=slew.eigenaxis_guess(problem, perturbation=0.0), ipopt_options={"max_iter": 300})
    assert sol.success, sol.status
    assert sol.tf == pytest.approx(2 * math.sqrt(2.0 / (0.7 / 3.0)), rel=1e-7)
    ver = sol.verify()
    assert ver["final_attitude_error_deg"] < 1e-6
    assert ver["max_defect"] < 1e-7
    assert ver["max_attitude_defect_deg"] < 1e-6


def _switching_check(problem, sol):
    lam = sol.costates[:, problem.state_slice("w")]
    sig = slew.switching_functions(problem, lam)
    umax = slew.slew_data(problem).umax
    checked = 0
    for i in range(3):
        sat = (np.abs(sol.u[:, i]) > 0.999 * umax[i]) & (np.abs(sig[:, i]) > 0.05 * np.abs(sig[:, i]).max())
        # Pontryagin: u_i = -umax_i sign(sigma_i)
        np.testing.assert_array_equal(np.sign(sol.u[sat, i]), -np.sign(sig[sat, i]))
        checked += int(sat.sum())
        # every sign change of the saturated control lies between consecutive zero crossings of sigma
        crossings = np.flatnonzero(np.diff(np.sign(sig[:, i])) != 0)
        switches = np.flatnonzero(np.diff(np.sign(sol.u[:, i])) != 0)
        assert len(crossings) == len(switches)
    assert checked > 0.8 * sol.u.size


def _xfail(reason):
    return pytest.mark.xfail(strict=True, reason=reason)


#: measured (20 x 2 Lagrange): the active-constraint Jacobian of the differentiation form at the bang-bang optimum
#: is nearly rank deficient (smallest singular values 1e-6 of the largest, CGL and LGL alike; LGL one exactly
#: null), so the multipliers nu and the covector estimate nu / w are ill-determined; pure Birkhoff: 3e-4, |H+1| 0.01
_H_OSC = ("core: the differentiation-form constraints (Lagrange dynamics, eq. 42 kinematics) have a nearly rank "
          "deficient active Jacobian at the bang-bang optimum, so nu / w oscillates node to node; not the CGL grid: "
          "LGL gives |H+1| 21 (20 x 2) and 9.9 with switch-refined knots ({})")


@pytest.mark.parametrize("kind, attitude", [
    ("birkhoff", "quaternion"),
    pytest.param("birkhoff", "matrix", marks=_xfail(_H_OSC.format("matrix attitude costate, |H+1| up to 3.8"))),
    pytest.param("lagrange", "quaternion", marks=_xfail(_H_OSC.format("Lagrange costates, |H+1| up to 40"))),
    pytest.param("lagrange", "matrix", marks=_xfail(_H_OSC.format("Lagrange costates, |H+1| up to 16"))),
])
def test_bilimoria_wie_hamiltonian_constant(kind, attitude):
    """Min-time with free t_f and cost t_f: H = -1 along the optimal trajectory (transversality)."""
    nodes, segments = (12, 4) if kind == "birkhoff" else (20, 2)
    problem, sol = _solve("bilimoria-wie", kind, attitude, nodes, segments)
    assert sol.success
    assert np.max(np.abs(sol.hamiltonian + 1.0)) < 0.03


@pytest.mark.parametrize("kind", ["birkhoff", "lagrange"])
@pytest.mark.parametrize("attitude", ["quaternion", "matrix"])
def test_hamiltonian_quadrature_is_tf_stationarity(kind, attitude):
    """Exact KKT identity: d/dt_f of the Lagrangian is 1 + sum_s dtau_s sum_j w_j H_j = 0.

    Holds only if ``Solution.hamiltonian`` carries the transcription's own kinematics term (matrix attitude:
    pi^T omega with pi the multipliers of eq. 42 over the weights); dropping it breaks the identity by O(1).
    """
    nodes, segments = (12, 4) if kind == "birkhoff" else (20, 2)
    problem, sol = _solve("bilimoria-wie", kind, attitude, nodes, segments)
    assert sol.success
    w = np.asarray(sol.transcription.basis().weights)
    H = sol.hamiltonian.reshape(segments, -1)
    mean = np.sum(np.diff(sol.knots)[:, None] * w[None, :] * H)
    assert abs(mean + 1.0) < 1e-7
    if attitude == "matrix":
        kin = np.einsum("ni,ni->n", sol.attitude_costate, sol.omega).reshape(segments, -1)
        assert abs(np.sum(np.diff(sol.knots)[:, None] * w[None, :] * (H - kin)) + 1.0) > 0.1


@pytest.mark.parametrize("kind, attitude", [
    ("birkhoff", "quaternion"),
    ("birkhoff", "matrix"),
    ("lagrange", "quaternion"),
    pytest.param("lagrange", "matrix", marks=_xfail("core: Lagrange/matrix rate costates change sign away "
                                                   "from the torque switches")),
])
def test_bilimoria_wie_switching_functions(kind, attitude):
    """Switching functions J^{-T} lambda_w: u_i = -umax sign(sigma_i), one zero crossing per torque switch."""
    nodes, segments = (12, 4) if kind == "birkhoff" else (20, 2)
    problem, sol = _solve("bilimoria-wie", kind, attitude, nodes, segments)
    assert sol.success
    _switching_check(problem, sol)


CASES = [(name, kind, att) for name in REFERENCE_TF for kind in TRANSCRIPTIONS
         for att in ("quaternion", "matrix")] + [("rest-to-rest-keep-out", "birkhoff", "velocity"),
                                                 ("motion-to-rest", "birkhoff", "velocity")]


@pytest.mark.parametrize("name, kind, attitude", CASES)
def test_every_slew_through_every_transcription(name, kind, attitude):
    """One answer per problem (independent Hermite-Simpson / switch-time shooting), every transcription agrees.

    12 x 2 nodes, switches inside the segments: measured t_f errors +6e-5 .. +5.8e-3 relative.
    Not checked: boundary states, final attitude, torque and rate bounds and the keep-out cone *at the nodes*
    (the NLP imposes them).  Checked instead: re-integration of the interpolated torques (measured final attitude
    error <= 6.5e-4 deg, attitude defect <= 2.9e-2 deg) and the rate bound / cone *between* the nodes
    (measured overshoot <= 1.5e-2 rad/s of 0.8, cone intrusion <= 5.2e-3 deg).
    """
    problem, sol = _solve(name, kind, attitude, 12, 2)
    assert sol.success, sol.status
    assert sol.tf == pytest.approx(REFERENCE_TF[name], rel=1e-2)
    ver = sol.verify()
    assert ver["final_attitude_error_deg"] < 2e-3 and ver["max_attitude_defect_deg"] < 0.06
    assert ver["max_defect"] < 5e-4
    data = slew.slew_data(problem)
    dense = sol(np.linspace(sol.t[0], sol.t[-1], 801))
    if data.rate_max is not None:
        assert np.max(np.abs(dense["x"]) - data.rate_max) < 0.03
    for b, s, alpha in data.keep_out:  # the cone is active and (nearly) respected between the nodes
        sep = np.degrees(np.arccos(np.clip(np.einsum("nij,j,i->n", np.asarray(dense["R"]), b, s), -1, 1)))
        assert math.degrees(alpha) - 1e-2 < sep.min() < math.degrees(alpha) + 1e-3
