"""Closed-form (differentially flat) solutions, the test oracles (paper eq. 4.4 and the
single elastic joint). Each takes D = [gamma, gamma', .., gamma''''] as arrays (5, N) and
returns q, v, u as (N, n), (N, n), (N, m). Written from the equations, not from the DAE code.
"""
from __future__ import annotations

import numpy as np


def two_mass(D: np.ndarray, *, m1: float, m2: float, k: float, d: float):
    """Paper eq. (4.4): x1 = m2/k s'' + s - d, v1 = m2/k s''' + s', F = m1 m2/k s'''' + (m1+m2) s''."""
    s, s1, s2, s3, s4 = D
    x1 = m2 / k * s2 + s - d
    v1 = m2 / k * s3 + s1
    F = m1 * m2 / k * s4 + (m1 + m2) * s2
    return np.column_stack([x1, s]), np.column_stack([v1, s1]), F[:, None]


def elastic_arm_1(D: np.ndarray, *, I: float, MgL: float, J: float, K: float):
    """theta = y + (I y'' + MgL sin y)/K, tau = J theta'' + K (theta - y)."""
    y, y1, y2, y3, y4 = D
    th = y + (I * y2 + MgL * np.sin(y)) / K
    th1 = y1 + (I * y3 + MgL * np.cos(y) * y1) / K
    th2 = y2 + (I * y4 + MgL * (np.cos(y) * y2 - np.sin(y) * y1 ** 2)) / K
    tau = J * th2 + K * (th - y)
    return np.column_stack([y, th]), np.column_stack([y1, th1]), tau[:, None]
