"""Built-in registry entries: problems of the ``problems`` library and a fast analytic OCP.

The ``problems`` modules are imported here only, lazily, the first time the
registry is consulted (``spectraltraj`` never imports ``problems`` elsewhere).
"""
from __future__ import annotations

import importlib

import numpy as np

from .registry import ProblemEntry

__all__ = ["double_integrator", "eigenaxis_guess", "entries", "MotionBuilder", "motion_guess"]


def double_integrator(distance: float = 1.0, amax: float = 1.0):
    """Minimum-time rest-to-rest double integrator, ``x'' = a``, ``|a| <= amax``.

    The optimum is bang-bang with ``t_f = 2 sqrt(distance / amax)`` (stored in
    ``problem.reference.tf``).  Small and fast: the harness's test problem.

    Parameters
    ----------
    distance : float
        Distance travelled, > 0.
    amax : float
        Control bound, > 0.

    Returns
    -------
    spectraltraj.ocp.Problem
    """
    from spectraltraj.ocp import Problem

    distance, amax = float(distance), float(amax)
    if not distance > 0:
        raise ValueError(f"Expected `distance` > 0, got {distance}")
    if not amax > 0:
        raise ValueError(f"Expected `amax` > 0, got {amax}")
    tf_ref = 2.0 * np.sqrt(distance / amax)
    ocp = Problem("double-integrator")
    x = ocp.state("x", 1, guess=0.5 * distance)
    v = ocp.state("v", 1)
    a = ocp.control("a", 1, lower=-amax, upper=amax)
    ocp.set_time(t0=0.0, tf=None, tf_bounds=(0.05 * tf_ref, 20.0 * tf_ref), tf_guess=1.5 * tf_ref)
    ocp.dynamics(x, v)
    ocp.dynamics(v, a)
    ocp.boundary(x, initial=0.0, final=distance)
    ocp.boundary(v, initial=0.0, final=0.0)
    ocp.minimize_mayer(ocp.tf)
    ocp.reference.tf = float(tf_ref)
    return ocp


#: ``{module: "ExceptionType: message"}`` for ``problems`` modules that exist but failed to import
IMPORT_ERRORS: dict[str, str] = {}


def _optional(module: str):
    """Import ``problems.<module>``; None if it does not exist or fails (reason kept in IMPORT_ERRORS)."""
    try:
        return importlib.import_module(f"problems.{module}")
    except ModuleNotFoundError as exc:
        if exc.name in ("problems", f"problems.{module}"):
            return None
        IMPORT_ERRORS[f"problems.{module}"] = f"{type(exc).__name__}: {exc}"
    except Exception as exc:  # a broken module must not take the other problems down
        IMPORT_ERRORS[f"problems.{module}"] = f"{type(exc).__name__}: {exc}"
    return None


def entries() -> list[ProblemEntry]:
    """All built-in entries whose modules are importable."""
    out = [ProblemEntry("double-integrator", "ocp", double_integrator,
                        "minimum-time double integrator (bang-bang, t_f = 2 sqrt(distance/amax))")]
    slew = _optional("slew")
    if slew is not None:
        out.extend(_slew_entries(slew))
    cases = _optional("paper_cases")
    if cases is not None:
        out.extend(_interp_entries(cases))
    periodic = _optional("periodic")
    if periodic is not None:
        out.extend(_periodic_entries(periodic))
    motion = _optional("motion")
    if motion is not None:
        out.extend(_motion_entries(motion))
    return out


def eigenaxis_guess(problem, spec):
    """Guess hook of the slew entries: ``problems.slew.eigenaxis_guess(problem)``."""
    from problems.slew import eigenaxis_guess as guess
    return guess(problem)


def _slew_entries(slew) -> list[ProblemEntry]:
    out = []
    catalog = getattr(slew, "catalog", dict)()
    if hasattr(slew, "rest_to_rest"):
        catalog.setdefault("rest-to-rest", slew.rest_to_rest)
    for name, fn in catalog.items():
        doc = (getattr(fn, "__doc__", None) or "").strip().splitlines()
        out.append(ProblemEntry(name, "ocp", fn, doc[0] if doc and fn.__name__ != "<lambda>" else
                                f"slew from problems.slew.catalog()", guess=eigenaxis_guess))
    return out


def _interp_entries(cases) -> list[ProblemEntry]:
    out = []
    for name, cls in getattr(cases, "CASES", {}).items():
        doc = (cls.__doc__ or "").strip().splitlines()
        out.append(ProblemEntry(name, "interp", cls, doc[0] if doc else f"paper case {name}"))
    return out


def _periodic_entries(periodic) -> list[ProblemEntry]:
    out = []
    for name, fn in getattr(periodic, "PROBLEMS", {}).items():
        doc = (fn.__doc__ or "").strip().splitlines()
        out.append(ProblemEntry(name, "periodic", fn, doc[0] if doc else f"periodic problem {name}"))
    return out


# ----------------------------------------------------------------------------- 6-DOF motion problems
def motion_guess(problem, spec):
    """Guess hook of the motion entries: the initial guess of the ``MotionCase`` kept as
    ``problem.data`` (None: the library default)."""
    case = problem.data
    return getattr(case, "guess", None)


class MotionBuilder:
    """Builder of the ``problems.motion`` problem ``name``: ``builder(**params)`` -> Problem.

    Picklable by reference (Dask, process pools); its signature is that of the case
    builder, so ``--param`` names are checked (and listed by ``--list``) up front.
    """

    def __init__(self, name: str):
        from problems.motion import PROBLEMS
        self.name = name
        self.__wrapped__ = PROBLEMS[name]  # for inspect.signature

    def __call__(self, **params):
        from problems.motion import build
        return build(self.name, **params).problem  # the case is its problem.data

    def __repr__(self) -> str:
        return f"MotionBuilder({self.name!r})"


def _motion_entries(motion) -> list[ProblemEntry]:
    out = []
    for name, fn in getattr(motion, "PROBLEMS", {}).items():
        doc = (fn.__doc__ or "").strip().splitlines()
        out.append(ProblemEntry(name, "ocp", MotionBuilder(name),
                                "6-DOF: " + (doc[0] if doc else f"motion problem {name}"), guess=motion_guess))
    return out
