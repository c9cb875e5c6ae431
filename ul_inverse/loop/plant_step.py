"""The plant's closed-loop step compiled like the kernel: N RK4 steps in one C call.

``simulation.step_function`` (the feedback law, the saturation and the RK4 step, one CasADi
expression) is generated as C by CasADi with a loop over the steps (``DRIVER`` below), built
once per model structure into the kernel's cache (``core.kernel_build.build_library``, the key a
digest of the step function's serialization, this file and the compiler flags) and called
through ctypes. The same numbers as CasADi's own evaluation of that function (its virtual
machine, ``PlantSim``'s fallback without a compiler or with UL_INVERSE_NO_COMPILE=1), up to
the compiler's rounding: the tests compare the two.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
from pathlib import Path

import casadi as ca
import numpy as np

from ..core.kernel_build import CFLAGS, FAST_CFLAGS, _compiler, build_library

_DP = ctypes.POINTER(ctypes.c_double)
DRIVER = r"""
typedef long long int ulp_int;
int ulp_step(const double** arg, double** res, ulp_int* iw, double* w, int mem);
int ulp_step_work(ulp_int* sz_arg, ulp_int* sz_res, ulp_int* sz_iw, ulp_int* sz_w);

/* N steps from x0 (nx): step j takes W[j*nw..] and P, writes the state after it to
 * X[j*nx..], the input applied to U[j*m..], the input commanded to C[j*m..] and the outputs
 * after it to y (overwritten: the last step's remain). Returns the
 * number of steps done: fewer than N where a state is not finite (NaN or inf). */
int ulp_run(int N, int nx, int nw, int m, const double* x0, const double* W,
            const double* P, double h, double* X, double* U, double* C, double* y) {
  ulp_int sz_arg, sz_res, sz_iw, sz_w;
  ulp_step_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  ulp_int* iw = (ulp_int*)malloc(sizeof(ulp_int) * (size_t)(sz_iw + 1));
  double* w = (double*)malloc(sizeof(double) * (size_t)(sz_w + 1));
  const double* x = x0;
  int j;
  for (j = 0; j < N; ++j) {
    const double* arg[4] = {x, W + (size_t)j * nw, P, &h};
    double* res[4] = {X + (size_t)j * nx, U + (size_t)j * m, C + (size_t)j * m, y};
    ulp_step(arg, res, iw, w, 0);
    x = X + (size_t)j * nx;
    int finite = 1;
    for (int i = 0; i < nx; ++i) finite &= isfinite(x[i]) ? 1 : 0;
    if (!finite) { ++j; break; }
  }
  free(iw);
  free(w);
  return j;
}
"""


def _source(step: ca.Function) -> str:
    cg = ca.CodeGenerator('ulp', {'with_header': False, 'casadi_int': 'long long int'})
    cg.add(_renamed(step))
    return '#include <math.h>\n#include <stdlib.h>\n' + cg.dump() + '\n' + DRIVER


def _renamed(step: ca.Function) -> ca.Function:
    """The step under the C name the driver calls."""
    x, w, P, h = (ca.SX.sym(step.name_in(i), step.size_in(i)) for i in range(step.n_in()))
    return ca.Function('ulp_step', [x, w, P, h], step.call([x, w, P, h]))


def _key(step: ca.Function) -> str:
    digest = hashlib.sha256()
    for part in (f'casadi {ca.__version__}', ' '.join(CFLAGS + FAST_CFLAGS),
                 step.serialize(), Path(__file__).read_text()):
        digest.update(part.encode())
        digest.update(b'\0')
    return digest.hexdigest()[:24]


class CompiledStep:
    """``run(x0, W, P, h)`` -> (X (N, nx), U (N, m), C (N, m), y (ny,)) of N steps, in C."""

    def __init__(self, lib_path: Path, nx: int, nw: int, m: int, ny: int):
        self.nx, self.nw, self.m, self.ny = nx, nw, m, ny
        self._lib = ctypes.CDLL(str(lib_path))
        dp = ctypes.POINTER(ctypes.c_double)
        i, d = ctypes.c_int, ctypes.c_double
        self._lib.ulp_run.restype = i
        self._lib.ulp_run.argtypes = [i, i, i, i, dp, dp, dp, d, dp, dp, dp, dp]

    def run(self, x0: np.ndarray, W: np.ndarray, P: np.ndarray, h: float):
        """W (N, nw) row per step; the arrays after the steps done (all N unless a state
        turned non-finite: then up to and including that step)."""
        N = W.shape[0]
        x0 = np.ascontiguousarray(x0, dtype=float)
        W = np.ascontiguousarray(W, dtype=float)
        P = np.ascontiguousarray(P, dtype=float)
        X = np.empty((N, self.nx))
        U = np.empty((N, self.m))
        C = np.empty((N, self.m))
        y = np.empty(self.ny)
        ptr = lambda a: a.ctypes.data_as(_DP)
        done = self._lib.ulp_run(N, self.nx, self.nw, self.m, ptr(x0), ptr(W), ptr(P),
                                 float(h), ptr(X), ptr(U), ptr(C), ptr(y))
        return X[:done], U[:done], C[:done], y


def compiled_step(name: str, step: ca.Function, *, compiled: bool | None = None
                  ) -> CompiledStep | None:
    """The compiled step of ``step`` (``simulation.step_function``), or None where there is
    no compiler or UL_INVERSE_NO_COMPILE=1 (``compiled=True``: RuntimeError then)."""
    want = compiled if compiled is not None else os.environ.get('UL_INVERSE_NO_COMPILE') != '1'
    cc = _compiler() if want else None
    if cc is None:
        if compiled:
            raise RuntimeError('no C compiler found for the compiled plant step (set CC)')
        return None
    path = build_library(cc, f'{name}-plant-{_key(step)}', lambda: _source(step),
                         f'the plant step of {name}')
    return CompiledStep(path, step.size1_in(0), step.size1_in(1), step.size1_out(1),
                        step.size1_out(3))
