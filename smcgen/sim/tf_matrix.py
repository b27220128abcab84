"""Closed-loop simulation of an n×n matrix of FOPDT elements with exact input delays.

Every element G_ij = K e^{−θs}/(τs + 1) has its own state, driven by input j delayed by
its own θ; y_i = Σ_j x_ij (+ feed-disturbance elements). Between samples the inputs are
held (zero-order hold); a delay that is not a whole number of samples switches the
element's input inside the sample, and each piece is integrated exactly
(x ← e^{−h/τ} x + K (1 − e^{−h/τ}) u). Numbers only; no SymPy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcgen.sim.closed_loop import SimResult, measurement_perturbation

__all__ = ["MatrixPlant", "run_matrix_loop", "matrix_metrics"]


@dataclass(frozen=True)
class MatrixPlant:
    elements: tuple          # rows of (K, tau, theta)
    disturbance: tuple = ()  # per output (K, tau, theta) of the feed disturbance, or ()
    dist_value: float = 0.0
    dist_from: float = 0.0


def _piece(x, u, h, tau, K):
    e = math.exp(-h / tau)
    return e * x + K * (1 - e) * u


def run_matrix_loop(plant: MatrixPlant, controller, ts: float, horizon: float, *,
                    setpoint=None, setpoint_at: float = 0.0, u_limits=(-math.inf, math.inf),
                    measurement=None, u_sequence=None) -> SimResult:
    n = len(plant.elements)
    n_steps = int(round(horizon / ts))
    t = np.arange(n_steps) * ts
    sp_vec = np.zeros(n) if setpoint is None else np.asarray(setpoint, float)
    R = np.where((t >= setpoint_at - 1e-12)[:, None], sp_vec[None, :], 0.0)
    X = np.zeros((n, n))                     # element states
    XD = np.zeros(n)                         # disturbance element states
    Y = np.zeros((n_steps, n))
    U = np.zeros((n_steps, n))
    S = np.zeros(n_steps, dtype=np.int64)
    D = np.zeros((n_steps, n))
    pert = measurement_perturbation(t, n, measurement)
    sent = not np.any(sp_vec)
    for k in range(n_steps):
        tk = t[k]
        Y[k] = X.sum(axis=1) + XD
        if u_sequence is not None:
            U[k] = u_sequence[k]
        else:
            if not sent and tk >= setpoint_at - 1e-12:
                controller.set_setpoint(sp_vec)
                sent = True
            U[k] = np.atleast_1d(controller.step(Y[k] + pert[k]))
            S[k] = controller.status
            D[k] = np.atleast_1d(np.asarray(controller.state.get("delta", 0.0)))[:n] \
                if np.size(controller.state.get("delta", 0.0)) >= n else 0.0
        t1 = tk + ts
        for i in range(n):
            for j in range(n):
                K, tau, theta = plant.elements[i][j]
                cuts = [tk, t1]
                m = math.floor(theta / ts + 1e-9)
                rem = theta - m * ts
                if rem > 1e-9 * ts:
                    cuts.insert(1, tk + rem)
                x = X[i, j]
                for a, b in zip(cuts[:-1], cuts[1:]):
                    jj = int(math.floor((0.5 * (a + b) - theta) / ts + 1e-12))
                    x = _piece(x, U[jj, j] if jj >= 0 else 0.0, b - a, tau, K)
                X[i, j] = x
            if plant.disturbance:
                K, tau, theta = plant.disturbance[i]
                start = plant.dist_from + theta
                cuts = sorted({tk, t1} | ({start} if tk < start < t1 else set()))
                x = XD[i]
                for a, b in zip(cuts[:-1], cuts[1:]):
                    d = plant.dist_value if 0.5 * (a + b) >= start else 0.0
                    x = _piece(x, d, b - a, tau, K)
                XD[i] = x
    return SimResult(t, Y.copy(), Y, U, R, S, D, np.zeros(n_steps), ts, tuple(u_limits))


def matrix_metrics(res: SimResult) -> dict:
    """Per-loop metrics (docs/model-format.md §8) and their totals (sums; worst settling)."""
    from dataclasses import replace

    from smcgen.sim.metrics import metrics
    n = res.y.shape[1]
    loops = []
    for i in range(n):
        r = replace(res, y=res.y[:, i], r=res.r[:, i], u=res.u[:, i], x=res.x[:, i:i + 1])
        loops.append(metrics(r))
    settle = [m["settling_time"] for m in loops]
    return {
        "iae": sum(m["iae"] for m in loops), "ise": sum(m["ise"] for m in loops),
        "settling_time": None if any(s is None for s in settle) else max(settle),
        "overshoot": max(m["overshoot"] for m in loops),
        "tv_u": sum(m["tv_u"] for m in loops),
        "max_abs_u": max(m["max_abs_u"] for m in loops),
        "saturated_time": max(m["saturated_time"] for m in loops),
        "final_error": max((m["final_error"] for m in loops), key=abs),
        "status_flags": int(np.bitwise_or.reduce(res.status)) if len(res.status) else 0,
        "per_loop": loops,
    }
