"""``body-thrust`` (issue 10): every motion representation agrees on t_f, and re-integrates.

m = 1, J = I, body-axis force box |f_i| <= 1, torque box |tau_i| <= 1, rest to rest from r = 0,
R = I to r = (10, 0, 0), R = I.  The pure minimum-time problem has singular arcs (the roll torque
is free: its switching function vanishes on the whole horizon, and the NLP optimum is not
isolated), so the problem is solved with the small effort term of the builder,
``effort = 1e-3``: J = t_f + 1e-3 int (f'f + tau'tau) dt, which makes the controls unique.
That term is *not* negligible for t_f (measured with the same pipeline: t_f = 5.32742 at
effort 2e-3, 5.3266290 at 1e-3, ~5.32626 at 5e-4 (that solve stopped at 500 iterations)), so
what is compared here is the t_f of the regularised problem, on which all representations must
agree; the pure minimum time is at most that (see docs/benchmarks.md).

Pipeline (one baseline, then every representation on its own NLP):

1. quaternion + position, LGL N = 10 on 2 -> 4 -> 8 uniform segments (each warm started);
2. :func:`~spectraltraj.ocp.align_knots`: fixed knots on the 7 switches / arc junctions of the
   bounded controls (:func:`~spectraltraj.ocp.hp.bang_switches`), moved until they stop moving
   (2 rounds, measured);
3. :func:`~spectraltraj.ocp.solve_on_mesh`: every representation of ``MOTIONS`` on that mesh,
   warm started from the baseline.

Independent checks: the time-reversal symmetry of the switch times (not imposed), the planar
structure of the optimum (rotation about the body axis (0, 1, 1): tau_1 = 0, tau_2 = tau_3,
f_3 = -f_2; not imposed), and the same regularised problem written in the plane of that
rotation with a scalar rotation angle -- no attitude representation at all -- solved on the
same knots.
"""
import math

import casadi as ca
import numpy as np
import pytest

from problems.motion import build
from spectraltraj.ocp import LagrangePS, MOTIONS, Problem, align_knots, solve, solve_on_mesh

EFFORT = 1e-3
BASE = "quaternion+position"
#: segment degree per representation (default 10).  Measured t_f relative to the baseline at N = 10
#: on the aligned mesh: dualquat -2.5e-6, matrix +3.8e-6, quaternion-metric +4.1e-6, vector
#: +5.4e-6, geodesic +4.1e-6, velocity -1.14e-5 (also with 4 RK4 steps; not the RK4 error) -- N = 14
#: for it (-3.8e-6).
NODES = {"velocity": 14}


@pytest.fixture(scope="module")
def baseline():
    case = build("body-thrust", effort=EFFORT)
    sol = None
    for S in (2, 4, 8):
        sol = solve(case.problem, LagrangePS(grid="lgl", nodes=10, segments=S, velocity_steps=2),
                    guess=case.guess if sol is None else sol, ipopt_options={"max_iter": 500})
        assert sol.success, (S, sol.status)
    # the first fixed-knot solve needs more than 500 iterations after rounding-level changes of the
    # derivative assembly (measured: 500 -> Maximum_Iterations_Exceeded; 2000 -> aligned in 2 rounds,
    # t_f 5.326628992794)
    al = align_knots(case.problem, sol, nodes=10, atol=1e-5, ipopt_options={"max_iter": 2000})
    assert al.success and al.knots_aligned, al.align_stop
    return case, al


def test_aligned_switch_structure(baseline):
    """7 interior switches / junctions, symmetric about t_f / 2 (time reversal of a rest-to-rest
    manoeuvre; not imposed: measured max |t_k + t_(S-k) - t_f| 2.8e-10 and 1.5e-7 in two runs that
    differ in rounding only -- the alignment stops once every switch is within atol = 1e-5 of its
    knot, so asserted at 1e-6), and the optimum is planar:
    a rotation about the body axis (0, 1, 1) (measured max |tau_1| 2.8e-8, |tau_2 - tau_3| 6.4e-8,
    |f_2 + f_3| 1.2e-8 over the control points)."""
    case, al = baseline
    kt = np.asarray(al.knot_times)
    assert kt.size == 9, kt
    assert np.max(np.abs(kt + kt[::-1] - al.tf)) < 1e-6, kt + kt[::-1] - al.tf
    U = np.concatenate([np.asarray(u) for u in al._Us])
    assert np.max(np.abs(U[:, 3])) < 3e-7
    assert np.max(np.abs(U[:, 4] - U[:, 5])) < 3e-7
    assert np.max(np.abs(U[:, 1] + U[:, 2])) < 3e-7


def _planar(effort):
    """The regularised body-thrust problem restricted to rotations about the body axis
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


def test_planar_reduction_agrees(baseline):
    """The planar problem (scalar angle, no attitude representation) on the same knots reaches the
    baseline's t_f (measured: 5.3266264 against 5.3266290, 4.9e-7 relative -- the quaternion
    kinematics' discretisation at N = 10; 30 IPOPT iterations from the baseline's planar
    coordinates)."""
    case, al = baseline
    ocp = _planar(EFFORT)

    # guess: the baseline in planar coordinates (position along e_x and b, angle and rate about a)
    a = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    b = np.cross(a, [1.0, 0.0, 0.0])
    t = np.linspace(0.0, al.tf, 401)
    d = al(t)
    R, r = d["body"]
    v, w = d["x"][:, :3], d["x"][:, 3:]
    th = np.arctan2(R[:, :, 0] @ b, R[:, 0, 0])
    guess = dict(t=t, tf=al.tf, x=np.column_stack([r[:, 0], r @ b, v[:, 0], v @ b, th, w @ a / math.sqrt(2.0)]),
                 u=np.column_stack([d["u"][:, 0], d["u"][:, 1], d["u"][:, 4]]))
    sol = solve(ocp, LagrangePS(grid="lgl", nodes=10, segments=al.transcription.segments,
                                knots=list(al.knots[1:-1])), guess=guess, ipopt_options={"bound_relax_factor": 0.0})
    assert sol.success, sol.status
    assert abs(sol.tf - al.tf) / al.tf < 1e-6, (sol.tf, al.tf)


@pytest.mark.slow
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_body_thrust_every_motion_agrees(baseline, motion):
    """Each representation solves its own NLP on the baseline's aligned mesh (from the baseline):
    t_f within 1e-5 relative of the baseline's 5.3266290 (measured: dualquat -2.5e-6, matrix
    +3.8e-6, quaternion-metric +4.1e-6, vector +5.4e-6, geodesic +4.1e-6, velocity (N = 14)
    -3.8e-6), re-integrated final position error < 1e-4 * 10 and attitude error < 1e-3 deg
    (measured: position 1e-10 to 3e-7 (velocity), attitude below 3e-8 deg).

    This is agreement on one mesh: on these knots the baseline's t_f moves to 5.3265677 at N = 14
    and 5.3266143 at N = 18 (steep regularised ramps not on knots; not monotone in N), so the
    common value itself is known to about 2e-5 only."""
    case, al = baseline
    if motion == BASE:
        sol = al                                # the baseline itself: only its re-integration is checked
    else:
        kw = {"nodes": NODES[motion]} if motion in NODES else {}
        sol = solve_on_mesh(case.problem, al, motion=motion, **kw)
        assert sol.success, sol.status
        assert sol.iterations > 0               # its own solve, not a copy of the baseline
        assert abs(sol.tf - al.tf) / al.tf < 1e-5, (sol.tf - al.tf) / al.tf
    v = sol.verify()
    assert v["final_position_error"] < 1e-4 * case.length_scale, v["final_position_error"]
    assert v["final_attitude_error_deg"] < 1e-3, v["final_attitude_error_deg"]


def test_effort_and_mesh_helpers_refuse_bad_input():
    """``effort`` is validated; the mesh helpers refuse an unconverged source (never turned into a
    success) and a non-pseudo-spectral one."""
    with pytest.raises(ValueError, match="`effort` must be in \\[0, 0.1\\]"):
        build("body-thrust", effort=0.5)
    case = build("body-thrust", effort=EFFORT)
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
