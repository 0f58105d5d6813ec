"""Frequency responses and backbone curves (spectraltraj.periodic.response, problems.nnm).

References are independent of harmonic balance: single shooting (problems.periodic.shoot_forced)
with the maximum of the DOP853 dense output refined by a scalar search, a DFT of the shooting
trajectory, monodromy matrices, the elliptic-integral backbone frequency checked itself
against a quadrature of the energy integral and the Lindstedt series.
"""
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from problems.nnm import (backbone_of, duffing_amplitude_limit, duffing_backbone, duffing_backbone_frequency,
                          duffing_backbone_period_quadrature)
from problems.periodic import duffing, shoot_forced
from problems.shooting import duffing_system, shoot_bifurcation_forced
from spectraltraj.periodic import FourierCollocation, floquet_multipliers, is_stable
from spectraltraj.periodic.response import Backbone, FrequencyResponse, backbone, frequency_response

ZETA, KAPPA, GAMMA, P = 0.05, 1.0, 0.1, 0.18


@pytest.fixture(scope="module")
def fr():
    # 25 points resolve the response to ~1e-11 up to the resonance peak (21 give ~1e-9)
    return frequency_response(duffing(Omega=0.8), "Omega", 0.8, 2.2, points=12,
                              method=FourierCollocation(points=25),
                              backbone=duffing_backbone(KAPPA, GAMMA, 0.1), backbone_points=10)


def _duffing_rhs(Omega):
    """Plain numpy right-hand side of the forced Duffing oscillator (independent of the Problem)."""
    return lambda t, y: np.array([y[1], P * np.cos(Omega * t) - ZETA * y[1] - KAPPA * y[0] - GAMMA * y[0] ** 3])


def _shooting_reference(Omega, x0_guess):
    """Shooting orbit at Omega: (x0, defect, max |q| refined on the dense output, DFT (N=64))."""
    rhs = _duffing_rhs(Omega)
    T = 2 * np.pi / Omega
    x0, defect, _ = shoot_forced(rhs, x0_guess, T)
    sol = solve_ivp(rhs, (0, T), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    tt = np.linspace(0, T, 4001)
    qq = np.abs(sol.sol(tt)[0])
    k = int(np.argmax(qq))
    h = tt[1] - tt[0]
    res = minimize_scalar(lambda s: -abs(sol.sol(s)[0]), bounds=(tt[k] - h, tt[k] + h), method="bounded",
                          options={"xatol": 1e-13})
    N = 64
    F = np.fft.rfft(sol.sol(T * np.arange(N) / N)[0]) / N
    harm = np.r_[abs(F[0].real), 2 * np.abs(F[1:N // 2])]
    return x0, defect, max(qq[k], -res.fun), harm


# ----------------------------------------------------------------------------- forced response
def test_response_covers_range_and_both_folds(fr):
    assert isinstance(fr, FrequencyResponse)
    assert fr.success, fr.reason
    assert fr.values.min() <= 0.8 + 1e-12 and fr.values.max() >= 2.2 - 1e-12  # the whole range is covered
    n = fr.values.size
    assert fr.amplitude.shape == (n,) and fr.stable.shape == (n,) and fr.period.shape == (n,)
    assert fr.harmonics.shape == (n, 13)  # K = 12 harmonics on 25 points
    # the curve turns twice (upper fold near 1.27, lower near 1.12): the parameter is not monotonic
    turns = np.flatnonzero(np.diff(np.sign(np.diff(fr.values))))
    assert len(turns) == 2
    assert 1.25 < fr.values[turns[0] + 1] < 1.30 and 1.08 < fr.values[turns[1] + 1] < 1.15


def test_amplitude_and_harmonics_against_shooting(fr):
    n = fr.values.size
    # spread over the curve: lower-frequency flank, upper branch near the peak, unstable middle
    # branch, lower branch after the jump-down
    idx = sorted({0, n // 6, int(np.argmax(fr.amplitude)) - 1, (fr.branch.folds[0] + fr.branch.folds[1]) // 2,
                  fr.branch.folds[1] + 1, n - 1})
    for i in idx:
        p = fr.branch.points[i]
        x0, defect, amax, harm = _shooting_reference(fr.values[i], p.x[0] + 1e-4)
        assert defect < 1e-10
        assert np.max(np.abs(p.x[0] - x0)) < 1e-9
        assert abs(fr.amplitude[i] - amax) < 1e-9, (fr.values[i], fr.amplitude[i] - amax)
        # first and third harmonic amplitudes against the DFT of the shooting trajectory
        assert abs(fr.harmonics[i, 1] - harm[1]) < 1e-9
        assert abs(fr.harmonics[i, 3] - harm[3]) < 1e-9
    # odd nonlinearity and odd forcing: no mean and no even harmonics anywhere on the curve
    assert np.max(fr.harmonics[:, 0::2]) < 1e-10
    # the harmonics reproduce the orbit: Parseval on the nodes of every point
    for i in range(0, n, 5):
        q = fr.branch.points[i].x[:, 0]
        assert np.mean(q ** 2) == pytest.approx(fr.harmonics[i, 0] ** 2 + 0.5 * np.sum(fr.harmonics[i, 1:] ** 2),
                                                rel=1e-12)


def test_stability_changes_only_at_folds(fr):
    changes = (np.flatnonzero(np.diff(fr.stable.astype(int))) + 1).tolist()
    assert changes == sorted(fr.branch.folds)
    i, j = sorted(fr.branch.folds)
    assert fr.stable[:i].all() and not fr.stable[i:j].any() and fr.stable[j:].all()
    # Hill's verdict against the monodromy matrix on both sides of each fold
    for k in (i - 1, i, (i + j) // 2, j - 1, j):
        p = fr.branch.points[k]
        assert is_stable(floquet_multipliers(p), autonomous=False) == bool(fr.stable[k])


def test_folds_refined_where_the_curve_turns(fr):
    assert len(fr.folds) == 2
    assert [b.index for b in fr.folds] == sorted(fr.branch.folds)
    for b in fr.folds:
        assert b.type == "fold" and b.parameter == "Omega" and b.refined
        i = b.index
        assert 0 < i < fr.values.size
        near = fr.values[max(0, i - 2):i + 2]
        # the refined value is the turning point: an extremum of the parameter along the curve
        assert b.value >= near.max() - 1e-12 or b.value <= near.min() + 1e-12
        # the amplitude is monotonic through a fold: the refined point lies between its neighbours
        lo, hi = sorted((fr.amplitude[i - 1], fr.amplitude[i]))
        assert lo - 1e-9 <= b.amplitude <= hi + 1e-9
        # saddle-node: a monodromy multiplier at +1
        assert np.min(np.abs(np.asarray(b.multipliers) - 1)) < 1e-5
    assert 1.25 < fr.folds[0].value < 1.3 and 1.08 < fr.folds[1].value < 1.15
    # and they are the folds of the shooting equations (phi_T(x0) = x0, det(Phi - I) = 0)
    for b in fr.folds:
        ref = shoot_bifurcation_forced(duffing_system(ZETA, KAPPA, GAMMA, P), b.solution.x[0] + 1e-4,
                                       b.value + 1e-4, lambda Om: 2 * np.pi / Om)
        assert ref["residual"] < 1e-10 and abs(b.value - ref["value"]) < 1e-9


def test_first_point_continued_from_the_problems_own_frequency():
    # the problem's guess belongs to Omega = 1.0: the orbit is continued to 0.8 first
    fr2 = frequency_response(duffing(Omega=1.0), "Omega", 0.8, 0.85, points=2,
                             method=FourierCollocation(points=25))
    assert fr2.success, fr2.reason
    _, defect, amax, _ = _shooting_reference(0.8, fr2.branch.points[0].x[0] + 1e-4)
    assert defect < 1e-10 and abs(fr2.amplitude[0] - amax) < 1e-9


def test_to_dict_and_plot(fr, tmp_path):
    d = json.loads(json.dumps(fr.to_dict()))
    assert d["parameter"] == "Omega" and d["success"] is True and d["reason"] is None
    assert d["problem"] == "duffing" and d["grid_points"] == 25 and d["harmonics"] == 12
    assert len(d["points"]) == fr.values.size
    rec = d["points"][fr.branch.folds[0]]
    assert set(rec) == {"parameter", "amplitude", "harmonics", "stable", "period", "multipliers"}
    assert rec["period"] == pytest.approx(2 * np.pi / rec["parameter"], rel=1e-13)
    assert len(rec["multipliers"]) == 2 and len(rec["harmonics"]) == 13
    # Liouville: the product of the multipliers of the damped oscillator is exp(-zeta T)
    prod = np.prod([complex(*m) for m in rec["multipliers"]])
    assert abs(prod - np.exp(-ZETA * rec["period"])) < 1e-8
    for key in ("folds", "bifurcations"):
        for b in d[key]:
            assert {"type", "parameter", "value", "period", "amplitude", "multipliers"} <= set(b)
    assert len(d["backbone"]) == fr.backbone.values.size and d["backbone_success"] is True
    path = tmp_path / "fr.png"
    fr.plot(path)
    assert path.stat().st_size > 10000


def test_unfinished_curve_is_not_a_success():
    fr3 = frequency_response(duffing(Omega=0.8), "Omega", 0.8, 2.2, points=4, method=FourierCollocation(points=25),
                             max_points=3)
    assert not fr3.success and "max_points" in fr3.reason
    assert fr3.values.size == 3 and fr3.values[-1] < 2.2


# ----------------------------------------------------------------------------- backbone
@pytest.mark.parametrize("gamma", [0.1, 1.0, -0.1])
def test_elliptic_backbone_frequency_against_quadrature_and_lindstedt(gamma):
    lim = duffing_amplitude_limit(KAPPA, gamma)
    for A in (1e-3, 0.3, 1.0, min(3.0, 0.95 * lim)):
        w = duffing_backbone_frequency(KAPPA, gamma, A)
        assert w == pytest.approx(2 * np.pi / duffing_backbone_period_quadrature(KAPPA, gamma, A), rel=1e-12)
    # small amplitudes: Lindstedt-Poincare, omega = sqrt(k) + 3 g A^2 / (8 sqrt(k)) + O(A^4)
    for A in (1e-2, 3e-2):
        lind = np.sqrt(KAPPA) + 3 * gamma * A ** 2 / (8 * np.sqrt(KAPPA))
        assert abs(duffing_backbone_frequency(KAPPA, gamma, A) - lind) < 0.1 * gamma ** 2 * A ** 4 + 1e-15


def test_backbone_against_elliptic_formula():
    bb = backbone(duffing_backbone(KAPPA, GAMMA, 0.1), 0.1, 3.0, points=8, method=FourierCollocation(points=31))
    assert isinstance(bb, Backbone) and bb.success, bb.reason
    assert bb.values.size >= 5
    exact = duffing_backbone_frequency(KAPPA, GAMMA, bb.values)
    assert np.max(np.abs(bb.frequency - exact)) < 1e-10
    # hardening: the frequency grows with the amplitude
    assert np.all(np.diff(bb.frequency) > 0)
    # the unfolding parameter vanishes on every free oscillation
    assert max(abs(p.params["lam"]) for p in bb.branch.points) < 1e-12
    assert np.max(np.abs(bb.amplitude - bb.values)) < 1e-12  # max |q| = q(0) = A for the free oscillation


def test_softening_backbone_against_elliptic_formula():
    bb = backbone(duffing_backbone(KAPPA, -0.1, 0.2), 0.2, 2.0, points=6, method=FourierCollocation(points=41))
    assert bb.success, bb.reason
    assert np.max(np.abs(bb.frequency - duffing_backbone_frequency(KAPPA, -0.1, bb.values))) < 1e-10
    assert np.all(np.diff(bb.frequency) < 0)


def test_resonance_peak_lies_on_the_backbone(fr):
    bb = fr.backbone
    assert bb.success and bb.amplitude.max() >= fr.amplitude.max()
    Om, amp = fr.peak
    # damping shifts the peak off the backbone by O(zeta^2) (one-harmonic balance: Omega_peak^2
    # = omega_bb^2 - zeta^2 / 2); the curve is sampled coarsely here, hence the margin
    assert abs(Om - bb.frequency_at(amp)) < ZETA ** 2
    # far from the peak the response is far from the backbone (the comparison can fail)
    assert abs(fr.values[0] - bb.frequency_at(fr.amplitude[0])) > 0.15
    # the backbone problem of the forced Duffing is the same oscillator
    assert backbone_of(duffing()).constants == {"kappa": KAPPA, "gamma": GAMMA}


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw,match", [
    (dict(start=-0.5, stop=1.0), "`start`"),
    (dict(start=0.0, stop=1.0), "`start`"),
    (dict(start=0.8, stop=-1.0), "`stop`"),
    (dict(start=0.8, stop=np.inf), "`stop`"),
    (dict(start=0.8, stop=0.8), "`start` and `stop`"),
    (dict(start=0.8, stop=1.2, parameter="zeta"), "`parameter`"),
    (dict(start=0.8, stop=1.2, parameter="P"), "`parameter`"),
    (dict(start=0.8, stop=1.2, points=1), "`points`"),
    (dict(start=0.8, stop=1.2, points=2.5), "`points`"),
    (dict(start=0.8, stop=1.2, stability="none"), "`stability`"),
    (dict(start=0.8, stop=1.2, backbone="duffing"), "`backbone`"),
    (dict(start=0.8, stop=1.2, backbone=duffing()), "`backbone`"),  # no amplitude parameter
    (dict(stop=1.2), "`start`"),
])
def test_frequency_response_rejects_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        frequency_response(duffing(Omega=0.8), **kw)


def test_backbone_rejects_bad_input():
    pr = duffing_backbone(KAPPA, GAMMA, 0.5)
    with pytest.raises(ValueError, match="`start`"):
        backbone(pr, 0.0, 1.0)
    with pytest.raises(ValueError, match="`parameter`"):
        backbone(pr, 0.5, 1.0, parameter="kappa")
    with pytest.raises(ValueError, match="`parameter`"):
        backbone(pr, 0.5, 1.0, parameter="lam")  # an unknown of the problem, not continuable
    with pytest.raises(ValueError, match="`points`"):
        backbone(pr, 0.5, 1.0, points=0)
    with pytest.raises(ValueError, match="`stop`"):
        backbone(duffing_backbone(KAPPA, -0.1, 0.5), 0.5, 3.5)  # beyond the separatrix sqrt(10)
    with pytest.raises(ValueError, match="`kappa`"):
        duffing_backbone(0.0, GAMMA, 0.5)
    with pytest.raises(ValueError, match="`amplitude`"):
        duffing_backbone(KAPPA, -0.1, 4.0)
    with pytest.raises(ValueError, match="`A`"):
        duffing_backbone_frequency(KAPPA, -0.1, 3.2)
    with pytest.raises(ValueError, match="`problem`"):
        backbone_of(duffing_backbone())
