"""Python reference of the ``smc_nfc`` step (mirrors ``codegen/templates/nfc_smc.c.tmpl``).

The law functions come from SymPy's ``lambdify`` (not CasADi), the networks are plain
Python floats in the order of the C loops, and the delayed model of the predictor is
integrated as (3.20b) prints it — so the equality tests check the SymPy→CasADi
translation, the network code and the x* history of the C independently.
Equations: see :mod:`smcgen.synthesis.nfc`.
"""
from __future__ import annotations

import math

import numpy as np

from smcgen.runtime.reference import STATUS_A_GUARD, NonlinearReferenceBase, hold_and_clip

__all__ = ["NfcReference"]


def _move(x: list, dx: list, i: int, step: float, beta: float) -> None:
    nx = x[i] + step + beta * dx[i]
    dx[i] = nx - x[i]
    x[i] = nx


class NfcReference(NonlinearReferenceBase):
    """The ``smc_nfc`` step in plain Python (see module docstring)."""

    def reset(self) -> None:
        i, a = self.i, self.law.arrays
        n = i["NX"]
        self.xs, self.xt = [0.0] * n, [0.0] * n
        self.ubuf = [0.0] * i["NBUF"]
        self.head = 0
        self.w, self.dw = list(a["W0"]), [0.0] * i["NR"]
        self.ac, self.dac = list(a["AC0"]), [0.0] * (2 * i["NT"])
        self.bw, self.dbw = list(a["BW0"]), [0.0] * (2 * i["NT"])
        self.m_prev = [0.0, 0.0]
        self.w2, self.dw2 = list(a["W20"]), [0.0] * (i["MH"] * i["MI"])
        self.th2, self.dth2 = list(a["TH20"]), [0.0] * i["MH"]
        self.w3, self.dw3 = list(a["W30"]), [0.0] * i["MH"]
        self.th3, self.dth3 = list(a["TH30"]), [0.0]
        self.at, self.dat = [1.0], [0.0]
        self.s1, self.s2 = [0.0] * i["MI"], [0.0] * i["MH"]
        self.dhist, self.uhist = [0.0] * i["MQ"], [0.0] * i["MQ"]
        self.dtil = self.net3 = self.dsens = self.unfc = 0.0
        self.u_last = self.t = self.delta = 0.0
        self.r = 0.0
        self.k = 0
        self.xo = list(a["XO0"])
        self.status = 0

    @property
    def state(self) -> dict:
        return {"xs": np.array(self.xs), "xt": np.array(self.xt), "w": np.array(self.w),
                "ac": np.array(self.ac), "bw": np.array(self.bw), "w2": np.array(self.w2),
                "w3": np.array(self.w3), "th2": np.array(self.th2), "at": self.at[0],
                "dtil": self.dtil, "dsens": self.dsens, "unfc": self.unfc,
                "u_last": self.u_last, "t": self.t, "delta": self.delta, "k": self.k,
                "r": self.r,
                "xo": np.array(self.xo), "status": self.status}

    # -- networks (same operations, same order as the C) -------------------------------
    def _nfc_pass(self, m1: float, m2: float):
        nt = self.i["NT"]
        mu1, mu2 = [0.0] * nt, [0.0] * nt
        for j in range(nt):
            d1 = (m1 - self.ac[j]) / self.bw[j]
            d2 = (m2 - self.ac[nt + j]) / self.bw[nt + j]
            mu1[j] = math.exp(-d1 * d1)
            mu2[j] = math.exp(-d2 * d2)
        num = den = 0.0
        for j in range(nt):
            for l in range(nt):
                mu = mu1[j] * mu2[l]
                num += mu * self.w[j * nt + l]
                den += mu
        return (num / den if den > 1e-300 else 0.0), mu1, mu2, den

    def _learn(self, delta: float) -> None:
        c, i = self.c, self.i
        nt, mh, mi = i["NT"], i["MH"], i["MI"]
        eta_s, beta_s = c["ETA_S"], c["BETA_S"]
        err = delta - self.dtil
        t3 = math.tanh(0.5 * self.net3)
        d3 = 0.5 * self.at[0] * (1.0 - t3) * (1.0 + t3)
        d2 = [0.5 * (1.0 - s) * (1.0 + s) for s in self.s2]
        w3old = list(self.w3)
        for h in range(mh):
            for j in range(mi):
                _move(self.w2, self.dw2, h * mi + j,
                      eta_s * err * d3 * w3old[h] * d2[h] * self.s1[j], beta_s)
            _move(self.w3, self.dw3, h, eta_s * err * d3 * self.s2[h], beta_s)
            _move(self.th2, self.dth2, h, eta_s * err * d3 * w3old[h] * d2[h], beta_s)
        _move(self.th3, self.dth3, 0, eta_s * err * d3, beta_s)
        _move(self.at, self.dat, 0, eta_s * err * t3, beta_s)
        ustar, mu1, mu2, total = self._nfc_pass(*self.m_prev)
        if not total > 1e-300:
            return
        g = delta * self.dsens
        ga1, ga2, gb1, gb2 = [0.0] * nt, [0.0] * nt, [0.0] * nt, [0.0] * nt
        for j in range(nt):
            r1 = r2 = 0.0
            for l in range(nt):
                r1 += mu2[l] * (self.w[j * nt + l] - ustar)
                r2 += mu1[l] * (self.w[l * nt + j] - ustar)
            e1 = self.m_prev[0] - self.ac[j]
            e2 = self.m_prev[1] - self.ac[nt + j]
            ga1[j] = g * r1 / total * mu1[j] * 2.0 * e1 / (self.bw[j] * self.bw[j])
            ga2[j] = g * r2 / total * mu2[j] * 2.0 * e2 / (self.bw[nt + j] * self.bw[nt + j])
            gb1[j] = ga1[j] * e1 / self.bw[j]
            gb2[j] = ga2[j] * e2 / self.bw[nt + j]
        eta_r, beta_r = c["ETA_R"], c["BETA_R"]
        for j in range(nt):
            for l in range(nt):
                _move(self.w, self.dw, j * nt + l, -eta_r * g * mu1[j] * mu2[l] / total, beta_r)
        for j in range(nt):
            _move(self.ac, self.dac, j, -eta_r * ga1[j], beta_r)
            _move(self.ac, self.dac, nt + j, -eta_r * ga2[j], beta_r)
            _move(self.bw, self.dbw, j, -eta_r * gb1[j], beta_r)
            _move(self.bw, self.dbw, nt + j, -eta_r * gb2[j], beta_r)
            self.bw[j] = max(self.bw[j], c["BW_MIN"])
            self.bw[nt + j] = max(self.bw[nt + j], c["BW_MIN"])

    def _mnn_forward(self, delta: float, unfc: float) -> None:
        i = self.i
        q, mi, mh = i["MQ"], i["MI"], i["MH"]
        self.s1[0], self.s1[q] = delta, unfc
        for j in range(1, q):
            self.s1[j] = self.dhist[j - 1]
            self.s1[q + j] = self.uhist[j - 1]
        net3 = self.th3[0]
        for h in range(mh):
            net = self.th2[h]
            for j in range(mi):
                net += self.w2[h * mi + j] * self.s1[j]
            self.s2[h] = math.tanh(0.5 * net)
            net3 += self.w3[h] * self.s2[h]
        t3 = math.tanh(0.5 * net3)
        d3 = 0.5 * self.at[0] * (1.0 - t3) * (1.0 + t3)
        sens = 0.0
        for h in range(mh):
            sens += self.w3[h] * 0.5 * (1.0 - self.s2[h]) * (1.0 + self.s2[h]) * \
                self.w2[h * mi + q]
        self.net3 = net3
        self.dtil = self.at[0] * t3
        self.dsens = d3 * self.c["K3"] * sens
        self.dhist = [delta] + self.dhist[:-1]
        self.uhist = [unfc] + self.uhist[:-1]

    # -- one sample ----------------------------------------------------------------------
    def step(self, y) -> float:
        c, i = self.c, self.i
        flags = 0
        x, valid = self._measure(y)
        delta = unfc = cmd = 0.0
        if valid:
            if self._obs is not None:
                x = list(self.xo)
            try:
                xhat = self._predict(x)
                law = [float(v) for v in self._law(xhat)]
            except (OverflowError, ValueError, ZeroDivisionError):
                valid = False
            else:
                valid = all(math.isfinite(v) for v in law)
                delta = law[0] - self.c["C1"] * self.r
        if valid:
            ddot = (delta - self.delta) / c["TS"] if self.k > 0 else 0.0
            if self.k > 0:
                self._learn(delta)
            m1 = math.tanh(0.5 * c["ALPHA1"] * -delta)
            m2 = math.tanh(0.5 * c["ALPHA2"] * -ddot)
            unfc = c["K3"] * self._nfc_pass(m1, m2)[0]
            self.m_prev = [m1, m2]
            den = law[1]
            if abs(den) < c["AGUARD"]:
                den = c["ASIGN"] * c["AGUARD"]
                flags |= STATUS_A_GUARD
            sgn = 1.0 if delta > 0.0 else (-1.0 if delta < 0.0 else 0.0)
            ut = (-law[3] - law[2]) / den
            du = -(law[4] + law[5] + c["GAMMA"]) * sgn / den
            if i["MODE"] == 1:
                cmd = unfc
            elif i["MODE"] == 2:
                cmd = ut + du
            else:
                ds = min(abs(delta) / c["PSI"], 1.0)
                cmd = (1.0 - ds) * unfc + ds * du + ut
            if not (math.isfinite(cmd) and math.isfinite(unfc)):
                valid = False
        cmd, flags = hold_and_clip(cmd, valid, flags, self.u_last, c)
        if valid:
            self._mnn_forward(delta, unfc)
            self.delta, self.unfc = delta, unfc
            self.k += 1
        self._advance(y, valid, cmd)
        self.u_last = cmd
        self.t += c["TS"]
        self.status = int(flags)
        return cmd + c["UOP"]
