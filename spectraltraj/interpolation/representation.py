"""Representations of a rigid body: each of the paper's schemes as one object.

A transcription plans a body's attitude (SO(3)) or pose (SE(3)) through a
:class:`Representation`.  One object per scheme, with one interface; the motion
(SE(3)) variant of every scheme is the rotation code applied to dual numbers
(principle of transference), selected by ``motion=True``:

======================  ======  =========================================================
class                   kind    decision data per node and kinematic constraints
======================  ======  =========================================================
QuaternionKinematics    state   q (4) [dual quaternion q̂ (8)] collocated as states,
                                ``q̂' = ½ q̂ ⊗ ω̂`` (the baseline; motion: ``"dualquat"``)
QuaternionPosition      state   q (4) and r (3) as states, ``q' = ½ q ⊗ ω``, ``r' = R v``
                                (``"quaternion+position"``: rotation plus displacement)
MatrixMetric            grid    R (9) [+ r (3)], RᵀR = I; grid velocity eq. 42 on dual
                                matrices ``ω̂_j = axial(ℛ_jᵀ Σ_k D_jk ℛ_k)``
QuaternionMetric        grid    unit q (4) [+ r]; eq. 48 ``ω̂_j = 2 vect(ê_j^c ⊗ Σ D_jk ê_k)``
VectorMetric            grid    unit q (4) [+ r]; eq. 57 ``ω̂_j = Σ_k D_jk r̂(φ̂_jk)``
Geodesic                grid    as VectorMetric with ``r(d) = d`` (eq. 64)
VelocityBased           link    unit q (4) [+ r]; ω̂ interpolated by the basis, relative
                                motion of every interval integrated (eq. 66) and imposed
                                as ``axial(ℛ(p̂)ᵀ ℛ_kᵀ ℛ_{k+1}) = 0``
======================  ======  =========================================================

Kinds, as a transcription uses them:

* ``state``: the rows are appended to the state vector; :meth:`rate` is their
  right-hand side.
* ``grid``: node variables; ``h ω̂(t_j) = grid_velocity(A, D)_j`` at every node
  (:meth:`grid_velocity`, dense part linear where the scheme allows it).
* ``link``: node variables plus the twist at the integrator's sample points of
  every interval (tied to the node twists by the interpolation matrix);
  :meth:`link` is the interval residual.

Every symbolic method takes one node (CasADi column vectors) and is lifted over
nodes with :meth:`casadi.Function.map`; the numeric methods (:meth:`encode`,
:meth:`decode`, :meth:`dense`) broadcast over nodes and call the interpolation
kernels of :mod:`spectraltraj.interpolation.schemes` or the same symbolic code.

Twists are body-frame ``ω`` (3) and, for motions, ``v = Rᵀ r'`` (3), stacked
``(ω, v)``; a pose is ``(R, r)`` with ``r`` in reference-frame components.
"""
from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from spectraltraj.kinematics import (Dual, axial, exp_so3, log_so3, matrix_to_quat, param_to_matrix, quat_conj,
                                     quat_mul, quat_sign_continuous, quat_to_matrix, skew,
                                     tangent_tensor_inv, valid_angle)
from spectraltraj.kinematics import dual as K

from .schemes import ModifiedVector, matrix_kernel, quaternion_kernel, vector_kernel

__all__ = ["Representation", "QuaternionKinematics", "QuaternionPosition", "MatrixMetric",
           "QuaternionMetric", "VectorMetric", "Geodesic", "VelocityBased", "ATTITUDE_SCHEMES",
           "MOTION_SCHEMES", "make_representation", "velocity_sample_offsets"]

_TRIU = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


# ----------------------------------------------------------------------------- helpers
def _vect(q):
    return K.vec(K.comps(q, 4)[1:])


def _pure(v):
    c = K.comps(v, 3)
    return K.vec([0.0 * c[0], c[0], c[1], c[2]])


def _dual_quat(q, r):
    """``q + ε ½ r ⊗ q`` (symbolic, one node)."""
    return Dual(q, 0.5 * quat_mul(_pure(r), q))


def _position_of_dualquat(q, d):
    """``r = 2 vect(d ⊗ q^c) / |q|²`` (exact for any scaled unit dual quaternion)."""
    return 2.0 * _vect(quat_mul(d, quat_conj(q))) / ca.sumsqr(q)


def _motion(R, r):
    """Dual matrix ``R + ε r̃ R`` (symbolic)."""
    return Dual(R, ca.mtimes(skew(r), R))


def _twist(w, motion):
    """Split a stacked twist column into an (dual) angular velocity."""
    if motion:
        return Dual(w[0:3], w[3:6])
    return w


def _unstack(v, motion):
    if motion:
        return ca.vertcat(v.primal, v.dual)
    return v


def _inv3(X):
    """Inverse of a symbolic 3x3 matrix by cofactors (no pivoting: X near a rotation)."""
    a, b, c = X[0, 0], X[0, 1], X[0, 2]
    d, e, f = X[1, 0], X[1, 1], X[1, 2]
    g, h, i = X[2, 0], X[2, 1], X[2, 2]
    C = ca.vertcat(ca.horzcat(e * i - f * h, f * g - d * i, d * h - e * g),
                   ca.horzcat(c * h - b * i, a * i - c * g, b * g - a * h),
                   ca.horzcat(b * f - c * e, c * d - a * f, a * e - b * d))
    det = a * C[0, 0] + b * C[0, 1] + c * C[0, 2]
    return C.T / det


def _polar_sx(X, Xd=None, iterations=3):
    """Orthogonal polar factor of a (dual) 3x3 matrix near a rotation by the unscaled Newton
    iteration ``X <- (X + X^-T) / 2``, unrolled (quadratic convergence; on dual numbers the dual
    part carries the derivative of the polar factor, as :func:`polar_decomposition` does)."""
    for _ in range(iterations):
        Xi = _inv3(X)
        if Xd is not None:
            Xd = 0.5 * (Xd - ca.mtimes(ca.mtimes(Xi, Xd), Xi).T)
        X = 0.5 * (X + Xi.T)
    return X, Xd


@lru_cache(maxsize=None)
def _pose_function(rep):
    """``a -> pose(a)`` of one node of ``rep`` (SX Function, cached per representation object)."""
    a = ca.SX.sym("a", rep.rows)
    return ca.Function("pose", [a], [rep.pose(a)])


def _numeric_quats(R, q0=None):
    """Unit quaternions of rotations (m, 3, 3), neighbours sign-continuous, first aligned with q0."""
    Q = np.asarray(matrix_to_quat(np.asarray(R, float)), float).reshape(-1, 4)
    if q0 is not None and np.dot(Q[0], q0) < 0:
        Q[0] = -Q[0]
    return np.asarray(quat_sign_continuous(Q), float).reshape(-1, 4)


def velocity_sample_offsets(integrator: str, steps: int, stages: int) -> np.ndarray:
    """Sample points of the velocity scheme's integrator as fractions of an interval.

    ``"rk4"``: start, mid and end of each of ``steps`` steps (2 steps + 1 points);
    ``"gauss"``: the ``stages`` Gauss-Legendre stage points of every step.
    """
    for nm, v in (("steps", steps), ("stages", stages)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"Expected `{nm}` to be an integer >= 1, got {v!r}")
    if integrator == "rk4":
        return np.arange(2 * steps + 1) / (2.0 * steps)
    from .velocity import gauss_legendre_tableau
    c = gauss_legendre_tableau(stages)[0]
    return (np.arange(steps)[:, None] + c[None, :]).reshape(-1) / steps


# ----------------------------------------------------------------------------- base class
class Representation:
    """One scheme for one body: the interface every transcription uses.

    Parameters
    ----------
    motion : bool
        False: attitude on SO(3); True: pose on SE(3) (dual-number form).

    Attributes
    ----------
    name : str
        Scheme name as accepted by :func:`make_representation`.
    kind : {"state", "grid", "link"}
    rows : int
        Decision rows per node (states for ``kind == "state"``).
    twist_rows : int
        3 (SO(3)) or 6 (SE(3)).
    """

    name = "abstract"
    kind = "abstract"
    #: rotation storage: "quaternion" (4 rows) or "matrix" (9 rows)
    storage = "quaternion"
    #: whether the final rotation is imposed by residual equations (sign-free quaternions)
    final_rotation_by_residual = True

    def __init__(self, motion: bool = False):
        self.motion = bool(motion)

    # -- sizes
    @property
    def rot_rows(self) -> int:
        return 9 if self.storage == "matrix" else 4

    @property
    def rows(self) -> int:
        return self.rot_rows + (3 if self.motion else 0)

    @property
    def twist_rows(self) -> int:
        return 6 if self.motion else 3

    @property
    def pose_rows(self) -> int:
        return 12 if self.motion else 9

    def describe(self) -> str:
        return self.name

    def __repr__(self) -> str:
        return f"{type(self).__name__}(motion={self.motion})"

    # -- symbolic, one node -------------------------------------------------------------
    def rotation(self, a):
        """Rotation matrix (3, 3) of the node data ``a`` (rows, 1)."""
        if self.storage == "matrix":
            return ca.reshape(a[0:9], 3, 3)
        q = a[0:4]
        return quat_to_matrix(q) / ca.sumsqr(q)

    def position(self, a):
        """Position (3, 1) of the node data (motions only)."""
        return a[self.rot_rows:self.rot_rows + 3]

    def pose(self, a):
        """Stacked pose ``vec(R)`` (9) [and ``r`` (3)] of the node data, shape (pose_rows, 1)."""
        R = self.rotation(a)
        if self.motion:
            return ca.vertcat(ca.vec(R), self.position(a))
        return ca.vec(R)

    def element(self, a):
        """The node's group element in the scheme's ambient space (rotation or Dual motion)."""
        if self.storage == "matrix":
            R = ca.reshape(a[0:9], 3, 3)
            return _motion(R, self.position(a)) if self.motion else R
        q = a[0:4]
        return _dual_quat(q, self.position(a)) if self.motion else q

    def node_constraints(self, a):
        """Equality residuals of a node's rotation storage (unit norm / orthonormality)."""
        if self.storage == "matrix":
            R = ca.reshape(a[0:9], 3, 3)
            E = ca.mtimes(R.T, R) - ca.DM.eye(3)
            return ca.vertcat(*[E[i, j] for i, j in _TRIU])
        return ca.sumsqr(a[0:4]) - 1.0

    def rotation_residual(self, a, R_target):
        """Sign-free boundary rotation residual ``vect(q_ref^c ⊗ q)`` (3,) (rotations the
        bounds do not pin: the final one of quaternion storage, partly given dual quaternions)."""
        qref = ca.DM(np.asarray(matrix_to_quat(np.asarray(R_target, float)), float).reshape(4))
        return quat_mul(quat_conj(qref), a[0:4])[1:4]

    def pins(self, R=None, r=None, q0=None, final=False):
        """Rows of the node data fixed by bounds for a boundary pose.

        Returns
        -------
        rows : ndarray of int
        values : ndarray
        """
        rows, vals = [], []
        if R is not None and not (final and self.final_rotation_by_residual):
            enc = self._encode_rotation(np.asarray(R, float)[None], q0)[0]
            rows += list(range(self.rot_rows))
            vals += list(enc)
        if r is not None and self.position_rows() is not None:
            rows += list(self.position_rows())
            vals += list(np.asarray(r, float).reshape(3))
        return np.asarray(rows, int), np.asarray(vals, float)

    def pinned_parts(self, rows):
        """``(rotation, position)``: which parts of the pose the pinned ``rows`` determine."""
        rows = set(np.asarray(rows, int).tolist())
        rot = set(range(self.rot_rows)) <= rows
        pr = self.position_rows()
        if pr is not None:
            pos = set(pr) <= rows
        else:   # position derived from the node data (dual quaternion): pinned with all rows
            pos = self.motion and set(range(self.rows)) <= rows
        return rot, pos

    def position_rows(self):
        """Rows holding the position (None if the position is not a node variable)."""
        if not self.motion:
            return None
        return range(self.rot_rows, self.rot_rows + 3)

    # -- numeric ------------------------------------------------------------------------
    def _encode_rotation(self, R, q0=None):
        if self.storage == "matrix":
            return np.asarray(R, float).reshape(-1, 3, 3).transpose(0, 2, 1).reshape(-1, 9)
        return _numeric_quats(R, q0)

    def encode(self, R, r=None, q0=None):
        """Node data of rotations ``R`` (m, 3, 3) and positions ``r`` (m, 3): (m, rows)."""
        A = self._encode_rotation(R, q0)
        if self.motion:
            r = np.zeros((A.shape[0], 3)) if r is None else np.asarray(r, float).reshape(-1, 3)
            A = np.concatenate([A, r], axis=1)
        return A

    def decode(self, A):
        """Rotations (m, 3, 3) and positions (m, 3) or None of node data (m, rows)."""
        A = np.asarray(A, float).reshape(-1, self.rows)
        if self.storage == "matrix":
            R = A[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1)
        else:
            Q = A[:, :4] / np.linalg.norm(A[:, :4], axis=1, keepdims=True)
            R = np.asarray(quat_to_matrix(Q), float).reshape(-1, 3, 3)
        return R, (A[:, self.rot_rows:self.rot_rows + 3].copy() if self.motion else None)

    def norm_error(self, A):
        """Largest deviation of the stored rotation from the group (|q| - 1 or ||RᵀR - I||)."""
        A = np.asarray(A, float).reshape(-1, self.rows)
        if self.storage == "matrix":
            R = A[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1)
            return float(np.max(np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3))))
        return float(np.max(np.abs(np.linalg.norm(A[:, :4], axis=1) - 1.0)))

    def dense(self, basis, A, twists, sigma, h):
        """Rotations (m, 3, 3) and positions (m, 3) or None between the nodes of one segment.

        Parameters
        ----------
        basis : segment basis on (0, 1)
        A : ndarray, shape (n, rows)
            Node data of the segment.
        twists : ndarray, shape (n, twist_rows)
            Node twists (physical units).
        sigma : ndarray, shape (m,)
            Basis variable of the evaluation points.
        h : float
            Segment length in time (``dt / dsigma``).
        """
        raise NotImplementedError

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: the stacked poses between the nodes of one segment.

        The same interpolant as :meth:`dense` (checked against it to rounding in the tests),
        written on CasADi expressions so that a transcription can impose path constraints
        between the nodes (``path_points``).

        Parameters
        ----------
        basis : segment basis on (0, 1)
        A : casadi.MX or SX, shape (rows, n)
            Node data of the segment's support points (one column per node).
        twists : casadi.MX or SX, shape (twist_rows, n)
            Node twists (physical units; used by the velocity-based scheme only).
        sigma : ndarray, shape (m,)
            Basis variable of the evaluation points.
        h : casadi scalar
            Segment length in time (``dt / dsigma``).

        Returns
        -------
        casadi expression, shape (pose_rows, m)
            ``vec(R)`` (9) [and ``r`` (3)] at every point (:meth:`pose` layout).
        """
        raise NotImplementedError(f"representation {self.describe()!r} has no symbolic dense output")

    def _field(self, A):
        R, r = self.decode(A)
        if self.motion:
            return Dual(R, skew(r) @ R)
        return R

    @staticmethod
    def _split_field(F):
        if isinstance(F, Dual):
            R = np.asarray(F.primal, float)
            r = np.asarray(axial(F.dual @ np.swapaxes(R, -1, -2)), float)
            return R, r
        return np.asarray(F, float), None

    # -- costates -----------------------------------------------------------------------
    def body_costate(self, A, lam=None, kin=None):
        """Body-frame costate of ``H ⊃ π·ω̂`` (n, twist_rows), or None.

        ``lam`` (n, rows): costates of the body's state rows (state kinds); ``kin`` (n,
        twist_rows): multipliers of the grid-velocity equations over the quadrature weights,
        which are the costate itself (grid kinds).
        """
        return kin


# ----------------------------------------------------------------------------- state kind
class QuaternionKinematics(Representation):
    """Quaternion kinematics ``q' = ½ q ⊗ ω`` collocated like any state (the baseline).

    With ``motion=True`` the dual quaternion ``q̂ = q + ε ½ r ⊗ q`` (8 states) with
    ``q̂' = ½ q̂ ⊗ ω̂``, ``ω̂ = ω + ε v`` (the same code on dual numbers).  The problem
    sees ``R = R(q)/|q|²`` and ``r = 2 vect(q° ⊗ q^c)/|q|²``, exact for any scaled unit
    (dual) quaternion: there is no norm constraint at interior nodes (see
    :mod:`spectraltraj.ocp.transcription`).
    """

    name = "quaternion"
    kind = "state"

    @property
    def rows(self):
        return 8 if self.motion else 4

    def describe(self):
        return "dualquat" if self.motion else "quaternion"

    def position(self, a):
        return _position_of_dualquat(a[0:4], a[4:8])

    def position_rows(self):
        return None

    def rate(self, a, twist):
        """``½ q̂ ⊗ (0, ω̂)`` stacked (rows, 1)."""
        if self.motion:
            qh = Dual(a[0:4], a[4:8])
            d = quat_mul(qh, _pure(_twist(twist, True)))
            return ca.vertcat(0.5 * d.primal, 0.5 * d.dual)
        return 0.5 * quat_mul(a[0:4], _pure(twist))

    def node_constraints(self, a):
        if self.motion:
            return ca.vertcat(ca.sumsqr(a[0:4]) - 1.0, ca.dot(a[0:4], a[4:8]))
        return ca.sumsqr(a[0:4]) - 1.0

    def pins(self, R=None, r=None, q0=None, final=False):
        if not self.motion:
            return super().pins(R, None, q0, final)
        if final or R is None or r is None:
            # a partly fixed pose or the final pose: residual equations (see rotation_residual and position)
            return np.zeros(0, int), np.zeros(0)
        return np.arange(8), self.encode(np.asarray(R, float)[None], np.asarray(r, float)[None], q0)[0]

    def encode(self, R, r=None, q0=None):
        Q = _numeric_quats(R, q0)
        if not self.motion:
            return Q
        r = np.zeros((Q.shape[0], 3)) if r is None else np.asarray(r, float).reshape(-1, 3)
        rq = np.concatenate([np.zeros((len(r), 1)), r], axis=1)
        d = 0.5 * np.asarray(quat_mul(rq, Q), float)
        return np.concatenate([Q, d], axis=1)

    def decode(self, A):
        A = np.asarray(A, float).reshape(-1, self.rows)
        n2 = np.sum(A[:, :4] ** 2, axis=1, keepdims=True)
        Q = A[:, :4] / np.sqrt(n2)
        R = np.asarray(quat_to_matrix(Q), float).reshape(-1, 3, 3)
        if not self.motion:
            return R, None
        r = 2.0 * np.asarray(quat_mul(A[:, 4:8], quat_conj(A[:, :4])), float)[:, 1:] / n2
        return R, r

    def norm_error(self, A):
        A = np.asarray(A, float).reshape(-1, self.rows)
        return float(np.max(np.abs(np.linalg.norm(A[:, :4], axis=1) - 1.0)))

    def dense(self, basis, A, twists, sigma, h):
        """Normalised polynomial (dual) quaternion: the (dual) quaternion-metric interpolant."""
        Im = np.asarray(basis.interpolation_matrix(sigma), float)
        G = Im @ A
        if not self.motion:
            q = G / np.linalg.norm(G, axis=1, keepdims=True)
            return np.asarray(quat_to_matrix(q), float).reshape(-1, 3, 3), None
        return self.decode(G)

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: :meth:`pose` of the polynomial node data (R(q)/|q|² is the
        normalised quaternion's rotation, the dual-quaternion position is exact for any scale)."""
        Im = ca.DM(np.asarray(basis.interpolation_matrix(np.asarray(sigma, float)), float))
        G = ca.mtimes(A, Im.T)
        return _pose_function(self).map(int(G.shape[1]))(G)

    def body_costate(self, A, lam=None, kin=None):
        """``π = ½ vect(q^c ⊗ λ_q)`` (+ dual terms): ``λᵀ q̂' = π_ω·ω + π_v·v``."""
        A = np.asarray(A, float)
        q = A[:, :4]
        pw = 0.5 * np.asarray(quat_mul(quat_conj(q), lam[:, :4]), float)[:, 1:]
        if not self.motion:
            return pw
        d = A[:, 4:8]
        pw = pw + 0.5 * np.asarray(quat_mul(quat_conj(d), lam[:, 4:8]), float)[:, 1:]
        pv = 0.5 * np.asarray(quat_mul(quat_conj(q), lam[:, 4:8]), float)[:, 1:]
        return np.concatenate([pw, pv], axis=1)


class QuaternionPosition(QuaternionKinematics):
    """Rotation plus displacement: ``q' = ½ q ⊗ ω`` and ``r' = R v`` as 7 states (SE(3) only)."""

    name = "quaternion+position"

    def __init__(self, motion: bool = True):
        if not motion:
            raise ValueError("`quaternion+position` is a motion (SE(3)) representation")
        super().__init__(True)

    @property
    def rows(self):
        return 7

    def describe(self):
        return "quaternion+position"

    def position(self, a):
        return a[4:7]

    def position_rows(self):
        return range(4, 7)

    def rate(self, a, twist):
        q = a[0:4]
        R = quat_to_matrix(q) / ca.sumsqr(q)
        return ca.vertcat(0.5 * quat_mul(q, _pure(twist[0:3])), ca.mtimes(R, twist[3:6]))

    def node_constraints(self, a):
        return ca.sumsqr(a[0:4]) - 1.0

    def pins(self, R=None, r=None, q0=None, final=False):
        return Representation.pins(self, R, r, q0, final)

    def encode(self, R, r=None, q0=None):
        return Representation.encode(self, R, r, q0)

    def decode(self, A):
        A = np.asarray(A, float).reshape(-1, 7)
        Q = A[:, :4] / np.linalg.norm(A[:, :4], axis=1, keepdims=True)
        return np.asarray(quat_to_matrix(Q), float).reshape(-1, 3, 3), A[:, 4:7].copy()

    def dense(self, basis, A, twists, sigma, h):
        Im = np.asarray(basis.interpolation_matrix(sigma), float)
        G = Im @ A
        q = G[:, :4] / np.linalg.norm(G[:, :4], axis=1, keepdims=True)
        return np.asarray(quat_to_matrix(q), float).reshape(-1, 3, 3), G[:, 4:7]

    def body_costate(self, A, lam=None, kin=None):
        A = np.asarray(A, float)
        pw = 0.5 * np.asarray(quat_mul(quat_conj(A[:, :4]), lam[:, :4]), float)[:, 1:]
        R, _ = self.decode(A)
        pv = np.einsum("nji,nj->ni", R, lam[:, 4:7])
        return np.concatenate([pw, pv], axis=1)


# ----------------------------------------------------------------------------- grid kind
class _GridScheme(Representation):
    """Grid-velocity schemes; ``max_step_deg`` bounds the rotation between neighbouring nodes.

    The grid velocity of a scheme is a consistent estimate only while the node rotations
    resolve the motion.  Without a bound an optimiser can exploit the aliasing: measured on
    the ``docking`` problem (matrix metric, LGL 2 x 16) IPOPT converged to a cost of 3.87
    instead of 384.68 by spinning the body 110-170 deg between neighbouring nodes, where the
    dual part of eq. 42 loses rank and the position decouples from the velocity (re-integrated
    position error 89 m).  The bound (default 60 deg on SO(3)) is the scheme's domain, inactive on
    resolved solutions.  On SE(3) the dual part weighs the relative displacement of node k
    seen from node j by ``(tr(Q) I - Q) / 2`` (matrix metric; ``Q = R_j^T R_k``), whose
    eigenvalues ``cos θ`` and ``cos(θ/2)`` vanish as the relative rotation grows, and the
    error is amplified by the distance from the origin; the default there is 20 deg
    (measured, docking, 2 x 16: the quaternion metric finds the optimum 384.676163 with 20 deg
    and a spurious 138.8 with 60 deg; the matrix metric still needs 4 segments).
    """

    kind = "grid"

    def __init__(self, motion: bool = False, max_step_deg: float | None = None):
        super().__init__(motion)
        if max_step_deg is None:
            max_step_deg = 20.0 if self.motion else 60.0
        max_step_deg = float(max_step_deg)
        if not 0.0 < max_step_deg <= 180.0:
            raise ValueError(f"Expected `max_step_deg` in (0, 180], got {max_step_deg}")
        self.max_step_deg = max_step_deg

    def interval_constraint(self, a, b):
        """``(expr, lower)`` with ``expr >= lower`` iff nodes ``a``, ``b`` are at most
        ``max_step_deg`` apart (None when the bound is 180 deg)."""
        if self.max_step_deg >= 180.0:
            return None
        c = float(np.cos(np.radians(self.max_step_deg)))
        if self.storage == "matrix":
            Ra, Rb = ca.reshape(a[0:9], 3, 3), ca.reshape(b[0:9], 3, 3)
            return ca.trace(ca.mtimes(Ra.T, Rb)), 1.0 + 2.0 * c
        return ca.dot(a[0:4], b[0:4]) ** 2, 0.5 * (1.0 + c)      # cos^2(theta / 2)

    @staticmethod
    def _check_D(D):
        D = np.asarray(D, dtype=float)
        if D.ndim != 2 or D.shape[0] != D.shape[1] or D.shape[0] < 2:
            raise ValueError(f"Expected `D` to be a square (n, n) matrix with n >= 2, got shape {D.shape}")
        return D

    def grid_velocity(self, A, D):
        """Grid (dual) velocity per unit basis variable at every node.

        Parameters
        ----------
        A : casadi.MX or DM, shape (rows, n)
            Node data, one column per node.
        D : ndarray, shape (n, n)
            Differentiation matrix of the basis.

        Returns
        -------
        casadi.MX, shape (twist_rows, n)
        """
        raise NotImplementedError

    def grid_velocity_numeric(self, A, D):
        """:meth:`grid_velocity` evaluated numerically; ``A`` (n, rows) -> (n, twist_rows)."""
        A = np.asarray(A, float)
        Asym = ca.MX.sym("A", self.rows, A.shape[0])
        fun = ca.Function("gv", [Asym], [self.grid_velocity(Asym, D)])
        return np.asarray(fun(A.T), float).T


class _EmbeddedGrid(_GridScheme):
    """Grid velocity ``ω̂_j = vel(a_j, Σ_k D_jk E(a_k))``: one dense linear block, node-local rest."""

    def _embed(self, a):
        raise NotImplementedError

    def _vel(self, a, g):
        raise NotImplementedError

    @lru_cache(maxsize=None)
    def _node_functions(self):
        a = ca.SX.sym("a", self.rows)
        e = self._embed(a)
        ne = int(e.numel())
        g = ca.SX.sym("g", ne)
        return (ca.Function("embed", [a], [e]), ca.Function("vel", [a, g], [self._vel(a, g)]), ne)

    def grid_velocity(self, A, D):
        D = self._check_D(D)
        n = D.shape[0]
        emb, vel, _ = self._node_functions()
        E = emb.map(n)(A)
        G = ca.mtimes(E, ca.DM(D.T))
        return vel.map(n)(A, G)


class MatrixMetric(_EmbeddedGrid):
    """Matrix metric (§5.1): node rotations (motion tensors ``R + ε r̃ R``), eq. 42, polar dense output."""

    name = "matrix"
    storage = "matrix"
    final_rotation_by_residual = False

    def _embed(self, a):
        R = ca.reshape(a[0:9], 3, 3)
        if self.motion:
            M = _motion(R, self.position(a))
            return ca.vertcat(ca.vec(M.primal), ca.vec(M.dual))
        return ca.vec(R)

    def _vel(self, a, g):
        R = ca.reshape(a[0:9], 3, 3)
        if self.motion:
            M = _motion(R, self.position(a))
            G = Dual(ca.reshape(g[0:9], 3, 3), ca.reshape(g[9:18], 3, 3))
            return _unstack(axial(K.matmul(K.transpose(M), G)), True)
        return axial(ca.mtimes(R.T, ca.reshape(g, 3, 3)))

    def dense(self, basis, A, twists, sigma, h):
        W0 = np.asarray(basis.interpolation_matrix(sigma), float)
        F, _ = matrix_kernel(self._field(A), W0)
        return self._split_field(F)

    #: Newton iterations of the symbolic polar factor (quadratic convergence from the polynomial
    #: blend; measured on the helix, LGL 8: equal to dense() to rounding after 2 iterations with
    #: 35 deg between nodes, after 3 with 63 deg -- the SO(3) domain bound is 60 deg)
    POLAR_ITERATIONS = 3

    @lru_cache(maxsize=None)
    def _polar_function(self):
        """``G (9 or 18) -> pose``: polar factor (:func:`_polar_sx`) of the blended (dual) matrix."""
        g = ca.SX.sym("g", 18 if self.motion else 9)
        X, Xd = _polar_sx(ca.reshape(g[0:9], 3, 3), ca.reshape(g[9:18], 3, 3) if self.motion else None,
                          self.POLAR_ITERATIONS)
        if self.motion:
            return ca.Function("polar", [g], [ca.vertcat(ca.vec(X), axial(ca.mtimes(Xd, X.T)))])
        return ca.Function("polar", [g], [ca.vec(X)])

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: polar factor of the polynomial blend of the (dual) node matrices."""
        Im = ca.DM(np.asarray(basis.interpolation_matrix(np.asarray(sigma, float)), float))
        emb = self._node_functions()[0]
        G = ca.mtimes(emb.map(int(A.shape[1]))(A), Im.T)
        return self._polar_function().map(int(G.shape[1]))(G)


class QuaternionMetric(_EmbeddedGrid):
    """Quaternion metric (§5.2): unit (dual) quaternions, eq. 48, normalised polynomial dense output."""

    name = "quaternion-metric"

    def _embed(self, a):
        if self.motion:
            e = self.element(a)
            return ca.vertcat(e.primal, e.dual)
        return a[0:4]

    def _vel(self, a, g):
        if self.motion:
            e = self.element(a)
            G = Dual(g[0:4], g[4:8])
            return _unstack(2.0 * _vect(quat_mul(quat_conj(e), G)), True)
        return 2.0 * _vect(quat_mul(quat_conj(a[0:4]), g))

    def dense(self, basis, A, twists, sigma, h):
        W0 = np.asarray(basis.interpolation_matrix(sigma), float)
        A = np.asarray(A, float)
        Q = A[:, :4]
        if self.motion:
            rq = np.concatenate([np.zeros((len(A), 1)), A[:, 4:7]], axis=1)
            Q = Dual(Q, 0.5 * np.asarray(quat_mul(rq, Q), float))
        F, _ = quaternion_kernel(Q, W0)
        return self._split_field(F)

    @lru_cache(maxsize=None)
    def _normalised_function(self):
        g = ca.SX.sym("g", 8 if self.motion else 4)
        q = g[0:4]
        R = ca.vec(quat_to_matrix(q) / ca.sumsqr(q))
        if self.motion:
            return ca.Function("qpose", [g], [ca.vertcat(R, _position_of_dualquat(q, g[4:8]))])
        return ca.Function("qpose", [g], [R])

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: the normalised polynomial (dual) quaternion (eq. 44)."""
        Im = ca.DM(np.asarray(basis.interpolation_matrix(np.asarray(sigma, float)), float))
        emb = self._node_functions()[0]
        G = ca.mtimes(emb.map(int(A.shape[1]))(A), Im.T)
        return self._normalised_function().map(int(G.shape[1]))(G)


class VectorMetric(_GridScheme):
    """Vector metric (§5.3): unit (dual) quaternions, eq. 57 ``ω̂_j = Σ_k D_jk r̂(log ℛ_jᵀℛ_k)``.

    Parameters
    ----------
    family : {"tangent", "sine"}
        Family of the modified vectors (eq. 52); ``m`` its order.
    """

    name = "vector"

    def __init__(self, motion: bool = False, family: str = "tangent", m: int = 4,
                 max_step_deg: float | None = None):
        super().__init__(motion, max_step_deg)
        if family not in ("tangent", "sine", "geodesic"):
            raise ValueError(f"unknown vector-metric `family` {family!r}; valid: tangent, sine")
        if family != "geodesic":
            valid_angle(family, m)
        self.family, self.m = family, int(m)
        self._mv = ModifiedVector(family, self.m)

    def describe(self):
        return f"vector:{self.family}:{self.m}"

    def __repr__(self):
        return f"{type(self).__name__}(motion={self.motion}, family={self.family!r}, m={self.m})"

    def _rel(self, aj, ak):
        """Modified (dual) vector of the relative motion ``ℛ_jᵀ ℛ_k``."""
        if self.motion:
            Mj = _motion(self.rotation(aj), self.position(aj))
            Mk = _motion(self.rotation(ak), self.position(ak))
        else:
            Mj, Mk = self.rotation(aj), self.rotation(ak)
        phi = log_so3(K.matmul(K.transpose(Mj), Mk))
        f, _ = self._mv.fg(K.dot(phi, phi))
        return _unstack(phi * f, self.motion)

    @lru_cache(maxsize=None)
    def _pair_function(self):
        aj, ak = ca.SX.sym("aj", self.rows), ca.SX.sym("ak", self.rows)
        return ca.Function("pair", [aj, ak], [self._rel(aj, ak)])

    def grid_velocity(self, A, D):
        D = self._check_D(D)
        n = D.shape[0]
        jj, kk = np.nonzero(~np.eye(n, dtype=bool))
        P = self._pair_function().map(len(jj))(A[:, jj.tolist()], A[:, kk.tolist()])
        # sum_k D_jk rho_jk as one sparse linear map over the pairs
        Wm = ca.DM(ca.Sparsity.triplet(len(jj), n, list(range(len(jj))), jj.tolist()), D[jj, kk].tolist())
        return ca.mtimes(P, Wm)

    def dense(self, basis, A, twists, sigma, h):
        W0 = np.asarray(basis.interpolation_matrix(sigma), float)
        fam = "geodesic" if self.family == "geodesic" else self.family
        F, _ = vector_kernel(self._field(A), W0, family=fam, m=self.m)
        return self._split_field(F)

    #: Newton iterations of the symbolic dense output from the matrix-metric start (quadratic
    #: convergence; measured on the helix, LGL 8, 35 deg between nodes: 5e-12 after 1, rounding
    #: after 2)
    NEWTON_ITERATIONS = 2

    @lru_cache(maxsize=None)
    def _dense_point_function(self, n):
        """``(A (rows, n), w (n,)) -> pose`` at one point with interpolation weights ``w``: the
        Newton iteration of :func:`vector_kernel` on ``Σ w_k r(log Rᵀ R_k) = 0``, unrolled from
        the polar factor of ``Σ w_k R_k``, then its dual (Definition 1) step."""
        A, w = ca.SX.sym("A", self.rows, n), ca.SX.sym("w", n)
        Rk = [self.rotation(A[:, k]) for k in range(n)]
        R, _ = _polar_sx(sum((w[k] * Rk[k] for k in range(1, n)), w[0] * Rk[0]), iterations=3)
        mv = self._mv

        def newton_matrix(R):
            F, Jt = ca.SX.zeros(3, 1), ca.SX.zeros(3, 3)
            for k in range(n):
                phi = log_so3(ca.mtimes(R.T, Rk[k]))
                f, g = mv.fg(ca.dot(phi, phi))
                P = f * ca.SX.eye(3) + g * ca.mtimes(phi, phi.T)
                F += w[k] * phi * f
                Jt += w[k] * ca.mtimes(P, tangent_tensor_inv(-phi, "geodesic"))
            return F, Jt

        for _ in range(self.NEWTON_ITERATIONS):
            F, Jt = newton_matrix(R)
            R = ca.mtimes(R, exp_so3(ca.solve(Jt, F)))
        if not self.motion:
            return ca.Function("vector_point", [A, w], [ca.vec(R)])
        _, Jt = newton_matrix(R)
        Fd = ca.SX.zeros(3, 1)
        for k in range(n):
            rk = self.position(A[:, k])
            Sd = Dual(ca.mtimes(R.T, Rk[k]), ca.mtimes(R.T, ca.mtimes(skew(rk), Rk[k])))
            phi = log_so3(Sd)
            f, _ = mv.fg(K.dot(phi, phi))
            Fd += w[k] * (phi * f).dual
        z = ca.solve(Jt, Fd)
        return ca.Function("vector_point", [A, w], [ca.vertcat(ca.vec(R), ca.mtimes(R, z))])

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: the metric's Newton iteration, unrolled, at every point."""
        W0 = ca.DM(np.asarray(basis.interpolation_matrix(np.asarray(sigma, float)), float))
        n = int(A.shape[1])
        return self._dense_point_function(n).map(int(W0.shape[0]))(A, W0.T)


class Geodesic(VectorMetric):
    """Geodesic metric (§5.4): eq. 64 ``ω̂_j = Σ_k D_jk axial log(ℛ_jᵀ ℛ_k)``."""

    name = "geodesic"

    def __init__(self, motion: bool = False, max_step_deg: float | None = None):
        super().__init__(motion, "geodesic", 2, max_step_deg)

    def describe(self):
        return "geodesic"

    def __repr__(self):
        return f"Geodesic(motion={self.motion})"


# ----------------------------------------------------------------------------- link kind
class VelocityBased(Representation):
    """Velocity-based (Birkhoff) scheme (§6): (dual) velocity interpolated, eq. 66 integrated.

    Node data: unit quaternion (and position); the node twists come from the problem.  On
    every interval ``[σ_k, σ_{k+1}]`` the relative (dual) parameters ``p̂`` of
    ``ℛ_kᵀ ℛ(σ)`` solve ``p̂' = T⁻¹(p̂) ω̂(σ)``, ``p̂(σ_k) = 0``; the link
    ``axial(ℛ(p̂_{k,k+1})ᵀ ℛ_kᵀ ℛ_{k+1}) = 0`` ties the nodes to the velocities.

    Parameters
    ----------
    integrator : {"rk4", "gauss"}
        Classical RK4 (``steps`` steps) or ``stages``-stage Gauss-Legendre (order
        ``2 stages``, ``steps`` steps, the stage equations solved by ``iterations``
        fixed-point sweeps unrolled in the graph).
    family, m : str, int
        Parameter family of the relative motion (default tangent m = 2, Rodrigues).
    """

    name = "velocity"
    kind = "link"

    def __init__(self, motion: bool = False, integrator: str = "rk4", steps: int = 4, stages: int = 2,
                 family: str = "tangent", m: int = 2, iterations: int = 8):
        super().__init__(motion)
        if integrator not in ("rk4", "gauss"):
            raise ValueError(f"unknown velocity-scheme `integrator` {integrator!r}; valid: rk4, gauss")
        for nm, v in (("steps", steps), ("stages", stages), ("iterations", iterations)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"Expected `{nm}` to be an integer >= 1, got {v!r}")
        if family not in ("tangent", "sine", "geodesic", "exponential"):
            raise ValueError(f"unknown parameter `family` {family!r}")
        self.integrator, self.steps, self.stages = integrator, int(steps), int(stages)
        self.family, self.m, self.iterations = family, int(m), int(iterations)

    def describe(self):
        return "velocity"

    def __repr__(self):
        return (f"VelocityBased(motion={self.motion}, integrator={self.integrator!r}, steps={self.steps}, "
                f"family={self.family!r}, m={self.m})")

    @property
    def offsets(self) -> np.ndarray:
        """Sample points per interval as fractions of the interval."""
        return velocity_sample_offsets(self.integrator, self.steps, self.stages)

    def _rhs(self, p, w):
        return K.matvec(tangent_tensor_inv(p, self.family, self.m), w)

    @lru_cache(maxsize=None)
    def step_function(self) -> ca.Function:
        """``p̂ = f(samples, dt)``: relative (dual) parameters over one interval.

        ``samples`` (twist_rows, len(offsets)) in physical units, ``dt`` the interval length.
        """
        ns = len(self.offsets)
        W = ca.SX.sym("w", self.twist_rows, ns)
        dt = ca.SX.sym("dt")
        h = dt / self.steps
        mot = self.motion

        def wcol(i):
            return _twist(W[:, i], mot)

        p = Dual(ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)) if mot else ca.SX.zeros(3, 1)
        if self.integrator == "rk4":
            for i in range(self.steps):
                w0, w1, w2 = wcol(2 * i), wcol(2 * i + 1), wcol(2 * i + 2)
                k1 = self._rhs(p, w0)
                k2 = self._rhs(p + k1 * (0.5 * h), w1)
                k3 = self._rhs(p + k2 * (0.5 * h), w1)
                k4 = self._rhs(p + k3 * h, w2)
                p = p + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
        else:
            from .velocity import gauss_legendre_tableau
            c, Ab, b = gauss_legendre_tableau(self.stages)
            s = self.stages
            for i in range(self.steps):
                ws = [wcol(i * s + j) for j in range(s)]
                ks = [self._rhs(p, ws[j]) for j in range(s)]
                for _ in range(self.iterations):
                    ks = [self._rhs(p + sum((ks[l] * (h * float(Ab[j, l])) for l in range(s)),
                                            0.0 * ks[0]), ws[j]) for j in range(s)]
                p = p + sum((ks[j] * (h * float(b[j])) for j in range(s)), 0.0 * ks[0])
        return ca.Function("velocity_step", [W, dt], [_unstack(p, mot)], ["samples", "dt"], ["p"])

    def _relmat(self, p):
        if self.motion:
            return param_to_matrix(Dual(p[0:3], p[3:6]), self.family, self.m)
        return param_to_matrix(p, self.family, self.m)

    def _mat(self, a):
        R = self.rotation(a)
        return _motion(R, self.position(a)) if self.motion else R

    def link(self, a, b, p):
        """Residual ``axial(ℛ(p̂)ᵀ ℛ_aᵀ ℛ_b)`` (twist_rows,) of one interval."""
        Ma, Mb = self._mat(a), self._mat(b)
        E = K.matmul(K.transpose(self._relmat(p)), K.matmul(K.transpose(Ma), Mb))
        return _unstack(axial(E), self.motion)

    @lru_cache(maxsize=None)
    def link_function(self) -> ca.Function:
        a, b, p = ca.SX.sym("a", self.rows), ca.SX.sym("b", self.rows), ca.SX.sym("p", self.twist_rows)
        return ca.Function("link", [a, b, p], [self.link(a, b, p)])

    def dense(self, basis, A, twists, sigma, h):
        """Integrate from the node at or before each point with the scheme's own integrator."""
        nodes = np.asarray(basis.nodes, float)
        A = np.asarray(A, float)
        twists = np.asarray(twists, float)
        Rn, rn = self.decode(A)
        step = self.step_function()
        off = self.offsets
        out_R = np.zeros((len(sigma), 3, 3))
        out_r = np.zeros((len(sigma), 3)) if self.motion else None
        nn = len(nodes) - 1
        for i, si in enumerate(np.asarray(sigma, float)):
            k = min(int(np.searchsorted(nodes, si, side="right") - 1), nn)
            k = max(k, 0)
            if nodes[k] == si or k == nn:
                out_R[i] = Rn[k]
                if self.motion:
                    out_r[i] = rn[k]
                continue
            pts = nodes[k] + (si - nodes[k]) * off
            Wk = np.asarray(basis.interpolation_matrix(pts), float) @ twists
            p = np.asarray(step(Wk.T, h * (si - nodes[k])), float).reshape(-1)
            if self.motion:
                P = param_to_matrix(Dual(p[:3], p[3:]), self.family, self.m)
                Mk = Dual(Rn[k], skew(rn[k]) @ Rn[k])
                Rm, rm = self._split_field(Mk @ Dual(np.asarray(P.primal), np.asarray(P.dual)))
                out_R[i], out_r[i] = Rm, rm
            else:
                out_R[i] = Rn[k] @ np.asarray(param_to_matrix(p, self.family, self.m), float).reshape(3, 3)
        return out_R, out_r

    @lru_cache(maxsize=None)
    def _compose_function(self):
        """``(a, p) -> pose`` of ``ℛ_k ℛ(p̂)`` (node data ``a``, relative parameters ``p``)."""
        a, p = ca.SX.sym("a", self.rows), ca.SX.sym("p", self.twist_rows)
        M = K.matmul(self._mat(a), self._relmat(p))
        if self.motion:
            R = M.primal
            return ca.Function("compose", [a, p], [ca.vertcat(ca.vec(R), axial(ca.mtimes(M.dual, R.T)))])
        return ca.Function("compose", [a, p], [ca.vec(M)])

    def dense_pose(self, basis, A, twists, sigma, h):
        """Symbolic :meth:`dense`: the scheme's integrator from the node at or before each point."""
        nodes = np.asarray(basis.nodes, float)
        sigma = np.asarray(sigma, float)
        ks = np.clip(np.searchsorted(nodes, sigma, side="right") - 1, 0, len(nodes) - 2)
        dts = sigma - nodes[ks]
        off = self.offsets
        pts = (nodes[ks][:, None] + dts[:, None] * off[None, :]).reshape(-1)
        Wi = ca.DM(np.asarray(basis.interpolation_matrix(pts), float))
        Wall = ca.mtimes(twists, Wi.T)                                  # (twist_rows, m ns)
        m = int(sigma.size)
        P = self.step_function().map(m)(Wall, h * ca.DM(dts).T)
        return self._compose_function().map(m)(A[:, ks.tolist()], P)

    def body_costate(self, A, lam=None, kin=None):
        return None


# ----------------------------------------------------------------------------- registry
#: attitude (SO(3)) scheme names
ATTITUDE_SCHEMES = ("quaternion", "matrix", "quaternion-metric", "vector", "geodesic", "velocity")
#: motion (SE(3)) scheme names
MOTION_SCHEMES = ("quaternion+position", "dualquat", "matrix", "quaternion-metric", "vector", "geodesic",
                  "velocity")


def make_representation(name, motion: bool = False, **options) -> Representation:
    """The representation object of a scheme name.

    Parameters
    ----------
    name : str or Representation
        One of :data:`ATTITUDE_SCHEMES` (``motion=False``) or :data:`MOTION_SCHEMES`
        (``motion=True``); ``"vector:FAMILY:M"`` selects a vector-metric family.  A
        :class:`Representation` is returned as is (its ``motion`` must match).
    motion : bool
    **options
        Passed to the class (e.g. ``steps`` / ``integrator`` for ``"velocity"``).

    Examples
    --------
    >>> make_representation("dualquat", motion=True)
    QuaternionKinematics(motion=True)
    >>> make_representation("vector:sine:2").m
    2
    """
    if isinstance(name, Representation):
        if name.motion != bool(motion):
            raise ValueError(f"representation {name!r} is for {'SE(3)' if name.motion else 'SO(3)'}, "
                             f"the body is on {'SE(3)' if motion else 'SO(3)'}")
        return name
    valid = MOTION_SCHEMES if motion else ATTITUDE_SCHEMES
    if not isinstance(name, str):
        raise ValueError(f"unknown {'`motion`' if motion else '`attitude`'} {name!r}; valid: {', '.join(valid)}")
    key = name.lower()
    base = key.split(":")[0]
    if base not in valid:
        raise ValueError(f"unknown {'`motion`' if motion else '`attitude`'} {name!r}; valid: {', '.join(valid)}")
    if base == "vector":
        parts = key.split(":")
        fam = parts[1] if len(parts) > 1 else options.pop("family", "tangent")
        try:
            mm = int(parts[2]) if len(parts) > 2 else int(options.pop("m", 4))
        except ValueError:
            raise ValueError(f"`{name}`: expected vector:FAMILY:M with an integer M") from None
        return VectorMetric(motion, fam, mm)
    cls = {"quaternion": QuaternionKinematics, "dualquat": QuaternionKinematics,
           "quaternion+position": QuaternionPosition, "matrix": MatrixMetric,
           "quaternion-metric": QuaternionMetric, "geodesic": Geodesic, "velocity": VelocityBased}[base]
    return cls(motion, **options)
