"""hp mesh refinement to a tolerance (``solve(problem, tr, tolerance=...)``, issue 11).

Accuracy against independent answers:

* Bilimoria-Wie from 4, 6 and 8 LGL segments to 1e-8: t_f against the switch-time-shooting
  optimum 3.2430832775 and a DOP853 re-integration of the returned control;
* Van der Pol (smooth): p refinement only, objective of a fixed fine solve;
* cart-pole swing-up (Kelly 2017): four transcriptions give one cost, equal to a fixed
  fine LGR solve;
* double integrator: the switch must be found (the first pass alone is 3.7 % off).

Honesty: an unconverged first solve stays unconverged; bad arguments raise; a refinement pass
that does not converge or comes out worse is rejected and the best converged solution returned
(``spectraltraj.ocp.hp`` imports ``solve`` from ``spectraltraj.ocp.solve`` at call time: the
tests wrap that module attribute).

Numbers in comments were measured on the dev machine (2 shared cores).
"""
import sys

import numpy as np
import pytest

from problems.slew import BILIMORIA_WIE_TF_STAR, bilimoria_wie, eigenaxis_guess
from problems.smooth import cart_pole
from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve

from test_ocp import double_integrator, van_der_pol

SOLVE_MODULE = sys.modules["spectraltraj.ocp.solve"]   # the attribute `spectraltraj.ocp.solve` is the function
HISTORY_KEYS = {"pass", "segments", "degrees", "knots", "free_knots", "objective", "tf", "success", "status",
                "iterations", "error_estimate", "reintegration_error", "accepted", "action", "note"}


def _check_history(sol):
    assert sol.history, "no history"
    for h in sol.history:
        assert HISTORY_KEYS <= set(h), HISTORY_KEYS - set(h)


# ---------------------------------------------------------------------- Bilimoria-Wie
@pytest.mark.parametrize("segments", [4, 6, 8])
def test_bilimoria_wie_to_1e8_from_any_start(segments):
    assert BILIMORIA_WIE_TF_STAR == 3.2430832775
    pr = bilimoria_wie()
    sol = solve(pr, LagrangePS(grid="lgl", nodes=8, segments=segments), guess=eigenaxis_guess(pr),
                tolerance=1e-8)
    assert sol.success and sol.tolerance_met, sol.message
    _check_history(sol)
    # measured -6.1e-11 (4 and 8 segments), -2.9e-10 (6)
    assert abs(sol.tf - BILIMORIA_WIE_TF_STAR) <= 1e-8, sol.tf - BILIMORIA_WIE_TF_STAR
    assert sol.error_estimate <= 1e-8 and sol.reintegration_error <= 1e-8
    # independent confirmation: DOP853 over the whole horizon from the initial state with the
    # returned control, the kinematics as quaternion ODE (not the transcription's)
    v = sol.verify(rtol=1e-12)
    assert v["success"]
    assert v["max_attitude_defect_deg"] < 3e-9, v      # measured 2.5e-10 .. 3.0e-10 deg
    assert v["final_attitude_error_deg"] < 1e-9, v     # measured 3.5e-11 .. 3.7e-11 deg
    assert v["max_defect"] < 1e-10, v                  # angular rates, measured 3e-15 .. 6e-12 (rtol 1e-12)
    assert v["final_state_error"] < 1e-9, v            # final rates, measured 6e-12 .. 1.1e-10


# ---------------------------------------------------------------------- smooth problems
def test_van_der_pol_raises_degrees_never_splits():
    sol = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=2), tolerance=1e-8)
    assert sol.success, sol.message
    _check_history(sol)
    # measured: 2 x 4 -> 2 x 11 -> 2 x 14, actions "raise 2", "objective not settled: raise 2"
    assert len(sol.history) >= 2
    assert all(h["segments"] == 2 for h in sol.history), [h["segments"] for h in sol.history]
    for h in sol.history[1:]:
        assert "raise" in h["action"] and "split" not in h["action"], h["action"]
    assert max(sol.transcription.degrees) > 4
    ref = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=20))
    assert ref.success
    # measured 1.3e-10 (the 4 x 20 reference is itself 1.3e-10 off a 12 x 8 solve)
    assert abs(sol.objective - ref.objective) < 1e-9, sol.objective - ref.objective


def test_cart_pole_every_transcription_same_cost():
    ref = solve(cart_pole(), LagrangePS(grid="lgr", nodes=8, segments=20))
    assert ref.success
    J = {}
    for tr in (LagrangePS(grid="lgl", nodes=8, segments=4), LagrangePS(grid="lgr", nodes=8, segments=4),
               BirkhoffPS(grid="lg", nodes=8, segments=4), BirkhoffPS(grid="lgr", nodes=8, segments=4)):
        sol = solve(cart_pole(), tr, tolerance=1e-8)
        assert sol.success and sol.tolerance_met, (tr, sol.message)
        _check_history(sol)
        # scaling="auto" is decided once, on the first pass (the cart-pole is well scaled at its zero
        # guess; from its own optimum, |u| 15, later passes would otherwise be scaled)
        assert not sol.scaled and not any(h["scaled"] for h in sol.history)
        J[repr(tr)] = sol.objective
    # measured 58.8076675839 (lgl), 58.8076674580 (lgr, both forms), 58.8076674581 (lg);
    # the LGR 8 x 20 reference 58.8076674561: spreads 2.1e-9 and 2.2e-9 relative
    vals = np.array(list(J.values()))
    assert np.ptp(vals) / ref.objective < 1e-8, J
    assert np.max(np.abs(vals - ref.objective)) / ref.objective < 1e-8, (J, ref.objective)


def test_double_integrator_switch_found():
    sol = solve(double_integrator(), LagrangePS(grid="lgl", nodes=8), tolerance=1e-6)
    assert sol.success, sol.message
    _check_history(sol)
    # the first pass alone: t_f = 2.0746 (3.7 % off) with a tiny error estimate (3e-16): only the
    # switch detection can take it further
    first = sol.history[0]
    assert first["tf"] - 2.0 > 0.02, first
    assert any("switch" in h["action"] for h in sol.history[1:]), [h["action"] for h in sol.history]
    assert abs(sol.tf - 2.0) <= 1e-6, sol.tf - 2.0        # measured -4.7e-8
    # the analytic switch at t = 1 is a knot of the returned mesh
    assert np.min(np.abs(sol.knot_times[1:-1] - 1.0)) < 1e-5, sol.knot_times


# ---------------------------------------------------------------------- honesty
def test_unconverged_first_solve_is_not_a_success():
    sol = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=2), tolerance=1e-8,
                ipopt_options={"max_iter": 3})
    assert sol.success is False and sol.tolerance_met is False
    assert sol.status == "Maximum_Iterations_Exceeded"
    assert len(sol.history) == 1 and sol.history[0]["accepted"] is False
    assert "initial solve did not converge" in sol.message, sol.message


@pytest.mark.parametrize("kwargs,name", [(dict(tolerance=0), "tolerance"), (dict(tolerance=1e-14), "tolerance"),
                                         (dict(tolerance=-1), "tolerance"),
                                         (dict(tolerance=1e-6, max_passes=0), "max_passes")])
def test_bad_tolerance_arguments(kwargs, name):
    with pytest.raises(ValueError, match=f"`{name}`"):
        solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4), **kwargs)


def _sabotage(monkeypatch, from_call, until_call=None, problem=None):
    """Wrap the ``solve`` hp uses: calls from_call .. until_call (1-based) get ``max_iter = 1``
    (unconverged), or solve ``problem`` instead when given."""
    orig = SOLVE_MODULE.solve
    calls = []

    def wrapper(pr, tr, **kw):
        calls.append(tr)
        k = len(calls)
        if k >= from_call and (until_call is None or k <= until_call):
            if problem is not None:
                pr = problem
            else:
                kw = dict(kw, ipopt_options=dict(kw.get("ipopt_options") or {}, max_iter=1))
        return orig(pr, tr, **kw)
    monkeypatch.setattr(SOLVE_MODULE, "solve", wrapper)
    return calls


def test_unconverged_refinement_pass_is_rejected_and_the_best_kept(monkeypatch):
    calls = _sabotage(monkeypatch, from_call=2, until_call=2)
    sol = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=2), tolerance=1e-8)
    monkeypatch.undo()
    _check_history(sol)
    h = sol.history
    assert len(calls) == len(h)
    assert h[0]["accepted"] and h[0]["success"]
    # pass 2 (2 x 11, measured Maximum_Iterations_Exceeded) is rejected, an h split follows
    assert h[1]["success"] is False and h[1]["accepted"] is False
    assert "not converged" in h[1]["note"], h[1]["note"]
    assert "after rejection" in h[2]["action"], h[2]["action"]
    # the returned solution is a converged, accepted one, and no worse than the input
    assert sol.status == "Solve_Succeeded"
    best = [e for e in h if e["accepted"]]
    assert sol.objective == best[-1]["objective"]
    assert sol.objective <= h[0]["objective"] + h[0]["error_estimate"] * (1 + abs(h[0]["objective"]))
    # measured: it still reaches the tolerance on 4 segments, J = 1.047806908220272
    assert sol.success, sol.message
    assert abs(sol.objective - 1.047806908220272) < 1e-9


def test_every_refinement_unconverged_returns_the_input(monkeypatch):
    _sabotage(monkeypatch, from_call=2)
    sol = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=2), tolerance=1e-8)
    monkeypatch.undo()
    h = sol.history
    # measured: passes 2 and 3 unconverged, "two refinements in a row were rejected"
    assert [e["accepted"] for e in h] == [True, False, False]
    assert sol.success is False and sol.tolerance_met is False
    assert "rejected" in sol.message, sol.message
    # the returned solution is the first pass itself (converged, 2 x 4), not a rejected one
    assert sol.objective == h[0]["objective"] and list(sol.transcription.degrees) == [4, 4]
    assert sol.status == "Solve_Succeeded"
    assert sol.error_estimate == h[0]["error_estimate"]


def test_worse_refinement_pass_is_rejected(monkeypatch):
    _sabotage(monkeypatch, from_call=2, problem=van_der_pol(extra_cost=0.05))
    sol = solve(van_der_pol(), LagrangePS(grid="lgl", nodes=4, segments=2), tolerance=1e-8)
    monkeypatch.undo()
    h = sol.history
    # measured: passes 2 and 3 converge at J = 1.14781 (0.1 above the input 1.04783, whose
    # error estimate is 5.9e-5): both rejected as worse
    assert [e["success"] for e in h] == [True, True, True]
    assert [e["accepted"] for e in h] == [True, False, False]
    assert all("worse than the best" in e["note"] for e in h[1:])
    assert sol.objective == h[0]["objective"] < min(e["objective"] for e in h[1:])
    assert sol.success is False and "rejected" in sol.message


# ---------------------------------------------------------------------- switch detection
def test_bang_switches_finds_arc_junctions_not_zero_crossings():
    """On a bang-interior-bang control the junctions of the interior arc are the points that need
    knots; a mid-range sign change is not (the arc's control a ~ 0 changes sign many times)."""
    from spectraltraj.ocp import Problem
    from spectraltraj.ocp.hp import bang_switches
    ocp = Problem("speed-limited")
    x = ocp.state("x", 1)
    v = ocp.state("v", 1)
    a = ocp.control("a", 1, lower=-1, upper=1)
    ocp.set_time(tf=None, tf_bounds=(0.1, 10.0), tf_guess=3.0)
    ocp.dynamics(x, v)
    ocp.dynamics(v, a)
    ocp.boundary(x, initial=0.0, final=1.0)
    ocp.boundary(v, initial=0.0, final=0.0)
    ocp.path_constraint(v, upper=0.5)
    ocp.minimize_mayer(ocp.tf)
    sol = solve(ocp, LagrangePS(grid="lgl", nodes=12, segments=4))
    assert sol.success, sol.status
    assert abs(sol.tf - 2.5) < 0.01                      # measured 2.50209 (coarse)
    junctions = bang_switches(sol, [0])
    # analytic junctions 0.5 and 2.0; measured 0.441, 2.061 (within the node spacing there)
    assert junctions.shape == (2,) and np.all(np.abs(junctions - [0.5, 2.0]) < 0.1), junctions
    assert len(sol.switching_times()) > 2                # measured 11 mid-range sign changes


def test_bang_switches_equal_sign_changes_on_pure_bang_bang():
    """Bilimoria-Wie (every torque bang-bang): the saturated-run switches are the sign changes."""
    from spectraltraj.ocp.hp import bang_components, bang_switches
    pr = bilimoria_wie()
    sol = solve(pr, LagrangePS(grid="lgl", nodes=8, segments=4), guess=eigenaxis_guess(pr))
    assert sol.success
    comps = bang_components(sol)
    assert comps == [0, 1, 2]
    new, old = bang_switches(sol, comps), sol.switching_times(component=comps)
    assert new.shape == old.shape == (5,) and np.max(np.abs(new - old)) < 1e-12, (new, old)
