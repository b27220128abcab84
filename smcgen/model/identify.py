"""Identification of FOPDT, SOPDT and SOPDT-with-zero models from a step response.

In: step-response data (a CSV file, docs/model-format.md §5, or the exact step response of a
transfer-function model). Out: :class:`Identified` — the fitted parameters, the fit
(NRMSE) and both curves. The fit is least squares on the time response with a
bounded delay search: a grid of delays θ ∈ [0, θ_max], the other parameters fitted
for each by ``scipy.optimize.least_squares`` on analytic step responses, then a joint
refinement from the best grid point (thesis §2.1.5 identifies its models this way).

    FOPDT       K e^{−θs}/(τs + 1)                    (2.23)
    SOPDT       K e^{−θs}/(τ²s² + 2ζτs + 1)           (2.1)
    SOPDT_ZERO  (−b2 s + b1) e^{−θs}/(s² + a2 s + a1)  (2.20)

NRMSE = RMS(y − ŷ) / (max y − min y).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from smcgen.errors import ModelError
from smcgen.ir import StepResponse, TransferFunction
from smcgen.schemes import SchemeName

__all__ = ["Identified", "identify", "step_from_data", "step_from_tf", "KINDS", "nrmse"]

KINDS = ("fopdt", "sopdt", "sopdt_zero")
_DELAY_GRID = 41
# durations and responses per unit step fitted as given; others are rescaled to 1 first
_TIME_RANGE = (1e-2, 1e4)
_GAIN_RANGE = (1e-3, 1e3)


@dataclass(frozen=True)
class Identified:
    kind: str
    params: dict          # K, tau, (zeta), theta  or  b2, b1, a2, a1, theta
    nrmse: float
    t: np.ndarray         # time since the step
    y: np.ndarray         # response (deviation, per unit of the step)
    y_fit: np.ndarray
    source: str

    def json(self) -> dict:
        """The object of docs/model-format.md §7."""
        return {"model": self.kind, **{k: float(v) for k, v in self.params.items()},
                "nrmse": float(self.nrmse)}


def nrmse(y, y_fit) -> float:
    span = float(np.max(y) - np.min(y))
    return float(np.sqrt(np.mean((np.asarray(y) - y_fit) ** 2)) / span) if span > 0 else math.inf


def _second_order_step(t, r1, r2):
    """Unit-gain-at-DC step response of 1/((s − r1)(s − r2)) · r1 r2, for t >= 0 (complex-safe)."""
    t = np.asarray(t, dtype=float)
    if abs(r1 - r2) < 1e-6 * max(abs(r1), 1e-12):
        r = 0.5 * (r1 + r2)
        return np.real(1 - (1 - r * t) * np.exp(r * t))
    return np.real(1 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2))


def _second_order_impulse(t, r1, r2):
    """Impulse response of 1/((s − r1)(s − r2)), for t >= 0."""
    t = np.asarray(t, dtype=float)
    if abs(r1 - r2) < 1e-6 * max(abs(r1), 1e-12):
        r = 0.5 * (r1 + r2)
        return np.real(t * np.exp(r * t))
    return np.real((np.exp(r1 * t) - np.exp(r2 * t)) / (r1 - r2))


def _model_step(kind: str, p: dict, t) -> np.ndarray:
    """Step response (unit step at t = 0) of a model with parameters ``p``."""
    tt = np.asarray(t, float) - p["theta"]
    on = tt >= 0
    tt = np.where(on, tt, 0.0)
    if kind == "fopdt":
        y = p["K"] * (1 - np.exp(-tt / p["tau"]))
    elif kind == "sopdt":
        tau, zeta = p["tau"], p["zeta"]
        disc = np.sqrt(complex(zeta * zeta - 1))
        r1, r2 = (-zeta + disc) / tau, (-zeta - disc) / tau
        y = p["K"] * _second_order_step(tt, r1, r2)
    else:
        disc = np.sqrt(complex(p["a2"] ** 2 - 4 * p["a1"]))
        r1, r2 = (-p["a2"] + disc) / 2, (-p["a2"] - disc) / 2
        y = (p["b1"] / p["a1"]) * _second_order_step(tt, r1, r2) \
            - p["b2"] * _second_order_impulse(tt, r1, r2)
    return np.where(on, y, 0.0)


def step_from_tf(tf: TransferFunction, t_end: float | None = None, n: int = 2001,
                 source: str = "transfer function"):
    """(t, y) of the exact unit-step response of a transfer-function element."""
    den = np.array(tf.den, float)
    poles = np.roots(den) if len(den) > 1 else np.array([])
    if any(p.real >= 0 for p in poles):
        raise ModelError("the transfer function is not stable: a step test does not settle",
                         None, source)
    # long enough to settle: 8 times the sum of the time constants (1e-9 relative for a
    # first-order lag, ~1e-3 for five equal lags)
    t_end = t_end or (tf.theta + 8.0 * sum(1.0 / abs(p.real) for p in poles) or 1.0)
    t = np.linspace(0.0, t_end, n)
    _, y = signal.step(signal.lti(np.array(tf.num, float), den), T=t)
    y = np.where(t >= tf.theta, np.interp(t - tf.theta, t, y), 0.0)
    return t, y


def step_from_data(data: StepResponse):
    """(t, y) per unit of the input step, time from the step; checks it is a step test."""
    if len(data.u) != 1 or len(data.y) != 1:
        raise ModelError("identification uses one input and one output column; give a CSV with "
                         "t,u,y", None, data.source)
    u = np.array(next(iter(data.u.values())))
    y = np.array(next(iter(data.y.values())))
    t = np.array(data.t)
    moved = np.nonzero(np.abs(u - u[0]) > 1e-12 * max(1.0, abs(u[0])))[0]
    if len(moved) == 0:
        raise ModelError("the input does not change (by more than 1e-12 of its scale): not a "
                         "step test; give data with a step in u", None, data.source)
    k0 = int(moved[0])
    du = float(u[-1] - u[0])
    if du == 0:
        raise ModelError("the input returns to its initial value: not a step test", None,
                         data.source)
    tail = u[k0:]
    if np.ptp(tail) > 0.05 * abs(du):
        raise ModelError("the input is not a single step (it keeps changing after the step)",
                         None, data.source)
    ts = t[k0:] - t[k0]
    ys = (y[k0:] - np.mean(y[: max(k0, 1)])) / du
    if np.ptp(ys) == 0:
        raise ModelError("the output does not respond to the step", None, data.source)
    # the fit squares the response per unit step: keep its squares within double range
    peak = float(np.max(np.abs(ys)))
    if not np.isfinite(peak) or peak > 1e150:
        raise ModelError(f"the response per unit of the input step reaches {peak:.3g}, too "
                         "large to fit in double precision; give y and u in units of "
                         "comparable size", None, data.source)
    return ts, ys


def _guess(t, y):
    K = float(np.mean(y[-max(3, len(y) // 20):]))
    if K == 0:
        K = float(y[-1]) or 1.0
    frac = y / K
    i63 = int(np.argmax(frac >= 0.632)) if np.any(frac >= 0.632) else len(t) - 1
    i28 = int(np.argmax(frac >= 0.283)) if np.any(frac >= 0.283) else len(t) // 3
    tau = max(1.5 * (t[i63] - t[i28]), 1e-3 * t[-1])
    theta = max(t[i63] - tau, 0.0)
    return K, tau, theta


def _to_time_unit(kind: str, q: dict, scale: float, gain: float) -> dict:
    """Parameters fitted on the time t / ``scale`` and the response y / ``gain`` back in
    the data's units."""
    p = dict(q)
    p["theta"] = q["theta"] * scale
    if kind in ("fopdt", "sopdt"):
        p["tau"] = q["tau"] * scale
        p["K"] = q["K"] * gain
    else:       # (−b2 s' + b1)/(s'² + a2 s' + a1) with s' = scale·s, normalised to s²
        p["b2"], p["a2"] = gain * q["b2"] / scale, q["a2"] / scale
        p["b1"], p["a1"] = gain * q["b1"] / scale ** 2, q["a1"] / scale ** 2
    return p


def identify(kind: str, t, y, source: str = "data", theta_max: float | None = None) -> Identified:
    """Fit a ``kind`` model to a unit-step response (see module docstring).

    The starting guess is relative to the test duration, the bounds of the fit are fixed
    (τ, a2 >= 1e-6, a1 >= 1e-9). For a test outside about 1e-2 .. 1e4 time units, or a
    response per unit step outside 1e-3 .. 1e3, the fit runs on the time divided by the
    duration and the response divided by its peak, so that the bounds are relative to the
    data (a test of 1e-9 or of 1e9 time units is fitted like one of 1); inside those
    ranges it runs on the data as given.

    Examples
    --------
    A first-order lag of time constant 1e5 with a delay of 2e4:

    >>> t = np.linspace(0.0, 1e6, 2001)
    >>> y = np.where(t >= 2e4, 3.0 * (1 - np.exp(-(t - 2e4) / 1e5)), 0.0)
    >>> res = identify("fopdt", t, y)
    >>> [round(res.params[k] / v, 3) for k, v in (("K", 3.0), ("tau", 1e5), ("theta", 2e4))]
    [1.0, 1.0, 1.0]
    """
    if kind not in KINDS:
        raise ModelError(f"unknown model kind '{kind}'; use one of {', '.join(KINDS)}", None,
                         source)
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.ndim != 1 or t.shape != y.shape or len(t) < 3:
        raise ModelError(f"identification needs at least 3 samples of the response after the "
                         f"step, got {len(t)}; give a longer step test", None, source)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ModelError("the step response has a non-finite time or value; give finite data",
                         None, source)
    scale = float(t[-1] - t[0])
    if not scale > 0 or not np.all(np.diff(t) >= 0):
        raise ModelError("the times after the step do not increase (the test covers no time); "
                         "give a step test with increasing t", None, source)
    if _TIME_RANGE[0] <= scale <= _TIME_RANGE[1]:
        scale = 1.0
    ts = t / scale
    gain = float(np.max(np.abs(y)))
    if gain == 0 or _GAIN_RANGE[0] <= gain <= _GAIN_RANGE[1]:
        gain = 1.0
    ys = y / gain
    K0, tau0, th0 = _guess(ts, ys)
    theta_max = float(theta_max if theta_max is not None else 0.5 * t[-1]) / scale
    names = {"fopdt": ["K", "tau"], "sopdt": ["K", "tau", "zeta"],
             "sopdt_zero": ["b2", "b1", "a2", "a1"]}[kind]
    if kind == "fopdt":
        x0, lo, hi = [K0, tau0], [-np.inf, 1e-6], [np.inf, np.inf]
    elif kind == "sopdt":
        x0, lo, hi = [K0, tau0 / 2, 0.9], [-np.inf, 1e-6, 0.05], [np.inf, np.inf, 20.0]
    else:
        a1 = 4.0 / tau0 ** 2
        x0 = [0.0, K0 * a1, 4.0 / tau0, a1]
        lo, hi = [-np.inf, -np.inf, 1e-6, 1e-9], [np.inf, np.inf, np.inf, np.inf]
    # a safety net: with the rescaling above the guess is inside the bounds already
    x0 = [float(v) for v in np.clip(x0, lo, hi)]

    def resid(q, theta):
        p = dict(zip(names, q))
        p["theta"] = theta
        return _model_step(kind, p, ts) - ys

    def cannot(why: str) -> ModelError:
        return ModelError(f"the {kind.upper()} fit failed ({why}); the data may not be a step "
                          "response this model can describe: check the data, or try another "
                          "--model", None, source)

    best = None
    with np.errstate(all="ignore"):
        for theta in np.linspace(0.0, theta_max, _DELAY_GRID):
            try:
                r = optimize.least_squares(resid, x0, bounds=(lo, hi), args=(theta,),
                                           max_nfev=400)
            except ValueError as exc:       # residuals not finite at the guess
                raise cannot(str(exc)) from None
            if best is None or r.cost < best[0]:
                best = (r.cost, list(r.x), float(theta))
        _, q, theta = best
        try:
            r = optimize.least_squares(lambda z: resid(z[:-1], z[-1]), q + [theta],
                                       bounds=(lo + [0.0], hi + [theta_max]), max_nfev=2000)
        except ValueError as exc:
            raise cannot(str(exc)) from None
        p = dict(zip(names, (float(v) for v in r.x[:-1])))
        p["theta"] = float(r.x[-1])
        p = _to_time_unit(kind, p, scale, gain)
        fit = _model_step(kind, p, t)
    if not (all(math.isfinite(v) for v in p.values()) and np.all(np.isfinite(fit))):
        raise cannot("the fitted parameters or response are not finite")
    if kind == "fopdt":
        p = {"K": p["K"], "tau": p["tau"], "theta": p["theta"]}
    elif kind == "sopdt":
        p = {"K": p["K"], "tau": p["tau"], "zeta": p["zeta"], "theta": p["theta"]}
    return Identified(kind, p, nrmse(y, fit), t, y, fit, source)


def model_text(res: Identified, name: str, time_unit: str, input_limits=None) -> str:
    """A model file (docs/model-format.md §2) with the identified transfer function and a
    starting controller section (thesis ch. 2 defaults), ready for ``smcgen compile``."""
    p = res.params
    if res.kind == "fopdt":
        tf = f"{{K: {p['K']:.6g}, tau: {p['tau']:.6g}, theta: {p['theta']:.6g}}}"
        scheme, lag, theta = SchemeName.FOPDT.value, p["tau"], p["theta"]
        sliding = f"{{c: [{0.1 / p['tau']:.4g}, 1.0]}}   # starting point; tune (2.26)"
    elif res.kind == "sopdt":
        tf = (f"{{K: {p['K']:.6g}, tau: {p['tau']:.6g}, zeta: {p['zeta']:.6g}, "
              f"theta: {p['theta']:.6g}}}")
        scheme, lag, theta = SchemeName.SOPDT.value, p["tau"], p["theta"]
        sliding = "{Q: [[1.0, 0.0], [0.0, 1.0]]}   # optimal surface (2.14); tune Q"
    else:
        tf = (f"{{b2: {p['b2']:.6g}, b1: {p['b1']:.6g}, a2: {p['a2']:.6g}, a1: {p['a1']:.6g}, "
              f"theta: {p['theta']:.6g}}}")
        scheme, lag, theta = (SchemeName.SOPDT.value, 1 / math.sqrt(p["a1"]),
                              p["theta"] + p["b2"] / p["b1"])
        sliding = "{Q: [[1.0, 0.0], [0.0, 1.0]]}   # optimal surface (2.14); tune Q"
    ts = float(f"{max(min(lag, theta if theta > 0 else lag) / 20, 1e-6):.2g}")
    steps = max(1, round(theta / ts)) if theta > 0 else 0
    lines = [
        f"# Identified from {res.source}: {res.kind.upper()} fit, NRMSE {100 * res.nrmse:.2f} %",
        "# (smcgen identify, least squares with a bounded delay search, thesis §2.1.5)",
        "smcgen: 1", f"name: {name}", f"title: {res.kind.upper()} model identified from "
        f"{res.source}", f"time_unit: {time_unit}", f"transfer_function: {tf}",
    ]
    if input_limits is not None:
        lines.append(f"input_limits: [{input_limits[0]:g}, {input_limits[1]:g}]")
    lines += ["controller:", f"  scheme: {scheme}", f"  sample_time: {ts:g}",
              f"  sliding: {sliding}", "  alpha: 0.1", "  beta: 0.4",
              "  delta: 0.25          # relative parameter uncertainty (2.19)"]
    if steps:
        lines.append(f"  predictor: {{delay: {steps * ts:.6g}}}")
    return "\n".join(lines) + "\n"


def plot_fit(res: Identified, path=None, time_unit: str = "time unit") -> bytes:
    """Data and fitted step response in one axes, as PNG bytes; with ``path``, also
    written there atomically (a link at ``path`` is replaced, not followed)."""
    from matplotlib.figure import Figure

    from smcgen.files import atomic_write_bytes, figure_png, literal
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.plot(res.t, res.y, ".", markersize=2, label="step response (per unit of input step)")
    ax.plot(res.t, res.y_fit, "-", label=f"{res.kind.upper()} fit")
    ax.set_xlabel(literal(f"time since the step [{time_unit}]"))
    ax.set_ylabel("Δy / Δu")
    ax.set_title(literal(f"Identification (thesis §2.1.5): {res.kind.upper()} fit of "
                         f"{res.source}, NRMSE {100 * res.nrmse:.2f} %"), fontsize=9)
    ax.grid(True, linewidth=0.3)
    ax.legend()
    fig.tight_layout()
    png = figure_png(fig)
    if path is not None:
        atomic_write_bytes(path, png)
    return png
