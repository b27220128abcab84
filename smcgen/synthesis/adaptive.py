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

from smcgen.analysis.bounds import b_min as compute_b_min
from smcgen.analysis.bounds import f_max as compute_f_max
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ExprFunction, RK4Function, StateField, freeze
from smcgen.schemes import SchemeName, get_scheme
from smcgen.settings import AUTO, AdaptiveSettings, controller_section
from smcgen.synthesis.defaults import (
    SPEED_UP,
    boundary_layer,
    integral_rate,
    noise_gain,
    output_span,
    surface_coefficients,
    surface_rate,
    time_scales,
)
from smcgen.synthesis.guards import (
    K_MIN,
    NO_BOUND,
    check_buffer,
    check_substeps,
    default_k_max,
    measurement_window,
)

__all__ = ["synthesize_adaptive", "sliding_coefficients", "A_GUARD_FRACTION",
           "predictor_observer", "resolve_settings", "E", "surface", "Surface", "assemble",
           "setpoint_window"]

#: With sensor_noise declared, the measurements are filtered with time constant this / λ.
FILTER_FRACTION = 0.1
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
    # keep_null: ``predictor: null`` means "no predictor", an absent one the automatic one
    settings = cls.from_mapping(controller_section(model.controller, overrides,
                                                           keep_null=True))
    ss = model.state_space
    obs = settings.observer
    if obs and obs.get("measured") is None and len(model.measured) != 1:
        raise SynthesisError("controller.observer.measured: name the state the observer uses "
                             f"(one of {', '.join(model.measured)})")
    if obs and (obs.get("measured") or model.measured[0]) not in model.measured:
        raise SynthesisError(f"observer.measured '{obs.get('measured')}' is not a measured "
                             "state of the model")
    if set(model.measured) != set(ss.states) and not obs:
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
    sf = surface(an, settings, rho)
    c = sf.c
    lie = [sp.sympify(e).xreplace(nominal) for e in an.lie[:rho + 1]]
    nf = an.normal_form
    # the complete equivalent control of δ: δ' = Σ_{i<ρ} c_i L_f^i h + L_f^ρ h + a u, so
    # the c_i L_f^i h terms join b (for ρ = 1, every thesis example, there are none;
    # docs/decisions.md, "equivalent control for ρ >= 2")
    b = sp.sympify(nf.b).xreplace(nominal) + sp.Add(*[c[i - 1] * lie[i] for i in range(1, rho)])
    return assemble(an, settings, SchemeName.ADAPTIVE, sf,
                    delta=sp.Add(*[ci * e for ci, e in zip(c, lie[:rho])]),
                    a=sp.sympify(nf.a).xreplace(nominal), b=b,
                    da=nf.da, db=nf.db, lambda_s=0.0, b_min_auto=an.b_min,
                    output=lie[0])


@dataclass(frozen=True)
class Surface:
    """The sliding surface of a nonlinear scheme: δ = c_0 σ + Σ_i c_i e^{(i−1)} (3.18 with
    the integral of the measured error σ' = y − r added when ``c0`` > 0)."""

    c: tuple              # c_1..c_ρ, c_ρ = 1
    c0: float             # integral coefficient (0: no integral action)
    lam_i: float          # the integral rate λ_I that ``integral.gain`` sets
    anti_windup: bool     # conditional integration
    lam: float            # the surface rate λ the defaults derive from
    predictor: dict | None    # {"delay", "form"} resolved, or None
    rules: dict           # setting path -> rule of a derived value
    notes: tuple


def _predictor(an: Analysis, settings, sc) -> tuple:
    """(resolved predictor {"delay", "form"} or None, rule, notes)."""
    model = an.model
    pred = settings.predictor
    if pred is AUTO or pred == AUTO:
        if not model.delay > 0:
            return None, "", ()
        pred = {}
        rule = f"predictor.delay = θ = {model.delay:g} (the model's input delay)"
    elif pred is None:
        return None, "", ()
    else:
        rule = ""
    delay = float(pred.get("delay", model.delay))
    form = pred.get("form", AUTO)
    notes = []
    if form == AUTO:
        if sc.unstable:
            form = "reanchored"
            rule = (rule + "; " if rule else "") + (
                f"predictor.form = reanchored: the linearization has the unstable pole "
                f"{sc.unstable_pole:+.4g} 1/{model.time_unit}, and the thesis predictor "
                "(3.20) integrates the model open loop, which diverges (the Smith-predictor "
                "limitation); re-anchored, the model is integrated from the measured x(t)")
        else:
            form = "thesis"
            rule = (rule + "; " if rule else "") + (
                "predictor.form = thesis (3.20): the linearization is stable")
    elif form == "thesis" and sc.unstable and delay > 0:
        notes.append(f"predictor.form = thesis on an open-loop-unstable process (pole "
                     f"{sc.unstable_pole:+.4g}): the predictor (3.20) integrates the model "
                     "open loop and diverges; use form: reanchored (or leave form out)")
    return {"delay": delay, "form": form}, rule, tuple(notes)


def surface(an: Analysis, settings, rho: int) -> Surface:
    """The surface, the integral action and the predictor of a nonlinear scheme, each from
    its setting or derived from the model's scales (:mod:`smcgen.synthesis.defaults`)."""
    model = an.model
    ts = float(settings.sample_time)
    sc = time_scales(an, model.delay, ts)
    predictor, prule, pnotes = _predictor(an, settings, sc)
    # the loop's delay is the process's whether or not a predictor compensates it
    theta = max(predictor["delay"] if predictor is not None else 0.0, model.delay)
    scales = time_scales(an, theta, ts)
    lam, lam_rule = surface_rate(scales)
    rules = {"lambda": lam_rule}
    if (settings.sliding is None and scales.unstable
            and lam < SPEED_UP * scales.unstable_pole * (1 - 1e-9)):
        # the caps (delay, sampling) keep λ below what an unstable pole asks for
        pnotes = (*pnotes, f"the surface rate λ = {lam:.4g} 1/{model.time_unit} is capped "
                  f"({lam_rule.split(', capped at ')[-1]}) at "
                  f"{lam / scales.unstable_pole:.2g} × the unstable pole "
                  f"{scales.unstable_pole:.4g}: "
                  + ("slower than the instability, the loop cannot hold the operating point "
                     "robustly" if lam <= scales.unstable_pole else
                     f"the rule asks for {SPEED_UP:g} ×, and the margin is thin")
                  + "; lower sample_time (or the delay)")
    if prule:
        rules["predictor"] = prule
    integral = settings.integral
    use_int = integral is not None and integral is not False
    spec = {} if (integral is AUTO or integral == AUTO or not use_int) else dict(integral)
    anti_windup = spec.get("anti_windup", "conditional") == "conditional"
    # integral.gain is the integral rate λ_I (1/time unit) in both forms: with sliding.c
    # given, c_0 = λ_I c_1 (a root near −λ_I); derived, (s + λ)^{ρ−1} (s + λ_I)
    lam_i = float(spec["gain"]) if "gain" in spec else integral_rate(lam, theta)
    if use_int and "gain" not in spec:
        rules["integral.gain"] = f"λ_I = 1/(4 (1/λ + θ)) = {lam_i:.4g}"
    if settings.sliding is not None:
        c = sliding_coefficients(settings.sliding, rho)
        c0 = 0.0
        if use_int:
            # integral.c0 (as the resolved settings report it) gives the coefficient itself
            c0 = float(spec["c0"]) if "c0" in spec else lam_i * c[0]
            _check_hurwitz((c0,) + c)
    elif use_int:
        full = surface_coefficients(lam, rho, lam_i)
        c0, c = full[0], full[1:]
        rules["sliding.c"] = f"(s + λ)^{rho - 1} (s + λ_I), λ = {lam:.4g}, λ_I = {lam_i:.4g}"
    else:
        c0, c = 0.0, surface_coefficients(lam, rho)[1:]
        rules["sliding.c"] = f"(s + λ)^{rho - 1}, λ = {lam:.4g}"
    return Surface(c=tuple(float(v) for v in c), c0=float(c0), lam_i=lam_i if use_int else 0.0,
                   anti_windup=anti_windup,
                   lam=lam, predictor=predictor, rules=rules, notes=pnotes)


def _check_hurwitz(coeffs: tuple) -> None:
    """c_0 + c_1 s + … + c_ρ s^ρ with the integral coefficient: Hurwitz, or an error."""
    roots = np.roots(list(coeffs)[::-1])
    if any(r.real >= 0 for r in roots):
        raise SynthesisError(f"the integral sliding surface c_0 + c_1 s + … = {list(coeffs)} "
                             f"has roots {np.round(roots, 4).tolist()} not in the open left "
                             "half-plane; lower integral.gain or change sliding.c")


def setpoint_window(an: Analysis, output) -> tuple[float, float]:
    """Accepted setpoints (deviation units): the declared ``setpoint_range``; without one,
    the region of the output's state when the output is that state, else any finite
    value."""
    model = an.model
    ss = model.state_space
    if model.setpoint_range is not None:
        lo, hi = model.setpoint_range
        return lo - ss.output_op, hi - ss.output_op
    for s_name, xs in zip(ss.states, ss.x):
        if sp.simplify(output - xs) == 0 and s_name in model.region:
            lo, hi = model.region[s_name]
            return lo - ss.operating_point[s_name], hi - ss.operating_point[s_name]
    return -NO_BOUND, NO_BOUND


def _certified_json(cb) -> dict:
    """The resolved settings' record of a certified bound (docs/json-outputs.md)."""
    return {"sampled": cb.sampled, "gap": cb.gap, "boxes": cb.boxes, "complete": cb.complete}


def assemble(an: Analysis, settings: AdaptiveSettings, scheme: SchemeName, sf: Surface, *,
             delta, a, b, da, db, lambda_s, b_min_auto, output, extra_settings=None,
             extra_constants=None, extra_fields=(), extra_functions=None) -> ControllerLaw:
    """The ControllerLaw of the ch. 3 law (3.22)-(3.23) on the given δ, a, b.

    Shared by ``adaptive_smc`` (output h) and ``seom_smc`` (output h_s, where a, b and δ
    also depend on E = e^{-λ_s t}). ``output`` is the measured output h(x) whose error the
    integral action integrates and whose setpoint the surface tracks. A scheme built on
    this law adds its own constants, state fields (after ``r``) and CasADi functions with
    ``extra_constants``, ``extra_fields`` and ``extra_functions``.
    """
    model = an.model
    ss = model.state_space
    x = ss.x
    c = sf.c
    ts = float(settings.sample_time)
    rho = len(c)
    rules = dict(sf.rules)
    bounds = settings.bounds
    bounds = ({"f_max": bounds, "b_min": bounds} if bounds in (None, "auto", "certified")
              else dict(bounds))
    notes = list(sf.notes)
    nominal = model.nominal_values()
    unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    region = {xs: (model.region[s][0] - ss.operating_point[s],
                   model.region[s][1] - ss.operating_point[s])
              for s, xs in zip(ss.states, x) if s in model.region}
    at_start = {E: sp.S.One}
    certified: dict = {}     # bounds: certified: sampled value, gap, boxes of each bound
    b_min = bounds.get("b_min", "auto")
    b_given = b_min not in (None, "auto", "certified")     # a number in the section
    if b_min == "certified" and model.uncertain and b_min_auto is not None \
            and b_min_auto.certified is None and not b_min_auto.sign_change:
        b_min_auto = compute_b_min(a.xreplace(at_start), sp.sympify(da).xreplace(at_start), x,
                                   region, unc_boxes, nominal, certified=True)
    if b_min in (None, "auto", "certified"):
        if b_min_auto is None:
            if model.uncertain:
                raise SynthesisError(f"bounds.b_min = {b_min} could not be computed; give a "
                                     "number")
            b_min = 1.0
            notes.append("b_min = 1: no uncertain parameters (the nominal input gain)")
        elif b_min == "certified" and b_min_auto.certified is not None:
            cb = b_min_auto.certified
            if not cb.value > 0:
                raise SynthesisError(
                    f"bounds: certified: the guaranteed lower bound of b_min = 1 - sup|Δa/a| "
                    f"(3.17) over the {b_min_auto.over} and the uncertain box is "
                    f"{cb.value:.4g} <= 0 ({cb.summary('b_min')}): the sliding condition is "
                    "not guaranteed; narrow the `uncertain` ranges or `region`, or use "
                    "bounds: auto to accept the sampled value")
            b_min = cb.value
            certified["b_min"] = _certified_json(cb)
            notes.append(f"b_min = {b_min:.6g} guaranteed over the {b_min_auto.over} (3.17): "
                         + cb.summary("b_min"))
        else:
            b_min = b_min_auto.value
            notes.append(f"b_min = {b_min:.6g} computed over the {b_min_auto.over} (3.17)")
    b_min = float(b_min)
    if not b_min > 0 and b_min_auto is not None and b_min_auto.sign_change:
        raise SynthesisError(
            f"b_min does not exist: the input gain a(x) of the sliding law (L_g of the "
            f"controlled output) changes sign over the {b_min_auto.over}: "
            f"{b_min_auto.sign_change}; the law (3.23) divides by it, so the scheme does not "
            "apply there: narrow `region` to where a(x) keeps its sign"
            + (", or use nmp_smc, whose zero assignment keeps it" if scheme is SchemeName.SEOM
               else ""), key="region")
    if not b_min > 0:
        raise SynthesisError(f"b_min = {b_min:.4g} <= 0: sup|Δa/a| >= 1, the uncertainty of "
                             "the input gain (`uncertain` ranges in the model) is too large "
                             "for the sliding law (3.17); narrow the ranges or `region`",
                             key=None if b_given else "uncertain")
    if b_min_auto is not None and b_min > b_min_auto.value + 1e-12:
        notes.append(f"b̂_min = {b_min:g} is larger than the computed 1 - sup|Δa/a| = "
                     f"{b_min_auto.value:.4g} over the {b_min_auto.over}")
    f_max = bounds.get("f_max", "auto")
    if f_max in (None, "auto", "certified"):
        if not model.uncertain:
            f_max = 0.0
            notes.append("f_max = 0: no uncertain parameters")
        else:
            fm = compute_f_max(a.xreplace(at_start), b.xreplace(at_start),
                               sp.sympify(da).xreplace(at_start),
                               sp.sympify(db).xreplace(at_start), x, region, unc_boxes, nominal,
                               certified=f_max == "certified")
            when = " at t = 0" if lambda_s else ""
            if fm.certified is not None:
                if not math.isfinite(fm.certified.value):
                    raise SynthesisError(
                        f"bounds: certified: f_max (3.16) has no finite guaranteed bound over "
                        f"the {fm.over} and the uncertain box ({fm.certified.summary('f_max')})"
                        ": interval arithmetic finds a division by an interval containing 0 "
                        "or a log/sqrt reaching below 0 on every box left; narrow `region` "
                        "or use bounds: auto")
                f_max = fm.certified.value
                certified["f_max"] = _certified_json(fm.certified)
                notes.append(f"f_max = {f_max:.6g} guaranteed over the {fm.over} (3.16){when}: "
                             + fm.certified.summary("f_max"))
            else:
                f_max = fm.value
                notes.append(f"f_max = {f_max:.6g} computed over the {fm.over} (3.16){when}")
    f_max = float(f_max)

    lam = sf.lam
    gs = settings.gain
    k0 = _derived(gs.k0, lam, rules, "gain.k0", f"k̂(0) = λ = {lam:.4g}")
    at0 = {xs: sp.S.Zero for xs in x}
    noise = dict(model.sensor_noise)
    grad_delta = [float(sp.diff(delta, xs).xreplace(at_start).xreplace(at0)) for xs in x]
    sigma_delta = math.sqrt(sum((grad_delta[i] * noise.get(s, 0.0)) ** 2
                                for i, s in enumerate(ss.states)))
    a_op = float(a.xreplace(at0).xreplace(at_start).evalf(30))
    if a_op == 0:
        raise SynthesisError("a(0) = L_g L_f^{ρ-1} h(0) = 0: the law (3.23) is singular at the "
                             "operating point")
    lo_u, hi_u = model.input_limits
    if settings.beta is not None:
        beta = float(settings.beta)
    else:
        span, span_rule = output_span(an, model.region, hi_u - lo_u)
        beta, beta_rule = boundary_layer(lam, rho, span, f_max, b_min, k0, ts,
                                         noise_gain(sigma_delta, a_op, 0.5 * (hi_u - lo_u)))
        rules["beta"] = beta_rule + f" (output span {span:.4g}: {span_rule})"
    gamma = _derived(gs.gamma, lam * lam / (beta * beta), rules, "gain.gamma",
                     "γ̃ = λ²/β²")
    leakage = _derived(gs.leakage, lam / 10.0, rules, "gain.leakage", "leakage = λ/10")
    dead_zone = _derived(gs.dead_zone, beta, rules, "gain.dead_zone", "dead zone = β")
    kappa = _derived(gs.kappa, lam, rules, "gain.kappa", "κ = λ")
    k_max = default_k_max(k0, ts) if gs.k_max is None else float(gs.k_max)
    if k_max < k0:
        raise SynthesisError(f"controller.gain.k_max = {k_max:g} is below k0 = {k0:g}; the "
                             "adaptive gain is projected onto [0, k_max]: raise k_max")

    a_guard = A_GUARD_FRACTION * abs(a_op)
    # the scheme's assumptions that do not hold: repeated by every scenario's verdict
    warnings = list(sf.notes)
    if noise:
        text = _command_noise(model, noise, grad_delta, b, output, x, at0, at_start,
                              k0 + f_max / (beta * b_min), a_op, sf.c0)
        notes.append(text)
        if "it will chatter" in text:
            warnings.append(text)
    if an.matching == "unmatched":
        early = ", ".join(f"{k} = {v}" for k, v in (("κ", an.kappa), ("w", an.w))
                          if v is not None and v < rho)
        warnings.append(f"the uncertainty is unmatched (it enters the output's derivatives "
                        f"before the input, {early} < ρ = {rho}): f_max and "
                        "b_min (3.16)-(3.17) do not bound it, so the sliding law does not "
                        "reject it; only the integral action removes its offset")

    filt = settings.measurement_filter
    tau_f = None
    if filt is AUTO or filt == AUTO:
        if noise:
            tau_f = FILTER_FRACTION / lam
            rules["measurement_filter"] = (f"time_constant = {FILTER_FRACTION:g}/λ = "
                                           f"{tau_f:.4g}: sensor_noise is declared")
    elif filt is not None and filt is not False:
        tau_f = float(filt["time_constant"])
    filt_a = 1.0 - math.exp(-ts / tau_f) if tau_f else 1.0
    po = predictor_observer(an, settings, ts, sf.predictor)
    use_pred, steps, observer, meas_idx = po.use_pred, po.steps, po.observer, po.meas_idx
    lo, hi = model.input_limits
    substeps = po.substeps
    use_int = sf.c0 > 0
    functions = {"law": ExprFunction(inputs=(tuple(x), (E,)), outputs=(delta, a, b)),
                 **po.functions}
    if use_int:
        functions["out"] = ExprFunction(inputs=(tuple(x),), outputs=(output,))
    functions.update(extra_functions or {})
    fields = [*po.pred_fields,
              StateField("k_hat", 1, "adaptive gain k^ (3.22)"),
              StateField("u_last", 1, "last command, deviation units"),
              StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
              StateField("delta", 1, "sliding variable of the last step (3.18), for monitoring"),
              StateField("r", 1, "setpoint of the output, deviation units (NAME_set_setpoint)"),
              *([StateField("sigma", 1, "integral of the measured output error y - r, "
                            f"output unit x {model.time_unit}")] if use_int else []),
              *extra_fields,
              *([StateField("yf", len(po.meas_idx), "filtered measurements, deviation units"),
                 StateField("yf_ready", 1, "1 once the filter has its first measurement")]
                if tau_f else []),
              *po.obs_fields]
    measured_names = po.measured_names
    rlo, rhi = setpoint_window(an, output)
    resolved = {
        "scheme": scheme.value, "sample_time": ts, "sliding": {"c": list(c)}, "beta": beta,
        "gain": {"k0": k0, "gamma": gamma, "k_max": k_max, "leakage": leakage,
                 "dead_zone": dead_zone, "kappa": kappa},
        "bounds": {"f_max": f_max, "b_min": b_min,
                   **({"certified": certified} if certified else {})},
        "predictor": ({"delay": steps * ts, "samples": steps, "form": sf.predictor["form"]}
                      if use_pred else None),
        "integral": ({"gain": sf.lam_i, "c0": sf.c0, "anti_windup": "conditional"
                      if sf.anti_windup else "none"} if use_int else None),
        "observer": observer, "input_limits": [lo, hi], "a_guard": a_guard,
        "rk4_substeps": substeps, "title": model.title, "time_unit": model.time_unit,
        "measurement_filter": ({"time_constant": tau_f} if tau_f else None),
        "derived": rules, "assumption_warnings": warnings,
        **(extra_settings or {}),
    }
    return ControllerLaw(
        name=model.name, scheme=scheme.value, x=tuple(x), u=ss.u, functions=freeze(functions),
        constants=freeze({"TS": ts, "BETA": beta, "K0": k0, "GAMMA": gamma, "FMAX": f_max,
                          "BMIN": b_min, "ULO": float(lo), "UHI": float(hi),
                          "UOP": float(ss.operating_point[ss.input]), "AGUARD": a_guard,
                          "ASIGN": 1.0 if a_op > 0 else -1.0, "KMIN": K_MIN, "KMAX": k_max,
                          "LAMBDA_S": float(lambda_s), "LEAK": leakage, "DEADZONE": dead_zone,
                          "KAPPA": kappa, "C1": float(c[0]), "CI": sf.c0,
                          "YOP": float(ss.output_op), "RLO": rlo, "RHI": rhi,
                          "EHOLD": 0.0, "FILT_A": filt_a, **(extra_constants or {})}),
        int_constants=freeze({"NX": len(x), "NY": len(meas_idx), "NU": 1, "NBUF": po.nbuf,
                              "DELAY_STEPS": steps, "USE_PRED": int(use_pred),
                              "USE_OBS": int(observer is not None),
                              "REANCHOR": int(po.reanchor), "USE_INT": int(use_int),
                              "USE_OUT": int("out" in functions),
                              "USE_FILT": int(bool(tau_f)),
                              "ANTI_WINDUP": int(use_int and sf.anti_windup)}),
        arrays=freeze(po.arrays),
        state_fields=tuple(fields), measured=tuple(measured_names), states=tuple(ss.states),
        input=ss.input, operating_point=ss.operating_point, settings=freeze(resolved),
        model_hash="", notes=tuple(notes))


def _command_noise(model, noise: dict, grad_delta: list, b, output, x, at0, at_start,
                   gain: float, a_op: float, c0: float) -> str:
    """The note on the command's noise at the operating point: σ_u from the linear part of
    the law inside the boundary layer, u ≈ −(K δ + b + c_0 e)/a with K = k̂(0) + f_max/(β
    b_min), each measured value moved by its declared σ (the prediction ignored)."""
    ss = model.state_space
    grad_b = [float(sp.diff(b, xs).xreplace(at_start).xreplace(at0)) for xs in x]
    grad_h = [float(sp.diff(output, xs).xreplace(at0)) for xs in x]
    var = 0.0
    for i, s in enumerate(ss.states):
        du = (gain * grad_delta[i] + grad_b[i] + c0 * grad_h[i]) / a_op
        var += (du * noise.get(s, 0.0)) ** 2
    sigma_u = math.sqrt(var)
    lo, hi = model.input_limits
    share = sigma_u / (0.5 * (hi - lo))
    text = (f"with the declared sensor_noise the command moves by about σ_u = {sigma_u:.3g} "
            f"(linear estimate at the operating point), {100 * share:.3g} % of the half input "
            "range")
    if share > 0.1:
        text += ("; it will chatter: filter the measurements, measure fewer states (an "
                 "observer), or give a wider beta")
    return text


def _derived(given, value: float, rules: dict, path: str, rule: str) -> float:
    """A setting's value: as given, or ``value`` with its rule recorded."""
    if given is not None:
        return float(given)
    rules[path] = f"{rule} = {value:.4g}" if "=" not in rule.split("=", 1)[-1] else rule
    return float(value)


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
    reanchor: bool            # the re-anchored form (else the thesis's 3.20)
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


def predictor_observer(an: Analysis, settings, ts: float,
                       predictor: Mapping | None | object = AUTO) -> PredictorObserver:
    """Predictor and observer of a nonlinear scheme from its resolved settings.

    ``predictor`` is the resolved predictor ``{"delay", "form"}`` or None (none); left
    out, ``settings.predictor`` is read as written (a mapping or null: the thesis form,
    as ``smc_nfc`` uses it). ``functions`` holds ``pred`` (RK4 of the nominal model over
    one sample) and, with an observer, ``obs``.

    Two predictor forms share the ring buffer of the commands in flight:

    * ``thesis`` (3.20): x̂ = x + x* − x̃ with x* the delay-free model and x̃ = x*(t − θ̃)
      from the history of x*; both are integrated open loop, so on an open-loop-unstable
      process x* and x̃ diverge (the Smith-predictor limitation);
    * ``reanchored``: x̂(t + θ̃ | t) = the nominal model integrated from the measured (or
      observed) x(t) over the θ̃/T_s commands u(t − θ̃) … u(t − T_s) already sent, every
      sample anew: nothing is integrated open loop for longer than θ̃ (a finite-spectrum
      predictor in the sense of Manitius & Olbrot, IEEE TAC 24 (1979) 541-553, evaluated
      by simulation). Its cost is θ̃/T_s RK4 steps per sample instead of one.
    """
    model = an.model
    ss = model.state_space
    x = ss.x
    nominal = model.nominal_values()
    if predictor is AUTO:
        raw = settings.predictor          # docs/model-format.md §3: null = no predictor
        predictor = (None if raw is None else
                     {"delay": float(raw.get("delay", model.delay)),
                      "form": raw.get("form", "thesis")})
    pred = predictor
    use_pred = pred is not None
    reanchor = bool(use_pred and pred.get("form") == "reanchored")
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
    pred_fields: tuple = (
        StateField("xs", len(x), "x*: delay-free model prediction (3.20a), deviation units"),
        StateField("xt", len(x), "x~: model with the estimated delay (3.20b), deviation units"),
        StateField("ubuf", nbuf, "ring buffer of past commands u(t - k Ts), deviation units"),
        StateField("xhist", nbuf * len(x), "ring buffer of past x*, NX values per sample, "
                   "same head as ubuf: x~ = x*(t - theta~)"),
    )
    if reanchor:
        pred_fields = (StateField("ubuf", nbuf, "ring buffer of the commands in flight "
                                  "u(t - k Ts), deviation units (re-anchored predictor)"),)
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
    return PredictorObserver(use_pred=use_pred, reanchor=reanchor, steps=steps,
                             substeps=substeps, nbuf=nbuf,
                             functions=functions, pred_fields=pred_fields,
                             obs_fields=obs_fields, observer=observer, meas_idx=meas_idx,
                             measured_names=measured_names, arrays=arrays)
