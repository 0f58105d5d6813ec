"""Fourier collocation (harmonic balance) of periodic problems.

A periodic :class:`spectraltraj.ocp.Problem` (``problem.periodic = True``) is
transcribed on M equispaced points of one period ``t_j = T j / M``.  With the
Fourier differentiation matrix ``D^ = Fourier(M, period=2 pi).D`` and
``c = T / (2 pi)`` the equations are

* vector states, differentiation form: ``D^ X - c F(X, p, t) = 0``;
* Birkhoff form: ``X - xbar - c B^ F = 0`` and ``mean(F) = 0`` (``B^`` the periodic
  integration operator, ``xbar`` an extra unknown);
* attitude: through the grid :class:`~spectraltraj.interpolation.representation.Representation`
  of the method's ``attitude`` (:data:`ATTITUDE_SCHEMES`): node data ``a_j``, per node
  ``rep.node_constraints(a_j) = 0`` and ``rep.grid_velocity(A, D^)_j + c nu R(a_j)^T a - c
  omega_j = 0`` (the grid velocity with the Fourier ``D^``), the problem sees
  ``rep.rotation(a_j)``;
* attitude, matrix metric: node rotations ``R_j``, 6 orthonormality conditions and
  ``sum_k D^_jk axial(R_j^T R_k) + c nu R_j^T a - c omega_j = 0`` (paper eq. 42);
  ``nu`` and ``a`` are used only when ``problem.meta['attitude_axis']`` (the guess of the
  unit vector ``a``) is given: the attitude is then ``R(t) = exp(nu t skew(a)) Q(t)`` with
  periodic ``Q``, ``nu`` and ``a`` (with ``|a| = 1``) unknowns (torque-free body, whose
  attitude precesses about the momentum direction ``a``);
* attitude, quaternion metric (comparison only): unit quaternions per node with
  ``2 sum_k D^_jk vect(q_j^c q_k) - c omega_j = 0`` (paper eq. 48), on one period
  (``attitude="quaternion"``) or on a double period (``attitude="quaternion2T"``, the M
  points then cover 2T and every state is collocated on 2T);
* the problem's events with ``x0 = xf = X_0``, fixed initial states ``X_0 = x_initial``,
  a fixed initial attitude as ``axial(R_init^T R_0) = 0``;
* the **phase condition** of autonomous problems (f and omega independent of t) that fix
  no initial state: the integral phase condition ``sum_j <X_j, (D^ X_ref)_j> / M = 0``
  (Doedel; ``X_ref`` the guess, in continuation the previous point), which is
  invariant to the scaling of the states and needs no knowledge of the orbit's
  geometry.  A fixed-component condition is obtained with ``problem.boundary(state,
  initial=[nan, value, ...])``, which replaces it.

Unknowns: node states, node attitudes, the period (if ``tf`` is free), problem
parameters not listed in ``problem.meta['param_values']`` (e.g. an unfolding
parameter), ``nu``.  Square systems are solved by Newton's method with a
backtracking line search, over/under-determined ones by Gauss-Newton (least
squares), or with IPOPT through ``casadi.nlpsol`` (``solver="ipopt"``; then the
problem's Lagrange/Mayer cost is minimised, for periodic optimal control).

The Newton Jacobian is assembled numerically (``J = kron(D^, I) - c blockdiag(df/dx)`` plus
the period, parameter and attitude columns, ``df/dR dR/da`` from the representation's
``rotation``, see :meth:`Transcription.jacobians`) rather than
by CasADi on the whole collocation graph, and built functions are cached per problem and grid.

A solution is reported as an orbit (``success=True``) only if the residual is below
``tol`` and the orbit re-integrated with DOP853 closes (``defect <= verify_tol``, see
:meth:`PeriodicSolution.verify`).
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import time
from dataclasses import dataclass, field
from typing import Optional

import warnings

import casadi as ca
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.integrate import solve_ivp

from spectraltraj.basis import Fourier
from spectraltraj.kinematics import axial, exp_so3, log_so3, skew
from spectraltraj.interpolation import interpolate
from spectraltraj.interpolation.representation import Representation, make_representation

__all__ = ["FourierCollocation", "PeriodicSolution", "solve_periodic", "clear_cache"]



@dataclass(frozen=True)
class AttitudeScheme:
    """How ``FourierCollocation(attitude=...)`` represents an attitude state.

    Attributes
    ----------
    representation : str
        Grid scheme of :func:`spectraltraj.interpolation.representation.make_representation`
        (node data, ``grid_velocity``, ``node_constraints``, ``pose``, ``encode``/``decode``).
    span : int
        Periods covered by the M points (2: double period, where the quaternion field of a
        full revolution, ``q(T) = -q(0)``, is periodic); every state is collocated on it.
    precession : bool
        Whether ``problem.meta['attitude_axis']`` (``R = exp(nu t skew(a)) Q``) is supported.

    The representation's optional neighbouring-node domain bound
    (:meth:`~spectraltraj.interpolation.representation.MatrixMetric.interval_constraint`)
    is not imposed: Newton solves square systems of equations, and a resolved periodic
    orbit is far inside it.
    """

    representation: str
    span: int = 1
    precession: bool = False


#: attitude names of :class:`FourierCollocation`
ATTITUDE_SCHEMES = {
    "matrix": AttitudeScheme("matrix", span=1, precession=True),
    "quaternion": AttitudeScheme("quaternion-metric", span=1),
    "quaternion2T": AttitudeScheme("quaternion-metric", span=2),
}
_ATTITUDES = tuple(ATTITUDE_SCHEMES)


@functools.lru_cache(maxsize=None)
def attitude_representation(attitude: str) -> Representation:
    """The (shared, SO(3)) :class:`Representation` of a ``FourierCollocation`` attitude name."""
    return make_representation(ATTITUDE_SCHEMES[attitude].representation)
_DENSE_MAX = 2000  # Newton uses dense LU up to this many unknowns


#: upper bound on the grid size: the Newton/IPOPT systems are (n M) x (n M) with dense Fourier blocks
MAX_POINTS = 10001


class FourierCollocation:
    """Harmonic-balance transcription on M equispaced points of one period.

    Parameters
    ----------
    points : int, optional
        Number of collocation points M (>= 3).
    harmonics : int, optional
        Alternative to ``points``: M = 2 H + 1.
    form : {"differentiation", "birkhoff"}
    attitude : {"matrix", "quaternion", "quaternion2T"}
        Representation of an attitude state (:data:`ATTITUDE_SCHEMES`: matrix metric, or
        quaternion metric on one / a double period, for comparison only).
    solver : {"newton", "ipopt"}
    tol : float
        Residual (max norm) below which Newton stops; a Newton step that no longer changes
        the unknowns (or no longer decreases the residual) is accepted as converged when the
        residual is below ``1e3 tol`` (rounding floor of large grids).
    max_iter : int
    verify_tol : float
        Largest closure defect of the re-integrated orbit (:meth:`PeriodicSolution.verify`).

    Notes
    -----
    Odd M is recommended (and what ``harmonics`` gives): for even M the Nyquist mode
    ``(-1)^j`` is invisible to the differentiation matrix (``D (-1)^j = 0``), so only the
    right-hand side determines it; for damped or forced systems this is harmless, for
    conservative ones (torque-free body) Newton can stall.
    """

    def __init__(self, points: Optional[int] = None, harmonics: Optional[int] = None,
                 form: str = "differentiation", attitude: str = "matrix", solver: str = "newton",
                 tol: float = 1e-12, max_iter: int = 60, verify_tol: float = 1e-6):
        if (points is None) == (harmonics is None):
            raise ValueError("give exactly one of `points` and `harmonics`")
        if harmonics is not None:
            harmonics = int(harmonics)
            if harmonics < 1:
                raise ValueError(f"Expected `harmonics` >= 1, got {harmonics}")
            points = 2 * harmonics + 1
        points = int(points)
        if points < 3:
            raise ValueError(f"Expected `points` >= 3, got {points}")
        if points > MAX_POINTS:
            raise ValueError(f"Expected `points` <= {MAX_POINTS}, got {points}")
        if form not in ("differentiation", "birkhoff"):
            raise ValueError(f"Expected `form` in ('differentiation', 'birkhoff'), got {form!r}")
        if attitude not in _ATTITUDES:
            raise ValueError(f"Expected `attitude` in {_ATTITUDES}, got {attitude!r}")
        if solver not in ("newton", "ipopt"):
            raise ValueError(f"Expected `solver` in ('newton', 'ipopt'), got {solver!r}")
        self.points = points
        self.form = form
        self.attitude = attitude
        self.solver = solver
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.verify_tol = float(verify_tol)

    @property
    def harmonics(self) -> int:
        return (self.points - 1) // 2

    @property
    def scheme(self) -> AttitudeScheme:
        """How an attitude state is represented (see :data:`ATTITUDE_SCHEMES`)."""
        return ATTITUDE_SCHEMES[self.attitude]

    @property
    def representation(self) -> Representation:
        """The attitude's :class:`~spectraltraj.interpolation.representation.Representation`."""
        return attitude_representation(self.attitude)

    def __repr__(self):
        return (f"FourierCollocation(points={self.points}, form={self.form!r}, attitude={self.attitude!r}, "
                f"solver={self.solver!r})")

    def transcribe(self, problem, fixed=None) -> "Transcription":
        """Build the collocation equations (see :class:`Transcription`)."""
        return Transcription(problem, self, fixed)

    def solve(self, problem, guess=None, fixed=None, verify=True) -> "PeriodicSolution":
        """Transcribe and solve; see :func:`solve_periodic`."""
        tr = self.transcribe(problem, fixed)
        z0 = tr.initial_guess(guess)
        return tr.solve(z0, verify=verify)


def solve_periodic(problem, method: Optional[FourierCollocation] = None, guess=None, fixed=None,
                   verify: bool = True) -> "PeriodicSolution":
    """Find a periodic solution of ``problem``.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
        With ``problem.periodic = True``.
    method : FourierCollocation, optional
        Default ``FourierCollocation(points=33)``.
    guess : PeriodicSolution, optional
        Start from a previous solution (interpolated to the new grid); default: the
        problem's ``meta['guess_state']`` / ``meta['guess_attitude']`` / ``meta['period_guess']``.
    fixed : dict, optional
        Parameter values overriding ``problem.meta['param_values']``.
    verify : bool
        Re-integrate the orbit to check that it closes.

    Returns
    -------
    PeriodicSolution
    """
    method = method or FourierCollocation(points=33)
    return method.solve(problem, guess=guess, fixed=fixed, verify=verify)


def to_csc(J) -> sp.csc_matrix:
    """scipy CSC copy of a CasADi sparse matrix (DM)."""
    nr, nc = J.shape
    colptr, row = J.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(J.nonzeros(), float), np.asarray(row), np.asarray(colptr)), shape=(nr, nc))


@functools.lru_cache(maxsize=1)
def _openblas_local_threads():
    """``openblas_set_num_threads_local`` of the OpenBLAS bundled with scipy (thread-local
    setting, OpenBLAS >= 0.3.27), or None when it is not available."""
    import glob
    import os
    import scipy
    try:
        for path in glob.glob(os.path.join(os.path.dirname(scipy.__file__) + ".libs", "libscipy_openblas*.so")):
            fn = ctypes.CDLL(path).openblas_set_num_threads_local
            fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_int]
            return fn
    except (OSError, AttributeError):
        pass
    return None


@contextlib.contextmanager
def _single_blas_thread():
    """Run scipy's LAPACK single-threaded in this thread: the harmonic-balance matrices are
    small, and OpenBLAS threads on a loaded machine cost 10-100x in the worst case."""
    fn = _openblas_local_threads()
    prev = fn(1) if fn is not None else None
    try:
        yield
    finally:
        if fn is not None:
            fn(prev)


def sparse_solve(J, b) -> np.ndarray:
    """Solve ``J x = b``: LU for square nonsingular ``J`` (dense LAPACK for an ndarray,
    SuperLU for a sparse matrix), least squares otherwise.

    Sparse LU keeps large solves free of BLAS threading, which matters on shared machines;
    small, nearly dense harmonic-balance Jacobians are faster with dense LU."""
    if isinstance(J, np.ndarray) and J.ndim == 2 and J.shape[0] == J.shape[1]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                with _single_blas_thread():
                    x = sla.lu_solve(sla.lu_factor(J, check_finite=False), np.asarray(b, float), check_finite=False)
            if np.all(np.isfinite(x)):
                return x
        except (sla.LinAlgWarning, ValueError, np.linalg.LinAlgError):
            pass
        return np.linalg.lstsq(J, b, rcond=None)[0]
    J = sp.csc_matrix(J)
    if J.shape[0] == J.shape[1]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", spla.MatrixRankWarning)
                x = spla.splu(J).solve(np.asarray(b, float))
            if np.all(np.isfinite(x)):
                return x
        except (RuntimeError, spla.MatrixRankWarning, ValueError):
            pass
    return np.linalg.lstsq(J.toarray(), b, rcond=None)[0]


@functools.lru_cache(maxsize=32)
def _fourier_D(M: int):
    """``(D^, casadi.DM(D^.T))`` of the 2 pi-periodic Fourier basis on M points."""
    D = Fourier(M, period=2 * np.pi).D
    return D, ca.DM(D.T)


@functools.lru_cache(maxsize=32)
def _fourier_B(M: int):
    """``(B^, casadi.DM(B^.T))``: the periodic integration operator on M points."""
    B = Fourier(M, period=2 * np.pi).B
    return B, ca.DM(B.T)


_NODE_CACHE: dict = {}
_BUILD_CACHE: dict = {}  # built Transcription functions, see Transcription._build_key


def _node_function(f: ca.Function, M: int) -> ca.Function:
    """``f`` and its derivatives at one node, lifted to M nodes with ``map``.

    ``(f, df/dx, df/du, df/dp, df/dt, df/dR) = node(x, u, p, t, R)`` (dense outputs, node j
    in column block j).  Cached by the serialized ``f`` (which holds every constant baked
    into the expressions) and M, so repeated transcriptions of the same problem rebuild
    nothing."""
    key = (f.serialize(), int(M))
    fn = _NODE_CACHE.get(key)
    if fn is None:
        ins = [ca.SX.sym(f.name_in(i), f.size_in(i)) for i in range(f.n_in())]
        y = f.call(ins)[0]
        outs = [ca.densify(y)] + [ca.densify(ca.jacobian(y, a)) for a in ins]
        fn = ca.Function("hb_node", ins, outs).map(int(M))
        if len(_NODE_CACHE) > 128:
            _NODE_CACHE.clear()
        _NODE_CACHE[key] = fn
    return fn


def _rep_function(rep: Representation, M: int, name: str, make) -> ca.Function:
    """``make(a)`` -> ``(inputs, outputs)`` of one node's data ``a`` (SX, rep.rows) as a CasADi
    function lifted to M nodes with ``map`` (cached per representation, M and ``name``)."""
    key = (name, type(rep).__name__, rep.describe(), rep.motion, int(M))
    fn = _NODE_CACHE.get(key)
    if fn is None:
        ins, outs = make(ca.SX.sym("a", rep.rows))
        fn = _NODE_CACHE[key] = ca.Function(name, ins, outs).map(int(M))
    return fn


def _pose_is_data(rep: Representation) -> bool:
    """Whether the node data are the column-major rotation itself (``vec R(a) = a``)."""
    a = ca.SX.sym("a", rep.rows)
    dR = ca.jacobian(ca.vec(rep.rotation(a)), a)
    return rep.rows == 9 and dR.is_constant() and np.array_equal(np.asarray(ca.evalf(dR)), np.eye(9))


def _pose_function(rep: Representation, M: int, derivative: bool = False):
    """``vec R(a)`` (``derivative``: ``(vec R(a), d vec R / da)``) of M node data columns
    (rep.rows, M), or None when the node data are ``vec R`` (nothing to evaluate).  Two
    functions: the residual graph must not evaluate the derivative."""
    if _pose_is_data(rep):
        return None

    def make(a):
        R = ca.vec(rep.rotation(a))
        return [a], ([R, ca.densify(ca.jacobian(R, a))] if derivative else [R])
    return _rep_function(rep, M, "hb_pose_jac" if derivative else "hb_pose", make)


def _node_constraints_function(rep: Representation, M: int) -> ca.Function:
    """``rep.node_constraints`` (unit norm / orthonormality) of M node data columns."""
    return _rep_function(rep, M, "hb_node_constraints", lambda a: ([a], [rep.node_constraints(a)]))


def _axis_function(rep: Representation, M: int) -> ca.Function:
    """``R(a_j)^T axis_j`` of M node data columns and axes (3, M) (precession term)."""
    def make(a):
        ax = ca.SX.sym("axis", 3)
        return [a, ax], [ca.mtimes(rep.rotation(a).T, ax)]
    return _rep_function(rep, M, "hb_rta", make)


def clear_cache():
    """Forget the cached functions and operators (for cold-start timings)."""
    _NODE_CACHE.clear()
    _BUILD_CACHE.clear()
    _fourier_D.cache_clear()
    _fourier_B.cache_clear()


class Transcription:
    """The collocation equations of one problem on one grid.

    Attributes
    ----------
    nz : int
        Number of unknowns; ``z`` = [X (M, nx) row-major, attitude (M, rep.rows), xbar, T,
        free parameters, nu].
    rep : Representation or None
        The attitude's grid representation (``method.representation``; None without attitude).
    span : int
        Periods covered by the M points (``method.scheme.span`` with an attitude, else 1).
    residual : casadi.Function
        ``r = residual(z, pfix, xref)``: pfix the values of the fixed parameters, xref (M*nx)
        the reference of the integral phase condition.
    jacobian : casadi.Function
        ``(dr/dz, dr/dpfix) = jacobian(z, pfix, xref)``, CasADi's symbolic Jacobian of the
        whole graph, built on first use (for inspection; slow to build on large grids).

    Notes
    -----
    Newton and continuation use :meth:`jacobians`, which assembles the same matrices
    numerically: the state-collocation rows from node-wise derivatives of f (one small SX
    function lifted with ``map(M)``) and the Fourier operators, the few other rows from a
    CasADi Jacobian of those rows only.  The built functions are cached by
    :meth:`_build_key` (problem content, grid, form, layout), so repeated transcriptions of
    the same problem rebuild nothing; fixed parameter values are inputs, not part of the
    key.  :func:`clear_cache` empties the caches.
    """

    def __init__(self, problem, method: FourierCollocation, fixed=None):
        if not getattr(problem, "periodic", False):
            raise ValueError("`problem` is not marked periodic (set problem.periodic = True)")
        if problem.nu and method.solver != "ipopt":
            raise ValueError("controls (periodic optimal control) need solver='ipopt'")
        if problem.nu and problem.meta.get("attitude_axis") is not None:
            raise ValueError("controls with a precessing attitude are not supported")
        self.problem = problem
        self.method = method
        M = self.M = method.points
        fns = self.fns = problem.functions()
        meta = problem.meta
        nx = self.nx = problem.nx
        att = problem.attitude_state
        self.has_att = att is not None
        self.att_kind = method.attitude if self.has_att else None
        self.rep = method.representation if self.has_att else None
        self.span = method.scheme.span if self.has_att else 1
        axis = meta.get("attitude_axis") if self.has_att else None
        self.axis = None if axis is None else np.asarray(axis, float) / np.linalg.norm(axis)
        if self.axis is not None and not method.scheme.precession:
            ok = " or ".join(f"attitude={k!r}" for k, v in ATTITUDE_SCHEMES.items() if v.precession)
            raise ValueError(f"a precessing attitude (meta['attitude_axis']) needs {ok}")

        # parameters: fixed (values) or unknown
        vals = dict(meta.get("param_values", {}))
        if fixed:
            for k in fixed:
                if k not in [v.name for v in problem.parameters]:
                    raise ValueError(f"unknown parameter {k!r}; valid: {[v.name for v in problem.parameters]}")
            vals.update(fixed)
        self.param_names = [v.name for v in problem.parameters]
        self.fixed_params = [v for v in problem.parameters if v.name in vals]
        self.free_params = [v for v in problem.parameters if v.name not in vals]
        self.pfix_value = np.concatenate([np.broadcast_to(np.asarray(vals[v.name], float).reshape(-1), (v.size,))
                                          for v in self.fixed_params]) if self.fixed_params else np.zeros(0)
        self.free_T = problem.free_final_time

        # unknown layout
        sizes = [("X", M * nx)]
        if problem.nu:
            sizes.append(("U", M * problem.nu))
        if self.has_att:
            sizes.append(("A", M * self.rep.rows))
        if method.form == "birkhoff":
            sizes.append(("xbar", nx))
        if self.free_T:
            sizes.append(("T", 1))
        sizes.append(("pf", sum(v.size for v in self.free_params)))
        if self.axis is not None:
            sizes.append(("nu", 1))
            sizes.append(("axis", 3))
        self.slices, off = {}, 0
        for name, n in sizes:
            self.slices[name] = slice(off, off + n)
            off += n
        self.nz = off
        key = self._build_key()
        built = _BUILD_CACHE.get(key)
        if built is None:
            before = set(vars(self))
            self._build()
            built = {k: v for k, v in vars(self).items() if k not in before}
            if len(_BUILD_CACHE) >= 32:
                _BUILD_CACHE.clear()
            _BUILD_CACHE[key] = built
        self.__dict__.update(built)

    def _build_key(self) -> tuple:
        """Everything the built functions depend on: the serialized problem functions (which
        hold every constant baked into the expressions), the bounds of events and path
        constraints, the time span, fixed initial values, the unknown layout (which
        parameters are fixed: their values are inputs, not constants) and the method."""
        pr, fns = self.problem, self.fns
        funcs = (fns.f, fns.omega, fns.lagrange, fns.path, fns.boundary, fns.mayer)
        bounds = [fns.path_lower, fns.path_upper, fns.event_lower, fns.event_upper, pr.x_initial]
        att = pr.attitude_state
        if att is not None and att.initial is not None:
            bounds.append(np.asarray(att.initial, float))
        return (tuple(None if f is None else f.serialize() for f in funcs),
                tuple(np.asarray(b, float).tobytes() for b in bounds),
                pr.t0_value, pr.tf_value, self.free_T, tuple((v.name, v.size) for v in pr.parameters),
                tuple(v.name for v in self.fixed_params), tuple((k, v.start, v.stop) for k, v in self.slices.items()),
                self.M, self.method.form, self.att_kind, self.span, self.axis is None)

    # ------------------------------------------------------------------ equations
    def _build(self):
        pr, M, nx, fns = self.problem, self.M, self.nx, self.fns
        S = ca.MX
        z = S.sym("z", self.nz)
        pfix = S.sym("pfix", self.pfix_value.size)
        xref = S.sym("xref", M * nx)
        sl = self.slices
        X = ca.reshape(z[sl["X"]], nx, M)  # column j = node j
        T = z[sl["T"]] if self.free_T else S(pr.tf_value - pr.t0_value)
        parts = {}
        for store, src in ((self.fixed_params, pfix), (self.free_params, z[sl["pf"]])):
            off = 0
            for v in store:
                parts[v.name] = src[off:off + v.size]
                off += v.size
        p = ca.vertcat(*[parts[v.name] for v in pr.parameters]) if pr.parameters else S(0, 1)
        span = self.span
        c = span * T / (2 * np.pi)
        Dh, DhT = _fourier_D(M)
        xi = 2 * np.pi * np.arange(M) / M
        t = pr.t0_value + c * ca.DM(xi).T  # (1, M)
        P = ca.repmat(p, 1, M)
        U = ca.reshape(z[sl["U"]], pr.nu, M) if pr.nu else S.zeros(0, M)
        if self.has_att:
            rep = self.rep
            A = ca.reshape(z[sl["A"]], rep.rows, M)  # column j = node data of node j
            pose = _pose_function(rep, M)
            Rn = A if pose is None else pose(A)  # (9, M) column-major rotations
        else:
            Rn = S.zeros(9, M)
        F = fns.f.map(M)(X, U, P, t, Rn)
        eqs = []
        if self.method.form == "differentiation":
            eqs.append(ca.vec(ca.mtimes(X, DhT) - c * F))
        else:
            BhT = _fourier_B(M)[1]
            xbar = z[sl["xbar"]]
            eqs.append(ca.vec(X - ca.repmat(xbar, 1, M) - c * ca.mtimes(F, BhT)))
            eqs.append(ca.sum2(F) / M)
        n_node = len(eqs)  # the state-collocation rows; their Jacobian is assembled numerically
        if self.has_att:
            W = fns.omega.map(M)(X, U, P, t, Rn)
            wg = rep.grid_velocity(A, Dh)  # per unit xi: paper eq. 42 / 48 with the Fourier D^
            if self.axis is not None:  # R = exp(nu t skew(a)) Q: omega = omega_Q + nu Q^T a
                nu = z[sl["nu"]]
                a = z[sl["axis"]]
                eqs.append(ca.sumsqr(a) - 1)
                wg = wg + c * nu * _axis_function(rep, M)(A, ca.repmat(a, 1, M))
            eqs.append(ca.vec(wg - c * W))
            eqs.append(ca.vec(_node_constraints_function(rep, M)(A)))
        # boundary / events (x0 = xf = X_0, attitude at node 0)
        x0 = X[:, 0]
        R0 = Rn[:, 0]
        ev = fns.boundary(x0, x0, pr.t0_value, pr.t0_value + T, p, R0, R0)
        self.n_events = int(ev.numel())
        if self.n_events:
            if not np.allclose(fns.event_lower, fns.event_upper):
                raise ValueError("inequality events are not supported by the periodic transcription")
            eqs.append(ev - ca.DM(fns.event_lower))
        xin = pr.x_initial
        fixed_idx = np.flatnonzero(np.isfinite(xin))
        if fixed_idx.size:
            eqs.append(x0[fixed_idx.tolist()] - ca.DM(xin[fixed_idx]))
        if self.has_att and pr.attitude_state.initial is not None:
            Ri = ca.DM(pr.attitude_state.initial)
            eqs.append(axial(ca.mtimes(Ri.T, ca.reshape(R0, 3, 3))))
        self.autonomous = not self._depends_on_t()
        self.phase = self.autonomous and fixed_idx.size == 0
        if self.phase:
            Xr = ca.reshape(xref, nx, M)
            eqs.append(ca.sum2(ca.sum1(X * ca.mtimes(Xr, DhT))) / M)
        r = ca.vertcat(*eqs)
        self.nr = int(r.numel())
        self.z_sym, self.r_sym, self.pfix_sym, self.xref_sym = z, r, pfix, xref
        self.residual = ca.Function("hb_residual", [z, pfix, xref], [r])
        # the remaining rows (attitude kinematics, events, fixed values, phase condition) are
        # few or node-local: their Jacobian by CasADi is cheap to build
        tail = ca.vertcat(*eqs[n_node:]) if len(eqs) > n_node else S(0, 1)
        self._tail_r = ca.Function("hb_tail_r", [z, pfix, xref], [tail])
        self._tail = ca.Function("hb_tail", [z, pfix, xref], [tail, ca.jacobian(tail, z), ca.jacobian(tail, pfix)])
        self._jacobian = None
        self._setup_numeric(Dh, xi)
        self._F = ca.Function("hb_F", [z, pfix], [F, T, p, Rn])
        self.n_path = int(fns.path.numel_out(0)) * M
        self._cost_args = (X, U, P, t, Rn, c, x0, T, p, R0)
        self._cost_fn = None

    @property
    def _cost(self) -> ca.Function:
        """``(cost, vec(path)) = _cost(z, pfix)`` (built on first use): the trapezoid rule
        (spectral quadrature over the span) of the Lagrange term plus the Mayer term, and the
        path constraints at the nodes."""
        if self._cost_fn is None:
            pr, M, fns = self.problem, self.M, self.fns
            X, U, P, t, Rn, c, x0, T, p, R0 = self._cost_args
            Lj = fns.lagrange.map(M)(X, U, P, t, Rn)
            cost = c * 2 * np.pi / M * ca.sum2(Lj) + fns.mayer(x0, x0, pr.t0_value, pr.t0_value + T, p, R0, R0)
            gp = fns.path.map(M)(X, U, P, t, Rn)
            self._cost_fn = ca.Function("hb_cost", [self.z_sym, self.pfix_sym], [cost, ca.vec(gp)])
        return self._cost_fn

    @property
    def jacobian(self) -> ca.Function:
        """``(dr/dz, dr/dpfix) = jacobian(z, pfix, xref)`` (built on first use)."""
        if self._jacobian is None:
            z, r, pfix, xref = self.z_sym, self.r_sym, self.pfix_sym, self.xref_sym
            self._jacobian = ca.Function("hb_jacobian", [z, pfix, xref], [ca.jacobian(r, z), ca.jacobian(r, pfix)])
        return self._jacobian

    # ------------------------------------------------------------------ numeric residual / Jacobian
    def _setup_numeric(self, Dh, xi):
        """Index patterns of the numerically assembled state-collocation Jacobian.

        The rows ``D^ X - c F`` (or the Birkhoff rows) have the Jacobian
        ``K + W dF``: ``K`` constant (``kron(D^, I)`` on the X columns; Birkhoff: identity
        and the ``xbar`` columns), ``W = -c I`` (Birkhoff: ``[-c kron(B^, I); kron(1^T, I)/M]``)
        and ``dF`` block diagonal in the nodes (``df/dx, df/du, df/dR``) plus dense
        period and free-parameter columns; the node derivatives come from one small SX
        function of one node lifted with ``map(M)`` (see :func:`_node_function`)."""
        pr, M, nx, sl, nz = self.problem, self.M, self.nx, self.slices, self.nz
        self._Dh, self._xi = Dh, xi
        self._node = _node_function(self.fns.f, M)
        self._pose = _pose_function(self.rep, M, derivative=True) if self.has_att else None
        idx = np.arange(pr.np)
        self._p_fix_idx = (np.concatenate([idx[v.slice] for v in self.fixed_params]) if self.fixed_params
                           else np.zeros(0, int))
        self._p_free_idx = (np.concatenate([idx[v.slice] for v in self.free_params]) if self.free_params
                            else np.zeros(0, int))
        nn = nx * M
        x0 = sl["X"].start
        j, k, i = np.meshgrid(np.arange(M), np.arange(M), np.arange(nx), indexing="ij")
        kr_rows, kr_cols = (j * nx + i).ravel(), (k * nx + i).ravel()  # pattern of kron(A, I_nx)
        if self.method.form == "differentiation":
            self._K_coo = (kr_rows, x0 + kr_cols, np.repeat(Dh.ravel(), nx))
            self._K = sp.csc_matrix((self._K_coo[2], self._K_coo[:2]), shape=(nn, nz))
        else:
            Bh = _fourier_B(M)[0]
            self._Bh = Bh
            xb = np.arange(sl["xbar"].start, sl["xbar"].stop)
            rows = np.r_[np.arange(nn), np.arange(nn)]
            cc = np.r_[x0 + np.arange(nn), np.tile(xb, M)]
            data = np.r_[np.ones(nn), -np.ones(nn)]
            self._K = sp.csc_matrix((data, (rows, cc)), shape=(nn + nx, nz))
            self._WB = sp.csr_matrix((np.repeat(Bh.ravel(), nx), (kr_rows, kr_cols)), shape=(nn, nn))
            self._Wmean = sp.csr_matrix((np.full(nn, 1.0 / M), (np.tile(np.arange(nx), M), np.arange(nn))),
                                        shape=(nx, nn))
        self._Kd = None  # dense copy of K, made on first dense assembly
        # dF pattern: node blocks (rows j*nx + i, columns off + j*nc + k), then dense columns
        rows, cols = [], []

        def block(off, nc):
            j, i, k = np.meshgrid(np.arange(M), np.arange(nx), np.arange(nc), indexing="ij")
            rows.append((j * nx + i).ravel())
            cols.append((off + j * nc + k).ravel())
        block(sl["X"].start, nx)
        if pr.nu:
            block(sl["U"].start, pr.nu)
        if self.has_att:
            block(sl["A"].start, self.rep.rows)
        dense = ([sl["T"].start] if self.free_T else []) + list(range(sl["pf"].start, sl["pf"].stop))
        for col in dense:
            rows.append(np.arange(nn))
            cols.append(np.full(nn, col))
        self._dF_rows, self._dF_cols = np.concatenate(rows), np.concatenate(cols)

    def _nodes(self, z, pfix):
        """Node values and derivatives of f at ``z``: dict with X, F (nx, M), c, fx (M, nx, nx), ..."""
        pr, M, nx, sl = self.problem, self.M, self.nx, self.slices
        z = np.asarray(z, float).ravel()
        X = z[sl["X"]].reshape(M, nx).T
        T = float(z[sl["T"]][0]) if self.free_T else pr.tf_value - pr.t0_value
        p = np.zeros(pr.np)
        p[self._p_fix_idx] = np.asarray(pfix, float).ravel()
        p[self._p_free_idx] = z[sl["pf"]]
        c = self.span * T / (2 * np.pi)
        t = pr.t0_value + c * self._xi
        U = z[sl["U"]].reshape(M, pr.nu).T if pr.nu else np.zeros((0, M))
        dR = None
        if not self.has_att:
            Rn = np.zeros((9, M))
        elif self._pose is None:  # the node data are vec(R)
            Rn = z[sl["A"]].reshape(M, 9).T
        else:
            nr = self.rep.rows
            Rq, dR = self._pose(z[sl["A"]].reshape(M, nr).T)
            Rn, dR = Rq.full(), dR.full().reshape(9, M, nr).transpose(1, 0, 2)
        out = self._node(X, U, p, t[None, :], Rn)
        blk = lambda a, n: a.full().reshape(nx, M, n).transpose(1, 0, 2)  # (M, nx, n)
        nodes = {"X": X, "F": out[0].full(), "c": c, "p": p, "fx": blk(out[1], nx), "fu": blk(out[2], pr.nu),
                 "fp": blk(out[3], pr.np), "ft": out[4].full(), "fR": blk(out[5], 9)}
        if dR is not None:
            nodes["fR"] = np.einsum("jik,jkl->jil", nodes["fR"], dR)
        return nodes

    def _node_rows(self, z, nd):
        X, F, c = nd["X"], nd["F"], nd["c"]
        if self.method.form == "differentiation":
            return (X @ self._Dh.T - c * F).ravel(order="F")
        xbar = np.asarray(z, float)[self.slices["xbar"]]
        return np.r_[(X - xbar[:, None] - c * F @ self._Bh.T).ravel(order="F"), F.sum(axis=1) / self.M]

    def jacobians(self, z, pfix=None, xref=None, dense=False):
        """Residual and Jacobians, assembled numerically.

        Parameters
        ----------
        z : ndarray, shape (nz,)
        pfix : ndarray, optional
            Values of the fixed parameters (default ``pfix_value``).
        xref : ndarray, optional
            Reference of the integral phase condition (default ``xref_value``).
        dense : bool
            Return ``Jz`` as a dense ndarray (small grids: dense LU is faster).

        Returns
        -------
        r : ndarray, shape (nr,)
        Jz : scipy.sparse.csc_matrix or ndarray, shape (nr, nz)
            ``dr/dz``.
        Jp : ndarray, shape (nr, n_pfix)
            ``dr/dpfix``.
        """
        pfix = self.pfix_value if pfix is None else pfix
        xref = self.xref_value if xref is None else xref
        pr, M, nx = self.problem, self.M, self.nx
        nd = self._nodes(z, pfix)
        F, c = nd["F"], nd["c"]
        data = [nd["fx"].ravel()]
        if pr.nu:
            data.append(nd["fu"].ravel())
        if self.has_att:
            data.append(nd["fR"].ravel())
        cols = []
        if self.free_T:  # through t_j = t0 + c xi_j
            cols.append((nd["ft"] * (self.span / (2 * np.pi)) * self._xi[None, :]).ravel(order="F")[:, None])
        if self._p_free_idx.size:
            cols.append(nd["fp"][:, :, self._p_free_idx].reshape(M * nx, -1))
        if cols:
            data.append(np.hstack(cols).ravel(order="F"))
        data = np.concatenate(data)
        dFp = nd["fp"][:, :, self._p_fix_idx].reshape(M * nx, -1)
        dc = self.span / (2 * np.pi)  # dc/dT
        diff = self.method.form == "differentiation"
        if diff:
            gT = -dc * F.ravel(order="F")
            Jpn = -c * dFp
        else:
            gT = np.r_[-dc * (F @ self._Bh.T).ravel(order="F"), np.zeros(nx)]
            Jpn = np.vstack([-c * (self._WB @ dFp), self._Wmean @ dFp])
        rt, Jtz, Jtp = self._tail(z, pfix, xref)
        r = np.r_[self._node_rows(z, nd), np.asarray(rt).ravel()]
        if dense:
            if self._Kd is None:
                self._Kd = self._K.toarray()
            if diff:
                Jn = self._Kd.copy()
                Jn[self._dF_rows, self._dF_cols] -= c * data
            else:
                dF = np.zeros((M * nx, self.nz))
                dF[self._dF_rows, self._dF_cols] = data
                Jn = self._Kd + np.vstack([-c * (self._WB @ dF), self._Wmean @ dF])
            if self.free_T:
                Jn[:, self.slices["T"].start] += gT
            Jz = np.vstack([Jn, Jtz.full()])
        else:
            tail = to_csc(Jtz).tocoo()
            if diff:  # one COO -> CSC conversion of all parts
                Kr, Kc, Kd = self._K_coo
                rows, cols, vals = [Kr, self._dF_rows], [Kc, self._dF_cols], [Kd, -c * data]
            else:
                dF = sp.csc_matrix((data, (self._dF_rows, self._dF_cols)), shape=(M * nx, self.nz))
                Jn = (self._K + sp.vstack([-c * (self._WB @ dF), self._Wmean @ dF], format="csc")).tocoo()
                rows, cols, vals = [Jn.row], [Jn.col], [Jn.data]
            if self.free_T:
                rows.append(np.arange(gT.size))
                cols.append(np.full(gT.size, self.slices["T"].start))
                vals.append(gT)
            rows.append(tail.row + gT.size)
            cols.append(tail.col)
            vals.append(tail.data)
            Jz = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                               shape=(self.nr, self.nz))
        Jp = np.vstack([Jpn, np.asarray(Jtp.full(), float)])
        return r, Jz, Jp

    def _depends_on_t(self) -> bool:
        f = self.fns.f
        ins = [f.sx_in(i) for i in range(f.n_in())]
        out = f.call(ins)[0]
        dep = bool(ca.depends_on(out, ins[3]))
        if self.fns.omega is not None:
            dep = dep or bool(ca.depends_on(self.fns.omega.call(ins)[0], ins[3]))
        return dep

    # ------------------------------------------------------------------ guesses
    def initial_guess(self, guess=None) -> np.ndarray:
        """Unknown vector from a previous :class:`PeriodicSolution` or the problem's meta guess."""
        pr, M, meta = self.problem, self.M, self.problem.meta
        z = np.zeros(self.nz)
        if guess is not None:
            T = guess.period
            tt = self.span * T * np.arange(M) / M
            X = guess(tt)
            Ratt = guess.attitude(tt) if self.has_att and guess.R is not None else None
            nu = guess.nu
            pf = guess.params
        else:
            T = float(meta.get("period_guess", pr.tf_guess if self.free_T else pr.tf_value))
            if not self.free_T:
                T = pr.tf_value - pr.t0_value
            tt = pr.t0_value + self.span * T * np.arange(M) / M
            if "guess_state" in meta:
                X = np.asarray(meta["guess_state"](tt), float).reshape(M, self.nx)
            else:
                X = np.tile(pr.x_guess, (M, 1))
            Ratt = None
            if self.has_att:
                if "guess_attitude" in meta:
                    Ratt = np.asarray(meta["guess_attitude"](tt), float).reshape(M, 3, 3)
                else:
                    Ratt = np.tile(np.eye(3), (M, 1, 1))
            nu = 0.0
            if self.axis is not None and "guess_attitude" in meta:
                RT = np.asarray(meta["guess_attitude"](np.array([pr.t0_value + T])), float).reshape(3, 3)
                phi = np.asarray(log_so3(RT @ Ratt[0].T, orthogonalize=True))
                nu = float(phi @ self.axis) / T
            pf = {v.name: v.guess for v in self.free_params}
        z[self.slices["X"]] = X.ravel()
        if pr.nu:
            U0 = guess.u if (guess is not None and guess.u is not None and len(guess.u) == M) else None
            z[self.slices["U"]] = (U0 if U0 is not None else np.tile(pr.u_guess, (M, 1))).ravel()
        if self.has_att:
            if self.axis is not None and guess is None:
                Ratt = np.stack([exp_so3(-nu * (tt[j] - pr.t0_value) * self.axis) @ Ratt[j] for j in range(M)])
            z[self.slices["A"]] = self.rep.encode(Ratt).ravel()  # quaternions: sign-continuous
        if self.method.form == "birkhoff":
            z[self.slices["xbar"]] = X.mean(axis=0)
        if self.free_T:
            z[self.slices["T"]] = T
        if self.free_params:
            z[self.slices["pf"]] = np.concatenate([np.asarray(pf.get(v.name, v.guess), float).reshape(-1)
                                                   for v in self.free_params])
        if self.axis is not None:
            z[self.slices["nu"]] = nu
            z[self.slices["axis"]] = self.axis if guess is None else guess.axis
        self.xref_value = X.ravel().copy()
        return z

    # ------------------------------------------------------------------ solve
    def newton(self, z0, pfix=None, xref=None, extra=None):
        """Damped Newton / Gauss-Newton on ``residual(z) = 0`` (plus optional ``extra``
        equations ``extra(z) -> (r, J)``).  Returns (z, residual max-norm, iterations, status)."""
        pfix = self.pfix_value if pfix is None else pfix
        xref = self.xref_value if xref is None else xref
        tol = self.method.tol
        z = np.array(z0, float)

        def evaluate(z):
            r = np.asarray(self.residual(z, pfix, xref)).ravel()
            if extra is not None:
                r = np.r_[r, extra(z)[0]]
            return r
        r = evaluate(z)
        nrm = np.linalg.norm(r)
        status = "max_iter"
        it = 0
        for it in range(1, self.method.max_iter + 1):
            if not np.all(np.isfinite(r)):
                status = "non-finite residual"
                break
            if np.max(np.abs(r)) <= tol:
                status = "converged"
                it -= 1
                break
            J = self.jacobians(z, pfix, xref, dense=not self.has_att)[1]
            if sp.issparse(J) and self.nz <= _DENSE_MAX:
                J = J.toarray()  # dense LU is faster up to a few thousand unknowns
            if extra is not None:
                Je = extra(z)[1]
                J = (np.vstack([J, Je.toarray() if sp.issparse(Je) else np.asarray(Je)]) if isinstance(J, np.ndarray)
                     else sp.vstack([J, sp.csc_matrix(Je)]).tocsc())
            dz = sparse_solve(J, -r)
            alpha = 1.0
            while True:
                zn = z + alpha * dz
                rn = evaluate(zn)
                nn = np.linalg.norm(rn)
                if np.isfinite(nn) and nn <= (1 - 1e-4 * alpha) * nrm or alpha < 1e-3:
                    break
                alpha *= 0.5
            if not np.isfinite(nn):
                status = "non-finite residual"
                break
            stalled = nn >= nrm * (1 - 1e-12) and alpha < 1e-3
            z, r, nrm = zn, rn, nn
            if stalled:
                status = ("converged" if np.max(np.abs(r)) <= 1e3 * tol
                          else "stalled (no decrease along the Newton direction)")
                break
            if np.max(np.abs(alpha * dz)) <= 1e-15 * (1 + np.max(np.abs(z))):
                status = "converged" if np.max(np.abs(r)) <= 1e3 * tol else "stalled (zero step)"
                break
        if status == "max_iter" and np.max(np.abs(r)) <= tol:
            status = "converged"
        return z, float(np.max(np.abs(r))) if r.size else 0.0, it, status

    def ipopt(self, z0, pfix=None, xref=None):
        """Solve the collocation equations as constraints of an NLP with IPOPT
        (objective: the problem's cost, or 0 for a feasibility problem)."""
        pfix = self.pfix_value if pfix is None else pfix
        xref = self.xref_value if xref is None else xref
        pr, M = self.problem, self.M
        obj, gpath = self._cost(self.z_sym, pfix)
        g = ca.vertcat(self.residual(self.z_sym, pfix, xref), gpath)
        nlp = {"x": self.z_sym, "f": obj, "g": g}
        S = ca.nlpsol("hb", "ipopt", nlp, {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                                           "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": max(self.method.tol, 1e-12),
                                           "ipopt.max_iter": 1000})
        lbx = -np.inf * np.ones(self.nz)
        ubx = np.inf * np.ones(self.nz)
        sl = self.slices
        lbx[sl["X"]], ubx[sl["X"]] = np.tile(pr.x_lower, M), np.tile(pr.x_upper, M)
        if pr.nu:
            lbx[sl["U"]], ubx[sl["U"]] = np.tile(pr.u_lower, M), np.tile(pr.u_upper, M)
        if self.free_T:
            lbx[sl["T"]], ubx[sl["T"]] = pr.tf_bounds
        if self.free_params:
            lbx[sl["pf"]] = np.concatenate([v.lower for v in self.free_params])
            ubx[sl["pf"]] = np.concatenate([v.upper for v in self.free_params])
        lbg = np.r_[np.zeros(self.nr), np.tile(self.fns.path_lower, M)]
        ubg = np.r_[np.zeros(self.nr), np.tile(self.fns.path_upper, M)]
        out = S(x0=z0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        z = np.asarray(out["x"]).ravel()
        r = np.asarray(self.residual(z, pfix, xref)).ravel()
        if self.n_path:  # path-constraint violation counts as residual
            gv = np.asarray(self._cost(z, pfix)[1]).ravel()
            viol = np.maximum(np.tile(self.fns.path_lower, M) - gv, gv - np.tile(self.fns.path_upper, M))
            r = np.r_[r, np.maximum(viol, 0.0)]
        st = S.stats()
        self.last_objective = float(out["f"])
        return z, float(np.max(np.abs(r))), int(st.get("iter_count", -1)), st.get("return_status", "?")

    def solve(self, z0, pfix=None, xref=None, verify=True) -> "PeriodicSolution":
        """Solve from ``z0`` and wrap the result (see :class:`PeriodicSolution`)."""
        t0 = time.perf_counter()
        reason = self.problem.meta.get("no_orbit")
        if reason:
            return self.unpack(z0, pfix, residual=np.inf, iterations=0, status="not attempted",
                               success=False, reason=reason, solve_time=0.0)
        if self.method.solver == "ipopt":
            z, res, it, status = self.ipopt(z0, pfix, xref)
            conv = res <= 1e3 * self.method.tol
        else:
            z, res, it, status = self.newton(z0, pfix, xref)
            conv = status == "converged"
        elapsed = time.perf_counter() - t0
        reason = None if conv else f"solver did not converge ({status}, residual {res:.2e})"
        sol = self.unpack(z, pfix, residual=res, iterations=it, status=status, success=conv,
                          reason=reason, solve_time=elapsed)
        if conv and verify:
            sol.verify()
        return sol

    def unpack(self, z, pfix=None, **info) -> "PeriodicSolution":
        pfix = self.pfix_value if pfix is None else np.asarray(pfix, float)
        pr, M = self.problem, self.M
        sl = self.slices
        X = z[sl["X"]].reshape(M, self.nx)
        T = float(z[sl["T"]][0]) if self.free_T else pr.tf_value - pr.t0_value
        p = self._F(z, pfix)[2]
        p = np.asarray(p).ravel()
        params = {v.name: (p[v.slice].tolist() if v.size > 1 else float(p[v.slice][0])) for v in pr.parameters}
        R = q = None
        nu = float(z[sl["nu"]][0]) if self.axis is not None else 0.0
        info["axis"] = np.array(z[sl["axis"]]) if self.axis is not None else None
        if self.has_att:
            A = np.asarray(z, float)[sl["A"]].reshape(M, self.rep.rows)
            R = self.rep.decode(A)[0]
            if self.rep.storage == "quaternion":  # node data are quaternions: report them
                q = A[:, :4].copy()
        u = z[sl["U"]].reshape(M, pr.nu) if pr.nu else None
        sol = PeriodicSolution(problem=pr, transcription=self, z=np.array(z), pfix=pfix,
                               x=X, R=R, q=q, period=T, params=params, nu=nu, u=u, **info)
        if pr.nu or self.method.solver == "ipopt":
            sol.extra["objective"] = float(self._cost(z, pfix)[0])
        return sol


@dataclass
class PeriodicSolution:
    """A periodic solution found by :class:`FourierCollocation`.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Collocation times ``t0 + span T j / M``.
    x : ndarray, shape (M, nx)
    R : ndarray, shape (M, 3, 3) or None
        Node attitudes; with a precession axis these are the periodic factors Q_j
        (``R(t) = exp(nu t skew(a)) Q(t)``, use :meth:`attitude`).
    q : ndarray, shape (M, 4) or None
        Node quaternions (quaternion metrics).
    period : float
    params : dict
        All problem parameters (fixed and solved for).
    success : bool
        Converged **and** verified periodic.
    reason : str or None
        Why ``success`` is False.
    residual : float
        Max-norm of the collocation equations.
    defect : float or None
        Closure of the orbit re-integrated with DOP853 (rtol 1e-12) in 8 segments
        (see :meth:`verify`).
    """

    problem: object
    transcription: Transcription
    z: np.ndarray
    pfix: np.ndarray
    x: np.ndarray
    R: Optional[np.ndarray]
    q: Optional[np.ndarray]
    period: float
    params: dict
    nu: float
    residual: float
    iterations: int
    status: str
    success: bool
    reason: Optional[str]
    solve_time: float
    axis: Optional[np.ndarray] = None
    u: Optional[np.ndarray] = None
    defect: Optional[float] = None
    floquet: Optional[np.ndarray] = None
    extra: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- basics
    @property
    def points(self) -> int:
        return self.transcription.M

    @property
    def span(self) -> float:
        return self.transcription.span * self.period

    @property
    def t(self) -> np.ndarray:
        return self.problem.t0_value + self.span * np.arange(self.points) / self.points

    @property
    def basis(self) -> Fourier:
        return Fourier(self.points, period=self.span)

    def __call__(self, t) -> np.ndarray:
        """Trigonometric interpolant of the states, shape (len(t), nx)."""
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        return self.basis.interpolation_matrix(t) @ self.x

    def attitude(self, t) -> np.ndarray:
        """Attitude at times ``t`` (matrix-metric interpolation of the node attitudes and,
        with a precession axis, the factor ``exp(nu t skew(a))``), shape (len(t), 3, 3)."""
        if self.R is None:
            raise ValueError("the problem has no attitude")
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        Q = np.asarray(interpolate(self.basis, self.R, scheme="matrix")(t))
        ax = self.axis
        if ax is not None:
            Q = np.stack([exp_so3(self.nu * tk * ax) @ Qk for tk, Qk in zip(t, Q)])
        return Q

    def coefficients(self) -> np.ndarray:
        """Real Fourier coefficients of the node states, shape (M, nx) (basis layout)."""
        return self.basis.to_coefficients(self.x)

    def harmonic_content(self) -> np.ndarray:
        """Magnitude of each harmonic, max over states, relative to the largest harmonic
        (``|a_l, b_l|`` for l = 0..H), shape (H + 1,)."""
        c = self.coefficients()
        M = self.points
        K = (M - 1) // 2
        mags = [np.max(np.abs(c[0]))]
        for l in range(1, K + 1):
            mags.append(np.max(np.hypot(c[2 * l - 1], c[2 * l])))
        if M % 2 == 0:
            mags.append(np.max(np.abs(c[-1])))
        mags = np.array(mags)
        return mags / max(np.max(mags[1:]) if mags.size > 1 else 1.0, 1e-300)

    @property
    def spectral_tail(self) -> float:
        """Relative size of the highest harmonic (accuracy estimate of the truncation)."""
        return float(self.harmonic_content()[-1])

    def amplitude(self, index: Optional[int] = None, samples: int = 2001) -> float:
        """max |x_index| over the period (dense trigonometric interpolant)."""
        if index is None:
            index = int(self.problem.meta.get("amplitude_state", 0))
        from scipy.optimize import minimize_scalar
        tt = self.problem.t0_value + np.linspace(0, self.span, samples, endpoint=False)
        vals = np.abs(self(tt)[:, index])
        k = int(np.argmax(vals))
        h = self.span / samples
        g = lambda s: -abs(float(self(np.array([s]))[0, index]))
        res = minimize_scalar(g, bounds=(tt[k] - h, tt[k] + h), method="bounded",
                              options={"xatol": 1e-12 * max(1.0, self.span)})
        return float(max(vals[k], -res.fun))

    # ---------------------------------------------------------------- verification
    def rhs(self):
        """numpy right-hand side ``(t, y)`` of the states (and attitude, 9 column-major
        entries after the states when the problem has one) at the solution's parameters."""
        fns = self.transcription.fns
        pr = self.problem
        p = np.array([0.0] * pr.np)
        for v in pr.parameters:
            p[v.slice] = self.params[v.name]
        nx = pr.nx
        xs = ca.SX.sym("x", nx)
        rs = ca.SX.sym("r", 9)
        ts = ca.SX.sym("t")
        u = ca.SX.sym("u", pr.nu)
        rhs = fns.f(xs, u, p, ts, rs)
        if self.R is not None:
            w = fns.omega(xs, u, p, ts, rs)
            Rm = ca.reshape(rs, 3, 3)
            rhs = ca.vertcat(rhs, ca.vec(ca.mtimes(Rm, skew(w))))
        F = ca.Function("rhs", [ts, ca.vertcat(xs, rs) if self.R is not None else xs, u], [rhs])
        if pr.nu:  # controls: trigonometric interpolant of the node controls
            return lambda t, y: np.asarray(F(t, y, self.control(np.array([t]))[0])).ravel()
        return lambda t, y: np.asarray(F(t, y, np.zeros(0))).ravel()

    def control(self, t) -> np.ndarray:
        """Trigonometric interpolant of the node controls, shape (len(t), nu)."""
        if self.u is None:
            raise ValueError("the problem has no controls")
        t = np.atleast_1d(np.asarray(t, float)) - self.problem.t0_value
        return self.basis.interpolation_matrix(t) @ self.u

    def initial_value(self) -> np.ndarray:
        """State (and attitude) at t0 as a flat vector for integration."""
        y = self.x[0].copy()
        if self.R is not None:
            y = np.r_[y, self.R[0].T.ravel()]
        return y

    def verify(self, rtol: float = 1e-12, atol: float = 1e-12, segments: int = 8) -> float:
        """Re-integrate the orbit with DOP853 and set ``defect``; ``success = False`` if it
        exceeds the method's ``verify_tol``.

        The period is cut into ``segments`` equal pieces; each is integrated from the
        trigonometric interpolant (node 0 for the first) and must land on the start of the
        next one, the last on ``x(0)`` (and ``exp(nu T skew(a)) R(0)``).  ``defect`` is the
        largest mismatch.  Short segments keep the check meaningful for strongly unstable
        orbits, where one-period closure amplifies the collocation error by the largest
        Floquet multiplier.
        """
        T = self.period
        t0 = self.problem.t0_value
        S = max(1, int(segments))
        tk = t0 + T * np.arange(S) / S
        Y = self(tk)
        if self.R is not None:
            Ra = self.attitude(tk)
            Ra[0] = self.attitude(np.array([t0]))[0] if self.axis is not None else self.R[0]
            Y = np.hstack([Y, np.transpose(Ra, (0, 2, 1)).reshape(S, 9)])
        Y[0] = self.initial_value()
        end = Y[0].copy()
        nx = self.problem.nx
        if self.R is not None and self.axis is not None:
            Rend = exp_so3(self.nu * T * self.axis) @ self.R[0]
            end[nx:] = Rend.T.ravel()
        targets = np.vstack([Y[1:], end[None, :]])
        rhs = self.rhs()
        d, ok = 0.0, True
        try:
            for k in range(S):
                sol = solve_ivp(rhs, (tk[k], tk[k] + T / S), Y[k], method="DOP853", rtol=rtol, atol=atol)
                ok = ok and sol.success
                d = max(d, float(np.max(np.abs(sol.y[:, -1] - targets[k]))))
        except Exception as exc:  # pragma: no cover - integrator failure
            self.defect, self.success, self.reason = np.inf, False, f"re-integration failed: {exc}"
            return self.defect
        self.defect = float(d)
        if not ok or not d <= self.transcription.method.verify_tol:
            self.success = False
            self.reason = (f"not periodic: the re-integrated orbit misses closure by {d:.2e} "
                           f"(> {self.transcription.method.verify_tol:.0e})")
        return self.defect

    def to_dict(self) -> dict:
        """JSON-ready record (keys of the ``spectraltraj periodic`` command)."""
        out = {
            "problem": self.problem.name,
            "params": self.params,
            "points": self.points,
            "period": self.period,
            "amplitude": self.amplitude(0) if np.all(np.isfinite(self.x)) else None,
            "residual": self.residual,
            "success": bool(self.success),
            "reason": self.reason,
            "defect": self.defect,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "spectral_tail": self.spectral_tail if np.all(np.isfinite(self.x)) else None,
            "harmonic_content": self.harmonic_content().tolist() if np.all(np.isfinite(self.x)) else None,
        }
        if self.floquet is not None:
            out["floquet_multipliers"] = [[float(m.real), float(m.imag)] for m in self.floquet]
            out["stable"] = self.extra.get("stable")
        if self.R is not None:
            out["attitude"] = self.transcription.att_kind
        out.update({k: v for k, v in self.extra.items() if k not in out})
        return out
