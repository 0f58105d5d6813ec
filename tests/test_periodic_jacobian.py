"""The numerically assembled harmonic-balance Jacobian and the build cache of
spectraltraj.periodic.collocation."""
import numpy as np
import pytest

from problems.periodic import cr3bp_lyapunov, duffing, gravity_gradient, torque_free, vanderpol
from spectraltraj.periodic import FourierCollocation
from spectraltraj.periodic.collocation import clear_cache

CASES = {
    "vanderpol": (lambda: vanderpol(1.0), dict(points=15)),
    "vanderpol-birkhoff": (lambda: vanderpol(1.0), dict(points=15, form="birkhoff")),
    "duffing (time-dependent, period tied to a parameter)": (lambda: duffing(Omega=1.2), dict(points=11)),
    "duffing-birkhoff": (lambda: duffing(Omega=1.2), dict(points=11, form="birkhoff")),
    "cr3bp (free unfolding parameter)": (lambda: cr3bp_lyapunov(jacobi=3.15), dict(points=15)),
    "torque-free (precessing attitude)": (lambda: torque_free(), dict(points=9)),
    "gravity-gradient matrix": (lambda: gravity_gradient(0.05), dict(points=9)),
    "gravity-gradient quaternion": (lambda: gravity_gradient(0.05), dict(points=9, attitude="quaternion")),
    "gravity-gradient quaternion2T": (lambda: gravity_gradient(0.05), dict(points=10, attitude="quaternion2T")),
}


@pytest.mark.parametrize("case", list(CASES))
def test_numeric_jacobian_matches_casadi(case):
    """kron(D, I) - c blockdiag(df/dx) + period/parameter/attitude columns, assembled from
    node-wise derivatives, equals CasADi's symbolic Jacobian of the whole residual graph."""
    make, kw = CASES[case]
    tr = FourierCollocation(**kw).transcribe(make())
    rng = np.random.default_rng(1)
    z = tr.initial_guess() + 1e-2 * rng.standard_normal(tr.nz)
    pf = tr.pfix_value + 1e-2 * rng.standard_normal(tr.pfix_value.size)
    r, Jz, Jp = tr.jacobians(z, pf, tr.xref_value)
    r_ref = np.asarray(tr.residual(z, pf, tr.xref_value)).ravel()
    Jz_ref, Jp_ref = (np.asarray(a.full()) for a in tr.jacobian(z, pf, tr.xref_value))
    scale = 1.0 + np.max(np.abs(Jz_ref))
    assert Jz.shape == Jz_ref.shape == (tr.nr, tr.nz)
    assert np.max(np.abs(r - r_ref)) < 1e-13 * (1 + np.max(np.abs(r_ref)))
    assert np.max(np.abs(Jz.toarray() - Jz_ref)) < 1e-13 * scale
    assert Jp.shape == Jp_ref.shape
    if Jp.size:
        assert np.max(np.abs(Jp - Jp_ref)) < 1e-13 * (1 + np.max(np.abs(Jp_ref)))
    # the dense assembly used by Newton on small grids is the same matrix
    assert np.array_equal(tr.jacobians(z, pf, tr.xref_value, dense=True)[1], Jz.toarray())
    # the numeric pattern really is sparse where the physics is node-local: the X-X block
    # of the differentiation form has exactly the kron(D, I_nx) + blockdiag(nx x nx) pattern
    if kw.get("form", "differentiation") == "differentiation" and tr.att_kind is None:
        M, nx = tr.M, tr.nx
        blk = Jz_ref[:M * nx, :M * nx] != 0
        allowed = np.kron(np.ones((M, M)) - np.eye(M), np.eye(nx)) + np.kron(np.eye(M), np.ones((nx, nx)))
        assert not np.any(blk & (allowed == 0))


def test_build_cache_reuses_functions_and_reproduces_cold_solve():
    clear_cache()
    cold = FourierCollocation(points=41).solve(vanderpol(1.0), verify=False)
    tr1 = FourierCollocation(points=41).transcribe(vanderpol(1.0))
    tr2 = FourierCollocation(points=41).transcribe(vanderpol(1.0))
    assert tr1.residual is tr2.residual  # built once
    warm = FourierCollocation(points=41).solve(vanderpol(1.0), verify=False)
    assert warm.status == cold.status == "converged"
    assert warm.period == cold.period and np.array_equal(warm.x, cold.x)
    # another grid or form is another entry
    assert FourierCollocation(points=43).transcribe(vanderpol(1.0)).residual is not tr1.residual
    assert FourierCollocation(points=41, form="birkhoff").transcribe(vanderpol(1.0)).residual is not tr1.residual


def test_build_cache_key_reflects_parameters_and_constants():
    # Van der Pol mu is a problem parameter (an input of the cached functions): shared build,
    # but each value gets its own orbit (mu = 2 against a cold solve)
    clear_cache()
    FourierCollocation(points=61).solve(vanderpol(1.0), verify=False)
    tr_a = FourierCollocation(points=61).transcribe(vanderpol(1.0))
    tr_b = FourierCollocation(points=61).transcribe(vanderpol(2.0))
    assert tr_a.residual is tr_b.residual
    warm2 = FourierCollocation(points=61).solve(vanderpol(2.0), verify=False)
    clear_cache()
    cold2 = FourierCollocation(points=61).solve(vanderpol(2.0), verify=False)
    assert abs(warm2.period - cold2.period) < 1e-13 * cold2.period
    assert abs(warm2.period - 7.62987) < 1e-4  # Van der Pol mu = 2 (literature 7.6298)
    # Duffing's gamma is a constant baked into the expressions: another key
    a = FourierCollocation(points=21).solve(duffing(Omega=1.2, gamma=0.1), verify=False)
    b = FourierCollocation(points=21).solve(duffing(Omega=1.2, gamma=0.3), verify=False)
    assert a.transcription.residual is not b.transcription.residual
    clear_cache()
    b_cold = FourierCollocation(points=21).solve(duffing(Omega=1.2, gamma=0.3), verify=False)
    assert np.max(np.abs(b.x - b_cold.x)) < 1e-13
    assert abs(a.amplitude() - b.amplitude()) > 1e-2
