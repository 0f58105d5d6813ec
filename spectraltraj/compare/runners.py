"""Runners: one spec of one kind -> one flat record (and the node histories for plots).

Every runner has the signature ``runner(problem, spec, settings, target) -> (record, trajectory)``
where ``record`` holds (a subset of) :data:`spectraltraj.compare.execute.RECORD_KEYS` plus
kind-specific keys, and ``trajectory`` is ``None`` or a dict with ``t`` (n,), ``x`` (n, k),
``u`` (n, nu) or None, ``state_names``, ``control_names`` (lists of per-column labels; the
attitudes and poses of an ``"ocp"`` run are appended to ``x`` as quaternion columns, and
position columns for a pose).
Runners may raise: :func:`spectraltraj.compare.execute.execute_one` records the failure.
"""
from __future__ import annotations

import numpy as np

__all__ = ["run_ocp", "run_interp", "run_periodic", "column_names", "has_attitude", "has_pose",
           "make_transcription", "check_representations"]




def has_attitude(problem) -> bool:
    """The problem has an SO(3) body (``Problem.attitude``): the ``attitude`` axis applies."""
    if getattr(problem, "attitude_state", None) is not None:
        return True
    return any(not getattr(b, "is_pose", False) for b in (getattr(problem, "bodies", None) or ()))


def has_pose(problem) -> bool:
    """The problem has an SE(3) body (``Problem.pose``): the ``motion`` axis applies."""
    return any(getattr(b, "is_pose", False) for b in (getattr(problem, "bodies", None) or ()))


def column_names(variables) -> list[str]:
    """Per-column labels of stacked variables: ``w[0], w[1], ...`` (or ``x`` for scalars)."""
    out = []
    for v in variables:
        out.extend([v.name] if v.size == 1 else [f"{v.name}[{i}]" for i in range(v.size)])
    return out


def _ipopt_options(settings) -> dict:
    opts = dict(settings.ipopt_options or {})
    if settings.timeout is not None:
        opts.setdefault("max_wall_time", float(settings.timeout))
    return opts


def _nlp_stats(sol) -> dict:
    stats = getattr(sol, "nlp_stats", None) or {}
    return {k: (int(stats[k]) if stats.get(k) is not None else None)
            for k in ("n_var", "n_con", "jac_nnz", "hess_nnz")}


def _condition(sol, sizes: dict, limit: int):
    """Dense constraint-Jacobian condition number when max(n_var, n_con) <= limit, else None."""
    n = max(sizes.get("n_var") or 0, sizes.get("n_con") or 0)
    if limit <= 0 or n == 0 or n > limit or not hasattr(sol, "jacobian_condition"):
        return None
    return float(sol.jacobian_condition())


def make_transcription(problem, spec):
    """The transcription object of an ``"ocp"`` spec.

    Pseudo-spectral (``lagrange``, ``birkhoff``): ``grid``, ``nodes`` N per segment and
    ``segments`` S.  Local methods (``trapezoidal``, ``hermite-simpson``, ``multiple-shooting``):
    no grid, ``N x S`` intervals -- the resolution N is the number of intervals (rockit's ``N``,
    Dymos' ``num_segments``), per segment when ``segments`` > 1.  The spec's options
    (``KEY=VALUE`` parts, e.g. ``integrator="cvodes"``, ``steps``, ``free_knots``) are passed on.
    """
    from spectraltraj.ocp.transcription import TRANSCRIPTIONS

    from .registry import LOCAL_METHODS

    if spec.transcription not in TRANSCRIPTIONS:
        raise ValueError(f"unknown transcription {spec.transcription!r}; valid: {', '.join(TRANSCRIPTIONS)}")
    if spec.transcription in LOCAL_METHODS:
        kwargs = dict(intervals=int(spec.nodes) * int(spec.segments))
    else:
        kwargs = dict(grid=spec.grid, nodes=int(spec.nodes), segments=int(spec.segments))
    if has_attitude(problem) and spec.attitude is not None:
        kwargs["attitude"] = spec.attitude
    if has_pose(problem) and spec.motion is not None:
        kwargs["motion"] = spec.motion
    kwargs.update(spec.option_dict())
    return TRANSCRIPTIONS[spec.transcription](**kwargs)


def check_representations(problem, spec) -> None:
    """ValueError when the spec's transcription options or representations cannot work at any
    resolution: an unknown option value (``multiple-shooting:integrator=euler``), or a
    representation the method cannot take (multiple shooting integrates state-kind
    representations only).

    Checked at ``N, S >= 2``: errors of the resolution itself (a too small N, free knots on one
    segment) are left to the run, which records them.
    """
    import dataclasses

    probe = dataclasses.replace(spec, nodes=max(int(spec.nodes), 2), segments=max(int(spec.segments), 2))
    transcription = make_transcription(problem, probe)
    for body in getattr(problem, "bodies", None) or ():
        transcription.representation(body)


def _history(sol) -> list:
    """The refinement passes of a Solution as plain JSON values."""
    out = []
    for h in getattr(sol, "history", None) or []:
        out.append({str(k): _plain(v) for k, v in dict(h).items()})
    return out


def _plain(v):
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if np.isfinite(f) else None
    return v


def run_ocp(problem, spec, settings, target):
    """Transcribe (:func:`make_transcription`) and solve a :class:`spectraltraj.ocp.Problem`,
    verify by re-integration.

    Record keys: the ``Solution.to_dict()`` keys (problem, transcription, grid, attitude,
    motion, nodes, segments, tf, success, status, iterations, solve_time_s, max_defect,
    final_attitude_error_deg, final_position_error) plus objective, n_var, n_con, jac_nnz,
    hess_nnz, jacobian_condition.  ``attitude`` is None for problems without an attitude,
    ``motion`` and ``final_position_error`` are None for problems without a pose.  ``grid``,
    ``nodes`` and ``segments`` are the spec's (local methods: grid None, ``intervals`` = N x S).
    With ``settings.tolerance`` (hp mesh refinement): ``tolerance``, ``error_estimate``,
    ``reintegration_error``, ``passes``, ``history`` (one dict per pass), the final mesh as
    ``final_segments`` / ``final_degrees``; ``success`` only when the tolerance was confirmed,
    ``converged`` when some pass converged.
    """
    from spectraltraj.ocp import solve

    transcription = make_transcription(problem, spec)
    attitude, pose = has_attitude(problem), has_pose(problem)
    guess = target.guess(problem, spec) if target.guess is not None else None
    refine = {}
    if settings.tolerance is not None:
        refine = dict(tolerance=float(settings.tolerance), max_passes=int(settings.max_passes))
    sol = solve(problem, transcription, guess=guess, ipopt_options=_ipopt_options(settings),
                scaling=settings.scaling, **refine)

    rec = {k: v for k, v in sol.to_dict().items() if np.isscalar(v) or v is None}
    rec["problem"] = spec.problem  # the registry name, not the Problem's own label
    rec["grid"], rec["nodes"], rec["segments"] = spec.grid, int(spec.nodes), int(spec.segments)
    rec["intervals"] = getattr(transcription, "intervals", None)
    if rec["intervals"] is not None:  # a local method: fixed (Birkhoff LGL) form, nothing to report
        rec.pop("pure", None)
    rec["attitude"] = spec.attitude if attitude else None
    rec["motion"] = spec.motion if pose else None
    rec["success"] = bool(sol.success)
    rec["status"] = str(sol.status)
    rec["objective"] = float(sol.objective)
    rec["tf"] = float(sol.tf)
    rec["iterations"] = int(sol.iterations)
    rec["solve_time_s"] = float(sol.solve_time)
    ver = sol.verify()
    rec["max_defect"] = ver.get("max_defect")
    rec["final_attitude_error_deg"] = ver.get("final_attitude_error_deg")
    rec["final_position_error"] = ver.get("final_position_error") if pose else None
    sizes = _nlp_stats(sol)
    rec.update(sizes)
    rec["jacobian_condition"] = _condition(sol, sizes, settings.condition_limit)
    if refine:
        history = _history(sol)
        final = sol.transcription
        rec.update(tolerance=refine["tolerance"], error_estimate=_plain(getattr(sol, "error_estimate", None)),
                   reintegration_error=_plain(getattr(sol, "reintegration_error", None)),
                   passes=len(history), history=history, final_segments=int(final.segments),
                   final_degrees=[int(d) for d in final.degrees],
                   converged=bool(sol.success) or any(h.get("success") for h in history))
        if not sol.success and getattr(sol, "message", None):
            rec["message"] = str(sol.message)
    return rec, (_ocp_trajectory(problem, sol) if settings.keep_trajectory else None)


def _ocp_trajectory(problem, sol) -> dict:
    """Node histories of a Solution; each attitude or pose appended as sign-continuous quaternion
    columns ``<body> q0..q3`` (and ``<body> r[0..2]`` for a pose)."""
    from spectraltraj.kinematics import matrix_to_quat, quat_sign_continuous

    t = np.asarray(sol.t, float).reshape(-1)
    x = np.asarray(sol.x, float).reshape(t.size, -1)
    names = column_names(problem.states)
    blocks = [x]
    for body in getattr(problem, "bodies", None) or ():
        pose = (getattr(sol, "poses", None) or {}).get(body.name)
        if pose is None or pose.get("R") is None:
            continue
        q = np.asarray(quat_sign_continuous(matrix_to_quat(np.asarray(pose["R"], float))), float)
        blocks.append(q.reshape(t.size, 4))
        names += [f"{body.name} q{k}" for k in range(4)]
        if body.is_pose and pose.get("r") is not None:
            blocks.append(np.asarray(pose["r"], float).reshape(t.size, 3))
            names += [f"{body.name} r[{k}]" for k in range(3)]
    x = np.hstack(blocks)
    u = np.asarray(sol.u, float).reshape(t.size, -1) if sol.u is not None and np.size(sol.u) else None
    return {"t": t, "x": x, "u": u, "state_names": names, "control_names": column_names(problem.controls)}


def run_interp(case, spec, settings, target):
    """Interpolate a paper case (``problems.paper_cases``) with scheme ``spec.transcription``
    on basis ``spec.grid`` of size ``spec.nodes``; record the paper's error measures.

    Record keys: ``E_R, E_omega`` (eq. 67), ``E_r, E_v`` (eq. 68; None for rotations) and
    ``error = E_R``.  Transcription options (``quadrature``, ``quaternion_mode``, ``family``,
    ``m``...) go to :func:`problems.paper_cases.run`.
    """
    from problems.paper_cases import run

    errs = run(case, spec.grid, spec.transcription, int(spec.nodes), **spec.option_dict())
    rec = {"success": True, "status": "ok", "objective": None, "error": errs["E_R"]}
    rec.update({k: errs.get(k) for k in ("E_R", "E_omega", "E_r", "E_v")})
    return rec, None


def run_periodic(problem, spec, settings, target):
    """Solve a periodic problem (``problem.periodic``) by Fourier collocation on ``spec.nodes`` points.

    ``spec.transcription`` is the collocation form (``"differentiation"`` or ``"birkhoff"``),
    ``spec.attitude`` the attitude representation of :class:`spectraltraj.periodic.FourierCollocation`;
    other options (``solver``, ``tol``...) are passed to it.  Record keys: objective = tf =
    the period, max_defect = closure defect of the re-integrated orbit, residual, amplitude,
    spectral_tail, n_var / n_con / jac_nnz of the collocation equations.
    """
    from spectraltraj.periodic import FourierCollocation

    kwargs = dict(points=int(spec.nodes), form=spec.transcription)
    if spec.attitude is not None:
        kwargs["attitude"] = spec.attitude
    kwargs.update(spec.option_dict())
    method = FourierCollocation(**kwargs)
    sol = method.solve(problem)
    tr = sol.transcription
    converged = bool(sol.success) or sol.status == "converged" or (
        method.solver == "ipopt" and sol.residual <= max(method.tol, 1e-8))
    rec = {"success": bool(sol.success), "converged": converged, "status": str(sol.status),
           "message": sol.reason,
           "objective": float(sol.period), "tf": float(sol.period), "iterations": int(sol.iterations),
           "solve_time_s": float(sol.solve_time), "max_defect": sol.defect, "residual": sol.residual}
    finite = bool(np.all(np.isfinite(sol.x)))
    rec["amplitude"] = float(sol.amplitude(0)) if finite else None
    rec["spectral_tail"] = float(sol.spectral_tail) if finite else None
    jac = tr.jacobian.sparsity_out(0)
    rec.update(n_var=int(tr.nz), n_con=int(jac.size1()), jac_nnz=int(jac.nnz()), hess_nnz=None)
    if 0 < max(tr.nz, jac.size1()) <= settings.condition_limit and finite:
        J = np.asarray(tr.jacobian(sol.z, tr.pfix_value, tr.xref_value)[0].full())
        sv = np.linalg.svd(J, compute_uv=False)
        rec["jacobian_condition"] = float(sv[0] / sv[-1]) if sv[-1] > 0 else None
    traj = None
    if settings.keep_trajectory and finite:
        traj = {"t": np.asarray(sol.t, float), "x": np.asarray(sol.x, float), "u": None,
                "state_names": column_names(problem.states), "control_names": []}
    return rec, traj
