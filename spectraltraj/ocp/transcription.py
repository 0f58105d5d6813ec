"""Pseudo-spectral transcriptions: small, validated descriptions of a grid.

A transcription holds no problem data; :func:`spectraltraj.ocp.solve` applies it
to a :class:`~spectraltraj.ocp.Problem`.

* :class:`LagrangePS` -- differentiation form ``D X = h F`` at every node of
  every segment (``h = dt / dsigma`` of the segment).
* :class:`BirkhoffPS` -- integration form: the derivative values ``V`` are
  decision variables, ``V = h F`` at every node and ``X = x_a + B V`` with the
  Birkhoff (integration) matrix ``B`` of the basis.  Its last row is the
  quadrature ``x_b = x_a + w^T V``.

Attitude representations (``attitude=``):

* ``"quaternion"`` -- 4 extra states ``q``, ``q' = 1/2 q (x) (0, omega)``
  collocated like any state; the problem sees ``R = R(q) / |q|^2`` (a rotation
  for any q != 0).  ``q(t0)`` is fixed (unit), the final attitude is imposed
  sign-free as ``vect(q_f^c (x) q(tf)) = 0``.  There is no unit-norm
  constraint at the interior nodes: on top of the collocated kinematics it
  over-determines the Lagrange form (``|q|^2 - 1`` would be a degree-2N
  polynomial with 2N + 2 conditions), and a norm multiplier in the kinematics
  opens a radial channel the Birkhoff form exploits.  The norm drift is
  spectrally small and reported as ``Solution.quaternion_norm_error``.
* ``"matrix"`` -- 9 node variables ``R_j`` with ``R_j^T R_j = I`` (6
  equations) and the matrix-metric grid velocity (paper eq. 42)
  ``h omega_j = sum_k D_jk axial(R_j^T R_k)``.  The Birkhoff form has no
  matrix-metric analogue (the matrix metric interpolant is defined through
  node attitudes, its velocity through ``D``), so both transcriptions use
  eq. 42 for the attitude; the Birkhoff analogue on SO(3) is ``"velocity"``.
* ``"quaternion-metric"`` -- like ``"matrix"`` with unit-quaternion node
  variables (``|q_j| = 1``) and the quaternion-metric grid velocity (eq. 48)
  ``h omega_j = 2 sum_k D_jk vect(q_j^c (x) q_k)``; dense output is the
  normalised polynomial quaternion (eq. 44).
* ``"velocity"`` -- velocity-based (Birkhoff) scheme of paper section 6:
  unit quaternions at the nodes, ``omega`` interpolated by the basis, the
  relative rotation of every interval integrated inside the graph with
  ``velocity_steps`` RK4 steps on ``p' = T^{-1}(p) omega`` (tangent m=2
  parameters), and ``R_{k+1} = R_k R(p_{k,k+1})`` imposed as 3 equations.
"""
from __future__ import annotations

import numpy as np

from spectraltraj.interpolation.representation import (ATTITUDE_SCHEMES, MOTION_SCHEMES, Representation,
                                                       make_representation)
from .mesh import GRIDS, segment_grid

__all__ = ["LagrangePS", "BirkhoffPS", "Trapezoidal", "HermiteSimpson", "MultipleShooting", "GRIDS",
           "ATTITUDES", "MOTIONS", "TRANSCRIPTIONS"]

#: valid attitude representations (SO(3) bodies); ``"vector:FAMILY:M"`` selects a vector metric
ATTITUDES = ATTITUDE_SCHEMES
#: valid motion representations (SE(3) bodies, :meth:`Problem.pose`)
MOTIONS = MOTION_SCHEMES
#: smallest polynomial degree per segment
MIN_NODES = 2
#: largest ``path_points`` (extra path-constraint points per interval)
MAX_PATH_POINTS = 64


class _PseudoSpectral:
    kind = "abstract"
    #: "lagrange" (differentiation form) or "birkhoff" (integration form)
    form = "lagrange"
    #: controls continuous across segment boundaries (local methods)
    control_continuity = False
    _min_nodes = MIN_NODES

    def __init__(self, grid: str = "cgl", nodes: int = 16, segments: int = 1, free_knots: bool = False,
                 attitude="quaternion", min_segment: float | None = None, velocity_steps: int = 4,
                 knots=None, motion="quaternion+position", velocity_integrator: str = "rk4",
                 path_points: int = 0):
        self.grid = self._check_grid(grid)
        if isinstance(path_points, bool) or not isinstance(path_points, (int, np.integer)) \
                or not 0 <= path_points <= MAX_PATH_POINTS:
            raise ValueError(f"Expected `path_points` to be an integer in [0, {MAX_PATH_POINTS}] (extra path-"
                             f"constraint points per interval between state points), got {path_points!r}")
        #: path constraints also imposed at this many points inside every interval between state points
        self.path_points = int(path_points)
        if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 1:
            raise ValueError(f"Expected `segments` to be an integer >= 1, got {segments!r}")
        self.segments = int(segments)
        per = list(nodes) if isinstance(nodes, (list, tuple, np.ndarray)) else [nodes] * self.segments
        if len(per) != self.segments:
            raise ValueError(f"Expected `nodes` to be an integer or {self.segments} per-segment degrees, "
                             f"got {len(per)}")
        lowest = self._min_nodes
        for v in per:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"Expected `nodes` to be an integer (polynomial degree N), got {nodes!r}")
            if v < lowest:
                raise ValueError(f"`nodes` = {v} is too small for the {self.grid} grid: need N >= {lowest}")
        #: polynomial degree of every segment
        self.degrees = tuple(int(v) for v in per)
        #: the common degree (int) or the per-segment degrees (tuple)
        self.nodes = self.degrees[0] if len(set(self.degrees)) == 1 else self.degrees
        if isinstance(free_knots, (list, tuple, np.ndarray)):
            mask = np.asarray(free_knots, dtype=bool).reshape(-1)
            if mask.size != self.segments - 1:
                raise ValueError(f"Expected `free_knots` to be a bool or a mask of segments - 1 = "
                                 f"{self.segments - 1} entries, got {mask.size}")
        else:
            if free_knots and self.segments < 2:
                raise ValueError("`free_knots` needs `segments` >= 2 (interior knots are the free variables)")
            mask = np.full(self.segments - 1, bool(free_knots))
        #: which interior knots are decision variables
        self.free_mask = mask
        self.free_knots = bool(mask.any())
        if min_segment is None:
            min_segment = 1e-3 / self.segments
        min_segment = float(min_segment)
        if not (0.0 < min_segment < 1.0 / self.segments):
            raise ValueError(f"`min_segment` must be in (0, 1/segments) = (0, {1.0 / self.segments:g}), "
                             f"got {min_segment}")
        self.min_segment = min_segment
        if isinstance(velocity_steps, bool) or not isinstance(velocity_steps, (int, np.integer)) \
                or velocity_steps < 1:
            raise ValueError(f"Expected `velocity_steps` to be an integer >= 1, got {velocity_steps!r}")
        self.velocity_steps = int(velocity_steps)
        if velocity_integrator not in ("rk4", "gauss"):
            raise ValueError(f"unknown `velocity_integrator` {velocity_integrator!r}; valid: rk4, gauss")
        self.velocity_integrator = velocity_integrator
        self._attitude_rep = self._check_rep(attitude, False)
        self._motion_rep = self._check_rep(motion, True)
        self.attitude = self._attitude_rep.describe() if isinstance(attitude, Representation) else attitude.lower()
        self.motion = self._motion_rep.describe() if isinstance(motion, Representation) else motion.lower()
        self.knots_given = knots is not None
        if knots is None:
            self.knots = np.linspace(0.0, 1.0, self.segments + 1)[1:-1]
        else:
            k = np.asarray(knots, dtype=float).reshape(-1)
            if k.size != self.segments - 1:
                raise ValueError(f"Expected `knots` to hold segments - 1 = {self.segments - 1} interior knots, "
                                 f"got {k.size}")
            full = np.concatenate([[0.0], k, [1.0]])
            if not np.all(np.diff(full) >= self.min_segment):
                raise ValueError(f"`knots` must increase inside (0, 1) with gaps >= min_segment = "
                                 f"{self.min_segment:g}, got {k.tolist()}")
            self.knots = k

    def _check_rep(self, value, motion):
        """The representation object of an ``attitude=`` / ``motion=`` argument; a named velocity
        scheme takes the transcription's ``velocity_steps`` and ``velocity_integrator``."""
        what = "motion" if motion else "attitude"
        if isinstance(value, Representation):
            if value.motion != motion:
                raise ValueError(f"`{what}`: {value!r} is for {'SE(3)' if value.motion else 'SO(3)'} bodies")
            return value
        if not isinstance(value, str):
            raise ValueError(f"unknown `{what}` {value!r}; valid: "
                             f"{', '.join(MOTION_SCHEMES if motion else ATTITUDE_SCHEMES)}")
        opts = {}
        if value.lower() == "velocity":
            opts = dict(integrator=self.velocity_integrator, steps=self.velocity_steps)
        return make_representation(value.lower(), motion, **opts)

    def representation(self, body) -> Representation:
        """The representation object used for ``body`` (attitude or pose)."""
        return self._motion_rep if body.is_pose else self._attitude_rep

    def segment_grids(self):
        """The :class:`~spectraltraj.ocp.mesh.SegmentGrid` of every segment."""
        return [segment_grid(self.grid, N) for N in self.degrees]

    def basis(self):
        """The segment basis on the native interval (0, 1) (uniform Lobatto meshes only)."""
        from spectraltraj.basis import make_basis
        return make_basis(self.grid, self.degrees[0], interval=(0.0, 1.0))

    @property
    def mesh_fractions(self) -> np.ndarray:
        """Segment boundaries as fractions of the horizon, shape (segments + 1,)."""
        return np.concatenate([[0.0], self.knots, [1.0]])

    #: per segment, control components held at a value ({component: value}); None: none
    segment_controls = None

    def with_mesh(self, fractions, degrees, free=None, controls=None):
        """A copy on another mesh: boundaries ``fractions`` (S + 1,) from 0 to 1, ``degrees`` (S,),
        the mask ``free`` (S - 1,) of free interior knots (default: none) and ``controls``, per
        segment a dict ``{component: value}`` of controls held at a value (a bang-bang
        structure: with free knots this is switch-time optimisation)."""
        import copy
        f = np.asarray(fractions, float).reshape(-1)
        new = copy.copy(self)
        new.segments = int(f.size - 1)
        new.degrees = tuple(int(d) for d in degrees)
        if len(new.degrees) != new.segments:
            raise ValueError("Expected one degree per segment")
        new.nodes = new.degrees[0] if len(set(new.degrees)) == 1 else new.degrees
        new.knots = f[1:-1].copy()
        new.knots_given = True
        new.free_mask = np.zeros(new.segments - 1, bool) if free is None else np.asarray(free, bool).reshape(-1)
        if new.free_mask.size != new.segments - 1:
            raise ValueError("Expected one free-knot flag per interior knot")
        new.free_knots = bool(new.free_mask.any())
        if controls is not None and len(controls) != new.segments:
            raise ValueError("Expected one control dict per segment")
        new.segment_controls = None if controls is None else [dict(c) for c in controls]
        new.min_segment = min(self.min_segment, 0.25 * float(np.min(np.diff(f))))
        return new

    @property
    def name(self) -> str:
        return self.kind

    def arguments(self) -> dict:
        """Constructor arguments that rebuild this transcription: ``type(tr)(**tr.arguments())``
        for :class:`LagrangePS` / :class:`BirkhoffPS` (representations as objects, per-segment
        degrees, the free-knot mask; ``knots`` only when they were given).  The fixed-form
        subclasses (trapezoidal, Hermite-Simpson, multiple shooting) take their own constructor
        arguments; for them this is the list of settings their NLP depends on."""
        return dict(grid=self.grid, nodes=list(self.degrees), segments=self.segments,
                    free_knots=self.free_mask.copy() if self.segments > 1 else False,
                    attitude=self._attitude_rep, min_segment=self.min_segment,
                    velocity_steps=self.velocity_steps,
                    knots=self.knots.copy() if self.knots_given else None, motion=self._motion_rep,
                    velocity_integrator=self.velocity_integrator, path_points=self.path_points)

    def describe(self) -> dict:
        """JSON-able description (used by :meth:`Solution.to_dict`)."""
        return dict(transcription=self.kind, grid=self.grid,
                    nodes=self.nodes if isinstance(self.nodes, int) else list(self.nodes),
                    segments=self.segments, free_knots=self.free_knots, attitude=self.attitude,
                    motion=self.motion, path_points=self.path_points)

    def __repr__(self) -> str:
        extra = ", free_knots=True" if self.free_knots else ""
        return (f"{type(self).__name__}(grid={self.grid!r}, nodes={self.nodes}, segments={self.segments}"
                f"{extra}, attitude={self.attitude!r})")

    def _check_grid(self, grid):
        if not isinstance(grid, str) or grid.lower() not in GRIDS:
            raise ValueError(f"unknown `grid` {grid!r}; valid: {', '.join(GRIDS)}")
        return grid.lower()


class LagrangePS(_PseudoSpectral):
    """Lagrange (differentiation-matrix) pseudo-spectral transcription.

    Parameters
    ----------
    grid : {"cgl", "lgl", "lgr", "lgr-flipped", "lg"}
        Chebyshev- or Legendre-Gauss-Lobatto points (collocation at all N + 1
        points), Legendre-Gauss-Radau (the N Radau points including the
        segment start, state also at its end: GPOPS-II's form; ``lgr-flipped``
        includes the end instead) or Legendre-Gauss (N interior points, the
        end state by quadrature).  See :mod:`spectraltraj.ocp.mesh`.
    nodes : int or sequence of int
        Polynomial degree N of the state per segment (N >= 2), one for all
        segments or one per segment.
    segments : int
        Number of segments; states are continuous across segment boundaries,
        controls may jump there.
    free_knots : bool or sequence of bool
        Interior segment boundaries become decision variables (ordered, with a
        minimum length ``min_segment`` as a fraction of the horizon); a mask of
        ``segments - 1`` flags frees only some of them (the others stay at
        ``knots``).
    attitude : str or Representation
        Representation of the problem's attitudes (SO(3) bodies): one of
        :data:`ATTITUDES` ("quaternion", "matrix", "quaternion-metric",
        "vector[:FAMILY:M]", "geodesic", "velocity") or a
        :class:`~spectraltraj.interpolation.representation.Representation`.
    motion : str or Representation
        Representation of the problem's poses (SE(3) bodies): one of
        :data:`MOTIONS` ("quaternion+position" -- rotation plus displacement,
        the baseline --, "dualquat", "matrix" -- motion tensors --,
        "quaternion-metric", "vector[:FAMILY:M]", "geodesic", "velocity" --
        screw velocity-based).
    min_segment : float, optional
        Minimum segment length as a fraction of the horizon (free knots);
        default ``1e-3 / segments``.
    velocity_steps : int
        Integrator steps per interval for the velocity-based scheme.
    velocity_integrator : {"rk4", "gauss"}
        Integrator of the velocity-based scheme (classical RK4, or 2-stage
        Gauss-Legendre with unrolled fixed-point sweeps).
    knots : array_like, shape (segments - 1,), optional
        Interior segment boundaries as fractions of the horizon (fixed knots,
        or the initial guess of free knots); default uniform.
    path_points : int
        Path constraints are imposed at the collocation points and, with
        ``path_points = k > 0``, also at ``k`` equally spaced points inside
        every interval between neighbouring state points (``k (N_s)`` extra
        points per segment of ``N_s + 1`` state points), evaluated on the
        solution's own dense output: states through the segment's state
        interpolant, controls through the control interpolant, attitudes and
        poses through the representation's dense output
        (:meth:`~spectraltraj.interpolation.representation.Representation.dense_pose`),
        so that a constraint riding its bound on an arc is not violated between
        the nodes.  Default 0 (nodes only).  Integer in ``[0, 64]``.
    """

    kind = "lagrange"


class BirkhoffPS(_PseudoSpectral):
    """Birkhoff (integration-matrix) pseudo-spectral transcription.

    Same parameters as :class:`LagrangePS`, plus ``pure``.  Decision
    variables per segment: node states ``X``, derivative values ``V`` and
    controls; constraints ``V = h F(X, U)`` (node local) and ``X = x_a + B V``
    (linear, constant Jacobian; its last row is ``x_b = x_a + w^T V``).

    Parameters
    ----------
    pure : bool
        ``True`` (default): the textbook Birkhoff form above.  Its top
        Chebyshev/Legendre mode of ``V`` is invisible in ``X`` at LGL nodes
        (at CGL nodes its weight is ``1 / (N^2 - 1)``): with bounded controls
        entering linearly it relaxes the node-wise bounds, which helps
        under-resolved bang-bang problems (Bilimoria-Wie, CGL, 4 x 12:
        tf = 3.24326 pure, 3.24649 with ``pure=False``) but makes an exactly
        resolved optimum non-isolated and lets the discrete optimum undercut
        the true one.  Measured: rest-to-rest about a principal axis, N = 10,
        2 segments (switch on the knot), CGL: pure crawls along that direction
        to tf = 5.8553995 < 5.8554004 (analytic) and stops at
        Maximum_Iterations_Exceeded; ``pure=False`` converges in 47
        iterations to 5.8554005.  Double integrator, 2 free-knot segments,
        N = 6: pure tf = 1.986 instead of 2 (``verify()`` exposes it).
        ``False`` adds one linear equation per state and segment, "top
        coefficient of V = 0" (``V`` of degree N - 1, so ``D X = V`` and the
        discrete problem equals the Lagrange one); use it when the segments
        resolve the switches (:func:`refine_switches` does).  Without controls
        it over-determines the problem like the Lagrange form.  Jacobian
        conditioning grows mildly (LQ, LGL: 2.8 at N = 8, 4.8 at N = 32,
        against 1.6 flat for the pure form and 67 -> 967 for Lagrange).
    """

    kind = "birkhoff"
    form = "birkhoff"

    def __init__(self, *args, pure: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.pure = bool(pure)

    def arguments(self) -> dict:
        d = super().arguments()
        d["pure"] = self.pure
        return d

    def describe(self) -> dict:
        d = super().describe()
        d["pure"] = self.pure
        return d


class Trapezoidal(BirkhoffPS):
    """Trapezoidal collocation on ``intervals`` equal intervals.

    ``x_{k+1} = x_k + h_k (f_k + f_{k+1}) / 2`` with controls continuous and
    piecewise linear: exactly :class:`BirkhoffPS` on LGL N = 1 segments with
    the control shared at the interval boundaries (one NLP core for every
    method).  Second order.

    Parameters
    ----------
    intervals : int
        Number of intervals K >= 1.
    **kwargs
        ``attitude``, ``motion``, ``free_knots``, ``knots``, ``min_segment``,
        ``velocity_steps``, ``velocity_integrator``, ``path_points`` as for
        :class:`LagrangePS` (the command line offers ``--path-points`` for the
        pseudo-spectral transcriptions only).
    """

    kind = "trapezoidal"
    control_continuity = True
    _min_nodes = 1
    _degree = 1

    def __init__(self, intervals: int = 50, **kwargs):
        if isinstance(intervals, bool) or not isinstance(intervals, (int, np.integer)) or intervals < 1:
            raise ValueError(f"Expected `intervals` to be an integer >= 1, got {intervals!r}")
        for bad in ("grid", "nodes", "segments", "pure"):
            if bad in kwargs:
                raise ValueError(f"`{bad}` is fixed by {type(self).__name__}; set `intervals`")
        super().__init__(grid="lgl", nodes=self._degree, segments=int(intervals), pure=True, **kwargs)
        self.intervals = int(intervals)

    def describe(self) -> dict:
        d = super().describe()
        d["intervals"] = self.intervals
        return d

    def with_mesh(self, fractions, degrees, free=None, controls=None):
        new = super().with_mesh(fractions, [self._degree] * (len(fractions) - 1), free, controls)
        new.intervals = new.segments
        return new

    def __repr__(self) -> str:
        return f"{type(self).__name__}(intervals={self.intervals}, attitude={self.attitude!r})"


class HermiteSimpson(Trapezoidal):
    """Separated Hermite-Simpson collocation on ``intervals`` equal intervals.

    Midpoint states and controls are variables; ``x_m = (x_k + x_{k+1})/2 +
    h (f_k - f_{k+1})/8`` and ``x_{k+1} = x_k + h (f_k + 4 f_m + f_{k+1})/6``:
    exactly :class:`BirkhoffPS` on LGL N = 2 (nodes 0, 1/2, 1) with the
    control shared at interval boundaries.  Fourth order in the state.
    """

    kind = "hermite-simpson"
    _degree = 2


class MultipleShooting(_PseudoSpectral):
    """Direct multiple shooting on ``intervals`` equal intervals.

    States at the interval boundaries, one constant control per interval,
    continuity ``x_{k+1} = Phi(x_k, u_k)`` by an integrator inside the graph
    (the cost integrated with the state).  Path constraints hold at the
    interval boundaries.  Only representations that integrate as states
    ("quaternion", "quaternion+position", "dualquat").

    Parameters
    ----------
    intervals : int
        Number of intervals K >= 1.
    integrator : {"rk4", "cvodes"}
        Fixed-step classical Runge-Kutta (``steps`` per interval) or SUNDIALS
        CVODES (adaptive BDF; exact derivatives through its sensitivities).
    steps : int
        RK4 steps per interval.
    """

    kind = "multiple-shooting"
    control_continuity = False
    _min_nodes = 1

    def __init__(self, intervals: int = 50, integrator: str = "rk4", steps: int = 4, **kwargs):
        if isinstance(intervals, bool) or not isinstance(intervals, (int, np.integer)) or intervals < 1:
            raise ValueError(f"Expected `intervals` to be an integer >= 1, got {intervals!r}")
        if integrator not in ("rk4", "cvodes"):
            raise ValueError(f"unknown `integrator` {integrator!r}; valid: rk4, cvodes")
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
            raise ValueError(f"Expected `steps` to be an integer >= 1, got {steps!r}")
        for bad in ("grid", "nodes", "segments"):
            if bad in kwargs:
                raise ValueError(f"`{bad}` is fixed by MultipleShooting; set `intervals`")
        if kwargs.get("path_points"):
            raise ValueError(f"`path_points` = {kwargs['path_points']!r}: multiple shooting imposes path "
                             f"constraints at the interval boundaries only (it has no dense output "
                             f"between them in the NLP); use 0")
        super().__init__(grid="lgl", nodes=1, segments=int(intervals), **kwargs)
        self.intervals = int(intervals)
        self.integrator = integrator
        self.steps = int(steps)

    def representation(self, body):
        rep = super().representation(body)
        if rep.kind != "state":
            raise ValueError(f"MultipleShooting integrates the kinematics as states: representation "
                             f"{rep.describe()!r} is not supported (use quaternion, quaternion+position "
                             f"or dualquat)")
        return rep

    def describe(self) -> dict:
        d = super().describe()
        d.update(intervals=self.intervals, integrator=self.integrator, steps=self.steps)
        return d

    def with_mesh(self, fractions, degrees, free=None, controls=None):
        new = super().with_mesh(fractions, [1] * (len(fractions) - 1), free, controls)
        new.intervals = new.segments
        return new

    def __repr__(self) -> str:
        return (f"MultipleShooting(intervals={self.intervals}, integrator={self.integrator!r}, "
                f"steps={self.steps}, attitude={self.attitude!r})")


#: transcription classes by their CLI name
TRANSCRIPTIONS = {"lagrange": LagrangePS, "birkhoff": BirkhoffPS, "trapezoidal": Trapezoidal,
                  "hermite-simpson": HermiteSimpson, "multiple-shooting": MultipleShooting}
