"""Slew problem library: builders, validation, eigenaxis guess (no NLP solve here)."""
import math

import numpy as np
import pytest

from problems import slew
from spectraltraj.kinematics import exp_so3, log_so3, quat_to_matrix


def _skew_inv(A):
    return np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]]) / 2


def test_bilimoria_wie_metadata_and_structure():
    ocp = slew.bilimoria_wie()
    assert ocp.reference.tf == 3.2430
    assert ocp.reference.optimal_tf == slew.BILIMORIA_WIE_TF_STAR == 3.2430832775
    assert ocp.reference.eigenaxis_tf == pytest.approx(2 * math.sqrt(math.pi), rel=1e-14)
    # published optimum is 8.5 % below the eigenaxis time
    assert 1 - 3.2430 / ocp.reference.eigenaxis_tf == pytest.approx(0.085, abs=5e-4)
    assert (ocp.nx, ocp.nu) == (3, 3)
    assert ocp.free_final_time
    np.testing.assert_array_equal(ocp.u_lower, -np.ones(3))
    np.testing.assert_array_equal(ocp.u_upper, np.ones(3))
    np.testing.assert_allclose(ocp.attitude_state.final, np.diag([-1.0, -1.0, 1.0]), atol=1e-14)
    np.testing.assert_array_equal(ocp.x_initial, np.zeros(3))
    np.testing.assert_array_equal(ocp.x_final, np.zeros(3))


def test_euler_dynamics_full_inertia():
    J = np.array([[2.0, 0.1, 0.0], [0.1, 1.5, 0.05], [0.0, 0.05, 1.0]])
    ocp = slew.rest_to_rest(J, axis=(1, 0, 0), angle=1.0)
    fns = ocp.functions()
    rng = np.random.default_rng(3)
    for _ in range(3):
        w, u = rng.standard_normal(3), rng.standard_normal(3)
        wdot = np.asarray(fns.f(w, u, [], 0.0, np.eye(3).ravel())).ravel()
        np.testing.assert_allclose(J @ wdot + np.cross(w, J @ w), u, atol=1e-13)
        np.testing.assert_allclose(np.asarray(fns.omega(w, u, [], 0.0, np.zeros(9))).ravel(), w)


@pytest.mark.parametrize("kwargs, match", [
    (dict(inertia=(1.0, -1.0, 1.0)), "positive definite"),
    (dict(inertia=[[1, 2, 0], [2, 1, 0], [0, 0, 1]]), "positive definite"),
    (dict(inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
    (dict(inertia=(1.0, 2.0)), "3 \\(diagonal\\) or 9"),
    (dict(umax=0.0), "`umax` must be finite and > 0"),
    (dict(umax=(1.0, -1.0, 1.0)), "`umax` must be finite and > 0"),
    (dict(axis=(0, 0, 0)), "`axis` must be a nonzero"),
    (dict(axis=None, angle=None, target_quaternion=(1.0, 0.1, 0.0, 0.0)), "not a unit quaternion"),
    (dict(angle=180.0), "radians"),
    (dict(rate_max=0.0), "`rate_max` must be finite and > 0"),
    (dict(angle=0.0), "nothing to slew"),
    (dict(perturbation=-0.1), r"`perturbation` must be in \[0, pi\] rad, got -0.1"),
    (dict(perturbation="big"), "Expected `perturbation` to be a number of radians, got 'big'"),
])
def test_bad_input_raises_value_error(kwargs, match):
    base = dict(inertia=(1.0, 1.0, 1.0), axis=(0, 0, 1), angle=math.pi / 2)
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        slew.rest_to_rest(**base)


def test_normalize_quaternion_and_target_equivalence():
    q = np.array([math.cos(0.4), 0.0, math.sin(0.4), 0.0]) * 3.0
    ocp = slew.rest_to_rest(target_quaternion=q, normalize=True)
    ref = slew.rest_to_rest(axis=(0, 1, 0), angle=0.8)
    np.testing.assert_allclose(ocp.attitude_state.final, ref.attitude_state.final, atol=1e-14)
    np.testing.assert_allclose(ocp.attitude_state.final, np.asarray(quat_to_matrix(q / 3)), atol=1e-14)


def test_keep_out_constraint_and_boundary_check():
    cone = ((1.0, 0.0, 0.0), (math.sqrt(0.5), math.sqrt(0.5), 0.0), math.radians(20.0))
    ocp = slew.rest_to_rest(axis=(0, 0, 1), angle=math.pi / 2, keep_out=cone)
    fns = ocp.functions()
    np.testing.assert_allclose(fns.path_upper, [math.cos(math.radians(20.0))])
    # boresight x pointing at the keep-out direction (45 deg about z): (R b).s = 1
    R45 = np.asarray(exp_so3(np.array([0, 0, math.pi / 4])))
    val = float(fns.path(np.zeros(3), np.zeros(3), [], 0.0, R45.ravel(order="F")))
    assert val == pytest.approx(1.0, abs=1e-14)
    with pytest.raises(ValueError, match="violated by the final attitude"):
        slew.rest_to_rest(axis=(0, 0, 1), angle=math.pi / 4, keep_out=cone)


def test_motion_to_rest_rate_bound_violation():
    with pytest.raises(ValueError, match="violates `rate_max`"):
        slew.motion_to_rest(initial_rate=(1.0, 0.0, 0.0), rate_max=0.5)


def test_rate_limited_guess_is_bang_coast_bang():
    # J = I, 90 deg about z, |u| <= 1, |w| <= 0.8: accelerate 0.8 s, coast (pi/2 - 0.64)/0.8 s, brake 0.8 s
    ocp = slew.catalog()["rest-to-rest-rate-limited"]()
    assert ocp.reference.eigenaxis_tf == pytest.approx(1.6 + (math.pi / 2 - 0.64) / 0.8, rel=1e-14)
    g = slew.eigenaxis_guess(ocp, perturbation=0.0)
    np.testing.assert_allclose(g(1.2)["x"], [0.0, 0.0, 0.8], atol=1e-14)
    np.testing.assert_allclose(g(1.2)["u"], 0.0, atol=1e-14)


def test_eigenaxis_time_bilimoria_wie_and_gyroscopic_bound():
    assert slew.eigenaxis_time(np.ones(3), 1.0, math.pi, (0, 0, 1)) == pytest.approx(2 * math.sqrt(math.pi))
    # about the (1,1,1)/sqrt3 axis the admissible acceleration is sqrt(3): t = 2 sqrt(pi / sqrt3)
    t = slew.eigenaxis_time(np.ones(3), 1.0, math.pi, (1, 1, 1))
    assert t == pytest.approx(2 * math.sqrt(math.pi / math.sqrt(3)), rel=1e-14)


@pytest.mark.parametrize("name", ["bilimoria-wie", "rest-to-rest-full-inertia", "motion-to-rest",
                                  "rest-to-rest-rate-limited"])
def test_eigenaxis_guess_is_an_exact_admissible_trajectory(name):
    """Unperturbed guess: boundary values, kinematics R' = R skew(w), Euler's equations, torque and rate bounds."""
    ocp = slew.catalog()[name]()
    data = slew.slew_data(ocp)
    J, umax = data.inertia, data.umax
    g = slew.eigenaxis_guess(ocp, perturbation=0.0)
    assert g.T == pytest.approx(ocp.tf_guess)
    np.testing.assert_allclose(g(0.0)["R"], data.R0, atol=1e-13)
    np.testing.assert_allclose(g(0.0)["x"], data.initial_rate, atol=1e-13)
    np.testing.assert_allclose(g(g.T)["R"], data.Rf, atol=1e-12)
    np.testing.assert_allclose(g(g.T)["x"], 0.0, atol=1e-12)
    ts = np.linspace(0.0, g.T, 41)[1:-1] + 1e-3 * g.T / 40  # away from the switch instants
    h = 1e-6
    for t in ts:
        a, b, c = g(t - h), g(t), g(t + h)
        Rdot = (c["R"] - a["R"]) / (2 * h)
        np.testing.assert_allclose(_skew_inv(b["R"].T @ Rdot), b["x"], atol=1e-7)
        wdot = (c["x"] - a["x"]) / (2 * h)
        np.testing.assert_allclose(J @ wdot + np.cross(b["x"], J @ b["x"]), b["u"], atol=1e-7)
        assert np.all(np.abs(b["u"]) <= umax + 1e-12)
        if data.rate_max is not None:
            assert np.all(np.abs(b["x"]) <= data.rate_max + 1e-12)
    # vectorised call agrees with scalar calls
    batch = g(ts[:3])
    np.testing.assert_allclose(batch["R"][1], g(ts[1])["R"])


def test_eigenaxis_guess_perturbation_keeps_boundaries_and_breaks_symmetry():
    ocp = slew.bilimoria_wie()
    g0 = slew.eigenaxis_guess(ocp, perturbation=0.0)
    g = slew.eigenaxis_guess(ocp, perturbation=0.2, seed=4)
    np.testing.assert_allclose(g(0.0)["R"], np.eye(3), atol=1e-14)
    np.testing.assert_allclose(g(g.T)["R"], g0(g.T)["R"], atol=1e-12)
    mid = 0.5 * g.T
    dev = np.linalg.norm(np.asarray(log_so3(g0(mid)["R"].T @ g(mid)["R"])))
    assert dev == pytest.approx(0.2, rel=1e-9)  # exp(eps sin(pi/2) r), |r| = 1
    # the symmetric guess rotates about z only
    assert np.allclose(g0(mid)["x"][:2], 0.0) and not np.allclose(g(mid)["x"][:2], 0.0)


def _deviation(g0, g, t):
    return float(np.linalg.norm(np.asarray(log_so3(g0(t)["R"].T @ g(t)["R"]))))


@pytest.mark.parametrize("build", [
    lambda **kw: slew.rest_to_rest((5621.0, 4547.0, 2364.0), axis=(1, 0, 0), angle=np.deg2rad(150), umax=50, **kw),
    lambda **kw: slew.motion_to_rest((1.0, 1.2, 0.8), initial_rate=(0.2, -0.1, 0.3), axis=(0, 1, 0),
                                     angle=math.pi / 3, **kw),
])
def test_default_guess_breaks_the_eigenaxis_symmetry_deterministically(build):
    """The library default (no ``perturbation`` anywhere) is DEFAULT_PERTURBATION = 0.05 rad off the eigenaxis
    saddle, the same guess on every call; ``perturbation=`` still sets or removes it."""
    ocp = build()
    assert slew.DEFAULT_PERTURBATION == 0.05 and slew.slew_data(ocp).perturbation == 0.05
    g, again = slew.eigenaxis_guess(ocp), slew.eigenaxis_guess(build())
    g0 = slew.eigenaxis_guess(ocp, perturbation=0.0)
    mid = 0.5 * g.T
    assert _deviation(g0, g, mid) == pytest.approx(0.05, rel=1e-9)   # exp(eps sin(pi/2) r), |r| = 1
    for t in (0.3 * g.T, mid):
        for key in ("x", "u", "R"):
            np.testing.assert_array_equal(g(t)[key], again(t)[key])
    np.testing.assert_allclose(g(g.T)["R"], g0(g.T)["R"], atol=1e-12)   # zero at the ends
    bare = build(perturbation=0.0)
    assert slew.slew_data(bare).perturbation == 0.0
    assert _deviation(g0, slew.eigenaxis_guess(bare), mid) == 0.0
    assert _deviation(g0, slew.eigenaxis_guess(build(perturbation=0.2)), mid) == pytest.approx(0.2, rel=1e-9)


def test_every_catalogue_entry_has_a_perturbed_default_guess():
    for name, build in slew.catalog().items():
        ocp = build()
        eps = slew.slew_data(ocp).perturbation
        assert eps == (0.2 if name == "bilimoria-wie" else 0.05), name
        g = slew.eigenaxis_guess(ocp)
        assert _deviation(slew.eigenaxis_guess(ocp, perturbation=0.0), g, 0.5 * g.T) == pytest.approx(eps, rel=1e-9)
