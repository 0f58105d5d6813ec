"""Assembly of the NLP of a transcribed problem (internal).

Layout
------
Node data are stored column-wise (one column per node), so the decision vector
is node-major and the KKT matrix stays banded for node-local parts.

* ``X`` (nxs, S N + 1): states at the unique nodes (junctions shared); with
  ``attitude="quaternion"`` the last 4 rows are the quaternion;
* ``U`` (nus, S (N + 1)): controls per segment node (they may jump at
  junctions);
* ``V`` (nxs, S (N + 1)): Birkhoff derivative values (``BirkhoffPS`` only;
  unless ``pure``, its top Chebyshev/Legendre mode is constrained to zero);
* ``A`` (9 or 4, S N + 1): node attitudes (``matrix``: vec(R); ``velocity``:
  unit quaternion);
* ``W`` (3, S N (2 M + 1)): ``attitude="velocity"`` only, omega at the RK
  stage points of every interval (M = ``velocity_steps``), tied to the node
  rates by one linear constraint per segment (``W = Omega I^T``, I the
  interpolation matrix); the interval links then depend on their own samples
  only, so the Hessian stays block-sparse (measured, Bilimoria-Wie, CGL:
  N = 64 one segment, NLP build 6.6 s -> 0.64 s, solve 6.6 s -> 1.6 s;
  4 x 12: build 1.2 s -> 0.52 s; identical t_f and iterations);
* ``tf`` (free final time), ``knots`` (free interior knots), ``p``.

Time: ``t = t0 + (tf - t0) tau``, segment s covers ``tau in [k_s, k_{s+1}]``
and its basis variable ``sigma in [0, 1]``; ``h_s = dt/dsigma``.
Dynamics constraints are written ``h F - D X`` (Lagrange) and ``h F - V``
(Birkhoff) so that the multipliers divided by the quadrature weights are the
costates of ``H = L + lambda^T f`` (covector mapping).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.kinematics import matrix_to_quat, quat_conj, quat_mul, quat_to_matrix, axial, \
    param_to_matrix, exp_so3, log_so3
from spectraltraj.interpolation.symbolic import grid_omega_matrix, grid_omega_quaternion, \
    velocity_sample_points, velocity_step

_TRIU = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


class _Blocks:
    """Registry of decision-variable blocks (matrices) with bounds and guesses."""

    def __init__(self):
        self.names, self.syms, self.offsets = [], {}, {}
        self.lb, self.ub, self.x0 = {}, {}, {}
        self.size = 0

    def add(self, name, rows, cols, lb=-np.inf, ub=np.inf):
        sym = ca.MX.sym(name, rows, cols)
        self.names.append(name)
        self.syms[name] = sym
        self.offsets[name] = self.size
        self.size += rows * cols
        self.lb[name] = np.full((rows, cols), lb, dtype=float)
        self.ub[name] = np.full((rows, cols), ub, dtype=float)
        self.x0[name] = np.zeros((rows, cols))
        return sym

    def vector(self):
        return ca.vertcat(*[ca.vec(self.syms[n]) for n in self.names])

    def flat(self, store):
        return np.concatenate([np.asarray(store[n], float).reshape(-1, order="F") for n in self.names]) \
            if self.names else np.zeros(0)

    def split(self, w):
        w = np.asarray(w, dtype=float).reshape(-1)
        out = {}
        for n in self.names:
            r, c = self.syms[n].shape
            o = self.offsets[n]
            out[n] = w[o:o + r * c].reshape((r, c), order="F")
        return out


class Transcribed:
    """A problem transcribed on a grid: the NLP and the maps back to trajectories."""

    def __init__(self, problem, tr):
        self.problem, self.tr = problem, tr
        self.pf = pf = problem.functions()
        att = problem.attitude_state
        self.att = tr.attitude if att is not None else None
        self.basis = basis = tr.basis()
        self.sigma = np.asarray(basis.nodes, float)
        self.w = np.asarray(basis.weights, float)
        D, Bm = np.asarray(basis.D, float), None
        N, S = tr.nodes, tr.segments
        n = N + 1
        self.N, self.S, self.n = N, S, n
        self.nun = S * N + 1
        nx, nu, npar = problem.nx, problem.nu, problem.np
        self.nx, self.nu, self.npar = nx, nu, npar
        self.nq = 4 if self.att == "quaternion" else 0
        self.nxs = nx + self.nq
        self.nus = nu
        self.na = {"matrix": 9, "velocity": 4, "quaternion-metric": 4}.get(self.att, 0)
        self.t0 = float(problem.t0_value)
        self.node = self._node_function()

        b = self.blocks = _Blocks()
        # ---- variables
        if problem.free_final_time:
            T = b.add("tf", 1, 1, *problem.tf_bounds)
        else:
            T = ca.MX(problem.tf_value)
        if tr.free_knots:
            K = b.add("knots", S - 1, 1, 0.0, 1.0)
            taus = ca.vertcat(0.0, K, 1.0)
        else:
            taus = ca.DM(np.concatenate([[0.0], tr.knots, [1.0]]))
        P = b.add("p", npar, 1) if npar else ca.MX(0, 1)
        if npar:
            b.lb["p"][:, 0], b.ub["p"][:, 0] = problem.p_lower, problem.p_upper
        X = b.add("X", self.nxs, self.nun)
        b.lb["X"][:nx, :] = problem.x_lower[:, None]
        b.ub["X"][:nx, :] = problem.x_upper[:, None]
        U = b.add("U", self.nus, S * n) if self.nus else ca.MX(0, S * n)
        if nu:
            b.lb["U"][:nu, :] = problem.u_lower[:, None]
            b.ub["U"][:nu, :] = problem.u_upper[:, None]
        V = b.add("V", self.nxs, S * n) if tr.kind == "birkhoff" else None
        A = b.add("A", self.na, self.nun) if self.na else ca.MX(0, self.nun)
        if self.att in ("velocity", "quaternion-metric"):
            b.lb["A"][:], b.ub["A"][:] = -1.0 - 1e-9, 1.0 + 1e-9
        if self.att == "velocity":
            # omega at the RK stage points, lifted into variables (see the module docstring: without
            # them every link depends on all node rates and the exact Hessian is dense and slow to build)
            self.nsamp = N * (2 * tr.velocity_steps + 1)
            W = b.add("W", 3, S * self.nsamp)
        # boundary values as bounds
        xi, xf = problem.x_initial, problem.x_final
        for vec, col in ((xi, 0), (xf, self.nun - 1)):
            m = ~np.isnan(vec)
            b.lb["X"][:nx, col][m] = vec[m]
            b.ub["X"][:nx, col][m] = vec[m]
        self.q0_fixed = None
        fixed_att_nodes = set()
        if att is not None and att.initial is not None:
            fixed_att_nodes.add(0)
            if self.att == "matrix":
                b.lb["A"][:, 0] = b.ub["A"][:, 0] = att.initial.reshape(-1, order="F")
            else:
                q0 = matrix_to_quat(att.initial)
                self.q0_fixed = q0
                blk, rows = ("X", slice(nx, nx + 4)) if self.att == "quaternion" else ("A", slice(0, 4))
                b.lb[blk][rows, 0] = b.ub[blk][rows, 0] = q0
        if att is not None and att.final is not None and self.att == "matrix":
            fixed_att_nodes.add(self.nun - 1)
            b.lb["A"][:, -1] = b.ub["A"][:, -1] = att.final.reshape(-1, order="F")
        self.X, self.U, self.V, self.A, self.T, self.P, self.taus = X, U, V, A, T, P, taus

        # ---- constraints
        self.g, self.lbg, self.ubg, self.tags = [], [], [], {}
        J = ca.MX(0)
        sig_row = ca.DM(self.sigma).T
        w_col = ca.DM(self.w)
        Dt = ca.DM(D.T)
        if tr.kind == "birkhoff":
            Bm = np.asarray(basis.B, float)
            B1t = ca.DM(Bm[1:, :].T)
            top = np.asarray(basis.to_coefficients(np.eye(n)), float)[-1]
            top_col = ca.DM(top / np.max(np.abs(top)))
        if self.att == "matrix":
            gom = grid_omega_matrix(D)
        elif self.att == "quaternion-metric":
            gom = grid_omega_quaternion(D)
        if self.att == "velocity":
            M = tr.velocity_steps
            pts = np.concatenate([velocity_sample_points(self.sigma[k], self.sigma[k + 1], M) for k in range(N)])
            self.Wt = np.asarray(basis.interpolation_matrix(pts), float).T   # (n, N (2M + 1))
            Wt = ca.DM(self.Wt)
            vstep = velocity_step(M).map(N)
            link = self._link_function().map(N)
            dsig = ca.DM(np.diff(self.sigma)).T
        self.seg_fun_out = []
        R0v = Rfv = None
        for s in range(S):
            cx = slice(s * N, s * N + n)
            cu = slice(s * n, (s + 1) * n)
            ta, tb = taus[s], taus[s + 1]
            h = (T - self.t0) * (tb - ta)
            tn = self.t0 + (T - self.t0) * (ta + (tb - ta) * sig_row)
            Xs, Us, As = X[:, cx], U[:, cu], A[:, cx]
            F, L, G, Om, Rv = self.node.map(n)(Xs, Us, P, tn, As)
            if s == 0:
                R0v = Rv[:, 0]
            if s == S - 1:
                Rfv = Rv[:, -1]
            if tr.kind == "lagrange":
                self._add(("dyn", s), h * F - ca.mtimes(Xs, Dt), 0.0, 0.0)
            else:
                Vs = V[:, cu]
                self._add(("dyn", s), h * F - Vs, 0.0, 0.0)
                self._add(("int", s), Xs[:, 1:] - ca.repmat(Xs[:, 0], 1, N) - ca.mtimes(Vs, B1t), 0.0, 0.0)
                if not tr.pure:
                    self._add(("top", s), ca.mtimes(Vs, top_col), 0.0, 0.0)
            if G.numel():
                self._add(("path", s), G, np.tile(pf.path_lower[:, None], (1, n)),
                          np.tile(pf.path_upper[:, None], (1, n)))
            J = J + h * ca.mtimes(L, w_col)
            if self.att in ("matrix", "quaternion-metric"):
                self._add(("kin", s), h * Om - gom(As), 0.0, 0.0)
            elif self.att == "velocity":
                Ws = W[:, s * self.nsamp:(s + 1) * self.nsamp]
                self._add(("samples", s), Ws - ca.mtimes(Om, Wt), 0.0, 0.0)
                pk = vstep(Ws, h * dsig)
                self._add(("link", s), link(As[:, :-1], As[:, 1:], pk), 0.0, 0.0)
        # unit norm / orthonormality at the unique nodes
        free_nodes = [j for j in range(self.nun) if j not in fixed_att_nodes]
        if self.att == "quaternion" and 0 not in fixed_att_nodes:
            self._add("norm", ca.sum1(X[nx:, 0] ** 2) - 1.0, 0.0, 0.0)
        elif self.att in ("velocity", "quaternion-metric"):
            self._add("norm", ca.sum1(A[:, 1:] ** 2) - 1.0 if 0 in fixed_att_nodes else ca.sum1(A ** 2) - 1.0,
                      0.0, 0.0)
        elif self.att == "matrix":
            orth = self._ortho_function().map(len(free_nodes))
            self._add("orth", orth(ca.horzcat(*[A[:, j] for j in free_nodes]))
                      if len(free_nodes) < self.nun else orth(A), 0.0, 0.0)
        # final attitude (quaternion storage: sign free, 3 equations)
        if att is not None and att.final is not None and self.att in ("quaternion", "velocity",
                                                                      "quaternion-metric"):
            qf = X[nx:, -1] if self.att == "quaternion" else A[:, -1]
            qref = ca.DM(matrix_to_quat(att.final))
            self._add("att_final", quat_mul(quat_conj(qref), qf)[1:4], 0.0, 0.0)
        # free knots ordering
        if tr.free_knots:
            self._add("knots", taus[1:] - taus[:-1], tr.min_segment, np.inf)
        # events and Mayer cost
        x0s, xfs = X[:nx, 0], X[:nx, -1]
        bargs = [x0s, xfs, ca.MX(self.t0), T, P, R0v, Rfv]
        if pf.event_lower.size:
            self._add("events", pf.boundary(*bargs), pf.event_lower, pf.event_upper)
        J = J + pf.mayer(*bargs)
        self.J = J
        self.wsym = b.vector()
        self.gsym = ca.vertcat(*self.g) if self.g else ca.MX(0, 1)
        self.lbg_v = np.concatenate(self.lbg) if self.lbg else np.zeros(0)
        self.ubg_v = np.concatenate(self.ubg) if self.ubg else np.zeros(0)
        self.unpack = ca.Function("unpack", [self.wsym], [T, taus, P])
        self._node_times = ca.Function("node_times", [self.wsym], [ca.horzcat(*[
            self.t0 + (T - self.t0) * (taus[s] + (taus[s + 1] - taus[s]) * sig_row) for s in range(S)])])

    # ------------------------------------------------------------------ helpers
    def _add(self, tag, expr, lo, up):
        expr = ca.MX(expr)
        shape = expr.shape
        m = int(expr.numel())
        off = sum(len(v) for v in self.lbg)
        self.tags[tag] = (off, shape)
        self.g.append(ca.vec(expr))
        self.lbg.append(_flat_bound(lo, m))
        self.ubg.append(_flat_bound(up, m))

    def constraint_block(self, values, tag):
        """Slice a constraint-sized vector (values or multipliers) to the block ``tag`` (matrix)."""
        off, shape = self.tags[tag]
        m = shape[0] * shape[1]
        return np.asarray(values, float).reshape(-1)[off:off + m].reshape(shape, order="F")

    def _node_function(self):
        pf, nx, nu = self.pf, self.nx, self.nu
        xs = ca.SX.sym("xs", self.nxs)
        us = ca.SX.sym("us", self.nus)
        p = ca.SX.sym("p", self.npar)
        t = ca.SX.sym("t")
        a = ca.SX.sym("a", self.na)
        x, u = xs[:nx], us[:nu]
        if self.att == "quaternion":
            q = xs[nx:]
            R = quat_to_matrix(q) / ca.sumsqr(q)   # exact rotation for any non-zero q
        elif self.att == "matrix":
            R = ca.reshape(a, 3, 3)
        elif self.att in ("velocity", "quaternion-metric"):
            R = quat_to_matrix(a)
        else:
            R = ca.SX.zeros(3, 3)
        Rv = ca.vec(R)
        f = pf.f(x, u, p, t, Rv)
        om = pf.omega(x, u, p, t, Rv) if pf.omega is not None else ca.SX.zeros(3, 1)
        if self.att == "quaternion":
            f = ca.vertcat(f, 0.5 * quat_mul(q, ca.vertcat(0, om)))
        L = pf.lagrange(x, u, p, t, Rv)
        g = pf.path(x, u, p, t, Rv)
        return ca.Function("node", [xs, us, p, t, a], [f, L, g, om, Rv],
                           ["xs", "us", "p", "t", "a"], ["f", "L", "g", "omega", "R"])

    @staticmethod
    def _ortho_function():
        a = ca.SX.sym("a", 9)
        R = ca.reshape(a, 3, 3)
        E = ca.mtimes(R.T, R) - ca.DM.eye(3)
        return ca.Function("ortho", [a], [ca.vertcat(*[E[i, j] for i, j in _TRIU])])

    @staticmethod
    def _link_function():
        qa, qb, p = ca.SX.sym("qa", 4), ca.SX.sym("qb", 4), ca.SX.sym("p", 3)
        Rrel = quat_to_matrix(quat_mul(quat_conj(qa), qb))
        res = axial(ca.mtimes(param_to_matrix(p, "tangent", 2).T, Rrel))
        return ca.Function("link", [qa, qb, p], [res])

    # ------------------------------------------------------------------ guesses
    def node_times(self, tf, knots):
        taus = np.concatenate([[0.0], np.asarray(knots, float).reshape(-1), [1.0]])
        t = np.stack([self.t0 + (tf - self.t0) * (taus[s] + (taus[s + 1] - taus[s]) * self.sigma)
                      for s in range(self.S)])
        return t, taus

    def initial_guess(self, guess):
        """Decision vector from a guess (None, callable, dict of arrays or Solution)."""
        from .solution import Solution
        pr = self.problem
        b = self.blocks
        tf = pr.tf_guess if pr.free_final_time else pr.tf_value
        p = pr.p_guess
        knots = self.tr.knots
        fun = None
        if isinstance(guess, Solution):
            tf, p = guess.tf, guess.p
            if self.tr.free_knots and not self.tr.knots_given and len(guess.knots) == self.S + 1:
                knots = guess.knots[1:-1]
            fun = guess
        elif isinstance(guess, dict):
            if "tf" in guess:
                tf = float(guess["tf"])
            if "knots" in guess and self.tr.free_knots:
                knots = np.asarray(guess["knots"], float).reshape(-1)
                if knots.size != self.S - 1:
                    raise ValueError(f"Expected guess['knots'] to hold {self.S - 1} interior knots, got {knots.size}")
            if "p" in guess:
                p = np.asarray(guess["p"], float).reshape(-1)
            if "t" in guess:
                fun = _table_guess(guess)
        elif callable(guess):
            fun = guess
        elif guess is not None:
            raise ValueError(f"Expected `guess` to be None, a Solution, a callable or a dict, got {type(guess)}")
        if pr.free_final_time:
            lo, hi = pr.tf_bounds
            tf = float(np.clip(tf, lo, hi))
        tseg, taus = self.node_times(tf, knots)
        default = self._default_guess(tf)
        X = np.zeros((self.nxs, self.nun))
        U = np.zeros((self.nus, self.S * self.n))
        Rn = np.zeros((self.S * self.n, 3, 3))
        for s in range(self.S):
            for j, tj in enumerate(tseg[s]):
                d = dict(default(tj))
                if fun is not None:
                    d.update({k: v for k, v in dict(fun(tj)).items() if v is not None})
                col = s * self.N + j
                X[:self.nx, col] = np.asarray(d["x"], float).reshape(-1)[:self.nx] if self.nx else []
                U[:self.nu, s * self.n + j] = np.asarray(d["u"], float).reshape(-1)[:self.nu] if self.nu else []
                Rn[s * self.n + j] = d["R"]
        if self.nu:
            U[:self.nu] = np.clip(U[:self.nu], pr.u_lower[:, None], pr.u_upper[:, None])
        if self.nx:
            X[:self.nx] = np.clip(X[:self.nx], pr.x_lower[:, None], pr.x_upper[:, None])
        # unique-node attitudes
        Ru = np.stack([Rn[s * self.n + j] for s in range(self.S) for j in range(self.N if s < self.S - 1
                                                                                 else self.n)])
        A = np.zeros((self.na, self.nun))
        if self.att in ("quaternion", "velocity", "quaternion-metric"):
            Q = _continuous_quats(Ru, self.q0_fixed)
            if self.att == "quaternion":
                X[self.nx:] = Q.T
            else:
                A[:] = Q.T
        elif self.att == "matrix":
            A[:] = np.stack([r.reshape(-1, order="F") for r in Ru]).T
        x0 = {"X": X, "U": U}
        if "tf" in b.names:
            x0["tf"] = np.array([[tf]])
        if "knots" in b.names:
            x0["knots"] = taus[1:-1].reshape(-1, 1)
        if "p" in b.names:
            x0["p"] = np.asarray(p, float).reshape(-1, 1)
        if "A" in b.names:
            x0["A"] = A
        if "V" in b.names or "W" in b.names:
            V = np.zeros((self.nxs, self.S * self.n))
            Ws = np.zeros((3, self.S * self.nsamp)) if "W" in b.names else None
            node = self.node.map(self.n)
            for s in range(self.S):
                h = (tf - self.t0) * (taus[s + 1] - taus[s])
                cx = slice(s * self.N, s * self.N + self.n)
                out = node(X[:, cx], U[:, s * self.n:(s + 1) * self.n], np.asarray(p, float).reshape(-1, 1),
                           tseg[s][None, :], A[:, cx] if self.na else np.zeros((0, self.n)))
                V[:, s * self.n:(s + 1) * self.n] = h * np.asarray(out[0])
                if Ws is not None:
                    Ws[:, s * self.nsamp:(s + 1) * self.nsamp] = np.asarray(out[3]) @ self.Wt
            if "V" in b.names:
                x0["V"] = V
            if Ws is not None:
                x0["W"] = Ws
        full = {n: x0.get(n, b.x0[n]) for n in b.names}
        w0 = b.flat(full)
        lb, ub = b.flat(b.lb), b.flat(b.ub)
        fixed = lb == ub
        w0[fixed] = lb[fixed]
        return np.clip(w0, lb, ub)

    def _default_guess(self, tf):
        pr = self.problem
        xi, xf, xg = pr.x_initial, pr.x_final, pr.x_guess
        att = pr.attitude_state
        R0 = att.initial if att is not None and att.initial is not None else np.eye(3)
        Rf = att.final if att is not None and att.final is not None else R0
        phi = log_so3(R0.T @ Rf)
        t0 = self.t0
        ug = pr.u_guess

        def fun(t):
            s = (t - t0) / (tf - t0) if tf > t0 else 0.0
            x = np.where(np.isnan(xi), np.where(np.isnan(xf), xg, xf),
                         np.where(np.isnan(xf), xi, (1 - s) * np.nan_to_num(xi) + s * np.nan_to_num(xf)))
            return dict(x=x, u=ug, R=R0 @ exp_so3(s * phi))
        return fun

    # ------------------------------------------------------------------ solution maps
    def bounds(self):
        return self.blocks.flat(self.blocks.lb), self.blocks.flat(self.blocks.ub)


def _flat_bound(v, m):
    v = np.asarray(v, float).reshape(-1, order="F")
    if v.size == 1:
        return np.full(m, float(v[0]))
    if v.size != m:
        raise ValueError(f"bound of size {v.size} for a constraint block of size {m}")
    return v


def _continuous_quats(Rs, q0=None):
    Q = np.asarray(matrix_to_quat(np.asarray(Rs)), float).reshape(-1, 4)
    if q0 is not None and np.dot(Q[0], q0) < 0:
        Q[0] = -Q[0]
    for k in range(1, len(Q)):
        if np.dot(Q[k], Q[k - 1]) < 0:
            Q[k] = -Q[k]
    return Q


def _table_guess(d):
    t = np.asarray(d["t"], float).reshape(-1)
    order = np.argsort(t, kind="stable")
    t = t[order]
    cols = {}
    for key in ("x", "u"):
        if key in d and d[key] is not None:
            a = np.asarray(d[key], float)
            a = a.reshape(len(t), -1)[order]
            cols[key] = a
    Q = None
    if "R" in d and d["R"] is not None:
        Q = _continuous_quats(np.asarray(d["R"], float).reshape(len(t), 3, 3)[order])

    def fun(tt):
        out = {k: np.array([np.interp(tt, t, a[:, i]) for i in range(a.shape[1])]) for k, a in cols.items()}
        if Q is not None:
            q = np.array([np.interp(tt, t, Q[:, i]) for i in range(4)])
            out["R"] = np.asarray(quat_to_matrix(q / np.linalg.norm(q)), float).reshape(3, 3)
        return out
    return fun
