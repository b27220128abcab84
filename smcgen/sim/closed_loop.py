"""Closed-loop simulation: true plant + sampled controller, zero-order hold, input delay.

In: :class:`~smcgen.scenario.plant.PlantFunctions`, a controller object with
``step(y) -> u`` (the compiled library or the Python reference), the sample
time and the scenario. Out: :class:`SimResult` on the sample grid.

The controller is called at t_k = k T_s with the measured states (absolute,
plus the scenario's offset and seeded noise); its command is held over the
sample and reaches the plant θ later. The plant is integrated with RK4 on
sub-intervals that split each sample where the delayed input or a disturbance
switches, so every piece has a smooth right-hand side (validated against SciPy's
Radau in the tests).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SimResult", "run_closed_loop", "rk4_interval", "measurement_perturbation",
           "PLANT_STEP_BOUND", "MAX_PLANT_STEPS", "plant_steps"]

#: Plant RK4 sub-steps keep (step) x (fastest linear rate) below this bound.
PLANT_STEP_BOUND = 0.02
#: Most plant RK4 steps of one simulated scenario; the shipped scenarios take at most
#: 20 000. A process far stiffer than its sample time would otherwise run for ever.
MAX_PLANT_STEPS = 100_000_000


def plant_steps(ts: float, horizon: float, fastest_rate: float) -> float:
    """RK4 steps the plant of a scenario takes (at least one per sample; a float, since a
    stiff process can need more than any integer type holds).

    Examples
    --------
    >>> plant_steps(0.1, 100.0, 0.25), plant_steps(0.1, 100.0, 1e200) > MAX_PLANT_STEPS
    (2000.0, True)
    """
    hmax = min(ts, PLANT_STEP_BOUND / max(fastest_rate, 1e-12))
    return float(max(1, math.ceil(ts / hmax - 1e-9)) * round(horizon / ts))


@dataclass(frozen=True)
class SimResult:
    t: np.ndarray         # sample times
    x: np.ndarray         # true deviation states at t (N x n)
    y: np.ndarray         # true output h(x) (deviation)
    u: np.ndarray         # command (deviation) decided at t
    r: np.ndarray         # setpoint (deviation)
    status: np.ndarray    # controller status bits per sample
    delta: np.ndarray     # sliding variable reported by the controller
    k_hat: np.ndarray     # adaptive gain reported by the controller
    sample_time: float
    u_limits: tuple
    extra: dict = field(default_factory=dict)   # further outputs to plot (label -> array)
    x_hat: np.ndarray | None = None   # the controller's observer estimate at t (N x n), if any


def rk4_interval(rhs, x, u, t0, t1, d, hmax):
    """Integrate dx/dt = rhs(x, u) + d from t0 to t1 with RK4 steps of at most ``hmax``."""
    span = t1 - t0
    if span <= 0:
        return x
    n = max(1, math.ceil(span / hmax - 1e-9))
    h = span / n
    for _ in range(n):
        k1 = rhs(x, u) + d
        k2 = rhs(x + 0.5 * h * k1, u) + d
        k3 = rhs(x + 0.5 * h * k2, u) + d
        k4 = rhs(x + h * k3, u) + d
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def measurement_perturbation(t, ny: int, measurement) -> np.ndarray:
    """Offset (from its start time) plus seeded Gaussian noise, one row per sample.

    ``noise_std`` is one standard deviation for every measured value, or a sequence of
    ``ny``, one per measured value in the controller's ``y[]`` order (a scenario's per-state
    ``{STATE: std}``, ordered by :func:`smcgen.scenario.plant.measurement_for`).
    """
    meas = measurement or {}
    pert = np.zeros((len(t), ny))
    offset = float(meas.get("offset", 0.0))
    if offset:
        pert[t >= float(meas.get("from", 0.0)) - 1e-12] += offset
    noise = meas.get("noise_std", 0.0)
    if np.ndim(noise):
        std = np.asarray(noise, float)
        if std.shape != (ny,):
            raise ValueError(f"noise_std has {std.size} values for {ny} measured values")
        if np.any(std):
            rng = np.random.default_rng(meas.get("seed", 0))
            pert += rng.normal(0.0, 1.0, size=(len(t), ny)) * std[None, :]
    elif float(noise):
        rng = np.random.default_rng(meas.get("seed", 0))
        pert += rng.normal(0.0, float(noise), size=(len(t), ny))
    return pert


#: What the plant's equations raise outside their domain (``sqrt`` of a negative level,
#: ``exp`` overflow, a division by zero) when evaluated with Python's math module.
_DOMAIN_ERRORS = (ValueError, OverflowError, ZeroDivisionError)


def _nan_outside_domain(fn, nan_value):
    """``fn``, returning ``nan_value`` where the plant's equations are undefined: the
    state has left their domain and the run continues as NaN, as the compiled runner's
    C arithmetic does, instead of aborting the simulation."""
    def safe(*args):
        try:
            return fn(*args)
        except _DOMAIN_ERRORS:
            return nan_value
    return safe


def _state_value(st, key):
    v = st.get(key, 0.0) if hasattr(st, "get") else 0.0
    return float(np.asarray(v).ravel()[0]) if np.size(v) else 0.0


def run_closed_loop(plant, controller, ts: float, horizon: float, *, setpoint: float = 0.0,
                    setpoint_at: float = 0.0, measurement=None, fastest_rate: float = 1.0,
                    u_limits=(-math.inf, math.inf), u_sequence=None,
                    record_observer: bool = False) -> SimResult:
    """Simulate one scenario (see module docstring).

    ``u_sequence`` replays given commands instead of calling a controller (used to
    validate the integrator against SciPy under the same input). ``record_observer``
    keeps the controller's observer estimate x̂(t_k) (the one its step at t_k uses) in
    ``x_hat``.
    """
    n_steps = int(round(horizon / ts))
    n = len(plant.x0)
    hmax = min(ts, PLANT_STEP_BOUND / max(fastest_rate, 1e-12))
    theta = plant.delay
    m = int(math.floor(theta / ts + 1e-9))
    rem = theta - m * ts
    if rem < 1e-9 * ts:
        rem = 0.0
    t = np.arange(n_steps) * ts
    X = np.zeros((n_steps, n))
    Y = np.zeros(n_steps)
    U = np.zeros(n_steps)
    R = np.where(t >= setpoint_at, setpoint, 0.0)
    S = np.zeros(n_steps, dtype=np.int64)
    D = np.zeros(n_steps)
    K = np.zeros(n_steps)
    x = plant.x0.astype(float).copy()
    rhs = _nan_outside_domain(plant.rhs, np.full(n, math.nan))
    output = _nan_outside_domain(plant.output, math.nan)
    measure = (None if plant.measure is None
               else _nan_outside_domain(plant.measure, np.full(len(plant.measured_idx) or 1,
                                                               math.nan)))
    meas_idx = list(plant.measured_idx)
    pert = measurement_perturbation(t, len(meas_idx) or 1, measurement)
    dist = plant.disturbances

    def applied(j):
        return U[j] if j >= 0 else 0.0

    def dvec(tm):
        d = np.zeros(n)
        for idx, val, start in dist:
            if tm >= start - 1e-12:
                d[idx] += val
        return d

    setpoint_sent = setpoint == 0.0
    E = np.zeros((n_steps, n))
    est = np.array(controller.state["xo"], float) if record_observer else None
    for k in range(n_steps):
        tk = t[k]
        X[k] = x
        Y[k] = output(x)
        if u_sequence is not None:
            U[k] = float(u_sequence[k])
        else:
            if not setpoint_sent and tk >= setpoint_at - 1e-12:
                controller.set_setpoint(plant.output_op + setpoint)
                setpoint_sent = True
            if measure is not None:
                yv = measure(x) + pert[k]
            else:
                yv = plant.operating_point[meas_idx] + x[meas_idx] + pert[k]
            if record_observer:
                E[k] = est
            U[k] = controller.step(yv) - plant.input_op
            S[k] = controller.status
            st = controller.state
            D[k] = _state_value(st, "delta")
            K[k] = _state_value(st, "k_hat")
            if record_observer:
                est = np.array(st["xo"], float)
        # breakpoints inside [tk, tk+ts): delayed-input switch and disturbance starts
        t1 = tk + ts
        cuts = {tk, t1}
        if rem > 0:
            cuts.add(tk + rem)
        for _, _, start in dist:
            if tk < start < t1:
                cuts.add(start)
        pts = sorted(cuts)
        for a, b in zip(pts[:-1], pts[1:]):
            mid = 0.5 * (a + b)
            j = int(math.floor((mid - theta) / ts + 1e-12))
            x = rk4_interval(rhs, x, applied(j), a, b, dvec(mid), hmax)
    return SimResult(t, X, Y, U, R, S, D, K, ts, tuple(u_limits),
                     x_hat=E if record_observer else None)
