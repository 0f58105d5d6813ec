"""Multivariable (tensor-product) bases, paper eq. (100)."""
from __future__ import annotations

import numpy as np

__all__ = ["TensorProductBasis"]


class TensorProductBasis:
    """Tensor product ``I_k(η) = I_{k1}(η_1) ⋯ I_{kℓ}(η_ℓ)`` of 1-D bases (eq. 100).

    Parameters
    ----------
    *bases : 1-D basis objects (``.n``, ``.nodes``, ``.interpolation_matrix``)

    Attributes
    ----------
    n : int
        ``Π n_i`` grid points, flattened in C order (last variable fastest).
    nodes : (n, ℓ) ndarray
        The grid points.
    dim : int
        ``ℓ``.

    Every scheme of §5 applies unchanged with these weights; the velocity-based scheme of §6
    does not (it would need a PDE).
    """

    periodic = False

    def __init__(self, *bases):
        if len(bases) < 1:
            raise ValueError("Expected at least one basis for `TensorProductBasis`")
        self.bases = tuple(bases)
        self.dim = len(bases)
        self.n = int(np.prod([b.n for b in bases]))
        grids = np.meshgrid(*[np.asarray(b.nodes, float) for b in bases], indexing="ij")
        self.nodes = np.stack([g.reshape(-1) for g in grids], axis=-1)

    def __repr__(self):
        return f"TensorProductBasis({', '.join(repr(b) for b in self.bases)})"

    def interpolation_matrix(self, eta, derivative=0):
        """Weights ``I_k(η)`` (or partial derivatives) at points ``eta``.

        Parameters
        ----------
        eta : (m, ℓ) array_like
        derivative : int or sequence of ℓ ints
            Derivative order per variable; ``0`` means none.

        Returns
        -------
        (m, n) ndarray
        """
        x = np.asarray(eta, dtype=float)
        if x.ndim == 1 and self.dim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(f"Expected `eta` to have shape (m, {self.dim}), got {x.shape}")
        if np.isscalar(derivative) or np.ndim(derivative) == 0:
            if int(derivative) != 0:
                raise ValueError("Expected `derivative` to be a sequence of "
                                 f"{self.dim} orders for a tensor-product basis, got {derivative!r}")
            derivative = (0,) * self.dim
        derivative = tuple(int(d) for d in derivative)
        if len(derivative) != self.dim:
            raise ValueError(f"Expected `derivative` to have {self.dim} entries, got {derivative!r}")
        W = np.ones((x.shape[0], 1))
        for i, b in enumerate(self.bases):
            Wi = b.interpolation_matrix(x[:, i], derivative=derivative[i])
            W = (W[:, :, None] * Wi[:, None, :]).reshape(x.shape[0], -1)
        return W
