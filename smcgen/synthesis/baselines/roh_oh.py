"""Roh & Oh (1999) predictor-based sliding mode control, as a SOPDT baseline.

Y.-H. Roh and J.-H. Oh, "Robust stabilization of uncertain input-delay systems by sliding
mode control with delay compensation", Automatica 35 (1999) 1861-1865. The delay is
compensated by the reduction z(t) = x(t) + ∫ e^{A(t−s−θ)} B u(s) ds, which for the SOPDT
model equals x(t) + x*(t) − x̃(t) with the predictor states of (2.2)-(2.3); the state x(t)
is the measured output and its backward-difference derivative (the method feeds back the
full state, where the proposed scheme corrects only the output: "no output correction",
docs/method.md, Baselines). The law is the equivalent control of (2.15) with a
*discontinuous* switching term −(α + c2 d_max) sign(δ)/(b1 c2): no boundary layer, hence
the chattering the thesis reports.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.linalg import expm

from smcgen.schemes import Status

__all__ = ["RohOhSMC"]


class RohOhSMC:
    """``step(y) -> u`` in absolute units, like the generated controllers."""

    def __init__(self, K, tau, zeta, theta, c, alpha, deltas, ts, limits, y_op=0.0, u_op=0.0):
        self.a1, self.a2, self.b1 = 1 / tau ** 2, 2 * zeta / tau, K / tau ** 2
        self.c1, self.c2 = c
        self.alpha, self.deltas = alpha, deltas
        self.ts, (self.lo, self.hi) = ts, limits
        self.ubar = max(abs(limits[0]), abs(limits[1]))
        self.y_op, self.u_op = y_op, u_op
        A = np.array([[0.0, 1.0], [-self.a1, -self.a2]])
        M = np.zeros((3, 3))
        M[:2, :2] = A
        M[1, 2] = self.b1
        E = expm(M * ts)
        self.phi, self.gam = E[:2, :2], E[:2, 2]
        self.steps = max(0, round(theta / ts))
        self.state = {"delta": 0.0, "k_hat": 0.0}
        self.reset()

    def reset(self):
        self.xs = np.zeros(2)
        self.xt = np.zeros(2)
        # delayed commands, oldest first; a deque keeps a step O(1) for long delays
        self.hist = deque([0.0] * max(self.steps, 1), maxlen=max(self.steps, 1))
        self.y_prev = None
        self.r = 0.0
        self.status = 0

    def set_setpoint(self, r):
        self.r = float(r) - self.y_op

    def step(self, y):
        y = float(np.atleast_1d(y)[0]) - self.y_op
        dy = 0.0 if self.y_prev is None else (y - self.y_prev) / self.ts
        self.y_prev = y
        z1 = y + self.xs[0] - self.xt[0]
        z2 = dy + self.xs[1] - self.xt[1]
        d1, d2, d3 = self.deltas
        dmax = d1 * self.a1 * abs(z1) + d2 * self.a2 * abs(z2) + d3 * self.b1 * self.ubar
        delta = self.c1 * (z1 - self.r) + self.c2 * z2
        u = ((self.a1 * z1 + (self.a2 - self.c1 / self.c2) * z2) / self.b1
             - (self.alpha + self.c2 * dmax) * math.copysign(1.0, delta) / (self.b1 * self.c2))
        self.status = int(Status.SATURATED) if (u > self.hi or u < self.lo) else 0
        u = min(max(u, self.lo), self.hi)
        ud = self.hist[0] if self.steps > 0 else u
        if self.steps > 0:
            self.hist.append(u)                # drops the oldest
        self.xs = self.phi @ self.xs + self.gam * u
        self.xt = self.phi @ self.xt + self.gam * ud
        self.state = {"delta": delta, "k_hat": 0.0}
        return u + self.u_op
