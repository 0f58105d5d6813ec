"""Symbolic grid formulas of the representation objects (what the transcriptions use) against
closed forms: eq. 42 / 48 grid velocities and the velocity-based scheme's RK4 step."""
import casadi as ca
import numpy as np
import pytest

from spectraltraj.basis import make_basis
from spectraltraj.interpolation import grid_velocity
from spectraltraj.interpolation.representation import (MatrixMetric, QuaternionMetric, VelocityBased,
                                                       velocity_sample_offsets)
from spectraltraj.kinematics import exp_so3, param_to_matrix

A = np.array([0.7, -0.4, 1.1])
B = np.array([-0.5, 0.9, 0.3])


def field(t):
    """Analytic rotation field R(t) = exp(A sin t) exp(B t^2), shape (..., 3, 3)."""
    t = np.asarray(t, float)
    return exp_so3(np.sin(t)[..., None] * A) @ exp_so3((t ** 2)[..., None] * B)


def omega_fd(t, h=1e-5):
    """Body angular velocity axial(R^T R') by central differences (error ~1e-10)."""
    R = field(t)
    dR = (field(t + h) - field(t - h)) / (2 * h)
    W = np.swapaxes(R, -1, -2) @ dR
    return 0.5 * np.stack([W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0],
                           W[..., 1, 0] - W[..., 0, 1]], axis=-1)


def _grid(rep, D, R):
    return rep.grid_velocity_numeric(rep.encode(R), D)


@pytest.mark.parametrize("grid", ["cgl", "lgl"])
def test_grid_omega_matrix_converges_to_analytic_field(grid):
    errs = []
    for N in (8, 12, 16, 20):
        b = make_basis(grid, N, interval=(0.0, 1.5))
        w = _grid(MatrixMetric(), b.D, field(b.nodes))
        errs.append(np.max(np.abs(w - omega_fd(b.nodes))))
    assert errs[-1] < 1e-8
    assert all(e1 < e0 / 10 for e0, e1 in zip(errs, errs[1:])), errs


@pytest.mark.parametrize("grid", ["cgl", "lgl"])
def test_grid_omega_quaternion_converges_to_analytic_field(grid):
    errs = []
    for N in (6, 9, 12, 15):
        b = make_basis(grid, N, interval=(0.0, 1.5))
        w = _grid(QuaternionMetric(), b.D, field(b.nodes))
        errs.append(np.max(np.abs(w - omega_fd(b.nodes))))
    assert errs[-1] < 1e-8
    assert all(e1 < e0 / 10 for e0, e1 in zip(errs, errs[1:])), errs


def test_symbolic_equals_numeric_closed_forms_on_coarse_grid():
    # far from convergence (N = 4, large motion) the symbolic eqs. 42 / 48 still equal the
    # interpolation layer's numeric closed forms exactly
    b = make_basis("cgl", 4, interval=(0.0, 3.0))
    R = field(b.nodes)
    wm = _grid(MatrixMetric(), b.D, R)
    np.testing.assert_allclose(wm, grid_velocity(b.D, R, scheme="matrix"), atol=1e-12)
    wq = _grid(QuaternionMetric(), b.D, R)
    np.testing.assert_allclose(wq, grid_velocity(b.D, R, scheme="quaternion"), atol=1e-12)
    # eq. 48 differs from eq. 42 by the factor s_jk,0 (not a rescaling of the same numbers)
    assert np.max(np.abs(wm - wq)) > 1e-3


def test_grid_omega_matrix_sparsity_is_linear_dense_plus_local():
    # omega_j depends on all R_k (dense D) but only bilinearly: the Hessian w.r.t. R_k, R_l
    # (k, l != j) vanishes, so the transcription's Hessian stays node-local per row
    n = 6
    As = ca.MX.sym("R", 9, n)
    f = ca.Function("g", [As], [MatrixMetric().grid_velocity(As, make_basis("lgl", n - 1).D)]).expand()
    Rs = ca.SX.sym("R", 9, n)
    w0 = f(Rs)[0, 2]                      # omega_2, x component
    H = ca.hessian(w0, ca.vec(Rs))[0]
    sp = np.array(ca.DM(H.sparsity(), 1).full()) != 0
    node = np.repeat(np.arange(n), 9)
    rows, cols = np.nonzero(sp)
    assert np.all((node[rows] == 2) | (node[cols] == 2))


def _step(steps):
    return VelocityBased(steps=steps).step_function()


def test_velocity_step_fourth_order_on_analytic_field():
    ta, tb = 0.2, 0.5
    errs = []
    for steps in (2, 4, 8):
        pts = ta + (tb - ta) * velocity_sample_offsets("rk4", steps, 1)
        p = np.asarray(_step(steps)(omega_fd(pts).T, tb - ta)).reshape(3)
        R_b = field(ta) @ np.asarray(param_to_matrix(p, "tangent", 2))
        errs.append(np.max(np.abs(R_b - field(tb))))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((rates > 3.5) & (rates < 4.6)), (errs, rates)
    assert errs[-1] < 1e-7


def test_velocity_step_constant_rate():
    # constant omega: exact relative rotation exp(omega dt); RK4 with 16 steps to 1e-11
    w = np.array([0.3, -1.2, 0.8])
    p = np.asarray(_step(16)(np.tile(w[:, None], (1, 33)), 0.9)).reshape(3)
    np.testing.assert_allclose(np.asarray(param_to_matrix(p, "tangent", 2)), exp_so3(0.9 * w), atol=1e-10)
    assert velocity_sample_offsets("rk4", 2, 1).tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_bad_arguments():
    As = ca.MX.sym("A", 9, 3)
    with pytest.raises(ValueError, match="`D`"):
        MatrixMetric().grid_velocity(As, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="`D`"):
        QuaternionMetric().grid_velocity(ca.MX.sym("Q", 4, 3), np.zeros(3))
    with pytest.raises(ValueError, match="`steps`"):
        VelocityBased(steps=0)
    with pytest.raises(ValueError, match="`steps`"):
        velocity_sample_offsets("rk4", 0, 1)
