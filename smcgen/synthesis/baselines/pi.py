"""PI controllers: discrete PI, the BLT tuning of Luyben (1986) and given (Sequential) settings.

Luyben, W. L. (1986), "Simple method for tuning SISO controllers in multivariable
systems", Ind. Eng. Chem. Process Des. Dev. 25, 654-660 (the biggest log-modulus
tuning, BLT):

1. per loop, the Ziegler-Nichols ultimate gain K_u and period P_u of G_ii;
2. PI settings K_c = K_u/(2.2 F), τ_I = F P_u/1.2 with one detuning factor F >= 1;
3. W(s) = −1 + det(I + G(s) G_c(s)), L_cm = 20 log10 |W/(1 + W)|; F is chosen so that
   max_ω L_cm = 2n dB (n loops).
The controller gains take the sign of the loop's process gain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from smcgen.schemes import Status

__all__ = ["BLTTuning", "ultimate_gain_fopdt", "blt_tuning", "PIController"]


def _freq_fopdt(K, tau, theta, w):
    return K * np.exp(-1j * w * theta) / (1j * w * tau + 1)


def ultimate_gain_fopdt(K: float, tau: float, theta: float) -> tuple[float, float]:
    """(K_u, P_u) of K e^{−θs}/(τs + 1): the phase is −π at ω_u (θω + atan(τω) = π)."""
    if theta <= 0:
        raise ValueError("a FOPDT without delay has no ultimate gain")
    w = brentq(lambda w: theta * w + math.atan(tau * w) - math.pi, 1e-9, math.pi / theta)
    return math.sqrt(1 + (tau * w) ** 2) / abs(K), 2 * math.pi / w


@dataclass(frozen=True)
class BLTTuning:
    F: float
    Kc: tuple            # signed like the process gains
    tau_i: tuple
    Ku: tuple
    Pu: tuple
    max_lcm_db: float


def blt_tuning(rows, n_db: float | None = None) -> BLTTuning:
    """BLT PI settings for a square matrix of FOPDT elements ``rows[i][j] = (K, τ, θ)``."""
    n = len(rows)
    target = 2.0 * n if n_db is None else n_db
    ku, pu = zip(*[ultimate_gain_fopdt(*rows[i][i]) for i in range(n)])
    w = np.logspace(-4, 2, 4000)
    G = np.array([[_freq_fopdt(*rows[i][j], w) for j in range(n)] for i in range(n)])

    def lcm_max(F):
        kc = [math.copysign(ku[i] / (2.2 * F), rows[i][i][0]) for i in range(n)]
        ti = [F * pu[i] / 1.2 for i in range(n)]
        gc = np.array([kc[i] * (1 + 1 / (1j * w * ti[i])) for i in range(n)])
        M = np.eye(n)[:, :, None] + G * gc[None, :, :]
        det = np.linalg.det(np.moveaxis(M, 2, 0))
        W = det - 1
        return float(np.max(20 * np.log10(np.abs(W / (1 + W)))))

    F = brentq(lambda F: lcm_max(F) - target, 1.0 + 1e-9, 50.0) if lcm_max(1.0) > target \
        else 1.0
    kc = tuple(math.copysign(ku[i] / (2.2 * F), rows[i][i][0]) for i in range(n))
    ti = tuple(F * pu[i] / 1.2 for i in range(n))
    return BLTTuning(F, kc, ti, tuple(ku), tuple(pu), lcm_max(F))


class PIController:
    """Discrete PI per loop, u = K_c (e + ∫e/τ_I), e = r − y, with clamping anti-windup.

    ``step(y) -> u`` in absolute units like the generated controllers; SISO or n loops
    (``y`` and the returned command are then sequences).
    """

    def __init__(self, kc, tau_i, ts: float, limits, y_op=0.0, u_op=0.0):
        self.kc = np.atleast_1d(np.asarray(kc, float))
        self.ti = np.atleast_1d(np.asarray(tau_i, float))
        self.ts = ts
        self.lo, self.hi = limits
        self.y_op = np.atleast_1d(np.asarray(y_op, float))
        self.u_op = np.atleast_1d(np.asarray(u_op, float))
        self.state = {"delta": 0.0, "k_hat": 0.0}
        self.reset()

    def reset(self):
        self.integral = np.zeros_like(self.kc)
        self.r = np.zeros_like(self.kc)
        self.status = 0

    def set_setpoint(self, r):
        self.r = np.atleast_1d(np.asarray(r, float)) - self.y_op

    def step(self, y):
        e = self.r - (np.atleast_1d(np.asarray(y, float)) - self.y_op)
        u = self.kc * (e + (self.integral + self.ts * e) / self.ti)
        clipped = np.clip(u, self.lo, self.hi)
        # integrate only where the command is not held at a limit (clamping anti-windup)
        free = clipped == u
        self.integral = np.where(free, self.integral + self.ts * e, self.integral)
        self.status = 0 if np.all(free) else int(Status.SATURATED)
        out = clipped + self.u_op
        return float(out[0]) if out.size == 1 else out
