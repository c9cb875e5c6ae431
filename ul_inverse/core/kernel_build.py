"""Building and caching the compiled window kernel: its C source, its cache key, the
compiler and the shared library.

The residual and Jacobian of ``symbolic.Symbolic.f_step`` (and the residual alone, and the
feasibility margins) are generated as C by CasADi and compiled together with
``kernel_driver.c`` into a shared library, ``<cache>/<model>-<key>.so``. The library
depends only on the model's structure (parameter values are an input); the key is a
digest of what its source is made of (``structure_key``), so a cached library is found
without generating its source, and it is built at most once per machine (an atomic
rename: concurrent builders agree). The plant's step library (``loop.plant_step``) is
built the same way (``build_library``).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
from pathlib import Path
from typing import Callable

import casadi as ca

from .symbolic import Symbolic

CFLAGS = ('-O2', '-fPIC', '-shared', '-fno-math-errno')
# tried first (a compiler that refuses them builds without): the LU's updates of whole
# columns in SIMD registers, 10-15 % fewer instructions per window, the same numbers (element
# by element the same operations; no reassociation, no fused multiply-add)
FAST_CFLAGS = ('-ftree-vectorize',)


def cache_dir() -> Path:
    root = os.environ.get('UL_INVERSE_CACHE') or os.path.join(
        os.environ.get('XDG_CACHE_HOME') or os.path.expanduser('~/.cache'), 'ul_inverse')
    return Path(root)

def residual_function(sym: Symbolic) -> ca.Function:
    """ulk_r: the step residual of ``sym.f_step`` alone (no Jacobian): what a chord
    iteration evaluates."""
    f = sym.f_step
    z, ctx, p = (ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(3))
    return ca.Function('ulk_r', [z, ctx, p], [f(z, ctx, p)[0]])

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


def load_library(sym: Symbolic):
    """The kernel's library with ``ul_window``'s signature declared, or None without a C
    compiler."""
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
