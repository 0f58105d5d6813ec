"""Period doubling of a FORCED response (period tied to the forcing): the twin-well Duffing
oscillator ``q'' + 0.3 q' - q + q^3 = P cos(1.2 t)`` (problems/forced.py), continued in ``P``.

The in-well response loses stability by a period doubling near P = 0.2656; the switched branch
lives on a grid over two forcing periods (``FourierCollocation(span=2)``) and has its own period
doubling (the next step of the cascade, near P = 0.2867).  Everything is checked against single
shooting (DOP853, rtol = atol = 1e-12; problems/shooting.py), nothing against stored numbers.
"""
import numpy as np
import pytest

from problems.forced import double_well_duffing, double_well_system
from problems.periodic import torque_free
from problems.shooting import flow_and_monodromy, shoot_bifurcation_forced
from spectraltraj.periodic import FourierCollocation, continuation
from spectraltraj.periodic.stability import floquet_multipliers, hill_exponents

OMEGA = 1.2
T = 2 * np.pi / OMEGA


def _shoot_periodic(P, x0, period, tol=1e-13):
    """Newton on phi_period(x0) - x0 = 0 (DOP853 with the variational equations)."""
    rhs, jac = double_well_system(0.3, OMEGA)(P)
    x = np.asarray(x0, float).copy()
    for _ in range(12):
        xT, Phi = flow_and_monodromy(rhs, jac, x, period)
        r = xT - x
        if np.max(np.abs(r)) < tol:
            break
        x = x - np.linalg.solve(Phi - np.eye(2), r)
    return x, Phi, float(np.max(np.abs(r)))


@pytest.fixture(scope="module")
def branches():
    pr = double_well_duffing(P=0.02)
    # from the small in-well response through its fold pair (the softening jump) to the doubling
    br = continuation(pr, "P", 0.02, 0.3, method=FourierCollocation(points=31), steps=20,
                      detect=("period-doubling",))
    pds = [b for b in br.bifurcations if b.type == "period-doubling"]
    assert br.success and len(pds) == 1
    b2 = continuation(pr, "P", None, 0.3, switch_at=pds[0], steps=5)
    return pr, br, pds[0], b2


def test_span_option_and_bad_input():
    m = FourierCollocation(points=21, span=2)
    assert m.span == 2 and m.with_points(43).span == 2 and m.with_span(1).span == 1
    assert "span=2" in repr(m)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="`span`"):
            FourierCollocation(points=21, span=bad)
    with pytest.raises(ValueError, match="`span`.*attitude"):  # an attitude's span is its scheme's
        m.transcribe(torque_free())


def test_period_doubling_of_the_forced_response_vs_shooting(branches):
    _, _, pd, _ = branches
    assert pd.refined and pd.period == pytest.approx(T, rel=1e-14)
    ref = shoot_bifurcation_forced(double_well_system(0.3, OMEGA), pd.solution.x[0], pd.value + 1e-4,
                                   lambda P: T, kind="period-doubling")
    assert ref["residual"] < 1e-10
    assert abs(pd.value - ref["value"]) < 1e-10
    assert np.max(np.abs(pd.solution.x[0] - ref["x0"])) < 1e-10
    assert abs(pd.critical_multiplier() + 1) < 1e-9 and abs(pd.critical_multiplier(hill=True) + 1) < 1e-9
    # the mode: T-antiperiodic over the doubled span, i.e. at the nodes of [0, T) only
    assert pd.direction.shape == (pd.solution.points, 2)


def test_switched_branch_is_2T_periodic_and_agrees_with_shooting(branches):
    pr, _, pd, b2 = branches
    assert b2.success and len(b2.points) >= 5
    pts = b2.points
    for p in pts:
        assert p.success and p.transcription.span == 2 and p.period == pytest.approx(T, rel=1e-14)
        assert p.orbit_period == pytest.approx(2 * T, rel=1e-14)
        assert p.points == 2 * pd.solution.points + 1
    for p in pts[2::4]:  # away from the pitchfork, where shooting over 2T is well conditioned
        P = p.extra["parameter_value"]
        x, Phi, res = _shoot_periodic(P, p.x[0], 2 * T)
        assert res < 1e-12
        assert np.max(np.abs(x - p.x[0])) < 1e-10
        # genuinely period-doubled: not T-periodic
        rhs, jac = double_well_system(0.3, OMEGA)(P)
        xT, _ = flow_and_monodromy(rhs, jac, x, T)
        assert np.max(np.abs(xT - x)) > 1e-2
        # multipliers of the 2T orbit: monodromy over 2T (harmonic-balance orbit and shooting) and Hill
        fm, hm = floquet_multipliers(p), hill_exponents(p)[1]
        ms = np.linalg.eigvals(Phi)
        assert np.max(np.abs(np.sort_complex(fm) - np.sort_complex(ms))) < 1e-9
        assert np.max(np.abs(np.sort_complex(fm) - np.sort_complex(hm))) < 1e-9
        assert p.defect < 1e-10  # re-integrated over 2T in 8 segments
    # the 2T branch starts at the doubling: its first point's T-shifted orbit is close to the
    # T-orbit, the amplitude (max over the span) continuous
    # a 2T orbit is no guess for a one-period grid
    with pytest.raises(ValueError, match="`guess`"):
        FourierCollocation(points=31).transcribe(pr, fixed={"P": 0.27}).initial_guess(pts[-1])
    assert abs(pts[0].extra["parameter_value"] - pd.value) < 1e-4
    assert abs(pts[0].amplitude() - pd.solution.amplitude()) < 2e-3


def test_pitchfork_of_the_2T_orbit(branches):
    """A period doubling of the T-orbit is a pitchfork of the 2T orbit: on the span-2 grid the
    T-orbit at the doubling has the multiplier +1 (= (-1)^2), and the doubled branch's critical
    multiplier tends to +1 with the exchange of stability of a pitchfork (exponent -2 times the
    T-orbit's)."""
    pr, _, pd, b2 = branches
    # the T-orbit at the doubling sampled on the span-2 grid (not re-solved: at the pitchfork the
    # span-2 Jacobian is singular, Newton would drift along the -1 mode by ~sqrt(residual))
    tr2 = FourierCollocation(points=2 * pd.solution.points + 1, span=2).transcribe(pr, fixed={"P": pd.value})
    z2 = tr2.initial_guess(pd.solution)
    res = float(np.max(np.abs(np.asarray(tr2.residual(z2, tr2.pfix_value, tr2.xref_value)))))
    assert res < 1e-9  # the 31-point orbit solves the 63-point span-2 equations to its truncation level
    s2 = tr2.unpack(z2, residual=res, iterations=0, status="sampled", success=True, reason=None, solve_time=0.0)
    assert s2.orbit_period == pytest.approx(2 * T, rel=1e-14)
    assert np.max(np.abs(s2.x - pd.solution(s2.t))) < 1e-14
    assert s2.verify().success
    fm, hm = floquet_multipliers(s2), hill_exponents(s2)[1]
    mT = pd.multipliers
    assert np.max(np.abs(np.sort_complex(fm) - np.sort_complex(mT ** 2))) < 1e-9
    assert np.max(np.abs(np.sort_complex(hm) - np.sort_complex(fm))) < 1e-9
    crit = fm[np.argmin(np.abs(fm - 1))]
    assert abs(crit - 1) < 1e-9
    # first point of the doubled branch: exponent of the critical multiplier vs the T-orbit at the
    # same P by shooting (pitchfork normal form: lambda_new = -2 lambda_old + O(dP^2))
    p0 = b2.points[0]
    P0 = p0.extra["parameter_value"]
    xT0, PhiT, res = _shoot_periodic(P0, pd.solution.x[0], T)
    assert res < 1e-12
    mu_old = np.linalg.eigvals(PhiT @ PhiT)
    lam_old = np.log(np.real(mu_old[np.argmin(np.abs(mu_old - 1))]))
    f0 = floquet_multipliers(p0)
    lam_new = np.log(np.real(f0[np.argmin(np.abs(f0 - 1))]))
    assert 0 < abs(lam_new) < 1e-2
    assert lam_new / lam_old == pytest.approx(-2.0, rel=3e-3)


def test_period_doubling_of_the_doubled_branch_vs_shooting(branches):
    """Detection on the 2T branch: its own period doubling (period 4T) against shooting over 2T."""
    _, _, _, b2 = branches
    pds = [b for b in b2.bifurcations if b.type == "period-doubling"]
    assert len(pds) == 1
    b = pds[0]
    assert b.refined and b.solution.transcription.span == 2
    ref = shoot_bifurcation_forced(double_well_system(0.3, OMEGA), b.solution.x[0], b.value + 1e-4,
                                   lambda P: 2 * T, kind="period-doubling")
    assert ref["residual"] < 1e-10
    assert abs(b.value - ref["value"]) < 1e-10
    assert np.max(np.abs(b.solution.x[0] - ref["x0"])) < 1e-10
    assert abs(b.critical_multiplier() + 1) < 1e-9
    assert np.max(np.abs(np.sort_complex(b.multipliers) - np.sort_complex(b.hill_multipliers))) < 1e-9


def test_span_2_grids_of_other_size_and_form(branches):
    """The 2T orbit re-solved on an even grid (Hill resamples it to an odd one) and in the
    Birkhoff form: the same orbit and multipliers as on the switched branch's grid."""
    pr, _, _, b2 = branches
    g = b2.points[len(b2.points) // 3]
    P = g.extra["parameter_value"]
    fg = floquet_multipliers(g)
    for M, form in ((62, "differentiation"), (64, "birkhoff")):
        s = FourierCollocation(points=M, span=2, form=form).solve(pr, guess=g, fixed={"P": P})
        assert s.success and s.orbit_period == pytest.approx(2 * T, rel=1e-14) and s.defect < 1e-10
        assert np.max(np.abs(s.x[0] - g.x[0])) < 1e-10
        fm, hm = floquet_multipliers(s), hill_exponents(s)[1]
        assert np.max(np.abs(np.sort_complex(fm) - np.sort_complex(fg))) < 1e-9
        assert np.max(np.abs(np.sort_complex(hm) - np.sort_complex(fm))) < 1e-9
