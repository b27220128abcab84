"""Python reference implementation of a controller step, for checking the generated C.

In: a :class:`~smcgen.ir.ControllerLaw`. Out: an object with the same
``step(y) -> u`` / ``reset()`` / ``state`` / ``status`` interface as the compiled
controller, evaluating the law with SymPy's ``lambdify`` (not CasADi), so the
SymPy→CasADi translation is checked too. The step follows the algorithm of
:mod:`smcgen.synthesis.adaptive` operation by operation.
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from smcgen.ir import ControllerLaw

__all__ = ["ReferenceController", "STATUS_BAD_MEASUREMENT", "STATUS_SATURATED",
           "STATUS_A_GUARD"]

STATUS_BAD_MEASUREMENT = 1   # non-finite/out-of-range measurement or intermediate: held
STATUS_SATURATED = 2         # command clipped to the input limits
STATUS_A_GUARD = 4           # |a(x̂)| below its guard: divided by ±guard instead


def _rk4(rhs, x, u, h, steps):
    for _ in range(steps):
        k1 = rhs(x, u)
        k2 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k1)], u)
        k3 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k2)], u)
        k4 = rhs([xi + h * ki for xi, ki in zip(x, k3)], u)
        x = [xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
             for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
    return x


class ReferenceController:
    """The ``adaptive_smc`` step in plain Python floats (see module docstring)."""

    def __init__(self, law: ControllerLaw):
        self.law = law
        fl = law.functions["law"]
        x = list(law.x)
        self._law = sp.lambdify(list(fl["inputs"]), list(fl["outputs"]), "math")
        pr = law.functions["pred"]
        rhs = sp.lambdify([x, law.u], list(pr["rhs"]), "math")
        self._rhs = lambda xv, uv: rhs(xv, uv)
        self._h = float(pr["h"])
        self._steps = int(pr["steps"])
        self._obs = None
        if "obs" in law.functions:
            ob = law.functions["obs"]
            self._obs = sp.lambdify([x, law.u, list(ob["extra"])], list(ob["rhs"]), "math")
        self.c = dict(law.constants)
        self.i = dict(law.int_constants)
        self.xop = list(law.arrays["XOP"])
        self.ymax = list(law.arrays["YMAX"])
        self.meas = list(law.arrays["MEAS_IDX"])
        self.reset()

    def reset(self) -> None:
        n = self.i["NX"]
        self.xs = [0.0] * n
        self.xt = [0.0] * n
        self.ubuf = [0.0] * self.i["NBUF"]
        self.head = 0
        self.k_hat = self.c["K0"]
        self.u_last = 0.0
        self.t = 0.0
        self.delta = 0.0
        self.xo = list(self.law.arrays["XO0"])
        self.status = 0

    @property
    def state(self) -> dict:
        return {"xs": np.array(self.xs), "xt": np.array(self.xt), "ubuf": np.array(self.ubuf),
                "k_hat": self.k_hat, "u_last": self.u_last, "t": self.t, "delta": self.delta,
                "xo": np.array(self.xo), "head": self.head,
                "status": self.status}

    def step(self, y) -> float:
        c, i = self.c, self.i
        flags = 0
        valid = True
        x = [0.0] * i["NX"]
        for j, idx in enumerate(self.meas):
            v = float(y[j]) - self.xop[idx]
            if not math.isfinite(v) or abs(v) > self.ymax[j]:
                valid = False
            x[idx] = v
        delta = 0.0
        if valid:
            if self._obs is not None:
                x = list(self.xo)      # the observer's estimate replaces the measurement (4.57)
            xhat = ([xv + a - b for xv, a, b in zip(x, self.xs, self.xt)] if i["USE_PRED"]
                    else x)
            try:
                e = math.exp(-c["LAMBDA_S"] * self.t)
                delta, a, b = (float(v) for v in self._law(xhat, [e]))
            except (OverflowError, ValueError, ZeroDivisionError):
                valid = False
            else:
                if not (math.isfinite(delta) and math.isfinite(a) and math.isfinite(b)):
                    valid = False
        if valid:
            s = delta / c["BETA"]
            s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
            v = -self.k_hat * delta - s * (c["FMAX"] + abs(delta)) / c["BMIN"]
            den = a
            if abs(a) < c["AGUARD"]:
                den = c["ASIGN"] * c["AGUARD"]
                flags |= STATUS_A_GUARD
            cmd = (v - b) / den
            if not math.isfinite(cmd):
                valid = False
        if not valid:
            cmd = self.u_last
            flags |= STATUS_BAD_MEASUREMENT
        if cmd > c["UHI"]:
            cmd = c["UHI"]
            flags |= STATUS_SATURATED
        elif cmd < c["ULO"]:
            cmd = c["ULO"]
            flags |= STATUS_SATURATED
        if valid:
            k = self.k_hat + c["TS"] * c["GAMMA"] * delta * delta
            self.k_hat = k if k < c["KMAX"] else c["KMAX"]
        if i["USE_PRED"] and i["DELAY_STEPS"] > 0:
            ud = self.ubuf[self.head]
            self.ubuf[self.head] = cmd
            self.head = (self.head + 1) % i["NBUF"]
        else:
            ud = cmd
        if self._obs is not None:
            m = self.meas[0]
            ym = float(y[0]) - self.xop[m] if valid else self.xo[m]
            obs = self._obs
            self.xo = _rk4(lambda xv, uv: obs(xv, uv, [ym]), self.xo, ud, self._h, self._steps)
        if i["USE_PRED"]:
            self.xs = _rk4(self._rhs, self.xs, cmd, self._h, self._steps)
            self.xt = _rk4(self._rhs, self.xt, ud, self._h, self._steps)
        self.u_last = cmd
        self.t += c["TS"]
        if valid:
            self.delta = delta
        self.status = flags
        return cmd + c["UOP"]
