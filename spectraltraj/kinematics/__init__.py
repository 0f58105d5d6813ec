"""spectraltraj.kinematics: rotation and motion kinematics for numpy and CasADi.

One code path for both backends: numeric calls broadcast over leading axes (vectors
``(..., 3)``, quaternions ``(..., 4)`` scalar first, matrices ``(..., 3, 3)``); CasADi SX/MX/DM
calls take one element (column vectors) and return CasADi expressions (lift over nodes with
``casadi.Function.map``).  :class:`Dual` arguments turn each rotation operation into the
corresponding motion operation (principle of transference).

Modules: :mod:`.dual` (dual numbers), :mod:`.rotation` (skew/axial, quaternions, exp/log),
:mod:`.params` (parameter vectors, tangent tensors), :mod:`.motion` (motion tensors, dual
quaternions, velocities), :mod:`.closest` (polar / Davenport projection), :mod:`.convert`
(scipy, Euler, axis-angle, homogeneous, sign continuity).
"""
from .dual import Dual
from .rotation import (SMALL_ANGLE2, axial, exp_so3, log_so3, matrix_to_quat, quat_A, quat_B,
                       quat_conj, quat_identity, quat_mul, quat_to_matrix, skew)
from .params import (FAMILIES, generating_function, matrix_to_param, param_rate, param_to_matrix,
                     relative_param_rate, tangent_tensor, tangent_tensor_inv, valid_angle)
from .closest import closest_rotation, davenport_K, davenport_quat, polar_decomposition
from .convert import (axis_angle_to_matrix, euler_to_matrix, homogeneous_to_motion,
                      matrix_to_axis_angle, matrix_to_euler, motion_to_homogeneous,
                      quat_from_scipy, quat_sign_continuous, quat_to_scipy)
from .motion import (dualquat_from_pose, dualquat_to_motion, exp_motion, log_motion,
                     motion_parts, motion_tensor, motion_to_dualquat, pose_from_dualquat,
                     quat_rate, quat_velocity, relative_motion, screw_parameters, velocity,
                     virtual_motion)
from ._validate import ORTHO_TOL, UNIT_TOL

__all__ = [
    "Dual", "skew", "axial", "quat_mul", "quat_conj", "quat_identity", "quat_to_matrix",
    "matrix_to_quat", "quat_A", "quat_B", "exp_so3", "log_so3", "param_to_matrix",
    "matrix_to_param", "tangent_tensor", "tangent_tensor_inv", "generating_function",
    "valid_angle", "param_rate", "relative_param_rate", "FAMILIES", "quat_from_scipy",
    "quat_to_scipy", "euler_to_matrix", "matrix_to_euler", "axis_angle_to_matrix",
    "matrix_to_axis_angle", "motion_to_homogeneous", "homogeneous_to_motion",
    "quat_sign_continuous", "motion_tensor", "motion_parts", "relative_motion", "exp_motion",
    "log_motion", "screw_parameters", "dualquat_from_pose", "pose_from_dualquat",
    "motion_to_dualquat", "dualquat_to_motion", "velocity", "virtual_motion", "quat_velocity",
    "quat_rate", "closest_rotation", "davenport_K", "davenport_quat", "polar_decomposition",
    "ORTHO_TOL", "UNIT_TOL", "SMALL_ANGLE2",
]
