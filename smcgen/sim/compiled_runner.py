"""Run a whole scenario in compiled code: one ctypes call per scenario.

In: the path of ``libNAME_sim.so`` (see :mod:`smcgen.codegen.plant`) and numeric
scenario data. Out: a :class:`~smcgen.sim.closed_loop.SimResult` identical in
meaning to :func:`~smcgen.sim.closed_loop.run_closed_loop`'s (the tests check that
they agree).
"""
from __future__ import annotations

import ctypes
import math

import numpy as np

from smcgen.runtime.loader import load_shared
from smcgen.sim.closed_loop import PLANT_STEP_BOUND, SimResult, measurement_perturbation

__all__ = ["CompiledRunner", "CompiledMatrixRunner"]

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)


def _ptr(a, kind=_D):
    return a.ctypes.data_as(kind)


class CompiledRunner:
    """``libNAME_sim.so`` loaded; :meth:`run` simulates one scenario."""

    def __init__(self, path, name: str, ny: int):
        self._lib = load_shared(path)
        fn = getattr(self._lib, f"{name}_simulate")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_long, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                       _D, _D, _D, ctypes.c_int, _I, _D, _D, _D, ctypes.c_double,
                       ctypes.c_double, _D, _D, _D, _I, _D, _D, _D]
        self._fn = fn
        self.ny = ny

    def run(self, *, x0, p, shift, ts: float, horizon: float, delay: float, disturbances=(),
            measurement=None, fastest_rate: float = 1.0, u_limits=(-math.inf, math.inf),
            measured_idx=(), record_observer: bool = False, setpoint: float = 0.0,
            setpoint_at: float = 0.0) -> SimResult:
        n_steps = int(round(horizon / ts))
        n = len(x0)
        t = np.arange(n_steps) * ts
        pert = np.ascontiguousarray(measurement_perturbation(t, self.ny, measurement))
        X = np.zeros((n_steps, n))
        Y = np.zeros(n_steps)
        U = np.zeros(n_steps)
        S = np.zeros(n_steps, dtype=np.intc)
        D = np.zeros(n_steps)
        K = np.zeros(n_steps)
        E = np.zeros((n_steps, n))
        di = np.array([d[0] for d in disturbances] or [0], dtype=np.intc)
        dv = np.array([d[1] for d in disturbances] or [0.0])
        df = np.array([d[2] for d in disturbances] or [0.0])
        x0 = np.ascontiguousarray(x0, dtype=float)
        p = np.ascontiguousarray(p, dtype=float) if len(p) else np.zeros(1)
        shift = np.ascontiguousarray(shift, dtype=float)
        hmax = min(ts, PLANT_STEP_BOUND / max(fastest_rate, 1e-12))
        rc = self._fn(n_steps, ts, delay, hmax, _ptr(x0), _ptr(p), _ptr(shift),
                      len(disturbances), _ptr(di, _I), _ptr(dv), _ptr(df), _ptr(pert),
                      float(setpoint), float(setpoint_at), _ptr(X), _ptr(Y), _ptr(U),
                      _ptr(S, _I), _ptr(D), _ptr(K), _ptr(E))
        if rc != 0:
            raise ValueError(f"compiled runner failed with code {rc} (too many disturbances?)")
        R = np.where(t >= setpoint_at, float(setpoint), 0.0)
        return SimResult(t, X, Y, U, R, S.astype(np.int64), D, K, ts,
                         tuple(u_limits), x_hat=E if record_observer else None)


class CompiledMatrixRunner:
    """``libNAME_sim.so`` of a transfer-matrix model; :meth:`run` mirrors
    :func:`smcgen.sim.tf_matrix.run_matrix_loop` in one C call."""

    def __init__(self, path, name: str, n: int):
        self._lib = load_shared(path)
        fn = getattr(self._lib, f"{name}_simulate_matrix")
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_long, ctypes.c_double, _D, _D, ctypes.c_double,
                       ctypes.c_double, _D, ctypes.c_double, _D, _D, _D, _I, _D]
        self._fn = fn
        self.n = n

    def run(self, plant, ts: float, horizon: float, *, setpoint=None, setpoint_at: float = 0.0,
            u_limits=(-math.inf, math.inf), measurement=None) -> SimResult:
        n = self.n
        n_steps = int(round(horizon / ts))
        t = np.arange(n_steps) * ts
        sp_vec = np.zeros(n) if setpoint is None else np.asarray(setpoint, float)
        el = np.ascontiguousarray(np.asarray(plant.elements, float).reshape(-1))
        dist = (np.ascontiguousarray(np.asarray(plant.disturbance, float).reshape(-1))
                if plant.disturbance else None)
        pert = np.ascontiguousarray(measurement_perturbation(t, n, measurement))
        Y = np.zeros((n_steps, n))
        U = np.zeros((n_steps, n))
        S = np.zeros(n_steps, dtype=np.intc)
        D = np.zeros((n_steps, n))
        sp_c = np.ascontiguousarray(sp_vec)
        rc = self._fn(n_steps, ts, _ptr(el), None if dist is None else _ptr(dist),
                      float(plant.dist_value), float(plant.dist_from), _ptr(sp_c),
                      float(setpoint_at), _ptr(pert), _ptr(Y), _ptr(U), _ptr(S, _I), _ptr(D))
        if rc != 0:  # pragma: no cover - the C loop has no failure path
            raise ValueError(f"compiled matrix runner failed with code {rc}")
        R = np.where((t >= setpoint_at - 1e-12)[:, None], sp_vec[None, :], 0.0)
        return SimResult(t, Y.copy(), Y, U, R, S.astype(np.int64), D, np.zeros(n_steps), ts,
                         tuple(u_limits))
