"""Tests of tensor-product interpolation (paper eq. 100)."""
import numpy as np
import pytest

from spectraltraj.basis import (BSpline, Chebyshev, Fourier, Legendre, TensorProduct, tensor_interpolate,
                                tensor_interpolation_matrix)

BASES = (Chebyshev(12, interval=(0, 1)), Fourier(16, period=2 * np.pi), BSpline(10, interval=(-1, 2)))


def _f(x, y, z):
    # in the span of each factor: degree 3 in x (<= 12), band 2 in y (< 8), cubic in z
    return np.stack([x ** 3 * np.cos(2 * y) * (z ** 2 - z), np.sin(y) + x * z], axis=-1)


def _grid_values(bases):
    return _f(*np.meshgrid(*(b.nodes for b in bases), indexing="ij"))


def test_scattered_and_grid_evaluation_exact_in_the_product_space():
    v = _grid_values(BASES)
    pts = np.random.default_rng(0).uniform([0, -3, -1], [1, 9, 2], (60, 3))
    r = tensor_interpolate(BASES, v, pts)
    assert r.shape == (60, 2)
    np.testing.assert_allclose(r, _f(*pts.T), atol=1e-14)
    axes = [np.linspace(0, 1, 4), np.linspace(0, 6, 5), np.linspace(-1, 2, 3)]
    g = tensor_interpolate(BASES, v, axes, grid=True)
    assert g.shape == (4, 5, 3, 2)
    np.testing.assert_allclose(g, _f(*np.meshgrid(*axes, indexing="ij")), atol=1e-14)


def test_weights_are_kronecker_products_and_a_partition_of_unity():
    v = _grid_values(BASES).reshape(-1, 2)
    pts = np.random.default_rng(1).uniform([0, 0, -1], [1, 6, 2], (25, 3))
    W = tensor_interpolation_matrix(BASES, pts)
    assert W.shape == (25, 13 * 16 * 11)
    np.testing.assert_allclose(W.sum(axis=1), 1, atol=1e-13)
    np.testing.assert_allclose(W @ v, tensor_interpolate(BASES, _grid_values(BASES), pts), atol=1e-14)
    # row q is kron(I(x_q), I(y_q), I(z_q))
    q = 7
    rows = [b.interpolation_matrix(pts[q, i])[0] for i, b in enumerate(BASES)]
    np.testing.assert_allclose(W[q], np.kron(np.kron(rows[0], rows[1]), rows[2]), atol=0)
    # cardinality at the tensor nodes
    X = np.stack(np.meshgrid(*(b.nodes for b in BASES[:2]), indexing="ij"), -1).reshape(-1, 2)
    np.testing.assert_allclose(tensor_interpolation_matrix(BASES[:2], X), np.eye(13 * 16), atol=1e-13)
    axes = [np.array([0.2, 0.9]), np.array([1.0, 2.0, 3.0])]
    np.testing.assert_allclose(tensor_interpolation_matrix(BASES[:2], axes, grid=True),
                               np.kron(BASES[0].interpolation_matrix(axes[0]),
                                       BASES[1].interpolation_matrix(axes[1])), atol=0)


def test_partial_derivatives():
    v = _grid_values(BASES)
    pts = np.random.default_rng(2).uniform([0, 0, -1], [1, 6, 2], (40, 3))
    x, y, z = pts.T
    d = tensor_interpolate(BASES, v, pts, derivative=(1, 0, 1))
    np.testing.assert_allclose(d[:, 0], 3 * x ** 2 * np.cos(2 * y) * (2 * z - 1), atol=1e-12)
    np.testing.assert_allclose(d[:, 1], 1.0, atol=1e-12)
    dy = tensor_interpolate(BASES, v, pts, derivative=(0, 1, 0))
    np.testing.assert_allclose(dy[:, 1], np.cos(y), atol=1e-12)


def test_spectral_convergence_in_2d():
    f = lambda x, y: np.exp(np.sin(x)) / (1 + y ** 2)
    pts = np.random.default_rng(3).uniform([0, -1], [2 * np.pi, 1], (200, 2))
    errs = []
    for n in (8, 16, 32):
        bases = (Fourier(n), Legendre(n))
        v = f(*np.meshgrid(bases[0].nodes, bases[1].nodes, indexing="ij"))
        errs.append(np.abs(tensor_interpolate(bases, v, pts) - f(*pts.T)).max())
    assert errs[2] < 1e-12 and errs[1] < 1e-2 * errs[0] and errs[2] < 1e-4 * errs[1]


def test_errors():
    v = _grid_values(BASES)
    with pytest.raises(ValueError, match="`points`.*shape"):
        tensor_interpolate(BASES, v, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="`values`"):
        tensor_interpolate(BASES, v[:3], np.zeros((5, 3)))
    with pytest.raises(ValueError, match="`derivative`"):
        tensor_interpolate(BASES, v, np.zeros((5, 3)), derivative=(1, 0))
    with pytest.raises(ValueError, match="`eta`.*5.0"):
        tensor_interpolate(BASES, v, np.array([[5.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="`bases`"):
        tensor_interpolate([1, 2], v, np.zeros((5, 2)))


def test_tensor_product_basis_object():
    tp = TensorProduct(BASES)
    assert tp.dim == 3 and tp.n == 13 * 16 * 11 and tp.nodes.shape == (tp.n, 3)
    v = _grid_values(BASES)
    np.testing.assert_allclose(v.reshape(tp.n, 2), _f(*tp.nodes.T), atol=0)
    pts = np.random.default_rng(5).uniform([0, 0, -1], [1, 6, 2], (30, 3))
    np.testing.assert_allclose(tp.interpolation_matrix(pts) @ v.reshape(tp.n, 2), _f(*pts.T), atol=1e-14)
    dz = tp.interpolation_matrix(pts, derivative=(0, 0, 1)) @ v.reshape(tp.n, 2)
    np.testing.assert_allclose(dz[:, 1], pts[:, 0], atol=1e-12)
    # product quadrature over [0, 1] x [0, 2 pi) x [-1, 2]: int (sin y + x z) = 2 pi * (1/2) * (3/2)
    x, y, z = tp.nodes.T
    exact = 2 * np.pi * 0.5 * 1.5
    np.testing.assert_allclose(tp.weights @ (np.sin(y) + x * z), exact, rtol=1e-13)
