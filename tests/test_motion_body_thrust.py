"""``body-thrust`` (issue 10): pure minimum time, every motion representation against an independent t_f.

m = 1, J = I, body-axis force box |f_i| <= 1, torque box |tau_i| <= 1, rest to rest from r = 0,
R = I to r = (10, 0, 0), R = I; minimise t_f (no regularisation: ``effort = 0``).

**Independent reference.**  Restricted to rotations about the body axis (0, 1, 1) the problem has
6 states and a known structure (bang arcs of f_1, g = f_2 = -f_3 and u = tau_2 = tau_3, then an
order-2 singular arc theta = const entered by chattering);
:func:`problems.motion.body_thrust_planar_optimum` solves it by control-vector parametrisation with
exact quadrature -- no collocation: t_f,planar = 5.326052964635, converged in the number of free
pieces to 1e-12.  The planar collocation (:func:`_planar`, LGL on the reference's junction knots)
reproduces it to 1e-9.

**The 3-D NLPs undercut it.**  Warm started from the planar optimum on its knots, the full
problem leaves the plane at the nodes (roll torque tau_1 free: singular) and ends 1.65e-6 below
t_f,planar, but its interpolated torques leave the box between the nodes (up to 1.14): re-integrated
with clipped controls it misses the target by 4.8e-3.  So the planar optimum (an admissible 3-D
trajectory, t_f* <= t_f,planar) is the reference, and the NLPs' undercut is their discretisation
error.  The 1e-5 requirement is on t_f: every representation below is within 1e-5 of t_f,planar
(measured 1.50e-6 to 2.62e-6 below) and within 1e-6 of the baseline (velocity -9.7e-7, the others
<= 1.5e-7).

Pipeline: reference -> knots at its 9 arc junctions (fractions of t_f) -> quaternion + position,
LGL N = 6 then 10 on those 10 segments (the planar optimum as guess) -> every representation with
:func:`~spectraltraj.ocp.solve_on_mesh` from that baseline, small initial barrier (a warm start:
the default barrier leaves the basin -- measured: dualquat ``Restoration_Failed``, matrix another
local optimum 5.3553).
"""
import math

import casadi as ca
import numpy as np
import pytest

from problems.motion import body_thrust_planar_optimum, build
from spectraltraj.ocp import LagrangePS, MOTIONS, Problem, align_knots, solve, solve_on_mesh
from spectraltraj.ocp.solve import WARM_START_OPTIONS

BASE = "quaternion+position"
#: IPOPT options of the transfers (as scripts/bench_motion.py's PURE_TRANSFER_OPTIONS): a warm start
#: (see the module docstring) and IPOPT's default tol 1e-8 (dualquat's redundant initial-pose rows keep
#: its dual infeasibility at ~2e-3 at the library's 1e-10: iteration limit, t_f within 7e-8 of the
#: baseline)
WARM = dict(WARM_START_OPTIONS, tol=1e-8)
#: segment degree per representation (default 10; the velocity scheme at 10 is not measured here)
NODES = {"velocity": 14}
#: representations solved here: the whole table (all of ``MOTIONS``, 2.3 min) is in docs/benchmarks.md
#: ("body-thrust", ``scripts/bench_motion.py --aligned body-thrust``): matrix, vector and geodesic there
#: at +7.1e-8, +5.6e-8, +3.1e-8 from the baseline (-1.58e-6, -1.60e-6, -1.62e-6 from t_f,planar), 17-20 s
#: each
TESTED = [BASE, "dualquat", "quaternion-metric", "velocity"]
assert set(TESTED) <= set(MOTIONS)


@pytest.fixture(scope="module")
def reference():
    return body_thrust_planar_optimum()


@pytest.fixture(scope="module")
def baseline(reference):
    """quaternion + position, LGL 6 then 10 on the reference's 10 segments, from the planar optimum
    (measured: N = 6 145 iterations, t_f 5.3262097; N = 10 754 iterations, 35 s)."""
    case = build("body-thrust")
    sol = reference["guess"]
    for N in (6, 10):
        sol = solve(case.problem, LagrangePS(grid="lgl", nodes=N, segments=10, knots=list(reference["knots"]),
                                             velocity_steps=2),
                    guess=sol, ipopt_options={"bound_relax_factor": 0.0, "max_iter": 3000})
        assert sol.success, (N, sol.status)
    return case, sol


def _planar(effort):
    """The body-thrust problem (effort ``effort``) restricted to rotations about the body axis
    a = (0, 1, 1)/sqrt 2: tau = (0, u, u), f = (f_1, g, -g), R = rot(a, theta).  With b = a x e_x
    the thrust R f = (f_1 cos theta - sqrt 2 g sin theta) e_x + (f_1 sin theta + sqrt 2 g cos theta) b,
    theta'' = sqrt 2 u; effort e (f_1^2 + 2 g^2 + 2 u^2).  States (x, y, v_x, v_y, theta, s)."""
    ocp = Problem("body-thrust-planar")
    X = ocp.state("X", 6)
    f1 = ocp.control("f1", 1, lower=-1.0, upper=1.0)
    g = ocp.control("g", 1, lower=-1.0, upper=1.0)
    u = ocp.control("u", 1, lower=-1.0, upper=1.0)
    th, s2 = X[4], math.sqrt(2.0)
    ocp.dynamics(X, ca.vertcat(X[2], X[3], f1 * ca.cos(th) - s2 * g * ca.sin(th),
                               f1 * ca.sin(th) + s2 * g * ca.cos(th), s2 * X[5], u))
    ocp.boundary(X, initial=np.zeros(6), final=np.array([10.0, 0, 0, 0, 0, 0]))
    ocp.set_time(tf=None, tf_bounds=(0.5, 60.0), tf_guess=5.3)
    ocp.minimize_mayer(ocp.tf)
    ocp.minimize_lagrange(effort * (f1 ** 2 + 2 * g ** 2 + 2 * u ** 2))
    return ocp


def test_planar_reference(reference):
    """The control-vector parametrisation converges in its number of pieces (measured: 16 vs 8
    pieces 1.1e-12 relative), its controls re-integrate onto the target (measured 3e-14), and the
    planar problem transcribed by LGL collocation on the reference's junction knots reaches the same
    t_f (measured: N = 12 +8.4e-10, N = 14 +8.4e-10, N = 20 +1.1e-9; N = 8 +4.1e-7; N = 10 from this
    guess lands in another local optimum, +1e-2)."""
    tf = reference["tf"]
    coarse = body_thrust_planar_optimum(pieces=8)
    assert abs(coarse["tf"] - tf) / tf < 1e-11, coarse["tf"] - tf
    assert reference["final_error"] < 1e-12, reference["final_error"]
    g = dict(reference["planar"], tf=tf)
    sol = solve(_planar(0.0), LagrangePS(grid="lgl", nodes=12, segments=10, knots=list(reference["knots"])),
                guess=g, ipopt_options={"bound_relax_factor": 0.0})
    assert sol.success, sol.status
    assert abs(sol.tf - tf) / tf < 1e-8, (sol.tf - tf) / tf


def test_baseline_undercut_is_control_overshoot(baseline, reference):
    """The 3-D baseline is below t_f,planar by its roll freedom between the nodes, not by a shorter
    admissible manoeuvre (measured: t_f 5.3260441713, -1.65e-6 relative; max |tau_1| = 1 and max
    |tau_2 - tau_3| = 2 at the nodes; interpolated controls up to 1.1417 on 20001 points; final
    position error re-integrated with the interpolated controls 9.1e-11, with clipped controls
    4.8e-3, attitude 3.3e-9 / 0.16 deg)."""
    case, sol = baseline
    rel = (sol.tf - reference["tf"]) / reference["tf"]
    assert -1.8e-6 < rel < -1.5e-6, rel
    U = np.asarray(sol.u)
    assert np.max(np.abs(U[:, 3])) > 0.99 and np.max(np.abs(U[:, 4] - U[:, 5])) > 1.0
    dense = np.asarray(sol(np.linspace(0.0, sol.tf, 20001))["u"])
    assert np.max(np.abs(dense)) > 1.1, np.max(np.abs(dense))
    v, vc = sol.verify(), sol.verify(clip_controls=True)
    assert v["final_position_error"] < 1e-9 * case.length_scale, v["final_position_error"]
    assert vc["final_position_error"] > 1e-3, vc["final_position_error"]


@pytest.mark.slow
@pytest.mark.parametrize("motion", TESTED)
def test_body_thrust_every_motion_agrees(baseline, reference, motion):
    """Each representation solves its own pure minimum-time NLP on the baseline's mesh (from the
    baseline): t_f within 1e-5 of t_f,planar and within 3e-7 of the baseline (the velocity scheme,
    at another degree: 2e-6) (measured, relative to t_f,planar / to the baseline:
    quaternion+position -1.65e-6 / 0, dualquat -1.50e-6 / +1.5e-7 (167 iterations),
    quaternion-metric -1.58e-6 / +6.8e-8 (33), velocity at N = 14 -2.62e-6 / -9.7e-7 (31)),
    re-integrated final position error < 1e-4 * 10 and attitude error < 1e-3 deg (measured:
    position 9e-11 to 2.5e-7 (velocity), attitude 3e-9 to 1.7e-6 deg (velocity))."""
    case, base = baseline
    tf = reference["tf"]
    if motion == BASE:
        sol = base                              # the baseline itself: only its re-integration is checked
    else:
        kw = {"nodes": NODES[motion]} if motion in NODES else {}
        sol = solve_on_mesh(case.problem, base, motion=motion, ipopt_options=WARM, **kw)
        assert sol.success, sol.status
        assert sol.iterations > 0 and sol.transcription.motion == motion   # its own NLP, not the baseline
        assert abs(sol.tf - base.tf) / tf < (2e-6 if motion == "velocity" else 3e-7), (sol.tf - base.tf) / tf
    assert abs(sol.tf - tf) / tf < 1e-5, (sol.tf - tf) / tf
    v = sol.verify()
    assert v["final_position_error"] < 1e-4 * case.length_scale, v["final_position_error"]
    assert v["final_attitude_error_deg"] < 1e-3, v["final_attitude_error_deg"]


def test_effort_and_mesh_helpers_refuse_bad_input():
    """``effort`` and the planar reference's arguments are validated; the mesh helpers refuse an unconverged source (never turned into a
    success) and a non-pseudo-spectral one."""
    with pytest.raises(ValueError, match="`effort` must be in \\[0, 0.1\\]"):
        build("body-thrust", effort=0.5)
    for kw, match in ((dict(pieces=0), "Expected `pieces` to be an int >= 1, got 0"),
                      (dict(samples=1.5), "Expected `samples` to be an int >= 2, got 1.5"),
                      (dict(distance=-1.0), "distance")):
        with pytest.raises(ValueError, match=match):
            body_thrust_planar_optimum(**kw)
    case = build("body-thrust", effort=1e-3)
    bad = solve(case.problem, LagrangePS(grid="lgl", nodes=6, segments=2), guess=case.guess,
                ipopt_options={"max_iter": 2})
    assert not bad.success
    with pytest.raises(ValueError, match="`source` did not converge"):
        solve_on_mesh(case.problem, bad, motion="dualquat")
    with pytest.raises(ValueError, match="`solution` did not converge"):
        align_knots(case.problem, bad)
    from spectraltraj.ocp.refine import _mesh_transcription
    from spectraltraj.ocp.transcription import Trapezoidal
    with pytest.raises(ValueError, match="Expected a pseudo-spectral"):
        _mesh_transcription(Trapezoidal(intervals=10))


def test_align_knots_argument_errors():
    """Every argument error names the argument (a converged source, so the checks are reached)."""
    case = build("decoupled", distance=4.0, effort=1e-3)
    sol = solve(case.problem, LagrangePS(grid="lgl", nodes=6, segments=2), guess=case.guess)
    assert sol.success
    for kw, match in ((dict(atol="x"), "Expected `atol` to be a number, got 'x'"),
                      (dict(atol=0.0), "Expected `atol` in \\(0, 0.5\\), got 0.0"),
                      (dict(margin=-0.1), "Expected `margin` in \\[0, 0.5\\), got -0.1"),
                      (dict(knots=[0.5]), "`knots` is set by align_knots"),
                      (dict(free_knots=True), "`free_knots` is set by align_knots")):
        with pytest.raises(ValueError, match=match):
            align_knots(case.problem, sol, **kw)
