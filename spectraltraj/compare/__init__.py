"""Compare transcriptions, grids, attitude and motion representations and resolutions on problems.

One call runs a sweep (problem x transcription x attitude x motion x segments x N),
verifies every run and returns one flat record per run (:class:`SweepResult`), with
the Markdown table, the JSON file ``{"runs": [...]}`` and the figures.  The attitude
axis applies to problems with an SO(3) body (``Problem.attitude``), the motion axis
to problems with an SE(3) body (``Problem.pose``, e.g. the 6-DOF ``problems.motion``
entries ``decoupled``, ``docking``...); several problems are swept one after the other.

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
from .registry import (KINDS, Kind, ProblemEntry, builder_parameters, check_params, get_problem, problem_names,
                       register_problem)
from .report import SweepResult, attach_errors, markdown_table, strip_timings, write_json
from .runners import has_attitude, has_pose
from .spec import RunSpec, parse_int_list, parse_name_list, parse_transcriptions

__all__ = ["compare", "build_specs", "check_refinement", "resolve_target", "resolve_targets", "plan_specs", "problem_list", "check_unique",
           "split_params", "SweepResult", "RunSpec", "RunSettings", "Target",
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


def _axis(values, valid: tuple, default, what: str) -> list[str]:
    """Parse and check an attitude or motion list against the kind's valid names."""
    items = parse_name_list(default if values is None else values, f"{what}s" if what == "motion" else what)
    for a in items:
        if a not in valid:
            where = " in `motions`" if what == "motion" else ""
            raise ValueError(f"unknown {what} {a!r}{where}; valid: {', '.join(valid)}")
    return items


def _body_axis(values, valid, default, present, name, problem, body, needs):
    """The representation axis of one body kind: ``[None]`` when the problem has no such body."""
    if not (valid and present):
        if values is not None:
            opt = "motions" if name == "motion" else name
            raise ValueError(f"problem {problem!r} has no {body}; drop `{opt}` (valid only for problems with {needs})")
        return [None]
    return _axis(values, valid, default, name)


def build_specs(target: Target, instance, transcriptions=None, nodes=None, attitudes=None,
                segments=(1,), motions=None) -> list[RunSpec]:
    """The sweep's specs: transcriptions x attitudes x motions x segments x nodes (nodes innermost).

    ``None`` arguments take the kind's defaults.  For problems without an attitude
    (SO(3) body) the attitude axis is ``[None]``, for problems without a pose (SE(3)
    body) the motion axis is ``[None]``, and likewise for kinds where they do not apply.

    For ``"ocp"`` problems the local methods (``trapezoidal``, ``hermite-simpson``,
    ``multiple-shooting``) take no grid and read N as the number of intervals per segment
    (``N x segments`` intervals in all); a representation a transcription cannot take
    (multiple shooting with anything but a state-kind quaternion / dual quaternion) is
    rejected here, before anything runs.

    Raises
    ------
    ValueError
        Unknown transcription, grid, attitude or motion (listing the valid ones), an
        attitude (motion) list for a problem that has no attitude (pose), a grid given to a
        local method, or a transcription that cannot take a representation of the sweep.
    """
    kind: Kind = KINDS[target.kind]
    default_grid = dict(kind.default_grid)
    if kind.periodic_grid and getattr(instance, "periodic", False):
        default_grid = {name: kind.periodic_grid for name in default_grid}
    trans = parse_transcriptions(kind.defaults["transcriptions"] if transcriptions is None else transcriptions,
                                 kind.transcriptions, default_grid)
    nodes = parse_int_list(kind.defaults["nodes"] if nodes is None else nodes, "nodes")
    segments = parse_int_list(segments if segments is not None else [1], "segments")
    atts = _body_axis(attitudes, kind.attitudes, kind.defaults.get("attitudes"), has_attitude(instance),
                      "attitude", target.name, "attitude", "an attitude state")
    mots = _body_axis(motions, kind.motions, kind.defaults.get("motions"), has_pose(instance),
                      "motion", target.name, "pose", "a pose, Problem.pose")
    specs = []
    for (name, grid, opts), att, mot, seg, n in itertools.product(trans, atts, mots, segments, nodes):
        specs.append(RunSpec(target.name, name, grid, att, n, seg, opts, len(specs), motion=mot))
    if target.kind == "ocp":
        _check_representations(instance, specs)
    return specs


def _check_representations(instance, specs) -> None:
    """ValueError naming the first transcription spec (options, representation) that cannot run."""
    from .runners import check_representations
    seen = set()
    for spec in specs:
        key = (spec.transcription, spec.grid, spec.options, spec.attitude, spec.motion)
        if key in seen:
            continue
        seen.add(key)
        try:
            check_representations(instance, spec)
        except ValueError as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            what = " ".join(f"{k} {v!r}" for k, v in (("attitude", spec.attitude), ("motion", spec.motion)) if v)
            if "representation" in msg and what:
                raise ValueError(f"transcription {spec.transcription!r} cannot take {what}: {msg}") from None
            raise ValueError(f"transcription {spec.label!r}: {msg}") from None


#: smallest refinement tolerance (``spectraltraj.ocp.solve`` refuses tighter ones)
MIN_TOLERANCE = 1e-13


def check_refinement(tolerance, max_passes) -> None:
    """ValueError naming ``tolerance`` or ``max_passes`` when they are not a valid refinement request."""
    import math
    if isinstance(max_passes, bool) or not isinstance(max_passes, int) or max_passes < 1:
        raise ValueError(f"Expected `max_passes` to be an integer >= 1, got {max_passes!r}")
    if tolerance is None:
        return
    try:
        tol = float(tolerance)
    except (TypeError, ValueError):
        raise ValueError(f"Expected `tolerance` to be a number, got {tolerance!r}") from None
    if not (math.isfinite(tol) and MIN_TOLERANCE <= tol < 1.0):
        raise ValueError(f"Expected `tolerance` in [{MIN_TOLERANCE:g}, 1), got {tolerance!r}")


def problem_list(problem) -> list:
    """The problems of a sweep: ``"a,b"`` or ``["a", "b"]`` -> ``["a", "b"]``; one problem -> ``[problem]``."""
    if isinstance(problem, str):
        return parse_name_list(problem, "problems")
    if isinstance(problem, (list, tuple)):
        if not problem:
            raise ValueError("Expected `problems` to list at least one problem")
        return list(problem)
    return [problem]


def _accepted(problem) -> Optional[list[str]]:
    """Builder parameters of a name or builder (None: any; [] for a problem object)."""
    if isinstance(problem, str):
        return builder_parameters(get_problem(problem).builder)
    if hasattr(problem, "functions") or hasattr(problem, "rotation") or not callable(problem):
        return []
    return builder_parameters(problem)


def split_params(problems: list, params: Optional[dict]) -> list[dict]:
    """The builder parameters of each problem of a sweep.

    One problem takes all of ``params`` (checked against it later).  With several, each
    problem takes the parameters its builder accepts; a parameter no problem accepts
    is an error.

    Raises
    ------
    ValueError
        Unknown problem name, or a parameter accepted by none of the problems.
    """
    params = dict(params or {})
    if len(problems) == 1:
        return [params]
    accepted = [_accepted(p) for p in problems]
    unused = sorted(k for k in params if not any(a is None or k in a for a in accepted))
    if unused:
        valid = sorted({k for a in accepted if a for k in a})
        raise ValueError(f"unknown parameter(s) {', '.join(unused)} for problems "
                         f"{', '.join(map(_name, problems))}; valid: {', '.join(valid) if valid else '(none)'}")
    return [{k: v for k, v in params.items() if a is None or k in a} for a in accepted]


def _name(problem) -> str:
    return problem if isinstance(problem, str) else str(getattr(problem, "name", None)
                                                        or getattr(problem, "__name__", "problem"))


def resolve_targets(problems, params: Optional[dict] = None, kind: Optional[str] = None,
                    guess: Optional[Callable] = None) -> list[tuple[Target, Any]]:
    """:func:`resolve_target` for each problem of :func:`problem_list`, parameters split by
    :func:`split_params`; ValueError on a problem listed twice."""
    items = problem_list(problems)
    out = [resolve_target(p, q, kind, guess) for p, q in zip(items, split_params(items, params))]
    check_unique(out)
    return out


def check_unique(resolved: list[tuple[Target, Any]]) -> None:
    """ValueError naming a problem listed twice."""
    names = [t.name for t, _ in resolved]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"problem(s) {', '.join(twice)} listed twice in `problems`")


def plan_specs(resolved: list[tuple[Target, Any]], transcriptions=None, nodes=None, attitudes=None,
               segments=(1,), motions=None) -> list[list[RunSpec]]:
    """:func:`build_specs` of each resolved problem.

    One problem: exactly :func:`build_specs`.  Several: the attitude (motion) list goes to
    the problems that have an attitude (pose), the others sweep ``[None]``; it is an error
    only when none of them has one.
    """
    if len(resolved) == 1:
        target, instance = resolved[0]
        return [build_specs(target, instance, transcriptions, nodes, attitudes, segments, motions)]
    names = ", ".join(t.name for t, _ in resolved)
    with_att = [KINDS[t.kind].attitudes and has_attitude(i) for t, i in resolved]
    with_pose = [KINDS[t.kind].motions and has_pose(i) for t, i in resolved]
    if attitudes is not None and not any(with_att):
        raise ValueError(f"none of the problems {names} has an attitude; drop `attitude`")
    if motions is not None and not any(with_pose):
        raise ValueError(f"none of the problems {names} has a pose; drop `motions`")
    return [build_specs(t, i, transcriptions, nodes, attitudes if a else None, segments, motions if m else None)
            for (t, i), a, m in zip(resolved, with_att, with_pose)]


def compare(problem, transcriptions=None, nodes=None, attitudes=None, segments=(1,), *,
            motions=None, params: Optional[dict] = None, reference: Optional[float] = None, jobs: int = 1,
            dask: Any = None, timeout: Optional[float] = None, quiet: bool = True,
            condition_limit: int = 2500, ipopt_options: Optional[dict] = None, kind: Optional[str] = None,
            guess: Optional[Callable] = None, keep_trajectories: bool = True,
            dask_workers: int = 2, dask_connect_timeout: float = 5.0, tolerance: Optional[float] = None,
            max_passes: int = 10, scaling: Any = "auto") -> SweepResult:
    """Run a comparison sweep and collect one record per run.

    Parameters
    ----------
    problem : str, object, callable, or a list of them
        Registered name (``"bilimoria-wie"``, ``"double-integrator"``, ``"decoupled"``, ...; see
        :func:`problem_names`), a problem object, or a builder ``f(**params)``.  Several
        problems (a list, or names separated by commas: ``"decoupled,docking"``) are swept
        one after the other into one combined :class:`SweepResult` (``parts``: one per problem).
    transcriptions : str or list of str, optional
        Specs ``NAME[:GRID][:KEY=VALUE]``, e.g. ``"birkhoff:cgl,lagrange:lgr,hermite-simpson"``
        (``"ocp"``: ``lagrange`` / ``birkhoff`` on ``cgl``, ``lgl``, ``lgr``, ``lgr-flipped``,
        ``lg``, and the local methods ``trapezoidal``, ``hermite-simpson``, ``multiple-shooting``
        without a grid, e.g. ``multiple-shooting:integrator=cvodes``),
        ``"matrix:chebyshev,velocity:bspline"`` (``"interp"``), ``"fourier"``.
    nodes : str or list of int, optional
        Resolutions (nodes per segment, grid size, Fourier points); for the local methods the
        number of intervals per segment (as rockit's ``N``: ``N x segments`` intervals).
    attitudes : str or list of str, optional
        ``"quaternion"``, ``"matrix"``, ``"velocity"`` (problems with an attitude).
    segments : list of int
    motions : str or list of str, optional
        Motion representations of problems with a pose, from :data:`spectraltraj.ocp.MOTIONS`:
        ``"quaternion+position"`` (default), ``"dualquat"``, ``"matrix"``, ``"quaternion-metric"``,
        ``"vector"``, ``"geodesic"``, ``"velocity"``.
    params : dict, optional
        Builder keyword arguments (with several problems, each takes those its builder accepts).
    reference : float, optional
        Reference objective (one problem only); default: the problem's known optimum
        (``problem.reference.tf``) or else the finest converged run, per problem.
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
    tolerance : float, optional
        ``"ocp"`` runs: solve each by hp mesh refinement to this accuracy, starting from the
        spec's mesh (records gain ``error_estimate``, ``reintegration_error``, ``passes`` and
        ``history``; ``success`` only when the tolerance is confirmed).  In ``[1e-13, 1)``.
    max_passes : int
        Refinement passes at most (>= 1; with ``tolerance``).
    scaling : bool, "auto" or dict
        ``"ocp"`` runs: NLP scaling, as ``spectraltraj.ocp.solve(..., scaling=)`` (default ``"auto"``).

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
    check_refinement(tolerance, max_passes)
    from spectraltraj.ocp.scaling import check_scaling
    scaling = check_scaling(scaling)
    resolved = resolve_targets(problem, params, kind, guess)
    if tolerance is not None and any(t.kind != "ocp" for t, _ in resolved):
        bad = ", ".join(t.name for t, _ in resolved if t.kind != "ocp")
        raise ValueError(f"`tolerance` applies to optimal-control problems only, not to {bad}")
    plans = plan_specs(resolved, transcriptions, nodes, attitudes, segments, motions)
    if reference is not None and len(resolved) > 1:
        raise ValueError("`reference` applies to one problem; drop it to use each problem's own")
    settings = RunSettings(timeout=None if timeout is None else float(timeout),
                           condition_limit=int(condition_limit), ipopt_options=ipopt_options,
                           keep_trajectory=keep_trajectories,
                           tolerance=None if tolerance is None else float(tolerance), max_passes=int(max_passes),
                           scaling=scaling)
    if timeout is not None and not float(timeout) > 0:
        raise ValueError(f"Expected `timeout` > 0 seconds, got {timeout}")
    if dask is not None and any(isinstance(t.builder, _Fixed) for t, _ in resolved):
        raise ValueError("a problem object cannot be sent to Dask workers; pass a registered name or "
                         "a module-level builder function")
    client = cluster = None
    if isinstance(dask, str) and len(resolved) > 1:  # one connection (one LocalCluster) for all problems
        client, cluster = connect_dask(dask, dask_connect_timeout, int(dask_workers))
        dask = client
    parts = []
    try:
        for (target, instance), specs in zip(resolved, plans):
            results = run_specs(target, specs, settings, jobs=jobs, dask=dask, quiet=quiet,
                                connect_timeout=dask_connect_timeout, n_workers=int(dask_workers))
            records = [r for r, _ in results]
            trajectories = [t for _, t in results]
            kd = KINDS[target.kind]
            known = kd.known_reference(getattr(instance, "reference", None))
            ref, source = attach_errors(records, specs, reference, known)
            parts.append(SweepResult(records, specs, trajectories, ref, source, target.kind, kd.objective))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return parts[0] if len(parts) == 1 else SweepResult.combine(parts)
