"""Switch detection (`Solution.switching_times`) and knots-at-switches refinement (`refine_switches`)."""
from types import SimpleNamespace

import numpy as np
import pytest

from spectraltraj.ocp import BirkhoffPS, Solution, refine_switches, solve

# accurate Bilimoria-Wie optimum: scripts/bench_slew.py (knots at the switches, N = 8..16, re-integration
# defect ~1e-9; Hermite-Simpson K = 1024 agrees to 4.5e-7)
TF_STAR = 3.2430832650


def _synthetic(lower, upper, knots, us_of_segment, N=6):
    """A Solution carrying only what `switching_times` reads: CGL node times per segment and node controls."""
    sig = 0.5 * (1.0 - np.cos(np.pi * np.arange(N + 1) / N))           # CGL on [0, 1], increasing
    seg_t = np.array([a + (b - a) * sig for a, b in zip(knots[:-1], knots[1:])])
    sol = object.__new__(Solution)
    sol.problem = SimpleNamespace(u_lower=np.asarray(lower, float), u_upper=np.asarray(upper, float))
    sol._tp = SimpleNamespace(nu=len(lower), S=len(knots) - 1)
    sol._seg_t = seg_t
    sol.knot_times = np.asarray(knots, float)
    sol.tf = float(knots[-1])
    sol._Us = np.stack([us_of_segment(s, seg_t[s]) for s in range(len(knots) - 1)])  # (S, N + 1, nu)
    return sol


def _close_pair_solution():
    # segments [0,1], [1,2], [2,3]; CGL N = 6 nodes of segment 1: 1, 1.067, 1.25, 1.5, 1.75, 1.933, 2
    v = -1.0 / 24.0   # linear interpolation through (1.25, 1) - (1.5, v) - (1.75, 1): zeros at 1.49 and 1.51

    def us(s, t):
        u = np.zeros((t.size, 3))
        # component 0 in [-1, 1]: +1 on segment 0; on segment 1 -1 at 1 and 1.067, then +1 except v at 1.5
        u[:, 0] = 1.0
        if s == 1:
            u[0:2, 0] = -1.0
            u[3, 0] = v
        # component 1 in [0, 2] (middle 1): 2, 0, 2 on the segments -> switches exactly at the knots 1 and 2
        u[:, 1] = 0.0 if s == 1 else 2.0
        # component 2 is unbounded: its sign changes never count
        u[:, 2] = np.sin(7.0 * t)
        return u

    return _synthetic([-1.0, 0.0, -np.inf], [1.0, 2.0, np.inf], [0.0, 1.0, 2.0, 3.0], us)


def test_switching_times_at_knots_and_close_pair():
    sol = _close_pair_solution()
    # component 0: +1 | -1 (knot 1) ... node 1.067 is -1, node 1.25 is +1: switch by interpolation at
    # 1.067 + (1.25 - 1.067) / 2; then the close pair 1.49 / 1.51
    t1 = sol._seg_t[1]
    mid = 0.5 * (t1[1] + t1[2])
    np.testing.assert_allclose(sol.switching_times(component=0), [1.0, mid, 1.49, 1.51], atol=1e-12)
    # component 1 (bounds [0, 2]): both switches sit exactly on knots (invisible inside segments)
    np.testing.assert_allclose(sol.switching_times(component=1), [1.0, 2.0], atol=1e-12)
    # all components: the simultaneous switches at t = 1 merge, the close pair 0.02 apart survives
    np.testing.assert_allclose(sol.switching_times(), [1.0, mid, 1.49, 1.51, 2.0], atol=1e-12)
    # an explicit gap larger than the pair spacing fuses it (mean 1.50)
    np.testing.assert_allclose(sol.switching_times(component=0, min_gap=0.05), [1.0, mid, 1.50], atol=1e-12)
    assert sol.switching_times(component=2).size == 0
    with pytest.raises(ValueError, match="component"):
        sol.switching_times(component=3)


def test_switching_times_collapses_one_node_ringing_at_a_knot():
    # the coarse Bilimoria-Wie pattern: +1 ... +1, -1 | +1, -1 ... -1 (the two nodes at the knot t = 1
    # have flipped signs): one switch, at the knot, not three
    def us(s, t):
        u = np.where(np.full(t.size, s == 0), 1.0, -1.0)
        u[-1 if s == 0 else 0] *= -1.0
        return u[:, None]

    sol = _synthetic([-1.0], [1.0], [0.0, 1.0, 2.0], us)
    np.testing.assert_allclose(sol.switching_times(), [1.0], atol=1e-12)
    raw = sol.switching_times(drop_blips=False)
    assert raw.size == 3 and raw[1] == 1.0 and raw[0] < 1.0 < raw[2]


def test_refine_switches_bilimoria_wie_reaches_accurate_optimum():
    from problems import slew
    from problems.slew import bilimoria_wie, eigenaxis_guess

    pr = bilimoria_wie()
    # the slew CLI's default coarse solve
    coarse = solve(pr, BirkhoffPS(grid="cgl", nodes=12, segments=4), guess=eigenaxis_guess(pr))
    assert coarse.success, coarse.status
    assert coarse.switching_times().size == 5
    sol = refine_switches(pr, coarse, transcription="birkhoff", grid="cgl", nodes=12)
    assert sol.success, sol.status
    assert abs(sol.tf - TF_STAR) <= 1e-6, sol.tf
    # every switch sits on a knot: 5 torque switches, 6 segments
    sw = sol.switching_times()
    assert sw.size == 5 and sol.transcription.segments == 6
    np.testing.assert_allclose(sw, sol.knot_times[1:-1], atol=1e-9)
    # the first pass (5 knots) stops in a local optimum with switches left inside segments; the second
    # pass moves the knots onto them
    first_free = sol.history[2]
    assert first_free.tf - TF_STAR > 1e-5
    assert sol.verify()["max_defect"] < 1e-7
    # independent check (Pontryagin): u_i = -sign(sigma_i) with sigma = J^-T lambda_w from the costate
    # estimates, and each knot is a zero crossing of the switching function of the component switching there
    sig = slew.switching_functions(pr, sol.costates[:, pr.state_slice("w")])
    sat = (np.abs(sol.u) > 0.999) & (np.abs(sig) > 0.05 * np.abs(sig).max(axis=0))
    assert sat.mean() > 0.7   # measured 0.75: |sigma| is small near the five switches
    np.testing.assert_array_equal(np.sign(sol.u[sat]), -np.sign(sig[sat]))
    S, n = sol.transcription.segments, sol.t.size // sol.transcription.segments
    for s in range(S - 1):
        left, right = s * n + n - 1, (s + 1) * n
        i = int(np.argmax(np.abs(sol.u[right] - sol.u[left])))       # the component that switches here
        assert abs(sol.u[right, i] - sol.u[left, i]) > 1.9
        # sigma_i changes sign within one node on either side of the knot
        assert np.sign(sig[left - 1, i]) == -np.sign(sig[right + 1, i])
