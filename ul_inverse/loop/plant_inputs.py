"""What the plant applies at its times besides its feedback: the feedforward's plans, else
its latest samples, else the hold at the start (the ROS-free half of the plant node).

u = u_ff + feedback(q_d - q, v_d - v) (``PlantSim``, ``MujocoSim``): u_ff, q_d, v_d at the
plant's times are the received ``control_plan`` and ``plan`` interpolated (``PlanTable``:
cubic Hermite, q_d with the plan's velocities as its slopes), else the latest ``control``
and ``predicted_state`` held, else the start's state and inputs. ``fallback_steps`` counts
the steps where plans had come but none covered the time; ``plan_lead`` is the least lead
(end of the control plan minus the plant's time, s) seen so far.
"""
from __future__ import annotations

import numpy as np

from .simulation import PlanTable


class PlantInputs:
    """The references the plant follows (module docstring): update ``plan_x``, ``plan_u``,
    ``last_u`` and ``last_qv`` as messages come; ``at(t)`` gives them at the plant's times."""

    def __init__(self, hold_q: np.ndarray, hold_v: np.ndarray, hold_u: np.ndarray):
        self.hold_q, self.hold_v, self.hold_u = hold_q, hold_v, hold_u
        self.plan_x, self.plan_u = PlanTable(), PlanTable()
        self.last_u: np.ndarray | None = None
        self.last_qv: tuple | None = None
        self.fallback_steps = 0
        self.plan_lead: float | None = None     # least plan end - plant time [s]

    def at(self, t: np.ndarray):
        """(u_ff, q_d, v_d) at the times t (N,): the plans, else the latest samples."""
        N = len(t)
        x = self.plan_x.at_many(t)
        u = self.plan_u.at_many(t)
        if x is not None:
            Qd, Vd = x
        else:
            q_d, v_d = self.last_qv if self.last_qv is not None else \
                (self.hold_q, self.hold_v)
            Qd, Vd = np.tile(q_d, (N, 1)), np.tile(v_d, (N, 1))
        if self.plan_u.t is not None:
            lead = self.plan_u.t[-1] - t[-1]
            self.plan_lead = lead if self.plan_lead is None else min(self.plan_lead, lead)
        if u is not None:
            U_ff = u[0]
        else:
            if self.plan_u.t is not None:   # a plan came, but not for this time
                self.fallback_steps += 1
            U_ff = np.tile(self.last_u if self.last_u is not None else self.hold_u, (N, 1))
        return U_ff, Qd, Vd
