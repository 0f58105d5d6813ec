"""Bifurcations along harmonic-balance branches (spectraltraj.periodic.bifurcation): detection,
refinement, classification and branch switching, against independent shooting references
(problems/shooting.py, problems/rossler.py) and Floquet (monodromy) vs Hill multipliers."""
import json

import numpy as np
import pytest

from problems.periodic import cr3bp_lyapunov, duffing, shoot_autonomous, shoot_forced
from problems.rossler import forced_vanderpol, pitchfork_oscillator, rossler, rossler_period_doubling, shoot_rossler
from problems.shooting import (duffing_system, forced_vanderpol_system, pitchfork_reference, pitchfork_rhs,
                               shoot_bifurcation_forced, shoot_symmetry_breaking_forced)
from spectraltraj.basis import Fourier
from spectraltraj.ocp import Problem
from spectraltraj.periodic import (BifurcationPoint, FourierCollocation, continuation, floquet_multipliers,
                                   hill_exponents, is_stable)
from spectraltraj.periodic.bifurcation import is_conservative, parse_detect


# ----------------------------------------------------------------------------- Duffing folds
@pytest.fixture(scope="module")
def duffing_branch():
    return continuation(duffing(Omega=1.0), "Omega", 1.0, 1.4, method=FourierCollocation(points=21), steps=4)


def test_duffing_folds_refined_against_shooting(duffing_branch):
    br = duffing_branch
    assert br.success, br.reason
    assert [b.type for b in br.bifurcations] == ["fold", "fold"]  # nothing else on this branch
    assert [b.index for b in br.bifurcations] == br.folds
    for b in br.bifurcations:
        assert b.refined and b.solution.success
        # beyond both bracketing points (a fold is a parameter extremum)
        ends = br.values[[b.index - 1, b.index]]
        assert np.all(ends < b.value) or np.all(ends > b.value)
        ref = shoot_bifurcation_forced(duffing_system(), b.solution.x[0], b.value + 1e-4, lambda W: 2 * np.pi / W)
        assert ref["residual"] < 1e-10
        assert abs(b.value - ref["value"]) < 1e-10  # the issue asks 1e-8; measured 1.6e-13 and 1.5e-14
        assert np.max(np.abs(b.solution.x[0] - ref["x0"])) < 1e-6
        # a multiplier at +1, by monodromy and by Hill's method (non-autonomous: no trivial one)
        assert abs(b.critical_multiplier() - 1) < 1e-6
        assert abs(b.critical_multiplier(hill=True) - b.critical_multiplier()) < 1e-6
        assert b.extra["multiplier_check"]
    values = sorted(b.value for b in br.bifurcations)
    # the one-harmonic balance folds are close by (hb1: Omega where the cubic has a double root)
    assert 1.10 < values[0] < 1.13 and 1.26 < values[1] < 1.28


def test_duffing_stability_changes_exactly_at_the_folds(duffing_branch):
    br = duffing_branch
    st = br.stable  # Hill's method at every point
    changes = [i for i in range(1, len(st)) if st[i] != st[i - 1]]
    assert changes == [b.index for b in br.bifurcations]
    # 1e-8 before each refined fold there are two orbits, one stable and one not (by monodromy);
    # 1e-8 beyond it there is none
    delta = 1e-8
    for b in br.bifurcations:
        sol = b.solution
        tr = sol.transcription
        side = np.sign(br.values[b.index - 1] - b.value)
        for s in (side, -side):
            W = np.array([b.value + s * delta])
            found = []
            for sgn in (1, -1):  # guesses on both sheets: along the null direction of J_z
                z0 = sol.z + sgn * 1e-3 * b.tangent[:-1]
                z, res, it, status = tr.newton(z0, pfix=W, xref=sol.x.ravel())
                if status == "converged":
                    p = tr.unpack(z, W, residual=res, iterations=it, status=status, success=True, reason=None,
                                  solve_time=0.0)
                    found.append((np.max(np.abs(z - sol.z)), is_stable(floquet_multipliers(p), autonomous=False)))
            if s == side:
                assert len(found) == 2
                assert sorted(f[1] for f in found) == [False, True]
                assert all(1e-5 < f[0] < 1e-2 for f in found)  # ~ sqrt(delta) from the fold
            else:
                assert not found


def _bautin(lam0):
    """x' = g x - y, y' = g y + x, g = lam + 2 rho - rho^2 (rho = x^2 + y^2): circular limit cycles
    rho = 1 +- sqrt(1 + lam), period 2 pi, a fold of limit cycles at lam = -1, rho = 1 (closed form)."""
    pr = Problem("bautin")
    x, y = pr.state("x"), pr.state("y")
    la = pr.parameter("lam", guess=lam0)
    g = la + 2 * (x ** 2 + y ** 2) - (x ** 2 + y ** 2) ** 2
    pr.dynamics(x, g * x - y)
    pr.dynamics(y, g * y + x)
    pr.set_time(tf=None, tf_bounds=(1.0, 20.0), tf_guess=2 * np.pi)
    pr.periodic = True
    r = np.sqrt(1 + np.sqrt(1 + lam0))
    pr.orbit.update(param_values={"lam": lam0}, period_guess=2 * np.pi,
                    guess_state=lambda t: r * np.stack([np.cos(np.asarray(t)), np.sin(np.asarray(t))], -1))
    return pr


def test_fold_of_limit_cycles_closed_form():
    # autonomous: the fold is refined with the phase condition and the free period in J_z
    br = continuation(_bautin(-0.5), "lam", -0.5, -1.5, method=FourierCollocation(points=9), steps=4, max_points=6)
    assert [b.type for b in br.bifurcations] == ["fold"]
    b = br.bifurcations[0]
    assert b.refined and b.extra["augmented_newton"]
    assert abs(b.value + 1) < 1e-10  # measured 5e-13
    assert abs(b.period - 2 * np.pi) < 1e-10 and abs(b.amplitude - 1) < 1e-10
    # the radial multiplier exp(T d/dr [r g]) = 1 joins the trivial one
    assert np.max(np.abs(b.multipliers - 1)) < 1e-6 and np.max(np.abs(b.hill_multipliers - 1)) < 1e-6
    # stable outer cycles before, unstable inner cycles after (the radial multiplier is closed form:
    # exp(2 pi rho dg/drho) with dg/drho = 2 - 2 rho)
    for p in br.points[:b.index + 2]:
        rho = p.amplitude() ** 2
        mu = np.exp(2 * np.pi * 2 * rho * (2 - 2 * rho))
        assert p.extra["stable"] == (mu < 1)
        assert np.min(np.abs(p.floquet - mu)) < 1e-8 * max(1.0, mu)
    assert br.stable[b.index - 1] and not br.stable[b.index]


# ----------------------------------------------------------------------------- Rössler period doubling
@pytest.fixture(scope="module")
def rossler_branch():
    pr = rossler(c=2.7)
    return pr, continuation(pr, "c", 2.7, 3.0, method=FourierCollocation(points=61), steps=6)


def test_rossler_period_doubling_against_shooting(rossler_branch):
    pr, br = rossler_branch
    assert br.success, br.reason
    assert [b.type for b in br.bifurcations] == ["period-doubling"]
    b = br.bifurcations[0]
    assert b.refined and b.solution.success
    c_ref, x0, T, mult, res = rossler_period_doubling(b.solution.x[0], b.period, b.value + 1e-3)
    assert res < 1e-10
    assert abs(b.value - c_ref) < 1e-10  # measured 1.1e-11 (c* = 2.8324450278)
    assert abs(b.period - T) < 1e-8
    # -1 by monodromy and by Hill's method; the trivial +1 of an autonomous orbit
    assert abs(b.critical_multiplier() + 1) < 1e-6
    assert abs(b.critical_multiplier(hill=True) - b.critical_multiplier()) < 1e-6
    assert np.min(np.abs(b.multipliers - 1)) < 1e-8
    assert np.min(np.abs(mult + 1)) < 1e-9
    # stable before, unstable after (a real multiplier left the unit disk through -1)
    assert br.stable[b.index - 1] and not br.stable[b.index]


def test_rossler_doubled_branch_and_second_doubling(rossler_branch):
    pr, br = rossler_branch
    b = br.bifurcations[0]
    br2 = continuation(pr, "c", None, 4.0, switch_at=b, steps=8)
    assert br2.success, br2.reason
    assert all(p.success for p in br2.points)
    assert br2.points[0].points == 2 * b.solution.points + 1
    c = br2.values
    assert np.all(c > b.value) and np.all(np.diff(c) > 0)  # supercritical: the 2T orbits exist for c > c*
    # the doubled branch period-doubles again (the 4T orbit) near c ~ 3.84
    assert [q.type for q in br2.bifurcations] == ["period-doubling"]
    b2 = br2.bifurcations[0]
    assert b2.refined and abs(b2.critical_multiplier() + 1) < 1e-6
    assert abs(b2.critical_multiplier(hill=True) - b2.critical_multiplier()) < 1e-6
    c_ref, x0, T, mult, res = rossler_period_doubling(b2.solution.x[0], b2.period, b2.value + 1e-4)
    assert res < 1e-10 and abs(b2.value - c_ref) < 1e-10  # measured 9.4e-12 (c = 3.8373581684)
    assert 3.8 < b2.value < 3.9
    for p in br2.points:
        assert abs(p.period / b.period - 2) < 1e-2
        # a genuine 2T orbit: x(t + T2/2) != x(t)
        assert np.max(np.abs(p(p.t + p.period / 2) - p.x)) > 1e-3
        # stable (the +1 of the doubled orbit at c*, the square of -1, moves inside the circle)
        # up to the second doubling
        assert p.extra["stable"] == (p.params["c"] < b2.value)
    p = br2.points[1]
    fm = floquet_multipliers(p)
    _, hm = hill_exponents(p)
    for m in fm:
        assert np.min(np.abs(hm - m)) < 1e-6 * max(1.0, abs(m))
    # the doubled orbit against single shooting of period ~2T
    x0, T2, mult = shoot_rossler(p.x[0], p.period, c=p.params["c"])
    assert abs(T2 - p.period) < 1e-8
    assert np.max(np.abs(np.sort_complex(fm) - np.sort_complex(mult))) < 1e-6
    # near c* the doubled orbit's critical multiplier tends to (-1)^2 = 1
    crit = [np.sort(np.abs(q.floquet))[-2] for q in br2.points[:3]]
    assert 1 - crit[0] < 0.05 and np.all(np.diff(crit) < 0)


# ----------------------------------------------------------------------------- pitchfork
@pytest.fixture(scope="module")
def pitchfork_branch():
    pr = pitchfork_oscillator(mu=0.5, lam=1.5)
    return pr, continuation(pr, "lam", 1.5, 2.5, method=FourierCollocation(points=41), steps=5)


def test_pitchfork_bad_switch_arguments(pitchfork_branch):
    pr, br = pitchfork_branch
    b = br.bifurcations[0]
    with pytest.raises(ValueError, match="`switch_direction`"):
        continuation(pr, "lam", None, 2.5, switch_at=b, switch_direction=0)
    with pytest.raises(ValueError, match="`switch_at`.*'lam'.*'c'"):
        continuation(rossler(c=2.7), "c", None, 3.0, switch_at=b)


def test_branch_plot_marks_bifurcations(rossler_branch, tmp_path):
    pr, br = rossler_branch
    ax = br.plot(tmp_path / "b.png")
    assert "PD" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert (tmp_path / "b.png").stat().st_size > 1000


def test_pitchfork_branch_point_against_quadrature(pitchfork_branch):
    pr, br = pitchfork_branch
    assert br.success, br.reason
    assert [b.type for b in br.bifurcations] == ["branch-point"]  # the branch does not turn
    b = br.bifurcations[0]
    lam_ref, T_ref, _ = pitchfork_reference(0.5)
    assert b.refined and b.solution.success
    assert abs(b.value - lam_ref) < 1e-9  # measured 8e-14
    assert abs(b.period - T_ref) < 1e-9
    # two multipliers at +1 (trivial, transverse) by monodromy and Hill
    assert abs(b.critical_multiplier() - 1) < 1e-6
    assert abs(b.critical_multiplier(hill=True) - b.critical_multiplier()) < 1e-6
    # bifurcating direction: pure z (the symmetry-breaking mode), orthogonal to the tangent e_lam
    tr = b.solution.transcription
    dX = b.direction[tr.slices["X"]].reshape(-1, 3)
    assert np.max(np.abs(dX[:, :2])) < 1e-10 and np.max(np.abs(dX[:, 2])) > 0.1
    assert abs(b.direction[-1]) < 1e-10  # the new family leaves at constant parameter (a pitchfork)


@pytest.mark.parametrize("sign", [1, -1])
def test_pitchfork_switching(pitchfork_branch, sign):
    pr, br = pitchfork_branch
    b = br.bifurcations[0]
    br2 = continuation(pr, "lam", None, 2.5, switch_at=b, switch_direction=sign, steps=5, max_points=3)
    assert len(br2.points) == 3 and all(p.success for p in br2.points)
    for p in br2.points:
        assert p.params["lam"] > b.value  # supercritical
        z = p.x[:, 2]
        assert np.sign(np.mean(z)) == sign and np.min(np.abs(z)) > 1e-3  # off the invariant plane z = 0
    # a point of the new branch against single shooting of the full system
    p = br2.points[-1]
    x0, T, defect = shoot_autonomous(pitchfork_rhs(0.5, p.params["lam"]), p.x[0], p.period * 1.001, fix_index=1)
    assert defect < 1e-10
    # (M = 41 resolves the larger orbit off the plane to ~1e-7: measured 2.3e-7 in x0, 9e-13 in T)
    assert abs(T - p.period) < 1e-9 and np.max(np.abs(x0 - p.x[0])) < max(1e-6, 10 * p.defect)


def test_symmetric_duffing_pitchfork_against_half_period_shooting():
    # q'' + 0.1 q' + q^3 = 5 cos(Omega t) is Z2-symmetric, (q, t) -> (-q, t + T/2); its symmetric
    # response loses the symmetry in a pitchfork (a multiplier +1 while the branch does not turn).
    # An even grid keeps the symmetry exactly (t + T/2 is a shift by M/2 nodes); on an odd grid
    # aliasing breaks it at the truncation level and the pitchfork is (slightly) imperfect.
    pr = duffing(zeta=0.1, kappa=0.0, gamma=1.0, P=5.0, Omega=0.9, branch="upper")
    br = continuation(pr, "Omega", 0.9, 0.66, method=FourierCollocation(points=100), steps=3,
                      detect=("fold", "branch-point"))
    assert br.success, br.reason
    assert [b.type for b in br.bifurcations] == ["branch-point"]
    b = br.bifurcations[0]
    assert b.refined and b.extra["augmented_newton"]
    system = duffing_system(0.1, 0.0, 1.0, 5.0)
    ref = shoot_symmetry_breaking_forced(system, b.solution.x[0], b.value + 1e-4, lambda W: 2 * np.pi / W)
    assert ref["residual"] < 1e-10
    assert abs(b.value - ref["value"]) < 1e-10  # measured 1.6e-14 (Omega* = 0.67836973096)
    assert np.min(np.abs(ref["half_multipliers"] + 1)) < 1e-9  # the half-period map doubles
    assert abs(b.critical_multiplier() - 1) < 1e-6
    assert abs(b.critical_multiplier(hill=True) - b.critical_multiplier()) < 1e-6
    s = b.solution
    assert np.max(np.abs(s(s.t + s.period / 2) + s.x)) < 1e-10  # the orbit is symmetric
    # the bifurcating direction is not: d(t + T/2) = +d(t) (even harmonics; the orbit's are odd)
    d = b.direction[s.transcription.slices["X"]].reshape(-1, 2)
    shift = Fourier(s.points, period=s.period).interpolation_matrix(s.t + s.period / 2)
    assert np.max(np.abs(shift @ d - d)) < 1e-8 and np.max(np.abs(d)) > 0.1
    # switching: asymmetric orbits, against single shooting
    br2 = continuation(pr, "Omega", None, 0.66, switch_at=b, steps=3, max_points=3)
    assert len(br2.points) == 3 and all(p.success for p in br2.points)
    p = br2.points[-1]
    assert np.max(np.abs(p(p.t + p.period / 2) + p.x)) > 1e-2
    W = p.params["Omega"]
    x0, defect, _ = shoot_forced(system(W)[0], p.x[0], 2 * np.pi / W)
    assert defect < 1e-10 and np.max(np.abs(x0 - p.x[0])) < 1e-7  # measured 3.9e-9


# ----------------------------------------------------------------------------- Neimark-Sacker
def test_forced_vanderpol_neimark_sacker_against_shooting():
    pr = forced_vanderpol(mu=0.2, P=0.5, Omega=1.05)
    br = continuation(pr, "Omega", 1.05, 1.3, method=FourierCollocation(points=31), steps=3)
    assert br.success, br.reason
    assert [b.type for b in br.bifurcations] == ["neimark-sacker"]
    b = br.bifurcations[0]
    assert b.refined and b.solution.success
    ref = shoot_bifurcation_forced(forced_vanderpol_system(0.2, 0.5), b.solution.x[0], b.value + 1e-4,
                                   lambda W: 2 * np.pi / W, kind="neimark-sacker")
    assert ref["residual"] < 1e-10
    assert abs(b.value - ref["value"]) < 1e-10  # measured 8e-14 (Omega = 1.1545493405)
    # a complex pair on the unit circle, by monodromy and Hill's method
    m = b.critical_multiplier()
    assert abs(abs(m) - 1) < 1e-6 and abs(m.imag) > 0.1
    assert abs(b.critical_multiplier(hill=True) - m) < 1e-6 or abs(b.critical_multiplier(hill=True) - np.conj(m)) < 1e-6
    # Liouville for this planar system: |mu|^2 = exp(mu int (1 - x^2) dt), so mean(x^2) = 1 here
    assert abs(np.mean(b.solution.x[:, 0] ** 2) - 1) < 1e-8
    assert br.stable[b.index - 1] and not br.stable[b.index]


def test_neimark_sacker_skipped_for_conservative_problems():
    # Liouville: |prod mu| = 1 for the CR3BP (its elliptic multipliers sit on the unit circle),
    # not for the damped forced Van der Pol
    s = FourierCollocation(points=61).solve(cr3bp_lyapunov(jacobi=3.17))
    assert s.success and is_conservative(s)
    assert parse_detect(True, conservative=True) == ("fold", "branch-point", "period-doubling")
    f = FourierCollocation(points=31).solve(forced_vanderpol(Omega=1.05))
    assert f.success and not is_conservative(f)
    assert "neimark-sacker" in parse_detect(True)


# ----------------------------------------------------------------------------- bad input
def test_bad_detect_and_switch_at(duffing_branch):
    with pytest.raises(ValueError, match="`detect`.*'hopf'"):
        continuation(duffing(Omega=1.0), "Omega", 1.0, 1.4, detect=["fold", "hopf"])
    fold = duffing_branch.bifurcations[0]
    assert isinstance(fold, BifurcationPoint)
    with pytest.raises(ValueError, match="`switch_at`.*'fold'"):
        continuation(duffing(Omega=1.0), "Omega", None, 1.4, switch_at=fold)
    with pytest.raises(ValueError, match="`switch_at`"):
        continuation(duffing(Omega=1.0), "Omega", None, 1.4, switch_at="fold")
    with pytest.raises(ValueError, match="`start`"):
        continuation(duffing(Omega=1.0), "Omega", None, 1.4)
    # a period doubling without a usable -1 mode (zero direction) is refused by name; real forced
    # period doublings are switched in tests/test_forced_period_doubling.py
    s = FourierCollocation(points=21).solve(duffing(Omega=1.0))
    pd = BifurcationPoint("period-doubling", "Omega", 1.0, s, s.floquet, s.floquet, 1,
                          direction=np.zeros((21, 2)))
    with pytest.raises(ValueError, match="`switch_at`.direction of a period doubling is zero or not finite"):
        continuation(duffing(Omega=1.0), "Omega", None, 1.4, switch_at=pd)
    rec = fold.to_dict()
    assert {"type", "parameter", "value", "period", "amplitude", "multipliers", "hill_multipliers",
            "refined"} <= set(rec)
    d = json.loads(json.dumps(duffing_branch.to_dict()))
    assert [x["type"] for x in d["bifurcations"]] == ["fold", "fold"]
    assert d["folds"] == duffing_branch.values[duffing_branch.folds].tolist()  # the points after the folds
