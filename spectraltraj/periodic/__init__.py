"""spectraltraj.periodic: periodic solutions by Fourier collocation (harmonic balance).

* :class:`FourierCollocation` (``points=M`` or ``harmonics=H``) transcribes a periodic
  :class:`spectraltraj.ocp.Problem` (``problem.periodic = True``): known period (``tf``
  fixed) or unknown period with a phase condition (integral phase condition by default,
  a fixed component when the problem fixes initial state values), vector states and an
  attitude on SO(3) by the matrix metric (quaternion metric on T / 2T for comparison);
  :func:`solve_periodic` and :func:`find_orbit` (with a homotopy fallback) return a
  :class:`PeriodicSolution` whose ``success`` means converged *and* re-integrated closed.
* Stability: :func:`floquet_multipliers` (monodromy matrix by DOP853) and
  :func:`hill_exponents` (Hill's method on the harmonic-balance Jacobian).
* :func:`continuation`: pseudo-arclength continuation with step control, fold detection
  and stability along the :class:`Branch`; bifurcations (fold, branch point, period
  doubling, Neimark-Sacker) detected, refined and reported as :class:`BifurcationPoint` in
  ``Branch.bifurcations``, and branch switching (``switch_at=``), see :mod:`.bifurcation`.
* :func:`frequency_response` (forced problems continued in the forcing frequency: response
  curve, harmonic amplitudes, refined folds, stability, backbone) and :func:`backbone`
  (unforced, undamped nonlinear normal modes continued in amplitude), see :mod:`.response`.

``problem.orbit`` (:class:`~spectraltraj.ocp.OrbitSetup`) fields read here: ``param_values`` (fixed parameter values; other parameters
are unknowns), ``guess_state``, ``guess_attitude``, ``period_guess``, ``attitude_axis``,
``no_orbit``, ``default_points``, ``homotopy``, ``amplitude_state``, ``amplitude_parameter``
(backbones), ``conservative`` (no Neimark-Sacker test).
"""
from .collocation import FourierCollocation, PeriodicSolution, Transcription, solve_periodic
from .stability import floquet_multipliers, hill_exponents, is_stable, linearization
from .continuation import Branch, continuation, find_orbit
from .bifurcation import BIFURCATION_TYPES, BifurcationPoint
from .response import Backbone, FrequencyResponse, backbone, frequency_response, harmonic_amplitudes

__all__ = ["FourierCollocation", "PeriodicSolution", "Transcription", "solve_periodic", "find_orbit",
           "floquet_multipliers", "hill_exponents", "is_stable", "linearization", "continuation", "Branch",
           "BifurcationPoint", "BIFURCATION_TYPES", "frequency_response", "FrequencyResponse", "backbone",
           "Backbone", "harmonic_amplitudes"]
