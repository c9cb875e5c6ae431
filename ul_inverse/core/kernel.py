"""The compiled window kernel: N Newton-solved BDF steps of the DAE in one call.

The residual and Jacobian of ``symbolic.Symbolic.f_step`` are generated as C by CasADi,
compiled together with ``kernel_driver.c`` (the Newton loop, LU, BDF history, predictor,
feasibility margins) into a shared library, and called through ctypes once per window.
The library depends only on the model's structure (parameter values are an input), is
cached on disk under a digest of what its source is made of (``structure_key``: the
model's expressions and the generating code, so a cached library is found without
generating its source), and built at most once per machine.

Without a C compiler (or with UL_INVERSE_NO_COMPILE=1) the same loop runs in Python over
CasADi's virtual machine (``_window_python``): the same results, about 30x slower.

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
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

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
# tried first (a compiler that refuses them builds without): the LU's updates of whole
# columns in SIMD registers, 10-15 % fewer instructions per window, the same numbers (element
# by element the same operations; no reassociation, no fused multiply-add)
FAST_CFLAGS = ('-ftree-vectorize',)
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
            self._lib = _load_library(sym)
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
            if self._f_r is None:
                self._f_r = residual_function(self.sym)
            _window_python(self.sym, self._f_r, N, k, alpha, h, *args, qh, vh, zp, npred, rtol,
                           atol, max_iter, check_margins, code, z, g, iters, info)
        return WindowOut(z=z, margins=g, iters=iters, steps=int(info[0]), status=int(info[1]),
                         margin_index=int(info[2]), evaluations=int(info[3]),
                         newton_iterations=int(info[4]), jacobian_evaluations=int(info[5]),
                         redone=int(info[6]), newton=newton)


def residual_function(sym: Symbolic) -> ca.Function:
    """ulk_r: the step residual of ``sym.f_step`` alone (no Jacobian): what a chord
    iteration evaluates."""
    f = sym.f_step
    z, ctx, p = (ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(3))
    return ca.Function('ulk_r', [z, ctx, p], [f(z, ctx, p)[0]])


class _Twin:
    """The pieces of kernel_driver.c (solver_t, jacobian, newton_full, newton_chord); the LU
    is LAPACK's (partial pivoting, as the driver's), for every variant."""

    def __init__(self, sym: Symbolic, f_r, p, ascale, rtol, atol):
        from scipy.linalg import lu_factor, lu_solve
        self.lu_factor, self.lu_solve = lu_factor, lu_solve
        self.f, self.f_r, self.p = sym.f_step, f_r, p
        self.n = sym.layout.n
        self.ascale, self.rtol, self.atol = ascale, rtol, atol
        self.lu = None
        self.evals = self.jevals = 0
        self.reduced = False     # chord: v eliminated (kernel_driver.c, UL_CHORD_REDUCED)
        self.Jxv = None
        self.a = 0.0

    def solve(self, r):
        if not self.reduced:
            return self.lu_solve(self.lu, r, check_finite=False)
        n = self.n      # dv = R_kin + a dq; (J_xq + a J_xv) dq + J_xy' dy' = R_x - J_xv R_kin
        y = self.lu_solve(self.lu, r[n:] - self.Jxv @ r[:n], check_finite=False)
        return np.concatenate([y[:n], r[:n] + self.a * y[:n], y[n:]])

    def increment(self, z, dz):
        z += dz
        err = np.abs(dz) / (self.atol * self.ascale + self.rtol * np.abs(z))
        err_qv, err_rest = np.max(err[:2 * self.n]), np.max(err[2 * self.n:])
        ok = np.isfinite(err_qv) and np.isfinite(err_rest)
        return (STATUS_OK if ok else STATUS_NONFINITE), err_qv, err_rest

    def jacobian(self, z, ctx):
        """(status, -residual); the LU of the Jacobian at z in self.lu."""
        r, J = self.f(z, ctx, self.p)
        r, J = -r.full().ravel(), J.full()
        self.evals += 1
        self.jevals += 1
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            return STATUS_NONFINITE, r
        if self.reduced:
            n, self.a = self.n, float(ctx[0])
            self.Jxv = J[n:, n:2 * n].copy()
            J = np.hstack([J[n:, :n] + self.a * self.Jxv, J[n:, 2 * n:]])
        lu = self.lu_factor(J, check_finite=False)
        if not np.all(np.diag(lu[0]) != 0.0):     # a zero pivot: a zero column below it
            return STATUS_SINGULAR, r
        self.lu = lu
        return STATUS_OK, r

    def newton_full(self, z, ctx, max_iter):
        self.reduced = False
        it, converged, status, prev_rest = 0, False, STATUS_OK, np.inf
        while not converged:
            if it >= max_iter:
                status = STATUS_NEWTON
                break
            it += 1
            status, r = self.jacobian(z, ctx)
            if status != STATUS_OK:
                break
            status, err_qv, err_rest = self.increment(z, self.solve(r))
            if status != STATUS_OK:
                break
            # u, mu, w converged, or stalled at their rounding floor once q and v have converged
            converged = err_qv <= 1.0 and (err_rest <= 1.0 or
                                           (it >= 2 and err_rest > STALL * prev_rest))
            prev_rest = err_rest
        return status, it

    def newton_chord(self, z, ctx, max_iter, reduced=False):
        """One Jacobian (at z): (converged, iterations)."""
        self.reduced = reduced
        it, converged = 0, False
        prev_qv = prev_rest = np.inf
        while not converged:
            if it >= max_iter:
                break
            it += 1
            if it == 1:
                status, r = self.jacobian(z, ctx)
                if status != STATUS_OK:
                    break
            else:
                r = -self.f_r(z, ctx, self.p).full().ravel()
                self.evals += 1
                if not np.all(np.isfinite(r)):
                    break
            status, err_qv, err_rest = self.increment(z, self.solve(r))
            if status != STATUS_OK:
                break
            if it >= 2 and prev_qv > QV_FLOOR and err_qv > THETA_MAX * prev_qv:
                break
            # the test of newton_full
            converged = err_qv <= 1.0 and (err_rest <= 1.0 or
                                           (it >= 2 and err_rest > STALL * prev_rest))
            prev_qv, prev_rest = err_qv, err_rest
        return converged, it


def _window_python(sym: Symbolic, f_r, N, k, alpha, h, p, gam, gamdd, qh, vh, zp, npred, rtol,
                   atol, max_iter, check_margins, newton, zout, gout, iters, info) -> None:
    """The Python twin of kernel_driver.c:ul_window (same algorithm, same outputs)."""
    L = sym.layout
    n, m = L.n, L.m
    fg = sym.f_step_margins
    ascale = np.concatenate([np.ones(n), np.full(n, 1 / h), np.full(L.nz - 2 * n, 1 / h ** 2)])
    s = _Twin(sym, f_r, p, ascale, rtol, atol)
    status, total, step, redone = STATUS_OK, 0, 0, 0
    info[2] = -1
    for step in range(N):
        ctx = np.empty(L.nctx)
        ctx[0] = alpha[0] / h
        ctx[1:1 + n] = -(alpha[1:k + 1] @ qh[:k]) / h
        ctx[1 + n:1 + 2 * n] = -(alpha[1:k + 1] @ vh[:k]) / h
        ctx[1 + 2 * n:1 + 2 * n + m] = gam[step]
        ctx[1 + 2 * n + m:1 + 2 * n + 2 * m] = gamdd[step]
        ctx[-1] = 1.0 / (h * h)
        z0 = _predict(zp, npred)
        z = z0.copy()
        if newton in (NEWTON['chord'], CHORD_REDUCED):
            ok, it = s.newton_chord(z, ctx, max_iter, reduced=newton == CHORD_REDUCED)
            if not ok:               # redo the step by full Newton, from the predictor
                redone += 1
                z = z0.copy()
                status, it_full = s.newton_full(z, ctx, max_iter)
                it += it_full
        else:
            status, it = s.newton_full(z, ctx, max_iter)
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
    info[1], info[3], info[4], info[5], info[6] = status, s.evals, total, s.jevals, redone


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
    cg.add(residual_function(sym))
    cg.add(sym.f_step_margins)
    driver = (Path(__file__).with_name('kernel_driver.c')).read_text()
    return cg.dump() + '\n' + driver


def structure_key(sym: Symbolic) -> str | None:
    """The cache key of the library, without generating its source (which costs 40-120 ms
    at every start): a digest of everything the source is made of, namely the model's own
    expressions (M, Q, Phi, A and the margins in q, v, u, a, p: CasADi's serialization of
    them, deterministic), the code that derives the step function from them and generates it
    (symbolic.py, this file), the driver, CasADi's version and the compiler flags. Any change
    to one of them makes a new key (and a build). None where the sources are not readable
    (then the generated source itself is hashed)."""
    from . import symbolic
    try:
        texts = [Path(symbolic.__file__).read_text(), Path(__file__).read_text(),
                 Path(__file__).with_name('kernel_driver.c').read_text()]
    except (OSError, TypeError):
        return None
    s = sym.s
    margins = [mg.expr for mg in sym.margins] or [ca.SX(1.0)]
    structure = ca.Function('structure', [s.q, s.v, s.u, s.a, sym.pvec],
                            [sym.M, sym.Q, sym.Phi, sym.A, ca.vertcat(*margins)])
    digest = hashlib.sha256()
    flags = ' '.join(CFLAGS + FAST_CFLAGS)
    for part in (f'casadi {ca.__version__}', flags, structure.serialize(), *texts):
        digest.update(part.encode())
        digest.update(b'\0')
    return digest.hexdigest()[:24]


def _compiler() -> str | None:
    cc = os.environ.get('CC') or _which('cc') or _which('gcc') or _which('clang')
    return cc


def _which(name: str) -> str | None:
    """shutil.which(name) for a bare name (the first executable file of that name on PATH),
    without importing shutil (and with it zlib, bz2, lzma) at every start."""
    for folder in os.get_exec_path():
        path = os.path.join(folder, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    return None


def build_library(cc: str, stem: str, source: Callable[[], str], what: str) -> Path:
    """The shared library ``<cache>/<stem>.so``, compiled from ``source()`` the first
    time (fast flags, else the plain ones); RuntimeError naming ``what`` if it fails."""
    folder = cache_dir()
    lib_path = folder / f'{stem}.so'
    if lib_path.exists():
        return lib_path
    import subprocess   # here, not at every start: only a build needs them
    import tempfile
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        src = Path(tmp) / 'lib.c'
        src.write_text(source())
        out = Path(tmp) / 'lib.so'
        for flags in (CFLAGS + FAST_CFLAGS, CFLAGS):
            proc = subprocess.run([cc, *flags, '-o', str(out), str(src), '-lm'],
                                  capture_output=True, text=True)
            if proc.returncode == 0:
                break
        if proc.returncode != 0:
            raise RuntimeError(f'compiling {what} failed: {proc.stderr.strip()[:500]}')
        os.replace(out, lib_path)   # atomic: concurrent builders agree
    return lib_path


def _load_library(sym: Symbolic):
    cc = _compiler()
    if cc is None:
        return None
    key = structure_key(sym)
    source = kernel_source(sym) if key is None else None
    if key is None:
        key = hashlib.sha256((source + ' '.join(CFLAGS + FAST_CFLAGS)).encode()).hexdigest()[:24]
    lib_path = build_library(cc, f'{sym.model.name}-{key}', lambda: source or kernel_source(sym),
                             f'the kernel of {sym.model.name}')
    lib = ctypes.CDLL(str(lib_path))
    lib.ul_window.restype = ctypes.c_int
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    i, d = ctypes.c_int, ctypes.c_double
    lib.ul_window.argtypes = [i, i, i, i, i, i, dp, d, dp, dp, dp, dp, dp, dp, i, d, d, i, i, i,
                              dp, dp, ip, ip]
    return lib
