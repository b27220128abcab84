"""The fixed-step RK4 with which the Python engines integrate a law's models.

A law's predictor and observer are :class:`~smcgen.ir.RK4Function` hand-offs: ``steps``
classical Runge-Kutta steps of ``h`` per sample, which the C evaluates through CasADi.
The Python reference (:mod:`smcgen.runtime.reference`) and the PIDSMC baseline
(:mod:`smcgen.synthesis.baselines.pidsmc`) take the same steps in the same order of
operations, so that they match the C to rounding.

Examples
--------
>>> rk4(lambda x, u: [u - x[0]], [0.0], 1.0, 0.1, 10)[0]   # x' = 1 - x over 1 s
0.632120...
"""
from __future__ import annotations

__all__ = ["rk4"]


def rk4(rhs, x, u, h, steps):
    """``steps`` classical Runge-Kutta steps of ``h`` from ``x`` under ``u`` (the C's RK4)."""
    for _ in range(steps):
        k1 = rhs(x, u)
        k2 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k1)], u)
        k3 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k2)], u)
        k4 = rhs([xi + h * ki for xi, ki in zip(x, k3)], u)
        x = [xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
             for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
    return x
