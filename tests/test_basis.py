"""Tests of the spectral bases: Chebyshev (CGL), Legendre (LGL), Fourier."""
import numpy as np
import numpy.polynomial.chebyshev as npc
import numpy.polynomial.legendre as npl
import pytest
import scipy.special
from hypothesis import given, settings
from hypothesis import strategies as st

from spectraltraj.basis import Chebyshev, Fourier, Legendre, make_basis

EPS = np.finfo(float).eps
POLY = [Chebyshev, Legendre]
INTERVAL = (0.5, 3.0)


def _random_series(N, seed):
    """Chebyshev series of degree N with O(1) coefficients on INTERVAL (a well-conditioned test polynomial)."""
    a, b = INTERVAL
    c = np.random.default_rng(seed).standard_normal(N + 1)
    xi = lambda eta: (2 * np.asarray(eta) - a - b) / (b - a)
    mu = 0.5 * (b - a)
    f = lambda eta: npc.chebval(xi(eta), c)
    df = lambda eta: npc.chebval(xi(eta), npc.chebder(c)) / mu
    F = lambda eta: mu * npc.chebval(xi(eta), npc.chebint(c, lbnd=-1))
    return f, df, F


# ----------------------------------------------------------------------------- reference tables
def test_cgl_reference_table():
    # CGL nodes -cos(pi i / N) and Clenshaw-Curtis weights (Trefethen, Spectral Methods in MATLAB, clencurt)
    b = Chebyshev(4)
    s = np.sqrt(0.5)
    np.testing.assert_allclose(b.nodes, [-1, -s, 0, s, 1], rtol=0, atol=2e-16)
    np.testing.assert_allclose(b.weights, [1 / 15, 8 / 15, 12 / 15, 8 / 15, 1 / 15], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Chebyshev(2).weights, [1 / 3, 4 / 3, 1 / 3], rtol=0, atol=1e-15)  # Simpson
    # paper eq. 80: pi / (c_k N)
    np.testing.assert_allclose(b.chebyshev_weights, np.pi * np.array([1 / 8, 1 / 4, 1 / 4, 1 / 4, 1 / 8]), rtol=1e-15)
    # differentiation matrices for N = 1, 2 (Trefethen, cheb.m, reordered to ascending nodes)
    np.testing.assert_allclose(Chebyshev(1).D, [[-0.5, 0.5], [-0.5, 0.5]], atol=1e-15)
    np.testing.assert_allclose(Chebyshev(2).D, [[-1.5, 2, -0.5], [-0.5, 0, 0.5], [0.5, -2, 1.5]], atol=1e-15)


def test_lgl_reference_table():
    # Abramowitz & Stegun 25.4.32 (Lobatto), n = N + 1 points
    b = Legendre(4)
    r = np.sqrt(3 / 7)
    np.testing.assert_allclose(b.nodes, [-1, -r, 0, r, 1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, [1 / 10, 49 / 90, 32 / 45, 49 / 90, 1 / 10], rtol=0, atol=1e-15)
    b = Legendre(3)
    np.testing.assert_allclose(b.nodes, [-1, -1 / np.sqrt(5), 1 / np.sqrt(5), 1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.weights, [1 / 6, 5 / 6, 5 / 6, 1 / 6], rtol=0, atol=1e-15)
    b = Legendre(5)
    s7 = np.sqrt(7)
    inner, outer = np.sqrt(1 / 3 - 2 * s7 / 21), np.sqrt(1 / 3 + 2 * s7 / 21)
    np.testing.assert_allclose(b.nodes, [-1, -outer, -inner, inner, outer, 1], rtol=0, atol=1e-15)
    wi, wo = (14 + s7) / 30, (14 - s7) / 30
    np.testing.assert_allclose(b.weights, [1 / 15, wo, wi, wi, wo, 1 / 15], rtol=0, atol=1e-15)
    np.testing.assert_allclose(Legendre(1).weights, [1, 1], rtol=0, atol=0)


def test_fourier_reference_table():
    b = Fourier(4)  # period 2 pi, eq. 92 with cot(pi/4) = 1, cot(pi/2) = 0
    np.testing.assert_allclose(b.nodes, [0, np.pi / 2, np.pi, 1.5 * np.pi], atol=0)
    np.testing.assert_allclose(b.weights, np.full(4, np.pi / 2), atol=0)
    D = [[0, 0.5, 0, -0.5], [-0.5, 0, 0.5, 0], [0, -0.5, 0, 0.5], [0.5, 0, -0.5, 0]]
    np.testing.assert_allclose(b.D, D, atol=1e-15)
    # odd count: csc kernel, M = 3: 0.5 (-1)^(l-k) / sin(pi (l-k) / 3)
    c = 1 / np.sqrt(3)
    np.testing.assert_allclose(Fourier(3).D, [[0, c, -c], [-c, 0, c], [c, -c, 0]], atol=1e-15)


def test_chebyshev_D_matches_paper_eq91():
    N, (a, b) = 9, INTERVAL
    basis = Chebyshev(N, interval=INTERVAL)
    xi = -np.cos(np.pi * np.arange(N + 1) / N)
    c = np.ones(N + 1)
    c[0] = c[-1] = 2
    D = np.empty((N + 1, N + 1))
    for l in range(N + 1):
        for k in range(N + 1):
            if l != k:
                D[l, k] = (c[l] / c[k]) * (-1) ** (l + k) / (xi[l] - xi[k])
            elif 0 < l < N:
                D[l, l] = -xi[l] / (2 * (1 - xi[l] ** 2))
    D[0, 0], D[N, N] = -(2 * N ** 2 + 1) / 6, (2 * N ** 2 + 1) / 6
    np.testing.assert_allclose(basis.D, D / (0.5 * (b - a)), rtol=1e-13, atol=1e-13)


def test_lgl_nodes_large_N_agree_with_golub_welsch():
    for N in (64, 1000, 2048):
        b = Legendre(N)
        x, _ = scipy.special.roots_jacobi(N - 1, 1, 1)  # zeros of P'_N, independent algorithm
        np.testing.assert_allclose(b.nodes[1:-1], x, rtol=0, atol=2e-15)
        assert abs(b.weights.sum() - 2) < 1e-13
        # exact for degree 2N - 1: int x^(2m) = 2 / (2m + 1)
        for m in (1, 10, N // 2, N - 1):
            assert abs(b.weights @ b.nodes ** (2 * m) - 2 / (2 * m + 1)) < 1e-13


# ----------------------------------------------------------------------------- exactness
@pytest.mark.parametrize("cls", POLY)
@pytest.mark.parametrize("N", [1, 2, 5, 12, 24])
def test_D_and_B_exact_on_polynomials(cls, N):
    b = cls(N, interval=INTERVAL)
    f, df, F = _random_series(N, seed=N)
    x = b.nodes
    scale = np.abs(f(x)).max()
    assert np.abs(b.D @ f(x) - df(x)).max() <= 1e-13 * max(1, N ** 2 / 50) * np.abs(df(x)).max()
    assert np.abs(b.B @ f(x) - F(x)).max() <= 1e-14 * scale
    # integral of the interpolant: last row of B = weights, row 0 = 0
    np.testing.assert_array_equal(b.B[0], 0.0)
    np.testing.assert_allclose(b.B[-1], b.weights, rtol=0, atol=1e-15 * (INTERVAL[1] - INTERVAL[0]))
    assert abs(b.weights @ f(x) - F(INTERVAL[1])) <= 1e-14 * scale
    # second derivative
    d2 = npc.chebval((2 * x - sum(INTERVAL)) / 2.5, npc.chebder(np.random.default_rng(N).standard_normal(N + 1), 2)) / 1.25 ** 2
    assert np.abs(b.differentiation_matrix(2) @ f(x) - d2).max() <= 1e-12 * max(1, N ** 4 / 1e3) * max(1, np.abs(d2).max())


@pytest.mark.parametrize("cls", POLY)
@pytest.mark.parametrize("N", [1, 4, 17, 64])
def test_B_D_identities(cls, N):
    b = cls(N, interval=INTERVAL)
    I = np.eye(N + 1)
    # B D f = f - f(a) for every node vector (p_f' is integrated exactly)
    np.testing.assert_allclose(b.B @ b.D, I - np.outer(np.ones(N + 1), I[0]), rtol=0, atol=1e-13 * N)
    # D B f = f on interpolants of degree <= N - 1 (the antiderivative then has degree <= N)
    f, _, _ = _random_series(N - 1, seed=3)
    fx = f(b.nodes)
    assert np.abs(b.D @ (b.B @ fx) - fx).max() <= 1e-13 * max(1, N / 10) * np.abs(fx).max()
    # ... and not for degree N (the T_{N+1} part of the antiderivative aliases): the identity is tight
    if N >= 2:
        g = b.nodes ** N
        assert np.abs(b.D @ (b.B @ g) - g).max() > 1e-6


@pytest.mark.parametrize("cls", POLY)
def test_interpolation_matrix_cardinal_partition_and_derivative(cls):
    N = 20
    b = cls(N, interval=INTERVAL)
    np.testing.assert_array_equal(b.interpolation_matrix(b.nodes), np.eye(N + 1))
    eta = np.random.default_rng(0).uniform(*INTERVAL, 200)
    L = b.interpolation_matrix(eta)
    np.testing.assert_allclose(L.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    L1 = b.interpolation_matrix(eta, derivative=1)
    np.testing.assert_allclose(L1.sum(axis=1), 0.0, rtol=0, atol=1e-11)
    f, df, _ = _random_series(N, seed=7)
    np.testing.assert_allclose(L @ f(b.nodes), f(eta), rtol=0, atol=1e-13 * np.abs(f(eta)).max())
    np.testing.assert_allclose(L1 @ f(b.nodes), df(eta), rtol=0, atol=1e-12 * np.abs(df(eta)).max())
    np.testing.assert_allclose(b.interpolation_matrix(b.nodes, 1), b.D, atol=1e-12)
    assert b.interpolation_matrix(0.7).shape == (1, N + 1)
    np.testing.assert_array_equal(b.interpolation_matrix(eta, derivative=N + 1), 0.0)


def test_coefficients_against_numpy():
    N = 11
    f, _, _ = _random_series(N, seed=1)
    b = Chebyshev(N, interval=INTERVAL)
    xi = (2 * b.nodes - sum(INTERVAL)) / 2.5
    c = b.to_coefficients(f(b.nodes))
    np.testing.assert_allclose(c, npc.chebfit(xi, f(b.nodes), N), atol=1e-13)
    np.testing.assert_allclose(c, np.random.default_rng(1).standard_normal(N + 1), atol=1e-13)
    bl = Legendre(N, interval=INTERVAL)
    xil = (2 * bl.nodes - sum(INTERVAL)) / 2.5
    cl = bl.to_coefficients(f(bl.nodes))
    np.testing.assert_allclose(cl, npl.legfit(xil, f(bl.nodes), N), atol=1e-12)
    # round trips along axis 0 with trailing dimensions
    for basis in (b, bl, Fourier(9), Fourier(10, period=3.0)):
        v = np.random.default_rng(2).standard_normal((basis.n, 2, 3))
        np.testing.assert_allclose(basis.from_coefficients(basis.to_coefficients(v)), v, atol=1e-13)


# ----------------------------------------------------------------------------- convergence, stability
def _fit_rate(Ns, errs):
    return -np.polyfit(Ns, np.log(errs), 1)[0]


@pytest.mark.parametrize("cls", POLY)
def test_runge_geometric_convergence(cls):
    # 1/(1+25x^2): poles at +-i/5, Bernstein ellipse rho = 1/5 + sqrt(1 + 1/25)
    f = lambda x: 1 / (1 + 25 * x ** 2)
    F = lambda x: (np.arctan(5 * x) + np.arctan(5)) / 5
    rho = 0.2 + np.sqrt(1.04)
    eta = np.linspace(-1, 1, 2001)
    Ns = [16, 32, 48, 64, 96]
    e_int, e_B = [], []
    for N in Ns:
        b = cls(N)
        e_int.append(np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max())
        e_B.append(np.abs(b.B @ f(b.nodes) - F(b.nodes)).max())
    assert np.all(np.diff(np.log(e_int)) < 0) and np.all(np.diff(np.log(e_B)) < 0)
    assert abs(_fit_rate(Ns, e_int) / np.log(rho) - 1) < 0.1
    assert _fit_rate(Ns, e_B) > 0.9 * np.log(rho)
    b = cls(200)
    assert np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max() < 1e-13
    assert np.abs(b.B @ f(b.nodes) - F(b.nodes)).max() < 1e-13


@pytest.mark.parametrize("cls", POLY)
def test_stable_at_N_2048(cls):
    N = 2048
    b = cls(N, interval=(-2.0, 2.0))
    f = lambda x: 1 / (1 + 25 * x ** 2)
    F = lambda x: (np.arctan(5 * x) + np.arctan(10)) / 5
    eta = np.random.default_rng(5).uniform(-2, 2, 500)
    assert np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max() < 1e-13
    assert np.abs(b.B @ f(b.nodes) - F(b.nodes)).max() < 1e-13
    assert abs(b.weights @ f(b.nodes) - F(2.0)) < 1e-13
    # D: error of the derivative of a smooth function grows only like N^2 eps
    g = np.sin(b.nodes)
    assert np.abs(b.D @ g - np.cos(b.nodes)).max() < 1e-13 * N ** 2


def test_fourier_geometric_convergence_and_stability():
    f = lambda x: np.exp(np.sin(x))
    df = lambda x: np.cos(x) * np.exp(np.sin(x))
    eta = np.random.default_rng(1).uniform(-10, 10, 300)
    Ms = [6, 9, 12, 15, 18]
    errs = []
    for M in Ms:
        b = Fourier(M)
        errs.append(np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max())
    assert np.all(np.diff(np.log(errs)) < 0)
    assert _fit_rate(Ms, errs) > 1.0  # geometric: at least a factor e per added point
    for M in (40, 41):
        b = Fourier(M)
        assert np.abs(b.interpolation_matrix(eta) @ f(b.nodes) - f(eta)).max() < 1e-13
        assert np.abs(b.interpolation_matrix(eta, 1) @ f(b.nodes) - df(eta)).max() < 3e-13
        assert np.abs(b.D @ f(b.nodes) - df(b.nodes)).max() < 3e-13
        # zero-mean periodic antiderivative of df is f - mean(f), mean(f) = I_0(1)
        assert np.abs(b.B @ df(b.nodes) - (f(b.nodes) - scipy.special.i0(1))).max() < 1e-13
    for M in (4096, 4095):
        b = Fourier(M, period=2 * np.pi)
        g = lambda x: 1 / (1.5 + np.cos(50 * x))
        assert np.abs(b.interpolation_matrix(eta) @ g(b.nodes) - g(eta)).max() < 1e-13
        # trapezoidal rule: int_0^{2 pi} 1/(1.5 + cos) = 2 pi / sqrt(1.25)
        assert abs(b.weights @ g(b.nodes) - 2 * np.pi / np.sqrt(1.25)) < 1e-12


# ----------------------------------------------------------------------------- Fourier specifics
def _trig(M, T, seed):
    """Random real trig polynomial in the band of M points (incl. the Nyquist cosine for even M)."""
    w = 2 * np.pi / T
    c = np.random.default_rng(seed).standard_normal(M)
    K = (M - 1) // 2

    def p(t, d=0):
        t = np.asarray(t, dtype=float)
        out = np.full_like(t, c[0] if d == 0 else 0.0)
        for l in range(1, K + 1):
            out += (l * w) ** d * (c[2 * l - 1] * np.cos(l * w * t + d * np.pi / 2)
                                   + c[2 * l] * np.sin(l * w * t + d * np.pi / 2))
        if M % 2 == 0:
            out += c[-1] * (M * w / 2) ** d * np.cos(M * w / 2 * t + d * np.pi / 2)
        return out

    def P(t):  # zero-mean antiderivative of the zero-mean, non-Nyquist part
        out = np.zeros_like(np.asarray(t, dtype=float))
        for l in range(1, K + 1):
            out += (c[2 * l - 1] * np.sin(l * w * t) - c[2 * l] * np.cos(l * w * t)) / (l * w)
        return out

    return c, p, P


@pytest.mark.parametrize("M", [1, 2, 3, 8, 15, 16])
def test_fourier_exact_in_band(M):
    T = 3.0
    b = Fourier(M, period=T)
    c, p, P = _trig(M, T, seed=M)
    x = b.nodes
    np.testing.assert_allclose(b.to_coefficients(p(x)), c, atol=1e-14 * M)
    s = max(1.0, np.abs(p(x, 1)).max())
    assert np.abs(b.D @ p(x) - p(x, 1)).max() <= 1e-14 * M * s
    assert np.abs(b.B @ p(x) - P(x)).max() <= 1e-14 * M
    eta = np.linspace(-4, 7, 51)
    for d in range(3):
        assert np.abs(b.interpolation_matrix(eta, d) @ p(x) - p(eta, d)).max() <= 1e-13 * max(1, np.abs(p(eta, d)).max())
    np.testing.assert_allclose(b.weights @ p(x), T * c[0], atol=1e-14 * M)


@pytest.mark.parametrize("M", [7, 8])
def test_fourier_cardinal_functions_match_paper_eq88(M):
    b = Fourier(M, period=2 * np.pi)
    xi = np.random.default_rng(0).uniform(0, 2 * np.pi, 40)
    t = xi[:, None] - b.nodes[None, :]
    den = np.tan(t / 2) if M % 2 == 0 else np.sin(t / 2)
    ref = np.sin(M * t / 2) / (M * den)
    np.testing.assert_allclose(b.interpolation_matrix(xi), ref, atol=1e-14)
    np.testing.assert_allclose(b.interpolation_matrix(xi).sum(1), 1, atol=1e-14)
    # cardinality, also for points shifted by whole periods
    shifted = b.nodes + 2 * np.pi * np.arange(-3, M - 3)
    np.testing.assert_allclose(b.interpolation_matrix(shifted), np.eye(M), atol=1e-13)
    np.testing.assert_array_equal(b.interpolation_matrix(b.nodes), np.eye(M))


@pytest.mark.parametrize("M", [9, 10])
def test_fourier_B_D_projection(M):
    b = Fourier(M, period=5.0)
    P = np.full((M, M), 1.0 / M)
    if M % 2 == 0:
        s = (-1.0) ** np.arange(M)
        P = P + np.outer(s, s) / M
    np.testing.assert_allclose(b.D @ b.B, np.eye(M) - P, atol=1e-14)
    np.testing.assert_allclose(b.B @ b.D, np.eye(M) - P, atol=1e-14)
    np.testing.assert_allclose(b.B.sum(axis=0), 0, atol=1e-14)  # zero-mean antiderivative


# ----------------------------------------------------------------------------- cache, errors, factory
def test_operators_cached_and_read_only():
    b1, b2 = Chebyshev(10, interval=(0, 2)), Chebyshev(10, interval=(0, 2))
    assert b1.D is b2.D and b1.B is b2.B and b1 == b2 and hash(b1) == hash(b2)
    assert Chebyshev(10, interval=(0, 3)).D is not b1.D
    for arr in (b1.D, b1.B, b1.nodes, b1.weights, Legendre(5).D, Fourier(6).B, Fourier(6).nodes):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    # derivative scaling with the interval: D on (0, 2) = native D / 1
    np.testing.assert_allclose(Chebyshev(10, interval=(0, 4)).D, Chebyshev(10).D / 2, rtol=1e-14)


@pytest.mark.parametrize("call, match", [
    (lambda: Chebyshev(0), "`N`.*0"),
    (lambda: Legendre(-3), "`N`.*-3"),
    (lambda: Chebyshev(2.5), "`N`.*2.5"),
    (lambda: Chebyshev(True), "`N`"),
    (lambda: Chebyshev(4, interval=(1.0, 1.0)), "`interval`.*1.0"),
    (lambda: Legendre(4, interval=(0.0, np.nan)), "`interval`.*nan"),
    (lambda: Fourier(0), "`M`.*0"),
    (lambda: Fourier(4, period=-1.0), "`period`.*-1.0"),
    (lambda: Chebyshev(4, interval=(0, 1)).interpolation_matrix([0.5, 1.5]), r"`eta`.*1\.5"),
    (lambda: Legendre(4).interpolation_matrix([0.0, np.nan]), "`eta`.*nan"),
    (lambda: Fourier(4).interpolation_matrix([np.inf]), "`eta`.*inf"),
    (lambda: Chebyshev(4).interpolation_matrix([0.0], derivative=-1), "`derivative`.*-1"),
    (lambda: Chebyshev(4).to_coefficients(np.ones(4)), r"`values`.*\(4,\)"),
    (lambda: make_basis("hermite", 4), "`kind`.*hermite"),
])
def test_errors_name_argument_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_make_basis():
    assert make_basis("cgl", 6, interval=(0, 1)) == Chebyshev(6, interval=(0, 1))
    assert make_basis("Chebyshev", 6) == Chebyshev(6)
    assert make_basis("lgl", 6) == Legendre(6) and make_basis("legendre", 6).n == 7
    f = make_basis("fourier", 8, period=2.0)
    assert f == Fourier(8, period=2.0) and f.n == 8 and f.period == 2.0 and f.interval == (0.0, 2.0)
    assert Chebyshev(6).period is None and Chebyshev(6, interval=(0, 4)).mu == 2.0
    assert Fourier(8, period=2.0).mu == pytest.approx(1 / np.pi)


def test_clenshaw_curtis_weights_match_explicit_formula():
    # Waldvogel / Trefethen (clencurt.m) closed form, odd and even N
    for N in (9, 10, 33):
        theta = np.pi * np.arange(N + 1) / N
        w = np.zeros(N + 1)
        v = np.ones(N - 1)
        if N % 2 == 0:
            w[0] = w[N] = 1 / (N ** 2 - 1)
            for k in range(1, N // 2):
                v -= 2 * np.cos(2 * k * theta[1:-1]) / (4 * k ** 2 - 1)
            v -= np.cos(N * theta[1:-1]) / (N ** 2 - 1)
        else:
            w[0] = w[N] = 1 / N ** 2
            for k in range(1, (N - 1) // 2 + 1):
                v -= 2 * np.cos(2 * k * theta[1:-1]) / (4 * k ** 2 - 1)
        w[1:-1] = 2 * v / N
        np.testing.assert_allclose(Chebyshev(N, interval=(2, 5)).weights, 1.5 * w, rtol=0, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(kind=st.sampled_from(["cgl", "lgl"]), N=st.integers(1, 40),
       a=st.floats(-100, 100), length=st.floats(1e-3, 1e3))
def test_property_identities_on_random_intervals(kind, N, a, length):
    b = make_basis(kind, N, interval=(a, a + length))
    length = (a + length) - a  # the length actually represented
    n = N + 1
    assert b.nodes[0] == a and b.nodes[-1] == a + length and np.all(np.diff(b.nodes) > 0)
    np.testing.assert_allclose(b.weights.sum(), length, rtol=1e-13)
    np.testing.assert_allclose(b.B[-1], b.weights, rtol=0, atol=1e-14 * length)
    np.testing.assert_allclose(b.D @ np.ones(n), 0, atol=1e-12 * n ** 2 / length)
    np.testing.assert_allclose(b.D @ b.nodes, 1, atol=1e-12 * n)
    np.testing.assert_allclose(b.B @ b.D, np.eye(n) - np.outer(np.ones(n), np.eye(n)[0]), atol=1e-12 * n)
    eta = np.linspace(a, a + length, 17)
    np.testing.assert_allclose(b.interpolation_matrix(eta).sum(1), 1, atol=1e-13)


@pytest.mark.parametrize("M", [7, 8])
def test_fourier_higher_derivative_matrices_are_derivatives_of_the_interpolant(M):
    b = Fourier(M, period=3.0)
    for k in (1, 2, 3, 4):
        np.testing.assert_allclose(b.differentiation_matrix(k), b.interpolation_matrix(b.nodes + 1e-300, k),
                                   rtol=0, atol=1e-12 * (2 * np.pi / 3 * M) ** k)
    # the Nyquist mode (-1)^j: cos(M w eta / 2), second derivative -(M w / 2)^2 cos(...)
    s = (-1.0) ** np.arange(M)
    q = np.pi * M / 3.0
    expected = -q ** 2 * s if M % 2 == 0 else b.D @ (b.D @ s)
    np.testing.assert_allclose(b.differentiation_matrix(2) @ s, expected, atol=1e-10)
    if M % 2 == 0:
        np.testing.assert_allclose(b.D @ s, 0, atol=1e-13)


def test_interpolate_and_integrate_helpers_carry_trailing_dims():
    b = Legendre(16, interval=(0, 2))
    v = np.stack([np.sin(b.nodes), np.cos(b.nodes)], axis=-1)[:, None, :]  # (n, 1, 2)
    eta = np.array([0.3, 1.7])
    out = b.interpolate(v, eta, derivative=1)
    assert out.shape == (2, 1, 2)
    np.testing.assert_allclose(out[:, 0, 0], np.cos(eta), atol=1e-12)
    np.testing.assert_allclose(b.integrate(v)[0], [1 - np.cos(2), np.sin(2)], atol=1e-14)
