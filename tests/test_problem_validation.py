"""`spectraltraj.ocp.Problem` validation: every bad declaration raises ValueError at once, naming the argument.

Messages are asserted in full (a case found unvalidated is added here as an ``xfail(strict=True)`` with the
reason, and its marker dropped once the validation exists).
"""
import re

import casadi as ca
import numpy as np
import pytest

from spectraltraj.ocp import LagrangePS, Problem, solve

ZERO3 = ca.SX.zeros(3)


def exact(message):
    """``pytest.raises(match=...)`` pattern for exactly ``message``."""
    return "^" + re.escape(message) + "$"


def _pxu():
    p = Problem("t")
    x = p.state("x", 2)
    u = p.control("u", 1, lower=-1, upper=1)
    return p, x, u


# ----------------------------------------------------------------------------- names
@pytest.mark.parametrize("declare", [
    lambda p: (p.state("x"), p.state("x")),
    lambda p: (p.state("x"), p.control("x")),
    lambda p: (p.control("x"), p.parameter("x")),
    lambda p: (p.parameter("x"), p.state("x")),
    lambda p: (p.state("x"), p.attitude("x", ZERO3)),
    lambda p: (p.attitude("x", ZERO3), p.state("x")),
    lambda p: (p.attitude("x", ZERO3), p.pose("x", ZERO3, ZERO3)),
], ids=["state-state", "state-control", "control-parameter", "parameter-state", "state-attitude",
        "attitude-state", "attitude-pose"])
def test_duplicate_names(declare):
    with pytest.raises(ValueError, match=exact("`name` 'x' is already used")):
        declare(Problem())


@pytest.mark.parametrize("name", ["", 3, None])
def test_name_must_be_a_non_empty_string(name):
    with pytest.raises(ValueError, match=exact(f"`name` must be a non-empty string, got {name!r}")):
        Problem().state(name)
    with pytest.raises(ValueError, match=exact(f"`name` must be a non-empty string, got {name!r}")):
        Problem().attitude(name, ZERO3)


@pytest.mark.parametrize("n, message", [
    (0, "Expected `n` >= 1 for 'x', got 0"),
    (-2, "Expected `n` >= 1 for 'x', got -2"),
    (1.5, "Expected `n` to be an integer for 'x', got 1.5"),
    (True, "Expected `n` to be an integer for 'x', got True"),
])
def test_block_size(n, message):
    with pytest.raises(ValueError, match=exact(message)):
        Problem().state("x", n)


# ----------------------------------------------------------------------------- bounds
@pytest.mark.parametrize("kind", ["state", "control", "parameter"])
def test_lower_above_upper(kind):
    with pytest.raises(ValueError, match=exact("`lower` > `upper` for 'x': [0.0, 1.0] > [1.0, 0.0]")):
        getattr(Problem(), kind)("x", 2, lower=[0, 1], upper=[1, 0])


@pytest.mark.parametrize("kw, message", [
    (dict(lower=[0, 0, 0]), "Expected `lower` to have 2 entries, got 3"),
    (dict(upper=[1]), None),   # a scalar bound broadcasts: accepted
    (dict(upper=[1, 2, 3]), "Expected `upper` to have 2 entries, got 3"),
    (dict(guess=[0, 0, 0]), "Expected `guess` to have 2 entries, got 3"),
    (dict(lower=np.nan), "`lower` contains NaN: [nan, nan]"),
    (dict(upper=[1, np.nan]), "`upper` contains NaN: [1.0, nan]"),
])
def test_bound_shapes_and_nan(kw, message):
    if message is None:
        Problem().state("x", 2, **kw)
        return
    with pytest.raises(ValueError, match=exact(message)):
        Problem().state("x", 2, **kw)


def test_path_constraint_bound_shape_and_nan():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=exact("Expected `lower` to have 2 entries, got 3")):
        p.path_constraint(x, lower=[0, 0, 0])
    with pytest.raises(ValueError, match=exact("`upper` contains NaN: [nan]")):
        p.path_constraint(x[0], upper=np.nan)


def test_path_constraint_lower_above_upper():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=r"`lower` > `upper`"):
        p.path_constraint(x[0], lower=1.0, upper=0.0)


def test_event_constraint_lower_above_upper():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=r"`lower` > `upper`"):
        p.event_constraint(p.final(x)[0], lower=1.0, upper=0.0)


def test_guess_outside_bounds():
    with pytest.raises(ValueError, match=re.escape("`guess` of 'x' lies outside [lower, upper] at entries [0]: "
                                                   "[5.0] not in [[0.0], [1.0]]")):
        Problem().state("x", lower=0.0, upper=1.0, guess=5.0)


# ----------------------------------------------------------------------------- dynamics and boundary values
def test_missing_dynamics():
    p = Problem("two-states")
    x, v = p.state("x"), p.state("v")
    p.dynamics(x, v)
    msg = exact("no dynamics given for states ['v']")
    with pytest.raises(ValueError, match=msg):
        p.validate()
    with pytest.raises(ValueError, match=msg):
        p.functions()
    with pytest.raises(ValueError, match=msg):   # before any NLP is built
        solve(p, LagrangePS(nodes=5))
    with pytest.raises(ValueError, match=exact("the problem has no states")):
        Problem().validate()


def test_dynamics_shape_and_state():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=exact("Expected `rhs` for state 'x' to have shape (2, 1), got (3, 1)")):
        p.dynamics(x, ca.vertcat(u, u, u))
    with pytest.raises(ValueError, match=exact("`state` u is not a declared state")):
        p.dynamics(u, u)
    with pytest.raises(ValueError, match=exact("`state` y is not a declared state")):
        p.dynamics("y", u)
    p.dynamics(x, ca.horzcat(u, u))   # a row vector is transposed: accepted


def test_dynamics_given_twice():
    p, x, u = _pxu()
    p.dynamics(x, ca.vertcat(u, u))
    with pytest.raises(ValueError, match=re.escape("the dynamics of state 'x' are already given (a second `rhs` "
                                                   "would silently replace the first)")):
        p.dynamics(x, ca.vertcat(u, -u))


def test_dynamics_in_undeclared_symbols():
    p, x, u = _pxu()
    y = ca.SX.sym("y")
    with pytest.raises(ValueError, match=re.escape("`rhs` of the dynamics uses symbols the problem did not declare: "
                                                   "[y]; declare them with state(), control() or parameter()")):
        p.dynamics(x, ca.vertcat(y, u))
        p.functions()


def test_boundary_values_shape():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=exact("Expected `initial` to have 2 entries, got 3")):
        p.boundary(x, initial=[0, 0, 0])
    with pytest.raises(ValueError, match=exact("Expected `final` to have 2 entries, got 4")):
        p.boundary(x, final=[0, 0, 0, 0])
    with pytest.raises(ValueError, match=exact("`state` u is not a declared state")):
        p.boundary(u, initial=0.0)


def test_boundary_value_outside_bounds():
    p = Problem()
    p.state("x", lower=0.0, upper=1.0)
    with pytest.raises(ValueError, match=re.escape("`initial` value of 'x' lies outside [lower, upper] at entries "
                                                   "[0]: [5.0] not in [[0.0], [1.0]]")):
        p.boundary("x", initial=5.0)
    p.boundary("x", initial=[np.nan], final=1.0)  # free entries (NaN) and values on the bounds are fine


def test_undeclared_symbol_in_a_path_constraint():
    p, x, u = _pxu()
    p.dynamics(x, ca.vertcat(u, u))
    z = ca.SX.sym("z")
    p.path_constraint(x[0] + z, upper=1.0)
    with pytest.raises(ValueError, match=re.escape("`expr` of a path constraint uses symbols the problem did not "
                                                   "declare: [z]")):
        p.functions()


def test_non_scalar_cost():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=r"`expr`"):
        p.minimize_mayer(p.final(x))
    with pytest.raises(ValueError, match=r"`expr`"):
        p.minimize_lagrange(x)


# ----------------------------------------------------------------------------- attitudes and poses
@pytest.mark.parametrize("which", ["initial", "final"])
@pytest.mark.parametrize("R, message", [
    (np.eye(2), "Expected `{w}` attitude to have shape (3, 3), got (2, 2)"),
    (2 * np.eye(3), "`{w}` attitude is not orthogonal: ||R^T R - I|| = 5.2e+00 > 1e-09"),
    (np.diag([1.0, 1.0, -1.0]), "`{w}` attitude has det(R) = -1.000 < 0 (a reflection)"),
    (np.full((3, 3), np.nan), "`{w}` attitude is not orthogonal: ||R^T R - I|| = nan > 1e-09"),
    (np.eye(3) + 1e-6, "`{w}` attitude is not orthogonal: ||R^T R - I|| = 6.0e-06 > 1e-09"),
], ids=["shape", "scaled", "reflection", "nan", "perturbed"])
def test_boundary_attitude_must_be_a_rotation(which, R, message):
    msg = exact(message.format(w=which))
    with pytest.raises(ValueError, match=msg):
        Problem().attitude("R", ZERO3, **{which: R})
    with pytest.raises(ValueError, match=msg):
        Problem().pose("B", ZERO3, ZERO3, **{which: (R, None)})
    p = Problem()
    p.attitude("R", ZERO3)
    with pytest.raises(ValueError, match=msg):
        p.set_attitude_boundary(**{which: R})
    assert p.body("R").initial is None and p.body("R").final is None   # nothing set on an error


def test_attitude_and_pose_arguments():
    with pytest.raises(ValueError, match=exact("Expected `omega` to have shape (3, 1), got (2, 1)")):
        Problem().attitude("R", ca.SX.zeros(2))
    with pytest.raises(ValueError, match=exact("Expected `velocity` to have shape (3, 1), got (4, 1)")):
        Problem().pose("B", ZERO3, ca.SX.zeros(4))
    with pytest.raises(ValueError, match=exact("Expected `frame_rate` to be 3 finite numbers, got [0, 1]")):
        Problem().attitude("R", ZERO3, frame_rate=[0, 1])
    with pytest.raises(ValueError, match=exact("Expected `initial` to be a tuple (R, r), got ndarray")):
        Problem().pose("B", ZERO3, ZERO3, initial=np.eye(3))
    with pytest.raises(ValueError, match=exact("Expected the `final` position to be 3 finite numbers, got [0, 0]")):
        Problem().pose("B", ZERO3, ZERO3, final=(np.eye(3), [0, 0]))
    with pytest.raises(ValueError, match=exact("no attitude declared; call `attitude()` first")):
        Problem().set_attitude_boundary(initial=np.eye(3))
    p = Problem()
    p.attitude("R", ZERO3)
    with pytest.raises(ValueError, match=exact("body 'R' is an attitude, not a pose; use `set_attitude_boundary`")):
        p.set_pose_boundary("R", final=(np.eye(3), None))
    with pytest.raises(ValueError, match=exact("unknown body 'q'; valid: ['R']")):
        p.body("q")


# ----------------------------------------------------------------------------- time and lookups
@pytest.mark.parametrize("kw, message", [
    (dict(t0=1.0, tf=0.5), "`tf` must be finite and > t0 = 1.0, got 0.5"),
    (dict(tf=0.0), "`tf` must be finite and > t0 = 0.0, got 0.0"),
    (dict(tf=np.inf), "`tf` must be finite and > t0 = 0.0, got inf"),
    (dict(tf_bounds=(2.0, 1.0)), "`tf_bounds` must be increasing, got (2.0, 1.0)"),
])
def test_time(kw, message):
    with pytest.raises(ValueError, match=exact(message)):
        Problem().set_time(**kw)


@pytest.mark.parametrize("kw", [
    pytest.param(dict(t0=np.nan, tf=1.0), id="t0-nan"),
    pytest.param(dict(t0=np.inf), id="t0-inf"),
])
def test_t0_must_be_finite(kw):
    with pytest.raises(ValueError, match=r"`t0`"):
        Problem().set_time(**kw)


def test_tf_bounds_before_t0():
    with pytest.raises(ValueError, match=r"`tf_bounds`"):
        Problem().set_time(t0=5.0, tf_bounds=(0.0, 10.0))


def test_tf_guess_outside_tf_bounds():
    with pytest.raises(ValueError, match=r"`tf_guess`"):
        Problem().set_time(tf_bounds=(1.0, 2.0), tf_guess=5.0)


def test_unknown_blocks():
    p, x, u = _pxu()
    with pytest.raises(ValueError, match=exact("unknown state 'q'; valid: ['x']")):
        p.state_slice("q")
    with pytest.raises(ValueError, match=exact("unknown control 'q'; valid: ['u']")):
        p.control_slice("q")


# ----------------------------------------------------------------------------- typed records
def test_records_reject_unknown_fields_and_run_their_example():
    import doctest

    import spectraltraj.ocp.records as mod
    from spectraltraj.ocp import OrbitSetup, Reference

    assert doctest.testmod(mod, raise_on_error=False).failed == 0
    with pytest.raises(ValueError, match=r"^Expected the fields of `Reference` \(one of .*\), got 'tf_ref'$"):
        Reference().update(tf_ref=1.0)
    orbit = OrbitSetup()
    orbit.update(period_guess=2.0, param_values={"mu": 1.0})
    assert (orbit.period_guess, orbit.param_values, OrbitSetup().param_values) == (2.0, {"mu": 1.0}, {})


def test_orbit_param_values_must_name_declared_parameters():
    from problems.periodic import vanderpol
    from spectraltraj.periodic import FourierCollocation

    pr = vanderpol(1.0)
    pr.orbit.param_values = {"mu": 1.0, "nu": 2.0}
    with pytest.raises(ValueError, match=exact("Expected `problem.orbit.param_values` to name declared parameters "
                                               "(['mu']), got 'nu'")):
        FourierCollocation(points=9).solve(pr)


def test_every_periodic_builder_fills_a_consistent_orbit_setup():
    """The fields the periodic layer reads name what the problem declares: fixed parameters, the
    amplitude state, the homotopy / amplitude / period parameters (a misspelt name would make a
    parameter an unknown or report another state)."""
    from problems.nnm import duffing_backbone
    from problems.periodic import PROBLEMS, periodic_tracking

    built = {name: f() for name, f in PROBLEMS.items() if name != "cr3bp-halo"}  # the halo guess is lazy (a solve)
    built["duffing-backbone"], built["tracking"] = duffing_backbone(), periodic_tracking()
    for name, pr in built.items():
        o, names = pr.orbit, [v.name for v in pr.parameters]
        assert pr.periodic and set(o.param_values) <= set(names), name
        assert 0 <= o.amplitude_state < pr.nx and o.default_points >= 3, name
        for p in (o.amplitude_parameter, o.period_parameter, (o.homotopy or (None,))[0]):
            assert p is None or p in names, (name, p)
        assert o.no_orbit is None and (o.guess_state is None or
                                       np.asarray(o.guess_state(np.array([0.0, 0.5]))).shape == (2, pr.nx)), name
    assert built["vanderpol"].reference.period == 6.66328685932313
    assert built["tracking"].reference.objective == np.pi / 2
