"""Fourier collocation (harmonic balance) of periodic problems.

A periodic :class:`spectraltraj.ocp.Problem` (``problem.periodic = True``) is
transcribed on M equispaced points of one period ``t_j = T j / M``.  With the
Fourier differentiation matrix ``D^ = Fourier(M, period=2 pi).D`` and
``c = T / (2 pi)`` the equations are

* vector states, differentiation form: ``D^ X - c F(X, p, t) = 0``;
* Birkhoff form: ``X - xbar - c B^ F = 0`` and ``mean(F) = 0`` (``B^`` the periodic
  integration operator, ``xbar`` an extra unknown);
* attitude: through the grid :class:`~spectraltraj.interpolation.representation.Representation`
  of the method's ``attitude`` (:data:`ATTITUDE_SCHEMES`): node data ``a_j``, per node
  ``rep.node_constraints(a_j) = 0`` and ``rep.grid_velocity(A, D^)_j + c nu R(a_j)^T a - c
  omega_j = 0`` (the grid velocity with the Fourier ``D^``), the problem sees
  ``rep.rotation(a_j)``;
* attitude, matrix metric: node rotations ``R_j``, 6 orthonormality conditions and
  ``sum_k D^_jk axial(R_j^T R_k) + c nu R_j^T a - c omega_j = 0`` (paper eq. 42);
  ``nu`` and ``a`` are used only when ``problem.orbit.attitude_axis`` (the guess of the
  unit vector ``a``) is given: the attitude is then ``R(t) = exp(nu t skew(a)) Q(t)`` with
  periodic ``Q``, ``nu`` and ``a`` (with ``|a| = 1``) unknowns (torque-free body, whose
  attitude precesses about the momentum direction ``a``);
* attitude, quaternion metric (comparison only): unit quaternions per node with
  ``2 sum_k D^_jk vect(q_j^c q_k) - c omega_j = 0`` (paper eq. 48), on one period
  (``attitude="quaternion"``) or on a double period (``attitude="quaternion2T"``, the M
  points then cover 2T and every state is collocated on 2T);
* the problem's events with ``x0 = xf = X_0``, fixed initial states ``X_0 = x_initial``,
  a fixed initial attitude as ``axial(R_init^T R_0) = 0``;
* the **phase condition** of autonomous problems (f and omega independent of t) that fix
  no initial state: the integral phase condition ``sum_j <X_j, (D^ X_ref)_j> / M = 0``
  (Doedel; ``X_ref`` the guess, in continuation the previous point), which is
  invariant to the scaling of the states and needs no knowledge of the orbit's
  geometry.  A fixed-component condition is obtained with ``problem.boundary(state,
  initial=[nan, value, ...])``, which replaces it.

Unknowns: node states, node attitudes, the period (if ``tf`` is free), problem
parameters not listed in ``problem.orbit.param_values`` (e.g. an unfolding
parameter), ``nu``.  Square systems are solved by Newton's method with a
backtracking line search, over/under-determined ones by Gauss-Newton (least
squares), or with IPOPT through ``casadi.nlpsol`` (``solver="ipopt"``; then the
problem's Lagrange/Mayer cost is minimised, for periodic optimal control).

The Newton Jacobian is assembled numerically (``J = kron(D^, I) - c blockdiag(df/dx)`` plus
the period, parameter and attitude columns, ``df/dR dR/da`` from the representation's
``rotation``, see :meth:`Transcription.jacobians`) rather than
by CasADi on the whole collocation graph, and built functions are cached per problem and grid.

A solution is reported as an orbit (``success=True``) only if the residual is below
``tol`` and the orbit re-integrated with DOP853 closes (``defect <= verify_tol``, see
:meth:`PeriodicSolution.verify`).

Modules: :mod:`.config` (:class:`FourierCollocation`, attitude schemes), :mod:`.linalg`
(Fourier operators, LU solves), :mod:`.cache` (node functions, build cache),
:mod:`.transcription` (equations, numeric Jacobian, guesses), :mod:`.newton` (Newton /
IPOPT), :mod:`.solution` (:class:`PeriodicSolution`); this module re-exports them.
"""
from __future__ import annotations

from .cache import _BUILD_CACHE, _NODE_CACHE, _node_function, _pose_function, clear_cache  # noqa: F401
from .config import (ATTITUDE_SCHEMES, MAX_POINTS, AttitudeScheme, FourierCollocation,  # noqa: F401
                     attitude_representation, solve_periodic)
from .linalg import _fourier_B, _fourier_D, sparse_solve, to_csc  # noqa: F401
from .newton import _DENSE_MAX, NewtonSolver  # noqa: F401
from .solution import PeriodicSolution
from .transcription import Transcription

__all__ = ["FourierCollocation", "PeriodicSolution", "Transcription", "solve_periodic", "clear_cache",
           "AttitudeScheme", "ATTITUDE_SCHEMES", "MAX_POINTS", "sparse_solve", "to_csc"]
