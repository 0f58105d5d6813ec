"""Dual algebra, motion tensors, dual quaternions, closest motion and converters (issue 3)."""
import math

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as Rot

import spectraltraj.kinematics as kin
from spectraltraj.kinematics import dual as K
from spectraltraj.kinematics.dual import Dual

# safe denominators on the numeric path: no divide-by-zero / invalid-value warnings anywhere
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

RNG = np.random.default_rng(99)


def rand_rot(n, seed):
    return Rot.random(n, random_state=seed).as_matrix()


def rand_motion(n, seed):
    rng = np.random.default_rng(seed)
    return kin.motion_tensor(rand_rot(n, seed), rng.normal(size=(n, 3)))


def mv(A, v):
    return K.matvec(A, v)


def close(a, b, atol):
    """assert_allclose on raw or Dual values."""
    if isinstance(a, Dual) or isinstance(b, Dual):
        a, b = K.lift(a), K.lift(b)
        np.testing.assert_allclose(a.primal, b.primal, atol=atol, rtol=0)
        np.testing.assert_allclose(a.dual, b.dual, atol=atol, rtol=0)
    else:
        np.testing.assert_allclose(a, b, atol=atol, rtol=0)


# ------------------------------------------------------------------ dual numbers
def test_dual_scalar_arithmetic_and_definitions():
    a, ad, b, bd = RNG.uniform(0.5, 2.0, size=(4, 100))
    x, y = Dual(a, ad), Dual(b, bd)
    close(x * y, Dual(a * b, a * bd + ad * b), 1e-15)
    close(x / y, Dual(a / b, (ad * b - a * bd) / b ** 2), 1e-14)
    close((x / y) * y, x, 1e-14)
    close(x - y + y, x, 1e-15)
    close(2.0 * x - x * 2.0, Dual(0 * a, 0 * a), 0)
    close(1.0 / x * x, Dual(1 + 0 * a, 0 * a), 1e-15)
    close(x ** 3, x * x * x, 1e-14)
    eps = Dual(0.0, 1.0)
    close(eps * eps, Dual(0.0, 0.0), 0)  # ε² = 0


@pytest.mark.parametrize("name,f,df,lo,hi", [
    ("sin", K.sin, np.cos, -3, 3), ("cos", K.cos, lambda a: -np.sin(a), -3, 3),
    ("tan", K.tan, lambda a: 1 / np.cos(a) ** 2, -1.4, 1.4),
    ("sqrt", K.sqrt, lambda a: 0.5 / np.sqrt(a), 0.1, 4), ("exp", K.exp, np.exp, -2, 2),
    ("log", K.log, lambda a: 1 / a, 0.1, 4), ("asin", K.asin, lambda a: 1 / np.sqrt(1 - a * a), -.9, .9),
    ("atan", K.atan, lambda a: 1 / (1 + a * a), -3, 3)])
def test_dual_analytic_functions(name, f, df, lo, hi):
    """f(a + εa°) = f(a) + ε a° f'(a), and f' matches a central difference."""
    a = RNG.uniform(lo, hi, size=200)
    ad = RNG.normal(size=200)
    y = f(Dual(a, ad))
    np.testing.assert_allclose(y.primal, f(a), rtol=0, atol=0)
    np.testing.assert_allclose(y.dual, ad * df(a), rtol=1e-14, atol=1e-14)
    h = 1e-6
    np.testing.assert_allclose(y.dual, ad * (f(a + h) - f(a - h)) / (2 * h), rtol=1e-7, atol=1e-7)


def test_dual_atan2():
    y0, x0, yd, xd = RNG.normal(size=(4, 200))
    z = K.atan2(Dual(y0, yd), Dual(x0, xd))
    np.testing.assert_allclose(z.primal, np.arctan2(y0, x0))
    h = 1e-7
    fd = (np.arctan2(y0 + h * yd, x0 + h * xd) - np.arctan2(y0 - h * yd, x0 - h * xd)) / (2 * h)
    np.testing.assert_allclose(z.dual, fd, rtol=1e-6, atol=1e-6)


def test_dual_vectors_norm_normalization_and_products():
    b, bd = RNG.normal(size=(2, 50, 3))
    v = Dual(b, bd)
    nb = np.linalg.norm(b, axis=1)
    nrm = K.norm(v)
    np.testing.assert_allclose(nrm.dual, np.sum(b * bd, 1) / nb, rtol=1e-14)
    u = K.normalize(v)  # paper §2.2 normalization formula
    np.testing.assert_allclose(u.primal, b / nb[:, None], atol=1e-15)
    np.testing.assert_allclose(u.dual, bd / nb[:, None] - np.sum(b * bd, 1)[:, None] * b
                               / nb[:, None] ** 3, atol=1e-13)
    np.testing.assert_allclose(np.sum(u.primal * u.dual, 1), 0, atol=1e-14)  # unit dual vector
    a = Dual(*RNG.normal(size=(2, 50, 3)))
    cross = mv(kin.skew(a), v)
    np.testing.assert_allclose(cross.primal, np.cross(a.primal, b), atol=1e-14)
    np.testing.assert_allclose(cross.dual, np.cross(a.dual, b) + np.cross(a.primal, bd), atol=1e-14)
    d = K.dot(a, v)
    np.testing.assert_allclose(d.dual, np.sum(a.primal * bd + a.dual * b, 1), atol=1e-14)


def test_dual_matrices_inverse_solve_orthogonality():
    A = Dual(RNG.normal(size=(30, 3, 3)) + 3 * np.eye(3), RNG.normal(size=(30, 3, 3)))
    bvec = Dual(*RNG.normal(size=(2, 30, 3)))
    Ai = K.inv(A)
    close(A @ Ai, Dual(np.broadcast_to(np.eye(3), (30, 3, 3)), np.zeros((30, 3, 3))), 1e-13)
    x = K.solve(A, bvec)
    close(mv(A, x), bvec, 1e-13)
    close((A @ Ai).T, Ai.T @ A.T, 1e-13)
    M = rand_motion(30, 1)
    assert np.all(K.is_orthogonal(M))
    assert np.all(K.orthogonality_error(M) < 1e-14)
    # R° with a symmetric part in RᵀR° is not dual orthogonal
    bad = Dual(M.primal, M.dual + M.primal @ np.diag([1e-3, 0, 0]))
    np.testing.assert_allclose(K.orthogonality_error(bad), 1e-3, rtol=1e-9)
    with pytest.raises(ValueError, match=r"not dual orthogonal: ‖symm\(MᵀM°\)‖ = 1.0e-03 > 1e-09"):
        kin.log_motion(bad)


def test_dual_part_is_directional_derivative():
    """Transference as forward-mode AD: exp_so3(φ + εφ°).dual = (d/dt) exp_so3(φ + tφ°)."""
    x = ca.SX.sym("x", 3)
    xd = ca.SX.sym("xd", 3)
    F = ca.Function("F", [x, xd], [ca.jtimes(ca.vec(kin.exp_so3(x)), x, xd),
                                   ca.jtimes(ca.vec(kin.log_so3(kin.exp_so3(x))), x, xd)])
    for phi in [np.zeros(3), 1e-9 * np.ones(3), RNG.normal(size=3), 3.1 * np.array([0, 0.6, 0.8])]:
        phid = RNG.normal(size=3)
        Md = kin.exp_so3(Dual(phi, phid))
        jt1, jt2 = F(phi, phid)
        np.testing.assert_allclose(Md.dual, np.asarray(jt1).reshape(3, 3, order="F"), atol=1e-13)
        np.testing.assert_allclose(kin.log_so3(Md).dual, np.asarray(jt2).ravel(), atol=1e-12)


# ------------------------------------------------------------------ motion tensors
def test_motion_composition_inverse_relative():
    A, Bm, C = rand_motion(50, 2), rand_motion(50, 3), rand_motion(50, 4)
    RA, rA = kin.motion_parts(A)
    RB, rB = kin.motion_parts(Bm)
    RAB, rAB = kin.motion_parts(A @ Bm)
    close(RAB, RA @ RB, 1e-15 * 8)
    close(rAB, rA + mv(RA, rB), 1e-14)
    Rrel, rrel = kin.motion_parts(kin.relative_motion(A, Bm))
    close(rrel, mv(np.swapaxes(RA, 1, 2), rB - rA), 1e-14)
    close((A @ Bm) @ C, A @ (Bm @ C), 1e-13)
    eye = Dual(np.broadcast_to(np.eye(3), (50, 3, 3)), np.zeros((50, 3, 3)))
    close(A.T @ A, eye, 1e-14)
    close(A @ A.T, eye, 1e-14)
    assert np.all(K.is_orthogonal(A @ Bm))


EDGE_MOTIONS = [
    (np.zeros(3), np.zeros(3)),                       # identity
    (np.zeros(3), np.array([1.0, -2.0, 0.5])),        # pure translation
    (np.array([1e-8, 0, 0]), np.array([0.0, 1.0, 0])),
    (np.array([0, 0, math.pi]), np.array([1.0, 2.0, 3.0])),   # half turn with translation
    (np.array([0, math.pi - 1e-7, 0]), np.array([0.3, 0, 0])),
    (np.array([0.4, -1.2, 0.9]), np.array([-1.0, 0.5, 2.0])),
]


@pytest.mark.parametrize("phi,r", EDGE_MOTIONS)
def test_motion_exp_log_dualquat_round_trips(phi, r):
    M = kin.motion_tensor(kin.exp_so3(phi), r)
    xi = kin.log_motion(M)
    assert np.linalg.norm(xi.primal) <= math.pi * (1 + 4e-16)
    close(kin.exp_motion(xi), M, 5e-14)
    e = kin.motion_to_dualquat(M)
    assert e.primal[0] >= 0
    np.testing.assert_allclose(np.linalg.norm(e.primal), 1, atol=1e-15)
    np.testing.assert_allclose(e.primal @ e.dual, 0, atol=1e-15)
    close(kin.dualquat_to_motion(e), M, 1e-14)
    close(kin.dualquat_to_motion(-e), M, 1e-14)  # two-to-one, eq. 14
    q, rr = kin.pose_from_dualquat(e)
    np.testing.assert_allclose(rr, r, atol=1e-14)
    close(kin.dualquat_from_pose(q, r), e, 1e-15 * 4)
    # Davenport with an orthogonal G reduces to the same singularity-free extraction (§5.1.2)
    close(kin.davenport_quat(M), e, 1e-13)
    H = kin.motion_to_homogeneous(M)
    np.testing.assert_allclose(H[:3, 3], r, atol=1e-14)
    close(kin.homogeneous_to_motion(H), M, 1e-14)


def test_transference_primal_parts_equal_rotation_operations():
    M, N_ = rand_motion(40, 5), rand_motion(40, 6)
    xi = Dual(*RNG.normal(size=(2, 40, 3)))
    G = Dual(*RNG.normal(size=(2, 40, 3, 3)))
    e, f = kin.motion_to_dualquat(M), kin.motion_to_dualquat(N_)
    pairs = [
        (kin.exp_motion(xi), kin.exp_so3(xi.primal)),
        (kin.log_motion(M), kin.log_so3(M.primal)),
        (kin.motion_to_dualquat(M), kin.matrix_to_quat(M.primal)),
        (kin.dualquat_to_motion(e), kin.quat_to_matrix(e.primal)),
        (kin.quat_mul(e, f), kin.quat_mul(e.primal, f.primal)),
        (kin.relative_motion(M, N_), kin.relative_motion(M.primal, N_.primal)),
        (kin.closest_rotation(G), kin.closest_rotation(G.primal)),
        (kin.davenport_quat(G), kin.davenport_quat(G.primal)),
        (kin.velocity(M, N_), kin.velocity(M.primal, N_.primal)),
        (kin.davenport_K(G), kin.davenport_K(G.primal)),
    ]
    for fam, m in [("geodesic", 1), ("sine", 2), ("tangent", 4)]:
        p = Dual(0.3 * xi.primal, xi.dual)
        pairs += [(kin.param_to_matrix(p, fam, m), kin.param_to_matrix(p.primal, fam, m)),
                  (kin.tangent_tensor(p, fam, m), kin.tangent_tensor(p.primal, fam, m)),
                  (kin.tangent_tensor_inv(p, fam, m), kin.tangent_tensor_inv(p.primal, fam, m)),
                  (kin.matrix_to_param(M, fam, m) if fam != "sine" else
                   kin.matrix_to_param(kin.exp_motion(Dual(0.5 * xi.primal, xi.dual)), fam, m),
                   kin.matrix_to_param(M.primal, fam, m) if fam != "sine" else
                   kin.matrix_to_param(kin.exp_so3(0.5 * xi.primal), fam, m))]
    for dual_result, rot_result in pairs:
        assert isinstance(dual_result, Dual)
        np.testing.assert_array_equal(dual_result.primal, rot_result)


def test_chasles_screw_parameters():
    """d° = n̄ᵀr, tr 𝓡 = 1 + 2cos d − 2ε d° sin d, the axis point is fixed by the rotation."""
    M = rand_motion(200, 7)
    R, r = kin.motion_parts(M)
    d, slide, n, point = kin.screw_parameters(M)
    np.testing.assert_allclose(slide, np.sum(n * r, 1), atol=1e-13)
    tr = K.trace(M)
    np.testing.assert_allclose(tr.primal, 1 + 2 * np.cos(d), atol=1e-14)
    np.testing.assert_allclose(tr.dual, -2 * slide * np.sin(d), atol=1e-13)
    # a point on the screw axis moves only along the axis: R a + r = a + d° n
    np.testing.assert_allclose(mv(R, point) + r, point + slide[:, None] * n, atol=1e-12)
    # the motion vector is the dual angle times the Plücker line n + ε r_a × n
    xi = kin.log_motion(M)
    np.testing.assert_allclose(xi.dual, slide[:, None] * n + d[:, None] * np.cross(point, n),
                               atol=1e-12)
    with pytest.raises(ValueError, match="numpy only"):
        kin.screw_parameters(Dual(ca.SX.sym("R", 3, 3), ca.SX.sym("D", 3, 3)))
    d0, s0, n0, p0 = kin.screw_parameters(kin.motion_tensor(np.eye(3), np.array([0, 3.0, 4.0])))
    assert d0 == 0 and s0 == pytest.approx(5.0) and np.allclose(n0, [0, 0.6, 0.8])


@pytest.mark.parametrize("fam,m", [("geodesic", 1), ("sine", 2), ("sine", 4), ("tangent", 2),
                                   ("tangent", 4)])
def test_dual_parameter_vectors(fam, m):
    """Dual part of p equals T⁻¹(p) Rᵀr (§2.5); dual eq. 8 and eq. 11 round trips."""
    rot = RNG.normal(size=(60, 3))
    rot *= (RNG.uniform(0, 0.95, 60) * min(kin.valid_angle(fam, m), math.pi)
            / np.linalg.norm(rot, axis=1))[:, None]
    R = kin.exp_so3(rot)
    r = RNG.normal(size=(60, 3))
    M = kin.motion_tensor(R, r)
    p = kin.matrix_to_param(M, fam, m)
    z = mv(np.swapaxes(R, 1, 2), r)
    np.testing.assert_allclose(p.dual, mv(kin.tangent_tensor_inv(p.primal, fam, m), z), atol=1e-11)
    close(kin.param_to_matrix(p, fam, m), M, 1e-11)
    close(kin.tangent_tensor(-p, fam, m) @ kin.tangent_tensor_inv(p, fam, m),
          kin.param_to_matrix(p, fam, m), 1e-11)


# ------------------------------------------------------------------ symbolic identities (eqs. 5, 7, 16, 18)
def _sym_motion(t, a, seed):
    """A smooth two-parameter motion 𝓡(t, a) as a Dual of CasADi SX expressions."""
    rng = np.random.default_rng(seed)
    c, w, u, b = rng.normal(size=(4, 3))
    phi = ca.DM(c) + t * ca.DM(w) + a * ca.DM(u) + t * a * ca.DM(b)
    r = ca.DM(b) * ca.sin(t) + ca.DM(u) * a + ca.DM(c) * t * t
    return kin.exp_so3(phi), r


def _d(expr, s):
    if isinstance(expr, Dual):
        return Dual(ca.jacobian(ca.vec(expr.primal), s), ca.jacobian(ca.vec(expr.dual), s))
    return ca.jacobian(ca.vec(expr), s)


def _reshape(x, shape):
    if isinstance(x, Dual):
        return Dual(ca.reshape(x.primal, *shape), ca.reshape(x.dual, *shape))
    return ca.reshape(x, *shape)


def _eval(exprs, syms, vals):
    flat = []
    for e in exprs:
        flat += [e.primal, e.dual] if isinstance(e, Dual) else [e]
    out = [np.asarray(o) for o in ca.Function("f", syms, flat)(*vals)]
    res, i = [], 0
    for e in exprs:
        if isinstance(e, Dual):
            res.append(Dual(out[i], out[i + 1]))
            i += 2
        else:
            res.append(out[i])
            i += 1
    return res


def test_dual_velocity_eq5_quaternion_kinematics_eq16_eq18():
    t, a = ca.SX.sym("t"), ca.SX.sym("a")
    R, r = _sym_motion(t, a, 3)
    M = Dual(R, kin.skew(r) @ R)
    dM = _reshape(_d(M, t), (3, 3))
    v = kin.velocity(M, dM)
    omega = kin.velocity(R, _reshape(_d(R, t), (3, 3)))
    vel = ca.mtimes(R.T, _d(r, t))
    e = kin.motion_to_dualquat(M)
    de = _d(e, t)
    vhat = K.vec([0.0 * K.comp(v, 0)] + K.comps(v, 3))
    A, Bq = kin.quat_A(e), kin.quat_B(e)
    Ad, Bd = kin.quat_A(de), kin.quat_B(de)
    exprs = [v, omega, vel, de, kin.quat_rate(e, v), kin.quat_velocity(e, de),
             A.T @ Ad, -(Ad.T @ A), 0.5 * kin.quat_A(vhat), Bd @ Bq.T, -(Bq @ Bd.T),
             0.5 * kin.quat_B(vhat), kin.axial(M), 2.0 * K.comp(e, 0) * K.vec(K.comps(e, 4)[1:])]
    for tv, av in [(0.3, -0.2), (1.1, 0.7)]:
        (v_, om, vl, de_, qr, qv, L1, L2, L3, B1, B2, B3, ax, ax2) = _eval(exprs, [t, a], [tv, av])
        np.testing.assert_allclose(v_.primal, om, atol=1e-13)          # eq. 5 primal: ω
        np.testing.assert_allclose(v_.dual, vl, atol=1e-13)            # eq. 5 dual: Rᵀ r'
        close(qr, de_, 1e-13)                                          # eq. 16
        close(qv, v_, 1e-13)
        close(L1, L3, 1e-13)                                           # eq. 18a
        close(L2, L3, 1e-13)
        close(B1, B3, 1e-13)                                           # eq. 18b (+½, see sheet)
        close(B2, B3, 1e-13)
        close(ax, ax2, 1e-13)                                          # eq. 15


def test_transpositional_relation_eq7():
    """δv = δu' + ṽ δu with v = axial(𝓡ᵀ∂_t𝓡), δu = axial(𝓡ᵀ∂_a𝓡) (exact, symbolic)."""
    t, a = ca.SX.sym("t"), ca.SX.sym("a")
    R, r = _sym_motion(t, a, 5)
    M = Dual(R, kin.skew(r) @ R)
    v = kin.velocity(M, _reshape(_d(M, t), (3, 3)))
    du = kin.virtual_motion(M, _reshape(_d(M, a), (3, 3)))
    lhs = _d(v, a)
    rhs = _d(du, t) + mv(kin.skew(v), du)
    for tv, av in [(0.0, 0.0), (0.4, -1.3), (2.0, 0.5)]:
        L, Rr = _eval([lhs, rhs], [t, a], [tv, av])
        close(L, Rr, 1e-12)


# ------------------------------------------------------------------ eqs. 22, 24, 25, 74
def test_davenport_K_identities_eq22_24_25():
    G = Dual(*RNG.normal(size=(2, 30, 3, 3)))
    M = rand_motion(30, 8)
    e = kin.motion_to_dualquat(M)
    KG = kin.davenport_K(G)
    # (22) tr(𝓡ᵀ𝓖) = êᵀ 𝓚(𝓖) ê
    quad = K.dot(e, mv(KG, e), 4)
    close(K.trace(M.T @ G), quad, 1e-13)
    close(K.trace(G @ M.T), quad, 1e-13)
    # (24) 𝓚(𝓡) = 4ĝĝᵀ − I for a motion tensor; spectrum {3, −1, −1, −1}
    g = kin.motion_to_dualquat(M)
    outer = Dual(g.primal[:, :, None] * g.primal[:, None, :],
                 g.primal[:, :, None] * g.dual[:, None, :] + g.dual[:, :, None] * g.primal[:, None, :])
    close(kin.davenport_K(M), 4.0 * outer - Dual(np.eye(4) + 0 * outer.primal, 0 * outer.primal),
          1e-13)
    np.testing.assert_allclose(np.linalg.eigvalsh(kin.davenport_K(M.primal)),
                               np.broadcast_to([-1, -1, -1, 3.0], (30, 4)), atol=1e-13)
    # (25a) K(R1ᵀ G) = Aᵀ(e1) K(G) A(e1); (25b) K(G R2ᵀ) = Bᵀ(e2) K(G) B(e2)
    A, Bq = kin.quat_A(e), kin.quat_B(e)
    close(kin.davenport_K(M.T @ G), A.T @ KG @ A, 1e-13)
    close(kin.davenport_K(G @ M.T), Bq.T @ KG @ Bq, 1e-13)


def test_appendix_b_identities_eq74():
    A = Dual(*RNG.normal(size=(2, 40, 3, 3)))
    a = Dual(*RNG.normal(size=(2, 40, 3)))
    I3 = np.eye(3)
    trA = K.trace(A)
    TI = lambda X, t: Dual(t.primal[:, None, None] * I3, t.dual[:, None, None] * I3) - X  # noqa: E731
    at = kin.skew(a)
    close(kin.axial(at @ A), 0.5 * mv(TI(A, trA), a), 1e-13)                     # (74a)
    close(kin.axial(A @ at), 0.5 * mv(TI(A.T, trA), a), 1e-13)                   # (74b)
    close(K.trace(at @ A), -2.0 * K.dot(a, kin.axial(A)), 1e-13)                 # (74c)
    aaT = Dual(a.primal[:, :, None] * a.primal[:, None, :],
               a.primal[:, :, None] * a.dual[:, None, :] + a.dual[:, :, None] * a.primal[:, None, :])
    close(K.trace(aaT @ A), K.dot(a, mv(K.symm(A), a)), 1e-13)                   # (74d)
    S = K.symm(A)
    close(at @ S + S @ at, kin.skew(mv(TI(S, K.trace(S)), a)), 1e-13)           # used in (41)


# ------------------------------------------------------------------ closest motion (appendix C, §5.1)
def test_polar_and_davenport_agree_on_random_dual_G_including_negative_det():
    n = 400
    G = Dual(RNG.normal(size=(n, 3, 3)), RNG.normal(size=(n, 3, 3)))
    det = np.linalg.det(G.primal)
    assert (det < 0).sum() > 100 and (det > 0).sum() > 100
    Rp, S = kin.polar_decomposition(G)
    Rd = kin.closest_rotation(G, method="davenport")
    # agreement scaled by the conditioning 1/(σ2 + ζσ3) of the problem
    sig = np.linalg.svd(G.primal, compute_uv=False)
    zeta = np.sign(det)
    cond = 1.0 / (sig[:, 1] + zeta * sig[:, 2])
    errp = np.max(np.abs(Rp.primal - Rd.primal), axis=(1, 2))
    errd = np.max(np.abs(Rp.dual - Rd.dual), axis=(1, 2))
    assert np.all(errp <= 1e-13 * (1 + cond)), errp.max()
    assert np.all(errd <= 1e-13 * (1 + cond) ** 2 * (1 + np.abs(G.dual).max())), errd.max()
    assert np.median(errd) < 1e-13
    # G = R S, S dual symmetric, tr(S) I − S positive definite, R dual orthogonal with det +1
    close(Rp @ S, G, 1e-12)
    close(S, S.T, 1e-12)
    assert np.all(K.orthogonality_error(Rp) < 1e-12)
    np.testing.assert_allclose(np.linalg.det(Rp.primal), 1.0, atol=1e-12)
    H = np.trace(S.primal, axis1=1, axis2=2)[:, None, None] * np.eye(3) - S.primal
    assert np.all(np.linalg.eigvalsh(H)[:, 0] > 0)
    # eq. 39 spectrum: eigenvalues of K(S) = K(G) with ζ = sign det G
    s1, s2, s3 = sig[:, 2], sig[:, 1], sig[:, 0]  # ascending √λ
    expect = np.sort(np.stack([s3 + s2 + zeta * s1, s3 - s2 - zeta * s1, -s3 + s2 - zeta * s1,
                               -s3 - s2 + zeta * s1], 1), 1)
    np.testing.assert_allclose(np.linalg.eigvalsh(kin.davenport_K(G.primal)), expect, atol=1e-12)


def test_closest_rotation_is_maximiser_and_right_invariant():
    G = RNG.normal(size=(50, 3, 3))
    R = kin.closest_rotation(G)
    best = np.trace(np.swapaxes(R, 1, 2) @ G, axis1=1, axis2=2)
    for _ in range(20):
        Rt = R @ kin.exp_so3(0.05 * RNG.normal(size=(50, 3)))
        assert np.all(np.trace(np.swapaxes(Rt, 1, 2) @ G, axis1=1, axis2=2) < best)
    RR = rand_rot(50, 9)
    np.testing.assert_allclose(kin.closest_rotation(G @ RR, "davenport"), R @ RR, atol=1e-11)
    Gd = Dual(G, RNG.normal(size=(50, 3, 3)))
    MR = rand_motion(50, 10)
    close(kin.closest_rotation(Gd @ MR), kin.closest_rotation(Gd) @ MR, 1e-10)
    # dual stationarity: S = 𝓡ᵀ𝓖 is dual symmetric
    Md = kin.closest_rotation(Gd, "davenport")
    Sd = Md.T @ Gd
    close(kin.axial(Sd), Dual(np.zeros((50, 3)), np.zeros((50, 3))), 1e-11)


def test_closest_rotation_errors_and_orthogonalize():
    with pytest.raises(ValueError, match="no unique closest rotation"):
        kin.polar_decomposition(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="not simple"):
        kin.davenport_quat(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="method"):
        kin.closest_rotation(np.eye(3), method="svd")
    with pytest.raises(ValueError, match="numeric"):
        kin.closest_rotation(ca.SX.sym("G", 3, 3))
    M = rand_motion(5, 11)
    Mp = Dual(M.primal @ (np.eye(3) + 0.01 * np.diag([1.0, 2, -1])), M.dual + 0.01)
    e = kin.motion_to_dualquat(kin.closest_rotation(Mp))
    close(kin.matrix_to_quat(Mp, orthogonalize=True), e, 1e-14)


# ------------------------------------------------------------------ converters
@pytest.mark.parametrize("seq,scipy_seq", [("313", "ZXZ"), ("321", "ZYX")])
def test_euler_angles_vs_scipy(seq, scipy_seq):
    angles = RNG.uniform(-3, 3, size=(300, 3))
    angles[:, 1] = RNG.uniform(0.01, 3.1, 300) if seq == "313" else RNG.uniform(-1.5, 1.5, 300)
    R = kin.euler_to_matrix(angles, seq)
    np.testing.assert_allclose(R, Rot.from_euler(scipy_seq, angles).as_matrix(), atol=1e-15 * 8)
    np.testing.assert_allclose(kin.matrix_to_euler(R, seq), angles, atol=1e-12)
    lock = np.array([[0.7, 0.0, 0.4], [0.7, math.pi, -0.2]]) if seq == "313" else \
        np.array([[0.7, math.pi / 2, 0.4], [-0.3, -math.pi / 2, 1.1]])
    Rl = kin.euler_to_matrix(lock, seq)
    back = kin.matrix_to_euler(Rl, seq)
    np.testing.assert_allclose(back[:, 2], 0.0, atol=0)
    np.testing.assert_allclose(kin.euler_to_matrix(back, seq), Rl, atol=1e-8)
    x = ca.SX.sym("x", 3)
    F = ca.Function("F", [x], [kin.euler_to_matrix(x, seq), kin.matrix_to_euler(kin.euler_to_matrix(x, seq), seq)])
    Rs, back_s = F(angles[0])
    np.testing.assert_allclose(np.asarray(Rs), R[0], atol=1e-15 * 8)
    np.testing.assert_allclose(np.asarray(back_s).ravel(), angles[0], atol=1e-12)


def test_axis_angle_scipy_and_homogeneous():
    r = Rot.random(100, random_state=12)
    axis, angle = kin.matrix_to_axis_angle(r.as_matrix())
    np.testing.assert_allclose(axis * angle[:, None], r.as_rotvec(), atol=1e-14)
    np.testing.assert_allclose(kin.axis_angle_to_matrix(axis, angle), r.as_matrix(), atol=1e-15 * 8)
    a0, t0 = kin.matrix_to_axis_angle(np.eye(3))
    assert t0 == 0 and np.allclose(a0, [1, 0, 0])
    with pytest.raises(ValueError, match="not a unit vector"):
        kin.axis_angle_to_matrix(np.array([1.0, 1, 0]), 0.3)
    q = kin.quat_from_scipy(r.as_quat())
    np.testing.assert_array_equal(kin.quat_to_scipy(q), r.as_quat())
    np.testing.assert_array_equal(q[:, 0], r.as_quat()[:, 3])
    M = rand_motion(100, 13)
    H = kin.motion_to_homogeneous(M)
    x = RNG.normal(size=(100, 3))
    _, rr = kin.motion_parts(M)
    # H acts on homogeneous points like x -> R x + r
    np.testing.assert_allclose((H @ np.concatenate([x, np.ones((100, 1))], 1)[..., None])[:, :3, 0],
                               mv(M.primal, x) + rr, atol=1e-13)
    bad = H.copy()
    bad[:, 3, 0] = 0.1
    with pytest.raises(ValueError, match=r"last row is not \[0, 0, 0, 1\]"):
        kin.homogeneous_to_motion(bad)


def test_quat_sign_continuity():
    t = np.linspace(0, 4 * math.pi, 400)
    q = kin.matrix_to_quat(kin.exp_so3(np.stack([t, 0.3 * np.sin(t), 0 * t], 1)))  # q0 >= 0: jumps
    assert np.min(np.sum(q[1:] * q[:-1], 1)) < 0
    flips = np.where(RNG.uniform(size=400) < 0.5, -1.0, 1.0)[:, None]
    qc = kin.quat_sign_continuous(q * flips)
    assert np.min(np.sum(qc[1:] * qc[:-1], 1)) > 0.9
    np.testing.assert_allclose(np.abs(qc), np.abs(q))
    np.testing.assert_allclose(qc[0], q[0] * flips[0])
    # the continuous field is smooth: second differences stay small
    assert np.max(np.abs(np.diff(qc, 2, axis=0))) < 1e-3
    # batched fields (samples along axis 1) and dual quaternions
    e = kin.motion_to_dualquat(kin.motion_tensor(kin.quat_to_matrix(q), np.zeros((400, 3))))
    ec = kin.quat_sign_continuous(Dual(e.primal * flips, e.dual * flips))
    np.testing.assert_allclose(ec.primal, qc, atol=1e-15 * 4)
    q2 = kin.quat_sign_continuous(np.stack([q * flips, -q * flips]), axis=1)
    np.testing.assert_allclose(q2[1], -qc)


# ------------------------------------------------------------------ CasADi for motion
def test_motion_numpy_matches_casadi_and_gradients_finite_at_zero():
    x, xd = ca.SX.sym("x", 3), ca.SX.sym("xd", 3)
    M = kin.exp_motion(Dual(x, xd))
    xi = kin.log_motion(M)
    e = kin.motion_to_dualquat(M)
    outs = [M.primal, M.dual, xi.primal, xi.dual, e.primal, e.dual]
    F = ca.Function("F", [x, xd], outs)
    J = ca.Function("J", [x, xd], [ca.jacobian(ca.vertcat(*[ca.vec(o) for o in outs]),
                                               ca.vertcat(x, xd))])
    for phi, phid in [(np.zeros(3), np.zeros(3)), (np.zeros(3), np.array([1.0, 2, 3])),
                      (RNG.normal(size=3), RNG.normal(size=3)),
                      (np.array([0, 0, math.pi - 1e-3]), np.array([1.0, 0, 0]))]:
        Mn = kin.exp_motion(Dual(phi, phid))
        xin = kin.log_motion(Mn)
        en = kin.motion_to_dualquat(Mn)
        ref = [Mn.primal, Mn.dual, xin.primal, xin.dual, en.primal, en.dual]
        for s, nref in zip(F(phi, phid), ref):
            s = np.asarray(s)
            np.testing.assert_allclose(s if s.shape == nref.shape else s.ravel(), nref, atol=1e-12)
        Jv = np.asarray(J(phi, phid))
        assert np.all(np.isfinite(Jv))


@pytest.mark.parametrize("fam,m", [("geodesic", 1), ("sine", 2), ("tangent", 2), ("tangent", 4)])
def test_dual_param_rate_eq9_and_relative_eq12_symbolic(fam, m):
    """Motion versions of eqs. 9 and 12 (dual p, dual v), exact derivatives via CasADi."""
    t, a = ca.SX.sym("t"), ca.SX.sym("a")
    R1, r1 = _sym_motion(t, a, 11)
    R2, r2 = _sym_motion(t, a, 12)
    M1, M2 = Dual(R1, kin.skew(r1) @ R1), Dual(R2, kin.skew(r2) @ R2)
    v1 = kin.velocity(M1, _reshape(_d(M1, t), (3, 3)))
    v2 = kin.velocity(M2, _reshape(_d(M2, t), (3, 3)))
    p2 = kin.matrix_to_param(M2, fam, m)
    p12 = kin.matrix_to_param(kin.relative_motion(M1, M2), fam, m)
    exprs = [_d(p2, t), kin.param_rate(p2, v2, fam, m), _d(p12, t),
             kin.relative_param_rate(p12, v1, v2, fam, m)]
    for tv in (0.1, 0.25):
        dp, rate, dp12, rate12 = _eval(exprs, [t, a], [tv, 0.05])
        close(Dual(dp.primal.ravel(), dp.dual.ravel()), Dual(rate.primal.ravel(), rate.dual.ravel()),
              1e-11)
        close(Dual(dp12.primal.ravel(), dp12.dual.ravel()),
              Dual(rate12.primal.ravel(), rate12.dual.ravel()), 1e-11)
