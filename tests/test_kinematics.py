"""Rotations, quaternions, exp/log and parameter vectors (issue 3): numpy batches and CasADi."""
import math

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as Rot

import spectraltraj.kinematics as kin
from spectraltraj.kinematics import params as P

# safe denominators on the numeric path: no divide-by-zero / invalid-value warnings anywhere
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

RNG = np.random.default_rng(1234)


def random_quats(n, seed=0):
    return kin.quat_from_scipy(Rot.random(n, random_state=seed).as_quat())


def edge_rotvecs():
    """Identity, tiny, near-π, exactly π and 180° flips about coordinate and random axes."""
    axes = np.vstack([np.eye(3), -np.eye(3), RNG.normal(size=(4, 3))])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = [0.0, 1e-12, 1e-8, 1e-4, 0.5, 2.0, math.pi - 1e-4, math.pi - 1e-7, math.pi]
    return np.array([a * n for a in angles for n in axes])


def flip_matrices():
    """180° rotations that break naive (trace-only) extraction."""
    out = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for n in RNG.normal(size=(5, 3)):
        n /= np.linalg.norm(n)
        out.append(2 * np.outer(n, n) - np.eye(3))
    return np.array(out)


# ------------------------------------------------------------------ reference values (scipy)
def test_quat_to_matrix_matches_scipy():
    r = Rot.random(2000, random_state=3)
    R = kin.quat_to_matrix(kin.quat_from_scipy(r.as_quat()))
    assert R.shape == (2000, 3, 3)
    np.testing.assert_allclose(R, r.as_matrix(), atol=2e-15)


def test_matrix_to_quat_matches_scipy_and_q0_nonnegative():
    r = Rot.random(2000, random_state=4)
    q = kin.matrix_to_quat(r.as_matrix())
    ref = kin.quat_from_scipy(r.as_quat())
    ref = ref * np.where(ref[:, :1] < 0, -1, 1)
    assert np.all(q[:, 0] >= 0)
    np.testing.assert_allclose(q, ref, atol=1e-15 * 10)


def test_exp_log_match_scipy_rotvec():
    r = Rot.random(2000, random_state=5)
    phi = r.as_rotvec()
    np.testing.assert_allclose(kin.exp_so3(phi), r.as_matrix(), atol=2e-15)
    np.testing.assert_allclose(kin.log_so3(r.as_matrix()), phi, atol=5e-15)


def test_skew_axial():
    a, b = RNG.normal(size=(2, 50, 3))
    np.testing.assert_allclose((kin.skew(a) @ b[..., None])[..., 0], np.cross(a, b), atol=1e-14)
    np.testing.assert_array_equal(kin.axial(kin.skew(a)), a)
    A = RNG.normal(size=(50, 3, 3))
    np.testing.assert_allclose(kin.skew(kin.axial(A)), (A - np.swapaxes(A, 1, 2)) / 2, atol=1e-15)


# ------------------------------------------------------------------ group axioms, round trips
def test_quaternion_group_axioms():
    a, b, c = random_quats(300, 1), random_quats(300, 2), random_quats(300, 3)
    one = kin.quat_identity((300,))
    m = kin.quat_mul
    np.testing.assert_allclose(m(m(a, b), c), m(a, m(b, c)), atol=1e-15 * 8)
    np.testing.assert_allclose(m(a, one), a, atol=0)
    np.testing.assert_allclose(m(one, a), a, atol=0)
    np.testing.assert_allclose(m(a, kin.quat_conj(a)), one, atol=1e-15 * 4)
    # homomorphism R(a ⊗ b) = R(a) R(b), and R(-q) = R(q)
    np.testing.assert_allclose(kin.quat_to_matrix(m(a, b)),
                               kin.quat_to_matrix(a) @ kin.quat_to_matrix(b), atol=1e-15 * 8)
    np.testing.assert_array_equal(kin.quat_to_matrix(-a), kin.quat_to_matrix(a))
    # eq. 17 operators: A(a) b = B(b) a = a ⊗ b, both orthogonal
    np.testing.assert_allclose((kin.quat_A(a) @ b[..., None])[..., 0], m(a, b), atol=1e-15 * 4)
    np.testing.assert_allclose((kin.quat_B(b) @ a[..., None])[..., 0], m(a, b), atol=1e-15 * 4)
    I4 = np.eye(4)
    np.testing.assert_allclose(np.swapaxes(kin.quat_A(a), 1, 2) @ kin.quat_A(a), I4 + 0 * a[..., None],
                               atol=1e-15 * 4)
    np.testing.assert_allclose(np.swapaxes(kin.quat_A(a), 1, 2), kin.quat_A(kin.quat_conj(a)))


@pytest.mark.parametrize("phi", list(edge_rotvecs()), ids=lambda v: f"{np.linalg.norm(v):.3g}")
def test_edge_cases_exp_log_quat(phi):
    R = kin.exp_so3(phi)
    assert np.linalg.norm(R.T @ R - np.eye(3)) < 1e-15 * 10
    np.testing.assert_allclose(R, Rot.from_rotvec(phi).as_matrix(), atol=1e-15 * 4)
    back = kin.log_so3(R)
    th = np.linalg.norm(back)
    assert 0 <= th <= math.pi * (1 + 4e-16)  # ‖φ‖ of the components: π up to one ulp
    np.testing.assert_allclose(kin.exp_so3(back), R, atol=1e-15 * 8)
    if np.linalg.norm(phi) < math.pi - 1e-6:
        # rotation vector recovered (conditioning near π is 1/sin: a weaker bound there)
        np.testing.assert_allclose(back, phi, atol=1e-14)
    q = kin.matrix_to_quat(R)
    assert q[0] >= 0
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-15 * 4)
    np.testing.assert_allclose(kin.quat_to_matrix(q), R, atol=1e-15 * 8)


def test_180_degree_flips():
    Rs = flip_matrices()
    q = kin.matrix_to_quat(Rs)
    np.testing.assert_allclose(np.abs(q[:, 0]), 0.0, atol=1e-15)
    np.testing.assert_allclose(kin.quat_to_matrix(q), Rs, atol=1e-15 * 8)
    phi = kin.log_so3(Rs)
    np.testing.assert_allclose(np.linalg.norm(phi, axis=1), math.pi, atol=1e-14)
    np.testing.assert_allclose(kin.exp_so3(phi), Rs, atol=1e-15 * 8)


def test_batched_shapes_broadcast():
    q = random_quats(24).reshape(2, 3, 4, 4)
    R = kin.quat_to_matrix(q)
    assert R.shape == (2, 3, 4, 3, 3)
    assert kin.matrix_to_quat(R).shape == (2, 3, 4, 4)
    assert kin.log_so3(R).shape == (2, 3, 4, 3)
    assert kin.quat_mul(q, q[0, 0, 0]).shape == (2, 3, 4, 4)
    assert kin.quat_to_matrix(np.array([1.0, 0, 0, 0])).shape == (3, 3)


# ------------------------------------------------------------------ numpy vs CasADi
def _sx_function(fun, nin, in_shape):
    x = ca.SX.sym("x", *in_shape)
    return ca.Function("f", [x], [fun(x)])


CASES = [
    ("quat_to_matrix", kin.quat_to_matrix, (4, 1), lambda: random_quats(20, 7)),
    ("matrix_to_quat", kin.matrix_to_quat, (3, 3),
     lambda: np.concatenate([kin.quat_to_matrix(random_quats(20, 8)), flip_matrices(),
                             kin.exp_so3(edge_rotvecs())])),
    ("exp_so3", kin.exp_so3, (3, 1), lambda: np.concatenate([edge_rotvecs(),
                                                              RNG.normal(size=(20, 3))])),
    ("log_so3", kin.log_so3, (3, 3), lambda: kin.exp_so3(np.concatenate(
        [edge_rotvecs(), RNG.normal(size=(20, 3))]))),
    ("skew", kin.skew, (3, 1), lambda: RNG.normal(size=(10, 3))),
    ("axial", kin.axial, (3, 3), lambda: RNG.normal(size=(10, 3, 3))),
    ("quat_conj", kin.quat_conj, (4, 1), lambda: random_quats(5, 9)),
]
for fam, m in [("geodesic", 1), ("sine", 2), ("sine", 4), ("tangent", 2), ("tangent", 4),
               ("tangent", 1)]:
    CASES += [
        (f"param_to_matrix-{fam}{m}", lambda x, f=fam, m=m: kin.param_to_matrix(x, f, m), (3, 1),
         lambda: np.concatenate([RNG.normal(size=(10, 3)) * 0.5, RNG.normal(size=(10, 3)) * 0.04,
                                 np.zeros((1, 3)), 1e-8 * np.ones((1, 3))])),
        (f"tangent_tensor-{fam}{m}", lambda x, f=fam, m=m: kin.tangent_tensor(x, f, m), (3, 1),
         lambda: np.concatenate([RNG.normal(size=(10, 3)) * 0.5, RNG.normal(size=(10, 3)) * 0.04,
                                 np.zeros((1, 3))])),
        (f"tangent_tensor_inv-{fam}{m}", lambda x, f=fam, m=m: kin.tangent_tensor_inv(x, f, m),
         (3, 1), lambda: np.concatenate([RNG.normal(size=(10, 3)) * 0.5,
                                         RNG.normal(size=(10, 3)) * 0.04, np.zeros((1, 3))])),
        (f"matrix_to_param-{fam}{m}", lambda x, f=fam, m=m: kin.matrix_to_param(x, f, m), (3, 3),
         lambda: kin.exp_so3(np.concatenate([RNG.normal(size=(10, 3)) * 0.4,
                                             RNG.normal(size=(5, 3)) * 0.04, np.zeros((1, 3))]))),
    ]


@pytest.mark.parametrize("name,fun,shape,data", CASES, ids=[c[0] for c in CASES])
def test_numpy_matches_casadi(name, fun, shape, data):
    X = data()
    F = _sx_function(fun, 1, shape)
    num = fun(X)
    for x, y in zip(X, num):
        arg = x.reshape(shape, order="F") if shape[1] != 1 else x
        sym = np.asarray(F(arg))
        np.testing.assert_allclose(sym.reshape(y.shape, order="F") if y.ndim == 2 else sym.ravel(),
                                   y, atol=1e-12, rtol=0)


def _fd_jacobian(fun, x, h=1e-6):
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = h
        cols.append((np.asarray(fun(x + e)) - np.asarray(fun(x - e))).ravel() / (2 * h))
    return np.stack(cols, axis=1)


GRAD_CASES = [
    ("exp_so3", kin.exp_so3, 3),
    ("log_so3∘exp", lambda x: kin.log_so3(kin.exp_so3(x)), 3),
    ("matrix_to_quat∘exp", lambda x: kin.matrix_to_quat(kin.exp_so3(x)), 3),
] + [(f"{fn.__name__}-{f}{m}", (lambda x, fn=fn, f=f, m=m: fn(x, f, m)), 3)
     for fn in (kin.param_to_matrix, kin.tangent_tensor, kin.tangent_tensor_inv)
     for f, m in [("geodesic", 1), ("sine", 2), ("tangent", 2), ("tangent", 4), ("sine", 1)]]


@pytest.mark.parametrize("name,fun,n", GRAD_CASES, ids=[c[0] for c in GRAD_CASES])
def test_casadi_gradients_finite_at_zero_and_match_fd(name, fun, n):
    x = ca.SX.sym("x", n)
    out = ca.vec(fun(x))
    J = ca.Function("J", [x], [ca.jacobian(out, x)])
    F = ca.Function("F", [x], [out])
    for x0 in [np.zeros(n), 1e-9 * np.ones(n), np.array([0.07, 0.0, 0.0])[:n],
               np.array([0.3, -0.5, 0.2])[:n]]:
        Jx = np.asarray(J(x0))
        assert np.all(np.isfinite(Jx)), f"non-finite jacobian at {x0}"
        Jfd = _fd_jacobian(lambda v: F(v), x0)
        np.testing.assert_allclose(Jx, Jfd, atol=2e-8)
    # second derivatives are finite at zero too (Hessians of the NLPs)
    H = ca.Function("H", [x], [ca.jacobian(ca.jacobian(out[0] + out[-1], x), x)])
    assert np.all(np.isfinite(np.asarray(H(np.zeros(n)))))


# ------------------------------------------------------------------ parameter vectors
FAMS = [("geodesic", 1), ("sine", 1), ("sine", 2), ("sine", 4), ("tangent", 1), ("tangent", 2),
        ("tangent", 3), ("tangent", 4)]


@pytest.mark.parametrize("fam,m", FAMS)
def test_param_round_trip_and_generating_function(fam, m):
    dmax = min(kin.valid_angle(fam, m), math.pi)
    n = RNG.normal(size=(400, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = RNG.uniform(0, 0.98 * dmax, size=400)
    d[:3] = [0.0, 1e-8, 1e-4]
    R = kin.exp_so3(d[:, None] * n)
    p = kin.matrix_to_param(R, fam, m)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), kin.generating_function(d, fam, m),
                               atol=1e-13)
    np.testing.assert_allclose(kin.param_to_matrix(p, fam, m), R, atol=5e-13)
    np.testing.assert_allclose(kin.matrix_to_param(kin.param_to_matrix(p, fam, m), fam, m), p,
                               atol=1e-11)


@pytest.mark.parametrize("fam,m", FAMS)
def test_tangent_tensor_identities(fam, m):
    """T T⁻¹ = I, Tᵀ(p) = T(−p), eq. 11 R(p) = T(−p)T⁻¹(p) = T⁻¹(p)T(−p), corollary."""
    p = np.concatenate([RNG.normal(size=(200, 3)) * 0.6, RNG.normal(size=(50, 3)) * 0.03,
                        np.zeros((1, 3))])
    if fam == "sine":
        p = p * np.minimum(1.0, 0.95 * m / np.linalg.norm(p, axis=1, keepdims=True).clip(1e-300))
    T, Ti = kin.tangent_tensor(p, fam, m), kin.tangent_tensor_inv(p, fam, m)
    Tm, Tim = kin.tangent_tensor(-p, fam, m), kin.tangent_tensor_inv(-p, fam, m)
    R = kin.param_to_matrix(p, fam, m)
    np.testing.assert_allclose(T @ Ti, np.broadcast_to(np.eye(3), T.shape), atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(T, 1, 2), Tm, atol=1e-15 * 4)
    np.testing.assert_allclose(Tm @ Ti, R, atol=1e-13)
    np.testing.assert_allclose(Ti @ Tm, R, atol=1e-13)
    np.testing.assert_allclose(Ti @ np.swapaxes(R, 1, 2), Tim, atol=1e-13)


@pytest.mark.parametrize("fam,m,a2", [("geodesic", 1, 1 / 12), ("sine", 2, 0.0),
                                      ("sine", 4, 1 / 12 - 1 / 48), ("tangent", 2, 0.25),
                                      ("tangent", 4, 1 / 12 + 2 / 48)])
def test_small_angle_coefficients_from_paper(fam, m, a2):
    """a0(0) = 1 and a2(0) from §2.5 (1/12; 1/12 − 1/(3m²); 1/12 + 2/(3m²)); exact a2 for m=2."""
    Ti0 = kin.tangent_tensor_inv(np.zeros(3), fam, m)
    np.testing.assert_allclose(Ti0, np.eye(3), atol=1e-16)
    a0s, a2s = P._series(fam, m)["a0"][0], P._series(fam, m)["a2"][0]
    assert a0s == pytest.approx(1.0, abs=1e-15) and a2s == pytest.approx(a2, abs=1e-15)
    # closed form just above the switch and series just below agree (continuity of the guard)
    for r in (0.9999, 1.0001):
        p = np.array([1.0, -2.0, 0.5]) / np.sqrt(5.25) * math.sqrt(P.SMALL_P2 * r)
        for fn in (kin.tangent_tensor_inv, kin.tangent_tensor, kin.param_to_matrix):
            ref = _reference_series_free(fn, p, fam, m)
            np.testing.assert_allclose(fn(p, fam, m), ref, atol=2e-14)
    if m == 2 and fam != "geodesic":  # closed forms: a0 = √(1 − p²/4) or 1 + p²/4, a2 ≡ 0 or 1/4
        p = RNG.normal(size=(20, 3)) * 0.5
        s2 = np.sum(p * p, axis=1)[:, None, None]
        a0 = np.sqrt(1 - s2 / 4) if fam == "sine" else 1 + s2 / 4
        S = kin.skew(p)
        np.testing.assert_allclose(kin.tangent_tensor_inv(p, fam, m),
                                   a0 * np.eye(3) + 0.5 * S + a2 * S @ S, atol=1e-14)


def _reference_series_free(fn, p, fam, m):
    """Evaluate with the closed forms only (series switched off) in extended precision-free way."""
    old = P.SMALL_P2
    try:
        P.SMALL_P2 = -1.0
        return fn(p, fam, m)
    finally:
        P.SMALL_P2 = old


@pytest.mark.parametrize("fam,m", FAMS)
def test_param_rate_eq9_and_relative_rate_eq12(fam, m):
    """p' = T⁻¹(p) v (eq. 9) and p12' = −T⁻¹(−p12)v1 + T⁻¹(p12)v2 (eq. 12) by finite differences."""
    w1, w2, c1, c2 = RNG.normal(size=(4, 3)) * 0.4
    R1 = lambda t: kin.exp_so3(c1 + t * w1)  # noqa: E731
    R2 = lambda t: kin.exp_so3(c2 + t * w2 + t * t * w1)  # noqa: E731
    h, t0 = 1e-5, 0.1

    def vel(Rf):
        return kin.axial(Rf(t0).T @ (Rf(t0 + h) - Rf(t0 - h)) / (2 * h))

    p = lambda t: kin.matrix_to_param(R2(t), fam, m)  # noqa: E731
    dp = (p(t0 + h) - p(t0 - h)) / (2 * h)
    np.testing.assert_allclose(kin.param_rate(p(t0), vel(R2), fam, m), dp, atol=1e-8)
    p12 = lambda t: kin.matrix_to_param(R1(t).T @ R2(t), fam, m)  # noqa: E731
    dp12 = (p12(t0 + h) - p12(t0 - h)) / (2 * h)
    np.testing.assert_allclose(kin.relative_param_rate(p12(t0), vel(R1), vel(R2), fam, m), dp12,
                               atol=1e-8)


def test_family_validity_ranges():
    with pytest.raises(ValueError, match=r"sine family with m=1.*‖p‖ = 1.5 > m = 1"):
        kin.param_to_matrix(np.array([1.5, 0, 0]), "sine", 1)
    with pytest.raises(ValueError, match=r"‖p‖ = 2 >= m = 2"):
        kin.tangent_tensor(np.array([0, 2.0, 0]), "sine", 2)
    kin.tangent_tensor_inv(np.array([0, 2.0, 0]), "sine", 2)  # a0 = 0 is fine for T⁻¹
    with pytest.raises(ValueError, match=r"rotation angle d = 3.14159.*tangent family with m=2"):
        kin.matrix_to_param(np.diag([1.0, -1.0, -1.0]), "tangent", 2)
    with pytest.raises(ValueError, match=r"d = 2.* sine family with m=1 \(\|d\| < 1.5708\)"):
        kin.matrix_to_param(kin.exp_so3(np.array([2.0, 0, 0])), "sine", 1)
    # exactly π is inside the closed sine m=2 range and the geodesic ±π ambiguity
    np.testing.assert_allclose(np.linalg.norm(kin.matrix_to_param(np.diag([1.0, -1, -1]), "sine", 2)),
                               2.0, atol=1e-15)
    np.testing.assert_allclose(kin.matrix_to_param(np.diag([1.0, -1, -1]), "geodesic"),
                               [math.pi, 0, 0], atol=1e-15)
    with pytest.raises(ValueError, match=r"d = 6.5 >= 2π"):
        kin.tangent_tensor_inv(np.array([0, 0, 6.5]), "geodesic")
    with pytest.raises(ValueError, match=r"d = 6.283\d* >= 2π"):  # sine m=8: d = 2π at ‖p‖ = 8 sin(π/4)
        kin.tangent_tensor(np.array([0, 0, 8 * math.sin(math.pi / 4)]), "sine", 8)
    with pytest.raises(ValueError, match="positive integer"):
        kin.param_to_matrix(np.zeros(3), "tangent", 0)
    with pytest.raises(ValueError, match="family"):
        kin.param_to_matrix(np.zeros(3), "cayley", 2)


# ------------------------------------------------------------------ bad input and repair
def test_bad_input_messages():
    with pytest.raises(ValueError, match=r"Expected `q` to have shape \(\.\.\., 4\), got \(3,\)"):
        kin.quat_to_matrix(np.zeros(3))
    with pytest.raises(ValueError, match=r"Expected `R` to have shape \(\.\.\., 3, 3\), got \(3, 4\)"):
        kin.matrix_to_quat(np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"Expected `phi` to have shape \(3, 1\)"):
        kin.exp_so3(ca.SX.sym("x", 4))
    with pytest.raises(ValueError, match=r"`q` is not a unit quaternion: \|‖q‖ − 1\| = 1.0e-02 > 1e-09"):
        kin.quat_to_matrix(np.array([1.01, 0, 0, 0]))
    R = kin.exp_so3(np.array([0.3, 0.2, 0.1])) + 0.01 * np.eye(3)
    with pytest.raises(ValueError, match=r"`R` is not orthogonal: ‖RᵀR − I‖ = 3.\de-02 > 1e-09"):
        kin.log_so3(R)
    with pytest.raises(ValueError, match="NaN or inf"):
        kin.exp_so3(np.array([np.nan, 0, 0]))
    with pytest.raises(ValueError, match="NaN or inf"):
        kin.matrix_to_quat(np.full((2, 3, 3), np.inf))
    with pytest.raises(ValueError, match=r"det\(R\) = -1.000 < 0"):
        kin.matrix_to_quat(-np.eye(3))


def test_normalize_and_orthogonalize_repair():
    q = random_quats(10, 11) * 1.3
    np.testing.assert_allclose(kin.quat_to_matrix(q, normalize=True),
                               kin.quat_to_matrix(q / 1.3), atol=1e-15 * 4)
    R = kin.quat_to_matrix(q / 1.3)
    G = R @ (np.eye(3) + 0.01 * np.diag([1.0, -2.0, 3.0]))
    np.testing.assert_allclose(kin.matrix_to_quat(G, orthogonalize=True), kin.matrix_to_quat(R),
                               atol=1e-14)
    # symbolic normalization: the graph normalizes too
    x = ca.SX.sym("x", 4)
    F = ca.Function("F", [x], [kin.quat_to_matrix(x, normalize=True)])
    np.testing.assert_allclose(np.asarray(F(q[0])), kin.quat_to_matrix(q[0] / 1.3), atol=1e-15 * 4)


# ------------------------------------------------------------------ other CasADi types, lifting
def test_mx_dm_and_function_map():
    x = ca.MX.sym("x", 3)
    F = ca.Function("F", [x], [kin.log_so3(kin.exp_so3(x)), ca.jacobian(kin.log_so3(kin.exp_so3(x)), x)])
    v, J = F(np.zeros(3))
    np.testing.assert_allclose(np.asarray(J), np.eye(3), atol=1e-14)
    phi = np.array([0.3, -1.0, 2.0])
    np.testing.assert_allclose(np.asarray(F(phi)[0]).ravel(), phi, atol=1e-14)
    # DM in -> DM out, same values as numpy, and DM values are validated
    R = kin.exp_so3(ca.DM(phi))
    assert isinstance(R, ca.DM)
    np.testing.assert_allclose(np.asarray(R), kin.exp_so3(phi), atol=1e-15 * 4)
    with pytest.raises(ValueError, match="not a unit quaternion"):
        kin.quat_to_matrix(ca.DM([2.0, 0, 0, 0]))
    # one symbolic element lifted over nodes with Function.map matches the numpy batch
    q = ca.SX.sym("q", 4)
    G = ca.Function("G", [q], [ca.vec(kin.quat_to_matrix(q))]).map(40)
    Q = random_quats(40, 21)
    np.testing.assert_allclose(np.asarray(G(Q.T)).T.reshape(40, 3, 3).transpose(0, 2, 1),
                               kin.quat_to_matrix(Q), atol=1e-15 * 4)


# ------------------------------------------------------------------ property tests
from hypothesis import given, settings, strategies as st  # noqa: E402

_vec3 = st.lists(st.floats(-4.0, 4.0, allow_nan=False), min_size=3, max_size=3).map(np.array)
_vec4 = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=4, max_size=4).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=150, deadline=None)
@given(_vec3)
def test_property_log_exp(phi):
    th = np.linalg.norm(phi)
    R = kin.exp_so3(phi)
    back = kin.log_so3(R)
    np.testing.assert_allclose(kin.exp_so3(back), R, atol=1e-14)
    if th < math.pi - 1e-3:
        np.testing.assert_allclose(back, phi, atol=1e-13)
    # angle of the principal log equals the geodesic distance to I
    np.testing.assert_allclose(np.linalg.norm(back),
                               np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)), atol=2e-7)


@settings(max_examples=150, deadline=None)
@given(_vec4, _vec4)
def test_property_quat_matrix(a, b):
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    q = kin.matrix_to_quat(kin.quat_to_matrix(a))
    assert q[0] >= 0
    np.testing.assert_allclose(abs(q @ a), 1.0, atol=1e-14)  # ±a (sign free only if a0 = 0)
    if abs(a[0]) > 1e-12:
        np.testing.assert_allclose(q, a * np.sign(a[0]), atol=1e-14)
    np.testing.assert_allclose(kin.quat_to_matrix(kin.quat_mul(a, b)),
                               kin.quat_to_matrix(a) @ kin.quat_to_matrix(b), atol=1e-14)


@settings(max_examples=100, deadline=None)
@given(_vec3, st.sampled_from(FAMS))
def test_property_param_round_trip(p, fm):
    fam, m = fm
    if fam == "sine":
        p = p * min(1.0, 0.999 * m / max(np.linalg.norm(p), 1e-300))
    R = kin.param_to_matrix(p, fam, m)
    d = np.linalg.norm(kin.log_so3(R))
    if d < min(kin.valid_angle(fam, m), math.pi) - 1e-3 and np.linalg.norm(p) < (
            math.pi - 1e-3 if fam == "geodesic" else np.inf):
        np.testing.assert_allclose(kin.param_to_matrix(kin.matrix_to_param(R, fam, m), fam, m), R,
                                   atol=1e-12)


@pytest.mark.parametrize("r", [0.5, 0.999, 1.001, 2.0])
def test_small_angle_series_accuracy_at_the_switch(r):
    """Series (below SMALL_ANGLE2) and closed forms (above) both reach ~1 ulp near the switch."""
    n = np.array([2.0, -1.0, 2.0]) / 3.0
    th = math.sqrt(kin.SMALL_ANGLE2 * r)
    phi = th * n
    S = kin.skew(phi)
    ref = np.eye(3) + (math.sin(th) / th) * S + (2 * math.sin(th / 2) ** 2 / th ** 2) * (S @ S)
    R = kin.exp_so3(phi)
    np.testing.assert_allclose(R, ref, atol=2.3e-16, rtol=0)  # 1 ulp at 1
    np.testing.assert_allclose(R - R.T, ref - ref.T, atol=0, rtol=1e-15)  # 2 sin θ/θ φ̃, relative
    e = np.concatenate([[math.cos(th / 2)], math.sin(th / 2) * n])
    np.testing.assert_allclose(kin.log_so3(kin.quat_to_matrix(e)), phi, atol=0, rtol=5e-13)
    from spectraltraj.kinematics.rotation import _quat_log
    np.testing.assert_allclose(_quat_log(e), phi, atol=0, rtol=4e-16)


def test_numpy_chunking_gives_identical_results(monkeypatch):
    """Chunked evaluation of big batches (memory locality only) is bit-identical to one pass."""
    from spectraltraj.kinematics import _backend
    q = random_quats(1000, 31).reshape(10, 100, 4)
    b = random_quats(100, 32)
    big = [kin.quat_to_matrix(q), kin.matrix_to_quat(kin.quat_to_matrix(q)), kin.quat_mul(q, b),
           kin.exp_so3(q[..., 1:]), kin.log_so3(kin.quat_to_matrix(q))]
    monkeypatch.setattr(_backend, "CHUNK", 37)
    small = [kin.quat_to_matrix(q), kin.matrix_to_quat(kin.quat_to_matrix(q)), kin.quat_mul(q, b),
             kin.exp_so3(q[..., 1:]), kin.log_so3(kin.quat_to_matrix(q))]
    for x, y in zip(big, small):
        assert x.shape == y.shape
        np.testing.assert_array_equal(x, y)
    R = kin.quat_to_matrix(q)
    R[3, 50] *= 1.5  # one bad element in the last chunk is still found
    with pytest.raises(ValueError, match=r"not orthogonal: ‖RᵀR − I‖ = 2.\de\+00"):
        kin.log_so3(R)


def test_chunked_unit_check_is_exact_and_finds_bad_elements(monkeypatch):
    """The cheap per-chunk test |q·q − 1| decides exactly like |‖q‖ − 1| <= tol."""
    from spectraltraj.kinematics import _backend
    monkeypatch.setattr(_backend, "CHUNK", 37)
    q = random_quats(1000, 41)
    ok = q.copy()
    ok[900] *= 1.0 + 0.9e-9  # inside the tolerance: accepted, same result as the exact path
    np.testing.assert_array_equal(kin.quat_to_matrix(ok)[:900], kin.quat_to_matrix(q)[:900])
    for dev, msg in [(2.0e-9, r"\|‖q‖ − 1\| = 2.0e-09 > 1e-09"), (-3.0e-9, r"\|‖q‖ − 1\| = 3.0e-09 > 1e-09")]:
        bad = q.copy()
        bad[950] *= 1.0 + dev  # one element in a late chunk
        with pytest.raises(ValueError, match="`q` is not a unit quaternion: " + msg):
            kin.quat_to_matrix(bad)
    # boundary of a loose tolerance on both sides
    for f, raises in [(1.0 + 0.999e-3, False), (1.0 + 1.001e-3, True), (1.0 - 0.999e-3, False),
                      (1.0 - 1.001e-3, True)]:
        x = q.copy()
        x[500] *= f
        if raises:
            with pytest.raises(ValueError, match="not a unit quaternion"):
                kin.quat_to_matrix(x, tol=1e-3)
        else:
            assert kin.quat_to_matrix(x, tol=1e-3).shape == (1000, 3, 3)
    for v in (np.nan, np.inf):
        x = q.copy()
        x[600, 2] = v
        with pytest.raises(ValueError, match="`q` contains 1 NaN or inf entries"):
            kin.quat_to_matrix(x)


def test_chunked_exp_with_uniform_and_mixed_small_angle_chunks(monkeypatch):
    """Chunks that are all-small, all-large or mixed (where fast path vs np.where) agree bitwise."""
    from spectraltraj.kinematics import _backend
    rng = np.random.default_rng(43)
    phi = rng.normal(size=(400, 3))
    phi[:100] *= 1e-5   # chunks of 37 entirely on the series branch
    phi[250:260] *= 1e-6  # a mixed chunk
    one_pass = kin.exp_so3(phi)  # 400 <= CHUNK: one mixed batch, np.where everywhere
    monkeypatch.setattr(_backend, "CHUNK", 37)
    np.testing.assert_array_equal(kin.exp_so3(phi), one_pass)
    np.testing.assert_allclose(one_pass, Rot.from_rotvec(phi).as_matrix(), atol=2e-15, rtol=0)
