"""Symmetric positive definite banded solves (the sampled-motion fit), compiled.

``solveh_banded(H, rhs)`` is ``scipy.linalg.solveh_banded(H, rhs)`` (upper band storage,
H[u + i - j, j] = A[i, j]): by banded.c (LAPACK's unblocked band Cholesky, dpbtf2, and its
two triangular solves, the same operations) compiled once and cached beside the kernels,
or, without a C compiler, by scipy itself. Why not scipy always: importing scipy.linalg
costs 0.2-0.5 s at every start of ``ul-inverse solve``, most of what a solve of a 10 s
motion takes; and its call on the 50 000 unknowns of 10 000 samples costs more than the
factorization. A matrix that is not positive definite raises ``numpy.linalg.LinAlgError``
(as scipy's), and the caller solves another way.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
from pathlib import Path

import numpy as np

_SOURCE = Path(__file__).with_name('banded.c')
MAX_BAND = 64         # banded.c's bound on the half bandwidth (its row buffer)
_LIB: list = []       # [library or None], loaded once per process


def _library():
    if _LIB:
        return _LIB[0]
    lib = None
    if os.environ.get('UL_INVERSE_NO_COMPILE') != '1':
        from .kernel import CFLAGS, _compiler, build_library
        cc = _compiler()
        if cc is not None:
            text = _SOURCE.read_text()
            key = hashlib.sha256((text + ' '.join(CFLAGS)).encode()).hexdigest()[:24]
            try:
                path = build_library(cc, f'banded-{key}', lambda: text, 'the banded solver')
                lib = ctypes.CDLL(str(path))
                dp = ctypes.POINTER(ctypes.c_double)
                lib.ul_pb_solve.argtypes = [ctypes.c_int, ctypes.c_int, dp, dp]
                lib.ul_pb_solve.restype = ctypes.c_int
            except (RuntimeError, OSError):
                lib = None
    _LIB.append(lib)
    return lib


def solveh_banded(H: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x of A x = rhs, A symmetric positive definite in upper band storage H (u + 1, n)."""
    H = np.asarray(H, dtype=float)
    lib = _library()
    kd, n = H.shape[0] - 1, H.shape[1]
    if lib is None or kd >= MAX_BAND:
        from scipy.linalg import solveh_banded as scipy_solveh_banded
        return scipy_solveh_banded(H, rhs)
    ab = np.ascontiguousarray(H.T)              # column j: ab[j, kd + i - j] = A[i, j]
    x = np.array(rhs, dtype=float, order='C')
    if x.shape != (n,):
        raise ValueError(f'rhs of shape {x.shape} for a band of {n} columns')
    dp = ctypes.POINTER(ctypes.c_double)
    info = lib.ul_pb_solve(n, kd, ab.ctypes.data_as(dp), x.ctypes.data_as(dp))
    if info:
        raise np.linalg.LinAlgError(f'{info}-th leading minor not positive definite')
    return x
