"""The record returned by every ``verify()``: :class:`Verification`.

Both the optimal-control :class:`~spectraltraj.ocp.solution.Solution` and the harmonic-balance
:class:`~spectraltraj.periodic.solution.PeriodicSolution` check a solution the same way --
re-integration of the dynamics with DOP853 from the solution's own states, piece by piece --
and report it in one typed record.  It is also a read-only mapping of its field names, so
``v["max_defect"]`` and ``dict(v)`` work as they did for the former plain dicts.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Optional

import numpy as np

__all__ = ["Verification"]


@dataclass(frozen=True, eq=False)
class Verification(Mapping):
    """Result of re-integrating a solution.

    Attributes
    ----------
    success : bool
        The integrator succeeded on every piece (and, where a tolerance is given, every
        defect is within it).
    max_defect : float
        Largest mismatch between the re-integrated and the solution's states (``inf`` when
        the integration failed).
    segment_errors : ndarray, shape (S,)
        Per integrated piece: the largest (relative, for the optimal-control solutions)
        defect of that piece.
    rtol : float
        Relative (and absolute) tolerance of DOP853.
    method : str
        ``"DOP853"``.
    tolerance : float or None
        The bound ``max_defect`` was judged against (periodic: ``verify_tol`` of the method).
    max_attitude_defect_deg : float or None
        Largest attitude difference at the nodes (problems with attitudes/poses).
    max_position_defect : float or None
        Largest position difference at the nodes (poses).
    final_state_error : float or None
        Re-integrated final state against the prescribed final values (optimal control).
    final_attitude_error_deg : float or None
    final_position_error : float or None
    closure_defect : float or None
        Periodic solutions: the mismatch at the pieces' ends, the last against the start
        (``= max_defect``).
    reason : str or None
        Why ``success`` is False.

    Examples
    --------
    >>> v = Verification(success=True, max_defect=1e-12, segment_errors=np.array([1e-12]), rtol=1e-12)
    >>> v["max_defect"], v.success, sorted(v)[:3]
    (1e-12, True, ['closure_defect', 'final_attitude_error_deg', 'final_position_error'])
    """

    success: bool
    max_defect: float
    segment_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rtol: float = 1e-10
    method: str = "DOP853"
    tolerance: Optional[float] = None
    max_attitude_defect_deg: Optional[float] = None
    max_position_defect: Optional[float] = None
    final_state_error: Optional[float] = None
    final_attitude_error_deg: Optional[float] = None
    final_position_error: Optional[float] = None
    closure_defect: Optional[float] = None
    reason: Optional[str] = None

    # read-only mapping over the field names
    def __getitem__(self, key):
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    @classmethod
    def _names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))

    def to_dict(self) -> dict:
        """JSON-ready copy (arrays as lists)."""
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.items()}
