"""Figures of a sweep: error vs N, error vs wall time, conditioning vs N, histories.

Every figure groups the runs by everything but the resolution (one line per
``transcription:grid/attitude``); only runs whose solver converged (``converged``) with a
positive value are drawn on the logarithmic axes.  matplotlib is imported here only.
"""
from __future__ import annotations

import pathlib
from collections import OrderedDict

import numpy as np

__all__ = ["plot_sweep", "group_runs"]


def group_runs(result) -> "OrderedDict[str, list[int]]":
    """``{line label: [run indices sorted by N]}`` in first-appearance order."""
    groups: OrderedDict = OrderedDict()
    for i, spec in enumerate(result.specs):
        groups.setdefault(spec.label, []).append(i)
    for label in groups:
        groups[label].sort(key=lambda i: (result.specs[i].nodes, i))
    return groups


def _series(result, idx, xkey, ykey):
    xs, ys = [], []
    for i in idx:
        r = result.runs[i]
        x, y = r.get(xkey), r.get(ykey)
        if r.get("converged", r["success"]) and x is not None and y is not None and y > 0 and x > 0:
            xs.append(x)
            ys.append(y)
    return np.asarray(xs, float), np.asarray(ys, float)


def _line_plot(result, path, xkey, ykey, xlabel, ylabel, title, logx=True, linestyle="-o"):
    """One line per group of ``ykey`` against ``xkey`` (log y; log x when ``logx``)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    drawn = 0
    for label, idx in group_runs(result).items():
        x, y = _series(result, idx, xkey, ykey)
        if x.size:
            ax.plot(x, y, linestyle, label=label, ms=4)
            drawn += 1
    ax.set_yscale("log")
    if logx:
        ax.set_xscale("log", base=2 if xkey == "nodes" else 10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    nfail = sum(not r.get("converged", r["success"]) for r in result.runs)
    ax.set_title(title + (f"  ({nfail} unconverged runs not shown)" if nfail else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no converged run with a positive value", ha="center", va="center",
                transform=ax.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _histories(result, path):
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    best = result.best()
    if best is None or result.trajectories[best] is None:
        return None
    tb = result.trajectories[best]
    series = [("x", j, name) for j, name in enumerate(tb["state_names"])]
    if tb.get("u") is not None:
        series += [("u", j, name) for j, name in enumerate(tb["control_names"])]
    ncol = 3 if len(series) > 4 else max(1, min(2, len(series)))
    nrow = int(np.ceil(len(series) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 2.6 * nrow), squeeze=False, sharex=True)
    for k, (block, j, name) in enumerate(series):
        ax = axes.flat[k]
        for i, tr in enumerate(result.trajectories):
            if tr is None or i == best or tr.get(block) is None or not result.runs[i].get("converged"):
                continue
            ax.plot(tr["t"], tr[block][:, j], "-", color="0.6", lw=0.8, alpha=0.6)
        ax.plot(tb["t"], tb[block][:, j], "-", color="C0", lw=1.8)
        ax.set_title(name, fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(series):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("t")
    spec = result.specs[best]
    fig.suptitle(f"best run {spec.label} N={spec.nodes} (blue) over the other converged runs (grey)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _interp_errors(result, path):
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    keys = [k for k in ("E_R", "E_omega", "E_r", "E_v") if any(r.get(k) for r in result.runs)]
    if not keys:
        return None
    fig, axes = plt.subplots(1, len(keys), figsize=(4.0 * len(keys), 3.6), squeeze=False)
    for ax, key in zip(axes[0], keys):
        for label, idx in group_runs(result).items():
            x, y = _series(result, idx, "nodes", key)
            if x.size:
                ax.loglog(x, y, "-o", ms=3, label=label)
        ax.set_title(key)
        ax.set_xlabel("N")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(result, directory, fmt: str = "png") -> list[pathlib.Path]:
    """Write the figures of a sweep into ``directory`` (created if needed).

    Files: ``error_vs_nodes``, ``error_vs_time`` (the cost-accuracy front),
    against the solver's wall time (the run's when the kind has none),
    ``conditioning_vs_nodes`` (when condition numbers were computed), ``histories``
    (state/control node histories of the best run over the others, for kinds with
    trajectories), ``errors_vs_nodes`` (the four paper measures, interpolation).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    if fmt not in ("png", "pdf", "svg"):
        raise ValueError(f"Expected `fmt` to be png, pdf or svg, got {fmt!r}")
    out_dir = pathlib.Path(directory)
    out_dir.mkdir(parents=True, exist_ok=True)
    from .registry import KINDS
    xlabel = KINDS[result.kind].resolution if result.kind in KINDS else "N"
    if result.kind == "interp":
        err_label = "E_R (rotation error, eq. 67a)"
    else:
        err_label = "error" + (f" |{result.objective_name} - reference|" if result.reference is not None else "")
    if any(r.get("solve_time_s") for r in result.runs):
        tkey, tlabel = "solve_time_s", "solver wall time [s]"
    else:
        tkey, tlabel = "wall_time_s", "wall time of the run [s]"
    paths = [
        _line_plot(result, out_dir / f"error_vs_nodes.{fmt}", "nodes", "error", xlabel,
                   err_label, "error vs N"),
        _line_plot(result, out_dir / f"error_vs_time.{fmt}", tkey, "error", tlabel,
                   err_label, "error vs wall time (cost-accuracy front)"),
    ]
    if any(r.get("jacobian_condition") for r in result.runs):
        paths.append(_line_plot(result, out_dir / f"conditioning_vs_nodes.{fmt}", "nodes",
                                "jacobian_condition", xlabel,
                                "cond(constraint Jacobian)", "conditioning vs N"))
    if any(t is not None for t in result.trajectories):
        paths.append(_histories(result, out_dir / f"histories.{fmt}"))
    if result.kind == "interp":
        paths.append(_interp_errors(result, out_dir / f"errors_vs_nodes.{fmt}"))
    return [pathlib.Path(p) for p in paths if p is not None]
