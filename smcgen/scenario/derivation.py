"""The derivation report (``smcgen report``): the whole design of a model's controller,
for an engineer to review.

In: a :class:`~smcgen.ir.ProcessModel` with a controller section. Out: ``report.html``
(formulas as presentation MathML) or ``report.md`` (``$`` LaTeX math) and the scenario
plots beside it, written together (:class:`~smcgen.files.Staged`). Every number comes from
the run: the analysis (:func:`smcgen.pipeline.analyze`, shown as
:func:`smcgen.pipeline.analysis_json` shows it), the law (:func:`smcgen.pipeline.synthesize`,
its resolved ``settings``) and the scenarios (:func:`smcgen.scenario.run_scenario`, their
metrics and plots as ``smcgen simulate`` makes them). Each number in a table is labelled
with its path in that JSON (``bounds.f_max``, ``seom.epsilon``) so the page can be checked
against ``smcgen analyze --json``. See docs/report.md.
"""
from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import sympy as sp

from smcgen.errors import ModelError
from smcgen.files import Staged
from smcgen.ir import ProcessKind, thaw
from smcgen.pipeline import analysis_json, analyze, synthesize
from smcgen.scenario.document import Document, Math
from smcgen.scenario.run import run_scenario
from smcgen.sim.report import METRIC_KEYS, figure_files, figure_pngs
from smcgen.sim.units import setting_units

__all__ = ["derivation_report", "write_derivation_report", "flatten", "SECTIONS"]

#: Section anchors, in order; every report has all of them (a part that does not apply
#: says so).
SECTIONS = ("model", "lie", "relative-degree", "linearization", "normal-form", "zeros",
            "law", "observer", "scenarios", "notes")

_COMPLEX_KEYS = ("poles", "zeros", "eigenvalues", "desired_zeros", "worst_zeros")

#: Labels of the controller settings (dotted paths of ``law.settings``).
_SETTING_LABELS = {
    "sample_time": "sample time T_s",
    "sliding.c": "sliding-surface coefficients c (3.18)",
    "beta": "boundary-layer width β (3.23)",
    "gain.k0": "initial adaptive gain k̂(0) (3.22)",
    "gain.gamma": "adaptation rate γ̃ (3.22)",
    "gain.k_max": "gain projection bound k_max",
    "gain.leakage": "leakage of the adaptive gain",
    "gain.dead_zone": "dead zone of the adaptation",
    "gain.kappa": "reaching gain κ",
    "bounds.f_max": "f̂_max (3.16)",
    "bounds.b_min": "b̂_min (3.17)",
    "predictor.delay": "predictor delay (3.20)",
    "integral.gain": "integral-action rate λ_I",
    "seom.epsilon": "SEOM weights ε (4.4)-(4.10)",
    "seom.lambda_s": "blend rate λ_s",
    "nmp.epsilon": "auxiliary-output weights ε",
    "nmp.desired_zeros": "assigned zeros of h_e",
    "nmp.outer_gain": "outer integral gain k_I",
    "alpha": "reaching gain α (2.15), (2.27)",
    "delta": "relative model errors Δ (2.19), (2.31)",
}


def flatten(obj, prefix: str = "") -> dict:
    """``{dotted path: leaf}`` of a JSON-like object; lists of numbers (and of ``[re, im]``
    pairs under a complex key) are leaves, other lists are indexed from 1."""
    out: dict = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(obj, (list, tuple)):
        last = prefix.rsplit(".", 1)[-1]
        if all(isinstance(e, (int, float)) or e is None for e in obj):
            out[prefix] = list(obj)
        elif last in _COMPLEX_KEYS and all(isinstance(e, (list, tuple)) and len(e) == 2
                                          for e in obj):
            out[prefix] = [complex(*e) for e in obj]
        else:
            for i, e in enumerate(obj, start=1):
                out.update(flatten(e, f"{prefix}.{i}"))
        return out
    out[prefix] = obj
    return out


def _numeric(v) -> bool:
    if isinstance(v, list):
        return all(isinstance(e, (int, float, complex)) for e in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _kv(doc: Document, flat: dict, prefixes, labels=None, prefix_key: str = "",
        units=None) -> None:
    """A table of the numbers of ``flat`` whose path starts with one of ``prefixes``;
    with ``units`` ({path: unit}) a fourth column gives each number's unit (blank where
    none can be stated)."""
    labels = labels or {}
    rows, keys = [], []
    for k, v in flat.items():
        if any(k == p or k.startswith(p + ".") for p in prefixes) and _numeric(v):
            key = f"{prefix_key}{k}"
            rows.append([labels.get(k, k.replace(".", " ").replace("_", " ")), key, v]
                        + ([units.get(k, "")] if units is not None else []))
            keys.append(key)
    if rows:
        doc.table(["quantity", "JSON path", "value"] + (["unit"] if units is not None else []),
                  rows, keys)


def _indexed(base_ml: str, base_tex: str, name: str) -> tuple:
    """``base_name`` as (MathML, LaTeX), the name escaped in both."""
    return (f"<msub>{base_ml}<mi>{html.escape(name)}</mi></msub>",
            f"{base_tex}_{{{sp.latex(sp.Symbol(name))}}}")


def _lie_lhs(k: int, g: bool = False) -> tuple:
    sup = f"<mn>{k}</mn>"
    lf = f"<msubsup><mi>L</mi><mi>f</mi>{sup}</msubsup><mi>h</mi>"
    lg = "<msub><mi>L</mi><mi>g</mi></msub>" if g else ""
    return (f"<mrow>{lg}{lf}</mrow>", ("L_g " if g else "") + f"L_f^{{{k}}} h")


def _poly(coeffs, var: str = "s"):
    s = sp.Symbol(var)
    c = [sp.Float(float(a), 8) for a in np.trim_zeros(np.asarray(coeffs, float), "f")]
    return sum((a * s ** (len(c) - 1 - i) for i, a in enumerate(c)), sp.S.Zero)


def _description(model) -> str | None:
    """The model file's ``description`` (the model stage keeps no copy of it)."""
    import yaml
    try:
        data = yaml.safe_load(Path(model.source).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):   # the file changed since loading
        return None
    d = data.get("description") if isinstance(data, dict) else None
    return d if isinstance(d, str) else None


def _unit(model, name: str) -> str:
    return dict(model.units).get(name, "")


# --- sections ----------------------------------------------------------------------------

def _model_section(doc, model):
    doc.heading("Model", "model")
    desc = _description(model)
    doc.para(f"Model {model.name} from {model.source}; time in {model.time_unit}."
             + (f" {desc}" if desc else ""))
    if model.kind is ProcessKind.STATE_SPACE:
        ss = model.state_space
        op = ss.operating_point
        rows = [[s, _unit(model, s), op[s],
                 "—" if s not in model.region else list(model.region[s]),
                 "yes" if s in model.measured else "no"] for s in ss.states]
        doc.subheading("States (absolute operating point)")
        doc.table(["state", "unit", "operating point", "region", "measured"], rows,
                  [f"operating_point.{s}" for s in ss.states])
        doc.subheading("Input and output")
        lim = model.input_limits
        doc.table(["input", "unit", "operating point", "limits (deviation)"],
                  [[ss.input, _unit(model, ss.input), op[ss.input],
                    "none" if lim is None else list(lim)]],
                  [f"operating_point.{ss.input}"])
        doc.para("Output ", Math(("<mi>y</mi>", "y"), ss.h), f"; input delay θ = "
                 f"{model.delay:g} {model.time_unit}.")
        doc.subheading("Parameters")
        doc.table(["parameter", "nominal"], [[k, float(v)] for k, v in model.parameters.items()])
        if model.uncertain:
            doc.subheading("Uncertain parameters")
            doc.table(["parameter", "nominal", "low", "high"],
                      [[k, p.nominal, p.low, p.high] for k, p in model.uncertain.items()])
        if model.sensor_noise:
            doc.para("Sensor noise (standard deviation): " + ", ".join(
                f"{k} {v:g}" for k, v in model.sensor_noise.items()))
        doc.subheading("Dynamics in deviation variables (3.1): ẋ = f(x) + Δf + (g(x) + Δg) u")
        for s, f, g, df, dg in zip(ss.states, ss.f, ss.g, ss.df, ss.dg):
            doc.formula(Math(_indexed("<mi>f</mi>", "f", s), f))
            doc.formula(Math(_indexed("<mi>g</mi>", "g", s), g))
            if ss.uncertainty_given and (df != 0 or dg != 0):
                doc.formula(Math(_indexed("<mi>Δf</mi>", r"\Delta f", s), df))
                doc.formula(Math(_indexed("<mi>Δg</mi>", r"\Delta g", s), dg))
    else:
        rows = model.transfer
        for i, row in enumerate(rows, start=1):
            for j, t in enumerate(row, start=1):
                s = sp.Symbol("s")
                g = _poly(t.num) / _poly(t.den) * sp.exp(-sp.Float(t.theta, 8) * s)
                name = "G" if len(rows) == 1 else f"G_{i}{j}"
                doc.formula(Math((f"<mi>{name}</mi><mo>(</mo><mi>s</mi><mo>)</mo>",
                                  f"{name}(s)"), g))
        lim = model.input_limits
        doc.para(f"Input limits (deviation): {'none' if lim is None else list(lim)}.")


def _lie_section(doc, model, an):
    doc.heading("Lie derivatives", "lie")
    if model.kind is not ProcessKind.STATE_SPACE or not an.lie:
        doc.para("Not applicable: a transfer-function model has no state-space output map.")
        return
    from smcgen.analysis.graph import GraphExpr
    from smcgen.analysis.lie import lie_derivative
    ss = model.state_space
    nominal = model.nominal_values()
    g = [sp.sympify(e).xreplace(nominal) for e in ss.g]
    doc.para("At nominal parameters, k = 0 … ρ (3.3)-(3.8):")
    for k, lf in enumerate(an.lie):
        if isinstance(lf, GraphExpr):
            # past SYMPY_CHAIN_NODES the chain is a graph of thousands of operations
            doc.para(f"L_f^{k} h and the later derivatives are kept as expression graphs "
                     f"(decision 92): {lf}.")
            break
        doc.formula(Math(_lie_lhs(k), lf))
        if k < len(an.lie) - 1:
            doc.formula(Math(_lie_lhs(k, g=True), lie_derivative(lf, g, ss.x)))


def _rd_section(doc, model, an, flat):
    doc.heading("Relative degree and matching", "relative-degree")
    if model.kind is not ProcessKind.STATE_SPACE:
        doc.para("Not applicable: transfer-function model.")
        return
    _kv(doc, flat, ["relative_degree", "uncertainty_relative_degrees"],
        {"relative_degree": "relative degree ρ (3.3)",
         "uncertainty_relative_degrees.kappa": "κ (of Δf)",
         "uncertainty_relative_degrees.w": "w (of Δg)"})
    if not model.state_space.uncertainty_given:
        doc.para("Matching: no uncertainty given.")
    else:
        doc.para(f"Matching: {an.matching}. "
                 + ("κ ≥ ρ and w ≥ ρ: the uncertainty enters no earlier than the input, so "
                    "f̂_max and b̂_min (3.16)-(3.17) bound it."
                    if an.matching == "generalized" else
                    "The uncertainty reaches the output before the input does: the sliding "
                    "law does not reject it, only the integral action removes its offset."))
    if not abs(an.lg_at_op or 0) > 0:
        doc.para("L_g L_f^{ρ-1} h vanishes at the operating point.")


def _lin_section(doc, model, an, flat):
    doc.heading("Linearization and zeros", "linearization")
    if model.kind is ProcessKind.STATE_SPACE:
        lin = an.linearization
        for name, mat in (("A", lin.A), ("B", np.reshape(lin.B, (-1, 1))),
                          ("C", np.reshape(lin.C, (1, -1)))):
            m = sp.Matrix([[sp.Float(float(v), 8) for v in row] for row in np.atleast_2d(mat)])
            doc.formula(Math((f"<mi>{name}</mi>", name), m))
        doc.formula(Math(("<mover><mi>P</mi><mo>~</mo></mover><mo>(</mo><mi>s</mi><mo>)</mo>",
                          r"\tilde P(s)"), _poly(lin.zero_polynomial)))
        _kv(doc, flat, ["linearization.poles", "linearization.zeros", "zero_polynomial",
                        "minimum_phase"],
            {"zero_polynomial": "P̃(s) coefficients, highest power first (4.8)"})
    else:
        _kv(doc, flat, ["transfer_function", "transfer_matrix", "design_model",
                        "minimum_phase"])


def _nf_section(doc, model, an, flat):
    doc.heading("Normal form, zero dynamics and minimum phase", "normal-form")
    if model.kind is ProcessKind.STATE_SPACE:
        nf = an.normal_form
        if nf is None:
            doc.para("Normal form not computed (see the notes).")
        else:
            doc.para(f"Coordinates (3.5): η from {nf.eta_source}.")
            for i, e in enumerate(nf.xi, start=1):
                doc.formula(Math((f"<msub><mi>ξ</mi><mn>{i}</mn></msub>", f"\\xi_{{{i}}}"), e))
            for i, e in enumerate(nf.eta, start=1):
                doc.formula(Math((f"<msub><mi>η</mi><mn>{i}</mn></msub>", f"\\eta_{{{i}}}"), e))
            for s, q in zip(nf.eta_symbols, nf.zero_dynamics or ()):
                ml = sp.mathml(s, printer="presentation")
                doc.formula(Math((f'<mover accent="true">{ml}<mo>&#x2D9;</mo></mover>',
                                  f"\\dot{{{sp.latex(s)}}}"), q))
            _kv(doc, flat, ["zero_dynamics.eigenvalues", "zero_dynamics.stable"],
                {"zero_dynamics.eigenvalues": "zero-dynamics eigenvalues"})
    verdict = ("MINIMUM PHASE: the zero dynamics are stable, so input-output linearization "
               "is internally stable." if an.minimum_phase else
               "NON-MINIMUM PHASE: inverting this output would destabilize the internal "
               "dynamics (ch. 4: seom_smc or nmp_smc).")
    doc.para(f"Verdict: {verdict} Recommended scheme: {an.recommended_scheme}.")


def _zeros_section(doc, model, an, aj, flat, settings):
    doc.heading("Zero polynomials and the non-minimum-phase design", "zeros")
    scheme = settings.get("scheme")
    if an.psi is None and "seom" not in aj and "nmp" not in settings:
        doc.para("Not applicable: the output is minimum phase (or the model has one state or "
                 "a transfer function), so no statically equivalent output is designed.")
        return
    if an.psi is not None:
        doc.para("Ψ_j = f_j g_n − f_n g_j (4.5) and their zero polynomials Q̃_j(s) (4.9):")
        for j, (psi, q) in enumerate(zip(an.psi.functions, an.psi.zero_polynomials), start=1):
            doc.formula(Math((f"<msub><mi>Ψ</mi><mn>{j}</mn></msub>", f"\\Psi_{{{j}}}"), psi))
            doc.formula(Math((f"<msub><mover><mi>Q</mi><mo>~</mo></mover><mn>{j}</mn></msub>"
                              "<mo>(</mo><mi>s</mi><mo>)</mo>", f"\\tilde Q_{{{j}}}(s)"),
                             _poly(q)))
    if "seom" in aj:
        doc.subheading("Statically equivalent output (4.4)-(4.11)")
        _kv(doc, flat, ["seom"], {"seom.psi_zero_polynomials.1": "Q̃_1 coefficients (4.9)",
                                  "seom.psi_zero_polynomials.2": "Q̃_2 coefficients (4.9)",
                                  "seom.psi_zero_polynomials.3": "Q̃_3 coefficients (4.9)",
                                  "seom.epsilon": "ε (4.10)", "seom.lambda_s": "λ_s",
                                  "seom.Lg_h": "L_g h(0)", "seom.Lg_he": "L_g h_e(0)",
                                  "seom.singular_time": "singular time t*"})
    if "nmp" in settings:
        doc.subheading(f"Non-minimum-phase design ({scheme}): auxiliary output and outer loop")
        _kv(doc, flatten({"nmp": settings["nmp"]}), ["nmp"], _SETTING_LABELS,
            prefix_key="controller.settings.")
        for key in ("zeros_rule",):
            if key in settings["nmp"]:
                doc.para(str(settings["nmp"][key]))


def _bounds_text(model, an, settings) -> list:
    b = settings.get("bounds")
    if not isinstance(b, dict):
        return []
    given = model.controller.get("bounds") if model.controller else None
    cert = b.get("certified") or {}
    over = an.b_min.over if an.b_min is not None else "operating point"
    out, sampled = [], False
    for q, eq, what in (("f_max", "(3.16)", "sup |Δb − Δa b/a|"),
                        ("b_min", "(3.17)", "1 − sup |Δa/a|")):
        if q not in b:
            continue
        asked = given.get(q, "auto") if isinstance(given, dict) else (given or "auto")
        if q in cert:
            c = cert[q]
            out.append(f"{q} {eq} = {b[q]:.8g}: guaranteed ({what}) by interval arithmetic "
                       f"with branch and bound over the uncertain box × the {over}; sampled "
                       f"value {c['sampled']:.8g}, gap {c['gap']:.4g}, {c['boxes']} boxes, "
                       + ("gap closed." if c["complete"] else
                          "box budget ran out: still guaranteed, only looser."))
        elif asked in ("auto", None, "certified"):
            sampled = True
            out.append(f"{q} {eq} = {b[q]:.8g}: {what} sampled over the uncertain box × "
                       f"the {over}.")
        else:
            out.append(f"{q} {eq} = {b[q]:.8g}: given in the model file.")
    if sampled:
        out.append("The sliding condition (3.16)-(3.17) is checked over the uncertain box by "
                   "sampling and a local search, which can only under-estimate a supremum; "
                   "`bounds: certified` bounds it by interval arithmetic instead.")
    return out


def _setting_units(model, settings) -> dict:
    """{settings path: unit} from the model's ``time_unit`` and ``units`` (output, input)."""
    ss = model.state_space
    output, inp = (str(ss.h), ss.input) if ss is not None else ("y", "u")
    return setting_units(settings, time_unit=model.time_unit,
                         output_unit=model.units.get(output), input_unit=model.units.get(inp))


def _law_section(doc, model, an, law, settings):
    doc.heading("Synthesized law", "law")
    doc.para(f"Scheme {law.scheme}; every value below is the resolved setting of the law "
             "(smcgen analyze --json: controller.settings).")
    flat = flatten({k: v for k, v in settings.items()
                    if k not in ("scheme", "title", "time_unit", "derived", "nmp",
                                 "assumption_warnings", "seom")})
    _kv(doc, flat, list(dict.fromkeys(k.split(".")[0] for k in flat)), _SETTING_LABELS,
        prefix_key="controller.settings.", units=_setting_units(model, settings))
    doc.items(_bounds_text(model, an, settings))
    derived = settings.get("derived") or {}
    if derived:
        doc.subheading("Derived from the model's scales (docs/tuning.md)")
        doc.items(f"{k}: {v}" for k, v in derived.items())
    warn = settings.get("assumption_warnings") or []
    if warn:
        doc.subheading("Assumptions that do not hold")
        doc.items(warn)


def _observer_section(doc, aj):
    doc.heading("Observer", "observer")
    if "observer" not in aj:
        doc.para("None: the controller uses the measured states.")
        return
    ob = aj["observer"]
    doc.para(f"Sliding observer (4.56), measured {ob['measured']}.")
    _kv(doc, flatten({"observer": ob}), ["observer"])


def _scenario_section(doc, model, results, files):
    doc.heading("Scenarios", "scenarios")
    if not results:
        doc.para("No scenario run." if model.scenarios else "The model has no scenarios.")
        return
    rows = []
    for name, (_, met, _) in results.items():
        rows.append([name, model.scenarios[name].get("figure") or "",
                     *("—" if met[k] is None else f"{met[k]:.4g}" for k in METRIC_KEYS),
                     met["status_flags"], "yes" if met.get("settled") else "no",
                     met.get("verdict", "")])
    doc.table(["scenario", "figure", *METRIC_KEYS, "status_flags", "settled", "verdict"],
              rows)
    doc.para("Metrics as smcgen simulate computes them (docs/json-outputs.md): u in "
             "deviation units; status_flags as the generated controller reports them; "
             "settled judges the whole process (the output in its 2 % band to the end, every "
             "state inside its region), and the verdict says why.")
    for fname, names in files.items():
        fig = model.scenarios[names[0]].get("figure")
        doc.image(fname, (f"Thesis Fig. {fig}: " if fig else "") + ", ".join(names))
    warnings = [w for _, _, s in results.values() for w in s.get("warnings", [])]
    doc.items(dict.fromkeys(warnings))


def derivation_report(model, fmt: str = "html", build_dir="build", scenarios=None):
    """The report and its plots, in memory: ``(text, {png name: bytes})``.

    ``scenarios``: the scenario names to run (None: all; ``()``: none).
    """
    if fmt not in ("html", "md"):
        raise ValueError(f"format must be 'html' or 'md', not {fmt!r}")
    if model.controller is None:
        raise ModelError("the model has no controller section; the derivation report shows "
                         "a controller's design (docs/model-format.md §3)", None, model.source)
    an = analyze(model)
    law = synthesize(an)
    aj = analysis_json(an)
    settings = thaw(law.settings)
    flat = flatten({k: v for k, v in aj.items() if k not in ("controller", "notes")})
    names = list(model.scenarios) if scenarios is None else list(scenarios)
    results = {n: run_scenario(model, n, build_dir) for n in names}
    pngs: dict = {}
    files: dict = {}
    if results:
        ss = model.state_space
        files = figure_files(results, model.scenarios)
        pngs = figure_pngs(results, model.scenarios, title=model.title,
                           time_unit=model.time_unit,
                           output=str(ss.h) if ss is not None else "y",
                           input_name=ss.input if ss is not None else "u",
                           input_op=ss.operating_point[ss.input] if ss is not None else 0.0,
                           states=list(ss.states) if ss is not None else None,
                           units=dict(model.units))
    doc = Document(f"Derivation report: {model.title}")
    _model_section(doc, model)
    _lie_section(doc, model, an)
    _rd_section(doc, model, an, flat)
    _lin_section(doc, model, an, flat)
    _nf_section(doc, model, an, flat)
    _zeros_section(doc, model, an, aj, flat, settings)
    _law_section(doc, model, an, law, settings)
    _observer_section(doc, aj)
    _scenario_section(doc, model, results, files)
    doc.heading("Notes", "notes")
    doc.items(list(aj["notes"]) + list(law.notes))
    return (doc.html() if fmt == "html" else doc.markdown()), pngs


def write_derivation_report(model, out_dir, fmt: str = "html", scenarios=None) -> list:
    """Write ``report.html`` or ``report.md`` and its plots into ``out_dir`` (created if
    missing), all renamed into place together; the scenarios build in ``out_dir/build``.
    Returns the paths written."""
    out = Path(out_dir)
    text, pngs = derivation_report(model, fmt, out / "build", scenarios)
    st = Staged()
    st.add(out / f"report.{fmt}", text)
    for name, data in pngs.items():
        st.add(out / name, data)
    return st.commit()
