"""The result of :func:`spectraltraj.ocp.solve`."""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.kinematics import log_so3, matrix_to_quat, quat_mul, quat_to_matrix

__all__ = ["Solution"]


def _angle_deg(Ra, Rb):
    """Rotation angle of ``Ra^T Rb`` in degrees, shape (...)."""
    return np.degrees(np.linalg.norm(np.asarray(log_so3(np.swapaxes(Ra, -1, -2) @ Rb)), axis=-1))


def _collapse_blips(pos, times, ringing):
    """Collapse runs of sign changes that enclose only one-node runs at knots (ringing).

    ``pos`` (increasing) are the positions ``p`` of sign changes between signed
    nodes ``p`` and ``p + 1``; two changes at positions ``p - 1`` and ``p``
    enclose the single node ``p``, and are grouped when ``ringing[p]`` (the
    node is one of the two nodes at a knot).  Each group nets one change (odd
    count: kept at its median time) or none (even count: dropped).
    """
    out, group = [], []
    for p, t in zip(pos, times):
        if group and not (p == group[-1][0] + 1 and ringing[p]):
            if len(group) % 2:
                out.append(group[len(group) // 2][1])
            group = []
        group.append((p, t))
    if group and len(group) % 2:
        out.append(group[len(group) // 2][1])
    return out


class Solution:
    """Solution of a transcribed optimal-control problem.

    Node arrays are stacked segment by segment (a junction time appears twice,
    once per segment, so that controls may jump there); ``n = S (N + 1)``.

    Attributes
    ----------
    t : ndarray, shape (n,)
    x : ndarray, shape (n, nx)
    u : ndarray, shape (n, nu)
    p : ndarray, shape (np,)
    tf : float
    R : ndarray, shape (n, 3, 3) or None
        Node attitudes of the problem's only body (None without bodies or
        with several: see ``poses``).
    r : ndarray, shape (n, 3) or None
        Node positions of the only body when it is a pose.
    poses : dict
        Per body name: ``dict(R=(n, 3, 3), r=(n, 3) or None, twist=(n, 3 or 6),
        costate=(n, 3 or 6) or None)``.
    knots : ndarray, shape (S + 1,)
        Segment boundaries as fractions of the horizon; ``knot_times`` in time.
    success : bool
        IPOPT converged (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``).
    status : str
        IPOPT ``return_status``.
    iterations : int
    solve_time : float
        Wall time of the IPOPT call [s] (``build_time``: NLP construction).
    constraint_violation : float
        Largest violation of constraints and bounds at the returned point.
    objective : float
    costates : ndarray, shape (n, nx)
        Costate estimates ``lambda_j = nu_j / w_j`` from the multipliers of the
        dynamics constraints (covector mapping), for ``H = L + lambda^T f``.
    attitude_costate : ndarray, shape (n, 3 or 6) or None
        Body-frame costate ``pi`` of the only body, with ``H`` containing
        ``pi^T omega`` (poses: ``pi_omega^T omega + pi_v^T v``); quaternion:
        ``pi = 1/2 vect(q^c (x) lambda_q)``; grid schemes: multipliers of the
        grid-velocity equations over the weights; None for the velocity
        scheme (its multipliers live on intervals).
    hamiltonian : ndarray, shape (n,) or None
        ``H = L + lambda^T f (+ pi^T omega)`` at the nodes (None with a
        velocity-based body).
    nlp_stats : dict
        ``n_var, n_con, jac_nnz, hess_nnz``.
    """

    def __init__(self, tp, solver, res, stats, solve_time, build_time):
        self._tp = tp
        self._solver = solver
        self.problem = tp.problem
        self.transcription = tp.tr
        w = np.asarray(res["x"], float).reshape(-1)
        self._w = w
        self._lam_g = np.asarray(res["lam_g"], float).reshape(-1)
        g = np.asarray(res["g"], float).reshape(-1)
        self.objective = float(res["f"])
        self.status = str(stats.get("return_status", "unknown"))
        self.success = bool(stats.get("success", False))
        self.iterations = int(stats.get("iter_count", -1))
        self.solve_time = float(solve_time)
        self.build_time = float(build_time)
        lbx, ubx = tp.bounds()
        viol = [np.zeros(1), lbx - w, w - ubx]
        if g.size:
            viol += [tp.lbg_v - g, g - tp.ubg_v]
        self.constraint_violation = float(np.max(np.concatenate(viol)))
        T, taus, P = tp.unpack(w)
        self.tf = float(T)
        self.knots = np.asarray(taus, float).reshape(-1)
        self.knot_times = tp.t0 + (self.tf - tp.t0) * self.knots
        self.p = np.asarray(P, float).reshape(-1)
        S, N, n, nx, nu = tp.S, tp.N, tp.n, tp.nx, tp.nu
        blocks = tp.blocks.split(w)
        self._seg_t = np.asarray(tp._node_times(w), float).reshape(S, n)
        X = blocks["X"]
        U = blocks.get("U", np.zeros((0, S * n)))
        A = blocks.get("A", np.zeros((0, tp.nun)))
        self._Xs = np.stack([X[:, s * N:s * N + n].T for s in range(S)])          # (S, n, nxs)
        self._Us = np.stack([U[:, s * n:(s + 1) * n].T for s in range(S)])        # (S, n, nu)
        self._As = np.stack([A[:, s * N:s * N + n].T for s in range(S)])          # (S, n, na)
        self.t = self._seg_t.reshape(-1)
        self.x = self._Xs[:, :, :nx].reshape(S * n, nx)
        self.u = self._Us[:, :, :nu].reshape(S * n, nu)
        # per body node data (S, n, rows) and decoded poses
        self._body_data = []
        self.poses = {}
        qerr = []
        for L in tp.layout:
            src = self._Xs[:, :, L.x_rows] if L.x_rows is not None else self._As[:, :, L.a_rows]
            self._body_data.append(src)
            Rb, rb = L.rep.decode(src.reshape(S * n, -1))
            self.poses[L.body.name] = dict(R=Rb, r=rb)
            if L.rep.storage == "quaternion":
                qerr.append(L.rep.norm_error(src.reshape(S * n, -1)))
        #: largest | |q| - 1 | over the quaternion-stored bodies (None if none)
        self.quaternion_norm_error = float(max(qerr)) if qerr else None
        single = tp.layout[0].body.name if len(tp.layout) == 1 else None
        self.R = self.poses[single]["R"] if single else None
        self.r = self.poses[single]["r"] if single else None
        self._node_eval()
        self._verify_cache = {}
        self._nlp_stats = None

    # ------------------------------------------------------------------ costates
    def _node_eval(self):
        tp = self._tp
        S, n, nx = tp.S, tp.n, tp.nx
        node = tp.node.map(n)
        F, L, Om = [], [], []
        for s in range(S):
            out = node(self._Xs[s].T, self._Us[s].T, self.p.reshape(-1, 1), self._seg_t[s][None, :],
                       self._As[s].T if tp.na else np.zeros((0, n)))
            F.append(np.asarray(out[0]).T)
            L.append(np.asarray(out[1]).reshape(-1))
            Om.append(np.asarray(out[3]).T.reshape(n, -1))
        F, L, Om = np.stack(F), np.stack(L), np.stack(Om)
        lam = np.stack([tp.constraint_block(self._lam_g, ("dyn", s)).T / tp.w[:, None] for s in range(S)])
        self.costates = lam[:, :, :nx].reshape(S * n, nx)
        self._lam_full = lam
        H = L + np.einsum("sni,sni->sn", lam, F)
        has_H = True
        for i, Lb in enumerate(tp.layout):
            tw = Om[:, :, Lb.twist].reshape(S * n, -1)
            rep = Lb.rep
            lam_b = lam[:, :, Lb.x_rows].reshape(S * n, -1) if rep.kind == "state" else None
            kin = np.concatenate([tp.constraint_block(self._lam_g, ("kin", i, s)).T / tp.w[:, None]
                                  for s in range(S)]) if rep.kind == "grid" else None
            pi = rep.body_costate(self._body_data[i].reshape(S * n, -1), lam=lam_b, kin=kin)
            if pi is None:
                has_H = False          # velocity scheme: its multipliers live on intervals
            elif rep.kind == "grid":   # state kinds are already in lambda^T f
                H = H + np.einsum("ni,ni->n", pi, tw).reshape(S, n)
            self.poses[Lb.body.name].update(twist=tw, costate=pi)
        single = tp.layout[0].body.name if len(tp.layout) == 1 else None
        self.attitude_costate = self.poses[single]["costate"] if single else None
        self.hamiltonian = H.reshape(-1) if has_H else None
        self.omega = self.poses[single]["twist"] if single else None

    # ------------------------------------------------------------------ dense output
    def _locate(self, t):
        kt = self.knot_times
        s = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, self._tp.S - 1)
        sig = (t - kt[s]) / (kt[s + 1] - kt[s])
        return s, np.clip(sig, 0.0, 1.0)

    def __call__(self, t):
        """Dense output through the basis.

        Parameters
        ----------
        t : float or array_like, shape (m,)

        Returns
        -------
        dict
            ``x`` (m, nx), ``u`` (m, nu); per body name a tuple ``(R (m, 3, 3),
            r (m, 3) or None)``; for a single body also ``R`` (and ``r`` for a
            pose); leading axis dropped for a scalar ``t``.  States and
            controls use the segment's polynomial interpolant, every body its
            representation's own interpolant
            (:meth:`~spectraltraj.interpolation.representation.Representation.dense`:
            quaternion states -- normalised polynomial (dual) quaternion;
            matrix -- polar projection; vector/geodesic -- Newton on the
            metric; velocity -- the scheme's integrator from the preceding node).
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, float))
        tp = self._tp
        s_idx, sig = self._locate(t)
        x = np.zeros((t.size, tp.nx))
        u = np.zeros((t.size, tp.nu))
        poses = {L.body.name: (np.zeros((t.size, 3, 3)), np.zeros((t.size, 3)) if L.body.is_pose else None)
                 for L in tp.layout}
        for s in np.unique(s_idx):
            m = s_idx == s
            Im = tp.basis.interpolation_matrix(sig[m])
            x[m] = Im @ self._Xs[s][:, :tp.nx]
            u[m] = Im @ self._Us[s][:, :tp.nu]
            h = self.knot_times[s + 1] - self.knot_times[s]
            for i, L in enumerate(tp.layout):
                tw = self.poses[L.body.name]["twist"].reshape(tp.S, tp.n, -1)[s]
                Rm, rm = L.rep.dense(tp.basis, self._body_data[i][s], tw, sig[m], h)
                poses[L.body.name][0][m] = Rm
                if rm is not None:
                    poses[L.body.name][1][m] = rm
        out = dict(x=x, u=u, R=None)
        out.update(poses)
        if len(tp.layout) == 1:
            out["R"], r = poses[tp.layout[0].body.name]
            if r is not None:
                out["r"] = r
        if scalar:
            out = {k: (tuple(None if p is None else p[0] for p in v) if isinstance(v, tuple)
                       else (v[0] if v is not None else None)) for k, v in out.items()}
        return out

    def switching_times(self, component=None, min_gap=None, rel_gap=1e-3, atol=1e-9,
                        drop_blips=True) -> np.ndarray:
        """Estimated switch times of bounded controls (bang-bang structure).

        A switch of component ``i`` is a sign change of the centred control
        ``c_i = u_i - (lower_i + upper_i) / 2`` along the node sequence of all
        segments in order, so both kinds are found:

        * between two nodes of one segment, located where the linear
          interpolant of ``c_i`` vanishes;
        * across a knot (last node of segment ``s`` against the first of
          ``s + 1``, which share their time), located at the knot.

        Nodes with ``|c_i| <= atol * (upper_i - lower_i) / 2`` have no sign and
        are skipped (the switch is interpolated between the neighbouring signed
        nodes).  Only components with finite bounds count.

        Parameters
        ----------
        component : int or sequence of int, optional
            One control component, or several (default: all), merged and sorted.
        min_gap : float, optional
            Merge switches (of any components) closer than this [time units];
            default ``rel_gap`` times the shortest segment.  Consecutive sign
            changes of one component lie in different node intervals, so a
            small gap keeps close switch pairs apart and only fuses
            simultaneous switches of different components.
        rel_gap : float
            Default merge gap as a fraction of the shortest segment.
        atol : float
            Relative dead band around the middle of the control range.
        drop_blips : bool
            Treat a node at an interior knot whose sign differs from both
            signed neighbours as ringing (seen next to a switch close to a
            knot): a run of sign changes enclosing only such nodes counts as
            one switch at its median (odd count) or none (even count).  A
            single interior node of the other sign is kept (a close pair).

        Returns
        -------
        ndarray, shape (k,)
        """
        lo, hi = np.asarray(self.problem.u_lower, float), np.asarray(self.problem.u_upper, float)
        nu = self._tp.nu
        if component is None:
            comps = range(nu)
        else:
            comps = [component] if isinstance(component, (int, np.integer)) else list(component)
            if not comps or not all(isinstance(c, (int, np.integer)) and not isinstance(c, bool)
                                    and 0 <= c < nu for c in comps):
                raise ValueError(f"Expected `component` to be an int in [0, {nu}) or a sequence of them, "
                                 f"got {component!r}")
            comps = [int(c) for c in comps]
        t = self._seg_t.reshape(-1)
        S, n = self._seg_t.shape
        seg = np.repeat(np.arange(S), n)
        at_knot = np.zeros(S * n, bool)                  # the two nodes of every interior knot
        at_knot[n - 1:-1:n] = at_knot[n:-1:n] = True
        out = []
        for i in comps:
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
                continue
            c = self._Us[:, :, i].reshape(-1) - 0.5 * (lo[i] + hi[i])
            signed = np.where(np.abs(c) > atol * 0.5 * (hi[i] - lo[i]))[0]
            pos, times = [], []
            for p, (j, k) in enumerate(zip(signed[:-1], signed[1:])):
                if c[j] * c[k] >= 0:
                    continue
                pos.append(p)
                if k == j + 1 and seg[j] != seg[k]:
                    times.append(t[j])          # across a knot: both nodes sit at the knot time
                else:
                    times.append(t[j] + (t[k] - t[j]) * c[j] / (c[j] - c[k]))
            out += _collapse_blips(pos, times, at_knot[signed]) if drop_blips else times
        out = np.sort(np.asarray(out, float))
        if min_gap is None:
            gap = float(rel_gap) * float(np.min(np.diff(self.knot_times)))
        else:
            gap = float(min_gap)
        merged = []
        for v in out:
            if merged and v - merged[-1][-1] < gap:
                merged[-1].append(v)
            else:
                merged.append([v])
        return np.array([np.mean(m) for m in merged])

    # ------------------------------------------------------------------ verification
    def verify(self, rtol: float = 1e-10, clip_controls: bool = False) -> dict:
        """Re-integrate the dynamics and every body's kinematics with the interpolated control.

        Integrates ``x' = f(x, u(t), p, t, poses)`` together with, per body,
        ``q' = 1/2 q (x) (0, omega)`` (and ``r' = R v`` for a pose) -- the
        baseline kinematics, independent of the representation -- from the
        solution's initial state with scipy's ``solve_ivp`` (DOP853,
        ``rtol``, ``atol = rtol``), segment by segment (controls may jump at
        knots), with ``u(t)`` the dense control output (clipped to the
        control bounds when ``clip_controls``; by default not, since the
        collocated solution satisfies the dynamics with the unclipped
        interpolant, which may overshoot the bounds between nodes).

        Returns
        -------
        dict
            ``max_defect`` (largest |x_int - x| over nodes and states),
            ``max_attitude_defect_deg`` (largest node attitude difference over
            the bodies), ``max_position_defect`` (poses), ``final_attitude_error_deg``
            (re-integrated final attitudes against the prescribed ones, or the
            solution's if free; largest over bodies), ``final_position_error``
            (poses, likewise), ``final_state_error`` (against the prescribed
            final state entries), ``success`` (integrator).
        """
        key = (float(rtol), bool(clip_controls))
        if key in self._verify_cache:
            return dict(self._verify_cache[key])
        from scipy.integrate import solve_ivp
        tp, pr = self._tp, self.problem
        nx = tp.nx
        layout = tp.layout
        sizes = [4 + (3 if L.body.is_pose else 0) for L in layout]
        nz = nx + sum(sizes)
        z = ca.SX.sym("z", nz)
        u = ca.SX.sym("u", tp.nu)
        p = ca.SX.sym("p", tp.npar)
        t = ca.SX.sym("t")
        poses, off = [], nx
        for L, m in zip(layout, sizes):
            q = z[off:off + 4] / ca.norm_2(z[off:off + 4])
            Rv = ca.vec(quat_to_matrix(q))
            poses.append(ca.vertcat(Rv, z[off + 4:off + 7]) if L.body.is_pose else Rv)
            off += m
        Pv = ca.vertcat(*poses) if poses else ca.SX.zeros(9, 1)
        f = [tp.pf.f(z[:nx], u, p, t, Pv)]
        if layout:
            tw = tp.pf.omega(z[:nx], u, p, t, Pv)
            off = nx
            for L, m in zip(layout, sizes):
                qz = z[off:off + 4]
                om = tw[L.twist][0:3]
                f.append(0.5 * quat_mul(qz, ca.vertcat(0, om)))
                if L.body.is_pose:
                    q = qz / ca.norm_2(qz)
                    f.append(ca.mtimes(quat_to_matrix(q), tw[L.twist][3:6]))
                off += m
        rhs = ca.Function("rhs", [t, z, u, p], [ca.vertcat(*f)])
        lo, hi = pr.u_lower, pr.u_upper
        z0 = [self.x[0].copy()]
        for L in layout:
            P = self.poses[L.body.name]
            z0.append(np.asarray(matrix_to_quat(P["R"][0]), float).reshape(4))
            if L.body.is_pose:
                z0.append(P["r"][0])
        z0 = np.concatenate(z0) if z0 else np.zeros(0)
        defects, att_def, pos_def, ok = [0.0], [0.0], [0.0], True
        zs = z0
        for s in range(tp.S):
            ta, tb = self.knot_times[s], self.knot_times[s + 1]
            Us = self._Us[s][:, :tp.nu]

            def fun(tt, zz, s=s, ta=ta, tb=tb, Us=Us):
                sg = min(max((tt - ta) / (tb - ta), 0.0), 1.0)
                uu = (tp.basis.interpolation_matrix(np.array([sg])) @ Us).reshape(-1)
                if clip_controls:
                    uu = np.clip(uu, lo, hi)
                return np.asarray(rhs(tt, zz, uu, self.p), float).reshape(-1)
            tev = self._seg_t[s]
            sol = solve_ivp(fun, (ta, tb), zs, method="DOP853", rtol=rtol, atol=rtol, t_eval=tev)
            ok = ok and sol.success and sol.y.shape[1] == tev.size
            if not (sol.success and sol.y.shape[1] == tev.size):
                break
            Y = sol.y.T
            defects.append(np.max(np.abs(Y[:, :nx] - self._Xs[s][:, :nx])) if nx else 0.0)
            off = nx
            for L, m in zip(layout, sizes):
                Q = Y[:, off:off + 4] / np.linalg.norm(Y[:, off:off + 4], axis=1, keepdims=True)
                Ri = np.asarray(quat_to_matrix(Q), float).reshape(-1, 3, 3)
                P = self.poses[L.body.name]
                att_def.append(np.max(_angle_deg(Ri, P["R"].reshape(tp.S, tp.n, 3, 3)[s])))
                if L.body.is_pose:
                    pos_def.append(np.max(np.abs(Y[:, off + 4:off + 7] - P["r"].reshape(tp.S, tp.n, 3)[s])))
                off += m
            zs = Y[-1]
        has_att = bool(layout)
        has_pose = any(L.body.is_pose for L in layout)
        out = dict(success=bool(ok), max_defect=float(np.max(defects)),
                   max_attitude_defect_deg=float(np.max(att_def)) if has_att else None,
                   max_position_defect=float(np.max(pos_def)) if has_pose else None)
        xf = pr.x_final
        m = ~np.isnan(xf)
        out["final_state_error"] = float(np.max(np.abs(zs[:nx][m] - xf[m]))) if m.any() else 0.0
        fa, fp = [], []
        off = nx
        for L, mm in zip(layout, sizes):
            bd, P = L.body, self.poses[L.body.name]
            Rf_target = bd.final if bd.final is not None else P["R"][-1]
            Rint = np.asarray(quat_to_matrix(zs[off:off + 4] / np.linalg.norm(zs[off:off + 4])), float).reshape(3, 3)
            fa.append(float(_angle_deg(Rint, Rf_target)))
            if bd.is_pose:
                rt = bd.r_final if bd.r_final is not None else P["r"][-1]
                fp.append(float(np.max(np.abs(zs[off + 4:off + 7] - rt))))
            off += mm
        out["final_attitude_error_deg"] = max(fa) if fa else None
        out["final_position_error"] = max(fp) if fp else None
        if not ok:
            out["max_defect"] = float("inf")
        self._verify_cache[key] = out
        return dict(out)

    # ------------------------------------------------------------------ NLP diagnostics
    @property
    def nlp_stats(self) -> dict:
        """``n_var, n_con, jac_nnz, hess_nnz`` of the NLP."""
        if self._nlp_stats is None:
            tp = self._tp
            st = dict(n_var=int(tp.wsym.numel()), n_con=int(tp.gsym.numel()))
            try:
                st["jac_nnz"] = int(self._solver.get_function("nlp_jac_g").sparsity_out(1).nnz())
            except Exception:  # noqa: BLE001 - older/newer CasADi naming
                st["jac_nnz"] = int(ca.jacobian_sparsity(tp.gsym, tp.wsym).nnz())
            try:
                st["hess_nnz"] = int(self._solver.get_function("nlp_hess_l").sparsity_out(0).nnz())
            except Exception:  # noqa: BLE001
                st["hess_nnz"] = None
            self._nlp_stats = st
        return dict(self._nlp_stats)

    def jacobian_condition(self) -> float:
        """2-norm condition number of the constraint Jacobian at the solution.

        Rows: equality and active inequality constraints; columns: variables
        not fixed by their bounds.  Dense SVD: for small grids only.
        """
        tp = self._tp
        Jf = ca.Function("jac_g", [tp.wsym], [ca.jacobian(tp.gsym, tp.wsym)])
        Jm = np.asarray(ca.DM(Jf(self._w)).full())
        lbx, ubx = tp.bounds()
        gv = np.asarray(ca.Function("g", [tp.wsym], [tp.gsym])(self._w)).reshape(-1)
        tol = 1e-7
        rows = (tp.lbg_v == tp.ubg_v) | (np.abs(gv - tp.lbg_v) < tol) | (np.abs(gv - tp.ubg_v) < tol)
        Jm = Jm[rows][:, lbx != ubx]
        s = np.linalg.svd(Jm, compute_uv=False)
        return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")

    # ------------------------------------------------------------------ reports
    def to_dict(self, verify: bool = True) -> dict:
        """JSON-able summary (runs :meth:`verify` unless ``verify=False``)."""
        d = dict(problem=self.problem.name)
        d.update(self.transcription.describe())
        d.update(tf=self.tf, success=self.success, status=self.status, iterations=self.iterations,
                 solve_time_s=self.solve_time, build_time_s=self.build_time, objective=self.objective,
                 constraint_violation=self.constraint_violation, knots=self.knot_times.tolist(),
                 p=self.p.tolist())
        if verify:
            v = self.verify()
            d.update(max_defect=v["max_defect"], final_attitude_error_deg=v["final_attitude_error_deg"],
                     max_attitude_defect_deg=v["max_attitude_defect_deg"],
                     final_state_error=v["final_state_error"],
                     final_position_error=v["final_position_error"])
        else:
            d.update(max_defect=None, final_attitude_error_deg=None)
        d.update(self.nlp_stats)
        return d

    def __repr__(self) -> str:
        return (f"Solution({self.problem.name!r}, {self.transcription!r}, tf={self.tf:.6g}, "
                f"status={self.status!r}, iterations={self.iterations})")
