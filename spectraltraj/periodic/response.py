"""Frequency responses and backbone curves of forced oscillators by harmonic balance.

* :func:`frequency_response`: pseudo-arclength continuation
  (:func:`~spectraltraj.periodic.continuation.continuation`) of the periodic response of a
  forced problem in its forcing frequency over a range -- the response curve (max |q| of the
  amplitude state ``problem.orbit.amplitude_state``), the harmonic amplitudes of that state,
  stability along the curve (Hill's method by default), the folds refined by the bifurcation
  layer (``branch.bifurcations`` of type ``"fold"``) and optionally the backbone curve;
  returns a :class:`FrequencyResponse` (``to_dict()`` JSON-ready, ``plot(path)``).
* :func:`backbone`: the backbone curve (nonlinear normal mode) of the unforced, undamped
  system, continued in its amplitude parameter (``problem.orbit.amplitude_parameter``; see
  :mod:`problems.nnm` for the unfolding formulation that makes it a square system); returns a
  :class:`Backbone` (frequency ``2 pi / T`` against amplitude).

The grid (``method``) is the caller's; this module never builds problems.  ``problem.orbit``
(:class:`~spectraltraj.ocp.OrbitSetup`) fields read here: ``param_values`` (the continued parameter must be fixed), ``amplitude_state``,
``default_points`` (default grid), ``amplitude_parameter`` (backbone problems).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .config import FourierCollocation
from .continuation import Branch, continuation
from .stability import multiplier_pairs

__all__ = ["FrequencyResponse", "Backbone", "frequency_response", "backbone", "harmonic_amplitudes"]


# ---------------------------------------------------------------------------- helpers
def harmonic_amplitudes(solution, index: Optional[int] = None, harmonics: Optional[int] = None) -> np.ndarray:
    """Amplitudes ``|c_k|`` of the harmonics of one state of a periodic solution.

    ``x_index(t) = a_0 + sum_k (a_k cos(k w t) + b_k sin(k w t))`` (``w = 2 pi / T``):
    ``|c_0| = |a_0|``, ``|c_k| = hypot(a_k, b_k)``, from the Fourier coefficients of the
    node values (:meth:`PeriodicSolution.coefficients`).

    Parameters
    ----------
    solution : PeriodicSolution
    index : int, optional
        State index (default ``problem.orbit.amplitude_state``).
    harmonics : int, optional
        Number K of harmonics returned (default (M - 1) // 2 of the solution's grid; a larger
        K is padded with zeros, the grid does not carry those harmonics).

    Returns
    -------
    ndarray, shape (K + 1,)
    """
    if index is None:
        index = int(solution.problem.orbit.amplitude_state)
    c = solution.coefficients()[:, index]
    Kg = (solution.points - 1) // 2
    K = Kg if harmonics is None else int(harmonics)
    out = np.zeros(K + 1)
    out[0] = abs(c[0])
    for k in range(1, min(K, Kg) + 1):
        out[k] = np.hypot(c[2 * k - 1], c[2 * k])
    return out


def _parameter_variable(problem, parameter: str):
    names = [v.name for v in problem.parameters]
    if not isinstance(parameter, str) or parameter not in names:
        raise ValueError(f"Expected `parameter` to be a problem parameter in {names}, got {parameter!r}")
    var = problem.parameters[names.index(parameter)]
    if var.size != 1:
        raise ValueError(f"Expected `parameter` to be a scalar parameter, {parameter!r} has {var.size} entries")
    if parameter not in problem.orbit.param_values:
        raise ValueError(f"Expected `parameter` to be a fixed parameter (problem.orbit.param_values); {parameter!r} is an "
                         f"unknown of the problem")
    return var


def _check_range(var, start, stop):
    lo, up = float(var.lower[0]), float(var.upper[0])
    out = []
    for name, val in (("start", start), ("stop", stop)):
        if val is None:
            raise ValueError(f"`{name}` is required")
        try:
            v = float(val)
        except (TypeError, ValueError):
            raise ValueError(f"Expected `{name}` to be a number, got {val!r}") from None
        if not np.isfinite(v):
            raise ValueError(f"Expected a finite `{name}`, got {val!r}")
        if not lo <= v <= up:
            raise ValueError(f"Expected `{name}` inside the domain of {var.name!r}, [{lo:g}, {up:g}], got {v:g}")
        out.append(v)
    if out[0] == out[1]:
        raise ValueError(f"`start` and `stop` must differ, both are {out[0]:g}")
    return out


def _check_points(points) -> int:
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)):
        raise ValueError(f"Expected `points` to be an integer >= 2, got {points!r}")
    if points < 2:
        raise ValueError(f"Expected `points` >= 2, got {points}")
    return int(points)


def _default_method(problem) -> FourierCollocation:
    return FourierCollocation(points=int(problem.orbit.default_points))


def _first_guess(problem, parameter, start, method, guess, steps=4):
    """The orbit at ``start``: ``guess`` if given; else, when the problem's guess belongs to
    another value of ``parameter``, the orbit there continued to ``start``."""
    if guess is not None:
        return guess, None
    value = float(problem.orbit.param_values[parameter])
    if value == start:
        return None, None
    br = continuation(problem, parameter, value, start, method=method, steps=steps, stability=None, detect=False)
    if not br.success or not br.points:
        return None, f"continuation of the problem's orbit from {parameter} = {value:g} to {start:g} failed: " \
                     f"{br.reason}"
    return br.points[-1], None


# ---------------------------------------------------------------------------- backbone
@dataclass
class Backbone:
    """A backbone curve: free periodic oscillations of a conservative system against amplitude.

    Attributes
    ----------
    parameter : str
        The amplitude parameter continued (e.g. ``"A"``: ``q(0) = A``).
    values : ndarray, shape (n,)
        Its values along the curve.
    frequency : ndarray, shape (n,)
        Angular frequency ``2 pi / T``.
    amplitude : ndarray, shape (n,)
        max |x_k| (``k = problem.orbit.amplitude_state``) over the period.
    period : ndarray, shape (n,)
    branch : Branch
    success : bool
    reason : str or None
    """

    parameter: str
    values: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray
    period: np.ndarray
    branch: Optional[Branch]
    success: bool
    reason: Optional[str]

    def frequency_at(self, amplitude) -> np.ndarray:
        """Backbone frequency at the given amplitude(s) (cubic interpolation in amplitude,
        which must be monotonic along the curve); NaN outside the computed range."""
        from scipy.interpolate import CubicSpline
        a, w = self.amplitude, self.frequency
        if a.size < 2:
            raise ValueError("the backbone has fewer than 2 points")
        order = np.argsort(a)
        a, w = a[order], w[order]
        if np.any(np.diff(a) <= 0):
            raise ValueError("the backbone amplitude is not strictly monotonic: cannot interpolate")
        x = np.asarray(amplitude, float)
        out = np.where((x >= a[0]) & (x <= a[-1]), CubicSpline(a, w)(np.clip(x, a[0], a[-1])), np.nan)
        return float(out) if out.ndim == 0 else out

    def to_dict(self) -> list:
        """JSON-ready records ``[{parameter, value, frequency, amplitude, period}]``."""
        return [{"parameter": self.parameter, "value": float(v), "frequency": float(w), "amplitude": float(a),
                 "period": float(T)} for v, w, a, T in zip(self.values, self.frequency, self.amplitude, self.period)]


def backbone(problem, start: float, stop: float, parameter: Optional[str] = None, points: int = 40,
             method: Optional[FourierCollocation] = None, guess=None, **options) -> Backbone:
    """Backbone curve of an unforced, undamped (conservative, autonomous) problem.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
        Periodic problem whose amplitude is a fixed parameter (e.g.
        :func:`problems.nnm.duffing_backbone`: ``q(0) = A``, ``v(0) = 0``, unfolding
        parameter, unknown period).
    start, stop : float
        Range of the amplitude parameter.
    parameter : str, optional
        Default ``problem.orbit.amplitude_parameter``.
    points : int
        Continuation steps: initial step ``|stop - start| / points`` (see
        :func:`~spectraltraj.periodic.continuation.continuation`, ``steps``).
    method : FourierCollocation, optional
        Default ``FourierCollocation(points=problem.orbit.default_points)``.
    guess : PeriodicSolution, optional
        Orbit at ``start``; default: the problem's guess (continued from the problem's
        amplitude to ``start`` when they differ).
    **options
        Passed to :func:`~spectraltraj.periodic.continuation.continuation` (``ds_max``,
        ``refine``, ...).  By default ``stability=None`` (the multipliers of a conservative
        orbit sit on the unit circle) and ``detect=False``.

    Returns
    -------
    Backbone
    """
    if parameter is None:
        parameter = problem.orbit.amplitude_parameter
        if parameter is None:
            raise ValueError("Expected `parameter` (the problem has no orbit.amplitude_parameter)")
    var = _parameter_variable(problem, parameter)
    start, stop = _check_range(var, start, stop)
    points = _check_points(points)
    method = method or _default_method(problem)
    g, why = _first_guess(problem, parameter, start, method, guess)
    if why is not None:
        return Backbone(parameter, *(np.zeros(0) for _ in range(4)), None, False, why)
    options.setdefault("stability", None)
    options.setdefault("detect", False)
    br = continuation(problem, parameter, start, stop, method=method, guess=g, steps=points, **options)
    pts = [p for p in br.points if p.success]
    T = np.array([p.period for p in pts])
    return Backbone(parameter, np.array([p.extra["parameter_value"] for p in pts]), 2 * np.pi / T,
                    np.array([p.amplitude() for p in pts]), T, br, bool(br.success), br.reason)


_compute_backbone = backbone  # frequency_response's argument `backbone` shadows the name


# ---------------------------------------------------------------------------- frequency response
@dataclass
class FrequencyResponse:
    """The periodic response of a forced problem along a range of one parameter.

    Attributes
    ----------
    parameter : str
    values : ndarray, shape (n,)
        Parameter value of every curve point, in curve (arclength) order.
    amplitude : ndarray, shape (n,)
        max |x_k| over the period, ``k = problem.orbit.amplitude_state``.
    harmonics : ndarray, shape (n, K + 1)
        Harmonic amplitudes ``|c_0| ... |c_K|`` of that state (:func:`harmonic_amplitudes`;
        K of the coarsest grid along the curve).
    stable : ndarray of bool, shape (n,)
    period : ndarray, shape (n,)
    folds : list of BifurcationPoint
        Refined folds (``branch.bifurcations`` of type ``"fold"``), in curve order.
    branch : Branch
    backbone : Backbone or None
    success : bool
        The curve reached ``stop`` (and the backbone, if requested, its range).
    reason : str or None
    """

    parameter: str
    values: np.ndarray
    amplitude: np.ndarray
    harmonics: np.ndarray
    stable: np.ndarray
    period: np.ndarray
    folds: list
    branch: Optional[Branch]
    backbone: Optional[Backbone]
    success: bool
    reason: Optional[str]
    bifurcations: list = field(default_factory=list)

    @property
    def peak(self) -> tuple:
        """(parameter value, amplitude) of the curve point of largest amplitude."""
        if not self.amplitude.size:
            raise ValueError("empty frequency response")
        i = int(np.argmax(self.amplitude))
        return float(self.values[i]), float(self.amplitude[i])

    def to_dict(self) -> dict:
        """JSON-ready record: ``parameter``, ``success``, ``reason``, ``problem`` (name),
        ``amplitude_state``, ``grid_points`` (M of the first point), ``harmonics`` (K), ``points`` =
        ``[{parameter, amplitude, harmonics, stable, period, multipliers}]``, ``folds`` and
        ``bifurcations`` = ``[{type, parameter, value, period, amplitude, multipliers, ...}]``
        (``BifurcationPoint.to_dict()``), ``backbone`` = ``[{parameter, value, frequency,
        amplitude, period}]`` or None."""
        pts = [p for p in self.branch.points if p.success] if self.branch is not None else []
        records = []
        for i in range(self.values.size):
            fl = pts[i].floquet if i < len(pts) else None
            records.append({"parameter": float(self.values[i]), "amplitude": float(self.amplitude[i]),
                            "harmonics": self.harmonics[i].tolist(), "stable": bool(self.stable[i]),
                            "period": float(self.period[i]),
                            "multipliers": None if fl is None else multiplier_pairs(fl)})
        first = pts[0] if pts else None
        return {"parameter": self.parameter, "success": bool(self.success), "reason": self.reason,
                "problem": None if first is None else first.problem.name,
                "amplitude_state": None if first is None else int(first.problem.orbit.amplitude_state),
                "grid_points": None if first is None else int(first.points),
                "harmonics": int(self.harmonics.shape[1] - 1), "points": records, "folds": [b.to_dict() for b in self.folds],
                "bifurcations": [b.to_dict() for b in self.bifurcations],
                "backbone": None if self.backbone is None else self.backbone.to_dict(),
                "backbone_success": None if self.backbone is None else bool(self.backbone.success)}

    def plot(self, path=None, ax=None):
        """One figure: the response curve (stable solid, unstable dashed), the refined folds
        (``x``), other detected bifurcations (open markers) and the backbone curve (frequency against amplitude).  Returns the axes; saves
        to ``path`` (if given) when the figure is its own."""
        import matplotlib.pyplot as plt
        own = ax is None
        if own:
            fig, ax = plt.subplots(figsize=(7, 4.5))
        lam, amp, st = self.values, self.amplitude, self.stable
        seen = set()
        i = 0
        while i < lam.size:
            j = i
            while j + 1 < lam.size and st[j + 1] == st[i]:
                j += 1
            sl = slice(i, min(j + 2, lam.size))
            s = bool(st[i])
            lab = None if s in seen else ("stable" if s else "unstable")
            seen.add(s)
            ax.plot(lam[sl], amp[sl], "-" if s else "--", color="C0" if s else "C3", label=lab)
            i = j + 1
        if self.folds:
            ax.plot([b.value for b in self.folds], [b.amplitude for b in self.folds], "kx", ms=9, mew=2,
                    label="fold (refined)")
        others = {}
        for bp in self.bifurcations:
            if bp.type != "fold":
                others.setdefault(bp.type, []).append(bp)
        for n, (kind, bps) in enumerate(sorted(others.items())):
            ax.plot([bp.value for bp in bps], [bp.amplitude for bp in bps], "os^v"[n % 4], mfc="none", color="k",
                    label=kind)
        bb = self.backbone
        if bb is not None and bb.frequency.size:
            w, a = bb.frequency, bb.amplitude
            try:  # a smooth curve through the computed points (amplitude monotonic along it)
                a = np.linspace(a.min(), a.max(), 400)
                w = bb.frequency_at(a)
            except ValueError:
                w, a = bb.frequency, bb.amplitude
            ax.plot(w, a, "-", color="0.4", lw=1.0, label="backbone")
        k = 0
        if self.branch is not None and self.branch.points:
            k = int(self.branch.points[0].problem.orbit.amplitude_state)
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(f"amplitude max |x{k + 1}|")
        ax.grid(True, alpha=0.3)
        ax.legend()
        if own:
            fig.tight_layout()
            if path is not None:
                fig.savefig(path, dpi=130)
                plt.close(fig)
        return ax


def frequency_response(problem, parameter: str = "Omega", start: Optional[float] = None,
                       stop: Optional[float] = None, points: int = 200, method: Optional[FourierCollocation] = None,
                       guess=None, backbone=None, stability: str = "hill", detect=True,
                       backbone_points: Optional[int] = None, **options) -> FrequencyResponse:
    """Frequency response of a forced problem by harmonic-balance continuation.

    Parameters
    ----------
    problem : spectraltraj.ocp.Problem
        Forced periodic problem (e.g. :func:`problems.periodic.duffing`) with ``parameter``
        a fixed problem parameter.
    parameter : str
        The forcing frequency (or any scalar fixed parameter).
    start, stop : float
        Range, inside the parameter's bounds (its domain).
    points : int
        Continuation steps (>= 2): initial step ``|stop - start| / points`` in the scaled
        arclength of :func:`~spectraltraj.periodic.continuation.continuation`, at most 4x that
        (``ds_max``); the curve gets more points where it is long (resonance, folds).
    method : FourierCollocation, optional
        Default ``FourierCollocation(points=problem.orbit.default_points)``.
    guess : PeriodicSolution, optional
        Orbit at ``start``; default: the problem's guess (continued from the problem's own
        parameter value to ``start`` when they differ).
    backbone : Backbone or Problem or None
        A computed :class:`Backbone`, or the backbone problem (see :mod:`problems.nnm`), whose
        backbone is computed on the same grid (``method``) from its amplitude (at most a
        quarter of the largest response amplitude) up to 1.1x the largest response amplitude.
    stability : {"hill", "floquet"}
    detect : bool or iterable of str
        Bifurcation detection of :func:`~spectraltraj.periodic.continuation.continuation`
        (folds need ``True`` or a set containing ``"fold"``).
    backbone_points : int, optional
        Continuation steps of the backbone (default ``max(10, points // 4)``).
    **options
        Passed to :func:`~spectraltraj.periodic.continuation.continuation` (``ds_max``,
        ``max_points``, ``refine``, ...).

    Returns
    -------
    FrequencyResponse
    """
    var = _parameter_variable(problem, parameter)
    start, stop = _check_range(var, start, stop)
    points = _check_points(points)
    if stability not in ("hill", "floquet"):
        raise ValueError(f"Expected `stability` in ('hill', 'floquet'), got {stability!r}")
    bvar = None
    if backbone is not None and not isinstance(backbone, Backbone):
        if not hasattr(backbone, "parameters"):
            raise ValueError(f"Expected `backbone` to be a Backbone, a backbone Problem or None, got {backbone!r}")
        name = backbone.orbit.amplitude_parameter
        try:
            bvar = _parameter_variable(backbone, name)
        except ValueError as exc:
            raise ValueError(f"Expected `backbone` with orbit.amplitude_parameter naming a fixed scalar "
                             f"parameter, got {name!r} ({exc})") from None
    method = method or _default_method(problem)
    g, why = _first_guess(problem, parameter, start, method, guess)
    empty = np.zeros(0)
    if why is not None:
        return FrequencyResponse(parameter, empty, empty, np.zeros((0, 1)), np.zeros(0, bool), empty, [], None,
                                 None, False, why)
    br = continuation(problem, parameter, start, stop, method=method, guess=g, steps=points, stability=stability,
                      detect=detect, **options)
    pts = [p for p in br.points if p.success]
    K = min(((p.points - 1) // 2 for p in pts), default=0)
    values = np.array([p.extra["parameter_value"] for p in pts])
    amp = np.array([p.amplitude() for p in pts])
    harm = np.array([harmonic_amplitudes(p, harmonics=K) for p in pts]).reshape(len(pts), K + 1)
    stable = np.array([bool(p.extra.get("stable")) for p in pts], bool)
    period = np.array([p.period for p in pts])
    bifs = list(br.bifurcations)
    folds = [b for b in bifs if b.type == "fold"]
    success, reason = bool(br.success), br.reason
    bb = None
    if backbone is not None:
        if isinstance(backbone, Backbone):
            bb = backbone
        elif amp.size:
            a0 = float(backbone.orbit.param_values[bvar.name])
            top = min(1.1 * amp.max(), float(bvar.upper[0]))  # inside its domain (e.g. below a separatrix)
            bb = _compute_backbone(backbone, min(a0, 0.25 * amp.max()), top, method=method,
                                   points=backbone_points or max(10, points // 4))
        if bb is not None and not bb.success:
            success = False
            reason = f"backbone: {bb.reason}" if reason is None else f"{reason}; backbone: {bb.reason}"
    return FrequencyResponse(parameter, values, amp, harm, stable, period, folds, br, bb, success, reason, bifs)
