"""Sweep results: errors against a reference, the Markdown table, the JSON file."""
from __future__ import annotations

import json
import math
import os
import pathlib
import re
import tempfile
from typing import Optional, Sequence

from .execute import HISTORY_TIMING_KEYS, TIMING_KEYS
from .spec import RunSpec

__all__ = ["SweepResult", "attach_errors", "markdown_table", "write_json", "strip_timings"]


def strip_timings(record: dict) -> dict:
    """The record without its timing keys, also those of its refinement ``history`` (what must
    agree between repeated runs)."""
    out = {k: v for k, v in record.items() if k not in TIMING_KEYS}
    if isinstance(out.get("history"), list):
        out["history"] = [{k: v for k, v in h.items() if k not in HISTORY_TIMING_KEYS} if isinstance(h, dict)
                          else h for h in out["history"]]
    return out


def _converged(r: dict) -> bool:
    return bool(r.get("converged", r.get("success")))


def attach_errors(records: list[dict], specs: Sequence[RunSpec], reference: Optional[float] = None,
                  problem_reference: Optional[float] = None) -> tuple[Optional[float], Optional[str]]:
    """Fill ``reference``, ``reference_source`` and ``error = |objective - reference|`` in place.

    The reference is, in this order: ``reference`` (source ``"given"``), the problem's
    known optimum (``"problem"``), or the objective of the finest converged run
    (largest ``nodes * segments``, first in sweep order on ties; source
    ``"finest: <label> N=<nodes>"``).  Records whose runner already set ``error``
    (interpolation errors against the exact field) keep it.  Runs whose solver did not
    converge get ``error = None``.

    Returns
    -------
    (reference, source)
    """
    if reference is not None:
        ref, source = float(reference), "given"
    elif problem_reference is not None:
        ref, source = float(problem_reference), "problem"
    else:
        ok = [i for i, r in enumerate(records) if _converged(r) and r.get("objective") is not None]
        if ok:
            best = max(ok, key=lambda i: (records[i]["nodes"] * records[i]["segments"], -i))
            ref = float(records[best]["objective"])
            source = f"finest: {specs[best].label} N={specs[best].nodes}"
        else:
            ref, source = None, None
    for r in records:
        if r.get("error") is not None:  # set by the runner (e.g. against an exact field)
            continue
        r["reference"], r["reference_source"] = ref, source
        if ref is not None and _converged(r) and r.get("objective") is not None:
            r["error"] = abs(float(r["objective"]) - ref)
    return ref, source


def _fmt(value, key: str) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if key in ("objective", "tf", "reference"):
            return f"{value:.8g}"
        if key.endswith("_s"):
            return f"{value:.3g}"
        if key in ("error", "max_defect", "jacobian_condition", "final_position_error", "error_estimate",
                   "tolerance") or key.startswith("E_"):
            return f"{value:.2e}"
        return f"{value:.4g}"
    return str(value).replace("|", "\\|")


#: (record key, column title) of the Markdown table, in order; empty columns are dropped, and the
#: ``problem`` column is shown only when the records come from several problems
TABLE_COLUMNS = (("problem", "problem"), ("transcription", "transcription"), ("grid", "grid"),
                 ("attitude", "attitude"), ("motion", "motion"), ("nodes", "N"), ("segments", "seg"),
                 ("intervals", "K"), ("options", "options"), ("status", "status"),
                 ("objective", "objective"), ("error", "error"), ("error_estimate", "err est"),
                 ("passes", "passes"), ("E_R", "E_R"), ("E_omega", "E_omega"),
                 ("E_r", "E_r"), ("E_v", "E_v"), ("iterations", "iter"), ("wall_time_s", "wall [s]"),
                 ("n_var", "n_var"), ("n_con", "n_con"), ("jac_nnz", "jac nnz"), ("hess_nnz", "hess nnz"),
                 ("jacobian_condition", "cond(J)"), ("max_defect", "max defect"),
                 ("final_attitude_error_deg", "att err [deg]"), ("final_position_error", "pos err"))


def markdown_table(records: Sequence[dict], columns=TABLE_COLUMNS) -> str:
    """A Markdown table of the records (columns that are empty in every record are left out, and
    the ``problem`` column when all records are of one problem)."""
    several = len({r.get("problem") for r in records}) > 1
    cols = [(k, t) for k, t in columns if any(r.get(k) not in (None, "") for r in records)
            and (k != "problem" or several)]
    lines = ["| " + " | ".join(t for _, t in cols) + " |",
             "|" + "|".join("---" for _ in cols) + "|"]
    for r in records:
        cells = []
        for k, _ in cols:
            if k == "status" and not r.get("success"):
                msg = r.get("message")
                cells.append(_fmt(f"FAILED {r.get('status')}" + (f": {msg}" if msg else ""), k))
            else:
                cells.append(_fmt(r.get(k), k))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_json(path, records: Sequence[dict]) -> pathlib.Path:
    """Write ``{"runs": records}`` atomically (a temporary file renamed into place)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"runs": list(records)}, indent=1, allow_nan=False)
    fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text + "\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


class SweepResult:
    """The outcome of :func:`spectraltraj.compare.compare`.

    Attributes
    ----------
    runs : list of dict
        One flat JSON-able record per spec, in sweep order.
    specs : list of RunSpec
    trajectories : list of (dict or None)
        Node histories ``t, x, u`` per run (None for failed runs or kinds without them).
    reference : float or None
    reference_source : str or None
    kind : str
        ``"mixed"`` for a combined result over problems of different kinds.
    objective_name : str
    parts : list of SweepResult
        One result per problem (``[self]`` for a single-problem sweep); each record
        carries its own ``reference``.
    """

    def __init__(self, runs, specs, trajectories, reference, reference_source, kind, objective_name,
                 parts=None):
        self.runs = list(runs)
        self.specs = list(specs)
        self.trajectories = list(trajectories)
        self.reference = reference
        self.reference_source = reference_source
        self.kind = kind
        self.objective_name = objective_name
        self.parts = [self] if parts is None else list(parts)

    @classmethod
    def combine(cls, parts: Sequence["SweepResult"]) -> "SweepResult":
        """One result over several problems' sweeps (in order; ``parts`` keeps them).

        ``reference``, ``reference_source``, ``kind`` and ``objective_name`` are the parts'
        when they all agree, else None, ``"per problem"``, ``"mixed"``, ``"objective"``.
        """
        parts = list(parts)
        if len(parts) == 1:
            return parts[0]

        def common(attr, other):
            values = {getattr(p, attr) for p in parts}
            return values.pop() if len(values) == 1 else other

        refs = {(p.reference, p.reference_source) for p in parts}
        ref, source = refs.pop() if len(refs) == 1 else (None, "per problem")
        return cls([r for p in parts for r in p.runs], [s for p in parts for s in p.specs],
                   [t for p in parts for t in p.trajectories], ref, source,
                   common("kind", "mixed"), common("objective_name", "objective"), parts=parts)

    def __len__(self) -> int:
        return len(self.runs)

    def __repr__(self) -> str:
        ok = sum(bool(r["success"]) for r in self.runs)
        conv = sum(_converged(r) for r in self.runs)
        return (f"SweepResult({len(self.runs)} runs, {ok} succeeded, {conv} converged, "
                f"reference={self.reference})")

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.runs if not r["success"]]

    def best(self) -> Optional[int]:
        """Index of the most accurate converged run (smallest error; the finest on ties or no errors)."""
        ok = [i for i, r in enumerate(self.runs) if _converged(r)]
        if not ok:
            return None
        def key(i):
            r = self.runs[i]
            err = r.get("error")
            return (math.inf if err is None else err, -r["nodes"] * r["segments"], i)
        return min(ok, key=key)

    def table(self) -> str:
        """Markdown table of all runs."""
        return markdown_table(self.runs)

    def to_dict(self) -> dict:
        return {"runs": list(self.runs)}

    def to_json(self, path) -> pathlib.Path:
        """Write ``{"runs": [...]}`` to ``path`` (atomically)."""
        return write_json(path, self.runs)

    def plot(self, directory, fmt: str = "png") -> list[pathlib.Path]:
        """Write the comparison figures into ``directory``; returns their paths.

        A sweep over several problems writes each problem's figures into
        ``directory/<problem>/``.  See :func:`spectraltraj.compare.plots.plot_sweep`.
        """
        from .plots import plot_sweep
        if len(self.parts) == 1:
            return plot_sweep(self, directory, fmt=fmt)
        out = []
        for part in self.parts:
            name = part.specs[0].problem if part.specs else "problem"
            out += plot_sweep(part, pathlib.Path(directory) / re.sub(r"[^\w+-]", "_", name), fmt=fmt)
        return out
