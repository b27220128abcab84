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
exact. Guards (docs/c-contract.md, Guards; numbers in guards.py): a measurement
that is not finite or is outside its window (the region widened by its width),
or a non-finite intermediate, holds the last command; k̂ is projected onto
[0, k_max]; |a(x̂)| below ``a_guard`` divides by ±a_guard instead
(bounded by the input limits); the command is clipped to the input limits.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen.analysis.bounds import f_max as compute_f_max
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ExprFunction, RK4Function, StateField, freeze
from smcgen.schemes import SchemeName, get_scheme
from smcgen.settings import AdaptiveSettings, merge_settings
from smcgen.synthesis.guards import (
    K_MIN,
    check_buffer,
    check_substeps,
    default_k_max,
    measurement_window,
)

__all__ = ["synthesize_adaptive", "sliding_coefficients", "A_GUARD_FRACTION",
           "predictor_observer", "resolve_settings", "E"]

#: |a(x̂)| below this fraction of |a(0)| triggers the division guard.
A_GUARD_FRACTION = 1e-3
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


E = sp.Symbol("E_seom", positive=True)   # e^{-λ_s t}, an input of the law (SEOM, 4.11)


def resolve_settings(an: Analysis, overrides, scheme: SchemeName, cls=AdaptiveSettings):
    """The typed settings of a nonlinear scheme (``cls``) from the model's controller
    section and the overrides, with the checks the predictor and observer need."""
    model = an.model
    if model.kind not in get_scheme(scheme).process_kinds:
        raise SynthesisError(f"{scheme} needs a state-space process (dynamics)")
    settings = cls.from_mapping(merge_settings(model.controller, overrides))
    ss = model.state_space
    obs = settings.observer
    if obs and obs.get("measured") is None and len(model.measured) != 1:
        raise SynthesisError("controller.observer.measured: name the state the observer uses "
                             f"(one of {', '.join(model.measured)})")
    if obs and (obs.get("measured") or model.measured[0]) not in model.measured:
        raise SynthesisError(f"observer.measured '{obs.get('measured')}' is not a measured "
                             "state of the model")
    if list(model.measured) != list(ss.states) and not obs:
        raise SynthesisError(f"{scheme} corrects the predictor with the full measured state "
                             f"(3.20c), but only {', '.join(model.measured)} is measured; "
                             "measure all states or add an observer")
    if model.input_limits is None:
        raise SynthesisError("input_limits are required: the command is saturated to them and "
                             "the division guard falls back on them")
    return settings


def synthesize_adaptive(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``adaptive_smc`` ControllerLaw; see the module docstring."""
    settings = resolve_settings(an, overrides, SchemeName.ADAPTIVE)
    if not an.minimum_phase or an.normal_form is None:
        raise SynthesisError("the output is not minimum phase (or its normal form is unknown): "
                             "adaptive_smc would destabilize the zero dynamics; use seom_smc")
    model = an.model
    nominal = model.nominal_values()
    rho = an.relative_degree
    c = sliding_coefficients(settings.sliding, rho)
    xi = [sp.sympify(e).xreplace(nominal) for e in an.lie[:rho]]
    nf = an.normal_form
    return assemble(an, settings, SchemeName.ADAPTIVE,
                    delta=sp.Add(*[ci * e for ci, e in zip(c, xi)]),
                    a=sp.sympify(nf.a).xreplace(nominal), b=sp.sympify(nf.b).xreplace(nominal),
                    da=nf.da, db=nf.db, c=c, lambda_s=0.0, b_min_auto=an.b_min)


def assemble(an: Analysis, settings: AdaptiveSettings, scheme: SchemeName, *, delta, a, b,
             da, db, c, lambda_s, b_min_auto, extra_settings=None) -> ControllerLaw:
    """The ControllerLaw of the ch. 3 law (3.22)-(3.23) on the given δ, a, b.

    Shared by ``adaptive_smc`` (output h) and ``seom_smc`` (output h_s, where a, b and δ
    also depend on E = e^{-λ_s t}).
    """
    model = an.model
    ss = model.state_space
    x = ss.x
    ts, beta = float(settings.sample_time), float(settings.beta)
    k0, gamma = float(settings.gain.k0), float(settings.gain.gamma)
    k_max = (default_k_max(k0, ts) if settings.gain.k_max is None
             else float(settings.gain.k_max))
    if k_max < k0:
        raise SynthesisError(f"controller.gain.k_max = {k_max:g} is below k0 = {k0:g}; the "
                             "adaptive gain is projected onto [0, k_max]: raise k_max")
    bounds = settings.bounds
    bounds = {"f_max": "auto", "b_min": "auto"} if bounds in (None, "auto") else dict(bounds)
    notes = []
    nominal = model.nominal_values()
    unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    region = {xs: (model.region[s][0] - ss.operating_point[s],
                   model.region[s][1] - ss.operating_point[s])
              for s, xs in zip(ss.states, x) if s in model.region}
    at_start = {E: sp.S.One}
    b_min = bounds.get("b_min", "auto")
    if b_min == "auto":
        if b_min_auto is None:
            raise SynthesisError("bounds.b_min = auto needs an uncertainty section; give a number")
        b_min = b_min_auto.value
        notes.append(f"b_min = {b_min:.6g} computed over the {b_min_auto.over} (3.17)")
    b_min = float(b_min)
    if not b_min > 0:
        raise SynthesisError(f"b_min = {b_min:.4g} <= 0: the uncertainty of the input gain is "
                             "too large for the sliding law (3.17); the scheme does not apply")
    if b_min_auto is not None and b_min > b_min_auto.value + 1e-12:
        notes.append(f"b̂_min = {b_min:g} is larger than the computed 1 - sup|Δa/a| = "
                     f"{b_min_auto.value:.4g} over the {b_min_auto.over}")
    f_max = bounds.get("f_max", "auto")
    if f_max == "auto":
        fm = compute_f_max(a.xreplace(at_start), b.xreplace(at_start),
                           sp.sympify(da).xreplace(at_start), sp.sympify(db).xreplace(at_start),
                           x, region, unc_boxes, nominal)
        f_max = fm.value
        notes.append(f"f_max = {f_max:.6g} computed over the {fm.over} (3.16)"
                     + (" at t = 0" if lambda_s else ""))
    f_max = float(f_max)

    a_op = float(a.xreplace({xs: sp.S.Zero for xs in x}).xreplace(at_start).evalf(30))
    if a_op == 0:
        raise SynthesisError("a(0) = L_g L_f^{ρ-1} h(0) = 0: the law (3.23) is singular at the "
                             "operating point")
    a_guard = A_GUARD_FRACTION * abs(a_op)

    po = predictor_observer(an, settings, ts)
    use_pred, steps, observer, meas_idx = po.use_pred, po.steps, po.observer, po.meas_idx
    lo, hi = model.input_limits
    substeps = po.substeps
    functions = {"law": ExprFunction(inputs=(tuple(x), (E,)), outputs=(delta, a, b)),
                 **po.functions}
    fields = [*po.pred_fields,
              StateField("k_hat", 1, "adaptive gain k^ (3.22)"),
              StateField("u_last", 1, "last command, deviation units"),
              StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
              StateField("delta", 1, "sliding variable of the last step (3.18), for monitoring"),
              *po.obs_fields]
    measured_names = po.measured_names
    resolved = {
        "scheme": scheme.value, "sample_time": ts, "sliding": {"c": list(c)}, "beta": beta,
        "gain": {"k0": k0, "gamma": gamma, "k_max": k_max},
        "bounds": {"f_max": f_max, "b_min": b_min},
        "predictor": ({"delay": steps * ts, "samples": steps} if use_pred else None),
        "observer": observer, "input_limits": [lo, hi], "a_guard": a_guard,
        "rk4_substeps": substeps, "title": model.title, "time_unit": model.time_unit,
        **(extra_settings or {}),
    }
    return ControllerLaw(
        name=model.name, scheme=scheme.value, x=tuple(x), u=ss.u, functions=freeze(functions),
        constants=freeze({"TS": ts, "BETA": beta, "K0": k0, "GAMMA": gamma, "FMAX": f_max,
                          "BMIN": b_min, "ULO": float(lo), "UHI": float(hi),
                          "UOP": float(ss.operating_point[ss.input]), "AGUARD": a_guard,
                          "ASIGN": 1.0 if a_op > 0 else -1.0, "KMIN": K_MIN, "KMAX": k_max,
                          "LAMBDA_S": float(lambda_s)}),
        int_constants=freeze({"NX": len(x), "NY": len(meas_idx), "NU": 1, "NBUF": po.nbuf,
                              "DELAY_STEPS": steps, "USE_PRED": int(use_pred),
                              "USE_OBS": int(observer is not None)}),
        arrays=freeze(po.arrays),
        state_fields=tuple(fields), measured=tuple(measured_names), states=tuple(ss.states),
        input=ss.input, operating_point=ss.operating_point, settings=freeze(resolved),
        model_hash="", notes=tuple(notes))


def _windows(model, op: list, meas_idx: list) -> dict:
    """YLO/YHI: the accepted deviation window of each measured state (guards.py)."""
    states = list(model.state_space.states)
    win = [measurement_window(op[i], model.region.get(states[i])) for i in meas_idx]
    return {"YLO": tuple(w[0] for w in win), "YHI": tuple(w[1] for w in win)}


@dataclass(frozen=True)
class PredictorObserver:
    """The predictor (3.20) and sliding observer (4.56) parts shared by the nonlinear
    schemes (see :func:`predictor_observer`)."""

    use_pred: bool
    steps: int                # predictor delay in samples
    substeps: int             # RK4 sub-steps per sample
    nbuf: int                 # ring-buffer length
    functions: dict           # "pred" and, with an observer, "obs": RK4Function
    pred_fields: tuple        # xs, xt, ubuf, xhist: first in NAME_state
    obs_fields: tuple         # xo (with an observer): last in NAME_state
    observer: dict | None     # resolved observer settings
    meas_idx: list
    measured_names: list
    arrays: dict              # XOP, YLO, YHI, MEAS_IDX, XO0


def predictor_observer(an: Analysis, settings, ts: float) -> PredictorObserver:
    """Predictor and observer of a nonlinear scheme from its resolved settings.

    ``functions`` holds ``pred`` (RK4 of the nominal model over one sample) and, with an
    observer, ``obs``.
    """
    model = an.model
    ss = model.state_space
    x = ss.x
    nominal = model.nominal_values()
    pred = settings.predictor            # docs/model-format.md §3: absent or null = no predictor
    use_pred = pred is not None
    steps = 0
    if use_pred:
        theta = float(pred.get("delay", model.delay))
        steps = round(theta / ts)
        if abs(steps * ts - theta) > 1e-9 * max(1.0, theta):
            raise SynthesisError(f"predictor.delay θ̃ = {theta:g} is not a whole number of "
                                 f"samples of {ts:g}; choose sample_time dividing θ̃")
    f = [sp.sympify(e).xreplace(nominal) for e in ss.f]
    g = [sp.sympify(e).xreplace(nominal) for e in ss.g]
    rhs = [fi + gi * ss.u for fi, gi in zip(f, g)]
    lam = max(abs(complex(p)) for p in an.linearization.poles) if len(x) else 0.0
    substeps = check_substeps(max(1, math.ceil(ts * lam / RK4_STEP_BOUND)), ts, lam)
    op = [ss.operating_point[s] for s in ss.states]
    obs_settings = settings.observer
    measured_names = list(model.measured)
    if obs_settings:
        measured_names = [obs_settings.get("measured") or model.measured[0]]
    meas_idx = [list(ss.states).index(m) for m in measured_names]
    nbuf = check_buffer(max(steps, 1), ts, f"the predictor delay θ̃ = {steps * ts:g}",
                        1 + len(x))
    functions = {
        "pred": RK4Function(x=tuple(x), u=ss.u, extra=(), rhs=tuple(rhs), steps=substeps,
                            h=ts / substeps),
    }
    pred_fields = (
        StateField("xs", len(x), "x*: delay-free model prediction (3.20a), deviation units"),
        StateField("xt", len(x), "x~: model with the estimated delay (3.20b), deviation units"),
        StateField("ubuf", nbuf, "ring buffer of past commands u(t - k Ts), deviation units"),
        StateField("xhist", nbuf * len(x), "ring buffer of past x*, NX values per sample, "
                   "same head as ubuf: x~ = x*(t - theta~)"),
    )
    obs_fields = ()
    xo0 = [0.0] * len(x)
    observer = None
    if obs_settings:
        measured = measured_names[0]
        from smcgen.synthesis.observer import observer_gains
        og = observer_gains(ss.states, f, x, measured, obs_settings["poles"],
                            obs_settings["switching_gain"])
        beta_ob = float(obs_settings["boundary_layer"])
        m = list(ss.states).index(measured)
        ym = sp.Symbol("y_meas", real=True)
        z = (ym - x[m]) / beta_ob
        sat = sp.Min(sp.Max(z, -1), 1)
        gains = [og.gains[s] for s in ss.states]
        functions["obs"] = RK4Function(x=tuple(x), u=ss.u, extra=(ym,),
                                       rhs=tuple(r + k * sat for r, k in zip(rhs, gains)),
                                       steps=substeps, h=ts / substeps)
        init = obs_settings.get("initial") or {}
        xo0 = [float(init.get(s, ss.operating_point[s])) - ss.operating_point[s]
               for s in ss.states]
        obs_fields = (StateField("xo", len(x), "sliding-observer estimate (4.56), deviation"),)
        observer = {"measured": measured, "poles": list(obs_settings["poles"]),
                    "gains": dict(og.gains), "boundary_layer": beta_ob}
    arrays = {"XOP": tuple(op),
              **_windows(model, op, meas_idx),
              "MEAS_IDX": tuple(meas_idx), "XO0": tuple(xo0)}
    return PredictorObserver(use_pred=use_pred, steps=steps, substeps=substeps, nbuf=nbuf,
                             functions=functions, pred_fields=pred_fields,
                             obs_fields=obs_fields, observer=observer, meas_idx=meas_idx,
                             measured_names=measured_names, arrays=arrays)
