"""Caches of the harmonic-balance transcription: node-wise CasADi functions (problem right-hand
side and its derivatives, the attitude representation's one-node methods) lifted to M nodes,
and built transcriptions (see ``Transcription._build_key``)."""
from __future__ import annotations

import casadi as ca
import numpy as np

from spectraltraj.interpolation.representation import Representation

from .linalg import _fourier_B, _fourier_D

__all__ = ["clear_cache"]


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
