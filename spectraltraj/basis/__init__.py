"""spectraltraj.basis: grids and linear operators on them (numpy, cached, read-only).

Bases (common interface, see ``docs/design.md``, section basis):

* :class:`Chebyshev` ``(N, interval=(a, b))`` – Chebyshev–Gauss–Lobatto points;
* :class:`Legendre` ``(N, interval=(a, b))`` – Legendre–Gauss–Lobatto points;
* :class:`LegendreGauss` ``(N, interval=(a, b))`` – the N Legendre–Gauss points (no end point);
* :class:`LegendreRadau` ``(N, interval=(a, b), flipped=False)`` – N Legendre–Gauss–Radau
  points, with ``a`` (standard, as in GPOPS-II) or with ``b`` (``flipped=True``);
* :class:`Fourier` ``(M, period=T)`` – M equispaced points of one period;
* :class:`BSpline` ``(N, degree=3, interval=(a, b), periodic=False, knots=None)`` –
  clamped or periodic splines through N + 1 points, as cardinal functions;

:func:`make_basis` to build one by name, and :func:`tensor_interpolate` /
:func:`tensor_interpolation_matrix` / :class:`TensorProduct` for several variables
(paper eq. 100).

The polynomial bases also share ``support`` / ``support_index`` / ``support_D`` /
``support_interpolation_matrix`` (the state polynomial of GPOPS-II style transcriptions:
the nodes plus the end point that Gauss / Radau grids miss; the nodes themselves for
Lobatto grids) and ``quadrature_matrix(eta)`` (integrals of the cardinal functions).
"""
import functools

from ._common import Basis
from .bspline import BSpline
from .chebyshev import Chebyshev
from .fourier import Fourier
from .gauss import LegendreGauss, LegendreRadau
from .legendre import Legendre
from .tensor import TensorProduct, tensor_interpolate, tensor_interpolation_matrix

_KINDS = {
    "chebyshev": Chebyshev, "cgl": Chebyshev,
    "legendre": Legendre, "lgl": Legendre,
    "lg": LegendreGauss, "gauss": LegendreGauss,
    "lgr": LegendreRadau, "radau": LegendreRadau,
    "lgr-flipped": functools.partial(LegendreRadau, flipped=True),
    "fourier": Fourier,
    "bspline": BSpline,
}


def make_basis(kind, n, **kw):
    """Build a basis by name.

    Parameters
    ----------
    kind : str
        Case-insensitive: "chebyshev" | "cgl", "legendre" | "lgl", "lg" | "gauss",
        "lgr" | "radau", "lgr-flipped" (``LegendreRadau(n, flipped=True)``),
        "fourier", "bspline".
    n : int
        The constructor's size argument: the degree ``N`` (N + 1 points) for
        chebyshev / legendre / bspline, the number of points ``N`` for the
        Gauss and Radau kinds, the number of points ``M`` for fourier.
    **kw
        Passed to the constructor (``interval=``, ``period=``, ``degree=``, ...).

    Returns
    -------
    Basis
    """
    try:
        cls = _KINDS[str(kind).lower()]
    except KeyError:
        raise ValueError(f"Expected `kind` to be one of {sorted(_KINDS)}, got {kind!r}") from None
    return cls(n, **kw)


__all__ = ["Basis", "Chebyshev", "Legendre", "LegendreGauss", "LegendreRadau", "Fourier", "BSpline",
           "make_basis", "TensorProduct", "tensor_interpolate", "tensor_interpolation_matrix"]
