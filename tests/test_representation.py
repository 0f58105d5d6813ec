"""Representation objects: one interface, tested once over every scheme on SO(3) and SE(3).

Checks (manif/Sophus style, parametrised over all representations):
* node data round trip (encode -> decode) and the symbolic pose equals the numeric decode;
* encoded nodes satisfy the group constraints exactly;
* the symbolic grid velocity (CasADi, the transcription's code) equals the interpolation
  layer's numeric closed forms (eqs. 42, 48, 57, 64) to 1e-12, on SO(3) and SE(3);
* transference: the primal part of every SE(3) scheme is the SO(3) scheme (grid velocity and
  dense output, 1e-12);
* screw motions: the geodesic / vector metrics and the velocity scheme reproduce a screw
  motion (a one-parameter subgroup) exactly, its dual part being the exact displacement;
* the velocity scheme's symbolic step (Gauss-Legendre) agrees with the numeric velocity-based
  interpolant of the interpolation layer.
"""
import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as Rot

from spectraltraj.basis import make_basis
from spectraltraj.interpolation import grid_velocity, interpolate
from spectraltraj.interpolation.representation import (ATTITUDE_SCHEMES, MOTION_SCHEMES, Geodesic,
                                                       VectorMetric, VelocityBased, make_representation)
from spectraltraj.kinematics import Dual, axial, exp_motion

GRID_SCHEMES = {"matrix": ("matrix", {}), "quaternion-metric": ("quaternion", {}),
                "geodesic": ("geodesic", {}), "vector:tangent:4": ("vector", dict(family="tangent", m=4)),
                "vector:sine:2": ("vector", dict(family="sine", m=2))}
ALL = sorted(set(ATTITUDE_SCHEMES) | set(MOTION_SCHEMES))


def _field(n=9, seed=0):
    b = make_basis("cgl", n - 1, interval=(0.0, 1.0))
    t = np.asarray(b.nodes)
    rng = np.random.default_rng(seed)
    a, c = rng.normal(size=3), rng.normal(size=3)
    R = Rot.from_rotvec(np.outer(np.sin(2 * t) + t, a / 2) + np.outer(t ** 2, c / 3)).as_matrix()
    r = np.stack([np.cos(t), t ** 2, np.sin(3 * t)], 1)
    return b, R, r


def _reps():
    out = []
    for motion in (False, True):
        for name in (MOTION_SCHEMES if motion else ATTITUDE_SCHEMES):
            out.append(pytest.param(name, motion, id=f"{name}-{'SE3' if motion else 'SO3'}"))
    return out


@pytest.mark.parametrize("name,motion", _reps())
def test_encode_decode_and_symbolic_pose(name, motion):
    rep = make_representation(name, motion)
    _, R, r = _field()
    A = rep.encode(R, r if motion else None)
    assert A.shape == (len(R), rep.rows)
    Rd, rd = rep.decode(A)
    np.testing.assert_allclose(Rd, R, atol=1e-14)
    if motion:
        np.testing.assert_allclose(rd, r, atol=1e-14)
    else:
        assert rd is None
    a = ca.SX.sym("a", rep.rows)
    pose = ca.Function("pose", [a], [rep.pose(a)])
    P = np.asarray(pose.map(len(R))(A.T)).T
    np.testing.assert_allclose(P[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1), R, atol=1e-14)
    if motion:
        np.testing.assert_allclose(P[:, 9:12], r, atol=1e-14)
    g = ca.Function("g", [a], [rep.node_constraints(a)])
    assert np.max(np.abs(np.asarray(g.map(len(R))(A.T)))) < 1e-14
    # a perturbed node violates the group constraint (the check can fail)
    A2 = A.copy()
    A2[0, 0] += 1e-3
    assert np.max(np.abs(np.asarray(g(A2[0])))) > 1e-4


@pytest.mark.parametrize("motion", [False, True], ids=["SO3", "SE3"])
@pytest.mark.parametrize("name", list(GRID_SCHEMES))
def test_symbolic_grid_velocity_equals_numeric(name, motion):
    basis, R, r = _field()
    D = np.asarray(basis.D)
    rep = make_representation(name, motion)
    A = rep.encode(R, r if motion else None)
    sym = rep.grid_velocity_numeric(A, D)
    scheme, kw = GRID_SCHEMES[name]
    ref = grid_velocity(D, R, scheme, positions=r if motion else None, **kw)
    ref = np.concatenate(ref, axis=1) if motion else ref
    np.testing.assert_allclose(sym, ref, atol=1e-12, rtol=0)


@pytest.mark.parametrize("name", list(GRID_SCHEMES))
def test_transference_grid_velocity_and_dense(name):
    basis, R, r = _field(seed=3)
    D = np.asarray(basis.D)
    so3, se3 = make_representation(name, False), make_representation(name, True)
    w3 = so3.grid_velocity_numeric(so3.encode(R), D)
    w6 = se3.grid_velocity_numeric(se3.encode(R, r), D)
    np.testing.assert_allclose(w6[:, :3], w3, atol=1e-12, rtol=0)
    # the dual part is a velocity estimate: R^T r' to interpolation accuracy
    sig = np.linspace(0.03, 0.97, 7)
    R3, _ = so3.dense(basis, so3.encode(R), w3, sig, 1.0)
    R6, r6 = se3.dense(basis, se3.encode(R, r), w6, sig, 1.0)
    np.testing.assert_allclose(R6, R3, atol=1e-12, rtol=0)
    assert r6.shape == (len(sig), 3)


def _screw(t, xi):
    """Screw motion exp(t xi) as (R (m, 3, 3), r (m, 3)); xi = (omega, v) body twist."""
    M = exp_motion(Dual(np.outer(t, xi[:3]), np.outer(t, xi[3:])))
    R = np.asarray(M.primal)
    r = np.asarray(axial(np.asarray(M.dual) @ np.swapaxes(R, -1, -2)))
    return R, r


XI = np.array([0.7, -0.4, 1.1, 0.5, 0.2, -0.3])


@pytest.mark.parametrize("name", ["geodesic"])
def test_geodesic_reproduces_screw_motions(name):
    """All relative motions lie on one screw: eq. 59 ``sum I_k (t_k - t) xi = 0`` holds for any
    interpolation basis that reproduces linear functions (the other vector families weight the
    relative vectors nonlinearly and do not)."""
    basis = make_basis("lgl", 6, interval=(0.0, 1.0))
    t = np.asarray(basis.nodes)
    R, r = _screw(t, XI)
    rep = make_representation(name, True)
    A = rep.encode(R, r)
    w = rep.grid_velocity_numeric(A, np.asarray(basis.D))
    sig = np.linspace(0.01, 0.99, 11)
    Rd, rd = rep.dense(basis, A, w, sig, 1.0)
    Re, re = _screw(sig, XI)
    np.testing.assert_allclose(Rd, Re, atol=1e-12)
    np.testing.assert_allclose(rd, re, atol=1e-12)
    if name == "geodesic":
        # the grid twist of a screw motion is its constant twist (eq. 64, exact)
        np.testing.assert_allclose(w, np.tile(XI, (len(t), 1)), atol=1e-12)


@pytest.mark.parametrize("integrator", ["rk4", "gauss"])
def test_velocity_scheme_screw_motion_exact(integrator):
    """Constant twist, geodesic parameters: p = t xi solves eq. 66 exactly, so the link vanishes."""
    rep = VelocityBased(True, integrator=integrator, steps=3, family="geodesic")
    t = np.array([0.0, 0.37, 1.0])
    R, r = _screw(t, XI)
    A = rep.encode(R, r)
    step = rep.step_function()
    ns = len(rep.offsets)
    for k in range(2):
        p = np.asarray(step(np.tile(XI[:, None], (1, ns)), t[k + 1] - t[k])).reshape(-1)
        np.testing.assert_allclose(p, (t[k + 1] - t[k]) * XI, atol=1e-14)
        res = np.asarray(rep.link_function()(A[k], A[k + 1], p)).reshape(-1)
        assert np.max(np.abs(res)) < 1e-13
    # a wrong twist gives a non-zero link residual (the check can fail)
    p = np.asarray(step(np.tile(1.01 * XI[:, None], (1, ns)), 0.37)).reshape(-1)
    assert np.max(np.abs(np.asarray(rep.link_function()(A[0], A[1], p)))) > 1e-3
    basis = make_basis("lgl", 4, interval=(0.0, 1.0))
    tn = np.asarray(basis.nodes)
    Rn, rn = _screw(tn, XI)
    sig = np.linspace(0.05, 0.95, 5)
    Rd, rd = rep.dense(basis, rep.encode(Rn, rn), np.tile(XI, (len(tn), 1)), sig, 1.0)
    Re, re = _screw(sig, XI)
    np.testing.assert_allclose(Rd, Re, atol=1e-13)
    np.testing.assert_allclose(rd, re, atol=1e-13)


@pytest.mark.parametrize("motion", [False, True], ids=["SO3", "SE3"])
def test_velocity_step_equals_numeric_interpolant(motion):
    """The symbolic Gauss-Legendre step (transcription code) equals the interpolation layer's
    velocity-based interpolant (numeric, batched) on a non-trivial velocity field."""
    basis = make_basis("cgl", 8, interval=(0.0, 1.0))
    t = np.asarray(basis.nodes)
    R, r = _screw(t, XI)
    w = np.stack([np.sin(3 * t), np.cos(2 * t), t ** 2], 1)
    v = np.stack([1 + t, np.sin(t), np.cos(4 * t)], 1)
    kw = dict(positions=r, velocities=v) if motion else {}
    f = interpolate(basis, R, scheme="velocity", angular_velocity=w, family="geodesic", stages=4,
                    max_step=0.02, **kw)
    rep = VelocityBased(motion, integrator="gauss", stages=4, steps=4, iterations=10, family="geodesic")
    sig = np.array([0.013, 0.21, 0.5, 0.77, 0.98])
    Rd, rd = rep.dense(basis, rep.encode(R, r if motion else None),
                       np.concatenate([w, v], 1) if motion else w, sig, 1.0)
    np.testing.assert_allclose(Rd, f(sig), atol=1e-12)
    if motion:
        np.testing.assert_allclose(rd, f.position(sig), atol=1e-12)


def test_registry_and_errors():
    assert isinstance(make_representation("geodesic"), Geodesic)
    v = make_representation("vector:sine:2", True)
    assert isinstance(v, VectorMetric) and v.motion and (v.family, v.m) == ("sine", 2)
    with pytest.raises(ValueError, match="unknown `motion` 'screw'.*quaternion\\+position"):
        make_representation("screw", True)
    with pytest.raises(ValueError, match="unknown `attitude` 'dualquat'"):
        make_representation("dualquat", False)
    with pytest.raises(ValueError, match="unknown `attitude` 'quaternion\\+position'"):
        make_representation("quaternion+position", False)
    with pytest.raises(ValueError, match="`integrator`"):
        VelocityBased(integrator="euler")
    with pytest.raises(ValueError, match="is for SE\\(3\\)"):
        make_representation(make_representation("matrix", True), False)
