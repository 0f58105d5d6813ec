"""The problem registry of the comparison harness.

A *kind* (``"ocp"``, ``"interp"``, ``"periodic"``) says what is compared and how one
run is executed (its runner) and which transcriptions, grids, attitude (SO(3))
and motion (SE(3)) representations are valid.  A *problem entry* maps a name used on the command
line (``bilimoria-wie``, ``double-integrator``, ``helix``...) to its kind and to a
builder taking the ``--param`` values as keyword arguments.

Built-in entries come from the ``problems`` library (imported lazily, on the first
lookup) and from :mod:`spectraltraj.compare.builtin`; users add their own with
:func:`register_problem`.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Callable, Optional

__all__ = ["Kind", "ProblemEntry", "KINDS", "LOCAL_METHODS", "register_problem", "get_problem", "problem_names",
           "builder_parameters"]


@dataclass(frozen=True)
class Kind:
    """What a family of problems compares.

    Attributes
    ----------
    name : str
    runner : str
        ``"module:function"`` of the runner ``runner(problem, spec, settings, target) -> (record, trajectory)``
        (a string so that the kind table imports nothing heavy).
    transcriptions : dict
        ``{name: tuple of valid grids}``; an empty tuple means the name takes no grid.
    default_grid : dict
        Grid used when a transcription spec omits it.
    attitudes : tuple of str
        Valid attitude representations (empty: not applicable to this kind).
    defaults : dict
        Default ``transcriptions``, ``attitudes``, ``motions``, ``nodes`` of a sweep.
    objective : str
        Name of the objective in plots and tables.
    reference_field : str or None
        Field of the problem's :class:`~spectraltraj.ocp.Reference` holding a known optimum of
        the objective (``"tf"``, ``"period"``).
    periodic_grid : str or None
        Default grid for periodic problem instances (``instance.periodic``), e.g. ``"fourier"``.
    resolution : str
        What ``nodes`` means, for axis labels.
    motions : tuple of str
        Valid motion representations of problems with a pose (``Problem.pose``, SE(3)
        bodies); empty: not applicable to this kind.
    """

    name: str
    runner: str
    transcriptions: dict
    default_grid: dict
    attitudes: tuple
    defaults: dict
    objective: str = "objective"
    reference_field: Optional[str] = None
    periodic_grid: Optional[str] = None
    resolution: str = "N"
    motions: tuple = ()

    def known_reference(self, reference) -> Optional[float]:
        """The known optimum in a problem's ``reference`` (a :class:`~spectraltraj.ocp.Reference`;
        None when absent)."""
        value = getattr(reference, self.reference_field, None) if self.reference_field else None
        return None if value is None else float(value)

    def get_runner(self) -> Callable:
        import importlib
        mod, fn = self.runner.split(":")
        return getattr(importlib.import_module(mod), fn)


#: the pseudo-spectral grids (:data:`spectraltraj.ocp.mesh.GRIDS`)
_PS_GRIDS = ("cgl", "lgl", "lgr", "lgr-flipped", "lg")
#: transcriptions of fixed local degree: no grid, the resolution N is the number of intervals per segment
LOCAL_METHODS = ("trapezoidal", "hermite-simpson", "multiple-shooting")

KINDS: dict[str, Kind] = {
    "ocp": Kind(
        name="ocp",
        runner="spectraltraj.compare.runners:run_ocp",
        # pseudo-spectral grids are spectraltraj.ocp.mesh.GRIDS, the local methods (empty tuple) take
        # no grid and read N as intervals per segment (kept literal like the motions; a test checks it)
        transcriptions={"lagrange": _PS_GRIDS, "birkhoff": _PS_GRIDS, "trapezoidal": (),
                        "hermite-simpson": (), "multiple-shooting": ()},
        default_grid={"lagrange": "cgl", "birkhoff": "cgl"},
        attitudes=("quaternion", "matrix", "velocity"),
        defaults={"transcriptions": ["birkhoff:cgl", "lagrange:cgl", "lagrange:lgl"],
                  "attitudes": ["quaternion"], "motions": ["quaternion+position"], "nodes": [16, 32, 64]},
        objective="t_f",
        reference_field="tf",
        resolution="N (polynomial degree per segment; intervals per segment for local methods)",
        # spectraltraj.ocp.MOTIONS (kept literal: the kind table imports nothing heavy; a test checks it)
        motions=("quaternion+position", "dualquat", "matrix", "quaternion-metric", "vector", "geodesic",
                 "velocity"),
    ),
    "interp": Kind(
        name="interp",
        runner="spectraltraj.compare.runners:run_interp",
        transcriptions={s: ("chebyshev", "legendre", "bspline", "fourier")
                        for s in ("matrix", "quaternion", "vector", "geodesic", "velocity")},
        default_grid={s: "chebyshev" for s in ("matrix", "quaternion", "vector", "geodesic", "velocity")},
        attitudes=(),
        defaults={"transcriptions": ["matrix", "quaternion", "velocity"], "attitudes": [None],
                  "nodes": [8, 16, 32, 64]},
        objective="E_R",
        periodic_grid="fourier",
        resolution="N (basis size)",
    ),
    "periodic": Kind(
        name="periodic",
        runner="spectraltraj.compare.runners:run_periodic",
        transcriptions={"differentiation": ("fourier",), "birkhoff": ("fourier",)},
        default_grid={"differentiation": "fourier", "birkhoff": "fourier"},
        attitudes=("matrix", "quaternion", "quaternion2T"),
        defaults={"transcriptions": ["differentiation", "birkhoff"], "attitudes": ["matrix"],
                  "nodes": [9, 17, 33, 65]},
        objective="period",
        reference_field="period",
        resolution="M (collocation points)",
    ),
}


@dataclass
class ProblemEntry:
    """A named problem the harness can build.

    Attributes
    ----------
    name : str
    kind : str
        A key of :data:`KINDS`.
    builder : callable
        ``builder(**params)`` -> the problem object the kind's runner takes (a
        :class:`spectraltraj.ocp.Problem` for ``"ocp"``).  Must be importable by
        reference (a module-level function) to run on Dask.
    description : str
    guess : callable or None
        ``guess(problem, spec)`` -> initial guess passed to ``solve`` (``"ocp"`` kind).
    """

    name: str
    kind: str
    builder: Callable
    description: str = ""
    guess: Optional[Callable] = None
    extra: dict = field(default_factory=dict)


_REGISTRY: dict[str, ProblemEntry] = {}
_BUILTINS_LOADED = False


def register_problem(name: str, builder: Callable, kind: str = "ocp", description: str = "",
                     guess: Optional[Callable] = None, replace: bool = False, **extra) -> ProblemEntry:
    """Register a problem under ``name`` for :func:`spectraltraj.compare.compare` and the CLI.

    Parameters
    ----------
    name : str
        Name used with ``--problems``.
    builder : callable
        ``builder(**params)`` returning the problem object.
    kind : {"ocp", "interp", "periodic"}
    description : str
    guess : callable, optional
        ``guess(problem, spec)`` giving the initial guess of an ``"ocp"`` run.
    replace : bool
        Allow overwriting an existing entry.

    Returns
    -------
    ProblemEntry
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"`name` must be a non-empty string, got {name!r}")
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; valid: {', '.join(KINDS)}")
    if not callable(builder):
        raise ValueError(f"`builder` must be callable, got {type(builder).__name__}")
    _load_builtins()
    if name in _REGISTRY and not replace:
        raise ValueError(f"`name` {name!r} is already registered (pass replace=True to overwrite)")
    entry = ProblemEntry(name, kind, builder, description, guess, dict(extra))
    _REGISTRY[name] = entry
    return entry


def _load_builtins() -> None:
    global _BUILTINS_LOADED
    if _BUILTINS_LOADED:
        return
    _BUILTINS_LOADED = True
    from . import builtin
    for entry in builtin.entries():
        _REGISTRY.setdefault(entry.name, entry)


def problem_names(kind: Optional[str] = None) -> list[str]:
    """Registered problem names (of one kind if given), sorted."""
    _load_builtins()
    return sorted(n for n, e in _REGISTRY.items() if kind is None or e.kind == kind)


def get_problem(name: str) -> ProblemEntry:
    """Look a problem up by name; ValueError listing the valid names otherwise."""
    _load_builtins()
    key = name.strip()
    if key not in _REGISTRY:
        alt = key.replace("_", "-").lower()
        if alt in _REGISTRY:
            key = alt
        else:
            from .builtin import IMPORT_ERRORS
            broken = "".join(f" ({mod} failed to import: {msg})" for mod, msg in IMPORT_ERRORS.items())
            raise ValueError(f"unknown problem {name!r}; valid: {', '.join(problem_names())}{broken}")
    return _REGISTRY[key]


def builder_parameters(builder: Callable) -> Optional[list[str]]:
    """Keyword parameters a builder accepts (None when it takes ``**kwargs``)."""
    try:
        sig = inspect.signature(builder)
    except (TypeError, ValueError):
        return None
    names = []
    for p in sig.parameters.values():
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            return None
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY):
            names.append(p.name)
    return names


def check_params(entry: ProblemEntry, params: dict) -> None:
    """ValueError naming unknown ``--param`` keys and listing the accepted ones."""
    names = builder_parameters(entry.builder)
    if names is None:
        return
    bad = sorted(set(params) - set(names))
    if bad:
        raise ValueError(f"unknown parameter(s) {', '.join(bad)} for problem {entry.name!r}; "
                         f"valid: {', '.join(names) if names else '(none)'}")
