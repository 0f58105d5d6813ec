"""Tests of the B-spline bases (clamped and periodic, paper appendix E)."""
import numpy as np
import pytest
import scipy.interpolate as si

from spectraltraj.basis import BSpline, make_basis
from spectraltraj.basis.bspline import bspline_basis

INTERVAL = (0.0, 2.0)


def _scipy_spline(b, seed):
    """A random spline in the space of ``b``, built independently with scipy.interpolate.BSpline."""
    g = np.random.default_rng(seed).standard_normal(b.n)
    p = b.degree
    if b.periodic:
        c = g[(np.arange(len(b.knots) - p - 1) - p) % b.n]  # wrapped control points g_{-j} = g_{N+1-j}
        return g, si.BSpline(b.knots, c, p, extrapolate="periodic")
    return g, si.BSpline(b.knots, g, p)


def test_cox_de_boor_matches_scipy_design_matrix():
    t = np.array([0, 0, 0, 0, 0.3, 0.5, 0.9, 1, 1, 1, 1.0])
    x = np.linspace(0, 1, 37)
    for d in range(4):
        A = bspline_basis(t, 3, x, d)
        ref = np.stack([si.BSpline(t, np.eye(7)[k], 3)(x, d) for k in range(7)], axis=1)
        np.testing.assert_allclose(A, ref, atol=1e-12 * 10 ** d)
    np.testing.assert_allclose(bspline_basis(t, 3, x).sum(1), 1, atol=1e-15)


def test_uniform_periodic_cubic_collocation_is_circulant_1_4_1():
    # paper, after eq. 99: sites at the knots give the circulant (1/6, 4/6, 1/6)
    b = BSpline(7, degree=3, interval=(0, 8), periodic=True)
    np.testing.assert_allclose(b.nodes, np.arange(8.0), atol=1e-15)
    Mc = b.basis_matrix(b.nodes)
    ref = np.zeros((8, 8))
    i = np.arange(8)
    ref[i, (i - 2) % 8] = 4 / 6  # I_{i-2} is centred at u_i
    ref[i, (i - 1) % 8] = ref[i, (i - 3) % 8] = 1 / 6
    np.testing.assert_allclose(Mc, ref, atol=1e-15)
    # clamped: Greville sites and knots
    c = BSpline(5, degree=3, interval=(0, 3))
    np.testing.assert_allclose(c.knots, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3], atol=0)
    np.testing.assert_allclose(c.nodes, [0, 1 / 3, 1, 2, 8 / 3, 3], atol=1e-15)


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("degree, N", [(1, 6), (2, 9), (3, 3), (3, 12), (4, 15), (5, 20)])
def test_exact_on_splines_of_the_basis(periodic, degree, N):
    b = BSpline(N, degree=degree, interval=INTERVAL, periodic=periodic)
    g, s = _scipy_spline(b, seed=N + degree)
    x, f = b.nodes, s(b.nodes)
    eta = np.linspace(*INTERVAL, 97)
    # cardinality, partition of unity, interpolant = the spline itself
    np.testing.assert_allclose(b.interpolation_matrix(x), np.eye(b.n), atol=1e-14)
    np.testing.assert_allclose(b.interpolation_matrix(eta).sum(1), 1, atol=1e-14)
    np.testing.assert_allclose(b.interpolation_matrix(eta, 1).sum(1), 0, atol=1e-11)
    for d in range(degree + 1):
        ref = s(eta, d)
        assert np.abs(b.interpolation_matrix(eta, d) @ f - ref).max() <= 1e-13 * N ** d * max(1, np.abs(ref).max())
    np.testing.assert_allclose(b.D @ f, s(x, 1), atol=1e-13 * N * np.abs(s(x, 1)).max())
    np.testing.assert_allclose(b.to_coefficients(f), g, atol=1e-12)
    np.testing.assert_allclose(b.from_coefficients(g), f, atol=1e-14)
    S = s.antiderivative()
    T = INTERVAL[1] - INTERVAL[0]
    assert abs(b.weights @ f - (S(INTERVAL[1]) - S(INTERVAL[0]))) < 1e-14
    if periodic:
        # zero-mean antiderivative of s - mean(s): G(x) = S(x) - S(a) - m (x - a) minus its mean
        m = (S(INTERVAL[1]) - S(INTERVAL[0])) / T
        S2 = S.antiderivative()
        mean_G = ((S2(INTERVAL[1]) - S2(INTERVAL[0])) / T - S(INTERVAL[0])) - m * T / 2
        ref = S(x) - S(INTERVAL[0]) - m * (x - INTERVAL[0]) - mean_G
        np.testing.assert_allclose(b.B @ f, ref, atol=1e-14)
        assert abs(b.weights @ (b.B @ f)) < 1e-14
    else:
        np.testing.assert_allclose(b.B @ f, S(x) - S(INTERVAL[0]), atol=1e-14)
        np.testing.assert_array_equal(b.B[0], 0)
        np.testing.assert_allclose(b.B[-1], b.weights, atol=1e-15)
        # B D q = q - q(a) for polynomials of the basis degree (q' is then in the spline space too;
        # for a general spline s' is only C^{p-2} and is not reproduced)
        q = np.polynomial.Polynomial(np.random.default_rng(1).standard_normal(degree + 1))(x - 1)
        np.testing.assert_allclose(b.B @ (b.D @ q), q - q[0], atol=1e-12)


def test_clamped_reproduces_polynomials_on_user_knots():
    brk = np.array([0.0, 0.1, 0.5, 0.6, 1.3, 1.4, 2.0])  # N - p + 2 = 7 breakpoints
    b = BSpline(8, degree=3, knots=brk)
    assert b.interval == (0.0, 2.0) and b.n == 9
    np.testing.assert_allclose(b.knots, np.r_[0, 0, 0, brk, 2, 2, 2], atol=0)
    f = lambda x: 1 - 2 * x + 0.5 * x ** 3
    eta = np.linspace(0, 2, 33)
    np.testing.assert_allclose(b.interpolation_matrix(eta) @ f(b.nodes), f(eta), atol=1e-14)
    np.testing.assert_allclose(b.D @ f(b.nodes), -2 + 1.5 * b.nodes ** 2, atol=1e-13)
    np.testing.assert_allclose(b.B @ f(b.nodes), b.nodes - b.nodes ** 2 + b.nodes ** 4 / 8, atol=1e-14)
    np.testing.assert_allclose(b.differentiation_matrix(2) @ f(b.nodes), 3 * b.nodes, atol=1e-12)


def _order(errs, hs):
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


def test_clamped_cubic_converges_at_order_4():
    f = lambda x: np.sin(3 * x) + np.exp(x)
    eta = np.linspace(*INTERVAL, 4001)
    Ns = [16, 32, 64, 128]
    errs = []
    for N in Ns:
        b = BSpline(N, degree=3, interval=INTERVAL)
        errs.append(np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max())
    order = _order(errs, [2.0 / (N - 2) for N in Ns])
    assert abs(order - 4) < 0.3, order


def test_periodic_cubic_converges_at_order_4_and_is_C2_at_the_seam():
    f = lambda x: np.exp(np.sin(x))
    T = 2 * np.pi
    eta = np.linspace(0, T, 4001)
    Ns = [15, 31, 63, 127]
    errs = []
    for N in Ns:
        b = BSpline(N, degree=3, interval=(0, T), periodic=True)
        errs.append(np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max())
    order = _order(errs, [T / (N + 1) for N in Ns])
    assert abs(order - 4) < 0.3, order
    # seam: one-sided limits at 0+ (first span) and T- (last span) of a generic periodic spline
    b = BSpline(12, degree=3, interval=(0, T), periodic=True)
    v = np.random.default_rng(4).standard_normal(b.n)
    delta = 1e-7
    for d in range(3):
        left, right = b.interpolation_matrix([T - delta, delta], d) @ v
        scale = np.abs(b.interpolation_matrix(eta, d + 1) @ v).max()
        assert abs(left - right) <= 4 * delta * scale, (d, left, right)
    # ... whereas the third derivative jumps there: the check above is not vacuous
    j3 = b.interpolation_matrix([T - delta, delta], 3) @ v
    assert abs(j3[0] - j3[1]) > 1e-3 * np.abs(b.interpolation_matrix(eta, 3) @ v).max()
    # the same spline evaluated one period further is identical
    np.testing.assert_allclose(b.interpolation_matrix(eta + 3 * T) @ v, b.interpolation_matrix(eta) @ v, atol=1e-13)


@pytest.mark.parametrize("call, match", [
    (lambda: BSpline(0), "`N`.*0"),
    (lambda: BSpline(3, degree=4), "`degree`.*4"),
    (lambda: BSpline(3, degree=0), "`degree`.*0"),
    (lambda: BSpline(6, degree=3, knots=[0, 1, 1, 2, 3]), "`knots`.*increasing.*1.0"),
    (lambda: BSpline(6, degree=3, knots=[0, 1, 2]), r"`knots`.*\(5,\)"),
    (lambda: BSpline(6, degree=3, knots=[0, 1, np.nan, 2, 3]), "`knots`.*nan"),
    (lambda: BSpline(6, degree=3, interval=(0, 2), knots=[0, 1, 1.5, 2, 3]), "`interval`"),
    (lambda: BSpline(6).interpolation_matrix([-1.5]), r"`eta`.*-1\.5"),
    (lambda: BSpline(6, periodic=True).interpolation_matrix([np.nan]), "`eta`.*nan"),
])
def test_errors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_make_basis_cache_and_period():
    b = make_basis("bspline", 9, degree=2, interval=(0, 1), periodic=True)
    assert b == BSpline(9, degree=2, interval=(0, 1), periodic=True) and b.n == 10
    assert b.period == 1.0 and BSpline(9).period is None
    assert b.D is BSpline(9, degree=2, interval=(0, 1), periodic=True).D
    with pytest.raises(ValueError):
        b.B[0, 0] = 1.0
    u = BSpline(6, degree=3, knots=[0, 0.2, 0.7, 1.4, 2.0])
    assert u.interval == (0.0, 2.0) and u.D is BSpline(6, degree=3, knots=(0, 0.2, 0.7, 1.4, 2.0)).D


@pytest.mark.parametrize("degree", [2, 3])
def test_periodic_nonuniform_knots_against_scipy(degree):
    N = 9
    brk = np.sort(np.r_[0.0, np.random.default_rng(degree).uniform(0.1, 2.9, N), 3.0])  # u_0 .. u_{N+1}
    b = BSpline(N, degree=degree, knots=brk, periodic=True)
    assert b.period == 3.0 and b.knots.shape == (N + 2 + 2 * degree,)
    assert np.all(np.diff(b.nodes) > 0) and 0 <= b.nodes[0] and b.nodes[-1] < 3.0
    g, s = _scipy_spline(b, seed=11)
    eta = np.linspace(-1, 4, 61)  # beyond the period: wrapped
    for d in range(3):
        np.testing.assert_allclose(b.interpolation_matrix(eta, d) @ s(b.nodes), s(eta, d),
                                   atol=1e-12 * 10 ** d)
    np.testing.assert_allclose(b.weights @ s(b.nodes), s.integrate(0, 3), atol=1e-14)
