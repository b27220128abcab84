"""PID-based sliding mode control (PIDSMC), the chapter 5 baseline (thesis §5.4.3).

Source: Li, Wang and Gao (2001), as the thesis summarises it — "a compensation of
process nonlinearity, a linear feedback of state tracking errors, and a PID control of
the sliding surface ... an adaptive strategy is utilized to tune the PID parameters
online" with initial K_p = 6, K_i = 0.2, K_d = 0.5, λ = 2 and adaptation rates γ1 = γ2
(docs/method.md, Baselines). The paper is not in the thesis text; this is our reading of
that summary (docs/decisions.md 53), on the normal form of the model (3.4)-(3.8):

    s = Σ_{i=1}^{ρ} C(ρ−1, i−1) λ^{ρ−i} ξ_i − λ^{ρ−1} r   (ρ = 2: s = ξ2 + λ (ξ1 − r))
    u = [ −b − Σ_{i=1}^{ρ−1} C(ρ−1, i−1) λ^{ρ−i} ξ_{i+1}       nonlinearity compensation
          − (K_p s + K_i ∫s dt + K_d ṡ) ] / a                + state feedback + PID of s
    K_p(k+1) = K_p(k) + γ1 s(k)²,  K_i(k+1) = K_i(k) + γ2 s(k) ∫s dt   (gradient steps)

updated once per sample (as discrete adaptive PID rules are written; with a T_s factor
the thesis's γ ∈ {0.01, 0.1, 0.2} would change nothing visible, while the thesis reports
that γ changes the response markedly), at the estimate of the model's own sliding
observer (the proposed controller's, so both see the same x̂), ṡ by backward difference,
∫s by a rectangle sum frozen while the command is saturated (anti-windup), K_d fixed.
A setpoint r (deviation of the output, ``set_setpoint`` in absolute units as every
controller's) enters the tracking error of ξ_1 = h, the only one of the ξ_i it shifts.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from smcgen.errors import SynthesisError
from smcgen.schemes import Status
from smcgen.synthesis.integrate import rk4

__all__ = ["PidSmc", "DEFAULTS"]

DEFAULTS = {"Kp": 6.0, "Ki": 0.2, "Kd": 0.5, "lambda": 2.0, "gamma": [0.01, 0.1, 0.2]}


class PidSmc:
    """``step(y) -> u`` in absolute units, like the generated controllers."""

    #: it reads the controller's measured states (the others read the output)
    reads_states = True

    def __init__(self, an, law, gamma: float, settings=None):
        cfg = {**DEFAULTS, **dict(settings or {})}
        model = an.model
        ss = model.state_space
        nominal = model.nominal_values()
        x = list(ss.x)
        rho = an.relative_degree
        lam = float(cfg["lambda"])
        c = [math.comb(rho - 1, i) * lam ** (rho - 1 - i) for i in range(rho)]  # c_ρ = 1
        xi = [sp.sympify(e).xreplace(nominal) for e in an.lie[:rho + 1]]
        nf = an.normal_form
        if nf is None:
            raise SynthesisError(
                "the pidsmc baseline (Li, Wang & Gao 2001) cancels the output's "
                "input-output dynamics and needs a minimum-phase output with a normal form; "
                f"the output of {model.name} is non-minimum phase: remove pidsmc from the "
                "scenario's compare list")
        s_expr = sp.Add(*[ci * e for ci, e in zip(c, xi[:rho])])
        fb = sp.Add(*[c[i] * xi[i + 1] for i in range(rho - 1)]) if rho > 1 else sp.S.Zero
        exprs = [s_expr, fb, sp.sympify(nf.a).xreplace(nominal),
                 sp.sympify(nf.b).xreplace(nominal)]
        self._f = sp.lambdify([x], exprs, "math")
        #: (states, [s, fb, a, b]) and the observer's RK4Function (or None): what the C of
        #: smcgen.codegen.baselines evaluates through CasADi
        self.c_law = (tuple(x), tuple(exprs))
        self.c_observer = law.functions.get("obs")
        self.c1 = float(c[0])              # the weight of ξ_1 = h in s: the setpoint's
        self.y_op = float(ss.output_op)
        self.kp0, self.ki0, self.kd = float(cfg["Kp"]), float(cfg["Ki"]), float(cfg["Kd"])
        self.g1 = self.g2 = float(gamma)
        self.ts = float(law.constants["TS"])
        self.lo, self.hi = law.constants["ULO"], law.constants["UHI"]
        self.u_op = law.constants["UOP"]
        self.xop = list(law.arrays["XOP"])
        self.meas = list(law.arrays["MEAS_IDX"])
        self._obs = None
        if "obs" in law.functions:
            ob = law.functions["obs"]
            self._obs = sp.lambdify([x, law.u, list(ob.extra)], list(ob.rhs), "math")
            self._h, self._steps = float(ob.h), int(ob.steps)
        self.xo0 = list(law.arrays["XO0"])
        self.reset()

    def reset(self):
        self.kp, self.ki = self.kp0, self.ki0
        self.si = 0.0
        self.s_prev = None
        self.u_last = 0.0
        self.xo = list(self.xo0)
        self.r = 0.0
        self.status = 0
        self.state = {"delta": 0.0, "k_hat": 0.0}

    def set_setpoint(self, r) -> None:
        """Output setpoint in absolute units (the deviation r enters s as −λ^{ρ−1} r)."""
        self.r = float(r) - self.y_op

    def step(self, y) -> float:
        y = np.atleast_1d(np.asarray(y, dtype=float))
        x = [0.0] * len(self.xop)
        for j, idx in enumerate(self.meas):
            x[idx] = float(y[j]) - self.xop[idx]
        xe = list(self.xo) if self._obs is not None else x
        s, fb, a, b = (float(v) for v in self._f(xe))
        s -= self.c1 * self.r
        sdot = 0.0 if self.s_prev is None else (s - self.s_prev) / self.ts
        self.s_prev = s
        v = -(self.kp * s + self.ki * self.si + self.kd * sdot)
        u = (-b - fb + v) / a
        flags = 0
        if u > self.hi or u < self.lo:
            u, flags = min(max(u, self.lo), self.hi), Status.SATURATED
        else:
            self.si += self.ts * s                     # anti-windup: frozen when saturated
        self.kp += self.g1 * s * s                     # per sample (see module docstring)
        self.ki += self.g2 * s * self.si
        if self._obs is not None:
            m = self.meas[0]
            ym = float(y[0]) - self.xop[m]
            obs = self._obs
            self.xo = rk4(lambda xv, uv: obs(xv, uv, [ym]), self.xo, u, self._h, self._steps)
        self.u_last = u
        self.status = int(flags)
        self.state = {"delta": s, "k_hat": self.kp}
        return u + self.u_op
