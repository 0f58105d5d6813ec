"""NLP build cost linear in the number of segments (issue 11, item 5).

Structural checks that do not depend on timing (a loaded machine cannot make them fail or
pass): the CasADi graphs of the NLP and of its derivatives have the same number of nodes for
any number of segments of one type (``Function.map``, one block-diagonal product per segment
type), and the initial guess calls a vectorised guess callable a fixed number of times.
"""
import casadi as ca
import numpy as np
import pytest

from problems.slew import bilimoria_wie, eigenaxis_guess
from spectraltraj.ocp import BirkhoffPS, LagrangePS
from spectraltraj.ocp._nlp import COPY_SEGMENTS, Transcribed
from spectraltraj.ocp.transcription import HermiteSimpson


def _graph_sizes(problem, tr, expand=False):
    tp = Transcribed(problem, tr)
    d = tp.derivative_functions(expand=expand)
    oracle = ca.Function("o", [tp.wsym], [tp.J, tp.gsym])
    return tp, (oracle.n_nodes(),) + tuple(d[k].n_nodes() for k in ("grad_f", "jac_g", "hess_lag"))


@pytest.mark.parametrize("make", [
    lambda S: BirkhoffPS(grid="lgl", nodes=8, segments=S),
    lambda S: LagrangePS(grid="lgr", nodes=6, segments=S),
    lambda S: HermiteSimpson(intervals=S),
], ids=["birkhoff-lgl", "lagrange-lgr", "hermite-simpson"])
def test_graph_nodes_do_not_grow_with_the_segments(make):
    """MX node counts of the oracle (f, g), grad_f, jac_g and hess_lag: equal for 16 and 48
    segments (below COPY_SEGMENTS) and for 64 and 128 (per-segment t_f copies); measured
    Birkhoff lgl x 8: (112, 124, 39, 27) and (114, 126, 42, 29).  The previous assembly (one MX
    sum per segment) had node counts growing linearly and sparsity work growing
    quadratically in S."""
    pr = bilimoria_wie()
    assert COPY_SEGMENTS == 64
    for a, b in ((16, 48), (64, 128)):
        _, na = _graph_sizes(pr, make(a))
        tp, nb = _graph_sizes(pr, make(b))
        assert na == nb, (a, b, na, nb)
    # the derivatives are those of the whole NLP (a spot check on the largest mesh; the full
    # agreement with CasADi's derivatives is tests/test_transcriptions.py's)
    rng = np.random.default_rng(0)
    w = rng.uniform(0.2, 0.8, tp.wsym.numel())
    d = tp.derivative_functions(expand=False)
    _, jac = d["jac_g"](w, np.zeros(0))
    ref = ca.Function("j", [tp.wsym], [ca.jacobian(tp.gsym, tp.wsym)])(w)
    assert float(ca.norm_inf(jac - ref)) <= 1e-12 * (1 + float(ca.norm_inf(ref)))   # measured 0


class _Counting:
    """A guess callable that counts its calls and the times it is asked for (vectorised when
    ``fun`` declares it)."""

    def __init__(self, fun):
        self.fun, self.calls, self.times = fun, 0, 0
        self.vectorized = getattr(fun, "vectorized", False)

    def __call__(self, t):
        self.calls += 1
        self.times += np.asarray(t).size
        return self.fun(t)


def test_initial_guess_calls_a_vectorised_guess_a_fixed_number_of_times():
    """No per-node loop: a guess callable that declares ``vectorized = True`` is called 3 times for states,
    first controls and other controls (each batched, checked against 3 scalar calls): 12 calls
    whatever the number of segments (measured 12 for 4 and 64 segments), and the decision
    vector equals the one from a scalar-only wrapper of the same guess (evaluated node by
    node, the fallback; measured difference 0)."""
    pr = bilimoria_wie()
    g = eigenaxis_guess(pr)
    counts = []
    for S in (4, 64):
        tr = BirkhoffPS(grid="lgl", nodes=8, segments=S)
        tp = Transcribed(pr, tr)
        c = _Counting(g)
        w_batch = tp.initial_guess(c)
        counts.append(c.calls)
        scalar = _Counting(lambda t: g(float(t)))     # no `vectorized`: node by node
        w_scalar = tp.initial_guess(scalar)
        assert scalar.calls >= tp.total_points          # the fallback is node by node
        assert np.max(np.abs(w_batch - w_scalar)) <= 1e-14
    assert counts == [12, 12]


def test_vectorised_guess_is_checked_and_extra_keys_are_ignored():
    """A callable declaring ``vectorized = True`` whose array result differs from its scalar
    calls is an error naming `guess`; keys other than x, u, R, r and the body names are ignored
    (node by node and vectorised alike)."""
    pr = bilimoria_wie()
    g = eigenaxis_guess(pr)
    tp = Transcribed(pr, BirkhoffPS(grid="lgl", nodes=8, segments=4))

    class Wrong:
        vectorized = True

        def __call__(self, t):
            d = dict(g(t))
            if np.ndim(t):
                d["x"] = d["x"] * 5.0                   # wrong only on array calls
            return d
    with pytest.raises(ValueError, match="`guess` declares vectorized=True, but fun\\(t\\)\\['x'\\] differs"):
        tp.initial_guess(Wrong())
    ref = tp.initial_guess(g)
    with_note = tp.initial_guess(lambda t: dict(g(float(t)), note="eigenaxis"))
    assert np.array_equal(ref, with_note)
