"""Assembly of the NLP of a transcribed problem (internal).

Layout
------
Node data are stored column-wise (one column per node), so the decision vector
is node-major and the KKT matrix stays banded for node-local parts.

* ``X`` (nxs, S N + 1): states at the unique nodes (junctions shared); the
  rows of bodies whose representation is of kind ``state`` (quaternion,
  dual quaternion, quaternion + position) follow the problem's states;
* ``U`` (nus, S (N + 1)): controls per segment node (they may jump at
  junctions);
* ``V`` (nxs, S (N + 1)): Birkhoff derivative values (``BirkhoffPS`` only;
  unless ``pure``, its top Chebyshev/Legendre mode is constrained to zero);
* ``A`` (na, S N + 1): node data of the bodies of kind ``grid`` / ``link``
  (each body's :attr:`Representation.rows`, stacked in body order);
* ``W<i>`` (twist rows, S N ns): velocity-based bodies only, the twist at
  the integrator's ns sample points of every interval, tied to the node
  twists by one linear constraint per segment (``W = Omega I^T``, I the
  interpolation matrix); the interval links then depend on their own samples
  only, so the Hessian stays block-sparse (measured, Bilimoria-Wie, CGL:
  N = 64 one segment, NLP build 6.6 s -> 0.64 s, solve 6.6 s -> 1.6 s;
  4 x 12: build 1.2 s -> 0.52 s; identical t_f and iterations);
* ``tf`` (free final time), ``knots`` (free interior knots), ``p``.

Path constraints: at the collocation points (block ``path``) and, with the transcription's
``path_points = k``, at ``k`` points inside every interval between state points (block
``path_between``, on the dense output: :meth:`Transcribed._path_between`).

Time: ``t = t0 + (tf - t0) tau``, segment s covers ``tau in [k_s, k_{s+1}]``
and its basis variable ``sigma in [0, 1]``; ``h_s = dt/dsigma``.
Dynamics constraints are written ``h F - D X`` (Lagrange) and ``h F - V``
(Birkhoff) so that the multipliers divided by the quadrature weights are the
costates of ``H = L + lambda^T f`` (covector mapping).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from dataclasses import dataclass
from typing import Optional

from spectraltraj.kinematics import exp_so3, log_so3, matrix_to_quat, quat_sign_continuous, quat_to_matrix
from spectraltraj.interpolation.representation import Representation


#: meshes with at least this many segments get per-segment copies of t_f and p (see Transcribed)
COPY_SEGMENTS = 64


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


@dataclass
class BodyLayout:
    """Where one body of the problem lives in the NLP.

    Attributes
    ----------
    body : spectraltraj.ocp.problem.Body
    rep : Representation
    x_rows : slice or None
        Rows of ``X`` (``state`` kind).
    a_rows : slice or None
        Rows of ``A`` (``grid`` / ``link`` kinds).
    w_block : str or None
        Name of the twist-sample block (``link`` kind).
    twist : slice
        Rows of the body in the stacked twist vector.
    pose : slice
        Rows of the body in the stacked pose vector.
    q0 : ndarray, shape (4,) or None
        Quaternion of the fixed initial attitude (sign reference of the guess).
    """

    body: object
    rep: Representation
    x_rows: Optional[slice]
    a_rows: Optional[slice]
    w_block: Optional[str]
    twist: slice
    pose: slice
    q0: Optional[np.ndarray] = None

    def node_data(self, X, A):
        """The body's node data from the ``X`` / ``A`` blocks (columns = nodes)."""
        return X[self.x_rows, :] if self.x_rows is not None else A[self.a_rows, :]


class Transcribed:
    """A problem transcribed on a mesh: the NLP and the maps back to trajectories.

    Segments of one grid type share one CasADi function (the dynamics, path,
    kinematics and cost of a whole segment) lifted over them with
    ``Function.map``: the graph is built once per segment type, so the build
    time grows linearly and slowly with the number of segments.
    """

    def __init__(self, problem, tr):
        self.problem, self.tr = problem, tr
        self.pf = pf = problem.functions()
        self.shooting = tr.kind == "multiple-shooting"
        self.grids = grids = tr.segment_grids()
        S = self.S = len(grids)
        self.m = [g.m for g in grids]
        self.nc = [1 if self.shooting else g.nc for g in grids]
        self.xo = np.concatenate([[0], np.cumsum([mm - 1 for mm in self.m])]).astype(int)   # state columns
        self.uo = np.concatenate([[0], np.cumsum(self.nc)]).astype(int)                     # control columns
        self.nun = int(self.xo[-1]) + 1
        self.nuc = int(self.uo[-1])
        nx, nu, npar = problem.nx, problem.nu, problem.np
        self.nx, self.nu, self.npar = nx, nu, npar
        self.t0 = float(problem.t0_value)
        self._layout_bodies()
        for L in self.layout:
            if L.rep.kind == "grid" and any(g.end_quadrature for g in grids):
                raise ValueError(f"grid 'lg': the end state of a Gauss segment is a quadrature of the dynamics, "
                                 f"which representation {L.rep.describe()!r} does not have; use lgr or a "
                                 f"Lobatto grid")
        self.node = self._node_function()

        b = self.blocks = _Blocks()
        # ---- variables
        if problem.free_final_time:
            T = b.add("tf", 1, 1, *problem.tf_bounds)
        else:
            T = ca.MX(problem.tf_value)
        if tr.free_knots:
            mask = tr.free_mask
            K = b.add("knots", int(mask.sum()), 1, 0.0, 1.0)
            parts, j = [ca.MX(0.0)], 0
            for i, free in enumerate(mask):
                if free:
                    parts.append(K[j])
                    j += 1
                else:
                    parts.append(ca.MX(float(tr.knots[i])))
            taus = ca.vertcat(*parts, ca.MX(1.0))
        else:
            taus = ca.MX(ca.DM(np.concatenate([[0.0], tr.knots, [1.0]])))
        P = b.add("p", npar, 1) if npar else ca.MX(0, 1)
        if npar:
            b.lb["p"][:, 0], b.ub["p"][:, 0] = problem.p_lower, problem.p_upper
        X = b.add("X", self.nxs, self.nun)
        b.lb["X"][:nx, :] = problem.x_lower[:, None]
        b.ub["X"][:nx, :] = problem.x_upper[:, None]
        U = b.add("U", self.nu, self.nuc) if self.nu else ca.MX(0, self.nuc)
        if nu:
            b.lb["U"][:nu, :] = problem.u_lower[:, None]
            b.ub["U"][:nu, :] = problem.u_upper[:, None]
            for s_, held in enumerate(getattr(tr, "segment_controls", None) or []):
                # Lagrange form on a Lobatto segment: N + 1 collocation equations per state for N
                # unknown node states; the control at the last node stays free (bounded) so that the
                # held structure does not over-determine the segment
                last = int(self.uo[s_ + 1]) - (1 if (tr.form == "lagrange" and grids[s_].lobatto
                                                      and not self.shooting) else 0)
                cols = slice(int(self.uo[s_]), last)
                for i_, v_ in held.items():
                    b.lb["U"][i_, cols] = v_
                    b.ub["U"][i_, cols] = v_
        birkhoff = tr.form == "birkhoff" and not self.shooting
        V = b.add("V", self.nxs, self.nuc) if birkhoff else None
        A = b.add("A", self.na, self.nun) if self.na else ca.MX(0, self.nun)
        for L in self.layout:
            if L.rep.kind != "state" and L.rep.storage == "quaternion":
                b.lb["A"][L.a_rows.start:L.a_rows.start + 4] = -1.0 - 1e-9
                b.ub["A"][L.a_rows.start:L.a_rows.start + 4] = 1.0 + 1e-9
        Wb, self.wo = {}, {}
        for L in self.layout:
            if L.w_block is not None:
                # twist at the integrator's sample points, lifted into variables (see the module
                # docstring: without them every link depends on all node rates, a dense Hessian)
                ns = len(L.rep.offsets)
                self.wo[L.w_block] = np.concatenate([[0], np.cumsum([(mm - 1) * ns for mm in self.m])]).astype(int)
                Wb[L.w_block] = b.add(L.w_block, L.rep.twist_rows, int(self.wo[L.w_block][-1]))
        # boundary values as bounds
        xi, xf = problem.x_initial, problem.x_final
        for vec, col in ((xi, 0), (xf, self.nun - 1)):
            msk = ~np.isnan(vec)
            b.lb["X"][:nx, col][msk] = vec[msk]
            b.ub["X"][:nx, col][msk] = vec[msk]
        # boundary poses: pinned rows by bounds, the rest as residual equations (below)
        self._pinned_rot = {}          # (body index, node) -> rotation rows pinned
        residuals = []
        for i, L in enumerate(self.layout):
            bd, rep = L.body, L.rep
            for which, col in (("initial", 0), ("final", self.nun - 1)):
                Rb = getattr(bd, which)
                rb = getattr(bd, "r_" + which) if bd.is_pose else None
                rows, vals = rep.pins(Rb, rb, q0=L.q0, final=(which == "final"))
                blk = "X" if L.x_rows is not None else "A"
                base = (L.x_rows if L.x_rows is not None else L.a_rows).start
                if rows.size:
                    b.lb[blk][base + rows, col] = vals
                    b.ub[blk][base + rows, col] = vals
                rot_pinned, pos_pinned = rep.pinned_parts(rows)
                self._pinned_rot[(i, col)] = rot_pinned
                residuals.append((i, col, which, None if rot_pinned else Rb,
                                  None if (pos_pinned or rb is None) else rb))
        # free final time and parameters enter every segment: one copy per segment, tied to the
        # shared value by linear equations, keeps the Hessian block diagonal (a variable coupling all
        # segments makes the MX Hessian's colouring, and so its construction, quadratic in S:
        # measured Birkhoff 400 x 25 nodes, nlpsol 86 s before)
        # (only on long meshes: below COPY_SEGMENTS segments the Hessian is cheap either way and the
        # copies change IPOPT's path)
        Tseg, Pseg = T, P
        if S >= COPY_SEGMENTS and problem.free_final_time:
            Tseg = b.add("tf_seg", 1, S, *problem.tf_bounds)
        if S >= COPY_SEGMENTS and npar:
            Pseg = b.add("p_seg", npar, S)
            b.lb["p_seg"][:], b.ub["p_seg"][:] = problem.p_lower[:, None], problem.p_upper[:, None]
        self.X, self.U, self.V, self.A, self.T, self.P, self.taus = X, U, V, A, T, P, taus
        self.W = Wb

        # ---- constraints
        self.g, self.lbg, self.ubg, self.tags = [], [], [], {}
        self._size = 0
        J = ca.MX(0)
        groups = {}
        for s, g in enumerate(grids):
            groups.setdefault((g.family, g.N), []).append(s)
        self.Wt = {}
        #: per segment group: (segment function, its mapped arguments, segments, first g row, rows per segment)
        self.segment_calls = []
        for key, segs in groups.items():
            g = grids[segs[0]]
            fun, parts = self._segment_function(g)
            k = len(segs)
            xcols = np.concatenate([np.arange(self.xo[s], self.xo[s] + g.m) for s in segs]).tolist()
            ucols = np.concatenate([np.arange(self.uo[s], self.uo[s + 1]) for s in segs]).tolist()
            args = [X[:, xcols], U[:, ucols], V[:, ucols] if birkhoff else ca.MX(0, len(ucols)),
                    A[:, xcols]]
            for L in self.layout:
                if L.w_block is not None:
                    wo = self.wo[L.w_block]
                    wc = np.concatenate([np.arange(wo[s], wo[s + 1]) for s in segs]).tolist()
                    args.append(Wb[L.w_block][:, wc])
            sidx = list(segs)
            args += [Pseg[:, sidx] if Pseg is not P else P, Tseg[:, sidx] if Tseg is not T else T,
                     taus[sidx].T, taus[[s + 1 for s in sidx]].T]
            Gm, Jm = fun.map(k)(*args)
            size = int(Gm.shape[0])
            off = self._size
            self.segment_calls.append((fun, args, list(segs), off, size))
            for j, s in enumerate(segs):
                o = off + j * size
                for name, shape, _lo, _up, inner in parts:
                    self.tags[_tag(name, s)] = (o + inner, shape)
            lo = np.concatenate([np.asarray(p[2], float) for p in parts]) if parts else np.zeros(0)
            up = np.concatenate([np.asarray(p[3], float) for p in parts]) if parts else np.zeros(0)
            self.g.append(ca.vec(Gm))
            self.lbg.append(np.tile(lo, k))
            self.ubg.append(np.tile(up, k))
            self._size += size * k
            J = J + ca.sum2(Jm)
        if Tseg is not T:
            self._add("tf_copy", Tseg - T, 0.0, 0.0)
        if Pseg is not P:
            self._add("p_copy", Pseg - ca.repmat(P, 1, S), 0.0, 0.0)
        # controls continuous across segment boundaries (local methods)
        if tr.control_continuity and S > 1 and self.nu:
            last = [int(self.uo[s + 1] - 1) for s in range(S - 1)]
            first = [int(self.uo[s + 1]) for s in range(S - 1)]
            self._add("ucont", U[:, last] - U[:, first], 0.0, 0.0)
        # group constraints of the node data (unit norm / orthonormality) at the free nodes
        for i, L in enumerate(self.layout):
            rep = L.rep
            Ab = L.node_data(X, A)
            if rep.kind == "state":
                cols = [] if self._pinned_rot[(i, 0)] else [0]
            else:
                cols = [j for j in range(self.nun)
                        if not ((j == 0 and self._pinned_rot[(i, 0)])
                                or (j == self.nun - 1 and self._pinned_rot[(i, self.nun - 1)]))]
            if cols:
                a = ca.SX.sym("a", rep.rows)
                fun = ca.Function("group", [a], [rep.node_constraints(a)]).map(len(cols))
                Ac = Ab if len(cols) == self.nun else Ab[:, cols]
                self._add(("group", i), fun(Ac), 0.0, 0.0)
        # boundary poses not pinned by bounds (sign-free quaternion rotation, derived positions)
        for i, col, which, Rb, rb in residuals:
            L = self.layout[i]
            a = L.node_data(X, A)[:, col]
            sym = ca.SX.sym("a", L.rep.rows)
            parts = []
            if Rb is not None:
                parts.append(L.rep.rotation_residual(sym, Rb))
            if rb is not None:
                parts.append(L.rep.position(sym) - ca.DM(np.asarray(rb, float).reshape(3)))
            if parts:
                fun = ca.Function("bnd", [sym], [ca.vertcat(*parts)])
                self._add(("pose_" + which, i), fun(a), 0.0, 0.0)
        # free knots ordering
        if tr.free_knots:
            gaps = [i for i in range(S) if (i > 0 and tr.free_mask[i - 1]) or (i < S - 1 and tr.free_mask[i])]
            self._add("knots", taus[[i + 1 for i in gaps]] - taus[gaps], tr.min_segment, np.inf)
        # events and Mayer cost
        x0s, xfs = X[:nx, 0], X[:nx, -1]
        Pv0 = self.pose_function(X[:, 0], A[:, 0])
        Pvf = self.pose_function(X[:, -1], A[:, -1])
        bargs = [x0s, xfs, ca.MX(self.t0), T, P, Pv0, Pvf]
        if pf.event_lower.size:
            self._add("events", pf.boundary(*bargs), pf.event_lower, pf.event_upper)
        self.J_mayer = pf.mayer(*bargs)
        J = J + self.J_mayer
        self.J = J
        self.wsym = b.vector()
        self.gsym = ca.vertcat(*self.g) if self.g else ca.MX(0, 1)
        self.lbg_v = np.concatenate(self.lbg) if self.lbg else np.zeros(0)
        self.ubg_v = np.concatenate(self.ubg) if self.ubg else np.zeros(0)
        self.unpack = ca.Function("unpack", [self.wsym], [T, taus, P])

    # ------------------------------------------------------------------ derivatives
    def derivative_functions(self, expand=True):
        """``grad_f``, ``jac_g`` and ``hess_lag`` of the NLP for ``casadi.nlpsol``, assembled from the
        derivatives of each segment *type* (not of the whole graph).

        CasADi's own derivatives of the NLP colour the whole graph: their cost grows with the
        number of segments (the MX Lagrangian Hessian of 400 x 24 Birkhoff nodes: 9.4 s of
        sparsity detection alone), and it is paid again on every mesh of an hp refinement.
        Here the segment function of each grid type is expanded once, its Jacobian, gradient
        and Lagrangian Hessian are formed in SX on the segment's own inputs (a few hundred
        variables) and cached (:data:`DERIVATIVE_CACHE`, keyed by the serialised segment
        function, so a later pass, mesh or solve with the same segment type reuses them).  The
        segment inputs are selections of decision variables (or constants); the selection is
        read off numerically (:meth:`_segment_selection`) as a constant 0/1 matrix ``A``, and
        the NLP's derivatives are the mapped (``Function.map``) segment derivatives, block
        diagonal, times ``A`` (``A^T blkdiag(H_s) A`` for the Hessian: one sparse product per
        segment type, its pattern computed by CasADi), plus those of the few remaining
        constraints (group, boundary, events, Mayer cost).  The graph has a fixed number of
        nodes per segment type, whatever the number of segments (tests/test_build_cost.py);
        measured BirkhoffPS lgl 400 x 24 (9601 nodes): 2-5 s on a loaded 2-core machine, and
        per IPOPT iteration jac_g + hess_lag 0.02 s instead of 0.2 s at 40 x 24 (MX graph).
        Same values as CasADi's (up to rounding).

        Parameters
        ----------
        expand : bool
            Also expand the oracle ``(w) -> (J, g)`` (:attr:`oracle`, SX evaluation); False
            keeps it the MX graph (large grids, where the SX expansion of the dense
            differentiation / Birkhoff products is slow to build).

        Returns
        -------
        dict
            ``{"grad_f": Function, "jac_g": Function, "hess_lag": Function}`` (nlpsol options).

        Raises
        ------
        RuntimeError
            A segment function that CasADi cannot expand (with ``expand=True``), or segment
            inputs that are not selections of the decision vector.
        """
        w = self.wsym
        nw, ng = int(w.numel()), int(self.gsym.numel())
        pp = ca.MX.sym("p", 0, 1)
        lf = ca.MX.sym("lam_f")
        lam = ca.MX.sym("lam_g", ng)
        grad, H, jac_rows = ca.MX(nw, 1), ca.MX(nw, nw), []
        for fun, args, segs, off, size in self.segment_calls:
            k = len(segs)
            D1, D2, nz = _segment_derivatives(fun)
            sel, const = self._segment_selection(fun, args, k)               # (k, nz)
            wc = ca.vertcat(w, ca.DM(const[sel < 0]))
            ext = sel.copy()
            ext[sel < 0] = nw + np.arange(int((sel < 0).sum()))
            Zm = ca.reshape(wc[ext.reshape(-1).tolist()], nz, k)             # column j: segment j's inputs
            # the selection matrix (k nz, nw): row j nz + c picks decision variable sel[j, c]
            rows = np.flatnonzero(sel.reshape(-1) >= 0)
            Asel = ca.DM(ca.Sparsity.triplet(k * nz, nw, rows.tolist(), sel.reshape(-1)[rows].tolist()),
                         np.ones(rows.size))
            Lm = ca.reshape(lam[off:off + size * k], size, k)
            Jg, gJ = D1[0].map(k)(Zm), D1[1].map(k)(Zm)                        # (size, k nz), (nz, k)
            Hs = D2.map(k)(Zm, lf, Lm)                                         # (nz, k nz)
            # one block-diagonal product per segment type: the pattern arithmetic is CasADi's (C++)
            blk = (lambda M: ca.diagcat(*ca.horzsplit(M, nz))) if k > 1 else (lambda M: M)
            grad = grad + ca.mtimes(Asel.T, ca.vec(gJ))
            H = H + ca.mtimes(Asel.T, ca.mtimes(blk(Hs), Asel))
            jac_rows.append(ca.mtimes(blk(Jg), Asel))
        rest = self.g[len(self.segment_calls):]
        g_rest = ca.vertcat(*rest) if rest else ca.MX(0, 1)
        n_rest = int(g_rest.numel())
        R = ca.Function("rest", [w], [self.J_mayer, g_rest]).expand()
        ws, lfs, lrs = ca.SX.sym("w", nw), ca.SX.sym("lf"), ca.SX.sym("lr", n_rest)
        fr, gr = R(ws)
        R1 = (ca.Function("rest_jac", [ws], [ca.jacobian(gr, ws)]),
              ca.Function("rest_grad", [ws], [ca.gradient(fr, ws)]))
        R2 = ca.Function("rest_d2", [ws, lfs, lrs], [ca.hessian(lfs * fr + ca.dot(lrs, gr), ws)[0]])
        Jr, gradr = R1[0](w), R1[1](w)
        grad = grad + gradr
        H = ca.triu(H + R2(w, lf, lam[ng - n_rest:]))
        jac = ca.vertcat(*jac_rows, Jr)
        #: (w) -> (J, g): the NLP's own f and g (expanded unless ``expand`` is False)
        self.oracle = ca.Function("oracle", [w], [self.J, self.gsym])
        if expand:
            self.oracle = self.oracle.expand()
        f, gv = self.oracle(w)
        return {"grad_f": ca.Function("nlp_grad_f", [w, pp], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
                "jac_g": ca.Function("nlp_jac_g", [w, pp], [gv, jac], ["x", "p"], ["g", "jac_g_x"]),
                "hess_lag": ca.Function("nlp_hess_l", [w, pp, lf, lam], [H],
                                        ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])}

    def _segment_selection(self, fun, args, k):
        """Decision-vector index of every input of the ``k`` mapped calls of ``fun`` on ``args``.

        Returns
        -------
        sel : ndarray of int, shape (k, nz)
            Index into the decision vector of input ``c`` of segment ``j`` (the stacked,
            column-major inputs of ``fun``), -1 where the input is a constant.
        const : ndarray, shape (k, nz)
            The constants (0 where ``sel >= 0``).
        """
        w = self.wsym
        nw = int(w.numel())
        F = ca.Function("sel", [w], list(args))
        code = np.arange(1, nw + 1, dtype=float)
        # probes: zero (the constants), the codes 1..nw (the index) and a fixed permutation of
        # them (an input that is not a plain copy of one entry -- a sum, a scaled or negated
        # entry -- cannot reproduce both)
        perm = np.random.default_rng(0).permutation(nw).astype(float) + 1.0
        outs = [[np.asarray(ca.DM(v).full(), float) for v in F(x)] for x in (np.zeros(nw), code, perm)]
        sel_parts, const_parts = [], []
        for i in range(len(args)):
            ci = int(fun.size2_in(i))
            blocks = []
            for o in outs:
                a = o[i]
                rows = a.shape[0]
                if a.shape[1] == k * ci and k > 1:
                    # column j ci + c of the mapped argument -> column c of segment j's input
                    b = a.reshape(rows, k, ci).transpose(1, 2, 0).reshape(k, ci * rows)
                else:
                    b = np.tile(a.reshape(-1, order="F"), (k, 1))
                blocks.append(b)
            c0, c1, c2 = blocks
            d1, d2 = c1 - c0, c2 - c0
            idx = np.rint(d1).astype(int) - 1
            expect = np.where(idx >= 0, perm[np.clip(idx, 0, nw - 1)], 0.0)
            ok = ((idx >= -1) & (idx < nw) & (d1 == idx + 1) & (d2 == expect)
                  & ((idx < 0) | (c0 == 0)))
            if not np.all(ok):
                raise RuntimeError("segment inputs are not selections of the decision vector")
            sel_parts.append(idx)
            const_parts.append(np.where(idx >= 0, 0.0, c0))
        return np.concatenate(sel_parts, axis=1), np.concatenate(const_parts, axis=1)

    # ------------------------------------------------------------------ one segment
    def _segment_function(self, g):
        """``(X, U, V, A, W..., P, T, ta, tb) -> (g, J)`` of one segment of grid ``g``, and its layout.

        The layout lists ``(name, shape, lower, upper, offset)`` of the constraint blocks
        inside the segment's vector ``g``.
        """
        tr, pf = self.tr, self.pf
        m, nc = g.m, (1 if self.shooting else g.nc)
        Xs = ca.MX.sym("X", self.nxs, m)
        Us = ca.MX.sym("U", self.nu, nc)
        birkhoff = tr.form == "birkhoff" and not self.shooting
        Vs = ca.MX.sym("V", self.nxs if birkhoff else 0, nc)
        As = ca.MX.sym("A", self.na, m)
        Ws = {}
        for L in self.layout:
            if L.w_block is not None:
                Ws[L.w_block] = ca.MX.sym(L.w_block, L.rep.twist_rows, (m - 1) * len(L.rep.offsets))
        P = ca.MX.sym("p", self.npar)
        T, ta, tb = ca.MX.sym("T"), ca.MX.sym("ta"), ca.MX.sym("tb")
        h = (T - self.t0) * (tb - ta)
        parts, exprs = [], []

        def add(name, expr, lo, up):
            expr = ca.MX(expr)
            mm = int(expr.numel())
            off = sum(int(e.numel()) for e in exprs)
            parts.append((name, expr.shape, _flat_bound(lo, mm), _flat_bound(up, mm), off))
            exprs.append(ca.vec(expr))

        if self.shooting:
            fI = self._shooting_map()
            x_end, Jq = fI(Xs[:, 0], Us[:, 0], P, self.t0 + (T - self.t0) * ta, h)
            add("dyn", x_end - Xs[:, 1], 0.0, 0.0)
            _, _, G, _, _ = self.node(Xs[:, 0], Us[:, 0], P, self.t0 + (T - self.t0) * ta, As[:, 0])
            if G.numel():
                add("path", G, self.pf.path_lower, self.pf.path_upper)
            fun = ca.Function("segment", [Xs, Us, Vs, As, *Ws.values(), P, T, ta, tb],
                              [ca.vertcat(*exprs) if exprs else ca.MX(0, 1), Jq])
            return fun, parts

        sig = g.pts[g.coll]
        tn = self.t0 + (T - self.t0) * (ta + (tb - ta) * ca.DM(sig).T)
        Xc, Ac = Xs[:, g.coll.tolist()], As[:, g.coll.tolist()]
        F, Lc, G, Om, _ = self.node.map(nc)(Xc, Us, P, tn, Ac)
        Xsupp = Xs[:, g.supp.tolist()]
        if not birkhoff:
            add("dyn", h * F - ca.mtimes(Xsupp, ca.DM(g.Dc.T)), 0.0, 0.0)
            if g.end_quadrature:
                add("end", Xs[:, -1] - Xs[:, 0] - h * ca.mtimes(F, ca.DM(g.weights)), 0.0, 0.0)
        else:
            add("dyn", h * F - Vs, 0.0, 0.0)
            add("int", Xs[:, 1:] - ca.repmat(Xs[:, 0], 1, m - 1) - ca.mtimes(Vs, ca.DM(g.Q.T)), 0.0, 0.0)
            if not tr.pure and g.lobatto:
                add("top", ca.mtimes(Vs, ca.DM(g.top)), 0.0, 0.0)
        if G.numel():
            add("path", G, np.tile(pf.path_lower[:, None], (1, nc)), np.tile(pf.path_upper[:, None], (1, nc)))
            kp = int(getattr(tr, "path_points", 0) or 0)
            if kp:
                Ge, me = self._path_between(g, kp, Xsupp, Us, As, Om, P, T, ta, tb, h)
                add("path_between", Ge, np.tile(pf.path_lower[:, None], (1, me)),
                    np.tile(pf.path_upper[:, None], (1, me)))
        dsig = ca.DM(np.diff(g.pts)).T
        for i, L in enumerate(self.layout):
            if L.rep.kind == "grid":
                Ab = As[L.a_rows, :]
                vel = L.rep.grid_velocity(Ab[:, g.supp.tolist()], g.D)
                add(("kin", i), h * Om[L.twist, :] - vel[:, g.coll_in_supp.tolist()], 0.0, 0.0)
                con = self._domain(L)
                if con is not None:
                    add(("domain", i), con[0].map(m - 1)(Ab[:, :-1], Ab[:, 1:]), con[1], np.inf)
            elif L.rep.kind == "link":
                off = L.rep.offsets
                pts = np.concatenate([g.pts[k] + (g.pts[k + 1] - g.pts[k]) * off for k in range(m - 1)])
                Wt = np.asarray(g.control_basis.interpolation_matrix(pts), float).T     # (nc, (m-1) ns)
                self.Wt[(L.w_block, g.family, g.N)] = Wt
                Wsb = Ws[L.w_block]
                add(("samples", i), Wsb - ca.mtimes(Om[L.twist, :], ca.DM(Wt)), 0.0, 0.0)
                pk = L.rep.step_function().map(m - 1)(Wsb, h * dsig)
                Ab = As[L.a_rows, :]
                add(("link", i), L.rep.link_function().map(m - 1)(Ab[:, :-1], Ab[:, 1:], pk), 0.0, 0.0)
        Jseg = h * ca.mtimes(Lc, ca.DM(g.weights))
        fun = ca.Function("segment", [Xs, Us, Vs, As, *Ws.values(), P, T, ta, tb],
                          [ca.vertcat(*exprs) if exprs else ca.MX(0, 1), Jseg])
        return fun, parts

    @staticmethod
    def path_sigma(g, k):
        """Basis variable of the ``k`` equally spaced points inside every interval between the
        state points of grid ``g`` (``path_points``), shape ((m - 1) k,)."""
        frac = np.arange(1, k + 1) / (k + 1.0)
        return (g.pts[:-1, None] + np.diff(g.pts)[:, None] * frac[None, :]).reshape(-1)

    def _path_between(self, g, k, Xsupp, Us, As, Om, P, T, ta, tb, h):
        """Path constraints at the ``path_points`` of one segment, on the dense output: states
        through the state interpolant (support points), controls through the control
        interpolant (collocation points), poses through each representation's
        :meth:`~spectraltraj.interpolation.representation.Representation.dense_pose`.

        Returns the constraint values (ng, M) and the number M of points."""
        sig = self.path_sigma(g, k)
        me = int(sig.size)
        Ix = ca.DM(np.asarray(g.basis.interpolation_matrix(sig), float))
        Iu = ca.DM(np.asarray(g.control_basis.interpolation_matrix(sig), float))
        Xe = ca.mtimes(Xsupp, Ix.T)
        Ue = ca.mtimes(Us, Iu.T) if self.nu else ca.MX(0, me)
        te = self.t0 + (T - self.t0) * (ta + (tb - ta) * ca.DM(sig).T)
        supp = g.supp.tolist()
        poses = []
        for L in self.layout:
            data = Xsupp[L.x_rows, :] if L.x_rows is not None else As[L.a_rows, supp]
            tw = Om[L.twist, :]
            if L.rep.kind == "link" and not g.lobatto:
                raise ValueError(f"`path_points` with representation {L.rep.describe()!r} needs a Lobatto "
                                 f"grid (its dense output integrates the node twists); use lgl or cgl")
            poses.append(L.rep.dense_pose(g.basis, data, tw, sig, h))
        Pv = ca.vertcat(*poses) if poses else ca.MX.zeros(9, me)
        Ge = self.pf.path.map(me)(Xe[:self.nx, :], Ue[:self.nu, :], P, te, Pv)
        return Ge, me

    def _domain(self, L):
        sa, sb = ca.SX.sym("a", L.rep.rows), ca.SX.sym("b", L.rep.rows)
        con = L.rep.interval_constraint(sa, sb)
        if con is None:
            return None
        return ca.Function("domain", [sa, sb], [con[0]]), con[1]

    def _shooting_map(self):
        """``(x0, u, p, ta, h) -> (x(ta + h), int L)`` over one interval (RK4 or CVODES)."""
        tr = self.tr
        xs = ca.MX.sym("x", self.nxs)
        us = ca.MX.sym("u", self.nu)
        p = ca.MX.sym("p", self.npar)
        t = ca.MX.sym("t")
        h = ca.MX.sym("h")
        a0 = ca.MX(self.na, 1)
        if tr.integrator == "rk4":
            def rhs(x, tt):
                f, Lc, _, _, _ = self.node(x, us, p, tt, a0)
                return f, Lc
            x, q = xs, 0
            dt = h / tr.steps
            for k in range(tr.steps):
                tt = t + k * dt
                k1, l1 = rhs(x, tt)
                k2, l2 = rhs(x + 0.5 * dt * k1, tt + 0.5 * dt)
                k3, l3 = rhs(x + 0.5 * dt * k2, tt + 0.5 * dt)
                k4, l4 = rhs(x + dt * k3, tt + dt)
                x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                q = q + dt / 6 * (l1 + 2 * l2 + 2 * l3 + l4)
            return ca.Function("interval", [xs, us, p, t, h], [x, q])
        z = ca.SX.sym("z", self.nxs + 1)
        tau = ca.SX.sym("tau")
        prm = ca.SX.sym("prm", self.nu + self.npar + 2)
        uu, pp = prm[:self.nu], prm[self.nu:self.nu + self.npar]
        t_a, hh = prm[-2], prm[-1]
        f, Lc, _, _, _ = self.node(z[:self.nxs], uu, pp, t_a + hh * tau, ca.SX(self.na, 1))
        dae = {"x": z, "p": prm, "t": tau, "ode": hh * ca.vertcat(f, Lc)}
        I = ca.integrator("I", "cvodes", dae, 0.0, 1.0, {"abstol": 1e-14, "reltol": 1e-14, "fsens_err_con": True, "quad_err_con": True})
        out = I(x0=ca.vertcat(xs, 0), p=ca.vertcat(us, p, t, h))["xf"]
        return ca.Function("interval", [xs, us, p, t, h], [out[:self.nxs], out[self.nxs]])

    def pose_function(self, xs, a):
        """Stacked pose vector of the bodies from one column of ``X`` and ``A``."""
        poses = [L.rep.pose(xs[L.x_rows] if L.x_rows is not None else a[L.a_rows]) for L in self.layout]
        return ca.vertcat(*poses) if poses else ca.MX.zeros(9, 1)

    # ------------------------------------------------------------------ layout
    def _layout_bodies(self):
        pr, tr = self.problem, self.tr
        self.layout = []
        xr, ar, tw, po = self.nx, 0, 0, 0
        for i, bd in enumerate(pr.bodies):
            rep = tr.representation(bd)
            x_rows = a_rows = w_block = None
            if rep.kind == "state":
                x_rows = slice(xr, xr + rep.rows)
                xr += rep.rows
            else:
                a_rows = slice(ar, ar + rep.rows)
                ar += rep.rows
            if rep.kind == "link":
                w_block = f"W{i}"
            q0 = None
            if bd.initial is not None and rep.storage == "quaternion":
                q0 = np.asarray(matrix_to_quat(bd.initial), float).reshape(4)
            L = BodyLayout(bd, rep, x_rows, a_rows, w_block, slice(tw, tw + rep.twist_rows),
                           slice(po, po + rep.pose_rows), q0)
            tw += rep.twist_rows
            po += rep.pose_rows
            self.layout.append(L)
        self.nxs = xr
        self.na = ar
        self.has_link = any(L.rep.kind == "link" for L in self.layout)

    # ------------------------------------------------------------------ helpers
    def _add(self, tag, expr, lo, up):
        expr = ca.MX(expr)
        shape = expr.shape
        m = int(expr.numel())
        self.tags[tag] = (self._size, shape)
        self._size += m
        self.g.append(ca.vec(expr))
        self.lbg.append(_flat_bound(lo, m))
        self.ubg.append(_flat_bound(up, m))

    def constraint_block(self, values, tag):
        """Slice a constraint-sized vector (values or multipliers) to the block ``tag`` (matrix)."""
        off, shape = self.tags[tag]
        m = shape[0] * shape[1]
        return np.asarray(values, float).reshape(-1)[off:off + m].reshape(shape, order="F")

    def _node_function(self):
        """``(xs, us, p, t, a) -> (f, L, g, twist, pose)`` at one node."""
        pf, nx, nu = self.pf, self.nx, self.nu
        xs = ca.SX.sym("xs", self.nxs)
        us = ca.SX.sym("us", self.nu)
        p = ca.SX.sym("p", self.npar)
        t = ca.SX.sym("t")
        a = ca.SX.sym("a", self.na)
        x, u = xs[:nx], us[:nu]
        poses = [L.rep.pose(xs[L.x_rows] if L.x_rows is not None else a[L.a_rows]) for L in self.layout]
        Pv = ca.vertcat(*poses) if poses else ca.SX.zeros(9, 1)
        f = pf.f(x, u, p, t, Pv)
        tw = pf.omega(x, u, p, t, Pv) if pf.omega is not None else ca.SX.zeros(0, 1)
        rates = [L.rep.rate(xs[L.x_rows], tw[L.twist]) for L in self.layout if L.rep.kind == "state"]
        f = ca.vertcat(f, *rates)
        Lc = pf.lagrange(x, u, p, t, Pv)
        g = pf.path(x, u, p, t, Pv)
        return ca.Function("node", [xs, us, p, t, a], [f, Lc, g, tw, Pv],
                           ["xs", "us", "p", "t", "a"], ["f", "L", "g", "omega", "R"])

    # ------------------------------------------------------------------ mesh data
    @property
    def total_points(self) -> int:
        """Number of distinct state points."""
        return self.nun

    def segment_state_columns(self, s):
        """Columns of ``X`` / ``A`` of segment ``s`` (its state points)."""
        return slice(int(self.xo[s]), int(self.xo[s]) + self.m[s])

    def segment_control_columns(self, s):
        """Columns of ``U`` / ``V`` of segment ``s`` (its collocation points)."""
        return slice(int(self.uo[s]), int(self.uo[s + 1]))

    def control_sigma(self, s):
        """Basis variable of the control points of segment ``s``."""
        g = self.grids[s]
        return np.zeros(1) if self.shooting else g.pts[g.coll]

    def node_times(self, tf, knots):
        """State-point and control-point times per segment (lists), and the mesh fractions."""
        taus = np.concatenate([[0.0], np.asarray(knots, float).reshape(-1), [1.0]])
        ts, tc = [], []
        for s, g in enumerate(self.grids):
            a, b_ = taus[s], taus[s + 1]
            ts.append(self.t0 + (tf - self.t0) * (a + (b_ - a) * g.pts))
            tc.append(self.t0 + (tf - self.t0) * (a + (b_ - a) * self.control_sigma(s)))
        return ts, tc, taus

    # ------------------------------------------------------------------ guesses
    def same_nlp(self, other) -> bool:
        """Whether ``other`` (a Transcribed) is this NLP: the same Problem object, transcription
        class, settings, mesh (knot fractions, degrees) and decision-vector layout."""
        a, o = self.tr, getattr(other, "tr", None)
        if other is self:
            return True
        if o is None or other.problem is not self.problem or type(o) is not type(a):
            return False
        if a.describe() != o.describe():
            return False
        oa = o.arguments()
        for k, va in a.arguments().items():
            vo = oa[k]
            if isinstance(va, Representation):      # its settings are in describe()
                continue
            if (va is None) != (vo is None) or (va is not None and not np.array_equal(va, vo)):
                return False
        bs, bo = self.blocks, other.blocks
        return list(bs.names) == list(bo.names) and all(bs.syms[n].shape == bo.syms[n].shape for n in bs.names)

    def initial_guess(self, guess):
        """Decision vector from a guess (None, callable, dict of arrays or Solution).

        Evaluated in a fixed number of batched calls, whatever the mesh: a Solution's dense
        output, the default guess and the table of a dict are vectorised; a callable is called
        once with the array of all node times when it declares ``vectorized = True`` (values
        of leading shape ``t.shape``, checked against scalar calls at three of the times, see
        :func:`_call_batched`), else node by node.  The attitudes are encoded by one batched
        call of each body's :meth:`Representation.encode`.  A Solution of this very NLP
        (:meth:`same_nlp`) gives its own decision vector instead, clipped to the bounds.

        Returns
        -------
        ndarray, shape (n_w,)
            Within the bounds; fixed variables at their values.
        """
        from .solution import Solution
        pr = self.problem
        b = self.blocks
        if isinstance(guess, Solution) and self.same_nlp(guess._tp):
            # the guess's own decision vector: the dense output re-encoded would renormalise
            # quaternion states, whose norm is imposed at one node only (measured, docking-min-time:
            # LGL 16 x 4, node quaternions up to 1.2e-4 off, constraint violation 1e-2 at the start
            # of the re-solve; LGL 16 x 16 with an effort term, the re-solve left for another
            # optimum 3e-4 longer)
            w0 = np.asarray(guess._w, float).reshape(-1).copy()
            lb, ub = b.flat(b.lb), b.flat(b.ub)
            fixed = lb == ub
            w0[fixed] = lb[fixed]
            return np.clip(w0, lb, ub)
        tf = pr.tf_guess if pr.free_final_time else pr.tf_value
        p = pr.p_guess
        knots = self.tr.knots
        fun = None
        if isinstance(guess, Solution):
            tf, p = guess.tf, guess.p
            if self.tr.free_knots and not self.tr.knots_given and len(guess.knots) == self.S + 1:
                knots = np.where(self.tr.free_mask, guess.knots[1:-1], self.tr.knots)
            fun = guess
        elif isinstance(guess, dict):
            if "tf" in guess:
                tf = float(guess["tf"])
            if "knots" in guess and self.tr.free_knots:
                knots = np.asarray(guess["knots"], float).reshape(-1)
                if knots.size != self.S - 1:
                    raise ValueError(f"Expected guess['knots'] to hold {self.S - 1} interior knots, got {knots.size}")
                knots = np.where(self.tr.free_mask, knots, self.tr.knots)
            if "p" in guess:
                p = np.asarray(guess["p"], float).reshape(-1)
            if "t" in guess:
                fun = _table_guess(guess, [L.body.name for L in self.layout])
        elif callable(guess):
            fun = guess
        elif guess is not None:
            raise ValueError(f"Expected `guess` to be None, a Solution, a callable or a dict, got {type(guess)}")
        if pr.free_final_time:
            lo, hi = pr.tf_bounds
            tf = float(np.clip(tf, lo, hi))
        ts, tc, taus = self.node_times(tf, knots)
        default = self._default_guess(tf)
        nb = len(self.layout)
        X = np.zeros((self.nxs, self.nun))
        U = np.zeros((self.nu, self.nuc))
        Rn = np.zeros((nb, self.nun, 3, 3))
        rn = np.zeros((nb, self.nun, 3))

        def batch(times, side="right"):
            """x (m, nx), u (m, nu), per body (R (m, 3, 3), r (m, 3) or None) at ``times``."""
            times = np.asarray(times, float)
            m = times.size
            if isinstance(guess, Solution):            # dense output, one call per batch
                d = guess(times, side=side)
                bodies = [_body_guess_batch(d, L.body, nb, m) for L in self.layout]
                return np.asarray(d["x"], float), np.asarray(d["u"], float), bodies
            x, u, bodies = default(times)
            if fun is None:
                return x, u, bodies
            d = _call_batched(fun, times, [L.body.name for L in self.layout])   # vectorised if possible
            if d.get("x") is not None:
                x = np.asarray(d["x"], float).reshape(m, -1)[:, :self.nx]
            if d.get("u") is not None:
                u = np.asarray(d["u"], float).reshape(m, -1)[:, :self.nu]
            for i, L in enumerate(self.layout):
                R, r = _body_guess_batch(d, L.body, nb, m)
                if R is not None:
                    bodies[i] = (R, r if r is not None else bodies[i][1])
            return x, u, bodies
        last = [self.m[s] - (0 if s == self.S - 1 else 1) for s in range(self.S)]
        cols = np.concatenate([int(self.xo[s]) + np.arange(last[s]) for s in range(self.S)])
        tstate = np.concatenate([ts[s][:last[s]] for s in range(self.S)])
        xg, _, bodies = batch(tstate)
        if self.nx:
            X[:self.nx, cols] = xg[:, :self.nx].T
        for i, (Rb, rb) in enumerate(bodies):
            Rn[i, cols] = Rb
            if rb is not None:
                rn[i, cols] = rb
        if self.nu:
            # controls just inside each segment (a Solution's control may jump at its knots): the
            # first point of every segment from the right, the others from the left
            if self.shooting:
                tcs = [np.array([ts[s][0] + 1e-9 * (ts[s][-1] - ts[s][0])]) for s in range(self.S)]
            else:
                tcs = [np.asarray(tc[s], float) for s in range(self.S)]
            first = np.array([int(self.uo[s]) for s in range(self.S)])
            rest = np.concatenate([np.arange(int(self.uo[s]) + 1, int(self.uo[s + 1])) for s in range(self.S)])
            U[:self.nu, first] = batch(np.array([t_[0] for t_ in tcs]), side="right")[1][:, :self.nu].T
            if rest.size:
                U[:self.nu, rest] = batch(np.concatenate([t_[1:] for t_ in tcs]), side="left")[1][:, :self.nu].T
        if self.nu:
            U[:self.nu] = np.clip(U[:self.nu], pr.u_lower[:, None], pr.u_upper[:, None])
        if self.nx:
            X[:self.nx] = np.clip(X[:self.nx], pr.x_lower[:, None], pr.x_upper[:, None])
        A = np.zeros((self.na, self.nun))
        for i, L in enumerate(self.layout):
            enc = L.rep.encode(Rn[i], rn[i] if L.body.is_pose else None, q0=L.q0).T
            if L.x_rows is not None:
                X[L.x_rows] = enc
            else:
                A[L.a_rows] = enc
        x0 = {"X": X, "U": U}
        if "tf" in b.names:
            x0["tf"] = np.array([[tf]])
        if "knots" in b.names:
            x0["knots"] = taus[1:-1][self.tr.free_mask].reshape(-1, 1)
        if "p" in b.names:
            x0["p"] = np.asarray(p, float).reshape(-1, 1)
        if "tf_seg" in b.names:
            x0["tf_seg"] = np.full((1, self.S), tf)
        if "p_seg" in b.names:
            x0["p_seg"] = np.repeat(np.asarray(p, float).reshape(-1, 1), self.S, axis=1)
        if "A" in b.names:
            x0["A"] = A
        if "V" in b.names or self.has_link:
            # node function at every collocation point (one mapped call), scaled by its segment's h
            hs = (tf - self.t0) * np.diff(taus)
            cc = np.concatenate([np.arange(self.xo[s], self.xo[s] + self.m[s])[g.coll]
                                 for s, g in enumerate(self.grids)]).tolist()
            tcs = np.concatenate([tc[s] for s in range(self.S)])[None, :]
            out = self.node.map(len(cc))(X[:, cc], U, np.asarray(p, float).reshape(-1, 1), tcs,
                                         A[:, cc] if self.na else np.zeros((0, len(cc))))
            if "V" in b.names:
                x0["V"] = np.repeat(hs, self.nc) * np.asarray(out[0])
            tw = np.asarray(out[3])
            for L in self.layout:
                if not L.w_block:
                    continue
                wo, Wl = self.wo[L.w_block], np.zeros(b.syms[L.w_block].shape)
                for s, g in enumerate(self.grids):
                    Wl[:, wo[s]:wo[s + 1]] = tw[L.twist, self.uo[s]:self.uo[s + 1]] @ \
                        self.Wt[(L.w_block, g.family, g.N)]
                x0[L.w_block] = Wl
        full = {nm: x0.get(nm, b.x0[nm]) for nm in b.names}
        w0 = b.flat(full)
        lb, ub = b.flat(b.lb), b.flat(b.ub)
        fixed = lb == ub
        w0[fixed] = lb[fixed]
        return np.clip(w0, lb, ub)

    def _default_guess(self, tf):
        """``times (m,) -> (x (m, nx), u (m, nu), [(R (m, 3, 3), r (m, 3) or None) per body])``:
        states linear between the fixed boundary values, controls at their guess, attitudes along
        the geodesic (positions linear) between the fixed boundary poses."""
        pr = self.problem
        xi, xf, xg = pr.x_initial, pr.x_final, pr.x_guess
        t0 = self.t0
        ug = pr.u_guess
        geo = []
        for L in self.layout:
            bd = L.body
            R0 = bd.initial if bd.initial is not None else (bd.final if bd.final is not None else np.eye(3))
            Rf = bd.final if bd.final is not None else R0
            r0 = rf = None
            if bd.is_pose:
                r0 = bd.r_initial if bd.r_initial is not None else (bd.r_final if bd.r_final is not None
                                                                    else np.zeros(3))
                rf = bd.r_final if bd.r_final is not None else r0
            geo.append((R0, np.asarray(log_so3(R0.T @ Rf), float).reshape(3), r0, rf))

        def batch(times):
            sv = (times - t0) / (tf - t0) if tf > t0 else np.zeros_like(times)
            x = np.where(np.isnan(xi), np.where(np.isnan(xf), xg, xf),
                         np.where(np.isnan(xf), xi, (1 - sv[:, None]) * np.nan_to_num(xi)
                                  + sv[:, None] * np.nan_to_num(xf))) if pr.nx else np.zeros((times.size, 0))
            u = np.tile(np.asarray(ug, float).reshape(1, -1), (times.size, 1))
            bodies = []
            for R0, phi, r0, rf in geo:
                R = R0 @ np.asarray(exp_so3(sv[:, None] * phi[None, :]), float).reshape(-1, 3, 3)
                r = None if r0 is None else (1 - sv[:, None]) * r0 + sv[:, None] * rf
                bodies.append((R, r))
            return x.reshape(times.size, pr.nx), u, bodies

        return batch

    # ------------------------------------------------------------------ solution maps
    def bounds(self):
        return self.blocks.flat(self.blocks.lb), self.blocks.flat(self.blocks.ub)



#: derivative functions of segment types, keyed by the serialised segment function (see
#: :meth:`Transcribed.derivative_functions`); bounded FIFO
DERIVATIVE_CACHE = {}
DERIVATIVE_CACHE_SIZE = 64


def _segment_derivatives(fun):
    """``(z, lam_f, lam_g) -> (g, J, dg/dz, dJ/dz, d2(lam_f J + lam_g' g)/dz2)`` of a segment
    function on its stacked inputs ``z`` (SX, cached), and ``z``'s size."""
    import hashlib
    key = hashlib.sha1(fun.serialize().encode()).hexdigest()
    hit = DERIVATIVE_CACHE.get(key)
    if hit is not None:
        return hit
    fe = fun.expand()
    ins = [ca.SX.sym(f"z{i}", fe.sparsity_in(i)) for i in range(fe.n_in())]
    z = ca.vertcat(*[ca.vec(v) for v in ins])
    G, Js = fe(*ins)
    lf, lg = ca.SX.sym("lf"), ca.SX.sym("lg", G.numel())
    Lag = lf * Js + ca.dot(lg, G)
    D1 = (ca.Function("segment_jac", [z], [ca.jacobian(G, z)]),
          ca.Function("segment_grad", [z], [ca.gradient(Js, z)]))
    D2 = ca.Function("segment_d2", [z, lf, lg], [ca.hessian(Lag, z)[0]])
    if len(DERIVATIVE_CACHE) >= DERIVATIVE_CACHE_SIZE:
        DERIVATIVE_CACHE.pop(next(iter(DERIVATIVE_CACHE)))
    DERIVATIVE_CACHE[key] = (D1, D2, int(z.numel()))
    return DERIVATIVE_CACHE[key]


def _tag(name, s):
    """Constraint tag of block ``name`` (str or tuple) in segment ``s``."""
    return (name, s) if isinstance(name, str) else tuple(name) + (s,)


def _body_guess_batch(d, body, nbodies, m):
    """``(R (m, 3, 3), r (m, 3) or None)`` of ``body`` in a guess dict of arrays over ``m`` times.

    Keys: the body name (``R`` or a pair ``(R, r)``), or, for a problem with one body, ``R``
    and ``r``; ``(None, None)`` when the dict has no attitude of the body.
    """
    v = d.get(body.name)
    if v is None and nbodies == 1 and d.get("R") is not None:
        v = (d["R"], d.get("r"))
    if v is None:
        return None, None
    R, r = v if isinstance(v, (tuple, list)) else (v, None)
    if body.is_pose and r is None and nbodies == 1:
        r = d.get("r")
    R = np.asarray(R, float).reshape(m, 3, 3)
    return R, (None if (r is None or not body.is_pose) else np.asarray(r, float).reshape(m, 3))


def _call_batched(fun, times, pair_keys=()):
    """Evaluate a guess callable at all ``times`` (m,): a dict of arrays with leading dimension m.

    One call ``fun(times)`` when the callable declares ``fun.vectorized = True`` (as
    ``scipy.integrate.solve_ivp``'s ``vectorized``: values of leading shape ``t.shape``; checked
    against scalar calls at the first, middle and last time, a mismatch is a ValueError), else
    one call per time, stacked.  Only the keys ``x``, ``u``, ``R``, ``r`` and ``pair_keys``
    (body names, whose values may be pairs ``(R, r)``) are read; other keys are ignored.

    Returns
    -------
    dict
        Each value an array of leading dimension m (or a pair of them).

    Raises
    ------
    ValueError
        A vectorised callable whose array result differs from its scalar calls.
    """
    times = np.asarray(times, float).reshape(-1)
    m = times.size
    if m == 0:
        return {}
    keys = {"x", "u", "R", "r", *pair_keys}

    def read(out, batched):
        """The known keys of one call as arrays: (m, ...) rows when ``batched``, else one point."""
        d = {}
        for k, v in dict(out).items():
            if k not in keys or v is None:
                continue
            parts = v if (k in pair_keys and isinstance(v, (tuple, list))) else None
            conv = (lambda a: None if a is None else np.asarray(a, float))
            d[k] = tuple(conv(c) for c in parts) if parts is not None else conv(v)
        if batched:
            for k, v in d.items():
                for a in (v if isinstance(v, tuple) else (v,)):
                    if a is not None and (a.ndim == 0 or a.shape[0] != m):
                        raise ValueError(f"`guess` declares vectorized=True, but its value {k!r} at {m} "
                                         f"times has shape {a.shape} (expected leading dimension {m})")
        return d

    if getattr(fun, "vectorized", False):
        with np.errstate(all="ignore"):
            d = read(fun(times), True)
        for i in sorted({0, m // 2, m - 1}):
            one = read(fun(times[i]), False)
            for k in set(one) | set(d):
                bv, sv = d.get(k), one.get(k)
                bv, sv = (bv if isinstance(bv, tuple) else (bv,)), (sv if isinstance(sv, tuple) else (sv,))
                good = len(bv) == len(sv) and all(
                    (b is None and s_ is None) or (b is not None and s_ is not None and b[i].size == s_.size
                                                   and np.allclose(b[i].reshape(-1), s_.reshape(-1), rtol=1e-10,
                                                                   atol=1e-12 * (1.0 + np.max(np.abs(s_)))))
                    for b, s_ in zip(bv, sv))
                if not good:
                    raise ValueError(f"`guess` declares vectorized=True, but fun(t)[{k!r}] differs from "
                                     f"the scalar call at t = {times[i]:.6g}")
        return d
    ds = [read(fun(tt), False) for tt in times]
    out = {}
    for k, v0 in ds[0].items():
        vals = [dd.get(k) for dd in ds]
        if any(v is None for v in vals):
            continue
        if isinstance(v0, tuple):
            out[k] = tuple(None if v0[j] is None else np.array([v[j] for v in vals]) for j in range(len(v0)))
        else:
            out[k] = np.array([v.reshape(-1) for v in vals])
    return out


def _flat_bound(v, m):
    v = np.asarray(v, float).reshape(-1, order="F")
    if v.size == 1:
        return np.full(m, float(v[0]))
    if v.size != m:
        raise ValueError(f"bound of size {v.size} for a constraint block of size {m}")
    return v


def _table_guess(d, names=()):
    """Guess callable from a table ``d`` (``t`` (m,), ``x`` (m, nx), ``u`` (m, nu), ``R`` or body
    names (m, 3, 3) or pairs with positions (m, 3)): linear interpolation of states, controls,
    positions and (sign-continuous) quaternions; vectorised over arrays of times."""
    t = np.asarray(d["t"], float).reshape(-1)
    order = np.argsort(t, kind="stable")
    t = t[order]
    cols = {}
    for key in ("x", "u"):
        if key in d and d[key] is not None:
            a = np.asarray(d[key], float)
            a = a.reshape(len(t), -1)[order]
            cols[key] = a
    quats = {}
    for key in ("R",) + tuple(names):
        v = d.get(key)
        if v is None:
            continue
        R, r = (v if isinstance(v, (tuple, list)) else (v, None))
        Q = np.asarray(quat_sign_continuous(np.asarray(matrix_to_quat(
            np.asarray(R, float).reshape(len(t), 3, 3)[order]), float)), float)
        quats[key] = (Q, None if r is None else np.asarray(r, float).reshape(len(t), 3)[order])
    if "r" in d and d["r"] is not None and "R" in quats:
        quats["R"] = (quats["R"][0], np.asarray(d["r"], float).reshape(len(t), 3)[order])

    def interp(a, tt):
        tt = np.asarray(tt, float)
        return np.stack([np.interp(tt, t, a[:, i]) for i in range(a.shape[1])], axis=-1)   # tt.shape + (n,)

    def fun(tt):
        """The table interpolated at ``tt`` (scalar, or an array: values of leading shape tt.shape)."""
        out = {k: interp(a, tt) for k, a in cols.items()}
        for key, (Q, r) in quats.items():
            q = interp(Q, tt)
            R = np.asarray(quat_to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)), float).reshape(
                np.shape(tt) + (3, 3))
            if key == "R":
                out["R"] = R
                if r is not None:
                    out["r"] = interp(r, tt)
            else:
                out[key] = (R, None if r is None else interp(r, tt))
        return out
    return fun
