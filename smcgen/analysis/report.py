"""Render an :class:`~smcgen.ir.Analysis` for people (text) and programs (JSON,
docs/model-format.md §6).

In: an Analysis and, optionally, the controller's :class:`~smcgen.ir.ControllerDesign`
(the synthesis stage's; :func:`smcgen.pipeline.analysis_json` passes it, so that the
``seom`` and ``observer`` parts of the report are there). Out: a JSON-ready dict
(numbers as numbers, polynomials as coefficient lists highest power first, complex
values as [re, im]) or a plain-text report that says what the process is and what it
means for the choice of scheme.
"""
from __future__ import annotations

import math

import numpy as np

from smcgen.analysis.setpoints import sweep_json
from smcgen.ir import Analysis, ControllerDesign, ProcessKind, thaw
from smcgen.symbolic import readable

__all__ = ["analysis_json", "analysis_text"]


def _c(z) -> list:
    z = complex(z)
    return [float(z.real), float(z.imag)]


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _tf_json(t) -> dict:
    out = {"form": t.form, "num": list(t.num), "den": list(t.den), "theta": t.theta,
           "gain": t.gain, "poles": [_c(p) for p in t.poles], "zeros": [_c(z) for z in t.zeros],
           "minimum_phase": t.minimum_phase,
           "parameters": {k: float(v) for k, v in t.parameters.items()}}
    if t.equivalent is not None:
        out["equivalent_sopdt"] = {k: float(v) for k, v in t.equivalent.items()}
    return out


def analysis_json(an: Analysis, design: ControllerDesign | None = None) -> dict:
    """The object printed by ``smcgen analyze --json`` (docs/model-format.md §6); the
    ``seom`` and ``observer`` keys come from ``design``, its notes follow the analysis's."""
    m = an.model
    design = design if design is not None else ControllerDesign()
    out: dict = {"name": m.name, "title": m.title, "process": m.kind.value,
                 "time_unit": m.time_unit}
    if m.kind is ProcessKind.STATE_SPACE:
        ss = m.state_space
        lin = an.linearization
        out.update({
            "states": list(ss.states),
            "input": ss.input,
            "operating_point": {k: float(v) for k, v in ss.operating_point.items()},
            "equilibrium_residuals": {s: float(r) for s, r in zip(ss.states, ss.residual)},
            "steady_state": None if an.steady_state is None else dict(an.steady_state),
            "relative_degree": an.relative_degree,
            "relative_degree_at_operating_point": abs(an.lg_at_op) > 0,
            "uncertainty_relative_degrees": {"kappa": an.kappa, "w": an.w},
            "matching": an.matching,
            "linearization": {"A": lin.A.tolist(), "B": lin.B.tolist(), "C": lin.C.tolist(),
                              "poles": [_c(p) for p in lin.poles],
                              "zeros": [_c(z) for z in lin.zeros]},
            "zero_polynomial": [float(c) for c in np.trim_zeros(np.array(lin.zero_polynomial),
                                                                   "f")],
            "minimum_phase": an.minimum_phase,
            **({"setpoint_range": sweep_json(an.setpoints)} if an.setpoints is not None
               else {}),
            "delay": m.delay,
            "input_limits": None if m.input_limits is None else list(m.input_limits),
            "measured": list(m.measured),
        })
        nf = an.normal_form
        if nf is not None:
            out["normal_form"] = {"xi": [str(e) for e in nf.xi], "eta": [str(e) for e in nf.eta],
                                  "eta_source": nf.eta_source}
            zd = {"eigenvalues": [_c(e) for e in nf.zd_eigenvalues],
                  "stable": bool(all(np.real(e) < 0 for e in nf.zd_eigenvalues))}
            if nf.zero_dynamics is not None:
                zd["equations"] = [f"d{s}/dt = {q}" for s, q in zip(nf.eta_symbols,
                                                                     nf.zero_dynamics)]
            out["zero_dynamics"] = zd
        if an.b_min is not None:
            out["bounds"] = {"b_min": _num(an.b_min.value), "over": an.b_min.over}
            cb = an.b_min.certified
            if cb is not None:       # bounds: certified only: other models' JSON unchanged
                out["bounds"]["certified"] = {"b_min": _num(cb.value), "gap": _num(cb.gap),
                                              "boxes": cb.boxes, "complete": cb.complete}
        se = design.seom
        if se is not None:
            out["seom"] = {
                "psi_zero_polynomials": [[float(c) for c in q] for q in se.psi.zero_polynomials],
                "epsilon": None if se.epsilon is None else list(se.epsilon),
                "desired_zeros": (None if se.desired_zeros is None
                                  else [_c(z) for z in se.desired_zeros]),
                "lambda_s": se.lambda_s,
                "Lg_h": se.lgh, "Lg_he": se.lghe,
                "singular_time": _num(se.singular_time),
                "margin_lost_time": _num(se.margin_lost_time),
                "b_min_hat": se.b_min_hat,
                "redesign": None if se.redesign is None else {
                    "passed": se.redesign.passed, "iterations": se.redesign.iterations,
                    "zeros": [_c(z) for z in se.redesign.zeros],
                    "epsilon": list(se.redesign.epsilon),
                    "worst_sample": se.redesign.worst_sample,
                    "worst_zeros": [_c(z) for z in se.redesign.worst_zeros],
                    "samples": se.redesign.samples},
                "b_min_hat_lost_time": _num(se.b_min_hat_lost_time),
            }
        if design.observer is not None:
            ob = design.observer
            out["observer"] = {"measured": ob.measured, "poles": [_c(p) for p in ob.poles],
                               "gains": dict(ob.gains)}
    elif m.kind is ProcessKind.TRANSFER_FUNCTION:
        out["transfer_function"] = _tf_json(an.tf)
        out["minimum_phase"] = an.minimum_phase
    else:
        ma = an.matrix
        out["transfer_matrix"] = {
            "elements": [[_tf_json(e) for e in row] for row in ma.elements],
            "gains": ma.gains.tolist(), "rga": ma.rga.tolist(),
            "pairing": [int(p) + 1 for p in ma.pairing],
            "decouplers": ma.decouplers.tolist(),
        }
    if an.design_model is not None:
        out["design_model"] = _tf_json(an.design_model)
    out["recommended_scheme"] = an.recommended_scheme
    if an.controller is not None:
        ctrl = thaw(an.controller)
        out["controller"] = {"scheme": ctrl.pop("scheme"), "settings": ctrl}
    out["notes"] = list(an.notes) + list(design.notes)
    return out


def _fmt_c(z) -> str:
    z = complex(z)
    if abs(z.imag) < 1e-12 * max(1.0, abs(z.real)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{'+' if z.imag >= 0 else '-'}{abs(z.imag):.6g}i"


def _poly(coeffs) -> str:
    c = list(np.trim_zeros(np.array(coeffs, float), "f"))
    n = len(c) - 1
    terms = []
    for i, a in enumerate(c):
        p = n - i
        if a == 0:
            continue
        s = "s" if p == 1 else (f"s^{p}" if p > 1 else "")
        terms.append(f"{a:+.6g}{'·' + s if s else ''}")
    return " ".join(terms).lstrip("+") or "0"


def _shown(e) -> str:
    """An expression for the text report: a graph member's summary, else SymPy's string
    with the long rationals of the deviation offsets (denominators over 10⁶) as 8-digit
    floats (:func:`smcgen.symbolic.readable`); the model's own fractions stay exact."""
    from smcgen.analysis.graph import GraphExpr
    return str(e) if isinstance(e, GraphExpr) else str(readable(e, max_q=10**6))


def _stability_verdict(an) -> list:
    """The open-loop stability part of the verdict: which predictor, and why."""
    poles = [complex(p) for p in an.linearization.poles]
    unstable = [p for p in poles if p.real > 0]
    delay = an.model.delay
    unit = an.model.time_unit
    if not unstable:
        return [("Open loop: stable" + (f"; the input delay θ = {delay:g} {unit} is compensated "
                 "by the thesis predictor (3.20)" if delay > 0 else "") + ".")]
    p = max(q.real for q in unstable)
    line = (f"Open loop: UNSTABLE (pole {p:+.4g} 1/{unit}). The thesis predictor (3.20) "
            "integrates the model open loop and diverges on such a process (the Smith-"
            "predictor limitation)")
    if delay > 0:
        line += (f"; the predictor is the re-anchored one (predictor.form: auto): the model "
                 f"integrated from the measured state over the commands in flight. p θ = "
                 f"{p * delay:.3g}")
        line += (" < 1: the delay leaves room for the loop to act faster than the pole."
                 if p * delay < 1 else " >= 1: the delay is too long for any feedback to "
                 "act faster than the unstable pole; expect poor robustness.")
    else:
        line += "; without input delay no predictor is needed."
    return [line]


def analysis_text(an: Analysis, design: ControllerDesign | None = None) -> str:
    """A readable report: what the process is and what that means for the scheme, with the
    controller's ``design`` (SEOM, observer) when given."""
    m = an.model
    design = design if design is not None else ControllerDesign()
    L = [f"{m.title}  ({m.name}, {m.source})", ""]
    if m.kind is ProcessKind.STATE_SPACE:
        ss = m.state_space
        lin = an.linearization
        op = ", ".join(f"{k} = {v:g}" for k, v in ss.operating_point.items())
        L.append(f"Process: nonlinear, {len(ss.states)} states ({', '.join(ss.states)}), "
                 f"input {ss.input}, time in {m.time_unit}")
        L.append(f"  operating point: {op}")
        if an.steady_state:
            st = ", ".join(f"{k} = {v:.6g}" for k, v in an.steady_state.items())
            L.append(f"  refined steady state at the operating input: {st}")
        L.append(f"  input delay θ = {m.delay:g} {m.time_unit}; measured: {', '.join(m.measured)}")
        if an.setpoints is not None:
            L.append(f"  {an.setpoints.summary()}")
        L.append("")
        L.append(f"Relative degree ρ = {an.relative_degree} (3.3)"
                 + ("" if abs(an.lg_at_op) > 0 else "  — but L_g L_f^{ρ-1} h = 0 at the "
                    "operating point"))
        k = "-" if an.kappa is None else an.kappa
        w = "-" if an.w is None else an.w
        if not ss.uncertainty_given:
            L.append("Uncertainty: none given (add 'uncertainty:' for Δf, Δg)")
        else:
            L.append(f"Uncertainty: κ = {k}, w = {w}; matching: {an.matching}"
                     + (" (κ ≥ ρ and w ≥ ρ: the uncertainty enters no earlier than the input)"
                        if an.matching == "generalized" else
                        " (the uncertainty reaches the output before the input does)"))
        L.append("")
        L.append("Linearization at the operating point (deviation model):")
        L.append(f"  poles: {', '.join(_fmt_c(p) for p in lin.poles)}")
        L.append(f"  zeros: {', '.join(_fmt_c(z) for z in lin.zeros) or 'none'}")
        L.append(f"  zero polynomial P̃(s) = {_poly(lin.zero_polynomial)}  (4.8)")
        nf = an.normal_form
        if nf is not None:
            L.append("")
            # long exact rationals (the deviation offsets) as 8-digit floats, for people;
            # the JSON keeps the exact forms
            L.append(f"Normal form: ξ = ({', '.join(_shown(e) for e in nf.xi)}), "
                     f"η = ({', '.join(_shown(e) for e in nf.eta)}) [{nf.eta_source}]")
            if nf.zero_dynamics is not None:
                for s, q in zip(nf.eta_symbols, nf.zero_dynamics):
                    L.append(f"  zero dynamics: d{s}/dt = {_shown(q)}")
            if len(nf.zd_eigenvalues):
                stable = all(np.real(e) < 0 for e in nf.zd_eigenvalues)
                L.append(f"  zero-dynamics eigenvalues: "
                         f"{', '.join(_fmt_c(e) for e in nf.zd_eigenvalues)} -> "
                         f"{'stable' if stable else 'NOT stable'}")
        if an.b_min is not None:
            L.append(f"  b_min = 1 - sup|Δa/a| = {an.b_min.value:.4g} over the {an.b_min.over} "
                     "(3.17)")
            if an.b_min.certified is not None:
                L.append(f"    guaranteed: {an.b_min.certified.summary('b_min')}")
        L.append("")
        bm = an.b_min
        if an.minimum_phase and bm is not None and not bm.value > 0:
            why = (f"the input gain a(x) = L_g L_f^(ρ-1) h changes sign over the {bm.over} "
                   f"({bm.sign_change}), and the sliding law (3.23) divides by it: narrow "
                   "`region` to where a(x) keeps its sign" if bm.sign_change else
                   f"b_min = 1 - sup|Δa/a| = {bm.value:.4g} <= 0 over the {bm.over} (3.17): "
                   "the uncertainty of the input gain is too large; narrow the `uncertain` "
                   "ranges or `region`")
            L.append("Verdict: MINIMUM PHASE, but adaptive_smc does NOT apply over this "
                     f"model's box as it stands: {why}.")
        elif an.minimum_phase:
            L.append("Verdict: MINIMUM PHASE. The zero dynamics are stable, so input-output "
                     "linearization is internally stable: the ch. 3 scheme adaptive_smc "
                     "(predictor + adaptive sliding mode) applies.")
        else:
            L.append("Verdict: NON-MINIMUM PHASE (zeros in the right half-plane). Inverting "
                     "this output would destabilize the internal dynamics: use nmp_smc, "
                     "which keeps the sliding loop on a minimum-phase auxiliary output y_e "
                     "for all time and removes the offset of y with an outer integral loop "
                     "(the thesis's seom_smc blends y_e into y and breaks at its singular "
                     "time, ch. 4).")
        L += _stability_verdict(an)
        se = design.seom
        if se is not None:
            L.append("")
            L.append("Statically equivalent output (4.4)-(4.11):")
            for j, q in enumerate(se.psi.zero_polynomials, start=1):
                L.append(f"  Q̃{j}(s) = {_poly(q)}")
            if se.epsilon is not None:
                L.append(f"  desired zeros {', '.join(_fmt_c(z) for z in se.desired_zeros)} -> "
                         f"ε = ({', '.join(f'{e:.5g}' for e in se.epsilon)})")
                L.append(f"  L_g h(0) = {se.lgh:.4g}, L_g h_e(0) = {se.lghe:.4g}; "
                         f"λ_s = {se.lambda_s:g}")
            if se.redesign is not None:
                r = se.redesign
                L.append(f"  ε-redesign (Fig. 4.2) over {r.samples} Monte-Carlo samples: "
                         + (f"minimum phase after {r.iterations} shift(s)" if r.passed else
                            f"NOT minimum phase after {r.iterations} shifts")
                         + f"; worst sample {r.worst_sample}, zeros "
                         + ", ".join(_fmt_c(z) for z in r.worst_zeros))
            if se.singular_time is not None:
                L.append(f"  WARNING: L_g h_s(0, t) vanishes at the singular time "
                         f"t* = {se.singular_time:.4g} {m.time_unit}")
            if se.margin_lost_time is not None:
                L.append(f"  b_min(t) = 1 - sup|Δa/a| of y_s reaches 0 at "
                         f"t = {se.margin_lost_time:.4g} {m.time_unit}: keep scenario horizons "
                         "below it")
            if se.b_min_hat_lost_time is not None:
                L.append(f"  b_min(t) falls below the controller's b̂_min = {se.b_min_hat:g} at "
                         f"t = {se.b_min_hat_lost_time:.4g} {m.time_unit}")
        if design.observer is not None:
            ob = design.observer
            L.append("")
            L.append(f"Sliding observer (measured {ob.measured}, poles "
                     f"{', '.join(_fmt_c(p) for p in ob.poles)}): gains "
                     + ", ".join(f"{k} {v:.5g}" for k, v in ob.gains.items()))
    elif m.kind is ProcessKind.TRANSFER_FUNCTION:
        t = an.tf
        L.append(f"Process: transfer function ({t.form}), gain {t.gain:.6g}, delay "
                 f"{t.theta:g} {m.time_unit}")
        L.append(f"  poles: {', '.join(_fmt_c(p) for p in t.poles) or 'none'}")
        L.append(f"  zeros: {', '.join(_fmt_c(z) for z in t.zeros) or 'none'}")
        L.append("  parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in t.parameters.items()))
        if t.equivalent is not None:
            e = t.equivalent
            L.append(f"  non-minimum-phase zero replaced by an equivalent delay (2.21)-(2.22): "
                     f"{e['b1']:g} e^(-{e['theta']:.5g}s)/(s² + {e['a2']:g}s + {e['a1']:g})")
    else:
        ma = an.matrix
        n = len(ma.gains)
        L.append(f"Process: {n}x{n} transfer matrix")
        L.append(f"  static gains K = {np.round(ma.gains, 6).tolist()}")
        L.append(f"  RGA Λ = K∘(K⁻¹)ᵀ = {np.round(ma.rga, 4).tolist()}")
        L.append("  suggested pairing: " + ", ".join(f"y{i + 1}-u{p + 1}"
                                                      for i, p in enumerate(ma.pairing)))
        L.append(f"  static decouplers D_ij = -K_ij/K_ii: {np.round(ma.decouplers, 4).tolist()}")
    if an.design_model is not None:
        t = an.design_model
        L.append("")
        L.append(f"Design model for the ch. 2 schemes ({t.form}): "
                 + ", ".join(f"{k} = {v:.6g}" for k, v in t.parameters.items()))
        if t.equivalent is not None:
            e = t.equivalent
            L.append(f"  non-minimum-phase zero replaced by an equivalent delay (2.21)-(2.22): "
                     f"{e['b1']:g} e^(-{e['theta']:.5g}s)/(s² + {e['a2']:g}s + {e['a1']:g})")
    if an.controller is not None:
        L.append("")
        c = thaw(an.controller)
        L.append(f"Controller: {c.get('scheme')}")
        sl = c.get("sliding") or {}
        if "Q" in sl:
            L.append(f"  optimal sliding surface from Q: c = ({sl['c'][0]:.4g}, {sl['c'][1]:.4g})"
                     " (2.14)")
    L.append(f"Recommended scheme: {an.recommended_scheme}")
    for note in an.notes + design.notes:
        L.append(f"Note: {note}")
    return "\n".join(L) + "\n"
