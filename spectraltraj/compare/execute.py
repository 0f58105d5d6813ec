"""Executing a sweep: sequentially, on a local pool of forked processes, or on Dask.

Every run goes through :func:`execute_one`, which never raises: a failing
problem build, transcription or solve becomes a record with ``success=False``
and the message.  The local pool runs each spec in its own child process, so a
run that crashes the interpreter (a segfault in a solver) or exceeds its hard
time limit is recorded as failed and the sweep goes on.
"""
from __future__ import annotations

import math
import multiprocessing as mp
import os
import sys
import time
from dataclasses import dataclass, field
from multiprocessing.connection import wait as _wait
from typing import Any, Callable, Optional, Sequence

import numpy as np

from .registry import KINDS
from .spec import RunSpec

__all__ = ["Target", "RunSettings", "execute_one", "run_specs", "connect_dask", "DaskConnectionError", "RECORD_KEYS",
           "TIMING_KEYS"]

#: the record keys every run carries, in this order (kind-specific extras follow)
RECORD_KEYS = ("problem", "kind", "params", "transcription", "grid", "attitude", "motion", "nodes", "segments",
               "options", "success", "converged", "status", "message", "objective", "tf", "reference", "reference_source",
               "error", "iterations", "wall_time_s", "solve_time_s", "n_var", "n_con", "jac_nnz", "hess_nnz",
               "jacobian_condition", "max_defect", "final_attitude_error_deg", "final_position_error")
#: keys whose values are timings (the only ones that differ between repeated runs); the refinement
#: passes of a ``history`` carry theirs as ``solve_time`` / ``build_time``
TIMING_KEYS = ("wall_time_s", "solve_time_s", "build_time_s")
HISTORY_TIMING_KEYS = ("solve_time", "build_time")


class DaskConnectionError(RuntimeError):
    """The Dask scheduler could not be reached (message: one line naming the address)."""


@dataclass
class Target:
    """What to build in a worker: ``builder(**params)`` of a given kind.

    Attributes
    ----------
    name : str
    kind : str
    builder : callable
        Module-level function (picklable by reference) for process pools and Dask; a
        closure or a bound object works sequentially and on the local (forked) pool.
    params : dict
    guess : callable or None
        ``guess(problem, spec)`` for ``"ocp"`` runs.
    """

    name: str
    kind: str
    builder: Callable
    params: dict = field(default_factory=dict)
    guess: Optional[Callable] = None

    def build(self):
        return self.builder(**self.params)

    @property
    def params_text(self) -> str:
        return ",".join(f"{k}={v}" for k, v in sorted(self.params.items()))


@dataclass
class RunSettings:
    """Options shared by every run of a sweep.

    Attributes
    ----------
    timeout : float or None
        Seconds per run.  Passed to the solver as its wall-time limit (IPOPT
        ``max_wall_time``: the run ends with that status); on the local pool (used
        whenever a timeout is set without Dask) a run still alive at ``timeout + grace``
        (grace: 20 %, at least 1 s, at most 30 s) is killed and recorded as timed out.
        On Dask only the solver's own limit applies.
    condition_limit : int
        Largest ``max(n_var, n_con)`` for which the dense condition number of the
        constraint Jacobian is computed (0 disables it).
    ipopt_options : dict or None
        Extra solver options.
    keep_trajectory : bool
        Return the node histories (t, x, u) for the overlay plot.
    tolerance : float or None
        ``"ocp"`` runs: solve each with hp mesh refinement to this accuracy
        (``spectraltraj.ocp.solve(..., tolerance=)``); None: on the spec's mesh only.
    max_passes : int
        Refinement passes at most (with ``tolerance``).
    scaling : bool or "auto"
        ``"ocp"`` runs: ``spectraltraj.ocp.solve(..., scaling=)`` (default ``"auto"``).
    """

    timeout: Optional[float] = None
    condition_limit: int = 2500
    ipopt_options: Optional[dict] = None
    keep_trajectory: bool = True
    tolerance: Optional[float] = None
    max_passes: int = 10
    scaling: Any = "auto"

    @property
    def hard_timeout(self) -> Optional[float]:
        if self.timeout is None:
            return None
        return float(self.timeout) + min(max(1.0, 0.2 * float(self.timeout)), 30.0)


def base_record(target: Target, spec: RunSpec) -> dict:
    rec = dict.fromkeys(RECORD_KEYS)
    rec.update(problem=spec.problem, kind=target.kind, params=target.params_text,
               transcription=spec.transcription, grid=spec.grid, attitude=spec.attitude,
               motion=spec.motion, nodes=int(spec.nodes), segments=int(spec.segments),
               options=",".join(f"{k}={v}" for k, v in spec.options), success=False, converged=False)
    return rec


def _jsonable(value):
    """numpy scalars -> Python, non-finite floats -> None (JSON has no NaN/inf)."""
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.ndarray) and value.size == 1:
        return _jsonable(value.reshape(-1)[0])
    return value


def failed(rec: dict, status: str, message: str) -> dict:
    rec.update(success=False, converged=False, status=status, message=message)
    return rec


def execute_one(target: Target, spec: RunSpec, settings: RunSettings) -> tuple[dict, Optional[dict]]:
    """Build the problem, run one spec, return ``(record, trajectory)``; never raises.

    The record is flat and JSON-able (:data:`RECORD_KEYS` first).  ``success`` is the
    runner's verdict (solver converged and, where the kind verifies, verified);
    ``converged`` that the solver converged (it defaults to ``success``): errors and
    plots use the converged runs.  Any exception is recorded as ``status="error"`` with
    ``"ExceptionType: message"``.
    """
    rec = base_record(target, spec)
    traj = None
    t0 = time.perf_counter()
    try:
        problem = target.build()
        runner = KINDS[target.kind].get_runner()
        out, traj = runner(problem, spec, settings, target)
        rec.update(out)
        if "converged" not in out:
            rec["converged"] = bool(rec["success"])
    except Exception as exc:  # recorded, never stops the sweep
        msg = str(exc).strip().splitlines()
        failed(rec, "error", f"{type(exc).__name__}: {msg[0] if msg else ''}".rstrip(": "))
        traj = None
    rec["wall_time_s"] = time.perf_counter() - t0
    rec = {k: _jsonable(v) for k, v in rec.items()}
    if not settings.keep_trajectory:
        traj = None
    return rec, traj


# ----------------------------------------------------------------------------- progress
class _Progress:
    def __init__(self, total: int, quiet: bool, desc: str):
        self.bar = None
        self.n, self.total, self.quiet, self.desc = 0, total, quiet, desc
        if quiet:
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:  # tqdm ships with the [distributed] extra; fall back to plain lines
            return
        self.bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr, leave=False)

    def update(self, rec: dict) -> None:
        self.n += 1
        if self.quiet:
            return
        label = " ".join(str(v) for v in (f"{rec['transcription']}:{rec['grid'] or ''}", rec["attitude"],
                                          rec["motion"], f"N={rec['nodes']}") if v)
        if self.bar is not None:
            self.bar.set_postfix_str(label.strip(), refresh=False)
            self.bar.update(1)
        else:
            print(f"[{self.n}/{self.total}] {label} {'ok' if rec['success'] else rec['status']}",
                  file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ----------------------------------------------------------------------------- local pool
def _child_main(conn, target, spec, settings):
    try:
        result = execute_one(target, spec, settings)
    except BaseException as exc:  # pragma: no cover - execute_one already catches Exception
        rec = base_record(target, spec)
        result = (failed(rec, "error", f"{type(exc).__name__}: {exc}"), None)
    conn.send(result)
    conn.close()


def _mp_context():
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def _run_pool(target, specs, settings, jobs, on_done):
    """Run each spec in its own child process, at most ``jobs`` at a time."""
    ctx = _mp_context()
    pending = list(enumerate(specs))
    live = {}  # conn -> (i, process, deadline)
    results: list = [None] * len(specs)
    hard = settings.hard_timeout

    def finish(i, result):
        results[i] = result
        on_done(result[0])

    try:
        while pending or live:
            while pending and len(live) < jobs:
                i, spec = pending.pop(0)
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child_main, args=(send, target, spec, settings), daemon=True)
                proc.start()
                send.close()
                live[recv] = (i, proc, None if hard is None else time.monotonic() + hard, time.perf_counter())
            now = time.monotonic()
            deadlines = [d for (_, _, d, _) in live.values() if d is not None]
            wait_for = None if not deadlines else max(0.0, min(deadlines) - now)
            ready = _wait(list(live), timeout=wait_for)
            for conn in ready:
                i, proc, _, started = live.pop(conn)
                try:
                    result = conn.recv()
                except (EOFError, OSError):
                    proc.join()
                    rec = base_record(target, specs[i])
                    failed(rec, "crashed", f"worker process died (exit code {proc.exitcode})")
                    rec["wall_time_s"] = time.perf_counter() - started
                    result = (rec, None)
                conn.close()
                proc.join(10.0)
                if proc.is_alive():  # sent its result but does not exit
                    proc.kill()
                    proc.join()
                finish(i, result)
            now = time.monotonic()
            for conn in [c for c, (_, _, d, _) in live.items() if d is not None and d <= now]:
                i, proc, _, started = live.pop(conn)
                proc.terminate()
                proc.join(5.0)
                if proc.is_alive():  # pragma: no cover
                    proc.kill()
                    proc.join()
                conn.close()
                rec = base_record(target, specs[i])
                failed(rec, "timeout", f"killed after {hard:.3g} s (timeout {settings.timeout:.3g} s)")
                rec["wall_time_s"] = time.perf_counter() - started
                finish(i, (rec, None))
    finally:  # interrupted (KeyboardInterrupt, ...): leave no child behind
        for conn, (_, proc, _, _) in live.items():
            proc.kill()
            proc.join()
            conn.close()
    return results


# ----------------------------------------------------------------------------- dask
_BLAS_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def connect_dask(address: str, connect_timeout: float = 5.0, n_workers: int = 2):
    """Connect to a Dask scheduler, or start a LocalCluster for ``address="local"``.

    Parameters
    ----------
    address : str
        ``"tcp://host:port"`` / ``"host:port"``, or ``"local"``: ``n_workers`` single-threaded
        worker processes that start with this process's BLAS/OpenMP thread settings.
    connect_timeout : float
        Seconds to wait for a remote scheduler.

    Returns
    -------
    (distributed.Client, LocalCluster or None)
        Close both when done.

    Raises
    ------
    DaskConnectionError
        The extra is not installed or the scheduler cannot be reached (one line naming the address).
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise DaskConnectionError("--dask needs the optional extra: pip install 'spectraltraj[distributed]'") from None
    if address == "local":
        # Workers start with this process's BLAS/OpenMP thread settings (Dask's default is one
        # thread): dense linear algebra then rounds alike and records match the sequential run
        # to the last bit.
        import dask
        env = {f"distributed.nanny.pre-spawn-environ.{k}": os.environ.get(k, "") for k in _BLAS_ENV}
        with dask.config.set(env):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        return Client(cluster), cluster
    if "://" not in address and ":" not in address:
        raise DaskConnectionError(f"cannot reach Dask scheduler at {address!r}: expected HOST:PORT, "
                                  "tcp://HOST:PORT or 'local'")
    try:
        return Client(address, timeout=f"{connect_timeout}s"), None
    except Exception as exc:  # OSError, TimeoutError, ...
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DaskConnectionError(f"cannot reach Dask scheduler at {address}: {text}") from None


def _run_dask(target, specs, settings, address, on_done, connect_timeout, n_workers):
    if hasattr(address, "submit"):  # an existing Client
        client, cluster = address, None
    else:
        client, cluster = connect_dask(address, connect_timeout, n_workers)
    try:
        from distributed import as_completed
        futures = {client.submit(execute_one, target, spec, settings, pure=False): i
                   for i, spec in enumerate(specs)}
        results: list = [None] * len(specs)
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                results[i] = fut.result()
            except Exception as exc:  # worker lost, unpicklable target, ...
                rec = base_record(target, specs[i])
                failed(rec, "crashed", f"{type(exc).__name__}: {exc}")
                results[i] = (rec, None)
            on_done(results[i][0])
        return results
    finally:
        if client is not address:
            client.close()
            if cluster is not None:
                cluster.close()


def run_specs(target: Target, specs: Sequence[RunSpec], settings: Optional[RunSettings] = None, *,
              jobs: int = 1, dask: Any = None, quiet: bool = True, connect_timeout: float = 5.0,
              n_workers: int = 2) -> list[tuple[dict, Optional[dict]]]:
    """Run all specs, in order of the returned list (whatever the completion order).

    Parameters
    ----------
    target : Target
    specs : sequence of RunSpec
    settings : RunSettings, optional
    jobs : int
        1: sequential in this process (or one child per run when a timeout is set);
        K > 1: at most K child processes at a time.
    dask : str, distributed.Client or None
        Scheduler address (``"tcp://host:8786"``), ``"local"`` for a LocalCluster of
        ``n_workers`` single-threaded worker processes, or an existing Client.
    quiet : bool
        No progress bar.
    connect_timeout : float
        Seconds to wait for a remote scheduler.

    Returns
    -------
    list of (record, trajectory)

    Raises
    ------
    DaskConnectionError
        Before any run, when the scheduler cannot be reached.
    """
    settings = settings or RunSettings()
    jobs = int(jobs)
    if jobs < 1:
        raise ValueError(f"Expected `jobs` >= 1, got {jobs}")
    if dask is not None and jobs != 1:
        raise ValueError("`jobs` and `dask` are exclusive: pass one of them")
    progress = _Progress(len(specs), quiet, target.name)
    try:
        if dask is not None:
            return _run_dask(target, specs, settings, dask, progress.update, connect_timeout, n_workers)
        if jobs > 1 or settings.timeout is not None:
            return _run_pool(target, specs, settings, jobs, progress.update)
        out = []
        for spec in specs:
            out.append(execute_one(target, spec, settings))
            progress.update(out[-1][0])
        return out
    finally:
        progress.close()
