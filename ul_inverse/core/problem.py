"""A model with parameter values: everything of an inverse simulation but the motion.

``Problem`` holds the model, its parameter values (``Model.parameter_values``) and vector,
its CasADi functions (``symbolic``), and, built on first use, the compiled step kernel
(``Kernel``); its numeric helpers evaluate the model's terms (M, Q, Phi, C, A, B^T, the
feasibility margins) at one state.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .kernel import Kernel
from .model import Model
from .symbolic import Symbolic, numeric, numeric_rows, symbolic


class Problem:
    """A model with parameter values: everything but the motion."""

    def __init__(self, model: Model, params: Mapping[str, Any] | None = None, *,
                 compiled: bool | None = None):
        self.model = model
        self.params = model.parameter_values(params)
        self.p = model.parameter_vector(self.params)
        self.sym: Symbolic = symbolic(model)
        self._kernel: Kernel | None = None
        self._compiled = compiled

    @property
    def kernel(self) -> Kernel:
        if self._kernel is None:
            self._kernel = Kernel(self.sym, compiled=self._compiled)
        return self._kernel

    # numeric helpers
    def M(self, q):
        return numeric(self.sym.f_M, q, self.p)

    def Q(self, q, v, u):
        return numeric(self.sym.f_Q, q, v, u, self.p).ravel()

    def Phi(self, q):
        return numeric(self.sym.f_Phi, q, self.p).ravel()

    def Phi_rows(self, qs):
        """Phi of each row of ``qs`` (N, n) -> (N, m), in one CasADi call."""
        return numeric_rows(self.sym.f_Phi, qs, self.p)

    def C(self, q):
        return numeric(self.sym.f_C, q, self.p)

    def A(self, q):
        return numeric(self.sym.f_A, q, self.p)

    def Bt(self, q, v, u):
        return numeric(self.sym.f_Bt, q, v, u, self.p)

    def margins(self, q, v, u, a):
        return numeric(self.sym.f_margins, q, v, u, a, self.p).ravel()

    def accel(self, q, v, u):
        return np.linalg.solve(self.M(q), self.Q(q, v, u))

    def nominal(self, y0: np.ndarray, yd: np.ndarray | None = None) -> np.ndarray:
        """The model's guess of q for outputs y0 moving at yd (``Model.nominal``)."""
        if self.model.nominal is None:
            return np.zeros(self.model.n)
        return np.asarray(self.model.nominal(self.params, y0, yd), dtype=float)

