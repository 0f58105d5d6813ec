"""The result of :func:`spectraltraj.ocp.solve`."""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.kinematics import log_so3, matrix_to_quat, quat_mul, quat_to_matrix

from .verification import Verification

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
    scaled : bool
        Whether the NLP was solved scaled (``solve(..., scaling=)``; ``"auto"`` decides per problem).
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

    def __init__(self, tp, solver, res, stats, solve_time, build_time, scaled=False):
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
        #: the NLP was solved scaled (:mod:`spectraltraj.ocp.scaling`; ``scaling="auto"`` decides per problem)
        self.scaled = bool(scaled)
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
        S, nx, nu = tp.S, tp.nx, tp.nu
        blocks = tp.blocks.split(w)
        ts, tc, _ = tp.node_times(self.tf, self.knots[1:-1])
        #: per segment: state-point times (m_s,) and control-point times (nc_s,)
        self._seg_ts, self._seg_t = ts, tc
        X = blocks["X"]
        U = blocks.get("U", np.zeros((0, tp.nuc)))
        A = blocks.get("A", np.zeros((0, tp.nun)))
        self._Xs = [X[:, tp.segment_state_columns(s)].T for s in range(S)]            # (m_s, nxs)
        self._As = [A[:, tp.segment_state_columns(s)].T for s in range(S)]            # (m_s, na)
        self._Us = [U[:, tp.segment_control_columns(s)].T for s in range(S)]          # (nc_s, nu)
        self._Ux = [self._Us[s].repeat(tp.m[s], axis=0) if tp.shooting else tp.grids[s].E @ self._Us[s]
                    for s in range(S)]                                                # (m_s, nu)
        self.t = np.concatenate(ts)
        self.x = np.concatenate([Xs[:, :nx] for Xs in self._Xs])
        self.u = np.concatenate([Us[:, :nu] for Us in self._Ux])
        #: per segment, which entries of the node arrays are collocation (control) points
        self.collocated = np.concatenate([
            np.eye(1, tp.m[s], 0, dtype=bool)[0] if tp.shooting else np.isin(np.arange(tp.m[s]), tp.grids[s].coll)
            for s in range(S)])
        # per body node data (stacked state points) and decoded poses
        self._body_data = []
        self.poses = {}
        qerr = []
        for L in tp.layout:
            src = np.concatenate([(Xs[:, L.x_rows] if L.x_rows is not None else As[:, L.a_rows])
                                  for Xs, As in zip(self._Xs, self._As)])
            self._body_data.append(src)
            Rb, rb = L.rep.decode(src)
            self.poses[L.body.name] = dict(R=Rb, r=rb)
            if L.rep.storage == "quaternion":
                qerr.append(L.rep.norm_error(src))
        #: largest | |q| - 1 | over the quaternion-stored bodies (None if none)
        self.quaternion_norm_error = float(max(qerr)) if qerr else None
        single = tp.layout[0].body.name if len(tp.layout) == 1 else None
        self.R = self.poses[single]["R"] if single else None
        self.r = self.poses[single]["r"] if single else None
        self._node_eval()
        self._verify_cache = {}
        self._nlp_stats = None

    def _segment_slices(self):
        o = np.concatenate([[0], np.cumsum(self._tp.m)])
        return [slice(int(o[s]), int(o[s + 1])) for s in range(self._tp.S)]

    # ------------------------------------------------------------------ costates
    def _node_eval(self):
        tp = self._tp
        S, nx = tp.S, tp.nx
        F, Lv, Om = [], [], []
        for s in range(S):
            m = tp.m[s]
            out = tp.node.map(m)(self._Xs[s].T, self._Ux[s].T, self.p.reshape(-1, 1), self._seg_ts[s][None, :],
                                 self._As[s].T if tp.na else np.zeros((0, m)))
            F.append(np.asarray(out[0]).T)
            Lv.append(np.asarray(out[1]).reshape(-1))
            Om.append(np.asarray(out[3]).T.reshape(m, -1))
        self._F = F
        lam = self._junction_costates([self._segment_costates(s) for s in range(S)])
        if tp.tr.kind in ("trapezoidal", "hermite-simpson"):
            self._adjoint_costates(lam)
        self._lam_full = lam
        self.costates = np.concatenate([l_[:, :nx] for l_ in lam])
        H = np.concatenate([Lv[s] + np.einsum("ni,ni->n", lam[s], F[s]) for s in range(S)])
        tw_all = np.concatenate(Om)
        has_H = True
        for i, Lb in enumerate(tp.layout):
            tw = tw_all[:, Lb.twist]
            rep = Lb.rep
            lam_b = np.concatenate([l_[:, Lb.x_rows] for l_ in lam]) if rep.kind == "state" else None
            kin = None
            if rep.kind == "grid":
                kin = np.concatenate([self._to_state_points(s, tp.constraint_block(self._lam_g, ("kin", i, s)).T
                                                            / tp.grids[s].weights[:, None]) for s in range(S)])
            pi = rep.body_costate(self._body_data[i], lam=lam_b, kin=kin)
            if pi is None:
                has_H = False          # velocity scheme: its multipliers live on intervals
            elif rep.kind == "grid":   # state kinds are already in lambda^T f
                H = H + np.einsum("ni,ni->n", pi, tw)
            self.poses[Lb.body.name].update(twist=tw, costate=pi)
        single = tp.layout[0].body.name if len(tp.layout) == 1 else None
        self.attitude_costate = self.poses[single]["costate"] if single else None
        self.hamiltonian = H if has_H else None
        self.omega = self.poses[single]["twist"] if single else None

    def _to_state_points(self, s, vals):
        """Collocation-point values (nc, k) of segment ``s`` on its state points (m, k) (interpolated
        at the non-collocated points)."""
        g = self._tp.grids[s]
        return g.E @ vals

    def _segment_costates(self, s):
        """Costates (m_s, nxs) at the state points of segment ``s`` (covector mapping).

        Collocation points: ``lambda_j = nu_j / w_j`` (multipliers of ``h F - D X`` or ``h F - V``).
        Non-collocated points (Radau and Gauss grids): Lagrange form ``lambda = D_c[:, j]^T nu``
        at a support point, the multiplier of the end quadrature at a Gauss segment's end;
        Birkhoff form: the multiplier of the point's integration row.  Multiple shooting: the
        multipliers of the continuity conditions (``lambda(t_{k+1}) = nu_k``; at the first
        node, the first interval's multiplier propagated back is not formed: it repeats ``nu_0``).
        """
        tp = self._tp
        nu_dyn = tp.constraint_block(self._lam_g, ("dyn", s))         # (nxs, nc) or (nxs, 1)
        m = tp.m[s]
        if tp.shooting:
            lam = np.zeros((2, tp.nxs))
            lam[1] = nu_dyn[:, 0]
            if s > 0:
                lam[0] = tp.constraint_block(self._lam_g, ("dyn", s - 1))[:, 0]
            else:    # discrete adjoint through the first interval: lambda_0 = Phi_x^T nu_0 + dq/dx_0
                jx = self._shooting_jacobian()
                h = self.knot_times[1] - self.knot_times[0]
                Jx, qx = jx(self._Xs[0][0], self._Us[0][0], self.p, self.knot_times[0], h)
                lam[0] = np.asarray(Jx, float).T @ nu_dyn[:, 0] + np.asarray(qx, float).reshape(-1)
            return lam
        g = tp.grids[s]
        lam = np.zeros((m, tp.nxs))
        lam[g.coll] = (nu_dyn / g.weights[None, :]).T
        if g.lobatto:
            return lam
        other = np.setdiff1d(np.arange(m), g.coll)
        if tp.tr.form != "birkhoff" and g.end_quadrature:
            # Gauss (Benson et al. 2006): lambda_k = nu_k / w_k + nu_E, lambda_0 = nu_E - D_0^T nu,
            # lambda(end) = nu_E, with nu_E the multiplier of x_end = x_0 + h w^T F (sign: ours)
            lam_e = -tp.constraint_block(self._lam_g, ("end", s))[:, 0]
            lam[g.coll] += lam_e[None, :]
            lam[0] = lam_e - nu_dyn @ g.Dc[:, 0]
            lam[-1] = lam_e
            return lam
        for j in other:
            if tp.tr.form == "birkhoff":
                if j == 0:
                    kap = tp.constraint_block(self._lam_g, ("int", s))
                    lam[j] = -np.sum(kap, axis=1)
                else:
                    lam[j] = -tp.constraint_block(self._lam_g, ("int", s))[:, j - 1]
            elif g.end_quadrature and j == m - 1:
                lam[j] = -tp.constraint_block(self._lam_g, ("end", s))[:, 0]
            else:
                col = int(np.where(g.supp == j)[0][0])
                lam[j] = (-1.0 if j == 0 else 1.0) * (nu_dyn @ g.Dc[:, col])
        return lam

    def switching_functions(self) -> np.ndarray:
        """``dH/du = L_u + lambda^T f_u`` at the state points, shape (n, nu).

        For a control entering linearly with box bounds, Pontryagin's
        minimum principle puts ``u_i`` at its lower bound where this is
        positive and at its upper bound where it is negative: its zeros are
        the switch times (smooth between the knots, unlike the control).
        Bodies on node data with a control-dependent twist are not included.
        """
        tp = self._tp
        xs, us = ca.SX.sym("xs", tp.nxs), ca.SX.sym("us", tp.nu)
        p, t, a, lam = ca.SX.sym("p", tp.npar), ca.SX.sym("t"), ca.SX.sym("a", tp.na), ca.SX.sym("l", tp.nxs)
        f, L, _, _, _ = tp.node(xs, us, p, t, a)
        Hu = ca.Function("Hu", [xs, us, p, t, a, lam], [ca.jacobian(L + ca.dot(lam, f), us).T])
        out = []
        for s in range(tp.S):
            m = tp.m[s]
            v = Hu.map(m)(self._Xs[s].T, self._Ux[s].T, self.p.reshape(-1, 1), self._seg_ts[s][None, :],
                          self._As[s].T if tp.na else np.zeros((0, m)), self._lam_full[s].T)
            out.append(np.asarray(v, float).T)
        return np.concatenate(out)

    def _shooting_jacobian(self):
        tp = self._tp
        fI = tp._shooting_map()
        xs, us = ca.MX.sym("x", tp.nxs), ca.MX.sym("u", tp.nu)
        p, t, h = ca.MX.sym("p", tp.npar), ca.MX.sym("t"), ca.MX.sym("h")
        xe, q = fI(xs, us, p, t, h)
        return ca.Function("jx", [xs, us, p, t, h], [ca.jacobian(xe, xs), ca.jacobian(q, xs)])

    def _adjoint_costates(self, lam):
        """Costates at the interval boundaries of the local methods (``t0``, the junctions, ``tf``)
        from the discrete adjoint (in place on ``lam``, the per-segment costates).

        ``nu_j / w_j`` at a boundary is a one-sided, interval-midpoint-biased ratio: first order
        at ``t0`` / ``tf`` for Trapezoidal (its junction average is second order), second order
        at every boundary for Hermite-Simpson.  The KKT stationarity of the NLP's Lagrangian in
        a boundary state gives the costate: ``lambda^+ = d l_s / d x_0`` from the segment
        starting there and ``lambda^- = -d l_s / d x_end`` from the segment ending there, with
        ``l_s = J_s + mu_s^T g_s`` the contribution of segment ``s`` (its cost, dynamics,
        integration, path and kinematic rows with their multipliers).  At ``t0`` / ``tf`` this
        equals minus the multipliers of whatever else acts on the end state (its bounds when
        fixed, the Mayer cost, events): the transversality conditions; at a junction both sides
        agree (to the solver's tolerance) unless a constraint on the node itself acts there
        (a unit-norm row), and their mean is used.  For the trapezoid it reads ``lambda_0 =
        lambda_{1/2} + (h/2) H_x(x_0, u_0, lambda_{1/2})``, the second-order half step from the
        midpoint costate.  Measured on an LQ problem with an analytic costate
        (tests/test_transcriptions.py): order 2 (trapezoidal) and 4 (Hermite-Simpson) at
        ``t0``, the junctions and ``tf``; Hermite-Simpson's midpoint costates stay second order.
        """
        tp = self._tp
        G = self._segment_lagrangian_gradients()
        lam[0][0] = G[0][:, 0]
        lam[-1][-1] = -G[-1][:, -1]
        for s in range(tp.S - 1):
            v = 0.5 * (G[s + 1][:, 0] - G[s][:, -1])
            lam[s][-1] = v
            lam[s + 1][0] = v

    def _segment_lagrangian_gradients(self):
        """``d (J_s + mu_s^T g_s) / d X_s`` of every segment at the solution: a list of (nxs, m_s)
        arrays (one mapped call per segment type)."""
        tp = self._tp
        out = [None] * tp.S
        for fun, args, segs, off, size in tp.segment_calls:
            k, m = len(segs), int(fun.size2_in(0))
            syms = [ca.MX.sym(f"i{i}", fun.sparsity_in(i)) for i in range(fun.n_in())]
            G, Js = fun(*syms)
            mu = ca.MX.sym("mu", G.numel())
            dL = ca.Function("dL", syms + [mu], [ca.reshape(ca.gradient(Js + ca.dot(mu, G), syms[0]), tp.nxs, m)])
            vals = ca.Function("args", [tp.wsym], list(args))(self._w)
            vals = list(vals) if isinstance(vals, (list, tuple)) else [vals]
            Mu = self._lam_g[off:off + size * k].reshape(size, k, order="F")
            res = np.asarray(ca.DM(dL.map(k)(*vals, Mu)).full(), float)          # (nxs, k m)
            for j, s in enumerate(segs):
                out[s] = res[:, j * m:(j + 1) * m]
        return out

    def _junction_costates(self, lam):
        """One costate per shared junction where a side is not collocated: the collocated side,
        else the end of the earlier segment.  Where both sides are collocated each segment keeps
        its own ratio ``nu_j / w_j``: with them the exact KKT identity sum_s h_s sum_j w_j H_j =
        dJ/dtf holds for the pseudo-spectral grids (tests/test_slew_solve.py); the local
        methods' boundaries are set by :meth:`_adjoint_costates`."""
        tp = self._tp
        if tp.shooting:
            return lam
        for s in range(tp.S - 1):
            ga, gb = tp.grids[s], tp.grids[s + 1]
            ca_, cb_ = (ga.m - 1) in ga.coll, 0 in gb.coll
            if ca_ and cb_:
                continue
            v = lam[s + 1][0] if cb_ else lam[s][-1]
            lam[s][-1] = v
            lam[s + 1][0] = v
        return lam

    # ------------------------------------------------------------------ dense output
    def _locate(self, t, side="right"):
        kt = self.knot_times
        s = np.clip(np.searchsorted(kt, t, side=side) - 1, 0, self._tp.S - 1)
        sig = (t - kt[s]) / (kt[s + 1] - kt[s])
        return s, np.clip(sig, 0.0, 1.0)

    def __call__(self, t, side="right"):
        """Dense output through the basis.

        Parameters
        ----------
        t : float or array_like, shape (m,)
        side : {"right", "left"}
            At a knot time, the segment after (default) or before it (controls may jump).

        Returns
        -------
        dict
            ``x`` (m, nx), ``u`` (m, nu); per body name a tuple ``(R (m, 3, 3),
            r (m, 3) or None)``; for a single body also ``R`` (and ``r`` for a
            pose); leading axis dropped for a scalar ``t``.  States use the
            segment's state polynomial (through its support points), controls
            the interpolant through its collocation points (multiple shooting:
            piecewise constant), every body its representation's own
            interpolant
            (:meth:`~spectraltraj.interpolation.representation.Representation.dense`:
            quaternion states -- normalised polynomial (dual) quaternion;
            matrix -- polar projection; vector/geodesic -- Newton on the
            metric; velocity -- the scheme's integrator from the preceding node).
        """
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, float))
        tp = self._tp
        s_idx, sig = self._locate(t, side)
        x = np.zeros((t.size, tp.nx))
        u = np.zeros((t.size, tp.nu))
        poses = {L.body.name: (np.zeros((t.size, 3, 3)), np.zeros((t.size, 3)) if L.body.is_pose else None)
                 for L in tp.layout}
        sl = self._segment_slices()
        for s in np.unique(s_idx):
            m = s_idx == s
            g = tp.grids[s]
            if tp.shooting:
                w1 = sig[m][:, None]
                x[m] = (1 - w1) * self._Xs[s][0, :tp.nx] + w1 * self._Xs[s][1, :tp.nx]
                u[m] = self._Us[s][0, :tp.nu]
                for i, L in enumerate(tp.layout):
                    Rm, rm = self._shoot_dense(s, i, t[m])
                    poses[L.body.name][0][m] = Rm
                    if rm is not None:
                        poses[L.body.name][1][m] = rm
                continue
            Im = g.basis.interpolation_matrix(sig[m])
            x[m] = Im @ self._Xs[s][g.supp, :tp.nx]
            u[m] = np.asarray(g.control_basis.interpolation_matrix(sig[m]), float) @ self._Us[s][:, :tp.nu]
            h = self.knot_times[s + 1] - self.knot_times[s]
            for i, L in enumerate(tp.layout):
                tw = self.poses[L.body.name]["twist"][sl[s]]
                Rm, rm = L.rep.dense(g.basis, self._body_data[i][sl[s]][g.supp], tw[g.supp], sig[m], h)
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

    def _shoot_dense(self, s, i, t):
        """Multiple shooting: body poses between the interval ends by the baseline kinematics
        (normalised linear blend of the end quaternions, linear positions)."""
        L = self._tp.layout[i]
        sl = self._segment_slices()[s]
        A = self._body_data[i][sl]
        ta, tb = self._seg_ts[s][0], self._seg_ts[s][-1]
        w1 = ((t - ta) / (tb - ta))[:, None]
        G = (1 - w1) * A[0] + w1 * A[1]
        return L.rep.decode(G)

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
        seg_t = list(self._seg_t)
        t = np.concatenate(seg_t)
        sizes = [len(ts) for ts in seg_t]
        S = len(seg_t)
        seg = np.repeat(np.arange(S), sizes)
        ends = np.cumsum(sizes)
        at_knot = np.zeros(t.size, bool)                 # the two control points next to every interior knot
        at_knot[ends[:-1] - 1] = at_knot[ends[:-1]] = True
        Uall = np.concatenate([np.asarray(Us)[:, :nu] for Us in self._Us])
        out = []
        for i in comps:
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])):
                continue
            c = Uall[:, i] - 0.5 * (lo[i] + hi[i])
            signed = np.where(np.abs(c) > atol * 0.5 * (hi[i] - lo[i]))[0]
            pos, times = [], []
            for p, (j, k) in enumerate(zip(signed[:-1], signed[1:])):
                if c[j] * c[k] >= 0:
                    continue
                pos.append(p)
                if k == j + 1 and seg[j] != seg[k]:
                    times.append(self.knot_times[seg[k]])   # across a knot: the switch is at the knot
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
    def verify(self, rtol: float = 1e-10, clip_controls: bool = False, segmentwise: bool = False) -> Verification:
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
        Verification
            The record of every ``verify()`` (a read-only mapping of its fields):
            ``max_defect`` (largest |x_int - x| over nodes and states),
            ``max_attitude_defect_deg`` (largest node attitude difference over
            the bodies), ``max_position_defect`` (poses), ``final_attitude_error_deg``
            (re-integrated final attitudes against the prescribed ones, or the
            solution's if free; largest over bodies), ``final_position_error``
            (poses, likewise), ``final_state_error`` (against the prescribed
            final state entries), ``success`` (integrator), and
            ``segment_errors`` (S,): per segment the largest relative defect
            ``|x_int - x| / (1 + max |x|)`` (per state component), attitude
            defect [rad] and relative position defect.

        Notes
        -----
        With ``segmentwise`` every segment is integrated from its own initial
        state (as the solution has it), so the defects measure the
        transcription's local error; a forward integration over the whole
        horizon (the default) also measures the instability of the dynamics
        (an unstable pendulum amplifies a 1e-10 local error to order one).
        The final-time errors are then those of the last segment alone.
        """
        key = (float(rtol), bool(clip_controls), bool(segmentwise))
        if key in self._verify_cache:
            return self._verify_cache[key]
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
        def state_at(i):
            z = [self.x[i].copy()]
            for L in layout:
                P = self.poses[L.body.name]
                z.append(np.asarray(matrix_to_quat(P["R"][i]), float).reshape(4))
                if L.body.is_pose:
                    z.append(P["r"][i])
            return np.concatenate(z) if z else np.zeros(0)
        defects, att_def, pos_def, ok = [0.0], [0.0], [0.0], True
        sl = self._segment_slices()
        zs = state_at(0)
        xscale = 1.0 + (np.max(np.abs(self.x), axis=0) if nx else np.zeros(0))
        seg_err = np.full(tp.S, np.inf)
        for s in range(tp.S):
            if segmentwise:
                zs = state_at(sl[s].start)
            e_s = [0.0]
            ta, tb = self.knot_times[s], self.knot_times[s + 1]
            Us = self._Us[s][:, :tp.nu]
            cb = None if tp.shooting else tp.grids[s].control_basis

            def fun(tt, zz, ta=ta, tb=tb, Us=Us, cb=cb):
                sg = min(max((tt - ta) / (tb - ta), 0.0), 1.0)
                uu = Us[0] if cb is None else (np.asarray(cb.interpolation_matrix(np.array([sg])), float)
                                               @ Us).reshape(-1)
                if clip_controls:
                    uu = np.clip(uu, lo, hi)
                return np.asarray(rhs(tt, zz, uu, self.p), float).reshape(-1)
            tev = self._seg_ts[s]
            sol = solve_ivp(fun, (ta, tb), zs, method="DOP853", rtol=rtol, atol=rtol, t_eval=tev)
            ok = ok and sol.success and sol.y.shape[1] == tev.size
            if not (sol.success and sol.y.shape[1] == tev.size):
                break
            Y = sol.y.T
            defects.append(np.max(np.abs(Y[:, :nx] - self._Xs[s][:, :nx])) if nx else 0.0)
            if nx:
                e_s.append(np.max(np.abs(Y[:, :nx] - self._Xs[s][:, :nx]) / xscale))
            off = nx
            for L, m in zip(layout, sizes):
                Q = Y[:, off:off + 4] / np.linalg.norm(Y[:, off:off + 4], axis=1, keepdims=True)
                Ri = np.asarray(quat_to_matrix(Q), float).reshape(-1, 3, 3)
                P = self.poses[L.body.name]
                ang = np.max(_angle_deg(Ri, P["R"][sl[s]]))
                att_def.append(ang)
                e_s.append(np.radians(ang))
                if L.body.is_pose:
                    dp = np.max(np.abs(Y[:, off + 4:off + 7] - P["r"][sl[s]]))
                    pos_def.append(dp)
                    e_s.append(dp / (1.0 + np.max(np.abs(P["r"]))))
                off += m
            seg_err[s] = max(e_s)
            zs = Y[-1]
        has_att = bool(layout)
        has_pose = any(L.body.is_pose for L in layout)
        out = dict(success=bool(ok), max_defect=float(np.max(defects)), segment_errors=seg_err,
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
            out["reason"] = "the re-integration failed"
        rec = self._verify_cache[key] = Verification(rtol=float(rtol), **out)
        return rec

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
                 solve_time_s=self.solve_time, build_time_s=self.build_time, scaled=self.scaled,
                 objective=self.objective,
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
