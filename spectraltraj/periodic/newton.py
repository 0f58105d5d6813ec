"""Solvers of the harmonic-balance equations (mixed into :class:`~.transcription.Transcription`):
damped Newton / Gauss-Newton on the numerically assembled Jacobian, IPOPT for periodic
optimal control, and :meth:`NewtonSolver.solve` (solve, wrap, verify)."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import scipy.sparse as sp

from spectraltraj.ocp.options import merge_ipopt_options

from .config import IPOPT_DEFAULTS
from .linalg import sparse_solve

if TYPE_CHECKING:  # pragma: no cover
    from .solution import PeriodicSolution

__all__ = ["NewtonSolver"]

_DENSE_MAX = 2000  # Newton uses dense LU up to this many unknowns


class NewtonSolver:
    """Solve methods of a transcription (needs ``residual``, ``jacobians``, ``unpack``, ...)."""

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
        opts = merge_ipopt_options(IPOPT_DEFAULTS, self.method.ipopt_options,
                                   extra={"constr_viol_tol": max(self.method.tol, 1e-12)})
        S = ca.nlpsol("hb", "ipopt", nlp, {"print_time": False, "ipopt": opts})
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
        reason = self.problem.orbit.no_orbit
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
