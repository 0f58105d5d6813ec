"""The ``spectraltraj`` console script (``spectraltraj.cli:main``, ``python -m spectraltraj``).

One module per sub-command (``slew``, ``periodic``, ``interp``, ``compare``, ``motion`` in this
package), listed in :func:`_commands`; this module holds ``main``, the parser and the helpers
they share.
User mistakes print one line and exit 2; failed solves exit 1.
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys


class UsageError(Exception):
    """A user mistake on the command line: printed as one line, exit code 2."""


def parse_floats(text, option, sizes=None):
    """Comma-separated finite numbers of an option; ``sizes`` lists the admissible counts.

    Returns
    -------
    list of float
    """
    try:
        vals = [float(v) for v in str(text).replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise UsageError(f"{option} expects comma-separated numbers, got {text!r}") from None
    if sizes is not None and len(vals) not in sizes:
        raise UsageError(f"{option} expects {' or '.join(map(str, sizes))} values, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{option} values must be finite, got {text!r}")
    return vals


def parse_int(text, option, minimum=1, maximum=None):
    """An integer option value within ``[minimum, maximum]``."""
    try:
        val = int(str(text))
    except ValueError:
        raise UsageError(f"{option} expects an integer, got {text!r}") from None
    if val < minimum:
        raise UsageError(f"{option} must be >= {minimum}, got {val}")
    if maximum is not None and val > maximum:
        raise UsageError(f"{option} must be <= {maximum}, got {val}")
    return val


def jsonable(obj):
    """Nested dicts/lists/arrays of numpy values -> plain JSON types; non-finite floats -> None."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def write_json(path, record, option="--json") -> None:
    """Write a JSON record; an unwritable path is a usage error naming ``option``."""
    import json
    try:
        with open(path, "w") as fh:
            json.dump(record, fh, indent=2)
    except OSError as exc:
        raise UsageError(f"cannot write {option} {path}: {exc.strerror}") from None


def check_output(path, option, *, directory=False, make_parents=False, figure=False):
    """Fail fast, before any solve, when an output path cannot be written.

    Nothing is left behind: a missing file (or the first missing directory) is created as a
    probe and removed again; an existing file is neither opened nor changed.

    Parameters
    ----------
    path : str or None
        The user's path (None: option not given, nothing to check).
    option : str
        The option's name for the message, e.g. ``"--json"``.
    directory : bool
        The path names a directory (e.g. ``--plot-dir``) rather than a file.
    make_parents : bool
        The writer creates missing parent directories itself.
    figure : bool
        The file is written by matplotlib: its extension, if any, must be a supported format.

    Raises
    ------
    UsageError
        Empty path, a missing parent directory (unless ``make_parents``), a file where a
        directory is needed (or the reverse), an unsupported figure format, or a failed probe.
    """
    if path is None:
        return
    if not str(path).strip():
        raise UsageError(f"{option} needs a non-empty path")
    p = pathlib.Path(path)
    if figure and p.suffix:
        from matplotlib.backend_bases import FigureCanvasBase
        formats = FigureCanvasBase.get_supported_filetypes()
        if p.suffix[1:].lower() not in formats:
            raise UsageError(f"{option} {path}: unsupported figure format {p.suffix!r}; "
                             f"valid: {', '.join(sorted(formats))}")
    if p.exists():
        if p.is_dir() != directory:
            raise UsageError(f"cannot write {option} {path}: "
                             + ("not a directory" if directory else "is a directory"))
        if not os.access(p, os.W_OK):
            raise UsageError(f"cannot write {option} {path}: permission denied")
        return
    first = p  # the first missing component, created and removed as a probe
    while not first.parent.exists():
        if not make_parents:
            raise UsageError(f"cannot write {option} {path}: directory {p.parent} does not exist")
        first = first.parent
    if not first.parent.is_dir():
        raise UsageError(f"cannot write {option} {path}: {first.parent} is not a directory")
    try:
        if first == p and not directory:
            with open(p, "x"):
                pass
            p.unlink()
        else:
            first.mkdir()
            first.rmdir()
    except OSError as exc:
        raise UsageError(f"cannot write {option} {path}: {exc.strerror or exc}") from None


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        raise UsageError(message)


def _commands():
    """The sub-command registry, in ``--help`` order.

    Each entry is a module ``spectraltraj/cli/<name>.py`` whose ``register(subparsers)`` adds
    its parser and sets ``func=handler`` (``handler(args) -> exit code``, may raise
    :class:`UsageError`).  Imported here rather than at the top because those modules import
    the helpers above from ``spectraltraj.cli``.
    """
    from . import compare, interp, motion, periodic, slew

    return (
        slew,
        periodic,
        interp,
        compare,
        motion,
        # a new sub-command: spectraltraj/cli/<name>.py, a line here, its name in the import
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="spectraltraj",
                     description="Pseudo-spectral trajectory planning on the motion manifold.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for mod in _commands():
        mod.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "command", None) is None:
            parser.print_help()
            return 0
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(f"spectraltraj: error: {exc}", file=sys.stderr)
        return 2
