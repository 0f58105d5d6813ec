"""Legendre-Gauss (LG) and Legendre-Gauss-Radau (LGR) bases, and the support /
quadrature_matrix interface they share with the Lobatto bases."""
import math

import numpy as np
import numpy.polynomial.legendre as npl
import pytest
import scipy.special

from spectraltraj.basis import Chebyshev, Legendre, LegendreGauss, LegendreRadau, make_basis

EPS = np.finfo(float).eps
INTERVAL = (0.3, 2.0)
GAUSS_KINDS = [
    pytest.param(lambda N, iv=(-1.0, 1.0): LegendreGauss(N, interval=iv), id="lg"),
    pytest.param(lambda N, iv=(-1.0, 1.0): LegendreRadau(N, interval=iv), id="lgr"),
    pytest.param(lambda N, iv=(-1.0, 1.0): LegendreRadau(N, interval=iv, flipped=True), id="lgr-flipped"),
]


def _series(degree, seed, interval=INTERVAL):
    """Legendre series of ``degree`` with O(1) coefficients on ``interval``: f, f', int_a f."""
    a, b = interval
    c = np.random.default_rng(seed).standard_normal(degree + 1)
    mu = 0.5 * (b - a)
    xi = lambda eta: (2 * np.asarray(eta, dtype=float) - a - b) / (b - a)
    f = lambda eta: npl.legval(xi(eta), c)
    df = lambda eta: npl.legval(xi(eta), npl.legder(c)) / mu
    F = lambda eta: mu * npl.legval(xi(eta), npl.legint(c, lbnd=-1))
    return c, f, df, F


# ----------------------------------------------------------------------------- reference tables
def test_lg_reference_table():
    # closed forms (Abramowitz & Stegun 25.4.29)
    b = LegendreGauss(3)
    r = np.sqrt(3 / 5)
    np.testing.assert_allclose(b.nodes, [-r, 0, r], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, [5 / 9, 8 / 9, 5 / 9], rtol=0, atol=1e-15)
    assert b.nodes[1] == 0.0 and b.n == 3 and b.N == 3
    b = LegendreGauss(4)
    s = 2 / 7 * np.sqrt(6 / 5)
    inner, outer = np.sqrt(3 / 7 - s), np.sqrt(3 / 7 + s)
    wi, wo = (18 + np.sqrt(30)) / 36, (18 - np.sqrt(30)) / 36
    np.testing.assert_allclose(b.nodes, [-outer, -inner, inner, outer], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, [wo, wi, wi, wo], rtol=0, atol=1e-15)
    b = LegendreGauss(5)
    s = 2 * np.sqrt(10 / 7)
    inner, outer = np.sqrt(5 - s) / 3, np.sqrt(5 + s) / 3
    wi, wo = (322 + 13 * np.sqrt(70)) / 900, (322 - 13 * np.sqrt(70)) / 900
    np.testing.assert_allclose(b.nodes, [-outer, -inner, 0, inner, outer], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, [wo, wi, 128 / 225, wi, wo], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(LegendreGauss(1).nodes, [0.0])
    np.testing.assert_array_equal(LegendreGauss(1).weights, [2.0])
    np.testing.assert_allclose(LegendreGauss(2).nodes, [-1 / np.sqrt(3), 1 / np.sqrt(3)], rtol=0, atol=EPS)


# 40-digit Newton iteration (mpmath) on P_{N-1} + P_N, rounded to 17 digits
LGR_TABLE = {
    4: ([-1.0, -0.57531892352169411205, 0.18106627111853057827, 0.82282408097459210521],
        [0.125, 0.65768863996011948789, 0.77638693768634376156, 0.44092442235353675055]),
    5: ([-1.0, -0.7204802713124388957, -0.16718086473783364011, 0.44631397272375234464,
         0.88579160777096463561],
        [0.08, 0.44620780216714148881, 0.62365304595148250816, 0.56271203029892412038,
         0.28742712158245188265]),
}


def test_lgr_reference_table():
    s6 = np.sqrt(6)
    x3 = [-1, (1 - s6) / 5, (1 + s6) / 5]
    w3 = [2 / 9, (16 + s6) / 18, (16 - s6) / 18]
    b = LegendreRadau(3)
    np.testing.assert_allclose(b.nodes, x3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, w3, rtol=0, atol=1e-15)
    f = LegendreRadau(3, flipped=True)
    np.testing.assert_allclose(f.nodes, -np.array(x3[::-1]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(f.weights, w3[::-1], rtol=0, atol=1e-15)
    for N, (x, w) in LGR_TABLE.items():
        b, f = LegendreRadau(N), LegendreRadau(N, flipped=True)
        np.testing.assert_allclose(b.nodes, x, rtol=0, atol=1e-15)
        np.testing.assert_allclose(b.weights, w, rtol=0, atol=1e-15)
        np.testing.assert_allclose(f.nodes, -np.array(x[::-1]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(f.weights, w[::-1], rtol=0, atol=1e-15)
        assert b.nodes[0] == -1.0 and f.nodes[-1] == 1.0  # the end point exactly
    np.testing.assert_array_equal(LegendreRadau(1).nodes, [-1.0])
    np.testing.assert_array_equal(LegendreRadau(1).weights, [2.0])
    np.testing.assert_allclose(LegendreRadau(2).nodes, [-1, 1 / 3], rtol=0, atol=EPS)
    np.testing.assert_allclose(LegendreRadau(2).weights, [0.5, 1.5], rtol=0, atol=1e-15)


def test_nodes_and_weights_at_N_200():
    # against 40-digit values (mpmath Newton iteration): nodes to ulp(1), weights to ~1e-13 relative,
    # including the extreme ones, whose value is most sensitive to the rounding of the node
    lg, lgr = LegendreGauss(200), LegendreRadau(200)
    assert abs(lg.nodes[0] - -0.9999280712850699770493) <= EPS
    assert abs(lg.nodes[99] - -0.007834291142306369277408) <= 0.1 * EPS
    assert abs(lg.weights[0] / 0.0001845900974712974439676 - 1) <= 2e-13
    assert abs(lg.weights[99] / 0.01566826171583225480757 - 1) <= 2e-14
    assert abs(lgr.nodes[1] - -0.999816480980460274807) <= EPS
    assert abs(lgr.nodes[-1] - 0.9999277107452245457129) <= EPS
    assert abs(lgr.weights[1] / 0.0003082137964173379705879 - 1) <= 2e-13
    assert abs(lgr.weights[-1] / 0.0001855153369172015955141 - 1) <= 2e-13
    # numpy (Golub-Welsch + one Newton step) and scipy (Jacobi, weight 1 + x) agree on the nodes
    x, w = npl.leggauss(200)
    np.testing.assert_allclose(lg.nodes, x, rtol=0, atol=2 * EPS)
    np.testing.assert_allclose(lg.weights, w, rtol=1e-10, atol=0)  # numpy's own error is ~2e-11
    x, w = scipy.special.roots_jacobi(199, 0, 1)
    np.testing.assert_allclose(lgr.nodes[1:], x, rtol=0, atol=2 * EPS)
    np.testing.assert_allclose(lgr.weights[1:], w / (1 + x), rtol=1e-10, atol=0)
    assert lg.nodes[100] == -lg.nodes[99] and np.all(np.diff(lgr.nodes) > 0)


@pytest.mark.parametrize("N", [50, 200])
def test_discrete_orthogonality_at_high_degree(N):
    # sum_j w_j P_k P_l (x_j) = 2 / (2k + 1) delta_kl for k + l <= 2N - 1 (LG) / 2N - 2 (LGR):
    # the quadrature on polynomials of degree up to 2N - 2
    for b in (LegendreGauss(N), LegendreRadau(N), LegendreRadau(N, flipped=True)):
        V = npl.legvander(b.nodes, N - 1)
        G = V.T @ (b.weights[:, None] * V)
        np.testing.assert_allclose(G, np.diag(2 / (2 * np.arange(N) + 1.0)), rtol=0, atol=2e-14)


# ----------------------------------------------------------------------------- quadrature
def _xi_power_integral(d, mu):
    return mu * (2 / (d + 1) if d % 2 == 0 else 0.0)


@pytest.mark.parametrize("N", [2, 3, 4, 5, 8])
def test_quadrature_degree_is_sharp(N):
    a, b = INTERVAL
    mu = 0.5 * (b - a)
    xi = lambda eta: (2 * eta - a - b) / (b - a)
    lg, lgr, lgf = (LegendreGauss(N, INTERVAL), LegendreRadau(N, INTERVAL),
                    LegendreRadau(N, INTERVAL, flipped=True))
    for d in range(2 * N):
        exact = _xi_power_integral(d, mu)
        assert abs(lg.integrate(xi(lg.nodes) ** d) - exact) <= 1e-14
        if d <= 2 * N - 2:
            assert abs(lgr.integrate(xi(lgr.nodes) ** d) - exact) <= 1e-14
            assert abs(lgf.integrate(xi(lgf.nodes) ** d) - exact) <= 1e-14
    # the first failing degree, with the classical error constants (A&S 25.4.30, 25.4.31):
    # Gauss: int - sum = 2^{2N+1} (N!)^4 / ((2N+1) ((2N)!)^3) f^{(2N)}
    d = 2 * N
    E = 2 ** (2 * N + 1) * math.factorial(N) ** 4 / ((2 * N + 1) * math.factorial(2 * N) ** 2)
    err = _xi_power_integral(d, mu) - lg.integrate(xi(lg.nodes) ** d)
    assert err == pytest.approx(mu * E, rel=1e-9) and err > 1e-6
    # Radau (node at -1): int - sum = 2^{2N-1} N ((N-1)!)^4 / ((2N-1)!)^3 f^{(2N-1)}
    d = 2 * N - 1
    E = 2 ** (2 * N - 1) * N * math.factorial(N - 1) ** 4 / math.factorial(2 * N - 1) ** 2
    err = _xi_power_integral(d, mu) - lgr.integrate(xi(lgr.nodes) ** d)
    assert err == pytest.approx(mu * E, rel=1e-9) and err > 1e-5
    err_f = _xi_power_integral(d, mu) - lgf.integrate(xi(lgf.nodes) ** d)  # mirror image: odd power flips
    assert err_f == pytest.approx(-mu * E, rel=1e-9)


# ----------------------------------------------------------------------------- operators
@pytest.mark.parametrize("make", GAUSS_KINDS)
@pytest.mark.parametrize("N", [1, 2, 3, 6, 17])
def test_operators_exact_on_polynomials(make, N):
    a, b = INTERVAL
    B = make(N, INTERVAL)
    n, x, s = B.n, B.nodes, B.support
    eta = np.linspace(a, b, 23)
    # interpolant of degree N - 1 through the nodes
    _, f, df, F = _series(N - 1, seed=N)
    scale = max(1.0, np.abs(df(x)).max())
    assert np.abs(B.D @ f(x) - df(x)).max() <= 1e-14 * N * scale
    assert np.abs(B.B @ f(x) - F(x)).max() <= 1e-14 * N
    assert np.abs(B.quadrature_matrix(eta) @ f(x) - F(eta)).max() <= 1e-14 * N
    assert np.abs(B.interpolation_matrix(eta) @ f(x) - f(eta)).max() <= 1e-14 * N
    assert np.abs(B.interpolation_matrix(eta, 1) @ f(x) - df(eta)).max() <= 1e-13 * N * scale
    np.testing.assert_allclose(B.to_coefficients(f(x)), _series(N - 1, seed=N)[0], rtol=0, atol=1e-14 * N)
    # state polynomial of degree N through the support
    _, g, dg, _ = _series(N, seed=100 + N)
    scale = max(1.0, np.abs(dg(x)).max())
    assert B.support_D.shape == (n, n + 1) and s.shape == (n + 1,)
    assert np.abs(B.support_D @ g(s) - dg(x)).max() <= 1e-14 * N * scale
    assert np.abs(B.support_interpolation_matrix(eta) @ g(s) - g(eta)).max() <= 1e-14 * N
    assert np.abs(B.support_interpolation_matrix(eta, 1) @ g(s) - dg(eta)).max() <= 1e-13 * N * scale
    # ... but not one degree more: the node operators fail on degree N, the support ones on N + 1
    pN = lambda eta: npl.legval((2 * eta - a - b) / (b - a), np.eye(N + 2)[N])
    pN1 = lambda eta: npl.legval((2 * eta - a - b) / (b - a), np.eye(N + 2)[N + 1])
    dpN1 = lambda eta: npl.legval((2 * eta - a - b) / (b - a), npl.legder(np.eye(N + 2)[N + 1])) / (0.5 * (b - a))
    assert np.abs(B.interpolation_matrix(eta) @ pN(x) - pN(eta)).max() > 0.1
    assert np.abs(B.support_D @ pN1(s) - dpN1(x)).max() > 0.1


@pytest.mark.parametrize("make", GAUSS_KINDS)
@pytest.mark.parametrize("N", [1, 2, 5, 12])
def test_identities(make, N):
    a, b = INTERVAL
    B = make(N, INTERVAL)
    n, I = B.n, np.eye(B.n)
    # exact hits and ends
    np.testing.assert_array_equal(B.interpolation_matrix(B.nodes), I)
    np.testing.assert_array_equal(B.support_interpolation_matrix(B.support), np.eye(n + 1))
    np.testing.assert_array_equal(B.support[B.support_index], B.nodes)
    # Gauss: [a, nodes]; Radau: [nodes, b] or [a, nodes], with a node at the other end
    assert B.support[0] == a and np.all(np.diff(B.support) > 0)
    assert (B.support[-1] == b) == isinstance(B, LegendreRadau)
    np.testing.assert_array_equal(B.quadrature_matrix(a), np.zeros((1, n)))
    np.testing.assert_allclose(B.quadrature_matrix([b])[0], B.weights, rtol=0, atol=2 * EPS)
    np.testing.assert_allclose(B.quadrature_matrix(B.nodes), B.B, rtol=0, atol=0)
    # negative-sum diagonal
    assert np.abs(B.D.sum(axis=1)).max() <= 1e-13 * N ** 2
    assert np.abs(B.support_D.sum(axis=1)).max() <= 1e-13 * N ** 2
    # B D = I - 1 l(a)^T (int_a^{x_i} p' = p(x_i) - p(a)) for the n x n node operators
    la = B.interpolation_matrix(a)[0]
    np.testing.assert_allclose(B.B @ B.D, I - np.outer(np.ones(n), la), rtol=0, atol=1e-13 * N)
    # differential (GPOPS-II) form = integral form: the degree-n state through the support whose
    # derivative at the nodes is the degree n - 1 interpolant of f is X(s) = int_a^s p_f
    np.testing.assert_allclose(B.support_D @ B.quadrature_matrix(B.support), I, rtol=0, atol=1e-13 * N)
    # D B = I on data of degree <= N - 2 only
    if N >= 2:
        _, f, _, _ = _series(N - 2, seed=7)
        fx = f(B.nodes)
        assert np.abs(B.D @ (B.B @ fx) - fx).max() <= 1e-13 * N
    if N >= 3:
        _, f, _, _ = _series(N - 1, seed=7)
        fx = f(B.nodes)
        assert np.abs(B.D @ (B.B @ fx) - fx).max() > 1e-6


def test_radau_structure():
    N, (a, b) = 7, INTERVAL
    std, flp = LegendreRadau(N, INTERVAL), LegendreRadau(N, INTERVAL, flipped=True)
    assert std.nodes[0] == a and std.nodes[-1] < b and flp.nodes[-1] == b and flp.nodes[0] > a
    np.testing.assert_array_equal(std.B[0], np.zeros(N))  # int_a^a
    np.testing.assert_allclose(std.B @ std.D, np.eye(N) - np.outer(np.ones(N), np.eye(N)[0]), rtol=0, atol=1e-13)
    np.testing.assert_array_equal(std.support_index, np.arange(N))
    np.testing.assert_array_equal(flp.support_index, np.arange(1, N + 1))
    np.testing.assert_array_equal(LegendreGauss(N).support_index, np.arange(1, N + 1))
    # the mirror image
    np.testing.assert_allclose(flp.nodes, (a + b) - std.nodes[::-1], rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(flp.D, -std.D[::-1, ::-1], rtol=1e-14, atol=1e-13)
    np.testing.assert_allclose(flp.support_D, -std.support_D[::-1, ::-1], rtol=1e-14, atol=1e-13)
    # last row of the Lagrange-form (GPOPS-II LGR) differentiation matrix: derivative at the
    # last collocation point; on degree-N data it matches the support interpolant's derivative there
    _, g, dg, _ = _series(N, seed=3)
    assert abs(std.support_interpolation_matrix(b, 1)[0] @ g(std.support) - dg(b)) <= 1e-12


def test_gauss_support_closed_form_N1_N2():
    # N = 1: support [-1, 0], the line through them has slope X1 - X0
    np.testing.assert_allclose(LegendreGauss(1).support_D, [[-1.0, 1.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(LegendreRadau(1).support_D, [[-0.5, 0.5]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(LegendreRadau(1).B, [[0.0]], rtol=0, atol=0)
    np.testing.assert_allclose(LegendreGauss(1).B, [[1.0]], rtol=0, atol=1e-15)  # int_{-1}^0 1
    # N = 2 Gauss, support (-1, -r, r), r = 1/sqrt 3: quadratic derivative at -r and r
    r = 1 / np.sqrt(3)
    s = np.array([-1, -r, r])
    D = np.empty((2, 3))
    for i, x in enumerate([-r, r]):
        for j in range(3):
            o = [k for k in range(3) if k != j]
            D[i, j] = ((x - s[o[0]]) + (x - s[o[1]])) / ((s[j] - s[o[0]]) * (s[j] - s[o[1]]))
    np.testing.assert_allclose(LegendreGauss(2).support_D, D, rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- Lobatto bases
@pytest.mark.parametrize("cls", [Chebyshev, Legendre])
@pytest.mark.parametrize("N", [1, 2, 5, 16])
def test_lobatto_support_and_quadrature_matrix(cls, N):
    a, b = INTERVAL
    B = cls(N, INTERVAL)
    eta = np.linspace(a, b, 29)
    assert B.support is B.nodes
    np.testing.assert_array_equal(B.support_index, np.arange(N + 1))
    assert B.support_D is B.D
    np.testing.assert_array_equal(B.support_interpolation_matrix(eta), B.interpolation_matrix(eta))
    np.testing.assert_array_equal(B.support_interpolation_matrix(eta, 1), B.interpolation_matrix(eta, 1))
    Q = B.quadrature_matrix(B.nodes)
    assert Q.shape == (N + 1, N + 1)
    np.testing.assert_allclose(Q, B.B, rtol=0, atol=1e-14 * max(1, N / 4))
    np.testing.assert_array_equal(Q[0], np.zeros(N + 1))
    np.testing.assert_allclose(B.quadrature_matrix([b])[0], B.weights, rtol=0, atol=4 * EPS)
    _, f, _, F = _series(N, seed=N)  # the interpolant has degree N
    assert np.abs(B.quadrature_matrix(eta) @ f(B.nodes) - F(eta)).max() <= 1e-14 * N
    _, f, _, F = _series(N + 1, seed=N)
    assert np.abs(B.quadrature_matrix(eta) @ f(B.nodes) - F(eta)).max() > 1e-6


# ----------------------------------------------------------------------------- interface
def test_make_basis_names_equality_and_cache():
    assert make_basis("lg", 4, interval=INTERVAL) == LegendreGauss(4, INTERVAL)
    assert make_basis("GAUSS", 4) == LegendreGauss(4)
    assert make_basis("lgr", 4) == LegendreRadau(4) == make_basis("radau", 4)
    assert make_basis("lgr-flipped", 4, interval=INTERVAL) == LegendreRadau(4, INTERVAL, flipped=True)
    assert LegendreRadau(4) != LegendreRadau(4, flipped=True) and LegendreRadau(4) != LegendreGauss(4)
    assert hash(LegendreRadau(4, flipped=True)) == hash(LegendreRadau(4, (-1, 1), True))
    assert LegendreGauss(4).kind == "legendre-gauss" and LegendreRadau(4).kind == "legendre-radau"
    b = LegendreRadau(6, INTERVAL)
    assert b.D is LegendreRadau(6, INTERVAL).D and b.support_D is b.support_D
    for arr in (b.nodes, b.weights, b.support, b.support_index, b.D, b.B, b.support_D):
        assert not arr.flags.writeable
    assert b.interpolation_matrix(b.nodes[2], 6).shape == (1, 6)
    np.testing.assert_array_equal(b.interpolation_matrix(b.nodes[2], 6), np.zeros((1, 6)))  # degree 5
    assert b.support_interpolation_matrix([0.5, 1.0], 7).shape == (2, 7)
    c = np.random.default_rng(0).standard_normal((6, 2))
    np.testing.assert_allclose(b.to_coefficients(b.from_coefficients(c)), c, rtol=0, atol=1e-14)


@pytest.mark.parametrize("call,match", [
    (lambda: LegendreGauss(0), "Expected `N` to be an integer >= 1, got 0"),
    (lambda: LegendreRadau(0), "Expected `N` to be an integer >= 1, got 0"),
    (lambda: LegendreGauss(2.5), "Expected `N` to be an integer >= 1, got 2.5"),
    (lambda: LegendreRadau(True), "Expected `N` to be an integer >= 1, got True"),
    (lambda: LegendreGauss(3, interval=(1.0, 1.0)), r"Expected `interval` = \(a, b\) finite with a < b"),
    (lambda: LegendreRadau(3, interval=(0.0, np.inf)), r"Expected `interval` = \(a, b\) finite"),
    (lambda: LegendreRadau(3, interval=5), r"Expected `interval` to be a pair \(a, b\) of floats, got 5"),
    (lambda: LegendreRadau(3, flipped="yes"), "Expected `flipped` to be a bool, got 'yes'"),
    (lambda: LegendreGauss(3).quadrature_matrix([0.0, 1.5]),
     r"Expected `eta` inside the interval \[-1.0, 1.0\], got .*1.5.* at index 1"),
    (lambda: LegendreRadau(3).support_interpolation_matrix(np.zeros((2, 2))),
     r"Expected `eta` to be a scalar or have shape \(m,\)"),
    (lambda: LegendreRadau(3).support_interpolation_matrix(0.0, -1),
     "Expected `derivative` to be an integer >= 0, got -1"),
    (lambda: LegendreGauss(3).to_coefficients(np.ones(4)), r"Expected `values` to have shape \(3, ...\), got \(4,\)"),
    (lambda: make_basis("lobatto", 3), "Expected `kind` to be one of"),
])
def test_errors_name_argument_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()
