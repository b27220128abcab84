"""Synthesis of the linear-model schemes ``sopdt_smc`` and ``fopdt_smc`` (thesis §2.1).

In: an :class:`~smcgen.ir.Analysis` with a SOPDT/FOPDT model — the process's transfer
function, its ``design_model``, or a SOPDT identified from a rational transfer function
(``identify: sopdt``). Out: a :class:`~smcgen.ir.ControllerLaw` for the linear C
template. SOPDT K e^{−θs}/(τ²s² + 2ζτs + 1): a1 = 1/τ², a2 = 2ζ/τ, b1 = K/τ² (2.1);
a SOPDT with zero is replaced by its equivalent delay θ + b2/b1 (2.20)-(2.22).

    model with delay (2.2) x̃, delay-free predictor (2.3) x*, both exact ZOH discretizations
    output correction (2.4)   x̂1 = x1* + y − x̃1,  x̂2 = x2*
    sliding function (2.16)   δ̂ = c1 (x̂1 − r) + c2 x̂2
    law (2.15)                u = [a1 x̂1 + (a2 − c1/c2) x̂2]/b1 − (α + c2 d_max) sat(δ̂/β)/(b1 c2)
    bound (2.19)              d_max = Δ1 a1 |x̂1| + Δ2 a2 |x̂2| + Δ3 b1 ū

FOPDT K e^{−θs}/(τs + 1): a = 1/τ, b = K/τ; x2 is the output, x̂2 = x2* + y − x̃2, and the
integral state x̂1 = ∫(x̂2 − r) dt of the corrected prediction (explicit Euler per sample;
docs/method.md, sopdt_smc and fopdt_smc); δ̂ = c1 x̂1 + c2 (x̂2 − r) and (2.27) with
w_max = Δ1 a |x̂2| + Δ2 b ū (2.31), plus c1 r/(b c2) so that the equivalent control supplies
r/K at steady state.
ū = max(|u_lo|, |u_hi|); the command is clipped to the input limits.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm

from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ProcessKind, StateField, freeze
from smcgen.schemes import SchemeName, get_scheme
from smcgen.settings import LinearSettings, controller_section
from smcgen.synthesis.defaults import TimeScales, surface_rate
from smcgen.synthesis.guards import check_buffer, output_window

__all__ = ["synthesize_linear", "design_parameters"]


def design_parameters(an: Analysis, scheme: str) -> dict:
    """Low-order model the scheme is designed on: {'K', 'tau', ('zeta'), 'theta', ...}."""
    model = an.model
    tfa = an.design_model if an.design_model is not None else an.tf
    if tfa is None:
        raise SynthesisError(f"{scheme} needs a transfer function, or a design_model for a "
                             "state-space process")
    if tfa.form == "rational":
        if model.identify not in ("sopdt", "fopdt"):
            raise SynthesisError("the process is not FOPDT/SOPDT: add 'identify: sopdt' (or "
                                 "fopdt) to fit one to its step response, or run `smcgen "
                                 "identify`")
        from smcgen.model.identify import identify, step_from_tf
        tf = (model.design_model or model.transfer[0][0])
        res = identify(model.identify, *step_from_tf(tf, source=model.source),
                       source=model.source)
        return {**res.params, "form": model.identify, "identified": True}
    p = dict(tfa.parameters)
    if tfa.form == "sopdt_zero":
        eq = tfa.equivalent
        return {"K": eq["K"], "tau": eq["tau"], "zeta": eq["zeta"], "theta": eq["theta"],
                "form": "sopdt", "equivalent_delay": True}
    return {**p, "theta": tfa.theta, "form": tfa.form}


def _default_surface(p: dict, sopdt: bool, ts: float) -> tuple:
    """(c1, c2, rule) when ``sliding`` is left out: c2 = 1 and c1 = λ, the rate of the
    sliding dynamics (e decays like e^{-λ t} on δ = 0: (2.16) for the SOPDT, the integral
    surface (2.26) for the FOPDT), from the design model's time scales by the rule of the
    nonlinear schemes (:func:`smcgen.synthesis.defaults.surface_rate`): λ = 3/τ_dom
    capped by 1/θ and 0.1/T_s."""
    tau, theta = float(p["tau"]), float(p.get("theta", 0.0))
    if sopdt:
        zeta = float(p["zeta"])
        # slowest pole of 1/(τ² s² + 2ζτ s + 1): (ζ − sqrt(ζ² − 1))/τ, or ζ/τ underdamped
        slow = (zeta - math.sqrt(zeta * zeta - 1)) / tau if zeta >= 1 else zeta / tau
    else:
        slow = 1.0 / tau
    lam, rule = surface_rate(TimeScales(tau_dom=1.0 / slow, unstable_pole=0.0, delay=theta,
                                        sample_time=ts))
    return lam, 1.0, f"c = [λ, 1] with {rule}"


def _zoh(A: np.ndarray, B: np.ndarray, ts: float):
    """Exact zero-order-hold discretization (Φ, Γ) by the augmented matrix exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B
    E = expm(M * ts)
    return E[:n, :n], E[:n, n]


def synthesize_linear(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``sopdt_smc`` / ``fopdt_smc`` ControllerLaw; see the module docstring."""
    model = an.model
    merged = controller_section(model.controller, overrides)
    scheme = SchemeName(merged["scheme"])
    if model.kind not in get_scheme(scheme).process_kinds:
        raise SynthesisError(f"{scheme} is SISO; use {SchemeName.DECENTRALIZED} for a transfer "
                             "matrix")
    settings = LinearSettings.from_mapping(merged)
    sopdt = scheme is SchemeName.SOPDT
    p = design_parameters(an, scheme)
    if sopdt and "zeta" not in p:
        raise SynthesisError("sopdt_smc needs a SOPDT model; the design model is FOPDT "
                             "(use fopdt_smc)")
    if not sopdt and "zeta" in p:
        raise SynthesisError("fopdt_smc needs a FOPDT model; the design model is SOPDT "
                             "(use sopdt_smc)")
    if model.input_limits is None:
        raise SynthesisError("input_limits are required (2.19): ū bounds the uncertainty term")
    ts = float(settings.sample_time)          # > 0, beta > 0: checked by LinearSettings
    alpha, beta = float(settings.alpha), float(settings.beta)
    nd = 3 if sopdt else 2
    delta = settings.delta
    deltas = [float(delta)] * nd if not isinstance(delta, (list, tuple)) else \
        [float(v) for v in delta]
    if len(deltas) != nd:
        raise SynthesisError(f"controller.delta needs {nd} values (Δ1..Δ{nd}) or one number")
    sliding = settings.sliding or {}
    derived = {}
    if not sliding:
        c1, c2, derived["sliding.c"] = _default_surface(p, sopdt, ts)
    elif sopdt:
        if "Q" in sliding:
            from smcgen.analysis.tf import optimal_sliding_coefficients
            c1, c2 = optimal_sliding_coefficients(sliding["Q"])
        elif "c" in sliding and len(sliding["c"]) == 2:
            c1, c2 = (float(v) for v in sliding["c"])
        else:
            raise SynthesisError("sopdt_smc needs sliding: {c: [c1, c2]} or {Q: [[...]]}")
    else:
        if "c" not in sliding or len(sliding["c"]) != 2:
            raise SynthesisError("fopdt_smc needs sliding: {c: [c1, c2]} (2.26)")
        c1, c2 = (float(v) for v in sliding["c"])
    if not c2 > 0 or c1 < 0:
        raise SynthesisError(f"sliding coefficients c = ({c1:g}, {c2:g}) need c2 > 0 and "
                             "c1 >= 0 for a stable sliding surface")
    pred = settings.predictor
    theta = float(pred.get("delay", p["theta"])) if pred is not None else 0.0
    steps = round(theta / ts)
    # a delay given by the user must be a whole number of samples; the design model's
    # (identified or equivalent) delay is rounded to the nearest sample
    if pred is not None and "delay" in pred and abs(steps * ts - theta) > 1e-9 * max(1.0, theta):
        raise SynthesisError(f"predictor.delay θ̃ = {theta:g} is not a whole number of samples "
                             f"of {ts:g}; choose sample_time dividing θ̃")
    lo, hi = model.input_limits
    ubar = max(abs(lo), abs(hi))
    K, tau = float(p["K"]), float(p["tau"])
    if sopdt:
        zeta = float(p["zeta"])
        a1, a2, b1 = 1 / tau ** 2, 2 * zeta / tau, K / tau ** 2
        A = np.array([[0.0, 1.0], [-a1, -a2]])
        B = np.array([0.0, b1])
        consts = {"A1": a1, "A2": a2, "B1": b1}
    else:
        a, b = 1 / tau, K / tau
        A = np.array([[-a]])
        B = np.array([b])
        consts = {"AA": a, "BB": b}
    phi, gam = _zoh(A, B, ts)
    n = A.shape[0]
    if model.kind is ProcessKind.STATE_SPACE:
        # the controller reads the output in absolute units, H(X_op) + h(x)
        y_op = float(model.state_space.output_op)
        u_op = float(model.state_space.operating_point[model.state_space.input])
    else:
        y_op, u_op = 0.0, 0.0
    nbuf = check_buffer(max(steps, 1), ts, f"the predictor delay θ̃ = {steps * ts:g}", 1)
    ylo, yhi = output_window(max(abs(K) * ubar, abs(y_op)))
    fields = [
        StateField("xs", n, "x*: delay-free model prediction (2.3)"),
        StateField("xt", n, "x~: model with the estimated delay (2.2)"),
        StateField("ubuf", nbuf, "ring buffer of past commands u(t - k Ts), deviation units"),
        StateField("xint", 1, "FOPDT: integral of the corrected prediction minus r (2.24)"),
        StateField("r", 1, "setpoint of the output, deviation units (set with NAME_set_setpoint)"),
        StateField("u_last", 1, "last command, deviation units"),
        StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
        StateField("delta", 1, "sliding variable of the last step, for monitoring"),
    ]
    resolved = {
        "scheme": scheme.value, "sample_time": ts, "sliding": {"c": [c1, c2]}, "alpha": alpha,
        "beta": beta, "delta": deltas, "predictor": ({"delay": steps * ts, "samples": steps}
                                                     if pred is not None else None),
        "design_model": {k: v for k, v in p.items()}, "input_limits": [lo, hi],
        "title": model.title, "time_unit": model.time_unit,
        **({"derived": derived} if derived else {}),
    }
    constants = {"TS": ts, "ALPHA": alpha, "BETA": beta, "C1": c1, "C2": c2, "UBAR": ubar,
                 "ULO": float(lo), "UHI": float(hi), "UOP": u_op, "YOP": y_op,
                 **{f"D{i + 1}": d for i, d in enumerate(deltas)}, **consts}
    return ControllerLaw(
        name=model.name, scheme=scheme.value, x=(), u=None, functions=freeze({}),
        constants=freeze(constants),
        int_constants=freeze({"NX": n, "NY": 1, "NU": 1, "NBUF": nbuf, "DELAY_STEPS": steps,
                              "USE_PRED": int(pred is not None)}),
        arrays=freeze({"PHI": tuple(float(v) for v in phi.ravel()),
                       "GAM": tuple(float(v) for v in gam.ravel()), "XOP": (y_op,),
                       "YLO": (ylo,), "YHI": (yhi,), "MEAS_IDX": (0,),
                       "XO0": (0.0,)}),
        state_fields=tuple(fields), measured=("y",), states=("y",),
        input=(model.state_space.input if model.state_space else "u"),
        operating_point=freeze({"y": y_op}), settings=freeze(resolved), model_hash="",
        notes=())

