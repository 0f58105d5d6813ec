"""Switch detection (`Solution.switching_times`) and knots-at-switches refinement (`refine_switches`)."""
from types import SimpleNamespace

import numpy as np
import pytest

from problems.slew import BILIMORIA_WIE_TF_STAR as TF_STAR   # 3.2430832775, switch-time shooting
from spectraltraj.ocp import BirkhoffPS, LagrangePS, Solution, refine_switches, solve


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


_COARSE, _REFINED = {}, {}


def _bw_coarse(segments):
    """Bilimoria-Wie, the slew CLI's coarse solve (Birkhoff CGL, degree 12) on ``segments`` segments."""
    from problems.slew import bilimoria_wie, eigenaxis_guess

    if segments not in _COARSE:
        pr = bilimoria_wie()
        _COARSE[segments] = (pr, solve(pr, BirkhoffPS(grid="cgl", nodes=12, segments=segments),
                                       guess=eigenaxis_guess(pr)))
    return _COARSE[segments]


def _bw_refined(segments):
    if segments not in _REFINED:
        pr, coarse = _bw_coarse(segments)
        _REFINED[segments] = refine_switches(pr, coarse, transcription="birkhoff", grid="cgl", nodes=12)
    return _REFINED[segments]


def _assert_monotone(sol):
    """The kept solves form a chain that never gets worse in the order (verified, objective)."""
    log = sol.history
    assert len(log) == len(sol.refine_solutions) and log[0]["stage"] == "input" and log[0]["kept"]
    assert sum(e["best"] for e in log) == 1
    best = next(e for e in log if e["best"])
    assert sol.objective == best["objective"] and sol.success
    chain = [e for e in log if e["kept"]]
    assert chain[-1] is best
    for a, b in zip(chain[:-1], chain[1:]):
        assert b["success"]
        if a["verified"] == b["verified"]:
            assert b["objective"] <= a["objective"] + 1e-9 * max(1.0, abs(a["objective"]))
        else:
            assert b["verified"] and not a["verified"]   # a verified solve replaces an unverified one
    for e in log[1:]:
        assert e["reason"].startswith("kept: " if e["kept"] else "rejected: ")
        if not e["success"]:
            assert not e["kept"] and "not converged" in e["reason"]


@pytest.mark.parametrize("segments", [4, 6, 8])
def test_refine_switches_bilimoria_wie_reaches_the_optimum_from_every_coarse_grid(segments):
    """issue 11: from 6 and 8 coarse segments the refinement used to end 1e-4 / 1.3e-4 above t_f* (free knots
    0.013-0.016 s off two switches), worse than the 8-segment coarse solve itself."""
    pr, coarse = _bw_coarse(segments)
    assert coarse.success, coarse.status
    sol = _bw_refined(segments)
    assert sol.success, sol.status
    # measured |t_f - t_f*| 2.6e-11 (unscaled NLP) / 1.0e-10 (scaled), from 4, 6 and 8 segments alike
    assert abs(sol.tf - TF_STAR) <= 1e-8, sol.tf - TF_STAR
    # the 5 torque switches on the 5 knots, confirmed by re-integrating the interpolated torques
    assert sol.transcription.segments == 6 and sol.transcription.free_knots
    np.testing.assert_allclose(sol.switching_times(), sol.knot_times[1:-1], atol=1e-9)
    v = sol.verify()
    assert v["max_defect"] < 1e-8 and v["max_attitude_defect_deg"] < 1e-6 and v["final_attitude_error_deg"] < 1e-6
    _assert_monotone(sol)
    best = next(e for e in sol.history if e["best"])
    assert best["stage"] == "free knots" and best["switch_knot_distance"] < 1e-9 and best["verified"]
    # the coarse solve with switches inside segments does not re-integrate: its t_f is no achievable time
    # (on 8 segments it is 3.1e-5 *below* t_f*)
    assert sol.history[0]["verified"] is False and sol.history[0]["reintegration_defect"] > 1e-5
    if segments == 8:
        assert coarse.tf < TF_STAR - 2e-5


def test_refine_switches_bilimoria_wie_pontryagin():
    """Independent check of the refined solution: u_i = -sign(sigma_i), sigma = J^-T lambda_w from the costate
    estimates, and each knot a zero crossing of the switching function of the component switching there."""
    from problems import slew

    pr, _ = _bw_coarse(4)
    sol = _bw_refined(4)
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


def test_refine_switches_never_returns_a_worse_objective():
    """Objectives only (``verify_tol=None``): the 8-segment coarse t_f 3.2430522 lies below every refined solve
    (its switches sit inside segments), so every candidate is rejected and the input comes back unchanged."""
    pr, coarse = _bw_coarse(8)
    sol = refine_switches(pr, coarse, transcription="birkhoff", grid="cgl", nodes=12, verify_tol=None, rounds=1)
    assert sol is not coarse and sol.tf == coarse.tf and sol.objective == coarse.objective
    assert sol.success and sol.transcription.segments == 8
    log = sol.history
    assert [e["stage"] for e in log] == ["input", "fixed knots", "free knots"]
    assert log[0]["best"] and not any(e["kept"] for e in log[1:])
    for e in log[1:]:   # measured: +7.05e-5 (fixed knots) and +3.11e-5 (free knots, = t_f*) above the input
        assert e["success"] and e["objective_change"] > 2e-5 and e["reason"].startswith("rejected: objective +")
    assert abs(log[2]["tf"] - TF_STAR) < 1e-8
    assert not hasattr(coarse, "refine_solutions")   # the input object is left alone
    _assert_monotone(sol)


def test_refine_switches_rejects_unconverged_candidates():
    pr, coarse = _bw_coarse(4)
    sol = refine_switches(pr, coarse, transcription="birkhoff", grid="cgl", nodes=12, rounds=1,
                          ipopt_options={"max_iter": 3})
    assert sol.success and sol.tf == coarse.tf and sol.transcription.segments == 4
    assert [e["success"] for e in sol.history] == [True, False]   # no free-knot solve from a failed one
    assert sol.history[1]["reason"] == "rejected: not converged (IPOPT Maximum_Iterations_Exceeded)"
    assert sol.refine_stop == "pass 1: no solve converged"


def test_refine_switches_refuses_an_unconverged_input():
    """issue 11: the Betts slew from the bare eigenaxis guess does not converge (stuck near the eigenaxis saddle,
    t_f 34.31 instead of 28.63); refining it used to return success=True at the eigenaxis time."""
    from problems.slew import eigenaxis_guess, rest_to_rest

    pr = rest_to_rest(inertia=(5621, 4547, 2364), axis=(1, 0, 0), angle=np.deg2rad(150), umax=50)
    coarse = solve(pr, LagrangePS(grid="lgl", nodes=12, segments=4), guess=eigenaxis_guess(pr, perturbation=0.0),
                   ipopt_options={"max_iter": 60})
    assert not coarse.success
    with pytest.raises(ValueError, match=r"`coarse` did not converge \(IPOPT status 'Maximum_Iterations_Exceeded'\)"):
        refine_switches(pr, coarse, grid="lgl", nodes=12)


def test_refine_switches_bad_arguments():
    pr, coarse = _bw_coarse(4)
    for kw, match in [(dict(transcription="euler"), "`transcription`"), (dict(margin=0.5), "`margin`"),
                      (dict(rounds=0), "`rounds`"), (dict(objective_rtol=-1.0), "`objective_rtol`"),
                      (dict(verify_tol=0.0), "`verify_tol`"), (dict(max_segments=0), "`max_segments`")]:
        with pytest.raises(ValueError, match=match):
            refine_switches(pr, coarse, **kw)


def test_refine_helpers_keep_the_input_solves_scaling_decision():
    # scaling="auto" in the mesh helpers is the decision of the solve they start from (Bilimoria-Wie:
    # well scaled, unscaled); an explicit value is passed through; a bad one is an error naming it
    from spectraltraj.ocp import align_knots, solve_on_mesh
    pr, coarse = _bw_coarse(4)
    assert coarse.scaled is False
    same = solve_on_mesh(pr, coarse)
    assert same.success and same.scaled is False
    forced = solve_on_mesh(pr, coarse, scaling=True)
    assert forced.success and forced.scaled is True
    assert abs(forced.tf - same.tf) < 1e-7 * same.tf             # one NLP, scaled or not
    for call in (lambda: solve_on_mesh(pr, coarse, scaling="yes"), lambda: align_knots(pr, coarse, scaling="yes"),
                 lambda: refine_switches(pr, coarse, scaling="yes")):
        with pytest.raises(ValueError, match="`scaling`"):
            call()


@pytest.mark.parametrize("cls", [LagrangePS, BirkhoffPS])
def test_mesh_transcription_keeps_every_setting(cls):
    """solve_on_mesh / align_knots rebuild the source's transcription with other settings: the
    extra path-constraint points, the velocity scheme's steps and integrator and the grid survive
    (path_points was dropped before: a transfer from a `path_points = 4` solve imposed the line of
    sight at the nodes only)."""
    from spectraltraj.ocp.refine import _mesh_transcription

    tr = cls(grid="lgl", nodes=10, segments=3, path_points=4, velocity_steps=3, velocity_integrator="gauss")
    for new in (_mesh_transcription(tr, motion="dualquat"), _mesh_transcription(tr, knots=[0.4], nodes=8)):
        assert type(new) is cls and new.grid == tr.grid
        assert new.path_points == 4 and new.velocity_steps == 3 and new.velocity_integrator == "gauss"
    assert _mesh_transcription(tr, path_points=0).path_points == 0
    assert _mesh_transcription(tr, motion="dualquat").motion == "dualquat"
    assert list(_mesh_transcription(tr, knots=[0.4], nodes=8).degrees) == [8, 8]
