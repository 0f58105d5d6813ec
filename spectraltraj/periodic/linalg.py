"""Linear algebra of the harmonic-balance Newton solver: Fourier operators on M points,
CasADi-to-scipy conversion and LU / least-squares solves (single-threaded BLAS)."""
from __future__ import annotations

import contextlib
import ctypes
import functools
import warnings

import casadi as ca
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from spectraltraj.basis import Fourier

__all__ = ["to_csc", "sparse_solve"]


def to_csc(J) -> sp.csc_matrix:
    """scipy CSC copy of a CasADi sparse matrix (DM)."""
    nr, nc = J.shape
    colptr, row = J.sparsity().get_ccs()
    return sp.csc_matrix((np.asarray(J.nonzeros(), float), np.asarray(row), np.asarray(colptr)), shape=(nr, nc))


@functools.lru_cache(maxsize=1)
def _openblas_local_threads():
    """``openblas_set_num_threads_local`` of the OpenBLAS bundled with scipy (thread-local
    setting, OpenBLAS >= 0.3.27), or None when it is not available."""
    import glob
    import os
    import scipy
    try:
        for path in glob.glob(os.path.join(os.path.dirname(scipy.__file__) + ".libs", "libscipy_openblas*.so")):
            fn = ctypes.CDLL(path).openblas_set_num_threads_local
            fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_int]
            return fn
    except (OSError, AttributeError):
        pass
    return None


@contextlib.contextmanager
def _single_blas_thread():
    """Run scipy's LAPACK single-threaded in this thread: the harmonic-balance matrices are
    small, and OpenBLAS threads on a loaded machine cost 10-100x in the worst case."""
    fn = _openblas_local_threads()
    prev = fn(1) if fn is not None else None
    try:
        yield
    finally:
        if fn is not None:
            fn(prev)


def sparse_solve(J, b) -> np.ndarray:
    """Solve ``J x = b``: LU for square nonsingular ``J`` (dense LAPACK for an ndarray,
    SuperLU for a sparse matrix), least squares otherwise.

    Sparse LU keeps large solves free of BLAS threading, which matters on shared machines;
    small, nearly dense harmonic-balance Jacobians are faster with dense LU."""
    if isinstance(J, np.ndarray) and J.ndim == 2 and J.shape[0] == J.shape[1]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                with _single_blas_thread():
                    x = sla.lu_solve(sla.lu_factor(J, check_finite=False), np.asarray(b, float), check_finite=False)
            if np.all(np.isfinite(x)):
                return x
        except (sla.LinAlgWarning, ValueError, np.linalg.LinAlgError):
            pass
        return np.linalg.lstsq(J, b, rcond=None)[0]
    J = sp.csc_matrix(J)
    if J.shape[0] == J.shape[1]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", spla.MatrixRankWarning)
                x = spla.splu(J).solve(np.asarray(b, float))
            if np.all(np.isfinite(x)):
                return x
        except (RuntimeError, spla.MatrixRankWarning, ValueError):
            pass
    return np.linalg.lstsq(J.toarray(), b, rcond=None)[0]


@functools.lru_cache(maxsize=32)
def _fourier_D(M: int):
    """``(D^, casadi.DM(D^.T))`` of the 2 pi-periodic Fourier basis on M points."""
    D = Fourier(M, period=2 * np.pi).D
    return D, ca.DM(D.T)


@functools.lru_cache(maxsize=32)
def _fourier_B(M: int):
    """``(B^, casadi.DM(B^.T))``: the periodic integration operator on M points."""
    B = Fourier(M, period=2 * np.pi).B
    return B, ca.DM(B.T)
