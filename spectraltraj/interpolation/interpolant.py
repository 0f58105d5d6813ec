"""Public entry points: :func:`interpolate`, :class:`Interpolant`, :func:`average`,
:func:`grid_velocity`."""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from spectraltraj.kinematics import axial, log_so3, matrix_to_quat, quat_conj, quat_mul
from spectraltraj.kinematics import dual as K

from ._common import (InterpolationError, align_signs, motion_nodes, node_quaternions,
                      position_of)
from ._evaluate import weights
from .schemes import ModifiedVector, matrix_kernel, quaternion_kernel, vector_kernel
from .velocity import VelocityField

__all__ = ["SCHEMES", "METRICS", "interpolate", "Interpolant", "Evaluation", "average",
           "grid_velocity"]

#: Interpolation schemes (paper §5.1-5.4 and §6).
SCHEMES = ("matrix", "quaternion", "vector", "geodesic", "velocity")
#: Averaging metrics.
METRICS = ("matrix", "quaternion", "vector", "geodesic")

_VECTOR_DEFAULT = ("tangent", 4)


class Evaluation(NamedTuple):
    """Interpolated quantities at the points ``eta`` (``m`` points)."""

    rotation: np.ndarray                        # (m, 3, 3)
    angular_velocity: Optional[np.ndarray]      # (m, 3) body frame
    position: Optional[np.ndarray]              # (m, 3) inertial (motions)
    velocity: Optional[np.ndarray]              # (m, 3) body frame Rᵀr' (motions)


def _check_scheme(scheme, valid, what="scheme"):
    if scheme not in valid:
        raise ValueError(f"Unknown {what} {scheme!r}; valid names: {', '.join(valid)}")


def _vector_options(scheme, family, m):
    if scheme == "geodesic":
        return "geodesic", 2
    if scheme == "vector":
        fam = family or _VECTOR_DEFAULT[0]
        if fam == "geodesic":
            return "geodesic", 2
        return fam, (m if m is not None else _VECTOR_DEFAULT[1])
    return family, m


class Interpolant:
    """Interpolated rotation or motion field, vectorised over the evaluation points.

    Built by :func:`interpolate`.  ``f(eta)`` → ``(m, 3, 3)``; ``f.angular_velocity(eta)`` →
    ``(m, 3)`` body-frame ``ω = axial(Rᵀ R')``; for motions ``f.position(eta)`` → ``(m, 3)``
    inertial and ``f.velocity(eta)`` → ``(m, 3)`` body-frame ``Rᵀ r'`` (the dual part of the
    dual velocity).  ``eta`` is ``(m,)`` for a 1-D basis and ``(m, ℓ)`` for a
    :class:`~spectraltraj.basis.TensorProduct`; there ``axis`` selects the
    variable of the derivative.  The last evaluation is cached, so asking for several
    quantities at the same points costs one evaluation.
    """

    def __init__(self, basis, scheme, field, *, quats=None, vel_field=None, options=None):
        self.basis = basis
        self.scheme = scheme
        self.is_motion = isinstance(field, K.Dual)
        self._field = field
        self._quats = quats
        self._vel = vel_field
        self.options = dict(options or {})
        self._cache = None

    def __repr__(self):
        kind = "motion" if self.is_motion else "rotation"
        return f"Interpolant(scheme={self.scheme!r}, {kind}, basis={self.basis!r})"

    # ---------------------------------------------------------------- evaluation
    def _points(self, eta):
        x = np.asarray(eta, dtype=float)
        dim = getattr(self.basis, "dim", 1)
        if dim == 1:
            if x.ndim == 0:
                x = x[None]
            if x.ndim != 1:
                raise ValueError(f"Expected `eta` to be a scalar or have shape (m,), got {x.shape}")
        elif x.ndim != 2 or x.shape[1] != dim:
            raise ValueError(f"Expected `eta` to have shape (m, {dim}), got {x.shape}")
        return x

    def _weights(self, x, derivative, axis):
        dim = getattr(self.basis, "dim", 1)
        if dim == 1:
            return weights(self.basis, x, derivative)
        if derivative == 0:
            return self.basis.interpolation_matrix(x)
        if not 0 <= axis < dim:
            raise ValueError(f"Expected `axis` in [0, {dim}), got {axis!r}")
        order = [0] * dim
        order[axis] = 1
        return self.basis.interpolation_matrix(x, derivative=tuple(order))

    def evaluate(self, eta, velocity=True, axis=0) -> Evaluation:
        """All interpolated quantities at ``eta`` (velocities only if ``velocity``).

        The arrays of the returned :class:`Evaluation` are read-only (they are cached)."""
        x = self._points(eta)
        key = (x.tobytes(), x.shape, axis)
        if self._cache is not None and self._cache[0] == key and (self._cache[1] or not velocity):
            return self._cache[2]
        R, v = self._kernel(x, velocity, axis)
        ev = Evaluation(
            rotation=np.asarray(K.primal(R)),
            angular_velocity=None if v is None else np.asarray(K.primal(v)),
            position=position_of(R) if self.is_motion else None,
            velocity=(np.asarray(v.dual) if (v is not None and self.is_motion) else None))
        for a in ev:
            if a is not None:
                a.flags.writeable = False          # cached: the accessors return copies
        self._cache = (key, velocity, ev)
        return ev

    def _kernel(self, x, velocity, axis):
        o = self.options
        if self.scheme == "velocity":
            R = self._vel.evaluate(x)
            return R, (self._vel.velocity(x) if velocity else None)
        W0 = self._weights(x, 0, axis)
        W1 = self._weights(x, 1, axis) if velocity else None
        if self.scheme == "matrix":
            return matrix_kernel(self._field, W0, W1, method=o.get("method", "polar"))
        if self.scheme == "quaternion":
            return quaternion_kernel(self._quats, W0, W1)
        R0 = matrix_kernel(np.asarray(K.primal(self._field)), W0)[0]
        return vector_kernel(self._field, W0, W1, family=o["family"], m=o["m"], R0=R0,
                             eta=x if x.ndim == 1 else None)

    def __call__(self, eta):
        """Interpolated rotations ``(m, 3, 3)``."""
        return self.evaluate(eta, velocity=False).rotation.copy()

    def angular_velocity(self, eta, axis=0):
        """Body-frame angular velocity (or curvature) ``axial(Rᵀ ∂R/∂η_axis)``, ``(m, 3)``."""
        return self.evaluate(eta, True, axis).angular_velocity.copy()

    def position(self, eta):
        """Inertial position ``(m, 3)`` (motions only)."""
        if not self.is_motion:
            raise ValueError("This interpolant is a rotation field: no position (pass "
                             "`positions=` to interpolate a motion)")
        return self.evaluate(eta, velocity=False).position.copy()

    def velocity(self, eta, axis=0):
        """Body-frame linear velocity ``Rᵀ ∂r/∂η_axis`` ``(m, 3)`` (motions only)."""
        if not self.is_motion:
            raise ValueError("This interpolant is a rotation field: no linear velocity (pass "
                             "`positions=` to interpolate a motion)")
        return self.evaluate(eta, True, axis).velocity.copy()

    def dual_velocity(self, eta, axis=0):
        """``(ω, Rᵀ r')`` as a :class:`~spectraltraj.kinematics.Dual` ``(m, 3)`` (motions)."""
        ev = self.evaluate(eta, True, axis)
        return K.Dual(ev.angular_velocity, ev.velocity if self.is_motion else 0 * ev.angular_velocity)


def interpolate(basis, nodes, scheme="matrix", angular_velocity=None, positions=None,
                velocities=None, *, method="polar", family=None, m=None,
                quaternion_signs="continuous", stages=4, max_step=0.25):
    """Interpolate rotations (or motions) given at the grid points of ``basis``.

    Parameters
    ----------
    basis : basis object
        Any object with ``.n``, ``.nodes`` and ``.interpolation_matrix(eta, derivative)``
        with the cardinal property: Chebyshev, Legendre, Fourier, BSpline,
        :class:`spectraltraj.basis.TensorProduct` (eq. 100; not for ``"velocity"``).
    nodes : (n, 3, 3) array_like
        Rotation matrices ``R_k`` at ``basis.nodes`` (material → inertial).
    scheme : {"matrix", "quaternion", "vector", "geodesic", "velocity"}
        * ``"matrix"`` (§5.1): closest motion to ``Σ I_k ℛ_k``; global, singularity free.
        * ``"quaternion"`` (§5.2): normalised ``Σ I_k ê_k`` (eq. 44).
        * ``"vector"`` (§5.3): Newton on ``Σ I_k r_k = 0``, parameter family ``family``
          (``"sine"`` or ``"tangent"``, default ``"tangent"``) with ``m`` (default 4);
          local use only — large relative rotations raise :class:`InterpolationError`.
        * ``"geodesic"`` (§5.4): Newton on ``Σ I_k log(S_k) = 0`` (eq. 59).
        * ``"velocity"`` (§6): interpolate the node velocities and integrate eq. 66.
    angular_velocity : (n, 3) array_like, optional
        Body-frame node angular velocities (required by ``"velocity"``).
    positions : (n, 3) array_like, optional
        Inertial node positions: the field is then a motion (dual numbers, one code path).
    velocities : (n, 3) array_like, optional
        Body-frame node linear velocities ``Rᵀ r'`` (``"velocity"`` scheme with motions).
    method : {"polar", "davenport"}
        Closest-rotation route of the matrix metric.
    family, m : str, int
        Vector-metric family and parameter; also the relative-motion parameter vector of the
        velocity scheme (default ``"geodesic"`` there).
    quaternion_signs : {"continuous", "extracted"}
        Node quaternion signs for the quaternion metric (paper §7.2, Fig. 8).
    stages, max_step : int, float
        Gauss-Legendre stages and step bound of the velocity scheme (see
        :mod:`spectraltraj.interpolation.velocity`).

    Returns
    -------
    Interpolant

    Examples
    --------
    >>> import numpy as np
    >>> from spectraltraj.basis import Chebyshev
    >>> from spectraltraj.kinematics import exp_so3
    >>> b = Chebyshev(8, interval=(0.0, 1.0))
    >>> R = exp_so3(np.outer(b.nodes, [0.0, 0.0, 1.0]))     # rotation about z, ω = (0, 0, 1)
    >>> f = interpolate(b, R, "matrix")
    >>> np.round(f.angular_velocity([0.3])[0], 12)
    array([0., 0., 1.])
    """
    _check_scheme(scheme, SCHEMES)
    n = int(basis.n)
    field = motion_nodes(nodes, positions, n=n)
    family, m = _vector_options(scheme, family, m)
    opts = {"method": method, "family": family, "m": m}
    if scheme == "quaternion":
        return Interpolant(basis, scheme, field, quats=node_quaternions(field, quaternion_signs),
                           options={"quaternion_signs": quaternion_signs})
    if scheme in ("vector", "geodesic"):
        ModifiedVector(family, m)  # validate the options early
        return Interpolant(basis, scheme, field, options=opts)
    if scheme == "velocity":
        if angular_velocity is None:
            raise ValueError("The velocity scheme needs the node angular velocities "
                             "(`angular_velocity=`, shape (n, 3))")
        w = _node_vectors(angular_velocity, n, "angular_velocity")
        vel = w
        if positions is not None:
            if velocities is None:
                raise ValueError("The velocity scheme for a motion needs the node linear "
                                 "velocities (`velocities=`, body frame, shape (n, 3))")
            vel = K.Dual(w, _node_vectors(velocities, n, "velocities"))
        vf = VelocityField(basis, field, vel, family=family or "geodesic",
                           m=m if m is not None else 2, stages=stages, max_step=max_step)
        return Interpolant(basis, scheme, field, vel_field=vf, options=opts)
    if method not in ("polar", "davenport"):
        raise ValueError(f"Unknown closest-rotation method {method!r}; valid names: polar, "
                         "davenport")
    return Interpolant(basis, scheme, field, options=opts)


def _node_vectors(x, n, name):
    a = np.asarray(x, dtype=float)
    if a.shape != (n, 3):
        raise ValueError(f"Expected `{name}` to have shape ({n}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"`{name}` contains NaN or inf")
    return a


# ---------------------------------------------------------------------------------- averaging
def average(rotations, weights=None, metric="matrix", positions=None, *, family=None, m=None,
            method="polar"):
    """Weighted average of rotations (or motions): interpolation with ``I_k = w_k / Σ w``.

    Parameters
    ----------
    rotations : (n, 3, 3) array_like
    weights : (n,) array_like, optional
        Non-negative weights (default ``1/n`` each, paper eq. 2).
    metric : {"matrix", "quaternion", "vector", "geodesic"}
        ``"matrix"``: chordal mean (Wahba / polar factor of ``Σ w_k R_k``); ``"quaternion"``:
        normalised weighted quaternion sum, signs aligned with the chordal mean;
        ``"geodesic"``: Karcher (Riemannian) mean by Newton; ``"vector"``: ``family``/``m``.
    positions : (n, 3) array_like, optional
        Node positions: the motion average (dual numbers).

    Returns
    -------
    R : (3, 3) ndarray, or ``(R, r)`` with the averaged position ``r`` (3,) for motions.
    """
    _check_scheme(metric, METRICS, "metric")
    field = motion_nodes(rotations, positions, name="rotations")
    n = np.asarray(K.primal(field)).shape[0]
    if weights is None:
        w = np.full(n, 1.0 / n)
    else:
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,):
            raise ValueError(f"Expected `weights` to have shape ({n},), got {w.shape}")
        if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError("Expected `weights` to be finite, non-negative, with a positive sum")
        w = w / w.sum()
    W0 = w[None, :]
    if metric == "matrix":
        R, _ = matrix_kernel(field, W0, method=method)
    elif metric == "quaternion":
        Rc = matrix_kernel(np.asarray(K.primal(field)), W0)[0]
        ref = matrix_to_quat(Rc)[0]
        R, _ = quaternion_kernel(align_signs(matrix_to_quat(field), reference=ref), W0)
    else:
        family, m = _vector_options(metric, family, m)
        R, _ = vector_kernel(field, W0, family=family, m=m)
    Rp = np.asarray(K.primal(R))[0]
    if isinstance(field, K.Dual):
        return Rp, position_of(R)[0]
    return Rp


# ---------------------------------------------------------------------------------- grid forms
def grid_velocity(D, nodes, scheme="matrix", positions=None, *, family=None, m=None,
                  quaternion_signs="continuous"):
    """Closed-form (dual) velocity at the grid points (paper eqs. 42, 48, 57, 64).

    Parameters
    ----------
    D : (n, n) array_like
        Differentiation matrix ``D[j, k] = I_k'(η_j)`` (e.g. ``basis.D``).
    nodes : (n, 3, 3) array_like
    scheme : {"matrix", "quaternion", "vector", "geodesic"}
    positions : (n, 3) array_like, optional

    Returns
    -------
    omega : (n, 3) ndarray, and for motions also the linear velocity ``(n, 3)``.

    Notes
    -----
    * matrix (42): ``v_j = Σ_k D_jk axial(ℛ_jᵀ ℛ_k)``;
    * quaternion (48): ``v_j = 2 Σ_k D_jk vect(ê_j^c ⊗ ê_k)``;
    * vector (57): ``v_j = (dr/dd|₀)⁻¹ Σ_k D_jk r_jk`` (``r'(0) = 1`` here);
    * geodesic (64): ``v_j = Σ_k D_jk axial log(ℛ_jᵀ ℛ_k)``.
    """
    _check_scheme(scheme, METRICS)
    D = np.asarray(D, dtype=float)
    field = motion_nodes(nodes, positions)
    n = np.asarray(K.primal(field)).shape[0]
    if D.shape != (n, n):
        raise ValueError(f"Expected `D` to have shape ({n}, {n}), got {D.shape}")
    if scheme == "quaternion":
        Q = node_quaternions(field, quaternion_signs)
        rel = quat_mul(quat_conj(Q)[:, None], Q[None, :])
        vec = 2.0 * K.vec(K.comps(rel, 4)[1:])
    else:
        S = K.matmul(K.transpose(field)[:, None], field[None, :])
        if scheme == "matrix":
            vec = axial(S)
        else:
            fam, mm = _vector_options(scheme, family, m)
            vec, _ = ModifiedVector(fam, mm).vector_and_jacobian(log_so3(S))
    v = _rowsum(D, vec)
    if isinstance(v, K.Dual):
        return np.asarray(v.primal), np.asarray(v.dual)
    return np.asarray(v)


def _rowsum(D, X):
    if isinstance(X, K.Dual):
        return K.Dual(np.einsum("jk,jki->ji", D, X.primal), np.einsum("jk,jki->ji", D, X.dual))
    return np.einsum("jk,jki->ji", D, X)
