"""The compiled window kernel: N Newton-solved BDF steps of the DAE in one call.

The residual and Jacobian of ``symbolic.Symbolic.f_step`` are generated as C by CasADi,
compiled together with ``kernel_driver.c`` (the Newton loop, LU, BDF history, predictor,
feasibility margins) into a shared library, and called through ctypes once per window.
The library depends only on the model's structure (parameter values are an input), is
cached on disk under a hash of its source, and built at most once per machine.

Without a C compiler (or with UL_INVERSE_NO_COMPILE=1) the same loop runs in Python over
CasADi's virtual machine (``_window_python``): the same results, about 30x slower.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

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
CFLAGS = ('-O2', '-fPIC', '-shared', '-fno-math-errno')
PREDICTOR_DEPTH = 3   # previous solutions kept for the polynomial predictor
STALL = 0.5           # as kernel_driver.c: u, mu, w steps shrinking less than this: rounding floor


def cache_dir() -> Path:
    root = os.environ.get('UL_INVERSE_CACHE') or os.path.join(
        os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache'), 'ul_inverse')
    return Path(root)


@dataclass(frozen=True)
class WindowOut:
    z: np.ndarray          # (N, nz) solutions (rows past `steps` are not valid)
    margins: np.ndarray    # (N, ng)
    iters: np.ndarray      # (N,) Newton iterations per step
    steps: int             # steps accepted
    status: int
    margin_index: int
    evaluations: int       # residual + Jacobian evaluations
    newton_iterations: int


class Kernel:
    """The window solver of one model: compiled if possible, else the Python twin."""

    def __init__(self, sym: Symbolic, *, compiled: bool | None = None):
        self.sym = sym
        self.layout = sym.layout
        self.ng = sym.f_step_margins.size1_out(0)
        self._lib = None
        want = compiled if compiled is not None else os.environ.get('UL_INVERSE_NO_COMPILE') != '1'
        if want:
            self._lib = _load_library(sym)
            if compiled and self._lib is None:
                raise RuntimeError('no C compiler found for the compiled kernel (set CC)')
        self.compiled = self._lib is not None

    def window(self, *, h: float, k: int, p: np.ndarray, gam: np.ndarray, gamdd: np.ndarray,
               qh: np.ndarray, vh: np.ndarray, zp: np.ndarray, npred: int,
               rtol: float, atol: float, max_iter: int, check_margins: bool = True) -> WindowOut:
        """Advance len(gam) steps. qh, vh (k, n) and zp (3, nz) are updated in place."""
        N, L = len(gam), self.layout
        alpha = np.ascontiguousarray(BDF_ALPHA[k], dtype=float)
        z = np.zeros((N, L.nz))
        g = np.zeros((N, self.ng))
        iters = np.zeros(N, dtype=np.int32)
        info = np.zeros(5, dtype=np.int32)
        args = (np.ascontiguousarray(p, float), np.ascontiguousarray(gam, float),
                np.ascontiguousarray(gamdd, float))
        for arr in (qh, vh, zp):
            assert arr.flags.c_contiguous and arr.dtype == float
        if self._lib is not None and N > 0:
            dp = ctypes.POINTER(ctypes.c_double)
            ip = ctypes.POINTER(ctypes.c_int)
            self._lib.ul_window(
                N, L.n, L.m, L.nz, self.ng, k, alpha.ctypes.data_as(dp), ctypes.c_double(h),
                *(a.ctypes.data_as(dp) for a in args), qh.ctypes.data_as(dp),
                vh.ctypes.data_as(dp), zp.ctypes.data_as(dp), npred,
                ctypes.c_double(rtol), ctypes.c_double(atol), max_iter, int(check_margins),
                z.ctypes.data_as(dp), g.ctypes.data_as(dp), iters.ctypes.data_as(ip),
                info.ctypes.data_as(ip))
        elif N > 0:
            _window_python(self.sym, N, k, alpha, h, *args, qh, vh, zp, npred, rtol, atol,
                           max_iter, check_margins, z, g, iters, info)
        return WindowOut(z=z, margins=g, iters=iters, steps=int(info[0]), status=int(info[1]),
                         margin_index=int(info[2]), evaluations=int(info[3]),
                         newton_iterations=int(info[4]))


def _window_python(sym: Symbolic, N, k, alpha, h, p, gam, gamdd, qh, vh, zp, npred, rtol, atol,
                   max_iter, check_margins, zout, gout, iters, info) -> None:
    """The Python twin of kernel_driver.c:ul_window (same algorithm, same outputs)."""
    L = sym.layout
    n, m = L.n, L.m
    f, fg = sym.f_step, sym.f_step_margins
    ascale = np.concatenate([np.ones(n), np.full(n, 1 / h), np.full(L.nz - 2 * n, 1 / h ** 2)])
    status, evals, total, step = STATUS_OK, 0, 0, 0
    info[2] = -1
    for step in range(N):
        ctx = np.empty(L.nctx)
        ctx[0] = alpha[0] / h
        ctx[1:1 + n] = -(alpha[1:k + 1] @ qh[:k]) / h
        ctx[1 + n:1 + 2 * n] = -(alpha[1:k + 1] @ vh[:k]) / h
        ctx[1 + 2 * n:1 + 2 * n + m] = gam[step]
        ctx[1 + 2 * n + m:1 + 2 * n + 2 * m] = gamdd[step]
        ctx[-1] = 1.0 / (h * h)
        z = _predict(zp, npred)
        it, converged, prev_rest = 0, False, np.inf
        while not converged:
            if it >= max_iter:
                status = STATUS_NEWTON
                break
            r, J = f(z, ctx, p)
            r, J = r.full().ravel(), J.full()
            evals += 1
            it += 1
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
                status = STATUS_NONFINITE
                break
            try:
                dz = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                status = STATUS_SINGULAR
                break
            z = z + dz
            err = np.abs(dz) / (atol * ascale + rtol * np.abs(z))
            err_qv, err_rest = np.max(err[:2 * n]), np.max(err[2 * n:])
            if not (np.isfinite(err_qv) and np.isfinite(err_rest)):
                status = STATUS_NONFINITE
                break
            converged = err_qv <= 1.0 and (err_rest <= 1.0 or (it >= 2 and err_rest > STALL * prev_rest))
            prev_rest = err_rest
        total += it
        iters[step] = it
        zout[step] = z
        if status != STATUS_OK:
            break
        if check_margins:
            gout[step] = fg(z, p).full().ravel()
            bad = np.flatnonzero(~(gout[step] > 0.0))
            if bad.size:
                status, info[2] = STATUS_MARGIN, int(bad[0])
                break
        qh[1:] = qh[:-1].copy()
        qh[0] = z[L.q]
        vh[1:] = vh[:-1].copy()
        vh[0] = z[L.v]
        zp[1:] = zp[:-1].copy()
        zp[0] = z
        npred = min(npred + 1, PREDICTOR_DEPTH)
    else:
        step = N
    info[0] = N if status == STATUS_OK else step
    info[1], info[3], info[4] = status, evals, total


def _predict(zp: np.ndarray, npred: int) -> np.ndarray:
    if npred >= 3:
        return 3.0 * zp[0] - 3.0 * zp[1] + zp[2]
    if npred == 2:
        return 2.0 * zp[0] - zp[1]
    return zp[0].copy()


# --- building and caching the library ---------------------------------------------------

def kernel_source(sym: Symbolic) -> str:
    cg = ca.CodeGenerator('ulk', {'with_header': False, 'casadi_int': 'long long int'})
    cg.add(sym.f_step)
    cg.add(sym.f_step_margins)
    driver = (Path(__file__).with_name('kernel_driver.c')).read_text()
    return cg.dump() + '\n' + driver


def _compiler() -> str | None:
    cc = os.environ.get('CC') or shutil.which('cc') or shutil.which('gcc') or shutil.which('clang')
    return cc


def _load_library(sym: Symbolic):
    cc = _compiler()
    if cc is None:
        return None
    source = kernel_source(sym)
    digest = hashlib.sha256((source + ' '.join(CFLAGS)).encode()).hexdigest()[:24]
    folder = cache_dir()
    lib_path = folder / f'{sym.model.name}-{digest}.so'
    if not lib_path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src = Path(tmp) / 'kernel.c'
            src.write_text(source)
            out = Path(tmp) / 'kernel.so'
            proc = subprocess.run([cc, *CFLAGS, '-o', str(out), str(src), '-lm'],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f'compiling the kernel of {sym.model.name} failed: '
                                   f'{proc.stderr.strip()[:500]}')
            os.replace(out, lib_path)   # atomic: concurrent builders agree
    lib = ctypes.CDLL(str(lib_path))
    lib.ul_window.restype = ctypes.c_int
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    i, d = ctypes.c_int, ctypes.c_double
    lib.ul_window.argtypes = [i, i, i, i, i, i, dp, d, dp, dp, dp, dp, dp, dp, i, d, d, i, i,
                              dp, dp, ip, ip]
    return lib
