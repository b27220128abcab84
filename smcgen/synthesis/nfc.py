"""Synthesis of ``smc_nfc``: sliding mode control blended with a neural fuzzy controller
(thesis ch. 5, §5.3).

In: an :class:`~smcgen.ir.Analysis` of a minimum-phase state-space process and the
resolved controller settings. Out: a :class:`~smcgen.ir.ControllerLaw` whose numeric
parts (δ, a, b, the bounds) are CasADi functions and whose networks (their sizes,
initial parameters and learning rates) are constants for the C template
``nfc_smc.c.tmpl`` and the Python reference :class:`~smcgen.runtime.nfc_reference.NfcReference`.

At the estimated state x̂ (observer and/or predictor as in chapter 3):

    δ = Σ_{i=1}^{ρ-1} c_i ξ_i + ξ_ρ,  ξ_i = L_f^{i-1} h                   (5.17)
    ũ = (−Σ_{i=1}^{ρ-1} c_i ξ_{i+1} − b)/a                                (5.20)
    Δu = −(B + A + γ) sign(δ)/a                                           (5.21)

with the bounds computed from the model's uncertainty, B(x) = max |Δb(x)| and
A(x) = max |Δa(x)| · ū over the corners of the uncertain box (exact for the affine
uncertainty of the thesis; (5.15)-(5.16) with |u| ≤ ū = the larger input limit,
(5.14)). The NFC (5.22)-(5.29) maps (−δ, −δ̇) (docs/method.md, Conventions and thesis
errata: Table 5.1 maps positive inputs to a positive output) through
M = (1 − e^{−αs})/(1 + e^{−αs}), n Gaussian terms per input and n² product rules to
u* = Σ μ_p w_p / Σ μ_p, u_NFC = K3 u*; it learns by gradient descent with momentum on
E = δ²/2 (5.30)-(5.35), with ∂δ/∂u* from the MNN estimator (5.36)-(5.48), a q-delay
2q-m2-1 network trained online on δ. The blend
(5.49)-(5.50): d_s = min(|δ|/ψ, 1), u = (1 − d_s) u_NFC + d_s Δu + ũ. ``nfc.mode``
``smc_only`` (u = ũ + Δu) and ``nfc_only`` (u = u_NFC) give the comparisons of Fig 5.5.

Discrete-time conventions (docs/decisions.md 51): δ̇ is the backward difference of δ
over one sample (0 at the first); at sample k the MNN is first trained on δ(k) against
its prediction δ̃ made at k−1, then the NFC learns from δ(k) through the activations of
the pass that produced u_NFC(k−1) (causal credit), then both networks run forward.
"""
from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np
import sympy as sp

from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ExprFunction, StateField, freeze
from smcgen.schemes import SchemeName
from smcgen.settings import NfcSettings
from smcgen.synthesis.adaptive import (
    A_GUARD_FRACTION,
    predictor_observer,
    resolve_settings,
    setpoint_window,
    sliding_coefficients,
)
from smcgen.synthesis.defaults import (
    output_span,
    surface_coefficients,
    surface_rate,
    time_scales,
)

__all__ = ["synthesize_nfc", "table_5_1_weights", "MODES"]

MODES = {"blend": 0, "nfc_only": 1, "smc_only": 2}


def table_5_1_weights(n: int) -> np.ndarray:
    """Initial rule weights of Table 5.1 generalised to n terms per input.

    The printed 7-term table depends only on s = j + l (1-based term indices of M1 and
    M2): w = 0 on the anti-diagonal s = n + 1, rising by 1/3 every two steps of s to ±1
    in the corners, antisymmetric. Rule p = (j − 1) n + l (5.26).

    Examples
    --------
    >>> w = table_5_1_weights(7).reshape(7, 7)
    >>> [round(3 * v) for v in w[0]]          # M1 = NB, M2 = NB..PB (w1..w7)
    [-3, -3, -2, -2, -1, -1, 0]
    >>> [round(3 * v) for v in w[:, 6]]       # M2 = PB, M1 = NB..PB (w7, w14, .., w49)
    [0, 1, 1, 2, 2, 3, 3]
    """
    w = np.zeros((n, n))
    top = max(1, -(-(n - 1) // 2))                 # ceil((n - 1)/2): ±1 in the corners
    for j, l in itertools.product(range(1, n + 1), repeat=2):
        d = j + l - (n + 1)                        # signed distance from the anti-diagonal
        w[j - 1, l - 1] = np.sign(d) * (-(-abs(d) // 2)) / top
    return w.ravel()


def synthesize_nfc(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``smc_nfc`` ControllerLaw; see the module docstring."""
    settings = resolve_settings(an, overrides, SchemeName.NFC, NfcSettings)
    if not an.minimum_phase or an.normal_form is None:
        raise SynthesisError("the output is not minimum phase (or its normal form is unknown): "
                             "smc_nfc needs stable zero dynamics (5.66)")
    model = an.model
    ss = model.state_space
    x = ss.x
    nominal = model.nominal_values()
    rho = an.relative_degree
    ts = float(settings.sample_time)
    lam, lam_rule = surface_rate(time_scales(an, model.delay, ts))
    derived = {}
    if settings.sliding is None:
        c = surface_coefficients(lam, rho)[1:]
        derived["sliding.c"] = f"(s + λ)^{rho - 1}, {lam_rule}"
    else:
        c = sliding_coefficients(settings.sliding, rho)
    xi = [sp.sympify(e).xreplace(nominal) for e in an.lie[:rho]]
    nf = an.normal_form
    a = sp.sympify(nf.a).xreplace(nominal)
    b = sp.sympify(nf.b).xreplace(nominal)
    delta = sp.Add(*[ci * e for ci, e in zip(c, xi)])
    cxi = sp.Add(*[c[i] * xi[i + 1] for i in range(rho - 1)]) if rho > 1 else sp.S.Zero
    gamma = float(settings.gamma)
    if gamma <= 0:
        raise SynthesisError("controller.gamma must be > 0: the reaching condition "
                             "δδ̇ ≤ −γ|δ| (Appendix C)")
    bounds = settings.bounds
    if bounds not in (None, "auto"):
        raise SynthesisError("smc_nfc takes its bounds B(x), A(x) from the uncertainty "
                             "section (5.15)-(5.16): write 'bounds: auto' or leave it out")
    lo, hi = model.input_limits
    ubar = max(abs(lo), abs(hi))
    B, A1 = _bounds(model, nf)
    a_op = float(a.xreplace({s: sp.S.Zero for s in x}).evalf(30))
    if a_op == 0:
        raise SynthesisError("a(0) = L_g L_f^{ρ-1} h(0) = 0: the law (5.18) is singular at the "
                             "operating point")
    a_guard = A_GUARD_FRACTION * abs(a_op)
    nfc = settings.nfc.as_dict()          # numbers as written: they go into the manifest
    est = settings.estimator.as_dict()
    n = int(nfc["terms"])
    # the NFC's inputs e = −δ, −δ̇ scaled so that one reference deviation δ_ref (a tenth of
    # the output's range, × λ^{ρ−1} as δ is) maps to M ≈ 0.46 (tanh(1/2)), and δ̇ ≈ λ δ_ref
    lo_u, hi_u = model.input_limits
    span, _ = output_span(an, model.region, hi_u - lo_u)
    d_ref = 0.1 * span * lam ** (rho - 1)
    if nfc["alpha"] is None:
        nfc["alpha"] = [1.0 / d_ref, 1.0 / (lam * d_ref)]
        derived["nfc.alpha"] = (f"(1/δ_ref, 1/(λ δ_ref)) with δ_ref = 0.1 × output span "
                                f"{span:.4g} × λ^(ρ−1) = {d_ref:.4g}, {lam_rule}")
    if nfc["psi"] is None:
        nfc["psi"] = d_ref
        derived["nfc.psi"] = f"ψ = δ_ref = {d_ref:.4g}"
    alpha = [float(v) for v in nfc["alpha"]]
    mode = nfc["mode"]
    if mode not in MODES:
        raise SynthesisError(f"nfc.mode '{mode}' is not one of {', '.join(MODES)}")
    q, m2 = int(est["q"]), int(est["hidden"])
    m1 = 2 * q
    rng = np.random.default_rng(int(est["seed"]))
    init = float(est["init"])
    w2 = rng.uniform(-init, init, size=(m2, m1))
    th2 = rng.uniform(-init, init, size=m2)
    w3 = rng.uniform(-init, init, size=m2)
    th3 = rng.uniform(-init, init, size=1)
    centres = np.linspace(-1.0, 1.0, n)
    po = predictor_observer(an, settings, ts)
    rlo, rhi = setpoint_window(an, xi[0])
    functions = {"law": ExprFunction(inputs=(tuple(x),), outputs=(delta, a, b, cxi, B, A1 * ubar)),
                 **po.functions}
    nr = n * n
    fields = [*po.pred_fields,
              StateField("w", nr, "NFC rule weights w_p (5.28), p = (j-1) n + l"),
              StateField("ac", 2 * n, "NFC membership centres a_ij (5.24), row i = input"),
              StateField("bw", 2 * n, "NFC membership widths b_ij (5.24)"),
              StateField("dw", nr, "last change of w (momentum term of 5.30)"),
              StateField("dac", 2 * n, "last change of a_ij (5.31)"),
              StateField("dbw", 2 * n, "last change of b_ij (5.32)"),
              StateField("m_prev", 2, "NFC inputs M1, M2 of the previous sample"),
              StateField("w2", m2 * m1, "MNN input-to-hidden weights (5.37), row = hidden"),
              StateField("th2", m2, "MNN hidden biases (5.37)"),
              StateField("w3", m2, "MNN hidden-to-output weights (5.39)"),
              StateField("th3", 1, "MNN output bias (5.39)"),
              StateField("at", 1, "MNN output shape a~ (5.40)"),
              StateField("dw2", m2 * m1, "last change of w2 (momentum of 5.41)"),
              StateField("dth2", m2, "last change of th2 (5.43)"),
              StateField("dw3", m2, "last change of w3 (5.42)"),
              StateField("dth3", 1, "last change of th3 (5.44)"),
              StateField("dat", 1, "last change of a~ (5.45)"),
              StateField("s1", m1, "MNN inputs of the previous sample (5.36)"),
              StateField("s2", m2, "MNN hidden outputs of the previous sample (5.38)"),
              StateField("dtil", 1, "MNN prediction delta~ made at the previous sample (5.40)"),
              StateField("net3", 1, "MNN output activation of the previous sample"),
              StateField("dhist", q, "delta(k-1), ..., delta(k-q) for the MNN inputs"),
              StateField("uhist", q, "u_NFC(k-1), ..., u_NFC(k-q) for the MNN inputs"),
              StateField("dsens", 1, "d delta / d u* of the previous sample (5.48)"),
              StateField("unfc", 1, "NFC output u_NFC of the last step, deviation units"),
              StateField("u_last", 1, "last command, deviation units"),
              StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
              StateField("delta", 1, "sliding variable of the last step (5.17)"),
              StateField("k", 1, "samples since NAME_init"),
              StateField("r", 1, "setpoint of the output, deviation units (NAME_set_setpoint)"),
              *po.obs_fields]
    resolved = {
        "scheme": SchemeName.NFC.value, "sample_time": ts, "sliding": {"c": list(c)},
        "gamma": gamma,
        "bounds": {"B": str(B), "A": f"({A1}) * {ubar:g}"},
        "predictor": ({"delay": po.steps * ts, "samples": po.steps} if po.use_pred else None),
        "observer": po.observer, "input_limits": [lo, hi],
        "a_guard": a_guard, "rk4_substeps": po.substeps,
        "nfc": {**nfc, "mode": mode,
                "rules": nr, "initial_weights": "Table 5.1", "centres": centres.tolist(),
                "width": float(nfc["width"])},
        "estimator": {**dict(est), "inputs": m1},
        "title": model.title, "time_unit": model.time_unit,
        **({"derived": derived} if derived else {}),
    }
    notes = [f"B(x) = {B}, A(x) = ({A1})·{ubar:g} over the corners of the uncertain box "
             "(5.15)-(5.16)"]
    return ControllerLaw(
        name=model.name, scheme=SchemeName.NFC.value, x=tuple(x), u=ss.u,
        functions=freeze(functions),
        constants=freeze({
            "TS": ts, "GAMMA": gamma, "PSI": float(nfc["psi"]), "K3": float(nfc["K3"]),
            "ALPHA1": alpha[0], "ALPHA2": alpha[1], "ETA_R": float(nfc["eta"]),
            "BETA_R": float(nfc["momentum"]), "ETA_S": float(est["eta"]),
            "BETA_S": float(est["momentum"]), "ULO": float(lo), "UHI": float(hi),
            "UOP": float(ss.operating_point[ss.input]), "AGUARD": a_guard,
            "ASIGN": 1.0 if a_op > 0 else -1.0, "BW_MIN": 1e-6,
            # the setpoint enters the surface's first term, δ = c_1 (h − r) + … (5.17)
            "C1": float(c[0]), "YOP": float(ss.output_op), "RLO": rlo, "RHI": rhi}),
        int_constants=freeze({"NX": len(x), "NY": len(po.meas_idx), "NU": 1, "NBUF": po.nbuf,
                              "DELAY_STEPS": po.steps, "USE_PRED": int(po.use_pred),
                              "REANCHOR": int(po.reanchor), "USE_OUT": 0, "USE_FILT": 0,
                              "USE_OBS": int(po.observer is not None), "NT": n, "NR": nr,
                              "MQ": q, "MI": m1, "MH": m2, "MODE": MODES[mode]}),
        arrays=freeze({**po.arrays, "W0": tuple(table_5_1_weights(n)),
                       "AC0": tuple(np.tile(centres, 2)),
                       "BW0": tuple([float(nfc["width"])] * (2 * n)),
                       "W20": tuple(w2.ravel()), "TH20": tuple(th2), "W30": tuple(w3),
                       "TH30": tuple(th3)}),
        state_fields=tuple(fields), measured=tuple(po.measured_names), states=tuple(ss.states),
        input=ss.input, operating_point=ss.operating_point, settings=freeze(resolved),
        model_hash="", notes=tuple(notes))


def _bounds(model, nf):
    """(B(x), max|Δa(x)|): the largest |Δb|, |Δa| over the corners of the uncertain box."""
    unc = [(model.symbols[k], p.low, p.high) for k, p in model.uncertain.items()]
    nominal = {s: v for s, v in model.nominal_values().items()
               if s not in {u[0] for u in unc}}
    if not unc:
        raise SynthesisError("smc_nfc computes B and A from the uncertainty (5.15)-(5.16): add "
                             "an 'uncertain:' and an 'uncertainty:' section")
    corners = itertools.product(*[sorted({lo, hi}) for _, lo, hi in unc])
    bs, as_ = [], []
    for corner in corners:
        sub = {**nominal, **{s: sp.nsimplify(v, rational=True) for (s, _, _), v
                             in zip(unc, corner)}}
        bs.append(sp.Abs(sp.expand(sp.sympify(nf.db).xreplace(sub))))
        as_.append(sp.Abs(sp.expand(sp.sympify(nf.da).xreplace(sub))))
    B = sp.Max(*bs) if len(bs) > 1 else bs[0]
    A1 = sp.Max(*as_) if len(as_) > 1 else as_[0]
    return B, A1
