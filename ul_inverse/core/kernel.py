"""The compiled window kernel: N Newton-solved BDF steps of the DAE in one call.

The residual and Jacobian of ``symbolic.Symbolic.f_step`` are generated as C by CasADi,
compiled together with ``kernel_driver.c`` (the Newton loop, LU, BDF history, predictor,
feasibility margins) into a shared library, and called through ctypes once per window.
The library depends only on the model's structure (parameter values are an input), is
cached on disk under a digest of what its source is made of (``structure_key``: the
model's expressions and the generating code, so a cached library is found without
generating its source), and built at most once per machine (``kernel_build``).

Without a C compiler (or with UL_INVERSE_NO_COMPILE=1) the same loop runs in Python over
CasADi's virtual machine (``kernel_twin.window_python``): the same results, about 30x
slower.

Each step is solved by chord (simplified) Newton by default: one Jacobian and LU per step
(at the predictor), the further iterations with the residual alone; a step where that does
not contract fast is redone by full Newton (kernel_driver.c has the argument).
For models with q' = v (A = I) the chord's linear systems are solved with v eliminated
(dv = R_kin + a dq: an LU of 2n + 2m rows instead of 3n + 2m; kernel_driver.c,
UL_CHORD_REDUCED); ``newton='chord-dense'`` keeps the LU of the whole system.
``newton='full'`` (or UL_INVERSE_NEWTON=full) selects full Newton, a Jacobian and an LU per
iteration: the same solutions to rounding (benchmarks/run compares the cost of all).
"""
from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass

import numpy as np

from .kernel_build import load_library, residual_function
from .symbolic import Symbolic

STATUS_OK, STATUS_NEWTON, STATUS_SINGULAR, STATUS_NONFINITE, STATUS_MARGIN = range(5)
STATUS_TEXT = {
    STATUS_OK: 'ok',
    STATUS_NEWTON: 'Newton did not converge',
    STATUS_SINGULAR: 'singular Jacobian (C rank-deficient or no solution of the servo-constraints)',
    STATUS_NONFINITE: 'non-finite value in the residual',
    STATUS_MARGIN: 'feasibility margin violated',
}
# BDF coefficients: y'_{n+1} ~ (1/h) sum_j ALPHA[k][j] y_{n+1-j}  (Hairer & Wanner II, III.1)
BDF_ALPHA = {
    1: (1.0, -1.0),
    2: (1.5, -2.0, 0.5),
    3: (11 / 6, -3.0, 1.5, -1 / 3),
    4: (25 / 12, -4.0, 3.0, -4 / 3, 0.25),
}
PREDICTOR_DEPTH = 3   # previous solutions kept for the polynomial predictor
STALL = 0.5           # as kernel_driver.c: u, mu, w steps shrinking less than this: rounding floor
# Newton variants (kernel_driver.c: UL_FULL, UL_CHORD, ...) and the chord's constants (the
# same there). 'chord': chord Newton, with v eliminated from its LU where A = I
# (UL_CHORD_REDUCED = 3, else UL_CHORD); 'chord-dense': chord with the LU of all 3n + 2m
# rows (the chord of 0.3); 'full-rowwise': full Newton with the LU of kernels before 0.3,
# the same numbers as 'full' (the Python twin runs it as 'full')
NEWTON = {'full': 0, 'chord': 1, 'full-rowwise': 2, 'chord-dense': 1}
CHORD_REDUCED = 3
DEFAULT_NEWTON = 'chord'
THETA_MAX = 0.25      # chord: q, v steps shrinking by less (ratio above): full Newton
QV_FLOOR = 1e-4       # chord: ... unless they are this small (in tolerances): rounding


@dataclass(frozen=True)
class WindowOut:
    z: np.ndarray          # (N, nz) solutions (rows past `steps` are not valid)
    margins: np.ndarray    # (N, ng)
    iters: np.ndarray      # (N,) Newton iterations per step
    steps: int             # steps accepted
    status: int
    margin_index: int
    evaluations: int       # residual evaluations (= Newton iterations)
    newton_iterations: int
    jacobian_evaluations: int = 0   # Jacobians evaluated and factorized (full: = evaluations)
    redone: int = 0                 # chord steps redone by full Newton
    newton: str = 'full'            # the variant that ran


def default_newton() -> str:
    """The Newton variant of kernels not told otherwise: UL_INVERSE_NEWTON, else chord."""
    name = os.environ.get('UL_INVERSE_NEWTON') or DEFAULT_NEWTON
    if name not in NEWTON:
        raise ValueError(f'UL_INVERSE_NEWTON must be one of {", ".join(NEWTON)}, got {name!r}')
    return name


class Kernel:
    """The window solver of one model: compiled if possible, else the Python twin."""

    def __init__(self, sym: Symbolic, *, compiled: bool | None = None,
                 newton: str | None = None):
        self.sym = sym
        self.layout = sym.layout
        self.ng = sym.f_step_margins.size1_out(0)
        self.newton = newton or default_newton()   # a variant of NEWTON; may be changed
        self._f_r = None
        self._lib = None
        want = compiled if compiled is not None else os.environ.get('UL_INVERSE_NO_COMPILE') != '1'
        if want:
            self._lib = load_library(sym)
            if compiled and self._lib is None:
                raise RuntimeError('no C compiler found for the compiled kernel (set CC)')
        self.compiled = self._lib is not None

    def window(self, *, h: float, k: int, p: np.ndarray, gam: np.ndarray, gamdd: np.ndarray,
               qh: np.ndarray, vh: np.ndarray, zp: np.ndarray, npred: int,
               rtol: float, atol: float, max_iter: int, check_margins: bool = True,
               newton: str | None = None) -> WindowOut:
        """Advance len(gam) steps. qh, vh (k, n) and zp (3, nz) are updated in place.
        ``newton``: a variant of ``NEWTON`` (default: the kernel's ``newton``)."""
        N, L = len(gam), self.layout
        newton = newton or self.newton
        if newton not in NEWTON:
            raise ValueError(f'newton must be one of {", ".join(NEWTON)}, got {newton!r}')
        alpha = np.ascontiguousarray(BDF_ALPHA[k], dtype=float)
        z = np.zeros((N, L.nz))
        g = np.zeros((N, self.ng))
        iters = np.zeros(N, dtype=np.int32)
        info = np.zeros(8, dtype=np.int32)
        args = (np.ascontiguousarray(p, float), np.ascontiguousarray(gam, float),
                np.ascontiguousarray(gamdd, float))
        for arr in (qh, vh, zp):
            assert arr.flags.c_contiguous and arr.dtype == float
        code = NEWTON[newton]
        if newton == 'chord' and self.sym.identity_A:
            code = CHORD_REDUCED
        if self._lib is not None and N > 0:
            dp = ctypes.POINTER(ctypes.c_double)
            ip = ctypes.POINTER(ctypes.c_int)
            self._lib.ul_window(
                N, L.n, L.m, L.nz, self.ng, k, alpha.ctypes.data_as(dp), ctypes.c_double(h),
                *(a.ctypes.data_as(dp) for a in args), qh.ctypes.data_as(dp),
                vh.ctypes.data_as(dp), zp.ctypes.data_as(dp), npred,
                ctypes.c_double(rtol), ctypes.c_double(atol), max_iter, int(check_margins),
                code, z.ctypes.data_as(dp), g.ctypes.data_as(dp),
                iters.ctypes.data_as(ip), info.ctypes.data_as(ip))
        elif N > 0:
            from .kernel_twin import window_python   # here: only without a compiler
            if self._f_r is None:
                self._f_r = residual_function(self.sym)
            window_python(self.sym, self._f_r, N, k, alpha, h, *args, qh, vh, zp, npred, rtol,
                           atol, max_iter, check_margins, code, z, g, iters, info)
        return WindowOut(z=z, margins=g, iters=iters, steps=int(info[0]), status=int(info[1]),
                         margin_index=int(info[2]), evaluations=int(info[3]),
                         newton_iterations=int(info[4]), jacobian_evaluations=int(info[5]),
                         redone=int(info[6]), newton=newton)
