"""Compare transcriptions, grids, attitude representations and resolutions on one problem.

One call runs a sweep (problem x transcription x attitude x segments x N), verifies
every run and returns one flat record per run (:class:`SweepResult`), with the
Markdown table, the JSON file ``{"runs": [...]}`` and the figures.

Examples
--------
>>> from spectraltraj.compare import compare
>>> res = compare("double-integrator", transcriptions="lagrange:cgl,birkhoff:cgl", nodes=[8, 16])
>>> [(r["transcription"], r["nodes"], r["success"]) for r in res.runs]
[('lagrange', 8, True), ('lagrange', 16, True), ('birkhoff', 8, True), ('birkhoff', 16, True)]
>>> res.reference, res.reference_source        # the analytic optimum t_f = 2
(2.0, 'problem')
"""
from __future__ import annotations

import itertools
from typing import Any, Callable, Optional

from .execute import (RECORD_KEYS, TIMING_KEYS, DaskConnectionError, RunSettings, Target, connect_dask,
                      execute_one, run_specs)
from .registry import KINDS, Kind, ProblemEntry, check_params, get_problem, problem_names, register_problem
from .report import SweepResult, attach_errors, markdown_table, strip_timings, write_json
from .spec import RunSpec, parse_int_list, parse_name_list, parse_transcriptions

__all__ = ["compare", "build_specs", "resolve_target", "SweepResult", "RunSpec", "RunSettings", "Target",
           "register_problem", "problem_names", "get_problem", "ProblemEntry", "Kind", "KINDS", "RECORD_KEYS",
           "TIMING_KEYS",
           "DaskConnectionError", "connect_dask", "execute_one", "run_specs", "markdown_table", "write_json",
           "strip_timings"]


class _Fixed:
    """Builder returning a given problem object (sequential runs and the forked local pool only)."""

    def __init__(self, obj):
        self.obj = obj

    def __call__(self):
        return self.obj

    def __reduce__(self):
        raise TypeError("a problem object cannot be sent to Dask workers; register a builder "
                        "(spectraltraj.compare.register_problem) or pass a module-level builder function")


def _infer_kind(obj) -> str:
    from spectraltraj.ocp import Problem
    if isinstance(obj, Problem):
        return "periodic" if getattr(obj, "periodic", False) else "ocp"
    if hasattr(obj, "rotation") and hasattr(obj, "angular_velocity"):
        return "interp"
    raise ValueError(f"cannot tell the kind of problem {type(obj).__name__}; pass `kind=`")


def resolve_target(problem, params: Optional[dict] = None, kind: Optional[str] = None,
                   guess: Optional[Callable] = None) -> tuple[Target, Any]:
    """Turn a problem name, object or builder into a :class:`Target`; also return one built instance.

    Parameters
    ----------
    problem : str, object or callable
        A registered name (see :func:`problem_names`), a problem object
        (:class:`spectraltraj.ocp.Problem`, a paper case) or a builder ``f(**params)``.
    params : dict, optional
        Builder keyword arguments (``--param``).
    kind : str, optional
        Needed only when it cannot be inferred.
    guess : callable, optional
        ``guess(problem, spec)`` for ``"ocp"`` runs (overrides the registry's).

    Raises
    ------
    ValueError
        Unknown name, parameter or kind (listing the valid ones).
    """
    params = dict(params or {})
    is_object = not isinstance(problem, type) and (hasattr(problem, "functions") or hasattr(problem, "rotation"))
    instance = None
    if isinstance(problem, str):
        entry = get_problem(problem)
        check_params(entry, params)
        if kind is not None and kind != entry.kind:
            raise ValueError(f"problem {entry.name!r} is of kind {entry.kind!r}, not {kind!r}")
        target = Target(entry.name, entry.kind, entry.builder, params, guess or entry.guess)
    elif is_object:
        if params:
            raise ValueError("`params` apply to a problem name or builder, not to a problem object")
        target = Target(str(getattr(problem, "name", "problem")), kind or _infer_kind(problem),
                        _Fixed(problem), {}, guess)
    elif callable(problem):
        instance = problem(**params)
        name = getattr(instance, "name", None) or getattr(problem, "__name__", "problem")
        target = Target(str(name), kind or _infer_kind(instance), problem, params, guess)
    else:
        raise ValueError(f"`problem` must be a registered name, a problem object or a builder, "
                         f"got {type(problem).__name__}")
    if target.kind not in KINDS:
        raise ValueError(f"unknown kind {target.kind!r}; valid: {', '.join(KINDS)}")
    return target, (target.build() if instance is None else instance)


def build_specs(target: Target, instance, transcriptions=None, nodes=None, attitudes=None,
                segments=(1,)) -> list[RunSpec]:
    """The sweep's specs: transcriptions x attitudes x segments x nodes (nodes innermost).

    ``None`` arguments take the kind's defaults.  For problems without an attitude
    (and kinds where it does not apply) the attitude axis is ``[None]``.

    Raises
    ------
    ValueError
        Unknown transcription, grid or attitude (listing the valid ones), or an
        attitude list for a problem that has none.
    """
    kind: Kind = KINDS[target.kind]
    default_grid = dict(kind.default_grid)
    if kind.periodic_grid and getattr(instance, "periodic", False):
        default_grid = {name: kind.periodic_grid for name in default_grid}
    trans = parse_transcriptions(kind.defaults["transcriptions"] if transcriptions is None else transcriptions,
                                 kind.transcriptions, default_grid)
    nodes = parse_int_list(kind.defaults["nodes"] if nodes is None else nodes, "nodes")
    segments = parse_int_list(segments if segments is not None else [1], "segments")
    has_attitude = bool(kind.attitudes) and getattr(instance, "attitude_state", None) is not None
    if not has_attitude:
        if attitudes is not None:
            raise ValueError(f"problem {target.name!r} has no attitude; drop `attitude` "
                             f"(valid only for problems with an attitude state)")
        atts = [None]
    else:
        atts = parse_name_list(kind.defaults["attitudes"] if attitudes is None else attitudes, "attitude")
        for a in atts:
            if a not in kind.attitudes:
                raise ValueError(f"unknown attitude {a!r}; valid: {', '.join(kind.attitudes)}")
    specs = []
    for (name, grid, opts), att, seg, n in itertools.product(trans, atts, segments, nodes):
        specs.append(RunSpec(target.name, name, grid, att, n, seg, opts, len(specs)))
    return specs


def compare(problem, transcriptions=None, nodes=None, attitudes=None, segments=(1,), *,
            params: Optional[dict] = None, reference: Optional[float] = None, jobs: int = 1,
            dask: Any = None, timeout: Optional[float] = None, quiet: bool = True,
            condition_limit: int = 2500, ipopt_options: Optional[dict] = None, kind: Optional[str] = None,
            guess: Optional[Callable] = None, keep_trajectories: bool = True,
            dask_workers: int = 2, dask_connect_timeout: float = 5.0) -> SweepResult:
    """Run a comparison sweep and collect one record per run.

    Parameters
    ----------
    problem : str, object or callable
        Registered name (``"bilimoria-wie"``, ``"double-integrator"``, ...; see
        :func:`problem_names`), a problem object, or a builder ``f(**params)``.
    transcriptions : str or list of str, optional
        Specs ``NAME[:GRID][:KEY=VALUE]``, e.g. ``"birkhoff:cgl,lagrange:lgl"``
        (``"ocp"``), ``"matrix:chebyshev,velocity:bspline"`` (``"interp"``), ``"fourier"``.
    nodes : str or list of int, optional
        Resolutions (nodes per segment, grid size, Fourier points).
    attitudes : str or list of str, optional
        ``"quaternion"``, ``"matrix"``, ``"velocity"`` (problems with an attitude).
    segments : list of int
    params : dict, optional
        Builder keyword arguments.
    reference : float, optional
        Reference objective; default: the problem's known optimum
        (``meta["reference_tf"]``) or else the finest converged run.
    jobs : int
        Local worker processes (1: sequential).
    dask : str or distributed.Client, optional
        Scheduler address, ``"local"`` (LocalCluster, 2 workers) or a Client.
    timeout : float, optional
        Seconds per run: the solver's wall-time limit, and a hard kill (recorded as
        ``status="timeout"``) on the local pool; on Dask only the solver's limit applies.
    quiet : bool
        No progress bar.
    condition_limit : int
        Compute cond(constraint Jacobian) densely when ``max(n_var, n_con) <= condition_limit``.
    ipopt_options : dict, optional
    kind : str, optional
    guess : callable, optional
        ``guess(problem, spec)`` -> initial guess of each ``"ocp"`` solve.
    keep_trajectories : bool
        Keep the node histories for :meth:`SweepResult.plot`.
    dask_workers : int
        Workers of ``dask="local"`` (single-threaded processes).
    dask_connect_timeout : float
        Seconds to wait for a remote scheduler.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Bad names or arguments (before anything runs).
    DaskConnectionError
        Unreachable scheduler (before anything runs).
    """
    target, instance = resolve_target(problem, params, kind, guess)
    specs = build_specs(target, instance, transcriptions, nodes, attitudes, segments)
    settings = RunSettings(timeout=None if timeout is None else float(timeout),
                           condition_limit=int(condition_limit), ipopt_options=ipopt_options,
                           keep_trajectory=keep_trajectories)
    if timeout is not None and not float(timeout) > 0:
        raise ValueError(f"Expected `timeout` > 0 seconds, got {timeout}")
    if dask is not None and isinstance(target.builder, _Fixed):
        raise ValueError("a problem object cannot be sent to Dask workers; pass a registered name or "
                         "a module-level builder function")
    results = run_specs(target, specs, settings, jobs=jobs, dask=dask, quiet=quiet,
                        connect_timeout=dask_connect_timeout, n_workers=int(dask_workers))
    records = [r for r, _ in results]
    trajectories = [t for _, t in results]
    kd = KINDS[target.kind]
    known = kd.known_reference(getattr(instance, "meta", None) or {})
    ref, source = attach_errors(records, specs, reference, known)
    return SweepResult(records, specs, trajectories, ref, source, target.kind, kd.objective)
