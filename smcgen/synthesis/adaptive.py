"""Synthesis of ``adaptive_smc``: predictor + adaptive-gain sliding mode law (thesis ch. 3).

In: an :class:`~smcgen.ir.Analysis` of a minimum-phase state-space process and
the resolved controller settings. Out: a :class:`~smcgen.ir.ControllerLaw`.

The law (3.14)-(3.23), evaluated at the predicted state x̂:

    δ̂ = Σ_{i=1}^{ρ} c_i L_f^{i-1} h(x̂),  c_ρ = 1                        (3.18)
    v̂ = −k̂ δ̂ − sat(δ̂/β) (f̂_max + |δ̂|)/b̂_min,  k̂̇ = γ̃ δ̂²            (3.22)
    u = (v̂ − b(x̂))/a(x̂),  a = L_g L_f^{ρ-1} h, b = L_f^ρ h              (3.23)

and the nonlinear predictor (3.20): ẋ* = f(x*) + g(x*) u(t),
ẋ̃ = f(x̃) + g(x̃) u(t − θ̃), x̂ = x + x* − x̃, both started at the operating
point and integrated with RK4 over each sample (u held, zero-order hold).
θ̃ must be a whole number of samples, so the ring buffer of past commands is
exact. Guards (SPEC, embedding contract): a measurement that is not finite or
is absurdly far from the operating point, or a non-finite intermediate, holds
the last command; |a(x̂)| below ``a_guard`` divides by ±a_guard instead
(bounded by the input limits); the command is clipped to the input limits.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import sympy as sp

from smcgen.analysis.bounds import f_max as compute_f_max
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ProcessKind, StateField, freeze
from smcgen.synthesis.settings import ADAPTIVE_DEFAULTS, merge_settings

__all__ = ["synthesize_adaptive", "sliding_coefficients", "A_GUARD_FRACTION", "K_MAX",
           "MEASUREMENT_RANGE"]

#: |a(x̂)| below this fraction of |a(0)| triggers the division guard.
A_GUARD_FRACTION = 1e-3
#: Upper clamp of the adaptive gain k̂ (keeps the state finite after a fault burst).
K_MAX = 1e9
#: A measurement further than this many times max(1, |X_op|) from the operating point is invalid.
MEASUREMENT_RANGE = 1e6
#: The predictor's RK4 sub-step keeps |λ_max| h below this.
RK4_STEP_BOUND = 0.1


def sliding_coefficients(spec: Mapping | None, rho: int) -> tuple:
    """(c_1, …, c_ρ) with c_ρ = 1, checked Hurwitz (3.18).

    ``c`` may list c_1..c_{ρ-1} (c_ρ = 1 implied) or c_1..c_ρ with c_ρ = 1. Without a
    setting, λ^{ρ-1} + … + c_1 = (λ + 1)^{ρ-1}. For ρ = 2, ``Q`` gives the optimal
    surface (2.14) normalised to c_2 = 1.

    Examples
    --------
    >>> sliding_coefficients({"c": [1.0]}, 1)
    (1.0,)
    >>> sliding_coefficients({"c": [100.0]}, 2)
    (100.0, 1.0)
    >>> sliding_coefficients(None, 3)
    (1.0, 2.0, 1.0)
    """
    spec = spec or {}
    if "Q" in spec:
        if rho != 2:
            raise SynthesisError(f"sliding.Q (optimal surface) needs relative degree 2, not {rho}")
        from smcgen.analysis.tf import optimal_sliding_coefficients
        c1, c2 = optimal_sliding_coefficients(spec["Q"])
        return (c1 / c2, 1.0)
    if "c" not in spec:
        return tuple(float(v) for v in np.atleast_1d(np.poly([-1.0] * (rho - 1)))[::-1])
    c = [float(v) for v in spec["c"]]
    if len(c) == rho and c[-1] == 1.0:
        c = c[:-1]
    if len(c) != rho - 1:
        raise SynthesisError(f"sliding.c needs {rho - 1} coefficient(s) c_1..c_{rho - 1} "
                             f"(c_{rho} = 1) for relative degree {rho}, got {len(spec['c'])}")
    roots = np.roots([1.0] + c[::-1]) if c else np.array([])
    if any(r.real >= 0 for r in roots):
        raise SynthesisError(f"sliding coefficients {c}: the polynomial λ^{rho - 1} + ... + c_1 "
                             f"has roots {np.round(roots, 4).tolist()} not in the open left "
                             "half-plane (3.18); choose a Hurwitz polynomial")
    return tuple(c) + (1.0,)


def _number(settings: dict, path: str, default=None, positive=False):
    node = settings
    for part in path.split("."):
        node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            break
    value = default if node is None else node
    if value is None:
        raise SynthesisError(f"controller.{path} is required for this scheme; add it")
    value = float(value)
    if positive and not value > 0:
        raise SynthesisError(f"controller.{path} = {value:g} must be > 0")
    return value


def synthesize_adaptive(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``adaptive_smc`` ControllerLaw; see the module docstring."""
    model = an.model
    if model.kind is not ProcessKind.STATE_SPACE:
        raise SynthesisError("adaptive_smc needs a state-space process (dynamics)")
    settings = merge_settings(ADAPTIVE_DEFAULTS, merge_settings(model.controller, overrides))
    if not an.minimum_phase or an.normal_form is None:
        raise SynthesisError("the output is not minimum phase (or its normal form is unknown): "
                             "adaptive_smc would destabilize the zero dynamics; use seom_smc")
    ss = model.state_space
    if list(model.measured) != list(ss.states) and not settings.get("observer"):
        raise SynthesisError("adaptive_smc corrects the predictor with the full measured state "
                             f"(3.20c), but only {', '.join(model.measured)} is measured; "
                             "measure all states or add an observer")
    if model.input_limits is None:
        raise SynthesisError("input_limits are required: the command is saturated to them and "
                             "the division guard falls back on them")
    rho = an.relative_degree
    c = sliding_coefficients(settings.get("sliding"), rho)
    ts = _number(settings, "sample_time", positive=True)
    beta = _number(settings, "beta", positive=True)
    k0 = _number(settings, "gain.k0")
    gamma = _number(settings, "gain.gamma", positive=True)
    if k0 < 0:
        raise SynthesisError("controller.gain.k0 must be >= 0 (3.22)")
    bounds = settings.get("bounds")
    bounds = {"f_max": "auto", "b_min": "auto"} if bounds in (None, "auto") else dict(bounds)
    notes = []
    x = ss.x
    nominal = model.nominal_values()
    unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    region = {xs: (model.region[s][0] - ss.operating_point[s],
                   model.region[s][1] - ss.operating_point[s])
              for s, xs in zip(ss.states, x) if s in model.region}
    nf = an.normal_form
    b_min = bounds.get("b_min", "auto")
    if b_min == "auto":
        if an.b_min is None:
            raise SynthesisError("bounds.b_min = auto needs an uncertainty section; give a number")
        b_min = an.b_min.value
        notes.append(f"b_min = {b_min:.6g} computed over the {an.b_min.over} (3.17)")
    b_min = float(b_min)
    if not b_min > 0:
        raise SynthesisError(f"b_min = {b_min:.4g} <= 0: the uncertainty of the input gain is "
                             "too large for the sliding law (3.17); the scheme does not apply")
    if an.b_min is not None and b_min > an.b_min.value + 1e-12:
        notes.append(f"b̂_min = {b_min:g} is larger than the computed 1 - sup|Δa/a| = "
                     f"{an.b_min.value:.4g} over the {an.b_min.over}")
    f_max = bounds.get("f_max", "auto")
    if f_max == "auto":
        fm = compute_f_max(nf.a, nf.b, nf.da, nf.db, x, region, unc_boxes, nominal)
        f_max = fm.value
        notes.append(f"f_max = {f_max:.6g} computed over the {fm.over} (3.16)")
    f_max = float(f_max)

    a_op = float(nf.a.xreplace({xs: sp.S.Zero for xs in x}).xreplace(nominal).evalf(30))
    if a_op == 0:
        raise SynthesisError("a(0) = L_g L_f^{ρ-1} h(0) = 0: the law (3.23) is singular at the "
                             "operating point")
    a_guard = A_GUARD_FRACTION * abs(a_op)

    # model-format §3: an absent (or null) predictor means no predictor
    pred = settings.get("predictor")
    use_pred = pred is not None
    steps = 0
    if use_pred:
        theta = float(pred.get("delay", model.delay))
        steps = round(theta / ts)
        if abs(steps * ts - theta) > 1e-9 * max(1.0, theta):
            raise SynthesisError(f"predictor.delay θ̃ = {theta:g} is not a whole number of "
                                 f"samples of {ts:g}; choose sample_time dividing θ̃")
    lo, hi = model.input_limits
    f = [sp.sympify(e).xreplace(nominal) for e in ss.f]
    g = [sp.sympify(e).xreplace(nominal) for e in ss.g]
    rhs = [fi + gi * ss.u for fi, gi in zip(f, g)]
    lam = max(abs(complex(p)) for p in an.linearization.poles) if len(x) else 0.0
    substeps = max(1, math.ceil(ts * lam / RK4_STEP_BOUND))
    xi = [sp.sympify(e).xreplace(nominal) for e in an.lie[:rho]]
    delta = sp.Add(*[ci * e for ci, e in zip(c, xi)])
    a_expr = sp.sympify(nf.a).xreplace(nominal)
    b_expr = sp.sympify(nf.b).xreplace(nominal)
    op = [ss.operating_point[s] for s in ss.states]
    meas_idx = [list(ss.states).index(m) for m in model.measured]
    nbuf = max(steps, 1)
    fields = (
        StateField("xs", len(x), "x*: delay-free model prediction (3.20a), deviation units"),
        StateField("xt", len(x), "x~: model with the estimated delay (3.20b), deviation units"),
        StateField("ubuf", nbuf, "ring buffer of past commands u(t - k Ts), deviation units"),
        StateField("k_hat", 1, "adaptive gain k^ (3.22)"),
        StateField("u_last", 1, "last command, deviation units"),
        StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
        StateField("delta", 1, "sliding variable of the last step (3.18), for monitoring"),
    )
    resolved = {
        "scheme": "adaptive_smc", "sample_time": ts, "sliding": {"c": list(c)}, "beta": beta,
        "gain": {"k0": k0, "gamma": gamma}, "bounds": {"f_max": f_max, "b_min": b_min},
        "predictor": ({"delay": steps * ts, "samples": steps} if use_pred else None),
        "input_limits": [lo, hi], "a_guard": a_guard, "rk4_substeps": substeps,
        "title": model.title, "time_unit": model.time_unit,
    }
    return ControllerLaw(
        name=model.name, scheme="adaptive_smc", x=tuple(x), u=ss.u,
        functions=freeze({
            "law": {"kind": "expr", "inputs": [list(x)], "outputs": [delta, a_expr, b_expr]},
            "pred": {"kind": "rk4", "x": list(x), "u": ss.u, "rhs": rhs, "steps": substeps,
                     "h": ts / substeps},
        }),
        constants=freeze({"TS": ts, "BETA": beta, "K0": k0, "GAMMA": gamma, "FMAX": f_max,
                          "BMIN": b_min, "ULO": float(lo), "UHI": float(hi),
                          "UOP": float(ss.operating_point[ss.input]), "AGUARD": a_guard,
                          "ASIGN": 1.0 if a_op > 0 else -1.0, "KMAX": K_MAX}),
        int_constants=freeze({"NX": len(x), "NY": len(meas_idx), "NU": 1, "NBUF": nbuf,
                              "DELAY_STEPS": steps, "USE_PRED": int(use_pred)}),
        arrays=freeze({"XOP": tuple(op),
                       "YMAX": tuple(MEASUREMENT_RANGE * max(1.0, abs(op[i])) for i in meas_idx),
                       "MEAS_IDX": tuple(meas_idx)}),
        state_fields=fields, measured=tuple(model.measured), states=tuple(ss.states),
        input=ss.input, operating_point=ss.operating_point, settings=freeze(resolved),
        model_hash="", notes=tuple(notes))
