"""Run specifications: one point of a sweep (problem x transcription x grid x attitude x motion x N).

A :class:`RunSpec` is small, hashable and picklable, so it can be shipped to a
process pool or a Dask worker, which rebuilds the problem from it.
"""
from __future__ import annotations

import ast
from dataclasses import asdict, dataclass, field
from typing import Any, Iterable, Optional

__all__ = ["RunSpec", "parse_transcriptions", "parse_params", "parse_int_list", "parse_name_list"]


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes
    ----------
    problem : str
        Problem name (registry name or the user problem's name), for reports.
    transcription : str
        Transcription / scheme name, e.g. ``"lagrange"``, ``"birkhoff"``, ``"matrix"``, ``"fourier"``.
    grid : str or None
        Grid / basis name, e.g. ``"cgl"``, ``"lgl"``, ``"chebyshev"`` (None when not applicable).
    attitude : str or None
        Attitude representation (``"quaternion"|"matrix"|"velocity"``) or None.
    nodes : int
        Resolution: nodes per segment, grid points or Fourier points.
    segments : int
        Number of mesh segments (1 for a global method).
    options : tuple of (str, value)
        Extra keyword options for the transcription (sorted, hashable), e.g. ``(("free_knots", True),)``.
    index : int
        Position in the sweep (records keep this order).
    motion : str or None
        Motion representation of the problem's poses (SE(3) bodies), one of
        :data:`spectraltraj.ocp.MOTIONS` (``"quaternion+position"``, ``"dualquat"``, ``"matrix"``...),
        or None for problems without a pose.  Last, so that positional construction keeps working.
    """

    problem: str
    transcription: str
    grid: Optional[str]
    attitude: Optional[str]
    nodes: int
    segments: int = 1
    options: tuple = field(default_factory=tuple)
    index: int = 0
    motion: Optional[str] = None

    @property
    def label(self) -> str:
        """Line label in plots: ``transcription:grid[/attitude][/motion][ xS]``."""
        out = self.transcription + (f":{self.grid}" if self.grid else "")
        if self.attitude:
            out += f"/{self.attitude}"
        if self.motion:
            out += f"/{self.motion}"
        if self.segments != 1:
            out += f" x{self.segments}"
        for k, v in self.options:
            out += f" {k}={v}"
        return out

    def option_dict(self) -> dict:
        return dict(self.options)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["options"] = dict(self.options)
        return d


def _literal(text: str) -> Any:
    """``"1.5"`` -> 1.5, ``"true"`` -> True, ``"[1,2]"`` -> [1, 2], anything else stays a string."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_params(items: Optional[Iterable[str]]) -> dict:
    """Parse ``["K=V", ...]`` into a dict, values read as Python literals when possible.

    Raises
    ------
    ValueError
        When an item has no ``=`` or an empty key.
    """
    out: dict = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"Expected `--param` as KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        key = key.strip().replace("-", "_")
        if not key:
            raise ValueError(f"Expected `--param` as KEY=VALUE with a non-empty KEY, got {item!r}")
        out[key] = _literal(value)
    return out


def parse_name_list(text, name: str) -> list[str]:
    """``"a,b, c"`` (or a list) -> ``["a", "b", "c"]``; ValueError when empty."""
    if isinstance(text, str):
        items = [s.strip() for s in text.split(",")]
    else:
        items = [str(s).strip() for s in text]
    items = [s for s in items if s]
    if not items:
        raise ValueError(f"Expected `{name}` to list at least one name, got {text!r}")
    return items


def parse_int_list(text, name: str) -> list[int]:
    """``"16,32,64"`` (or a list of ints) -> ``[16, 32, 64]``; ValueError on non-integers or < 1."""
    items = parse_name_list(text, name) if isinstance(text, str) else list(text)
    out = []
    for s in items:
        try:
            v = int(s)
            if float(s) != v:
                raise ValueError
        except (TypeError, ValueError):
            raise ValueError(f"Expected `{name}` to be positive integers, got {s!r}") from None
        if v < 1:
            raise ValueError(f"Expected `{name}` to be positive integers, got {v}")
        out.append(v)
    if not out:
        raise ValueError(f"Expected `{name}` to list at least one integer")
    return out


def parse_transcriptions(items, valid: dict, default_grid: dict) -> list[tuple[str, Optional[str], tuple]]:
    """Parse transcription specs ``NAME[:GRID][:KEY=VALUE...]``.

    Parameters
    ----------
    items : str or sequence of str
        Comma-separated string or list, e.g. ``"birkhoff:cgl,lagrange:lgl"``.
    valid : dict
        ``{name: tuple of valid grids}`` (an empty tuple: the name takes no grid).
    default_grid : dict
        ``{name: grid}`` used when ``GRID`` is omitted.

    Returns
    -------
    list of (name, grid, options)

    Raises
    ------
    ValueError
        Naming the unknown transcription or grid and listing the valid ones, or a grid given
        to a transcription that takes none (a local method such as ``hermite-simpson:lgl``).
    """
    out = []
    for item in parse_name_list(items, "transcriptions"):
        parts = item.split(":")
        name, rest = parts[0].strip().lower(), parts[1:]
        if name not in valid:
            raise ValueError(f"unknown transcription {name!r}; valid: {', '.join(sorted(valid))}")
        grid = default_grid.get(name)
        options = {}
        grids = valid[name]
        for part in rest:
            if "=" in part:
                k, v = part.split("=", 1)
                options[k.strip().replace("-", "_")] = _literal(v)
            elif part.strip():
                grid = part.strip().lower()
                if not grids:
                    raise ValueError(f"transcription {name!r} takes no grid (its points are fixed); "
                                     f"drop ':{part.strip()}' from {item!r}")
        if grids and grid not in grids:
            raise ValueError(f"unknown grid {grid!r} for transcription {name!r}; valid: {', '.join(grids)}")
        if not grids:
            grid = None
        out.append((name, grid, tuple(sorted(options.items()))))
    return out
