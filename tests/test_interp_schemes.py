"""Interpolation schemes of paper §5-6: identities, invariance, closed forms, averaging."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from spectraltraj.basis import BSpline, Chebyshev, Fourier, Legendre, TensorProduct
from spectraltraj.interpolation import (InterpolationError, average,
                                        gauss_legendre_tableau, grid_velocity, interpolate)
from spectraltraj.kinematics import Dual, axial, exp_so3, log_so3, skew

SCHEMES = ["matrix", "quaternion", "vector", "geodesic", "velocity"]


def smooth_field(x, scale=1.0):
    """A smooth rotation and motion field with exact body velocities (by the same formulas as
    used for the nodes; checked against finite differences in test_exact_field_fd)."""
    phi = scale * np.stack([np.sin(x), 0.5 * np.cos(2 * x), 0.3 * x + 0.2 * np.sin(3 * x)], -1)
    r = np.stack([np.cos(x), x + 0.1 * x ** 2, 0.5 * np.sin(2 * x)], -1)
    return exp_so3(phi), r


def exact_velocities(x, scale=1.0, h=1e-5):
    """ω and Rᵀr' by a 4th-order central difference (accurate to ~1e-11)."""
    def F(t):
        return smooth_field(t, scale)
    R, r = F(x)
    Rp = (-F(x + 2 * h)[0] + 8 * F(x + h)[0] - 8 * F(x - h)[0] + F(x - 2 * h)[0]) / (12 * h)
    rp = (-F(x + 2 * h)[1] + 8 * F(x + h)[1] - 8 * F(x - h)[1] + F(x - 2 * h)[1]) / (12 * h)
    return axial(np.swapaxes(R, -1, -2) @ Rp), np.einsum("nji,nj->ni", R, rp)


def build(basis, scheme, motion=True, scale=1.0, **kw):
    x = basis.nodes
    R, r = smooth_field(x, scale)
    w, v = exact_velocities(x, scale)
    return interpolate(basis, R, scheme, angular_velocity=w, positions=r if motion else None,
                       velocities=v if motion else None, **kw), R, r, w, v


BASES = [Chebyshev(8, interval=(0.0, 1.5)), Legendre(7, interval=(0.2, 1.4)),
         Fourier(8, period=2 * np.pi), BSpline(9, interval=(0.0, 1.5))]




@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("basis", BASES, ids=lambda b: type(b).__name__)
def test_reproduces_nodes(basis, scheme):
    f, R, r, w, v = build(basis, scheme)
    x = basis.nodes
    assert np.abs(f(x) - R).max() < 1e-12
    assert np.abs(f.position(x) - r).max() < 1e-12
    # rotation-only interpolation is the primal part of the motion interpolation (transference)
    g = interpolate(basis, R, scheme, angular_velocity=w)
    eta = np.linspace(*basis.interval, 7)[1:-1] if basis.period is None else np.linspace(0.1, 6, 7)
    assert np.abs(g(eta) - f(eta)).max() < 1e-12
    assert np.abs(g.angular_velocity(eta) - f.angular_velocity(eta)).max() < 1e-11


def _right_motion(rng):
    return exp_so3(rng.normal(size=3)), rng.normal(size=3)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_left_and_right_invariance(scheme):
    """Superposing a rigid motion on all nodes moves the interpolant the same way (§4.5)."""
    rng = np.random.default_rng(7)
    basis = Chebyshev(7, interval=(0.0, 1.2))
    x = basis.nodes
    R, r = smooth_field(x, 0.8)
    w, v = exact_velocities(x, 0.8)
    eta = np.linspace(0.05, 1.15, 9)
    f = interpolate(basis, R, scheme, angular_velocity=w, positions=r, velocities=v)
    ev = f.evaluate(eta)
    # left (objectivity): Q R_k, Q r_k + t; body velocities unchanged
    Q, t = _right_motion(rng)
    fl = interpolate(basis, Q @ R, scheme, angular_velocity=w, positions=r @ Q.T + t,
                     velocities=v)
    el = fl.evaluate(eta)
    assert np.abs(el.rotation - Q @ ev.rotation).max() < 1e-11
    assert np.abs(el.position - (ev.position @ Q.T + t)).max() < 1e-11
    assert np.abs(el.angular_velocity - ev.angular_velocity).max() < 1e-10
    assert np.abs(el.velocity - ev.velocity).max() < 1e-10
    # right (change of body frame): ℛ_k ℛ_R with ℛ_R = (P, s): R_k P, r_k + R_k s;
    # dual velocity v' = ℛ_Rᵀ v: ω' = Pᵀω, v' = Pᵀ(v + ω × s)
    P, s = _right_motion(rng)
    fr = interpolate(basis, R @ P, scheme, angular_velocity=w @ P,
                     positions=r + np.einsum("nij,j->ni", R, s),
                     velocities=(v + np.cross(w, s)) @ P)
    er = fr.evaluate(eta)
    assert np.abs(er.rotation - ev.rotation @ P).max() < 1e-11
    assert np.abs(er.position - (ev.position + np.einsum("nij,j->ni", ev.rotation, s))).max() < 1e-11
    assert np.abs(er.angular_velocity - ev.angular_velocity @ P).max() < 1e-10
    assert np.abs(er.velocity - (ev.velocity + np.cross(ev.angular_velocity, s)) @ P).max() < 1e-10


def test_matrix_equals_vector_sine_m2():
    """§5.3: with p = 2 sin(d/2), r_k ∝ axial(S_k): the vector scheme is the matrix scheme."""
    basis = Chebyshev(10, interval=(0.0, 2.0))
    fm, *_ = build(basis, "matrix")
    fv, *_ = build(basis, "vector", family="sine", m=2)
    eta = np.linspace(0, 2, 23)
    a, b = fm.evaluate(eta), fv.evaluate(eta)
    for k in range(4):
        assert np.abs(a[k] - b[k]).max() < 1e-11
    # and a different family gives a different (but close) interpolant
    ft, *_ = build(basis, "vector", family="tangent", m=2)
    d = np.abs(ft(eta) - a.rotation).max()
    assert 1e-9 < d < 1e-2


def test_vector_sine_m4_equals_quaternion():
    """§5.3: with p = 4 sin(d/4), r_k ∝ vect(ŝ_k): the quaternion-metric stationarity."""
    basis = BSpline(12, interval=(0.0, 2.0))
    fq, *_ = build(basis, "quaternion")
    fv, *_ = build(basis, "vector", family="sine", m=4)
    eta = np.linspace(0, 2, 23)
    assert np.abs(fq(eta) - fv(eta)).max() < 1e-11
    assert np.abs(fq.position(eta) - fv.position(eta)).max() < 1e-11


def test_geodesic_two_nodes_is_slerp_and_sclerp():
    rng = np.random.default_rng(3)
    basis = Chebyshev(1, interval=(0.5, 2.0))   # two nodes, linear Lagrange functions
    R = exp_so3(rng.normal(size=(2, 3)))
    r = rng.normal(size=(2, 3))
    eta = np.linspace(0.5, 2.0, 11)
    f = interpolate(basis, R, "geodesic", positions=r)
    slerp = Slerp(basis.nodes, Rotation.from_matrix(R))(eta).as_matrix()
    assert np.abs(f(eta) - slerp).max() < 1e-12
    # ScLERP: ℛ = ℛ_1 exp((η − η_1) v), v = axial log(ℛ_1ᵀ ℛ_2)/(η_2 − η_1) (eq. 61)
    M = Dual(R, skew(r) @ R)
    rel = Dual(R[0].T @ R[1], R[0].T @ M.dual[1] + M.dual[0].T @ R[1])
    v = log_so3(rel)
    L = eta[-1] - eta[0]
    E = exp_so3(Dual(np.outer(eta - eta[0], v.primal) / L, np.outer(eta - eta[0], v.dual) / L))
    S = Dual(R[0] @ E.primal, R[0] @ E.dual + M.dual[0] @ E.primal)
    pos = axial(S.dual @ np.swapaxes(S.primal, -1, -2))
    assert np.abs(f.position(eta) - pos).max() < 1e-12
    assert np.abs(pos[-1] - r[1]).max() < 1e-12
    # constant dual velocity along a screw motion
    w = f.dual_velocity(eta)
    assert np.abs(w.primal - v.primal / L).max() < 1e-12
    assert np.abs(w.dual - v.dual / L).max() < 1e-12


@pytest.mark.parametrize("scheme", ["matrix", "quaternion", "vector", "geodesic"])
def test_grid_velocity_closed_forms(scheme):
    """Interpolant velocity at the grid points equals eqs. 42/48/57/64, and off the grid the
    velocity formulas (41/47/56/62) agree with finite differences of the field."""
    basis = Chebyshev(9, interval=(0.0, 1.5))
    f, R, r, w, v = build(basis, scheme)
    x = basis.nodes
    gw, gv = grid_velocity(basis.D, R, scheme, positions=r)
    assert np.abs(f.angular_velocity(x) - gw).max() < 1e-12
    assert np.abs(f.velocity(x) - gv).max() < 1e-12
    eta = np.linspace(0.07, 1.43, 6)
    h = 1e-5
    Rp = (f(eta + h) - f(eta - h)) / (2 * h)
    rp = (f.position(eta + h) - f.position(eta - h)) / (2 * h)
    Re = f(eta)
    assert np.abs(axial(np.swapaxes(Re, 1, 2) @ Rp) - f.angular_velocity(eta)).max() < 1e-8
    assert np.abs(np.einsum("nji,nj->ni", Re, rp) - f.velocity(eta)).max() < 1e-8


def test_grid_velocity_quaternion_differs_from_matrix_by_s0():
    """(48) vs (42): the factor s_jk,0 → 1 under refinement, so the difference shrinks."""
    diffs = []
    for N in (6, 12, 24):
        basis = Chebyshev(N, interval=(0.0, 1.5))
        R, _ = smooth_field(basis.nodes)
        diffs.append(np.abs(grid_velocity(basis.D, R, "quaternion")
                            - grid_velocity(basis.D, R, "matrix")).max())
    assert diffs[0] > diffs[1] > diffs[2] > 0


def test_matrix_polar_equals_davenport():
    basis = Fourier(10, period=2 * np.pi)
    x = basis.nodes
    R = exp_so3(np.stack([np.cos(x), np.sin(x), 0.4 * np.sin(2 * x)], -1))
    r = np.stack([np.cos(x), np.sin(2 * x), np.sin(x)], -1)
    eta = np.linspace(0, 6, 17)
    a = interpolate(basis, R, positions=r, method="polar").evaluate(eta)
    b = interpolate(basis, R, positions=r, method="davenport").evaluate(eta)
    for k in range(4):
        assert np.abs(a[k] - b[k]).max() < 1e-11


def test_velocity_scheme_exact_for_screw_motion():
    """Constant dual velocity: the velocity scheme must reproduce the exact screw motion."""
    basis = Chebyshev(5, interval=(0.0, 2.0))
    x = basis.nodes
    om, u = np.array([0.3, -1.1, 0.7]), np.array([0.5, 0.2, -0.4])
    E = exp_so3(Dual(np.outer(x, om), np.outer(x, u)))
    pos = axial(E.dual @ np.swapaxes(E.primal, -1, -2))
    f = interpolate(basis, E.primal, "velocity", angular_velocity=np.tile(om, (6, 1)),
                    positions=pos, velocities=np.tile(u, (6, 1)))
    eta = np.linspace(0, 2, 31)
    Ee = exp_so3(Dual(np.outer(eta, om), np.outer(eta, u)))
    assert np.abs(f(eta) - Ee.primal).max() < 1e-13
    assert np.abs(f.position(eta) - axial(Ee.dual @ np.swapaxes(Ee.primal, -1, -2))).max() < 1e-13


@pytest.mark.parametrize("s", [1, 2, 3, 4, 5])
def test_gauss_legendre_tableau_order(s):
    c, A, b = gauss_legendre_tableau(s)
    assert np.allclose(A.sum(1), c, atol=1e-14)
    for q in range(1, 2 * s + 1):            # quadrature order conditions b·c^{q-1} = 1/q
        assert abs(b @ c ** (q - 1) - 1.0 / q) < 1e-14
    for q in range(1, s + 1):                # stage order: A c^{q-1} = c^q / q
        assert np.abs(A @ c ** (q - 1) - c ** q / q).max() < 1e-14


def test_vector_metric_reports_domain_violation():
    basis = Chebyshev(2, interval=(0.0, 1.0))
    R = exp_so3(np.outer([0.0, 1.0, 2.0], [0.0, 0.0, 1.0]))  # node 0 to node 2: 2 rad > π/2
    f = interpolate(basis, R, "vector", family="sine", m=1)   # p = sin d: |d| < π/2
    with pytest.raises(InterpolationError, match=r"node"):
        f(np.linspace(0.01, 0.99, 11))
    # the same data are fine for the matrix metric and a wide-range family
    assert np.isfinite(interpolate(basis, R, "vector", family="tangent", m=4)(np.array([0.3]))).all()


def test_geodesic_reports_global_failure():
    """Helix (frame turns ~1.5 times): relative rotations reach π; Newton must not return."""
    from problems.paper_cases import get_case
    case = get_case("helix")
    basis = Chebyshev(8, interval=(0.0, case.T))
    f = interpolate(basis, scheme="geodesic", **case.samples(basis.nodes))
    with pytest.raises(InterpolationError, match=r"nodes \d+ and \d+ are too far apart"):
        f(np.linspace(0, case.T, 200))


def test_average_matrix_vs_scipy_mean():
    rng = np.random.default_rng(11)
    R = exp_so3(0.6 * rng.normal(size=(25, 3)))
    w = rng.uniform(0.1, 2.0, 25)
    ref = Rotation.from_matrix(R).mean(weights=w).as_matrix()
    assert np.abs(average(R, w) - ref).max() < 1e-12
    ref0 = Rotation.from_matrix(R).mean().as_matrix()
    assert np.abs(average(R) - ref0).max() < 1e-12
    # quaternion metric: normalised sign-aligned quaternion sum (independent formula)
    q = Rotation.from_matrix(R).as_quat()
    q = q * np.sign(q @ Rotation.from_matrix(ref).as_quat())[:, None]
    qm = (w[:, None] * q).sum(0)
    assert np.abs(average(R, w, "quaternion") - Rotation.from_quat(qm).as_matrix()).max() < 1e-12


def test_average_geodesic_is_karcher_mean():
    rng = np.random.default_rng(5)
    R = exp_so3(0.7 * rng.normal(size=(12, 3)))
    M = average(R, metric="geodesic")
    assert np.abs(log_so3(M.T @ R).mean(0)).max() < 1e-13    # eq. 59 with I_k = 1/n
    # independent fixed-point iteration R <- R exp(mean log(Rᵀ R_k))
    X = R[0]
    for _ in range(200):
        X = X @ exp_so3(log_so3(X.T @ R).mean(0))
    assert np.abs(X - M).max() < 1e-12


def test_average_motion_position():
    rng = np.random.default_rng(2)
    R = np.tile(exp_so3(rng.normal(size=3)), (5, 1, 1))
    r = rng.normal(size=(5, 3))
    w = np.array([1.0, 2.0, 3.0, 1.0, 0.5])
    for metric in ("matrix", "quaternion", "geodesic"):
        Rm, rm = average(R, w, metric, positions=r)
        assert np.abs(Rm - R[0]).max() < 1e-12
        assert np.abs(rm - w @ r / w.sum()).max() < 1e-12


def test_tensor_product_basis():
    """Eq. 100: two-variable matrix-metric interpolation, nodes, convergence, ∂/∂η_i."""
    def field(X):
        return exp_so3(np.stack([np.sin(X[:, 0]) * X[:, 1], 0.5 * X[:, 1] ** 2,
                                 0.3 * X[:, 0] * np.cos(X[:, 1])], -1))

    rng = np.random.default_rng(0)
    P = rng.uniform(0, 1, size=(20, 2))
    errs = []
    for N in (4, 8):
        tb = TensorProduct([Chebyshev(N, interval=(0, 1)), Chebyshev(N + 1, interval=(0, 1))])
        f = interpolate(tb, field(tb.nodes))
        assert np.abs(f(tb.nodes) - field(tb.nodes)).max() < 1e-12
        errs.append(np.abs(f(P) - field(P)).max())
    assert errs[1] < 1e-3 * errs[0]
    h = 1e-6
    for axis in (0, 1):
        e = np.zeros(2)
        e[axis] = h
        Rp = (f(P + e) - f(P - e)) / (2 * h)
        assert np.abs(axial(np.swapaxes(f(P), 1, 2) @ Rp) - f.angular_velocity(P, axis=axis)).max() < 1e-7
    with pytest.raises(ValueError, match="one-dimensional"):
        interpolate(tb, field(tb.nodes), "velocity", angular_velocity=np.zeros((tb.n, 3)))


def test_bad_input():
    basis = Chebyshev(3)
    R = exp_so3(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="valid names: matrix, quaternion"):
        interpolate(basis, R, "slerp")
    with pytest.raises(ValueError, match=r"shape \(4, 3, 3\)"):
        interpolate(basis, R[:3])
    bad = R.copy()
    bad[1, 0, 0] = 2.0
    with pytest.raises(ValueError, match="orthogonal"):
        interpolate(basis, bad)
    with pytest.raises(ValueError, match="angular_velocity"):
        interpolate(basis, R, "velocity")
    with pytest.raises(ValueError, match="valid names"):
        average(R, metric="chordal")


@pytest.mark.parametrize("basis", [Chebyshev(12, interval=(0.5, 2.0)), Fourier(8, period=3.0),
                                   Fourier(9, period=3.0), BSpline(12, interval=(0.5, 2.0)),
                                   BSpline(12, interval=(0.0, 3.0), periodic=True)],
                         ids=lambda b: f"{type(b).__name__}{b.n}")
def test_fast_weighted_sums_equal_dense_weights(basis):
    """Series / spline evaluation of Σ I_k X_k equals interpolation_matrix @ X."""
    from spectraltraj.interpolation._evaluate import weights
    X = np.random.default_rng(0).normal(size=(basis.n, 3, 3))
    e = np.concatenate([np.linspace(*basis.interval, 40), basis.nodes])
    if basis.period is not None:
        e = np.concatenate([e, e + 7.3, -e])
    for d in (0, 1):
        ref = np.tensordot(basis.interpolation_matrix(e, d), X, axes=(1, 0))
        assert np.abs(weights(basis, e, d).apply(X) - ref).max() < 1e-11 * (1 + np.abs(ref).max())


def test_fast_polar_equals_svd_polar():
    from spectraltraj.interpolation.schemes import polar_rotation
    from spectraltraj.kinematics.closest import polar_decomposition
    G = np.random.default_rng(1).normal(size=(400, 3, 3)) * 0.7 + np.eye(3)   # some det < 0
    R, S = polar_rotation(G)
    R0, S0 = polar_decomposition(G)
    assert (np.linalg.det(G) < 0).any()
    assert np.abs(R - R0).max() < 1e-13 and np.abs(S - S0).max() < 1e-12


def test_symbolic_grid_formulas_match_numeric():
    """The transcriptions' CasADi grid formulas (representation objects) agree with the numeric ones here."""
    from spectraltraj.interpolation.representation import (MatrixMetric, QuaternionMetric, VelocityBased,
                                                           velocity_sample_offsets)
    from spectraltraj.kinematics import param_to_matrix
    basis = Chebyshev(7, interval=(0.0, 1.5))
    R, _ = smooth_field(basis.nodes)
    for rep, scheme in ((MatrixMetric(), "matrix"), (QuaternionMetric(), "quaternion")):
        w = rep.grid_velocity_numeric(rep.encode(R), basis.D)
        assert np.abs(w - grid_velocity(basis.D, R, scheme)).max() < 1e-13
    # one interval of the velocity scheme: RK4 (symbolic) vs Gauss-Legendre (numeric)
    wn, _ = exact_velocities(basis.nodes)
    f = interpolate(basis, R, "velocity", angular_velocity=wn)
    a, b = basis.nodes[3], basis.nodes[4]
    steps = 40
    pts = a + (b - a) * velocity_sample_offsets("rk4", steps, 1)
    p = np.asarray(VelocityBased(steps=steps).step_function()(f.angular_velocity(pts).T, b - a))
    Rsym = R[3] @ param_to_matrix(p[:, 0], "tangent", 2)
    Rnum = f(np.array([b - 1e-13]))[0]
    assert np.abs(Rsym - Rnum).max() < 1e-9


def test_degenerate_matrix_mean_is_reported():
    """Identity and ±a about x and y: G = mean R_k = diag(g, g, h) with g > 0 > h, det G < 0
    and a repeated σ: σ2 + sign(det G)·σ3 = 0, so the chordal mean is not unique (appendix C)."""
    a = 2.5
    R = exp_so3(np.array([[0, 0, 0], [a, 0, 0], [-a, 0, 0], [0, a, 0], [0, -a, 0]], float))
    G = R.mean(0)
    s = np.linalg.svd(G, compute_uv=False)
    assert abs(s[1] + np.sign(np.linalg.det(G)) * s[2]) < 1e-12      # the degeneracy itself
    with pytest.raises(InterpolationError, match="no unique closest rotation"):
        average(R)


def test_vector_kernel_rejects_spurious_stationary_points():
    """From a bad initial guess (3 rad away from the data) Newton for p = 2 sin(d/2) lands on
    one of the spurious stationary points of §5.3 (a saddle): the Hessian check (eq. 54) must
    raise.  From the default (matrix-metric) guess it gives the matrix mean itself."""
    from spectraltraj.interpolation.schemes import matrix_kernel, vector_kernel
    R = exp_so3(0.3 * np.random.default_rng(0).normal(size=(6, 3)))
    W = np.full((1, 6), 1 / 6)
    Rm = matrix_kernel(R, W)[0]
    R0 = Rm @ exp_so3(np.array([[3.0, 0.0, 0.0]]))
    with pytest.raises(InterpolationError, match=r"Hessian \(eq. 54\) not positive definite"):
        vector_kernel(R, W, family="sine", m=2, R0=R0)
    assert np.abs(vector_kernel(R, W, family="sine", m=2)[0] - Rm).max() < 1e-12
    # the tangent-metric mean minimises J = mean (2 tan(d_k/2))² (eq. 49), independently checked
    Rt = vector_kernel(R, W, family="tangent", m=2)[0][0]

    def J(X):
        return np.mean(4 * np.tan(np.linalg.norm(log_so3(X.T @ R), axis=1) / 2) ** 2)

    u = np.random.default_rng(1).normal(size=(10, 3)) * 1e-4
    assert all(J(Rt @ exp_so3(du)) > J(Rt) for du in u)
    assert J(Rt) < J(Rm[0])
