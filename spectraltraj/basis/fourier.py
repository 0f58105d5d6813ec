"""Fourier (trigonometric) basis on one period (paper appendix D.2, eqs. 84–88, 92)."""
from __future__ import annotations

import numpy as np

from ._common import Basis, as_values, check_positive, check_size, readonly

_EPS = np.finfo(float).eps


class Fourier(Basis):
    r"""Trigonometric interpolation through M equispaced points of one period.

    Nodes ``eta_j = T j / M``, j = 0..M-1 (``xi = 2 pi eta / T``, ``mu = T / (2 pi)``).

    Parameters
    ----------
    M : int
        Number of points (M >= 1), odd or even.
    period : float, optional
        Period T > 0, default ``2 pi``.

    Notes
    -----
    * Even M: the interpolant keeps the harmonics ``|l| < M/2`` and the
      Nyquist term ``c_{M/2} cos(M xi / 2)`` (the two aliases ``±M/2`` with
      weight 1/2 each), i.e. paper eq. 88, ``I_k = sin(M x / 2) / (M tan(x / 2))``.
      Odd M: the standard ``I_k = sin(M x / 2) / (M sin(x / 2))``.
      Values use Henrici's barycentric form (``cot`` resp. ``csc`` kernel).
    * ``D`` is eq. 92 (``cot`` even, ``csc`` odd), times ``2 pi / T``.
      Derivatives at arbitrary points: ``I^{(d)}(eta) = I(eta) D^d`` plus,
      for even M, the derivative of the Nyquist cosine (which ``D`` cannot see
      because ``sin(M xi / 2)`` vanishes on the grid).  Accordingly
      ``differentiation_matrix(k)`` is the exact k-th derivative of the
      interpolant at the nodes: ``D^k`` for odd M or odd k, ``D^k`` plus the
      Nyquist term ``(-1)^(k/2) (M w / 2)^k (-1)^(i+j) / M`` for even M and even k.
    * ``B`` (normalisation): the **zero-mean periodic antiderivative of the
      zero-mean part** of the interpolant, i.e. the Fourier multiplier
      ``1 / (i l omega)`` for ``0 < |l| < M/2`` and 0 for ``l = 0`` and the
      Nyquist mode (whose antiderivative vanishes on the grid).  Hence
      ``D @ B = B @ D = I - P`` with ``P`` the projection onto the mean (and,
      for even M, the Nyquist mode ``(-1)^j``).  ``B`` is circulant.
    * Coefficients (real, along axis 0): ``[a_0, a_1, b_1, ..., a_K, b_K]``
      and for even M a last entry ``a_{M/2}``, with
      ``p(eta) = a_0 + sum_l (a_l cos(l w eta) + b_l sin(l w eta)) + a_{M/2} cos(M w eta / 2)``,
      ``w = 2 pi / T``, ``K = (M - 1) // 2``.
    * Evaluation points are wrapped into the period (no range error).
    """

    kind = "fourier"
    periodic = True

    def __init__(self, M, period=2 * np.pi):
        self.M = check_size(M, "M", minimum=1)
        self.period = check_positive(period, "period")
        self._key = (self.M, self.period)
        self.interval = (0.0, self.period)
        self.mu = self.period / (2 * np.pi)
        self.nodes = readonly(self.period * np.arange(self.M) / self.M)
        self.weights = readonly(np.full(self.M, self.period / self.M))

    @classmethod
    def _from_key(cls, key):
        return cls(*key)

    @property
    def n(self):
        """Number of grid points, M."""
        return self.M

    @property
    def even(self):
        return self.M % 2 == 0

    # ---- operators
    def _circulant(self, col):
        j = np.arange(self.M)
        return col[(j[:, None] - j[None, :]) % self.M]

    def _build(self, name):
        M, w = self.M, 2 * np.pi / self.period
        if name == "D":
            r = np.arange(M)
            col = np.zeros(M)
            half = np.pi * r[1:] / M
            sign = np.where(r[1:] % 2 == 0, 1.0, -1.0)
            col[1:] = 0.5 * w * sign * (np.cos(half) / np.sin(half) if self.even else 1.0 / np.sin(half))
            col[1:] = 0.5 * (col[1:] - col[:0:-1])  # exactly antisymmetric
            return self._circulant(col)
        if name == "B":
            l = np.fft.fftfreq(M, d=1.0 / M)
            mult = np.zeros(M, dtype=complex)
            band = (l != 0) & (np.abs(l) < M / 2)
            mult[band] = 1.0 / (1j * w * l[band])
            col = np.fft.ifft(mult).real  # column 0 = B e_0
            col[1:] = 0.5 * (col[1:] - col[:0:-1])  # exactly antisymmetric
            col[0] = 0.0
            return self._circulant(col)
        if name.startswith("P"):  # P{k} = D^k: the band-limited part of the k-th derivative
            k = int(name[1:])
            return self.D if k == 1 else self.D @ self._op(f"P{k - 1}")
        if name.startswith("D"):  # D{k}: k-th derivative of the interpolant at the nodes
            k = int(name[1:])
            D = self._op(f"P{k}")
            if self.even and k % 2 == 0:  # Nyquist cosine: (-1)^(k/2) q^k (-1)^j at the nodes
                sign = np.where(np.arange(M) % 2 == 0, 1.0, -1.0)
                q = np.pi * M / self.period
                D = D + (-1) ** (k // 2) * q ** k * np.outer(sign, sign) / M
            return D
        raise KeyError(name)

    def _matrix(self, x, d):
        M = self.M
        s = (x / self.period) * M  # position in grid units
        tol = 8 * _EPS * np.maximum(1.0, np.abs(s))[:, None]
        s = s - M * np.floor((s + 0.5) / M)  # wrapped into [-1/2, M - 1/2)
        # no further reduction: for odd M the csc kernel is 2 pi antiperiodic in x
        r = s[:, None] - np.arange(M)[None, :]
        hit = np.abs(r) <= tol
        half = np.pi * r / M
        sign = np.where(np.arange(M) % 2 == 0, 1.0, -1.0)[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            kern = np.cos(half) / np.sin(half) if self.even else 1.0 / np.sin(half)
            W = sign * kern
        rows = hit.any(axis=1)
        W[rows] = hit[rows].astype(float)
        W[~rows] /= W[~rows].sum(axis=1, keepdims=True)
        if d == 0:
            return W
        L = W @ (self.D if d == 1 else self._op(f"P{d}"))
        if self.even:
            # derivative of c_{M/2} cos(M w eta / 2), c_{M/2} = (1/M) sum_k (-1)^k f_k
            q = np.pi * M / self.period  # M w / 2
            phase = q * x + 0.5 * np.pi * d
            nyq = q ** d * np.cos(phase)
            L = L + np.outer(nyq, sign[0] / M)
        return L

    # ---- coefficients
    def to_coefficients(self, values):
        """Real Fourier coefficients along axis 0 (layout in the class notes).

        Parameters
        ----------
        values : (M, ...) array_like

        Returns
        -------
        (M, ...) ndarray
        """
        v = as_values(values, self.M)
        F = np.fft.rfft(v, axis=0) / self.M
        c = np.empty(v.shape)
        K = (self.M - 1) // 2
        c[0] = F[0].real
        c[1:2 * K + 1:2] = 2.0 * F[1:K + 1].real
        c[2:2 * K + 1:2] = -2.0 * F[1:K + 1].imag
        if self.even:
            c[-1] = F[self.M // 2].real
        return c

    def from_coefficients(self, c):
        """Node values of the real Fourier series ``c``; inverse of :meth:`to_coefficients`."""
        c = as_values(c, self.M, "c")
        K = (self.M - 1) // 2
        F = np.zeros((self.M // 2 + 1,) + c.shape[1:], dtype=complex)
        F[0] = c[0]
        F[1:K + 1] = 0.5 * (c[1:2 * K + 1:2] - 1j * c[2:2 * K + 1:2])
        if self.even:
            F[self.M // 2] = c[-1]
        return np.fft.irfft(F * self.M, n=self.M, axis=0)
