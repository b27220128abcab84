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
from smcgen.schemes import SchemeName, Status, get_scheme
from smcgen.synthesis.integrate import rk4

__all__ = ["ReferenceController", "NmpReference", "LinearReference", "DecentralizedReference",
           "make_reference", "hold_and_clip", "STATUS_BAD_MEASUREMENT", "STATUS_SATURATED",
           "STATUS_A_GUARD", "STATUS_BLEND_HELD"]

# the status bits (defined once, smcgen.schemes.Status), under their former names
STATUS_BAD_MEASUREMENT = Status.BAD_MEASUREMENT
STATUS_SATURATED = Status.SATURATED
STATUS_A_GUARD = Status.A_GUARD
STATUS_BLEND_HELD = Status.BLEND_HELD


def hold_and_clip(cmd: float, valid: bool, flags: int, u_last: float, c) -> tuple:
    """(command, flags) as the C templates finish a step: the last command is held after a
    rejected measurement (bit 1), then the command is clipped to the limits (bit 2)."""
    if not valid:
        cmd = u_last
        flags |= STATUS_BAD_MEASUREMENT
    if cmd > c["UHI"]:
        return c["UHI"], flags | STATUS_SATURATED
    if cmd < c["ULO"]:
        return c["ULO"], flags | STATUS_SATURATED
    return cmd, flags


def _delayed_command(ref, cmd: float) -> float:
    """The command DELAY_STEPS samples ago from the ring buffer, storing ``cmd`` (as the C)."""
    i = ref.i
    if not (i["USE_PRED"] and i["DELAY_STEPS"] > 0):
        return cmd
    ud = ref.ubuf[ref.head]
    ref.ubuf[ref.head] = cmd
    ref.head = (ref.head + 1) % i["NBUF"]
    return ud


class NonlinearReferenceBase:
    """What the nonlinear references share: the lambdified law, the predictor model and
    the observer of a ControllerLaw, its constants, and the end of the step that advances
    the observer (4.56) and the predictor (3.20) exactly as the C templates do."""

    # set by each scheme's reset()
    xs: list[float]
    xt: list[float]
    xo: list[float]
    ubuf: list[float]
    head: int
    r: float
    yf: list[float]
    yf_ready: bool

    def __init__(self, law: ControllerLaw):
        self.law = law
        fl = law.functions["law"]
        x = list(law.x)
        self._law = sp.lambdify([list(g) for g in fl.inputs], list(fl.outputs), "math")
        pr = law.functions["pred"]
        rhs = sp.lambdify([x, law.u], list(pr.rhs), "math")
        self._rhs = lambda xv, uv: rhs(xv, uv)
        self._h = float(pr.h)
        self._steps = int(pr.steps)
        self._out = None
        if "out" in law.functions:
            fo = law.functions["out"]
            self._out = sp.lambdify([list(g) for g in fo.inputs], list(fo.outputs), "math")
        self._obs = None
        if "obs" in law.functions:
            ob = law.functions["obs"]
            self._obs = sp.lambdify([x, law.u, list(ob.extra)], list(ob.rhs), "math")
        self.c = dict(law.constants)
        self.i = dict(law.int_constants)
        self.xop = list(law.arrays["XOP"])
        self.ylo = list(law.arrays["YLO"])
        self.yhi = list(law.arrays["YHI"])
        self.meas = list(law.arrays["MEAS_IDX"])
        self.reset()

    def reset(self) -> None:  # pragma: no cover - each scheme resets its own state
        raise NotImplementedError

    def set_setpoint(self, r: float) -> None:
        """Output setpoint in absolute units; ValueError outside [RLO, RHI] (as the C's
        NAME_set_setpoint, which returns NAME_ERR_RANGE and keeps the setpoint)."""
        rd = float(r) - self.c["YOP"]
        if not (math.isfinite(rd) and self.c["RLO"] <= rd <= self.c["RHI"]):
            raise ValueError(f"{self.law.name}: setpoint {r!r} refused (not finite or outside "
                             "the accepted range)")
        self.r = rd

    def _measure(self, y):
        """(deviation state with the measured entries, valid) as the C reads y."""
        valid = True
        x = [0.0] * self.i["NX"]
        for j, idx in enumerate(self.meas):
            v = float(y[j]) - self.xop[idx]
            if not math.isfinite(v) or v < self.ylo[j] or v > self.yhi[j]:
                valid = False
            x[idx] = v
        if valid and self.i.get("USE_FILT"):
            a = self.c["FILT_A"]
            for j, idx in enumerate(self.meas):
                self.yf[j] = self.yf[j] + a * (x[idx] - self.yf[j]) if self.yf_ready else x[idx]
                x[idx] = self.yf[j]
            self.yf_ready = True
        return x, valid

    def _predict(self, x: list) -> list:
        """x̂ from the state now, as the C ``predict``: re-anchored (the model integrated from
        x over the commands in flight, oldest first) or the thesis's x + x* − x̃ (3.20c)."""
        i = self.i
        if i.get("REANCHOR"):
            xh = list(x)
            for k in range(i["DELAY_STEPS"]):
                xh = rk4(self._rhs, xh, self.ubuf[(self.head + k) % i["NBUF"]], self._h,
                         self._steps)
            return xh
        if i["USE_PRED"]:
            return [xv + a - b for xv, a, b in zip(x, self.xs, self.xt)]
        return list(x)

    def _advance(self, y, valid: bool, cmd: float) -> None:
        """Observer with the delayed command, predictor x* with cmd and x~ with it (3.20b)."""
        ud = _delayed_command(self, cmd)
        if self._obs is not None:
            m = self.meas[0]
            ym = float(y[0]) - self.xop[m] if valid else self.xo[m]
            obs = self._obs
            self.xo = rk4(lambda xv, uv: obs(xv, uv, [ym]), self.xo, ud, self._h, self._steps)
        if self.i["USE_PRED"] and not self.i.get("REANCHOR"):
            self.xs = rk4(self._rhs, self.xs, cmd, self._h, self._steps)
            self.xt = rk4(self._rhs, self.xt, ud, self._h, self._steps)


class ReferenceController(NonlinearReferenceBase):
    """The ``adaptive_smc`` / ``seom_smc`` step in plain Python floats (mirrors
    nonlinear_smc.c.tmpl operation by operation)."""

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
        self.r = 0.0
        self.sigma = 0.0
        self.yf = [0.0] * self.i["NY"]
        self.yf_ready = False
        self.xo = list(self.law.arrays["XO0"])
        self.status = 0

    @property
    def state(self) -> dict:
        return {"xs": np.array(self.xs), "xt": np.array(self.xt), "ubuf": np.array(self.ubuf),
                "k_hat": self.k_hat, "u_last": self.u_last, "t": self.t, "delta": self.delta,
                "r": self.r, "sigma": self.sigma, "xo": np.array(self.xo), "head": self.head,
                "status": self.status}

    def step(self, y) -> float:
        c, i = self.c, self.i
        flags = 0
        x, valid = self._measure(y)
        use_int = bool(i.get("USE_INT"))
        delta, cmd, em = 0.0, self.u_last, 0.0   # a rejected sample holds the last command
        if valid:
            if self._obs is not None:
                x = list(self.xo)      # the observer's estimate replaces the measurement (4.57)
            try:
                e = math.exp(-c["LAMBDA_S"] * self.t)
                if e < c.get("EHOLD", 0.0):
                    e = c["EHOLD"]
                    flags |= STATUS_BLEND_HELD
                xhat = self._predict(x)
                d0, a, b = (float(v) for v in self._law(xhat, [e]))
                delta = d0 - c["C1"] * self.r
                if use_int and self._out is not None:
                    em = float(self._out(x)[0]) - self.r
                    delta += c["CI"] * self.sigma
            except (OverflowError, ValueError, ZeroDivisionError):
                valid = False
            else:
                if not all(math.isfinite(v) for v in (delta, a, b, em)):
                    valid = False
        if valid:
            v = self._reaching(delta)
            den, flags = self._guarded(a, flags)
            cmd = (v - b - c["CI"] * em) / den if use_int else (v - b) / den
            if not math.isfinite(cmd):
                valid = False
        raw = cmd if valid else self.u_last
        cmd, flags = hold_and_clip(cmd, valid, flags, self.u_last, c)
        if valid:
            self._adapt(delta)
            if use_int and (not i.get("ANTI_WINDUP") or raw == cmd
                            or c["ASIGN"] * em * (raw - cmd) > 0.0):
                self.sigma += c["TS"] * em
        return self._finish(y, valid, cmd, delta, flags)

    # -- the parts of the ch. 3 step shared by the schemes built on it ----------------
    def _reaching(self, delta: float) -> float:
        """v̂ = −k̂ δ − sat(δ/β) (f̂_max + κ|δ|)/b̂_min (3.22)."""
        c = self.c
        s = delta / c["BETA"]
        s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
        return -self.k_hat * delta - s * (c["FMAX"] + c["KAPPA"] * abs(delta)) / c["BMIN"]

    def _guarded(self, a: float, flags: int) -> tuple:
        """(divisor, flags): a, or ±a_guard with bit 4 when |a| is below the guard."""
        c = self.c
        if abs(a) < c["AGUARD"]:
            return c["ASIGN"] * c["AGUARD"], flags | STATUS_A_GUARD
        return a, flags

    def _adapt(self, delta: float) -> None:
        """k̂' = γ̃ δ_Δ² − leak (k̂ − k̂(0)), explicit Euler, projected onto [KMIN, KMAX]."""
        c = self.c
        dz = max(abs(delta) - c["DEADZONE"], 0.0)
        k = self.k_hat + c["TS"] * (c["GAMMA"] * dz * dz - c["LEAK"] * (self.k_hat - c["K0"]))
        self.k_hat = c["KMAX"] if k > c["KMAX"] else (c["KMIN"] if k < c["KMIN"] else k)

    def _finish(self, y, valid: bool, cmd: float, delta: float, flags: int) -> float:
        """The end of every step: predictor and observer, clock, monitoring, status."""
        self._advance(y, valid, cmd)
        self.u_last = cmd
        self.t += self.c["TS"]
        if valid:
            self.delta = delta
        self.status = int(flags)
        return cmd + self.c["UOP"]


class NmpReference(ReferenceController):
    """The ``nmp_smc`` step in plain Python (mirrors nmp_smc.c.tmpl): the ch. 3 law on the
    auxiliary output y_e, whose setpoint r_e = g_s r + K_o σ_o an outer integral of the
    measured error r − y moves."""

    def reset(self) -> None:
        super().reset()
        self.sigma_o = 0.0
        self.r_e = 0.0

    @property
    def state(self) -> dict:
        return {**super().state, "sigma_o": self.sigma_o, "r_e": self.r_e}

    def step(self, y) -> float:
        c = self.c
        flags = 0
        x, valid = self._measure(y)
        delta, cmd, eo, re = 0.0, self.u_last, 0.0, 0.0
        if valid:
            if self._obs is not None:
                x = list(self.xo)
            try:
                xhat = self._predict(x)
                he, a, b = (float(v) for v in self._law(xhat, [1.0]))
                out = self._out
                assert out is not None          # nmp_smc always has its output function
                eo = self.r - float(out(x)[0])
                re = c["GS"] * self.r + c["KO"] * self.sigma_o
                delta = he - re
            except (OverflowError, ValueError, ZeroDivisionError):
                valid = False
            else:
                if not all(math.isfinite(v) for v in (delta, a, b, eo)):
                    valid = False
        if valid:
            v = self._reaching(delta)
            den, flags = self._guarded(a, flags)
            cmd = (v - b) / den
            if not math.isfinite(cmd):
                valid = False
        raw = cmd if valid else self.u_last
        cmd, flags = hold_and_clip(cmd, valid, flags, self.u_last, c)
        if valid:
            self._adapt(delta)
            if raw == cmd or c["ASIGN"] * c["KO"] * eo * (raw - cmd) < 0.0:
                self.sigma_o += c["TS"] * eo
            self.r_e = re
        return self._finish(y, valid, cmd, delta, flags)


class LinearReference:
    """The ``sopdt_smc`` / ``fopdt_smc`` step in plain Python (mirrors linear_smc.c.tmpl)."""

    def __init__(self, law: ControllerLaw):
        self.law = law
        self.c = dict(law.constants)
        self.i = dict(law.int_constants)
        n = self.i["NX"]
        self.phi = [list(law.arrays["PHI"][k * n:(k + 1) * n]) for k in range(n)]
        self.gam = list(law.arrays["GAM"])
        self.sopdt = law.scheme == SchemeName.SOPDT
        self.reset()

    def reset(self) -> None:
        n = self.i["NX"]
        self.xs, self.xt = [0.0] * n, [0.0] * n
        self.ubuf = [0.0] * self.i["NBUF"]
        self.head = 0
        self.xint = self.r = self.u_last = self.t = self.delta = 0.0
        self.status = 0

    def set_setpoint(self, r: float) -> None:
        self.r = r - self.c["YOP"]

    @property
    def state(self) -> dict:
        return {"xs": np.array(self.xs), "xt": np.array(self.xt), "ubuf": np.array(self.ubuf),
                "xint": self.xint, "r": self.r, "u_last": self.u_last, "t": self.t,
                "delta": self.delta, "head": self.head, "status": self.status,
                "k_hat": 0.0}

    def _advance(self, x, u):
        n = len(x)
        return [self.gam[i] * u + sum(self.phi[i][j] * x[j] for j in range(n))
                for i in range(n)]

    def step(self, y) -> float:
        c = self.c
        flags, valid = 0, True
        yd = float(y[0]) - c["YOP"]
        if (not math.isfinite(yd) or yd < self.law.arrays["YLO"][0]
                or yd > self.law.arrays["YHI"][0]):
            valid = False
        cmd = delta = 0.0
        if valid:
            if self.sopdt:
                xh1 = self.xs[0] + yd - self.xt[0]
                xh2 = self.xs[1]
                dmax = (c["D1"] * c["A1"] * abs(xh1) + c["D2"] * c["A2"] * abs(xh2)
                        + c["D3"] * c["B1"] * c["UBAR"])
                delta = c["C1"] * (xh1 - self.r) + c["C2"] * xh2
                sat = max(-1.0, min(1.0, delta / c["BETA"]))
                cmd = ((c["A1"] * xh1 + (c["A2"] - c["C1"] / c["C2"]) * xh2) / c["B1"]
                       - (c["ALPHA"] + c["C2"] * dmax) * sat / (c["B1"] * c["C2"]))
            else:
                xh2 = self.xs[0] + yd - self.xt[0]
                wmax = c["D1"] * c["AA"] * abs(xh2) + c["D2"] * c["BB"] * c["UBAR"]
                delta = c["C1"] * self.xint + c["C2"] * (xh2 - self.r)
                sat = max(-1.0, min(1.0, delta / c["BETA"]))
                cmd = (((c["AA"] * c["C2"] - c["C1"]) * xh2 + c["C1"] * self.r
                        - (c["ALPHA"] + c["C2"] * wmax) * sat) / (c["BB"] * c["C2"]))
            if not (math.isfinite(cmd) and math.isfinite(delta)):
                valid = False
            elif not self.sopdt:
                self.xint += c["TS"] * (self.xs[0] + yd - self.xt[0] - self.r)
        cmd, flags = hold_and_clip(cmd, valid, flags, self.u_last, c)
        ud = _delayed_command(self, cmd)
        self.xs = self._advance(self.xs, cmd)
        self.xt = self._advance(self.xt, ud)
        self.u_last = cmd
        self.t += c["TS"]
        if valid:
            self.delta = delta
        self.status = int(flags)
        return cmd + c["UOP"]


class DecentralizedReference:
    """The ``decentralized_smc`` step in plain Python (mirrors decentralized_smc.c.tmpl)."""

    def __init__(self, law: ControllerLaw):
        self.law = law
        self.c = dict(law.constants)
        self.a = dict(law.arrays)
        self.n = law.int_constants["NX"]
        self.dmax = law.int_constants["NBUF"]
        self.reset()

    def reset(self) -> None:
        n = self.n
        self.xs, self.xt, self.xint = [0.0] * n, [0.0] * n, [0.0] * n
        self.r, self.u_last, self.delta = [0.0] * n, [0.0] * n, [0.0] * n
        self.ubuf = [0.0] * (n * self.dmax)
        self.head = 0
        self.t = 0.0
        self.status = 0

    def set_setpoint(self, r) -> None:
        self.r = [float(v) for v in np.atleast_1d(r)]

    @property
    def state(self) -> dict:
        return {"xs": np.array(self.xs), "xt": np.array(self.xt), "delta": np.array(self.delta),
                "k_hat": 0.0, "ubuf": np.array(self.ubuf), "head": self.head}

    def step(self, y):
        c, a, n, dm = self.c, self.a, self.n, self.dmax
        y = [float(v) for v in y]
        valid = all(math.isfinite(v) and a["YLO"][i] <= v <= a["YHI"][i]
                    for i, v in enumerate(y))
        flags = 0
        v = [0.0] * n
        delta = [0.0] * n
        if valid:
            for i in range(n):
                xh2 = self.xs[i] + y[i] - self.xt[i]
                w = (c["WMAX"] if c["WMAX"] >= 0.0 else
                     c["D1"] * a["AA"][i] * abs(xh2) + c["D2"] * a["BB"][i] * c["UBAR"])
                delta[i] = c["C1"] * self.xint[i] + c["C2"] * (xh2 - self.r[i])
                sat = max(-1.0, min(1.0, delta[i] / c["BETA"]))
                v[i] = (((a["AA"][i] * c["C2"] - c["C1"]) * xh2 + c["C1"] * self.r[i]
                         - (c["ALPHA"] + c["C2"] * w) * sat) / (a["BB"][i] * c["C2"]))
                if not math.isfinite(v[i]):
                    valid = False
        ul = [0.0] * n
        for i in range(n):
            if valid:
                acc = 0.0
                for j in range(n):
                    acc += a["MDEC"][i * n + j] * v[j]
                ul[i] = acc
            else:
                ul[i] = self.u_last[i]
            if ul[i] > c["UHI"]:
                ul[i], flags = c["UHI"], flags | STATUS_SATURATED
            elif ul[i] < c["ULO"]:
                ul[i], flags = c["ULO"], flags | STATUS_SATURATED
        if not valid:
            flags |= STATUS_BAD_MEASUREMENT
        out = [0.0] * n
        for i in range(n):
            if valid:
                self.xint[i] += c["TS"] * (self.xs[i] + y[i] - self.xt[i] - self.r[i])
                self.delta[i] = delta[i]
            d = a["DELAY"][i]
            ud = self.ubuf[i * dm + (self.head + dm - d) % dm] if d > 0 else ul[i]
            self.ubuf[i * dm + self.head] = ul[i]
            self.xs[i] = a["PHI"][i] * self.xs[i] + a["GAM"][i] * ul[i]
            self.xt[i] = a["PHI"][i] * self.xt[i] + a["GAM"][i] * ud
            self.u_last[i] = ul[i]
            out[a["PAIR"][i]] = ul[i]
        self.head = (self.head + 1) % dm
        self.t += c["TS"]
        self.status = int(flags)
        return np.array(out)


def make_reference(law: ControllerLaw):
    """The Python reference controller of ``law``'s scheme (the registry's
    :meth:`~smcgen.schemes.Scheme.reference_class`)."""
    return get_scheme(law.scheme).reference_class()(law)
