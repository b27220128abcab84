"""Camacho & Smith (2000) FOPDT sliding mode controller, and the Camacho et al. (2003) variant.

O. Camacho and C. A. Smith, "Sliding mode control: an approach to regulate nonlinear
chemical processes", ISA Transactions 39 (2000) 205-218; O. Camacho, R. Rojas and
W. García-Gabín, "Some long time delay sliding mode control approaches", ISA
Transactions 46 (2007, first presented 2003). Equations as given in docs/method.md, Baselines:

    λ1 = (θ + τ)/(θτ),  λ0 = λ1²/4,  K_D = (0.51/|K|)(τ/θ)^0.76,  δ = 0.68 + 0.12 |K K_D| λ1
    S = sign(K) [−dX/dt + λ1 e + λ0 ∫e],  e = R − X
    U = (θτ/K) [X/(θτ) + λ0 e] + K_D S/(|S| + δ)

X is the measured output (deviation); dX/dt a backward difference over one sample and
∫e a rectangle sum. The 2003 variant feeds the law with a Smith-predicted output
X = y_m(t) + (y − y_m(t − θ)) of the delay-free FOPDT model y_m (its "internal model").
A process that is not FOPDT is given the two-point (28.3 %/63.2 %) FOPDT fit of its
model's step response (docs/method.md, Baselines).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from smcgen.errors import SynthesisError
from smcgen.schemes import Status

__all__ = ["CamachoSMC", "DecentralizedCamacho", "two_point_fopdt"]


#: Longest internal-model delay line, in samples (a scenario has at most 10^7 samples).
MAX_DELAY_LINE = 10_000_000

#: The two points, 1 − e^{−1/3} ≈ 28.3 % and 1 − e^{−1} ≈ 63.2 %: exact for a FOPDT.
_P1, _P2 = 1 - math.exp(-1 / 3), 1 - math.exp(-1)


def _crossing(t, frac, level):
    k = int(np.argmax(frac >= level))
    return float(np.interp(level, frac[: k + 1], t[: k + 1]))


def two_point_fopdt(t, y) -> tuple[float, float, float]:
    """(K, τ, θ) from the 28.3 % and 63.2 % times of a unit-step response (Smith's method)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    K = float(y[-1])
    frac = y / K
    t28 = _crossing(t, frac, _P1)
    t63 = _crossing(t, frac, _P2)
    tau = 1.5 * (t63 - t28)
    return K, tau, max(t63 - tau, 1e-6)


class CamachoSMC:
    """The controller; ``step(y) -> u`` in absolute units like the generated ones."""

    def __init__(self, K, tau, theta, ts, limits, y_op=0.0, u_op=0.0, internal_model=False,
                 lam1=None, lam0=None):
        if not (theta > 0 and tau > 0 and K != 0):
            # λ1 = (θ + τ)/(θτ) and K_D ∝ (τ/θ)^0.76 / |K|: the tuning needs all three
            raise SynthesisError(f"the Camacho SMC needs a FOPDT with K != 0, tau > 0 and a "
                                 f"dead time theta > 0; got K = {K:g}, tau = {tau:g}, "
                                 f"theta = {theta:g}")
        self.K, self.tau, self.theta = float(K), float(tau), float(theta)
        self.ts, (self.lo, self.hi) = ts, limits
        self.y_op, self.u_op = y_op, u_op
        self.lam1 = (theta + tau) / (theta * tau) if lam1 is None else float(lam1)
        self.lam0 = self.lam1 ** 2 / 4 if lam0 is None else float(lam0)
        self.KD = 0.51 / abs(K) * (tau / theta) ** 0.76
        self.dlt = 0.68 + 0.12 * abs(K * self.KD) * self.lam1
        self.internal = internal_model
        self.phi = math.exp(-ts / tau)
        if theta / ts > MAX_DELAY_LINE:
            raise SynthesisError(f"the Camacho SMC's delay line would hold theta / ts = "
                                 f"{theta / ts:.3g} samples, more than {MAX_DELAY_LINE:.0e}")
        self.steps = max(1, round(theta / ts))
        self.state = {"delta": 0.0, "k_hat": 0.0}
        self.reset()

    def reset(self):
        self.r = 0.0
        self.integral = 0.0
        self.x_prev = None
        self.ym = 0.0
        # model outputs y_m(t − kTs), oldest first; a deque keeps a step O(1) for long delays
        self.hist = deque([0.0] * self.steps, maxlen=self.steps)
        self.u_last = 0.0
        self.status = 0

    def set_setpoint(self, r):
        self.r = float(r) - self.y_op

    def step(self, y):
        y = float(np.atleast_1d(y)[0]) - self.y_op
        X = y
        if self.internal:
            X = self.ym + (y - self.hist[0])          # Smith-predicted output
        e = self.r - X
        dx = 0.0 if self.x_prev is None else (X - self.x_prev) / self.ts
        self.x_prev = X
        self.integral += self.ts * e
        S = math.copysign(1.0, self.K) * (-dx + self.lam1 * e + self.lam0 * self.integral)
        th = self.theta * self.tau
        u = th / self.K * (X / th + self.lam0 * e) + self.KD * S / (abs(S) + self.dlt)
        self.status = int(Status.SATURATED) if (u > self.hi or u < self.lo) else 0
        u = min(max(u, self.lo), self.hi)
        # advance the internal model (delay-free FOPDT, exact ZOH) and its delay line
        self.hist.append(self.ym)             # drops the oldest
        self.ym = self.phi * self.ym + self.K * (1 - self.phi) * u
        self.state = {"delta": S, "k_hat": 0.0}
        self.u_last = u
        return u + self.u_op


class DecentralizedCamacho:
    """Camacho & Rojas (2000): one Camacho SMC per diagonal loop of a transfer matrix,
    with given λ1, λ0 per loop (Wood-Berry: 1.0599/0.4028 and 0.1/0.02; docs/method.md,
    Baselines)."""

    def __init__(self, loops, ts, limits, lam1=None, lam0=None):
        self.loops = [CamachoSMC(K, tau, theta, ts, limits,
                                 lam1=None if lam1 is None else lam1[i],
                                 lam0=None if lam0 is None else lam0[i])
                      for i, (K, tau, theta) in enumerate(loops)]
        self.status = 0
        self.state = {"delta": np.zeros(len(loops)), "k_hat": 0.0}

    def reset(self):
        for c in self.loops:
            c.reset()

    def set_setpoint(self, r):
        for c, v in zip(self.loops, np.atleast_1d(r)):
            c.set_setpoint(v)

    def step(self, y):
        u = np.array([c.step([v]) for c, v in zip(self.loops, np.atleast_1d(y))])
        self.status = max(c.status for c in self.loops)
        self.state = {"delta": np.array([c.state["delta"] for c in self.loops]), "k_hat": 0.0}
        return u
