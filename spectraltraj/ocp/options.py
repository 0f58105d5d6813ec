"""IPOPT options shared by every solver of the package (optimal control and periodic orbits):
validation of the user's ``ipopt_options`` and the merge over a solver's defaults."""
from __future__ import annotations

from typing import Optional

__all__ = ["merge_ipopt_options"]


def merge_ipopt_options(defaults: dict, ipopt_options: Optional[dict] = None, *, extra: Optional[dict] = None,
                        verbose: bool = False) -> dict:
    """``defaults``, then ``extra`` (e.g. warm-start settings), then the user's ``ipopt_options``,
    key by key (user keys win); ``verbose`` sets ``print_level`` 5 unless the user gave one.

    Parameters
    ----------
    defaults : dict
        The solver's IPOPT defaults (without the ``ipopt.`` prefix).
    ipopt_options : dict, optional
        The user's options: a dict with string keys (``"ipopt.tol"`` and ``"tol"`` both accepted).
    extra : dict, optional
    verbose : bool

    Returns
    -------
    dict
        Options for ``casadi.nlpsol(..., {"ipopt": opts})``.

    Examples
    --------
    >>> merge_ipopt_options({"tol": 1e-10, "print_level": 0}, {"ipopt.max_iter": 5})
    {'tol': 1e-10, 'print_level': 0, 'max_iter': 5}
    >>> merge_ipopt_options({}, [("tol", 1)])
    Traceback (most recent call last):
    ...
    ValueError: Expected `ipopt_options` to be a dict, got list
    """
    opts = dict(defaults)
    if extra:
        opts.update(extra)
    if verbose:
        opts["print_level"] = 5
    if ipopt_options is not None:
        if not isinstance(ipopt_options, dict):
            raise ValueError(f"Expected `ipopt_options` to be a dict, got {type(ipopt_options).__name__}")
        for k, v in ipopt_options.items():
            if not isinstance(k, str) or not k:
                raise ValueError(f"Expected `ipopt_options` keys to be option names (str), got {k!r}")
            opts[k[len("ipopt."):] if k.startswith("ipopt.") else k] = v
    return opts
