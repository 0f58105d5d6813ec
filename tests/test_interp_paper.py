"""The paper's examples (§7): exact fields, convergence rates, the periodic-quaternion issue, CLI."""
import json
import subprocess
import sys

import numpy as np
import pytest

from problems.paper_cases import error_measures, fitted_rate, get_case, run
from spectraltraj.basis import BSpline, Fourier
from spectraltraj.interpolation import interpolate
from spectraltraj.interpolation._common import node_quaternions
from spectraltraj.kinematics import axial, log_so3

from test_interp_schemes import build, exact_velocities, smooth_field


@pytest.mark.parametrize("name", ["helix", "periodic-rotation", "periodic-motion"])
def test_exact_fields_against_finite_differences(name):
    c = get_case(name)
    eta = np.linspace(0.05, 0.95, 9) * c.T
    h = 1e-5 * c.T
    R = c.rotation(eta)
    assert np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max() < 1e-14
    assert np.abs(np.linalg.det(R) - 1).max() < 1e-14
    Rp = (c.rotation(eta + h) - c.rotation(eta - h)) / (2 * h)
    w = axial(np.swapaxes(R, 1, 2) @ Rp)
    assert np.abs(w - c.angular_velocity(eta)).max() < 1e-6 * np.abs(w).max()
    if c.is_motion:
        rp = (c.position(eta + h) - c.position(eta - h)) / (2 * h)
        assert np.abs(np.einsum("nji,nj->ni", R, rp) - c.velocity(eta)).max() < 1e-7
    if c.periodic:
        assert np.abs(c.rotation(np.array([0.0])) - c.rotation(np.array([c.T]))).max() < 1e-12


def test_helix_twist_curvature_ranges():
    """EQUATIONS.md §7.1: τ ∈ [0.33, 1.04], κ ∈ [0.35, 0.67] (fits the axis of Fig. 3)."""
    c = get_case("helix")
    tau, kappa = c.twist_curvature(np.linspace(0, c.T, 4001))
    assert abs(tau.min() - 0.33) < 0.005 and abs(tau.max() - 1.04) < 0.01
    assert abs(kappa.min() - 0.35) < 0.01 and abs(kappa.max() - 0.67) < 0.01
    # a global problem: the frame turns about 1.5 times; some frames are ~π apart
    R = c.rotation(np.linspace(0, c.T, 61))
    ang = np.linalg.norm(log_so3(np.swapaxes(R[0], 0, 1) @ R), axis=1)
    assert ang.max() > 3.0


def test_error_measure_quadrature():
    """Eq. 67 as printed weighs with 1/√(1-ξ²): a constant error c gives c √(π/2)."""
    from problems.paper_cases import fine_grid
    _, w = fine_grid(8, (0.0, 1.0), periodic=False, quadrature="paper")
    assert abs(np.sqrt(w.sum()) - np.sqrt(np.pi / 2)) < 1e-14
    _, w = fine_grid(8, (0.0, 1.0), periodic=False, quadrature="uniform")
    assert abs(w.sum() - 1.0) < 1e-14
    c = get_case("periodic-motion")
    b = Fourier(16, period=c.T)
    f = interpolate(b, **{k: v for k, v in c.samples(b.nodes).items()
                          if k in ("nodes", "positions")})
    e = error_measures(c, f, 16)
    assert set(e) == {"E_R", "E_omega", "E_r", "E_v"} and all(v > 0 for v in e.values())


def _rates(kind, scheme, Ns):
    eta = np.linspace(0, 3, 3001)
    R, r = smooth_field(eta)
    w, v = exact_velocities(eta)
    E = []
    for N in Ns:
        f, *_ = build(BSpline(N, interval=(0.0, 3.0)), scheme)
        ev = f.evaluate(eta)
        E.append([np.sqrt(np.mean(np.sum((ev.rotation - R) ** 2, (1, 2)))),
                  np.sqrt(np.mean(np.sum((ev.angular_velocity - w) ** 2, 1))),
                  np.sqrt(np.mean(np.sum((ev.position - r) ** 2, 1))),
                  np.sqrt(np.mean(np.sum((ev.velocity - v) ** 2, 1)))])
    E = np.array(E)
    return np.log(E[0] / E[1]) / np.log(Ns[1] / Ns[0])


def test_bspline_rates_metric_scheme_match_cubic_theory():
    """Cubic spline interpolation: O(h⁴) values, O(h³) first derivatives (asymptotically)."""
    rR, rw, rr, rv = _rates("bspline", "matrix", (40, 80))
    assert abs(rR - 4) < 0.3 and abs(rr - 4) < 0.3
    assert abs(rw - 3) < 0.3 and abs(rv - 3) < 0.3


def test_bspline_rates_velocity_scheme_one_order_more():
    """Velocity interpolated with O(h⁴), orientation integrated over one interval: O(h⁵)."""
    rR, rw, rr, rv = _rates("bspline", "velocity", (40, 80))
    assert abs(rR - 5) < 0.3 and abs(rr - 5) < 0.3
    assert abs(rw - 4) < 0.3 and abs(rv - 4) < 0.3


@pytest.mark.parametrize("name,kind", [("helix", "chebyshev"), ("periodic-rotation", "fourier")])
def test_spectral_geometric_decay(name, kind):
    """E ~ ρ^(-N): log E(N)/E(2N) roughly doubles with N (faster than any algebraic rate)."""
    c = get_case(name)
    E = [run(c, kind, "matrix", N)["E_R"] for N in (8, 16, 32)]
    l1, l2 = np.log(E[0] / E[1]), np.log(E[1] / E[2])
    assert l2 > 1.5 * l1 > 0
    assert l2 / np.log(2) > 5        # local algebraic rate above 5 already at N = 16-32


def test_periodic_quaternion_signs():
    """§7.2 Fig. 8: Klumpp-Shepperd signs jump near φ ≈ 3π/2 (periodic but discontinuous);
    continuous signs are not periodic: ê(T) = −ê(0)."""
    c = get_case("periodic-rotation")
    t = np.linspace(0, c.T, 721)
    Q = node_quaternions(c.rotation(t), "extracted")
    jumps = np.flatnonzero(np.sum(np.abs(np.diff(Q, axis=0)), 1) > 0.5)
    assert len(jumps) == 1
    phi = c.Omega * t[jumps[0]]
    assert abs(phi / np.pi - 1.46) < 0.03
    assert np.abs(Q[0] - Q[-1]).max() < 1e-12
    Qc = node_quaternions(c.rotation(t), "continuous")
    assert np.abs(Qc[-1] + Qc[0]).max() < 1e-12


def test_periodic_quaternion_worse_than_matrix():
    """Fig. 11: on the double period the quaternion metric is clearly less accurate; and the
    two sign choices on T both break spectral convergence."""
    c = get_case("periodic-rotation")
    m = run(c, "fourier", "matrix", 32)["E_R"]
    q2 = run(c, "fourier", "quaternion", 32)["E_R"]
    qc = run(c, "fourier", "quaternion", 32, quaternion_mode="continuous")["E_R"]
    qe = run(c, "fourier", "quaternion", 32, quaternion_mode="extracted")["E_R"]
    assert q2 > 100 * m
    assert qc > 10 * q2 and qe > 10 * q2


def test_fitted_rate():
    Ns = [8, 16, 32]
    assert abs(fitted_rate(Ns, [1.0 / n ** 4 for n in Ns]) - 4) < 1e-12
    assert fitted_rate(Ns, [None, None, 1e-3]) is None


def _cli(*args):
    # through spectraltraj.cli.main
    code = "import sys; from spectraltraj.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, "interp", *args],
                          capture_output=True, text=True)


def test_cli_json_and_plot(tmp_path):
    js, png = tmp_path / "out.json", tmp_path / "out.png"
    p = _cli("--case", "periodic-motion", "--basis", "bspline", "--scheme", "matrix",
             "--nodes", "16,32", "--json", str(js), "--plot", str(png))
    assert p.returncode == 0, p.stderr
    out = json.loads(js.read_text())
    assert set(out) == {"case", "basis", "scheme", "results", "rates"}
    assert [r["nodes"] for r in out["results"]] == [16, 32]
    assert set(out["rates"]) == {"E_R", "E_omega", "E_r", "E_v"}
    ref = run(get_case("periodic-motion"), "bspline", "matrix", 32)
    assert out["results"][1]["E_R"] == pytest.approx(ref["E_R"], rel=1e-12)
    assert png.stat().st_size > 1000
    assert "rate" in p.stdout


def test_cli_rotation_case_nulls(tmp_path):
    js = tmp_path / "o.json"
    p = _cli("--case", "periodic-rotation", "--basis", "fourier", "--scheme", "velocity",
             "--nodes", "8", "--json", str(js))
    assert p.returncode == 0, p.stderr
    out = json.loads(js.read_text())
    assert out["results"][0]["E_r"] is None and out["rates"]["E_v"] is None


@pytest.mark.parametrize("args,word", [
    (["--case", "helx", "--basis", "bspline", "--scheme", "matrix"], "periodic-motion"),
    (["--case", "helix", "--basis", "cheb", "--scheme", "matrix"], "legendre"),
    (["--case", "helix", "--basis", "bspline", "--scheme", "slerp"], "geodesic"),
    (["--case", "helix", "--basis", "fourier", "--scheme", "matrix"], "periodic"),
    (["--case", "helix", "--basis", "bspline", "--scheme", "matrix", "--nodes", "8,x"], "integers"),
])
def test_cli_usage_errors(args, word):
    p = _cli(*args)
    assert p.returncode == 2
    assert word in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_cli_reports_failure():
    p = _cli("--case", "helix", "--basis", "chebyshev", "--scheme", "geodesic", "--nodes", "8")
    assert p.returncode == 1
    assert "too far apart" in p.stdout and "Traceback" not in p.stderr
