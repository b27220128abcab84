"""Defaults of the nonlinear sliding-mode schemes, derived from the model's own scales.

In: the process :class:`~smcgen.ir.Analysis` (linearization, relative degree), the
model's delay, ``region`` and ``input_limits``, the sample time and the bounds f_max,
b_min. Out: :class:`Tuning`, every derived number with the rule that produced it, so
``smcgen analyze`` can print them and docs/tuning.md can explain them.

The thesis's defaults (β = 0.05, k̂(0) = 1, γ̃ = 1, surface roots at −1) are numbers in
its dimensionless time and output: on a model in K and min they are arbitrary. Here the
time scale comes first:

* the open-loop time scales: the slowest stable pole, τ_dom = 1/min|Re p|, and the
  largest unstable one, p_u = max Re p > 0;
* the surface rate λ (1/time unit), the speed asked of the sliding dynamics:
  λ = max(3/τ_dom, 3 p_u), capped by the delay and the sampling,
  λ <= min(1/θ, 1/(10 T_s)) (the delay and the sample time limit any feedback's
  bandwidth: Skogestad's SIMC rule τ_c >= θ; an unstable pole needs λ above it);
* the surface: every root at −λ, c from (s + λ)^{ρ−1}; with integral action the
  polynomial c_0 + c_1 s + … + s^ρ = (s + λ)^{ρ−1} (s + λ_I), with the integral rate
  λ_I = 1/(4 (1/λ + θ)) (SIMC's τ_I = 4 (τ_c + θ));
* the boundary layer β (δ units): large enough that the linear gain inside it,
  K = k̂ + f_max/(β b_min), keeps the sampled loop monotone (K T_s <= 1/2) and, with
  declared ``sensor_noise``, moves the command by at most 5 % of its half range
  (K σ_δ/|a| <= 0.05 × half range), and at least 0.5 % of the output's range times
  λ^{ρ−1} (δ ≈ λ^{ρ−1} e at low frequency);
* the gain: k̂(0) = λ (v = −k̂ δ makes δ decay at the surface rate), γ̃ = λ²/β² (k̂
  grows by k̂(0) in 1/λ while |δ| stays one boundary layer outside), the |δ| weight
  κ = λ (the thesis's 1 per unit of its time), dead zone β and leakage λ/10 (k̂ does
  not drift with noise inside the boundary layer and relaxes to k̂(0)).

References: S. Skogestad, "Simple analytic rules for model reduction and PID controller
tuning", J. Process Control 13 (2003) 291-309 (τ_c >= θ, τ_I = 4(τ_c + θ)); J.-J. E.
Slotine, W. Li, Applied Nonlinear Control (1991) §7.2 (boundary layer) and §8.6
(adaptation stopped in the boundary layer); P. Ioannou, J. Sun, Robust Adaptive Control
(1996) §8.5 (σ-modification).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from smcgen.ir import Analysis

__all__ = ["TimeScales", "Tuning", "time_scales", "surface_rate", "surface_coefficients",
           "integral_rate", "boundary_layer", "output_span", "noise_gain", "STEADY_FRACTION",
           "NOISE_SHARE", "default_lambda_s", "BLEND_SLOWDOWN"]

#: The boundary layer is at least this fraction of the output's range (× λ^{ρ−1}).
STEADY_FRACTION = 0.005
#: λ is at least this multiple of the open-loop rates (3/τ_dom, 3 p_u).
SPEED_UP = 3.0
#: Sampling cap: λ T_s <= this.
SAMPLING_CAP = 0.1
#: Inside the boundary layer, (k̂ + f_max/(β b_min)) T_s <= this.
LAYER_GAIN_TS = 0.5


@dataclass(frozen=True)
class TimeScales:
    """The open-loop time scales of the linearization, in the model's time unit."""

    tau_dom: float | None        # 1/min|Re p| over the stable poles; None without one
    unstable_pole: float         # max Re p (> 0: open-loop unstable), 0 if none
    delay: float
    sample_time: float

    @property
    def unstable(self) -> bool:
        return self.unstable_pole > 0.0


@dataclass(frozen=True)
class Tuning:
    """The derived settings of a nonlinear scheme and the rule of each (for the report)."""

    values: dict                 # setting path -> value
    rules: dict                  # setting path -> one line: the rule with its numbers


def time_scales(an: Analysis, delay: float, ts: float) -> TimeScales:
    """τ_dom and p_u of the linearization's poles (see the module docstring).

    Examples
    --------
    >>> from types import SimpleNamespace as N
    >>> an = N(linearization=N(poles=(-0.5, 2.83)))
    >>> sc = time_scales(an, 0.1, 0.01)
    >>> sc.tau_dom, sc.unstable_pole, sc.unstable
    (2.0, 2.83, True)
    """
    poles = [complex(p) for p in an.linearization.poles] if an.linearization else []
    scale = max([abs(p) for p in poles] + [1e-300])
    stable = [-p.real for p in poles if p.real < -1e-9 * scale]
    unstable = [p.real for p in poles if p.real > 1e-9 * scale]
    return TimeScales(tau_dom=1.0 / min(stable) if stable else None,
                      unstable_pole=max(unstable) if unstable else 0.0,
                      delay=float(delay), sample_time=float(ts))


def surface_rate(sc: TimeScales) -> tuple[float, str]:
    """(λ, rule): the rate asked of the sliding dynamics (module docstring).

    Examples
    --------
    >>> lam, rule = surface_rate(TimeScales(2.0, 2.83, 0.1, 0.01))
    >>> round(lam, 4)
    8.49
    >>> surface_rate(TimeScales(10.0, 0.0, 0.0, 0.01))[0]     # 3/τ_dom
    0.3
    >>> surface_rate(TimeScales(0.1, 0.0, 0.5, 0.01))[0]      # capped by 1/θ
    2.0
    """
    wants, why = [], []
    if sc.tau_dom is not None:
        wants.append(SPEED_UP / sc.tau_dom)
        why.append(f"{SPEED_UP:g}/τ_dom = {SPEED_UP / sc.tau_dom:.4g}")
    if sc.unstable:
        wants.append(SPEED_UP * sc.unstable_pole)
        why.append(f"{SPEED_UP:g} × the unstable pole {sc.unstable_pole:.4g} = "
                   f"{SPEED_UP * sc.unstable_pole:.4g}")
    caps = [(SAMPLING_CAP / sc.sample_time, f"{SAMPLING_CAP:g}/T_s")]
    if sc.delay > 0:
        caps.append((1.0 / sc.delay, "1/θ"))
    cap, cap_why = min(caps)
    if not wants:            # only integrators: as fast as the caps allow, a tenth of it
        wants, why = [0.1 * cap], [f"0.1 × {cap_why}"]
    lam = max(wants)
    rule = "λ = " + ("max(" + ", ".join(why) + ")" if len(why) > 1 else why[0])
    if lam > cap:
        rule += f", capped at {cap_why} = {cap:.4g}"
        lam = cap
    return lam, rule


def integral_rate(lam: float, delay: float) -> float:
    """λ_I = 1/(4 (1/λ + θ)): SIMC's integral time τ_I = 4 (τ_c + θ) with τ_c = 1/λ.

    >>> integral_rate(10.0, 0.1)
    1.25
    """
    return 1.0 / (4.0 * (1.0 / lam + delay))


def surface_coefficients(lam: float, rho: int, lam_i: float | None = None) -> tuple:
    """(c_0, c_1, …, c_ρ) of the surface polynomial with c_ρ = 1: (s + λ)^{ρ−1}, times
    (s + λ_I) with integral action (c_0 = 0 without it).

    Examples
    --------
    >>> surface_coefficients(2.0, 3)
    (0.0, 4.0, 4.0, 1.0)
    >>> surface_coefficients(2.0, 1, 0.5)
    (0.5, 1.0)
    """
    base = np.poly([-lam] * (rho - 1)) if rho > 1 else np.array([1.0])
    if lam_i is None:
        return (0.0,) + tuple(float(v) for v in base[::-1])
    full = np.polymul(base, [1.0, lam_i])
    return tuple(float(v) for v in full[::-1])


def output_span(an: Analysis, region: dict, input_range: float | None) -> tuple[float, str]:
    """(span, rule): the output's range in its units.

    Σ_j |C_j| (width of region_j) when the states the output depends on have a region;
    else |K| × the input range with K = −C A⁻¹ B the static gain; else 1.
    """
    lin = an.linearization
    states = list(an.model.state_space.states)
    c = np.asarray(lin.C, float)
    widths = [region[s][1] - region[s][0] if s in region else math.nan for s in states]
    used = [(abs(cj), w) for cj, w in zip(c, widths) if cj != 0]
    if used and all(math.isfinite(w) for _, w in used):
        return sum(cj * w for cj, w in used), "Σ|C_j| × region width"
    try:
        k = float(-c @ np.linalg.solve(np.asarray(lin.A, float), np.asarray(lin.B, float)))
    except np.linalg.LinAlgError:
        k = math.nan
    if input_range is not None and math.isfinite(k) and k != 0:
        return abs(k) * input_range, "|static gain| × input range"
    return 1.0, "no region and no static gain: 1"


def boundary_layer(lam: float, rho: int, span: float, f_max: float, b_min: float,
                   k0: float, ts: float, k_noise: float | None = None) -> tuple[float, str]:
    """(β, rule): the layer whose linear gain K = k̂(0) + f_max/(β b_min) is the target
    min(LAYER_GAIN_TS/T_s, k_noise), and at least STEADY_FRACTION × span × λ^{ρ−1}
    (module docstring). ``k_noise`` is the gain at which the declared sensor noise moves
    the command by NOISE_SHARE of its half range (:func:`noise_gain`).

    Examples
    --------
    >>> round(boundary_layer(8.49, 1, 40.0, 21.0, 0.8, 8.49, 0.01)[0], 4)
    0.6324
    >>> round(boundary_layer(8.49, 1, 40.0, 21.0, 0.8, 8.49, 0.01, k_noise=15.0)[0], 4)
    3.5

    (K = 15: k̂(0) = 8.49 would leave less than K/2, so K − k̂(0) = 7.5 and
    β = 21/(0.8 × 7.5) = 3.5.)
    """
    steady = STEADY_FRACTION * span * lam ** (rho - 1)
    target, why = LAYER_GAIN_TS / ts, "the sampled loop stays monotone inside the layer"
    if k_noise is not None and k_noise < target:
        target, why = k_noise, (f"the declared sensor_noise moves the command by at most "
                                f"{100 * NOISE_SHARE:g} % of its half range")
    # at least half the target gain is left to the switching term: with k̂(0) close to
    # (or above) the noise gain the layer stays finite and the rule says so
    room = max(target - k0, 0.5 * target)
    gain = f"K = {target:.4g}: {why}"
    if target - k0 < 0.5 * target:
        # the layer's gain is then k̂(0) + K/2, above the target: say so, with the number
        would = why.replace("sensor_noise moves", "sensor_noise would move")
        gain = (f"K = k̂(0) + K_t/2 = {k0 + room:.4g}, above the target K_t = {target:.4g} "
                f"at which {would}: k̂(0) = {k0:.4g} takes most of K_t, so K − k̂(0) is set "
                "to K_t/2")
    sampled = f_max / (b_min * room) if room > 0 else math.inf
    if sampled > steady:
        return sampled, (f"β = f_max/(b_min (K − k̂(0))) = {sampled:.4g} with the layer's gain "
                         f"{gain}")
    return steady, (f"β = {STEADY_FRACTION:g} × output span {span:.4g} × λ^(ρ−1) = "
                    f"{steady:.4g}")


#: With declared sensor noise, the layer's gain moves the command by at most this share of
#: the half input range.
NOISE_SHARE = 0.05


def noise_gain(sigma_delta: float, a_op: float, half_range: float) -> float | None:
    """The layer gain K at which σ_δ moves u = −K δ/a by NOISE_SHARE of the half range
    (None without noise).

    >>> round(noise_gain(0.2, 2.09, 30.0), 6)          # 0.05 × 30 × 2.09 / 0.2
    15.675
    """
    if not sigma_delta > 0:
        return None
    return NOISE_SHARE * half_range * abs(a_op) / sigma_delta


#: The SEOM's blend moves this many times slower than the slowest open-loop mode.
BLEND_SLOWDOWN = 10.0


def default_lambda_s(an) -> tuple[float, str]:
    """(λ_s, rule) of ``seom_smc`` without ``seom.lambda_s``: 1/(10 τ_dom), the blend
    y_s = y + (y_e − y) e^{−λ_s t} (4.11) ten times slower than the slowest stable mode, so
    that the closed loop follows the moving output (the thesis's 0.3 1/h is a number in
    its ch. 4 hours; the ch. 4 model pins it).

    >>> from types import SimpleNamespace as N
    >>> default_lambda_s(N(linearization=N(poles=(-96.5, -33.1 + 9.8j, -33.1 - 9.8j))))[0]
    3.31
    """
    sc = time_scales(an, 0.0, 1.0)
    if sc.tau_dom is not None:
        lam = 1.0 / (BLEND_SLOWDOWN * sc.tau_dom)
        return lam, f"λ_s = 1/(10 τ_dom) = {lam:.4g} (the slowest stable mode, τ_dom = " \
                    f"{sc.tau_dom:.4g})"
    lam = sc.unstable_pole / BLEND_SLOWDOWN if sc.unstable else 0.3
    return lam, f"λ_s = {lam:.4g} (no stable mode)"
