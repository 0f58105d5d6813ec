"""6-DOF docking (Clohessy-Wiltshire, Hill frame) with every motion representation: the
representations against each other (1e-5 relative), pose costates and the Hamiltonian, the
rotating-frame kinematics (split from test_motion.py so that the two long files run in parallel).
"""
import casadi as ca
import numpy as np
import pytest

from problems.motion import build, cone_margin_deg, los_margin_deg, rot_z
from spectraltraj.ocp import BirkhoffPS, LagrangePS, solve
from spectraltraj.ocp.transcription import ATTITUDES, MOTIONS, MultipleShooting
from test_motion import ALL_MOTIONS, _tr


# ----------------------------------------------------------------------------- docking
#: 2 x 16 by default; the matrix metric finds a spurious optimum there (4 x 16 is right); the
#: geodesic / vector metrics on 2 x 12 (same objective to 1e-12, n(n-1) log pairs build faster)
DOCKING_GRID = {"matrix": (16, 4), "geodesic": (12, 2), "vector": (12, 2)}


@pytest.fixture(scope="module")
def docking_solutions():
    case = build("docking")
    out = {}
    for motion in ALL_MOTIONS:
        N, S = DOCKING_GRID.get(motion, (16, 2))
        out[motion] = solve(case.problem, _tr(motion, N, S), guess=case.guess,
                            ipopt_options=dict(max_iter=500))
    return case, out


@pytest.mark.slow
@pytest.mark.parametrize("motion", ALL_MOTIONS)
def test_docking_every_representation(docking_solutions, motion):
    case, sols = docking_solutions
    sol, ref = sols[motion], sols["quaternion+position"]
    assert sol.success and ref.success
    assert abs(sol.objective - ref.objective) <= 1e-5 * abs(ref.objective)
    v = sol.verify()
    assert v["final_position_error"] < 1e-4 * case.length_scale
    assert v["final_attitude_error_deg"] < 1e-3
    t = np.linspace(0.0, sol.tf, 2001)
    R, r = sol(t)["chaser"]
    assert cone_margin_deg(r, case.cone_half_angle_deg).min() >= 0.0
    assert los_margin_deg(R, r, case.los_half_angle_deg).min() >= 0.0


@pytest.mark.slow
@pytest.mark.parametrize("motion", [m for m in ALL_MOTIONS if m != "velocity"])
def test_docking_pose_costates_hamiltonian(docking_solutions, motion):
    """Pose costates (covector mapping of each representation: quaternion/dual-quaternion states,
    grid-velocity multipliers) give a Hamiltonian H = L + lambda^T f + pi^T twist that is constant
    along the autonomous problem and the same for every representation (measured -3.0021707594,
    constant to 1e-10; the velocity scheme has no node costates)."""
    case, sols = docking_solutions
    H, Href = sols[motion].hamiltonian, sols["quaternion+position"].hamiltonian
    assert sols[motion].attitude_costate.shape == (len(sols[motion].t), 6)
    assert np.max(np.abs(H - np.median(H))) < 1e-7 * abs(np.median(Href))
    assert abs(np.median(H) - np.median(Href)) < 1e-7 * abs(np.median(Href))


@pytest.mark.slow
def test_docking_hill_frame_kinematics(docking_solutions):
    """R' = R w~ - w_H~ R: the inertial attitude Rz(n t) R has body rate w (finite differences)."""
    case, sols = docking_solutions
    sol = sols["quaternion+position"]
    n = case.params["n"]
    t = np.linspace(20.0, 380.0, 37)
    dt = 1e-3
    Rp = np.stack([rot_z(n * (tt + dt)) for tt in t]) @ sol(t + dt)["chaser"][0]
    Rm = np.stack([rot_z(n * (tt - dt)) for tt in t]) @ sol(t - dt)["chaser"][0]
    RI = np.stack([rot_z(n * tt) for tt in t]) @ sol(t)["chaser"][0]
    Wt = np.swapaxes(RI, 1, 2) @ (Rp - Rm) / (2 * dt)
    w_fd = np.stack([Wt[:, 2, 1], Wt[:, 0, 2], Wt[:, 1, 0]], 1)
    w = sol(t)["x"][:, 3:6]
    assert np.max(np.abs(w_fd - w)) < 1e-7 * max(1.0, np.max(np.abs(w)) / n) + 1e-8


# ----------------------------------------------------------------------------- path constraints between nodes
@pytest.mark.parametrize("motion, scheme", [(True, s) for s in MOTIONS] + [(False, s) for s in ATTITUDES])
def test_dense_pose_equals_dense(motion, scheme):
    """The symbolic dense output a transcription imposes path constraints on (``path_points``) is
    each representation's own numeric dense output: the paper's helix on one LGL 8 segment, 35
    points between the nodes (measured max difference 6e-15)."""
    from problems.paper_cases import Helix
    from spectraltraj.basis import make_basis
    from spectraltraj.interpolation.representation import make_representation

    hx = Helix()
    b = make_basis("lgl", 8, interval=(0.0, 1.0))
    t0, h = 0.3, 1.2
    tn = t0 + h * np.asarray(b.nodes)
    R, r = hx.rotation(tn), hx.position(tn)
    tw = np.c_[hx.angular_velocity(tn), hx.velocity(tn)][:, :6 if motion else 3]
    sig = np.linspace(0.0, 1.0, 37)[1:-1]
    rep = make_representation(scheme, motion)
    A = rep.encode(R, r if motion else None)
    Rn, rn = rep.dense(b, A, tw, sig, h)
    As, Ts = ca.MX.sym("A", rep.rows, A.shape[0]), ca.MX.sym("T", rep.twist_rows, A.shape[0])
    P = np.asarray(ca.Function("f", [As, Ts], [rep.dense_pose(b, As, Ts, sig, ca.MX(h))])(A.T, tw.T))
    assert P.shape == (rep.pose_rows, sig.size)
    Rs = P[:9].T.reshape(-1, 3, 3).transpose(0, 2, 1)
    assert np.max(np.abs(Rs - Rn)) < 1e-12
    assert np.max(np.abs(Rs - R[:1])) > 0.1          # the points are really between the nodes
    if motion:
        assert np.max(np.abs(P[9:12].T - rn)) < 1e-12


@pytest.mark.parametrize("value", [-1, 65, 1.5, True, "4"])
def test_path_points_rejected(value):
    with pytest.raises(ValueError, match="path_points"):
        LagrangePS(path_points=value)


def test_path_points_not_for_multiple_shooting_nor_velocity_off_lobatto():
    with pytest.raises(ValueError, match="`path_points` = 2: multiple shooting"):
        MultipleShooting(intervals=10, path_points=2)
    assert BirkhoffPS(grid="lgl", nodes=4, path_points=3).describe()["path_points"] == 3
    case = build("docking-min-time")
    with pytest.raises(ValueError, match="needs a Lobatto grid"):
        solve(case.problem, LagrangePS(grid="lgr", nodes=6, segments=2, motion="velocity", path_points=2),
              guess=case.guess, ipopt_options=dict(max_iter=0))


@pytest.mark.parametrize("value, needle", [("x", "to be a number"), (-1.0, "in [0, 5]"), (6.0, "in [0, 5]"),
                                           (float("nan"), "in [0, 5]")])
def test_los_backoff_rejected(value, needle):
    with pytest.raises(ValueError, match=r"`los_backoff_deg`.*" + needle.replace("[", r"\[").replace("]", r"\]")):
        build("docking-min-time", los_backoff_deg=value)


@pytest.mark.slow
def test_docking_min_time_path_points_shrink_the_violation():
    """LGL 16 x 2, quaternion + position: the line of sight, violated by 3.81 deg between the
    nodes with path constraints at the nodes only (test_motion_cli; 2.2 deg unscaled), holds at the 4 extra points
    per interval on the Solution's own dense output (to IPOPT's tolerance, measured -2e-7 deg) and
    dips to -0.0415 deg between them (measured with the default scaling="auto", which scales docking:
    t_f 255.590267, 96 iterations, about 20 s; unscaled another local optimum, 258.409339, dips
    -0.0427 deg, 192 iterations)."""
    from spectraltraj.cli.motion import path_margins
    from spectraltraj.ocp._nlp import Transcribed

    case = build("docking-min-time")
    tr = LagrangePS(grid="lgl", nodes=16, segments=2, path_points=4)
    sol = solve(case.problem, tr, guess=case.guess)
    assert sol.success, sol.status
    assert sol.tf == pytest.approx(255.590267, rel=1e-6)
    m = path_margins(case, sol)
    assert -0.05 < m["los"].min() < -0.035 and m["cone"].min() > 0.0
    kt = sol.knot_times
    sig = Transcribed.path_sigma(sol._tp.grids[0], 4)
    tp = np.concatenate([kt[s] + (kt[s + 1] - kt[s]) * sig for s in range(2)])
    R, r = sol(tp)["chaser"]
    assert los_margin_deg(R, r, case.los_half_angle_deg).min() > -1e-6
