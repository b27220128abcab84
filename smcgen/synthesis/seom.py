"""Synthesis of ``seom_smc``: the ch. 3 law on a statically equivalent output (thesis ch. 4).

In: an :class:`~smcgen.ir.Analysis` of a non-minimum-phase state-space process and the
``seom`` settings, from which :func:`~smcgen.synthesis.zeros.design_zeros` assigns ε
(4.6)-(4.10); its ε-redesign (Fig. 4.2) must pass. Out: a :class:`~smcgen.ir.ControllerLaw`.
Every ``seom`` setting may be overridden per scenario.

The auxiliary output h_e = h + Σ ε_j Ψ_j (4.4) is minimum phase; the SEOM
y_s = h_s(x, t) = h + (h_e − h) e^{−λ_s t} (4.11) starts as y_e and becomes y. With
E = e^{−λ_s t} (computed from the controller's clock), for relative degree 1:

    δ = h_s = h + E Σ ε_j Ψ_j
    a = L_g h_s = L_g h + E (L_g h_e − L_g h)
    b = L_f h_s + ∂h_s/∂t = L_f h + E (L_f h_e − L_f h) − λ_s E (h_e − h)

and the law (4.25)-(4.34) is that of ch. 3 (see :mod:`smcgen.synthesis.adaptive`).
∂h_s/∂t is part of b: δ̇ along the closed loop must include it (the thesis writes
L_f h_s only; docs/decisions.md). a(0, t) vanishes at the singular time when L_g h and
L_g h_e have opposite signs: the division guard of the generated step handles it.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import sympy as sp

from smcgen.analysis import nominal_dynamics
from smcgen.analysis.bounds import b_min as compute_b_min
from smcgen.analysis.lie import lie_derivative
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw
from smcgen.schemes import SchemeName
from smcgen.settings import SeomSettings
from smcgen.symbolic import Undecidable, vanishes
from smcgen.synthesis.adaptive import E, assemble, resolve_settings, surface
from smcgen.synthesis.defaults import default_lambda_s
from smcgen.synthesis.zeros import b_min_hat_of, design_zeros

__all__ = ["synthesize_seom"]


def synthesize_seom(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``seom_smc`` ControllerLaw; see the module docstring."""
    settings = resolve_settings(an, overrides, SchemeName.SEOM, SeomSettings)
    if len(an.model.state_space.x) < 2:
        raise SynthesisError("seom_smc needs the zero assignment of ε (4.6)-(4.10); the "
                             "process has fewer than 2 states")
    se, _ = design_zeros(an, settings.seom, b_min_hat_of(settings.bounds))
    if se.epsilon is None:
        raise SynthesisError("seom_smc needs the zero assignment of ε (4.6)-(4.10); "
                             + (se.note or "it could not be computed"))
    if se.redesign is not None and not se.redesign.passed:
        raise SynthesisError("the ε-redesign did not make h_e minimum phase over the uncertain "
                             "ranges (see `smcgen analyze`); give other seom.zeros or shift")
    model = an.model
    ss = model.state_space
    x = ss.x
    nominal = model.nominal_values()
    f, g, df, dg, h = nominal_dynamics(model)
    lam_rule = None
    if settings.seom.lambda_s is None:
        lam, lam_rule = default_lambda_s(an)
    else:
        lam = float(settings.seom.lambda_s)   # >= 0: checked by SeomSettings
    extra = sp.Add(*[e * p for e, p in zip(se.epsilon, se.psi.functions)])     # h_e − h
    he = h + extra
    lg_he = lie_derivative(he, g, x)
    try:
        rel1 = not vanishes(lg_he)
    except Undecidable:
        rel1 = True
    if not rel1:
        raise SynthesisError("the auxiliary output h_e has relative degree > 1; seom_smc "
                             "implements the relative-degree-1 case of the thesis")
    sf = surface(an, settings, 1)
    if lam_rule:
        sf = replace(sf, rules={**sf.rules, "seom.lambda_s": lam_rule})
    c = sf.c
    hs = h + E * extra
    lg_h = lie_derivative(h, g, x)
    lf_h = lie_derivative(h, f, x)
    a = lg_h + E * (lg_he - lg_h)
    b = lf_h + E * (lie_derivative(he, f, x) - lf_h) - lam * E * extra
    da = lie_derivative(hs, dg, x)
    db = lie_derivative(hs, df, x)
    bmin_auto = None
    if model.uncertain:
        unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
        region = {xs: (model.region[s][0] - ss.operating_point[s],
                       model.region[s][1] - ss.operating_point[s])
                  for s, xs in zip(ss.states, x) if s in model.region}
        bmin_auto = compute_b_min(a.xreplace({E: 1}), da.xreplace({E: 1}), x, region,
                                  unc_boxes, nominal)
    e_hold, t_hold = blend_hold(se.lgh, se.lghe, lam, settings.seom.hold)
    seom_info = {"epsilon": list(se.epsilon), "lambda_s": lam,
                 "desired_zeros": [[complex(z).real, complex(z).imag] for z in se.desired_zeros],
                 "singular_time": se.singular_time, "margin_lost_time": se.margin_lost_time,
                 "hold_time": t_hold, "hold_blend": e_hold}
    law = assemble(an, settings, SchemeName.SEOM, sf, delta=c[0] * hs, a=a, b=b, da=da, db=db,
                   lambda_s=lam, b_min_auto=bmin_auto, output=h,
                   extra_settings={"seom": seom_info}, extra_constants={"EHOLD": e_hold})
    return law


def blend_hold(lgh: float, lghe: float | None, lam: float, fraction) -> tuple:
    """(E_hold, t_hold): where the blend E = e^{-λ_s t} is held so that L_g h_s(0, t) =
    L_g h(0) + (L_g h_e(0) − L_g h(0)) E keeps the sign of L_g h_e(0) and at least
    ``fraction`` of its size: E_hold = (f L_g h_e − L_g h)/(L_g h_e − L_g h). Only when
    L_g h and L_g h_e have opposite signs (a singular time exists); else (0, None).

    Examples
    --------
    >>> e, t = blend_hold(-0.9, 0.9, 0.3, 0.1)      # ch. 4: t* = ln 2/0.3 = 2.31 h
    >>> round(e, 4), round(t, 3)
    (0.55, 1.993)
    >>> blend_hold(-0.9, 0.9, 0.3, None)
    (0.0, None)
    """
    if (not fraction or lghe is None or lam <= 0 or lgh * lghe >= 0):
        return 0.0, None
    e_hold = (float(fraction) * lghe - lgh) / (lghe - lgh)
    return e_hold, -math.log(e_hold) / lam
