"""Discretisation error of a solution, segment by segment (the estimate that drives hp refinement).

:func:`quadrature_errors` is the relative dynamics residual of Patterson & Rao
(GPOPS-II) and Dymos: on every segment the state interpolant ``X(sigma)`` and
the control interpolant are evaluated on a finer Lobatto point set, the
dynamics ``F`` are evaluated there, and ``X_hat = X(0) + h Q F`` (``Q`` the
integration matrix of the fine set) is compared with ``X``:

    e_s = max_{i, k} |X_hat_ik - X_ik| / (1 + max_j |X_jk|)

Path constraints are checked on the fine set too (their relative violation
between the collocation points counts as error).  The running cost counts as
one more state: its segment quadrature against
the fine one, times the number of segments S and relative to ``1 + |J|`` (so
that the summed quadrature error of the objective is within the tolerance).  Bodies carried by node data (matrix, vector, geodesic, velocity schemes) add
the same residual of the baseline kinematics ``q' = 1/2 q (x) omega`` (and
``r' = R v``) along their own dense output.  Multiple shooting has no
interpolant to check: its estimate is the segment-wise re-integration.

:func:`reintegration_errors` cross-checks with DOP853 from each segment's own
initial state (:meth:`Solution.verify` with ``segmentwise=True``).
"""
from __future__ import annotations

import numpy as np

from spectraltraj.basis import make_basis
from spectraltraj.kinematics import matrix_to_quat, quat_mul, quat_sign_continuous

__all__ = ["quadrature_errors", "reintegration_errors", "EXTRA_POINTS"]

#: the fine point set has this many more points than the segment (degree N + EXTRA_POINTS)
EXTRA_POINTS = 4


def _fine(N):
    b = make_basis("lgl", int(N), interval=(0.0, 1.0))
    return np.asarray(b.nodes, float), np.asarray(b.B, float)


def quadrature_errors(sol, extra: int = EXTRA_POINTS) -> np.ndarray:
    """Relative dynamics residual per segment, shape (S,).

    Parameters
    ----------
    sol : Solution
    extra : int
        The fine set is LGL of degree ``N_s + extra`` on each segment.
    """
    tp = sol._tp
    if tp.shooting:
        return reintegration_errors(sol)
    out = np.zeros(tp.S)
    scale = 1.0 + np.max(np.abs(np.concatenate(sol._Xs)), axis=0)                  # (nxs,)
    cost_scale = abs(float(sol.objective))
    sl = sol._segment_slices()
    for s, g in enumerate(tp.grids):
        sig, Bf = _fine(g.N + int(extra))
        ta, tb = sol.knot_times[s], sol.knot_times[s + 1]
        h = tb - ta
        tt = ta + h * sig
        Xf = np.asarray(g.basis.interpolation_matrix(sig), float) @ sol._Xs[s][g.supp]
        Uf = np.asarray(g.control_basis.interpolation_matrix(sig), float) @ sol._Us[s]
        Af = np.zeros((sig.size, tp.na))
        dense = []
        for i, L in enumerate(tp.layout):
            if L.rep.kind == "state":
                dense.append(None)
                continue
            tw = sol.poses[L.body.name]["twist"][sl[s]]
            Rm, rm = L.rep.dense(g.basis, sol._body_data[i][sl[s]][g.supp], tw[g.supp], sig, h)
            Af[:, L.a_rows] = L.rep.encode(Rm, rm, q0=L.q0)
            dense.append((Rm, rm))
        F, Lf, Gf, Om, _ = tp.node.map(sig.size)(Xf.T, Uf.T, sol.p.reshape(-1, 1), tt[None, :], Af.T)
        F, Om, Lf = np.asarray(F, float).T, np.asarray(Om, float).T, np.asarray(Lf, float).reshape(-1)
        Xhat = Xf[0] + h * (Bf @ F)
        err = [np.max(np.abs(Xhat - Xf) / scale)] if tp.nxs else [0.0]
        # path constraints between the collocation points (relative violation on the fine set)
        Gf = np.asarray(Gf, float).T
        if Gf.size:
            lo, up = np.asarray(tp.pf.path_lower, float), np.asarray(tp.pf.path_upper, float)
            ref = 1.0 + np.where(np.isfinite(lo), np.abs(lo), 0.0) + np.where(np.isfinite(up), np.abs(up), 0.0)
            viol = np.maximum(np.maximum(lo[None, :] - Gf, Gf - up[None, :]), 0.0) / ref[None, :]
            err.append(float(np.max(viol)))
        # the running cost as one more state: the segment's own quadrature against the fine one
        Lc = np.asarray(tp.node.map(g.nc)(sol._Xs[s][g.coll].T, sol._Us[s].T, sol.p.reshape(-1, 1),
                                          sol._seg_t[s][None, :], sol._As[s][g.coll].T if tp.na
                                          else np.zeros((0, g.nc)))[1], float).reshape(-1)
        err.append(tp.S * abs(h * (Bf[-1] @ Lf) - h * (g.weights @ Lc)) / (1.0 + cost_scale))
        for i, L in enumerate(tp.layout):
            if dense[i] is None:
                continue
            Rm, rm = dense[i]
            q = np.asarray(quat_sign_continuous(np.asarray(matrix_to_quat(Rm), float)), float)
            w = Om[:, L.twist]
            qdot = 0.5 * np.asarray(quat_mul(q, np.concatenate([np.zeros((sig.size, 1)), w[:, :3]], axis=1)), float)
            err.append(0.5 * np.max(np.abs(q[0] + h * (Bf @ qdot) - q)))
            if rm is not None:
                rdot = np.einsum("nij,nj->ni", Rm, w[:, 3:6])
                rs = 1.0 + np.max(np.abs(sol.poses[L.body.name]["r"]))
                err.append(np.max(np.abs(rm[0] + h * (Bf @ rdot) - rm)) / rs)
        out[s] = max(err)
    return out


def reintegration_errors(sol, rtol: float = 1e-12) -> np.ndarray:
    """Per-segment relative defect of a DOP853 re-integration from each segment's own start, shape (S,)."""
    v = sol.verify(rtol=rtol, segmentwise=True)
    return np.asarray(v["segment_errors"], float).copy()
