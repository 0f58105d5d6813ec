"""The harmonic-balance equations of one problem on one grid (:class:`Transcription`):
unknown layout, CasADi residual, numerically assembled Jacobian, initial guess."""
from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import scipy.sparse as sp

from spectraltraj.kinematics import axial, exp_so3, log_so3

from .cache import (_BUILD_CACHE, _axis_function, _node_constraints_function, _node_function,
                    _pose_function)
from .config import ATTITUDE_SCHEMES
from .linalg import _fourier_B, _fourier_D, to_csc
from .newton import NewtonSolver
from .solution import PeriodicSolution

if TYPE_CHECKING:  # pragma: no cover
    from .config import FourierCollocation

__all__ = ["Transcription"]


class Transcription(NewtonSolver):
    """The collocation equations of one problem on one grid.

    Attributes
    ----------
    nz : int
        Number of unknowns; ``z`` = [X (M, nx) row-major, attitude (M, rep.rows), xbar, T,
        free parameters, nu].
    rep : Representation or None
        The attitude's grid representation (``method.representation``; None without attitude).
    span : int
        Periods covered by the M points (``method.scheme.span`` with an attitude, else
        ``method.span``).
    orbit_span : int
        Periods ``T`` of the problem in the period of the orbit: ``method.span`` without
        attitude (a ``span T``-periodic orbit, e.g. period-doubled), 1 with one.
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
        if problem.nu and problem.orbit.attitude_axis is not None:
            raise ValueError("controls with a precessing attitude are not supported")
        self.problem = problem
        self.method = method
        M = self.M = method.points
        self.fns = problem.functions()
        orbit = problem.orbit
        nx = self.nx = problem.nx
        att = problem.attitude_state
        self.has_att = att is not None
        self.att_kind = method.attitude if self.has_att else None
        self.rep = method.representation if self.has_att else None
        span = getattr(method, "span", 1)
        if span != 1 and (self.has_att or problem.nu):
            raise ValueError(f"`span` = {span} of the method needs a problem without attitude or controls "
                             f"(an attitude's span is its scheme's)")
        self.span = method.scheme.span if self.has_att else span
        # periods T of the problem in the period of the orbit: the grid span of a state-only
        # problem (the attitude schemes' double span is a representation device, the orbit has period T)
        self.orbit_span = 1 if self.has_att else span
        axis = orbit.attitude_axis if self.has_att else None
        self.axis = None if axis is None else np.asarray(axis, float) / np.linalg.norm(axis)
        if self.axis is not None and not method.scheme.precession:
            ok = " or ".join(f"attitude={k!r}" for k, v in ATTITUDE_SCHEMES.items() if v.precession)
            raise ValueError(f"a precessing attitude (problem.orbit.attitude_axis) needs {ok}")

        # parameters: fixed (values) or unknown
        vals = dict(orbit.param_values)
        declared = [v.name for v in problem.parameters]
        for k in vals:
            if k not in declared:
                raise ValueError(f"Expected `problem.orbit.param_values` to name declared parameters "
                                 f"({declared}), got {k!r}")
        if fixed:
            for k in fixed:
                if k not in declared:
                    raise ValueError(f"unknown parameter {k!r}; valid: {declared}")
            vals.update(fixed)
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
        """Unknown vector from a previous :class:`PeriodicSolution` (sampled at the grid's
        ``span * guess.period * j / M``; a guess of orbit span ``k`` needs ``k`` to divide this
        grid's ``orbit_span``) or the problem's guess (``problem.orbit``), shape (nz,)."""
        pr, M, orbit = self.problem, self.M, self.problem.orbit
        z = np.zeros(self.nz)
        if guess is not None:
            g_span = getattr(getattr(guess, "transcription", None), "orbit_span", 1)
            if self.orbit_span % g_span:
                raise ValueError(f"`guess` is periodic over {g_span} periods of the problem (a grid of span {g_span}), "
                                 f"this grid's orbit over {self.orbit_span}: give a guess of span dividing "
                                 f"{self.orbit_span}")
            T = guess.period
            tt = self.span * T * np.arange(M) / M
            X = guess(tt)
            Ratt = guess.attitude(tt) if self.has_att and guess.R is not None else None
            nu = guess.nu
            pf = guess.params
        else:
            T = float(orbit.period_guess if orbit.period_guess is not None else
                      (pr.tf_guess if self.free_T else pr.tf_value))
            if not self.free_T:
                T = pr.tf_value - pr.t0_value
            tt = pr.t0_value + self.span * T * np.arange(M) / M
            if orbit.guess_state is not None:
                X = np.asarray(orbit.guess_state(tt), float).reshape(M, self.nx)
            else:
                X = np.tile(pr.x_guess, (M, 1))
            Ratt = None
            if self.has_att:
                if orbit.guess_attitude is not None:
                    Ratt = np.asarray(orbit.guess_attitude(tt), float).reshape(M, 3, 3)
                else:
                    Ratt = np.tile(np.eye(3), (M, 1, 1))
            nu = 0.0
            if self.axis is not None and orbit.guess_attitude is not None:
                RT = np.asarray(orbit.guess_attitude(np.array([pr.t0_value + T])), float).reshape(3, 3)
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
