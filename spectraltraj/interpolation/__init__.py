"""spectraltraj.interpolation: interpolation and averaging of rotation and motion (paper §3-6).

* :func:`interpolate` ``(basis, nodes, scheme="matrix", angular_velocity=None, positions=None,
  velocities=None, ...)`` → :class:`Interpolant` (``f(eta)``, ``f.angular_velocity``,
  ``f.position``, ``f.velocity``), schemes ``"matrix"``, ``"quaternion"``, ``"vector"``,
  ``"geodesic"``, ``"velocity"``;
* :func:`average` ``(rotations, weights=None, metric="matrix", positions=None)``;
* :func:`grid_velocity`: closed-form grid-point velocities (eqs. 42, 48, 57, 64);
* :class:`InterpolationError`: a scheme used outside its domain.

Rotations are raw arrays, motions dual numbers (:class:`spectraltraj.kinematics.Dual`); every
scheme is one code path for both (principle of transference).  Multivariable interpolation
(eq. 100): pass a :class:`spectraltraj.basis.TensorProduct` as the basis.  Symbolic grid formulas for the
transcriptions are the representation objects of :mod:`spectraltraj.interpolation.representation`.
"""
from ._common import InterpolationError
from .interpolant import (METRICS, SCHEMES, Evaluation, Interpolant, average, grid_velocity,
                          interpolate)
from .velocity import gauss_legendre_tableau

__all__ = ["interpolate", "Interpolant", "Evaluation", "average", "grid_velocity",
           "InterpolationError", "SCHEMES", "METRICS",
           "gauss_legendre_tableau"]
