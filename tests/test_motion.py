"""6-DOF optimal control on SE(3): poses in the problem, every motion representation, the
problems of :mod:`problems.motion` against independent answers.

Independent answers:
* ``decoupled``: ``max(2 sqrt(d), t_BW*)`` (double integrator and the Bilimoria-Wie optimum
  3.2430832775 from switch-time shooting), not imposed anywhere in the NLP;
* ``docking``: every representation against the others (1e-5 relative), each re-integrated by
  DOP853 with the representation-independent quaternion + position kinematics;
* the rotating-frame kinematics against a finite-difference inertial attitude;
* a chaser and a gimballed sensor (two bodies): the sensor's single-axis bang-bang time
  ``2 sqrt(angle / a)``.
"""
import math

import casadi as ca
import numpy as np
import pytest

from problems.motion import BILIMORIA_WIE_TF_STAR, build, rot_z
from spectraltraj.kinematics import log_so3
from spectraltraj.ocp import BirkhoffPS, LagrangePS, MOTIONS, Problem, refine_switches, solve

ALL_MOTIONS = list(MOTIONS)


def _tr(motion, N, S, **kw):
    """LGL Lagrange transcription; the screw scheme with 2 RK4 steps per interval (cost)."""
    return LagrangePS(grid="lgl", nodes=N, segments=S, motion=motion, velocity_steps=2, **kw)


def _rel_angle_deg(Ra, Rb):
    return np.degrees(np.linalg.norm(np.asarray(log_so3(np.swapaxes(Ra, -1, -2) @ Rb)), axis=-1))

# ----------------------------------------------------------------------------- problem layer
def test_pose_declaration_and_validation():
    ocp = Problem("p")
    v = ocp.state("v", 3)
    w = ocp.state("w", 3)
    R, r = ocp.pose("body", omega=w, velocity=lambda R, r: ca.mtimes(R.T, v),
                    initial=(np.eye(3), np.zeros(3)), final=(None, [1.0, 2.0, 3.0]))
    assert R.shape == (3, 3) and r.shape == (3, 1)
    b = ocp.body("body")
    assert b.is_pose and b.final is None and np.allclose(b.r_final, [1, 2, 3])
    with pytest.raises(ValueError, match="`name` 'body' is already used"):
        ocp.attitude("body", omega=w)
    with pytest.raises(ValueError, match="`velocity` to have shape \\(3, 1\\)"):
        ocp.pose("b2", omega=w, velocity=ca.SX.sym("q", 2))
    with pytest.raises(ValueError, match="`initial` attitude is not orthogonal"):
        ocp.pose("b3", omega=w, velocity=v, initial=(2 * np.eye(3), np.zeros(3)))
    with pytest.raises(ValueError, match="`final` attitude has det\\(R\\)"):
        ocp.pose("b4", omega=w, velocity=v, final=(-np.eye(3), None))
    with pytest.raises(ValueError, match="`frame_rate` to be 3 finite numbers"):
        ocp.pose("b5", omega=w, velocity=v, frame_rate=[0, 1])
    with pytest.raises(ValueError, match="`initial` position to be 3 finite numbers"):
        ocp.pose("b6", omega=w, velocity=v, initial=(None, [0, np.nan, 0]))
    with pytest.raises(ValueError, match="tuple \\(R, r\\)"):
        ocp.pose("b7", omega=w, velocity=v, initial=np.eye(3))
    assert [b.name for b in ocp.bodies] == ["body"]     # failed declarations left nothing behind
    ocp.dynamics(v, ca.SX.zeros(3))
    ocp.dynamics(w, ca.SX.zeros(3))
    # stacked pose argument of the problem functions: vec(R) and r per body
    ocp.attitude("sensor", omega=w)
    fns = ocp.functions()
    assert fns.f.size1_in(4) == 12 + 9 and fns.omega.size1_out(0) == 6 + 3
    assert ocp.attitude_state is None          # several bodies: no single attitude


@pytest.mark.parametrize("name,params,match", [
    ("decoupled", dict(distance=-1), "`distance` must be finite and > 0"),
    ("decoupled", dict(speed=1), "unknown parameter 'speed' for problem 'decoupled'"),
    ("decoupled", dict(effort=1.0), "`effort` must be in \\[0, 0.1\\]"),
    ("docking", dict(tf=10.0), "`tf` must be in \\[50, 1e5\\]"),
    ("nope", {}, "unknown problem 'nope'"),
])
def test_builder_errors(name, params, match):
    with pytest.raises(ValueError, match=match):
        build(name, **params)


def test_docking_builder_geometry_errors():
    from problems.motion import _docking
    with pytest.raises(ValueError, match="`mass` must be finite and > 0"):
        _docking("d", 400.0, False, mass=0.0)
    with pytest.raises(ValueError, match="`inertia` must be positive definite"):
        _docking("d", 400.0, False, inertia=(50.0, -1.0, 70.0))
    with pytest.raises(ValueError, match="start position .* outside the 30 deg approach cone"):
        _docking("d", 400.0, False, r0=(80.0, -100.0, 0.0))


# ----------------------------------------------------------------------------- decoupled
@pytest.mark.parametrize("motion", ALL_MOTIONS)
def test_decoupled_translation_bound(motion):
    """d = 4: t_f = 2 sqrt(d) = 4 (the translation's switch sits on the knot of 2 segments)."""
    case = build("decoupled", distance=4.0, effort=1e-3)
    sol = solve(case.problem, _tr(motion, 12, 2), guess=case.guess)
    assert sol.success, sol.status
    # IPOPT relaxes bounds by 1e-8 relative (|F| <= 1 + 1e-8): t_f 2e-8 low
    assert abs(sol.tf - 4.0) < 1e-6
    v = sol.verify()
    assert v["final_position_error"] < 1e-4 * case.length_scale
    assert v["final_attitude_error_deg"] < 1e-3
    assert v["max_defect"] < 1e-6


#: d = 2: the rotation binds (t_f* = t_BW*).  The switch structure is found once, with the
#: baseline representation (coarse LGL 4 x 8, then knots at the torque switches, freed); every
#: representation then solves its own NLP on that mesh (knots free, so its own switch times and
#: t_f) from the baseline solution.  Degree per representation: the matrix scheme interpolates
#: R entry-wise and the vector scheme sums rotation vectors of node pairs: N = 10 for 1e-6
#: (measured t_f - t_f*: 3.5e-6 and 2.6e-6 at N = 8, 1.6e-8 and 3.1e-8 at N = 10); the others N = 8.
D2_NODES = {"matrix": 10, "vector": 10}


@pytest.fixture(scope="module")
def bilimoria_wie_d2():
    case = build("decoupled", distance=2.0, effort=1e-3)
    coarse = solve(case.problem, _tr("quaternion+position", 8, 4), guess=case.guess)
    assert coarse.success, coarse.status
    ref = refine_switches(case.problem, coarse, transcription="lagrange", grid="lgl", nodes=8,
                          controls=["tau"], velocity_steps=2)
    assert ref.success, ref.status
    return case, ref


@pytest.mark.slow
@pytest.mark.parametrize("motion", ALL_MOTIONS)
def test_decoupled_rotation_bound_bilimoria_wie(bilimoria_wie_d2, motion):
    """d = 2: t_f = t_BW* = 3.2430832775 to 1e-6 with every motion representation (knots on the
    torque switches, free: each representation places its own)."""
    from spectraltraj.ocp.refine import FREE_KNOT_OPTIONS, REFINE_IPOPT_OPTIONS
    case, ref = bilimoria_wie_d2
    tr = ref.transcription
    N = D2_NODES.get(motion, 8)
    # METIS ordering: on these dense 6-DOF segment blocks MUMPS' factorisations are 4x faster than with
    # the library's QAMD default (measured, matrix 6 x 10: 16.1 s -> 4.1 s of IPOPT time, same t_f)
    opts = dict(REFINE_IPOPT_OPTIONS, **FREE_KNOT_OPTIONS, mumps_pivot_order=5)
    sol = solve(case.problem, _tr(motion, N, tr.segments, knots=list(ref.knots[1:-1]), free_knots=True),
                guess=ref, ipopt_options=opts)
    assert sol.success, sol.status
    assert abs(sol.tf - BILIMORIA_WIE_TF_STAR) < 1e-6, sol.tf - BILIMORIA_WIE_TF_STAR
    # each representation solved its own NLP from the baseline (not a copy of the baseline's answer)
    assert sol.iterations > 0
    v = sol.verify()
    assert v["final_position_error"] < 1e-4 * case.length_scale
    assert v["final_attitude_error_deg"] < 1e-3


# ----------------------------------------------------------------------------- several bodies
@pytest.mark.parametrize("attitude,motion", [("quaternion", "dualquat"), ("matrix", "quaternion+position"),
                                             ("velocity", "matrix")])
def test_chaser_and_gimballed_sensor(attitude, motion):
    """Two bodies in one problem: the decoupled pose (t = 4) and a sensor on a single-axis gimbal
    (|theta''| <= 0.5, 180 deg: t = 2 sqrt(pi / 0.5) = 5.0133) -- the sensor sets t_f."""
    case = build("decoupled", distance=4.0, effort=1e-3)
    ocp = case.problem
    ws = ocp.state("ws", 1)
    us = ocp.control("us", 1, lower=-0.5, upper=0.5)
    ocp.attitude("sensor", omega=ca.vertcat(0, 0, ws), initial=np.eye(3), final=rot_z(math.pi))
    ocp.dynamics(ws, us)
    ocp.boundary(ws, initial=0.0, final=0.0)
    ref = 2.0 * math.sqrt(math.pi / 0.5)

    def guess(t):
        g = case.guess(t)
        s = min(max(t / 5.0, 0.0), 1.0)
        g["x"] = np.concatenate([g["x"], [0.0]])
        g["sensor"] = rot_z(math.pi * (3 * s ** 2 - 2 * s ** 3) * 0.999)
        return g
    ocp.set_time(tf=None, tf_bounds=(0.5, 40.0), tf_guess=5.0)
    sol = solve(ocp, LagrangePS(grid="lgl", nodes=14, segments=2, attitude=attitude, motion=motion), guess=guess)
    assert sol.success, sol.status
    assert abs(sol.tf - ref) < 1e-6
    assert set(sol.poses) == {"body", "sensor"} and sol.R is None
    assert sol.poses["body"]["r"].shape == (len(sol.t), 3) and sol.poses["sensor"]["r"] is None
    d = sol(np.array([0.3 * sol.tf]))
    assert d["sensor"][0].shape == (1, 3, 3) and d["body"][1].shape == (1, 3)
    v = sol.verify()
    assert v["final_attitude_error_deg"] < 1e-3 and v["final_position_error"] < 1e-4


# ----------------------------------------------------------------------------- helix tracking
HELIX_N = (6, 9, 12)
HELIX_S = 4          # 4 segments: the grid schemes' 20 deg neighbour bound holds on the exact helix
#: every scheme (geodesic and vector ~20 s each for the three grids, the others 1-5 s)
HELIX_MOTIONS = ("quaternion+position", "dualquat", "matrix", "quaternion-metric", "geodesic", "vector", "velocity")
GRID_SCHEMES = ("matrix", "quaternion-metric", "geodesic", "vector")


@pytest.fixture(scope="module")
def helix():
    case = build("helix-tracking")
    t = np.linspace(0.0, case.problem.tf_value, 301)
    Re, re = case.exact(t)
    errs = {}
    for motion in HELIX_MOTIONS:
        e = []
        for N in HELIX_N:
            sol = solve(case.problem, _tr(motion, N, HELIX_S), guess=case.guess)
            assert sol.success, (motion, N, sol.status)
            R, r = sol(t)["body"]
            e.append(np.max(np.linalg.norm(r - re, axis=1)))
        errs[motion] = np.array(e)
    return errs


@pytest.mark.slow
@pytest.mark.parametrize("motion", HELIX_MOTIONS)
def test_helix_tracking_spectral_convergence(helix, motion):
    """Position error against the exact helix falls geometrically with N (measured rates per node,
    4 x N: baseline 2.1, screw 0.99, dual quaternion 0.74, matrix 0.68, quaternion metric 0.67,
    geodesic 0.67, vector 0.68)."""
    e = helix[motion]
    assert np.all(np.diff(np.log(e)) < 0), e
    rate = -np.polyfit(HELIX_N, np.log(e), 1)[0]
    assert rate > 0.5, (rate, e)          # > e^0.5 per node: geometric (spectral) decay


@pytest.mark.slow
def test_helix_velocity_vs_baseline(helix):
    """At equal N the screw scheme is between the baseline and the other motion schemes (measured,
    4 x 12: baseline 1.2e-9, screw 9.9e-7, dual quaternion 5.8e-5, the grid schemes 2.2e-4 (geodesic)
    to 6.7e-4 (matrix)): rotation plus displacement tracks the helix best, the screw scheme best among
    the coupled ones, the grid schemes last."""
    e = {m: v[-1] for m, v in helix.items()}
    assert e["quaternion+position"] < e["velocity"] < e["dualquat"] < min(e[m] for m in GRID_SCHEMES), e


def test_motion_case_fills_the_problem_records():
    """A case's known minimum time is its problem's ``reference.tf`` (what ``spectraltraj compare``
    reads) and the case is the problem's ``data``: decoupled max(2 sqrt(d), Bilimoria-Wie)."""
    for d, ref in ((2.0, BILIMORIA_WIE_TF_STAR), (4.0, 4.0), (16.0, 8.0)):
        case = build("decoupled", distance=d)
        assert case.problem.reference.tf == case.reference_tf == ref and case.problem.data is case
    case = build("docking")
    assert case.problem.reference.tf is None and case.problem.data is case
