"""Spatial CR3BP: Lyapunov (L1/L2), halo and NRHO orbits by harmonic balance against
independent shooting (plain DOP853, rtol = atol = 1e-13) and the literature."""
import numpy as np
import pytest

from problems.cr3bp import (EARTH_MOON_MU, cr3bp_halo, cr3bp_libration, cr3bp_lyapunov, halo_branch_point,
                            halo_class, halo_orbit, jacobi_constant, lyapunov_halo_bifurcation,
                            lyapunov_initial_state, nrho_9_2_reference, orbit_guess, shoot_halo,
                            stability_indices, vertical_monodromy)
from problems.periodic import PROBLEMS
from problems.periodic import cr3bp_lyapunov as lyapunov_reexported
from spectraltraj.periodic import FourierCollocation, floquet_multipliers, hill_exponents

MU = EARTH_MOON_MU


# ----------------------------------------------------------------------------- basics
def test_libration_points_and_jacobi_constant():
    x1, c1 = cr3bp_libration(MU, "L1")
    x2, c2 = cr3bp_libration(MU, "L2")
    # Earth-Moon values (Szebehely; Koon, Lo, Marsden & Ross): x_L1 = 0.83691, x_L2 = 1.15568
    assert abs(x1 - 0.836915) < 1e-6 and abs(x2 - 1.155682) < 1e-6
    assert abs(c1 - 3.188341) < 1e-6 and abs(c2 - 3.172160) < 1e-6
    # a planar state and its spatial embedding have the same Jacobi constant; z lowers U
    s4 = np.array([0.9, 0.05, 0.01, -0.2])
    s6 = np.array([0.9, 0.05, 0.0, 0.01, -0.2, 0.0])
    assert jacobi_constant(s4) == pytest.approx(jacobi_constant(s6), abs=1e-15)
    r1, r2 = np.hypot(0.9 + MU, 0.05), np.hypot(0.9 - 1 + MU, 0.05)
    assert jacobi_constant(s4) == pytest.approx(0.9 ** 2 + 0.05 ** 2 + 2 * (1 - MU) / r1 + 2 * MU / r2
                                                - 0.01 ** 2 - 0.2 ** 2, abs=1e-14)
    assert lyapunov_reexported is cr3bp_lyapunov and PROBLEMS["cr3bp-halo"] is cr3bp_halo


@pytest.mark.parametrize("libration", ["L1", "L2"])
def test_spatial_equations_reproduce_planar_lyapunov(libration):
    C = 3.17 if libration == "L1" else 3.16
    m = FourierCollocation(points=61)
    p = m.solve(cr3bp_lyapunov(jacobi=C, libration=libration))
    s = m.solve(cr3bp_lyapunov(jacobi=C, libration=libration, spatial=True))
    assert p.success and s.success
    assert abs(s.period - p.period) <= 1e-13 * p.period
    assert np.max(np.abs(s.x[:, [0, 1, 3, 4]] - p.x)) < 1e-12
    assert np.max(np.abs(s.x[:, [2, 5]])) == 0.0  # the planar subspace is invariant
    assert s.params["period"] == pytest.approx(s.period, abs=1e-13)
    assert abs(s.params["lam"]) < 1e-12


@pytest.mark.parametrize("libration,C", [("L1", 3.17), ("L1", 3.15), ("L2", 3.16), ("L2", 3.14)])
def test_lyapunov_hb_against_shooting(libration, C):
    s = FourierCollocation(points=61).solve(cr3bp_lyapunov(jacobi=C, libration=libration, spatial=True))
    assert s.success
    x0, T = lyapunov_initial_state(MU, libration, C)  # marched from the libration point
    assert abs(s.period - T) < 1e-9 and np.max(np.abs(s.x[0] - x0)) < 1e-9
    assert abs(jacobi_constant(s.x[0]) - C) < 1e-12
    # the vertical Floquet pair of the spatial orbit (Hill's method) = the (z, vz) monodromy block
    _, hm = hill_exponents(s)
    vert = np.linalg.eigvals(vertical_monodromy(MU, x0, T))
    for m in vert:
        assert np.min(np.abs(hm - m)) < 1e-6


def test_lyapunov_no_orbit_and_bad_input():
    _, c2 = cr3bp_libration(MU, "L2")
    pr = cr3bp_lyapunov(jacobi=c2 + 1e-3, libration="L2", spatial=True)
    assert "C(L2)" in pr.orbit.no_orbit
    assert not FourierCollocation(points=21).solve(pr).success
    with pytest.raises(ValueError, match="`libration`"):
        cr3bp_lyapunov(libration="L3")
    with pytest.raises(ValueError, match="`point`"):
        cr3bp_libration(MU, "L4")
    with pytest.raises(ValueError, match="`state`"):
        jacobi_constant(np.zeros(5))
    with pytest.raises(ValueError, match="`spatial`"):
        cr3bp_lyapunov(spatial="maybe")
    assert cr3bp_lyapunov(spatial="1").nx == 6 and cr3bp_lyapunov(spatial=0.0).nx == 4  # command-line flags


# ----------------------------------------------------------------------------- bifurcation
@pytest.mark.parametrize("libration,lit", [("L1", 3.1743), ("L2", 3.1520)])
def test_bifurcation_shooting_and_hb_jacobian_singularity(libration, lit):
    b = lyapunov_halo_bifurcation(MU, libration)
    # the values quoted in the literature to about 4 digits (Howell 1984; Grebow 2006)
    assert abs(b["jacobi"] - lit) < 2e-4
    # the vertical pair passes through +1 there: trace 2 at C_b, elliptic just above, hyperbolic below
    tr = [np.trace(vertical_monodromy(MU, *lyapunov_initial_state(MU, libration, b["jacobi"] + d)))
          for d in (2e-3, -2e-3)]
    assert tr[0] < 2 < tr[1]
    # the harmonic-balance Jacobian (jacobi fixed) of the spatial Lyapunov orbit is singular at C_b
    sig = []
    for d in (0.0, 3e-3):
        tr_ = FourierCollocation(points=41).transcribe(
            cr3bp_lyapunov(jacobi=b["jacobi"] + d, libration=libration, spatial=True))
        sol = tr_.solve(tr_.initial_guess())
        assert sol.success
        J = tr_.jacobians(sol.z, tr_.pfix_value, tr_.xref_value, dense=True)[1]
        sig.append(np.linalg.svd(J, compute_uv=False)[-1])
    assert sig[0] < 1e-7 * sig[1]


@pytest.mark.parametrize("libration", ["L1", "L2"])
def test_branch_point_hb_against_shooting_monodromy(libration):
    bp = halo_branch_point(MU, libration)
    ref = lyapunov_halo_bifurcation(MU, libration)["jacobi"]
    assert bp.type == "branch-point" and bp.refined
    assert abs(bp.value - ref) < 1e-10  # the issue asks 1e-8; measured 2.9e-13 (L1), 1.6e-12 (L2)
    # Floquet (monodromy) and Hill agree on the multipliers of the branch-point orbit (four at +1)
    assert bp.refined and bp.extra["hill_monodromy_difference"] < 1e-5
    assert np.max(np.abs(np.sort_complex(bp.multipliers) - np.sort_complex(bp.hill_multipliers))) < 1e-3


# ----------------------------------------------------------------------------- halos
@pytest.mark.parametrize("libration,C", [("L1", 3.15), ("L2", 3.12)])
def test_halo_from_branch_switch_against_differential_correction(libration, C):
    north = halo_orbit(MU, libration, "northern", jacobi=C)
    south = halo_orbit(MU, libration, "southern", jacobi=C)
    assert north.success and south.success
    assert halo_class(north.x) == "northern" and halo_class(south.x) == "southern"
    assert np.max(np.abs(north.x[:, 2])) > 0.02  # a genuine halo, not the Lyapunov orbit
    for sol in (north, south):
        x0 = sol.x[0]
        assert abs(x0[3]) < 1e-10 and abs(x0[5]) < 1e-10  # perpendicular at the x-z plane (y0 = 0 is imposed)
        ref, T = shoot_halo(x0 + [1e-3, 0, -1e-3, 0, 1e-3, 0], jacobi=C)
        assert abs(sol.period - T) < 1e-9
        assert np.max(np.abs(x0[[0, 2, 4]] - ref[[0, 2, 4]])) < 1e-9
    # the convention: the sign of z at the x-z plane crossing farther from the Moon (apolune) is the family's
    moon = np.array([1 - MU, 0, 0])
    for sol, sgn in ((north, 1), (south, -1)):
        ends = sol(np.array([0.0, sol.period / 2]))  # the two crossings of a y-symmetric orbit
        assert np.max(np.abs(ends[:, 1])) < 1e-10
        far = ends[np.argmax(np.linalg.norm(ends[:, :3] - moon, axis=1))]
        assert np.sign(far[2]) == sgn
    # northern and southern mirror each other (z -> -z)
    mirror = np.array([1, 1, -1, 1, 1, -1])
    assert np.max(np.abs(north.x[0] - south.x[0] * mirror)) < 1e-10
    assert abs(north.period - south.period) < 1e-10


def test_halo_builder_guess_is_the_continuation_route():
    # the builder's lazy guess (what the command line solves from) runs halo_orbit
    from spectraltraj.periodic import find_orbit
    sol = find_orbit(cr3bp_halo(MU, "L1", "southern", jacobi=3.16))
    assert sol.success and halo_class(sol.x) == "southern" and sol.params["jacobi"] == 3.16
    ref, T = shoot_halo(sol.x[0] + [1e-4, 0, 1e-4, 0, -1e-4, 0], jacobi=3.16)
    assert abs(sol.period - T) < 1e-9 and np.max(np.abs(sol.x[0] - ref)) < 1e-9


def test_halo_continued_in_period_against_differential_correction():
    T = 3.30
    sol = halo_orbit(MU, "L2", "northern", period=T)
    assert sol.success and abs(sol.period - T) < 1e-12
    ref, _ = shoot_halo(sol.x[0] + [1e-3, 0, 1e-3, 0, -1e-3, 0], period=T)
    assert np.max(np.abs(sol.x[0][[0, 2, 4]] - ref[[0, 2, 4]])) < 1e-9
    # the unknown Jacobi constant is that of the orbit
    assert abs(sol.params["jacobi"] - jacobi_constant(ref)) < 1e-9


def test_nrho_9_2_by_regularised_harmonic_balance():
    lit = nrho_9_2_reference()
    sol = halo_orbit(MU, "L2", "southern", period=lit["period"], sundman=True)
    assert sol.success
    assert halo_class(sol.x) == "southern" and sol.x[0, 2] < 0  # z < 0 at apolune
    # independent shooting from the literature state
    ref, _ = shoot_halo([lit["x0"], 0, lit["z0"], 0, lit["vy0"], 0], period=lit["period"])
    assert np.max(np.abs(sol.x[0][[0, 2, 4]] - ref[[0, 2, 4]])) < 1e-9
    assert abs(sol.params["jacobi"] - jacobi_constant(ref)) < 1e-9
    assert np.max(np.abs(ref[[0, 2, 4]] - [lit["x0"], lit["z0"], lit["vy0"]])) < 1e-4
    # the regularisation is what keeps the grid small: perilune at ~0.009 from the Moon
    r2 = np.hypot(np.hypot(sol.x[:, 0] - 1 + MU, sol.x[:, 1]), sol.x[:, 2])
    assert r2.min() < 0.012 and sol.points <= 101 and sol.spectral_tail < 1e-9
    plain = FourierCollocation(points=sol.points).solve(cr3bp_halo(MU, "L2", "southern", period=lit["period"],
                                                                   sundman=False),
                                                        guess=orbit_guess(ref, lit["period"]))
    assert not plain.success  # plain Fourier on the same number of points misses closure
    # stability: Floquet (monodromy) and Hill agree; one unstable pair with a negative multiplier
    fm = floquet_multipliers(sol)
    nu_f = stability_indices(fm, trivial=3)
    nu_h = stability_indices(hill_exponents(sol)[1], trivial=3)
    assert np.allclose(nu_f, nu_h, atol=1e-6)
    assert nu_f[0] < -1 and abs(nu_f[1]) < 1


# ----------------------------------------------------------------------------- bad input
def test_halo_bad_input():
    with pytest.raises(ValueError, match="`libration`"):
        cr3bp_halo(libration="L3", jacobi=3.1)
    with pytest.raises(ValueError, match="`family`"):
        cr3bp_halo(family="eastern", jacobi=3.1)
    with pytest.raises(ValueError, match="`jacobi` and `period`"):
        cr3bp_halo(jacobi=3.1, period=2.0)
    with pytest.raises(ValueError, match="`jacobi` and `period`"):
        cr3bp_halo()
    with pytest.raises(ValueError, match="`period`"):
        cr3bp_halo(period=-1.0)
    with pytest.raises(ValueError, match="`sundman`"):
        cr3bp_halo(period=2.0, sundman="often")
    # regularised by default only for short periods (orbits approaching the Moon)
    assert cr3bp_halo(period=1.6).nx == 7 and cr3bp_halo(period=3.0).nx == 6 and cr3bp_halo(jacobi=3.1).nx == 6
    with pytest.raises(ValueError, match="`jacobi` and `period`"):
        halo_orbit(MU, "L1", "northern")
    with pytest.raises(ValueError, match="`family`"):
        halo_orbit(MU, "L1", "up", jacobi=3.1)
    _, c1 = cr3bp_libration(MU, "L1")
    with pytest.raises(ValueError, match="`jacobi`"):
        halo_orbit(MU, "L1", "northern", jacobi=c1 + 0.01)
    assert "C(L1)" in cr3bp_halo(jacobi=c1 + 0.01).orbit.no_orbit


def test_halo_jacobi_above_the_branch_point_has_no_orbit():
    bp = halo_branch_point(MU, "L1")
    with pytest.raises(ValueError, match="`jacobi`"):
        halo_orbit(MU, "L1", "northern", jacobi=bp.value + 2e-3)
    # the builder (command line): no orbit, with the reason, and no solve attempted
    sol = FourierCollocation(points=21).solve(cr3bp_halo(MU, "L1", "northern", jacobi=bp.value + 2e-3))
    assert not sol.success and sol.status == "not attempted" and "`jacobi`" in sol.reason


def test_stability_indices_of_a_lyapunov_orbit():
    # in-plane unstable pair and vertical pair of a spatial L1 Lyapunov orbit (elliptic above C_b)
    s = FourierCollocation(points=61).solve(cr3bp_lyapunov(jacobi=3.18, spatial=True))
    nu = stability_indices(floquet_multipliers(s))
    x0, T = lyapunov_initial_state(MU, "L1", 3.18)
    assert nu[0] > 100
    assert nu[1] == pytest.approx(np.trace(vertical_monodromy(MU, x0, T)) / 2, abs=1e-8)
