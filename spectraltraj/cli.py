"""The ``spectraltraj`` console script.

Sub-commands are registered by the layers that implement them (slew, periodic,
interp, compare).  User mistakes print one line and exit 2; failed solves exit 1.
"""
from __future__ import annotations

import argparse
import sys


class UsageError(Exception):
    """A user mistake on the command line: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        raise UsageError(message)


#: each sub-command lives in ``spectraltraj/_cli_<name>.py`` with ``register(subparsers)``;
#: ``register`` adds a parser and sets ``func=handler`` (handler(args) -> exit code).
_COMMANDS = ("slew", "periodic", "interp", "compare")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="spectraltraj",
                     description="Pseudo-spectral trajectory planning on the motion manifold.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    import importlib
    for name in _COMMANDS:
        try:
            mod = importlib.import_module(f"spectraltraj._cli_{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"spectraltraj._cli_{name}":
                continue
            raise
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


if __name__ == "__main__":  # pragma: no cover
    # `python -m spectraltraj.cli` loads this file as __main__; dispatch through the package module so
    # that sub-commands raising spectraltraj.cli.UsageError are caught (one class, not two)
    from spectraltraj.cli import main as _main

    sys.exit(_main())
