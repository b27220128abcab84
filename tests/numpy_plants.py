"""Independent NumPy versions of the new models (issue 11), written from the YAML
files by hand: no SymPy, no smcgen. The synthesis tests compare the law's numbers and its
closed loops with what these give.

Every model is in ABSOLUTE units: ``rhs(x, u)`` takes the absolute state (in the YAML's
``states`` order) and the absolute input. ``time_scale`` divides every rate, so
``time_scale=60`` is the same process in a time unit 60 times finer (s instead of min,
min instead of h).
"""
from __future__ import annotations

import numpy as np

__all__ = ["Cstr", "Tanks", "Chemostat", "jacobian", "linearization", "zeros_of",
           "simulate", "rk4_step"]


class Cstr:
    """models/cstr_unstable.yaml: x = (C_A, T), u = T_c."""

    states = ("CA", "T")
    x_op = (0.4999182860, 350.0055287)
    u_op = 300.0
    region = {"CA": (0.3, 0.7), "T": (340.0, 360.0)}
    noise = {"CA": 0.002, "T": 0.2}
    limits = (-30.0, 30.0)
    delay = 0.1
    ts = 0.01

    def __init__(self, e_UA: float = 0.0, e_k0: float = 0.0, time_scale: float = 1.0):
        s = time_scale
        self.q, self.V, self.CAf, self.Tf = 100.0 / s, 100.0, 1.0, 350.0
        self.rho, self.Cp, self.dH, self.ER = 1000.0, 0.239, -5.0e4, 8750.0
        self.k0 = 7.2e10 * (1.0 + e_k0) / s
        self.UA = 5.0e4 * (1.0 + e_UA) / s

    def rhs(self, x, u):
        ca, t = x[0], x[1]
        k = self.k0 * np.exp(-self.ER / t)
        return np.array([
            self.q / self.V * (self.CAf - ca) - k * ca,
            self.q / self.V * (self.Tf - t) + (-self.dH) / (self.rho * self.Cp) * k * ca
            + self.UA / (self.V * self.rho * self.Cp) * (u - t)])

    def g(self, x):
        return np.array([0.0, self.UA / (self.V * self.rho * self.Cp)])

    def output(self, x):
        return x[1]


class Tanks:
    """models/tanks_rd3.yaml: x = (h1, h2, h3), u = q."""

    states = ("h1", "h2", "h3")
    region = {"h1": (2.0, 14.0), "h2": (4.0, 18.0), "h3": (2.0, 14.0)}
    noise = {"h1": 0.1, "h2": 0.1, "h3": 0.1}
    limits = (-8.0, 8.0)
    delay = 0.0
    ts = 1.0

    def __init__(self, e_a=(0.0, 0.0, 0.0)):
        self.grav = 981.0
        self.A = (28.0, 32.0, 28.0)
        self.a = tuple(a * (1.0 + e) for a, e in zip((0.071, 0.057, 0.071), e_a))
        self.u_op = 8.0
        a0 = (0.071, 0.057, 0.071)
        self.x_op = tuple((self.u_op / ai) ** 2 / (2 * self.grav) for ai in a0)

    def rhs(self, x, u):
        q = [ai * np.sqrt(2 * self.grav * hi) for ai, hi in zip(self.a, x)]
        return np.array([(u - q[0]) / self.A[0], (q[0] - q[1]) / self.A[1],
                         (q[1] - q[2]) / self.A[2]])

    def g(self, x):
        return np.array([1.0 / self.A[0], 0.0, 0.0])

    def output(self, x):
        return x[2]


class Chemostat:
    """models/chemostat_nmp.yaml: x = (X, S), u = D."""

    states = ("X", "S")
    region = {"X": (3.8, 4.5), "S": (0.03, 0.25)}
    noise = {"X": 0.01, "S": 0.005}
    limits = (-0.05, 0.05)
    delay = 0.0
    ts = 0.01

    def __init__(self, e_mu: float = 0.0, time_scale: float = 1.0):
        self.Ks, self.Y, self.m, self.Sf = 0.5, 0.5, 0.03 / time_scale, 10.0
        self.mu_max = 0.6 * (1.0 + e_mu) / time_scale
        d = self.u_op = 0.1 / time_scale
        s_op = self.Ks * d / (0.6 / time_scale - d)
        self.x_op = ((self.Sf - s_op) * d / (d / self.Y + self.m), s_op)

    def mu(self, s):
        return self.mu_max * s / (self.Ks + s)

    def rhs(self, x, u):
        bx, s = x[0], x[1]
        mu = self.mu(s)
        return np.array([(mu - u) * bx, u * (self.Sf - s) - (mu / self.Y + self.m) * bx])

    def g(self, x):
        return np.array([-x[0], self.Sf - x[1]])

    def output(self, x):
        return x[0]


def jacobian(fun, x0, rel: float = 1e-6) -> np.ndarray:
    """Central finite differences of ``fun`` (vector -> vector or scalar) at ``x0``; the
    step is ``rel`` times the coordinate's magnitude (truncation error O(step²))."""
    x0 = np.asarray(x0, float)
    cols = []
    for j in range(len(x0)):
        h = rel * max(abs(x0[j]), 1e-3)
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((np.atleast_1d(fun(xp)) - np.atleast_1d(fun(xm))) / (2 * h))
    return np.column_stack(cols)


def linearization(plant) -> tuple:
    """(A, B, C) of ``plant`` at its operating point, by finite differences."""
    x0, u0 = np.array(plant.x_op, float), plant.u_op
    A = jacobian(lambda x: plant.rhs(x, u0), x0)
    B = jacobian(lambda u: plant.rhs(x0, u[0]), [u0])
    C = jacobian(lambda x: plant.output(x), x0)
    return A, B, C


def zeros_of(A, B, C) -> np.ndarray:
    """Zeros of C (sI − A)⁻¹ B: roots of the numerator of scipy.signal.ss2tf."""
    from scipy import signal
    num, _ = signal.ss2tf(A, B, C, np.zeros((1, 1)))
    num = np.trim_zeros(np.asarray(num[0], float), "f")
    num = num[np.abs(num) > 1e-12 * np.max(np.abs(num))] if num.size else num
    return np.roots(num) if num.size > 1 else np.array([])


def rk4_step(rhs, x, u, h, n):
    """``n`` RK4 steps of ``h`` (NumPy arrays)."""
    for _ in range(n):
        k1 = rhs(x, u)
        k2 = rhs(x + 0.5 * h * k1, u)
        k3 = rhs(x + 0.5 * h * k2, u)
        k4 = rhs(x + h * k3, u)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def simulate(plant, controller, horizon: float, *, x0=None, ts=None, delay=None,
             substeps: int = 10, setpoint=None, measure=None, before_step=None):
    """Closed loop: ``controller.step(y)`` at t_k = k T_s with the true absolute state,
    its command held over the sample and applied ``delay`` later (a whole number of
    samples), the plant integrated by RK4 (``substeps`` per sample).

    ``setpoint`` = (time, absolute value) sends ``set_setpoint`` once; ``measure`` maps the
    true state to the values the controller reads (default: the state itself);
    ``before_step(k, x)`` is called before each controller step. Returns (t, X, U) with X
    the absolute states at t_k and U the absolute commands decided at t_k.
    """
    ts = plant.ts if ts is None else ts
    delay = plant.delay if delay is None else delay
    d = int(round(delay / ts))
    assert abs(d * ts - delay) < 1e-9 * max(1.0, delay)
    n = int(round(horizon / ts))
    x = np.array(plant.x_op if x0 is None else x0, float)
    t = np.arange(n) * ts
    X = np.zeros((n, len(x)))
    U = np.zeros(n)
    sent = setpoint is None
    for k in range(n):
        X[k] = x
        if not sent and t[k] >= setpoint[0] - 1e-12:
            controller.set_setpoint(setpoint[1])
            sent = True
        if before_step is not None:
            before_step(k, x)
        U[k] = controller.step(list(x) if measure is None else measure(x))
        u_applied = U[k - d] if k >= d else plant.u_op
        x = rk4_step(plant.rhs, x, u_applied, ts / substeps, substeps)
    return t, X, U
