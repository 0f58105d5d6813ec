"""Configuration of the harmonic-balance transcription: :class:`FourierCollocation`, the
attitude schemes (:data:`ATTITUDE_SCHEMES`, each a grid
:class:`~spectraltraj.interpolation.representation.Representation` and the number of periods
its points cover) and :func:`solve_periodic`."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional

import numpy as np

from spectraltraj.interpolation.representation import Representation, make_representation
from spectraltraj.ocp.options import merge_ipopt_options

if TYPE_CHECKING:  # pragma: no cover
    from .solution import PeriodicSolution
    from .transcription import Transcription

__all__ = ["AttitudeScheme", "ATTITUDE_SCHEMES", "attitude_representation", "MAX_POINTS", "IPOPT_DEFAULTS",
           "FourierCollocation",
           "solve_periodic"]


@dataclass(frozen=True)
class AttitudeScheme:
    """How ``FourierCollocation(attitude=...)`` represents an attitude state.

    Attributes
    ----------
    representation : str
        Grid scheme of :func:`spectraltraj.interpolation.representation.make_representation`
        (node data, ``grid_velocity``, ``node_constraints``, ``pose``, ``encode``/``decode``).
    span : int
        Periods covered by the M points (2: double period, where the quaternion field of a
        full revolution, ``q(T) = -q(0)``, is periodic); every state is collocated on it.
    precession : bool
        Whether ``problem.orbit.attitude_axis`` (``R = exp(nu t skew(a)) Q``) is supported.

    The representation's optional neighbouring-node domain bound
    (:meth:`~spectraltraj.interpolation.representation.MatrixMetric.interval_constraint`)
    is not imposed: Newton solves square systems of equations, and a resolved periodic
    orbit is far inside it.
    """

    representation: str
    span: int = 1
    precession: bool = False


#: attitude names of :class:`FourierCollocation`
ATTITUDE_SCHEMES = {
    "matrix": AttitudeScheme("matrix", span=1, precession=True),
    "quaternion": AttitudeScheme("quaternion-metric", span=1),
    "quaternion2T": AttitudeScheme("quaternion-metric", span=2),
}
_ATTITUDES = tuple(ATTITUDE_SCHEMES)


@functools.lru_cache(maxsize=None)
def attitude_representation(attitude: str) -> Representation:
    """The (shared, SO(3)) :class:`Representation` of a ``FourierCollocation`` attitude name."""
    return make_representation(ATTITUDE_SCHEMES[attitude].representation)



#: IPOPT defaults of periodic optimal control (``solver="ipopt"``); ``constr_viol_tol`` follows ``tol``
IPOPT_DEFAULTS = {"print_level": 0, "sb": "yes", "tol": 1e-10, "max_iter": 1000}

#: upper bound on the grid size: the Newton/IPOPT systems are (n M) x (n M) with dense Fourier blocks
MAX_POINTS = 10001


class FourierCollocation:
    """Harmonic-balance transcription on M equispaced points of one period (or of ``span``
    periods).

    Parameters
    ----------
    points : int, optional
        Number of collocation points M (>= 3).
    harmonics : int, optional
        Alternative to ``points``: M = 2 H + 1.
    form : {"differentiation", "birkhoff"}
    attitude : {"matrix", "quaternion", "quaternion2T"}
        Representation of an attitude state (:data:`ATTITUDE_SCHEMES`: matrix metric, or
        quaternion metric on one / a double period, for comparison only).
    solver : {"newton", "ipopt"}
    tol : float
        Residual (max norm) below which Newton stops; a Newton step that no longer changes
        the unknowns (or no longer decreases the residual) is accepted as converged when the
        residual is below ``1e3 tol`` (rounding floor of large grids).
    max_iter : int
    verify_tol : float
        Largest closure defect of the re-integrated orbit (:meth:`PeriodicSolution.verify`).
    ipopt_options : dict, optional
        Options of IPOPT (``solver="ipopt"``) over :data:`IPOPT_DEFAULTS`, key by key, as
        ``spectraltraj.ocp.solve(..., ipopt_options=)`` takes them (one validation and merge,
        :func:`spectraltraj.ocp.options.merge_ipopt_options`).
    span : int
        Problems without attitude only: the M points cover ``span`` periods ``T`` of the
        problem (``tf - t0``, known or an unknown tied to the forcing by the problem's events,
        which stay as they are), and every state is collocated on ``span T``: the orbit is
        ``span T``-periodic (e.g. ``span=2``: the period-doubled response of a forced
        oscillator, :func:`~.continuation.continuation` ``switch_at`` a period doubling).
        Verification, Floquet multipliers and Hill's method then refer to the period
        ``span T``.  With an attitude the span is the scheme's (:data:`ATTITUDE_SCHEMES`) and
        ``span`` must be 1.

    Notes
    -----
    Odd M is recommended (and what ``harmonics`` gives): for even M the Nyquist mode
    ``(-1)^j`` is invisible to the differentiation matrix (``D (-1)^j = 0``), so only the
    right-hand side determines it; for damped or forced systems this is harmless, for
    conservative ones (torque-free body) Newton can stall.
    """

    def __init__(self, points: Optional[int] = None, harmonics: Optional[int] = None,
                 form: str = "differentiation", attitude: str = "matrix", solver: str = "newton",
                 tol: float = 1e-12, max_iter: int = 60, verify_tol: float = 1e-6,
                 ipopt_options: Optional[dict] = None, span: int = 1):
        if (points is None) == (harmonics is None):
            raise ValueError("give exactly one of `points` and `harmonics`")
        if harmonics is not None:
            harmonics = int(harmonics)
            if harmonics < 1:
                raise ValueError(f"Expected `harmonics` >= 1, got {harmonics}")
            points = 2 * harmonics + 1
        points = int(points)
        if points < 3:
            raise ValueError(f"Expected `points` >= 3, got {points}")
        if points > MAX_POINTS:
            raise ValueError(f"Expected `points` <= {MAX_POINTS}, got {points}")
        if form not in ("differentiation", "birkhoff"):
            raise ValueError(f"Expected `form` in ('differentiation', 'birkhoff'), got {form!r}")
        if attitude not in _ATTITUDES:
            raise ValueError(f"Expected `attitude` in {_ATTITUDES}, got {attitude!r}")
        if solver not in ("newton", "ipopt"):
            raise ValueError(f"Expected `solver` in ('newton', 'ipopt'), got {solver!r}")
        if isinstance(span, bool) or not isinstance(span, (int, np.integer)) or span < 1:
            raise ValueError(f"Expected `span` an integer >= 1, got {span!r}")
        self.span = int(span)
        self.points = points
        self.form = form
        self.attitude = attitude
        self.solver = solver
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.verify_tol = float(verify_tol)
        # validated here (the error names the argument before anything is built)
        self.ipopt_options = dict(merge_ipopt_options({}, ipopt_options))

    def with_points(self, points: int) -> "FourierCollocation":
        """The same method (form, attitude, solver, tolerances, IPOPT options, span) on ``points`` points."""
        return FourierCollocation(points=points, form=self.form, attitude=self.attitude, solver=self.solver,
                                  tol=self.tol, max_iter=self.max_iter, verify_tol=self.verify_tol,
                                  ipopt_options=self.ipopt_options, span=self.span)

    def with_span(self, span: int) -> "FourierCollocation":
        """The same method (form, attitude, solver, tolerances, IPOPT options, points) on ``span`` periods."""
        return FourierCollocation(points=self.points, form=self.form, attitude=self.attitude, solver=self.solver,
                                  tol=self.tol, max_iter=self.max_iter, verify_tol=self.verify_tol,
                                  ipopt_options=self.ipopt_options, span=span)

    @property
    def harmonics(self) -> int:
        return (self.points - 1) // 2

    @property
    def scheme(self) -> AttitudeScheme:
        """How an attitude state is represented (see :data:`ATTITUDE_SCHEMES`)."""
        return ATTITUDE_SCHEMES[self.attitude]

    @property
    def representation(self) -> Representation:
        """The attitude's :class:`~spectraltraj.interpolation.representation.Representation`."""
        return attitude_representation(self.attitude)

    def __repr__(self):
        sp = f", span={self.span}" if self.span != 1 else ""
        return (f"FourierCollocation(points={self.points}, form={self.form!r}, attitude={self.attitude!r}, "
                f"solver={self.solver!r}{sp})")

    def transcribe(self, problem, fixed=None) -> "Transcription":
        """Build the collocation equations (see :class:`Transcription`)."""
        from .transcription import Transcription  # transcription imports this module
        return Transcription(problem, self, fixed)

    def solve(self, problem, guess=None, fixed=None, verify=True) -> "PeriodicSolution":
        """Transcribe and solve; see :func:`solve_periodic`."""
        tr = self.transcribe(problem, fixed)
        z0 = tr.initial_guess(guess)
        return tr.solve(z0, verify=verify)


def solve_periodic(problem, method: Optional[FourierCollocation] = None, guess=None, fixed=None,
                   verify: bool = True) -> "PeriodicSolution":
    """Find a periodic solution of ``problem``.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
        With ``problem.periodic = True``.
    method : FourierCollocation, optional
        Default ``FourierCollocation(points=33)``.
    guess : PeriodicSolution, optional
        Start from a previous solution (interpolated to the new grid); default: the
        problem's ``orbit.guess_state`` / ``orbit.guess_attitude`` / ``orbit.period_guess``.
    fixed : dict, optional
        Parameter values overriding ``problem.orbit.param_values``.
    verify : bool
        Re-integrate the orbit to check that it closes.

    Returns
    -------
    PeriodicSolution
    """
    method = method or FourierCollocation(points=33)
    return method.solve(problem, guess=guess, fixed=fixed, verify=verify)
