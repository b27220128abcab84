"""Synthesis of ``nmp_smc``: sliding mode on a minimum-phase auxiliary output for all time,
with an outer integral loop on the measured output (beyond the thesis; docs/method.md,
"nmp_smc").

In: an :class:`~smcgen.ir.Analysis` of a state-space process whose output y = h(x) is
non-minimum phase (its linearization has zeros in the right half-plane). Out: a
:class:`~smcgen.ir.ControllerLaw` for the ``nmp_smc.c.tmpl`` step.

The thesis's SEOM (ch. 4) blends the minimum-phase auxiliary output
y_e = h_e(x) = h + Σ ε_j Ψ_j (4.4) into y with e^{−λ_s t} (4.11); after the singular time
t* = ln(1 − L_g h_e/L_g h)/λ_s the blended output is the non-minimum-phase y itself and
the loop breaks. ``nmp_smc`` keeps the inner loop on y_e for all time:

* **inner loop**: the ch. 3 law (3.22)-(3.23) and predictor on δ = h_e(x̂) − r_e, relative
  degree 1 (a = L_g h_e, b = L_f h_e);
* **outer loop**: r_e = g_s r + K_o σ, σ' = r − y on the *measured* y, with conditional
  integration while the command is clipped. Ψ_j vanish on the equilibrium curve, so at
  any steady state of the nominal model y_e = y; under model mismatch they do not, and
  the outer integral moves r_e until y = r.

Zero assignment (Lemma 4.2, (4.6)-(4.10)): the desired zeros start as the mirror images
of the RHP zeros; the law needs b_min > 0, i.e. L_g h_e of one sign over the whole
``region``. Since Ψ_j has no constant term, P̃_e(0) = P̃(0), and for relative degree 1
the zero of h_e scales like P̃(0)/L_g h_e(0): a faster desired zero makes L_g h_e(0)
smaller, a slower one larger, while ε L_g Ψ sets its variation over the region. The
mirrored zeros are therefore scaled by 1.5^{±k} (the nearest scale first) until L_g h_e
keeps its sign on a grid of the region, and the report says which constraint decided.

Outer gain, from the time-scale separation argument of docs/method.md: with the inner
loop fast, y responds to r_e like the process's own zero dynamics allow, through the
transfer y/y_e = P̃(s)/P̃_e(s) with the RHP zero z of P̃; an integral loop around it is
stable and well damped for a crossover below z/2 (the RHP-zero bandwidth limit,
Skogestad & Postlethwaite, Multivariable Feedback Control (2005) §5.6.4). The loop gain
at low frequency is K_o / (g_s s), so K_o = k_I g_s with k_I = 0.3 z_min and
g_s = dy_e/dy along the equilibria (1 for y_e = h + Σ ε_j Ψ_j, computed anyway).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from itertools import product

import numpy as np
import sympy as sp

from smcgen.analysis import nominal_dynamics, process_psi
from smcgen.analysis.bounds import b_min as compute_b_min
from smcgen.analysis.lie import lie_derivative
from smcgen.analysis.seom import desired_zeros_default
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, ExprFunction, StateField
from smcgen.schemes import SchemeName
from smcgen.settings import AUTO, NmpSettings
from smcgen.symbolic import numeric_function
from smcgen.synthesis.adaptive import assemble, resolve_settings, surface
from smcgen.synthesis.defaults import integral_rate
from smcgen.synthesis.zeros import assign_zeros

__all__ = ["synthesize_nmp", "AuxiliaryOutput", "auxiliary_output", "OUTER_FRACTION",
           "ZERO_MOVE", "MAX_ZERO_MOVES"]

#: The outer integral gain k_I = OUTER_FRACTION × the smallest RHP zero.
OUTER_FRACTION = 0.3
#: Candidate desired zeros: the mirrored ones scaled by ZERO_MOVE^k, k = ±1, ±2, … (the
#: nearest scale first) while L_g h_e changes sign in the region.
ZERO_MOVE = 1.5
#: At most this many scales on each side (1.5^12 ≈ 130).
MAX_ZERO_MOVES = 12
#: Grid points per state over the region for the sign check of L_g h_e (capped in total).
_GRID = 7
_MAX_POINTS = 4096


@dataclass(frozen=True)
class AuxiliaryOutput:
    """The minimum-phase auxiliary output h_e = h + Σ ε_j Ψ_j of ``nmp_smc``."""

    he: sp.Expr
    epsilon: tuple
    zeros: tuple              # desired zeros used (complex)
    rule: str                 # which constraint decided them
    lg_range: tuple           # (min, max) of L_g h_e over the region grid (nominal)


def _region_grid(model, x) -> list:
    """Deviation points of a grid over the declared region (the operating point alone
    without one), with the region's corners."""
    ss = model.state_space
    axes = []
    per = max(2, min(_GRID, int(_MAX_POINTS ** (1.0 / max(1, len(x))))))
    for name in ss.states:
        if name in model.region:
            lo, hi = model.region[name]
            op = ss.operating_point[name]
            axes.append(np.unique(np.append(np.linspace(lo - op, hi - op, per), 0.0)))
        else:
            axes.append(np.array([0.0]))
    return [np.array(p) for p in product(*axes)]


def _lg_range(lg_he, x, grid, nominal: dict, corners: list) -> tuple:
    """(min, max) of L_g h_e (+ its uncertain part at each corner) over the grid."""
    fn = numeric_function([list(x)], lg_he.xreplace(nominal))
    vals = [float(fn(list(p))) for p in grid]
    for lg_c in corners:
        fc = numeric_function([list(x)], lg_c)
        vals += [float(fc(list(p))) for p in grid]
    if not all(math.isfinite(v) for v in vals):
        raise SynthesisError("L_g h_e is not finite somewhere in the region; narrow `region` "
                             "to where the model's formulas are defined")
    return min(vals), max(vals)


def auxiliary_output(an: Analysis, given_zeros, f, g, dg, h, x,
                     b_min_given: bool = False) -> AuxiliaryOutput:
    """ε and h_e with L_g h_e of one sign over the region (module docstring).

    When no scale keeps the sign and the model gives ``bounds.b_min`` as a number (the
    designer vouches for the input gain where the process runs, as the thesis's ch. 4
    does), the first candidate is kept and the rule says where L_g h_e changes sign;
    otherwise that is an error."""
    model = an.model
    lin = an.linearization
    if len(x) < 2:
        raise SynthesisError("nmp_smc needs at least two states (the auxiliary output "
                             "h_e = h + Σ ε_j Ψ_j, 4.4)")
    psi = an.psi if an.psi is not None else process_psi(model, lin.zeros)
    P = np.asarray(lin.zero_polynomial, float)
    Q = [np.asarray(q, float) for q in psi.zero_polynomials]
    zeros = [complex(z) for z in lin.zeros]
    n = len(x)
    if given_zeros in (None, AUTO):
        if len(zeros) != n - 1:
            raise SynthesisError(f"the output has {len(zeros)} zeros but h_e needs {n - 1} "
                                 "desired zeros; give them as controller.nmp.zeros")
        z = desired_zeros_default(zeros)
        moved = [zz.real >= 0 for zz in zeros]
    else:
        z = [complex(v) for v in given_zeros]
        if len(z) != n - 1:
            raise SynthesisError(f"controller.nmp.zeros: h_e of a {n}-state process needs "
                                 f"{n - 1} desired zero(s), got {len(z)}")
        moved = [False] * len(z)
    if P[-1] == 0:
        raise SynthesisError("P̃(0) = 0 (a zero at the origin): the static gain is zero, no "
                             "statically equivalent output exists")
    nominal = model.nominal_values()
    unc = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    grid = _region_grid(model, x)
    where = "the region" if model.region else "the operating point (no region declared)"
    rule = "the RHP zeros mirrored (z⁰ of Fig. 4.2)" if any(moved) else "as given"
    scales = [1.0] + ([ZERO_MOVE ** (sgn * k) for k in range(1, MAX_ZERO_MOVES + 1)
                       for sgn in (1, -1)] if any(moved) else [])
    z0 = list(z)
    tried = []
    for scale in scales:
        z = [complex(zz.real * scale, zz.imag) if m else zz for zz, m in zip(z0, moved)]
        try:
            eps, _ = assign_zeros(P, Q, z)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise SynthesisError(f"zero assignment (4.6)-(4.7) failed: {exc}") from None
        he = h + sp.Add(*[float(e) * p for e, p in zip(eps, psi.functions)])
        lg_he = lie_derivative(he, g, x)
        corners = []
        if unc and any(d != 0 for d in dg):
            lg_d = lie_derivative(he, dg, x)
            syms = sorted(unc, key=str)
            for corner in product(*[unc[s] for s in syms]):
                corners.append((lg_he + lg_d).xreplace(nominal).xreplace(
                    {s: sp.Float(v) for s, v in zip(syms, corner)}))
        lo, hi = _lg_range(lg_he, x, grid, nominal, corners)
        tried.append((z, lo, hi))
        if lo > 0 or hi < 0:
            if scale != 1.0:
                rule += (f", scaled by {scale:.4g} so that L_g h_e keeps one sign over "
                         f"{where} (b_min > 0, 3.17; the mirrored zeros gave L_g h_e from "
                         f"{tried[0][1]:.4g} to {tried[0][2]:.4g})")
            return AuxiliaryOutput(he=he, epsilon=tuple(float(e) for e in eps),
                                   zeros=tuple(z), rule=rule, lg_range=(lo, hi))
    z, lo, hi = tried[0]
    if b_min_given:
        eps, _ = assign_zeros(P, Q, z)
        he = h + sp.Add(*[float(e) * p for e, p in zip(eps, psi.functions)])
        rule += (f"; L_g h_e changes sign over {where} (from {lo:.4g} to {hi:.4g}) for every "
                 "scale: kept because bounds.b_min is given (the law's division guard covers "
                 "where it vanishes)")
        return AuxiliaryOutput(he=he, epsilon=tuple(float(e) for e in eps), zeros=tuple(z),
                               rule=rule, lg_range=(lo, hi))
    raise SynthesisError(f"L_g h_e changes sign over {where} (from {lo:.4g} to {hi:.4g} with "
                         f"the desired zeros {[round(complex(v).real, 4) for v in z]}, and "
                         f"for every scale of them from {ZERO_MOVE ** -MAX_ZERO_MOVES:.3g} to "
                         f"{ZERO_MOVE ** MAX_ZERO_MOVES:.3g}): the sliding law has no b_min > 0 "
                         "(3.17); narrow `region` or give controller.nmp.zeros")


def _static_gain(an: Analysis, he, x) -> float:
    """g_s = dy_e/dy along the equilibria at the operating point: ∇h_e·A⁻¹B / C·A⁻¹B."""
    lin = an.linearization
    at0 = {xs: 0 for xs in x}
    grad = np.array([float(sp.diff(he, xs).xreplace(at0)) for xs in x])
    try:
        dx = np.linalg.solve(np.asarray(lin.A, float), np.asarray(lin.B, float))
    except np.linalg.LinAlgError:
        raise SynthesisError("the linearization is singular (an integrating process): the "
                             "static gain dy_e/dy of nmp_smc's outer loop does not exist"
                             ) from None
    dy = float(np.asarray(lin.C, float) @ dx)
    if dy == 0:
        raise SynthesisError("the output's static gain is zero: no outer loop on y exists")
    return float(grad @ dx) / dy


def synthesize_nmp(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``nmp_smc`` ControllerLaw; see the module docstring."""
    settings = resolve_settings(an, overrides, SchemeName.NMP, NmpSettings)
    if settings.integral not in (AUTO, None, False):
        raise SynthesisError("controller.integral: nmp_smc's integral action is its outer "
                             "loop on the measured output; remove 'integral' and set "
                             "nmp.outer_gain instead")
    model = an.model
    ss = model.state_space
    x = ss.x
    nominal = model.nominal_values()
    f, g, df, dg, h = nominal_dynamics(model)
    bounds = settings.bounds
    b_min_given = isinstance(bounds, Mapping) and isinstance(bounds.get("b_min"), (int, float))
    aux = auxiliary_output(an, settings.nmp.zeros, f, g, dg, h, x, b_min_given)
    he = aux.he
    lg_he = lie_derivative(he, g, x)
    lf_he = lie_derivative(he, f, x)
    notes = []
    rhp = sorted(complex(z).real for z in an.linearization.zeros if complex(z).real >= 0)
    where_z = "the smallest RHP zero"
    if an.setpoints is not None:
        # the outer loop must respect the slowest RHP zero over every setpoint it may hold
        over = [complex(z).real for p in an.setpoints.points for z in p.zeros
                if complex(z).real >= 0]
        if over and min(over) < (rhp[0] if rhp else math.inf):
            rhp = sorted(set(rhp) | {min(over)})
            where_z = "the smallest RHP zero over the setpoint_range"
    sf = surface(an, replace(settings, integral=None), 1)
    if settings.nmp.outer_gain is not None:
        k_i = float(settings.nmp.outer_gain)
        k_rule = "as given"
    elif rhp and rhp[0] > 0:
        # the outer loop must also be slower than the inner loop's slowest response, the
        # assigned zero of h_e (y/r_e has it as a pole): time-scale separation
        slow = min([rhp[0]] + [abs(z.real) for z in aux.zeros if z.real < 0])
        k_i = OUTER_FRACTION * slow
        k_rule = (f"k_I = {OUTER_FRACTION:g} × min({where_z} {rhp[0]:.4g}, slowest "
                  f"assigned zero of h_e) = {k_i:.4g} (crossover below z/2, slower than "
                  "the inner loop)")
    else:
        theta = sf.predictor["delay"] if sf.predictor else 0.0
        k_i = integral_rate(sf.lam, theta)
        k_rule = f"k_I = λ_I = 1/(4 (1/λ + θ)) = {k_i:.4g} (no RHP zero)"
        notes.append("the output is minimum phase: adaptive_smc with its integral action "
                     "does the same job on y directly")
    if rhp and k_i > 0.5 * rhp[0]:
        notes.append(f"nmp.outer_gain k_I = {k_i:g} is above half the RHP zero {rhp[0]:.4g}: "
                     "the outer loop will be oscillatory or unstable")
    gs = _static_gain(an, he, x)
    rules = {**sf.rules, "nmp.zeros": aux.rule, "nmp.outer_gain": k_rule}
    sf = replace(sf, rules=rules, notes=sf.notes + tuple(notes))
    bmin_auto = None
    if model.uncertain:
        unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
        region = {xs: (model.region[s][0] - ss.operating_point[s],
                       model.region[s][1] - ss.operating_point[s])
                  for s, xs in zip(ss.states, x) if s in model.region}
        bmin_auto = compute_b_min(lg_he, lie_derivative(he, dg, x), x, region, unc_boxes,
                                  nominal)
    info = {"epsilon": list(aux.epsilon),
            "desired_zeros": [[z.real, z.imag] for z in aux.zeros],
            "zeros_rule": aux.rule, "lg_he_range": list(aux.lg_range),
            "static_gain": gs, "outer_gain": k_i}
    return assemble(
        an, settings, SchemeName.NMP, sf, delta=he, a=lg_he, b=lf_he,
        da=lie_derivative(he, dg, x), db=lie_derivative(he, df, x), lambda_s=0.0,
        b_min_auto=bmin_auto, output=h, extra_settings={"nmp": info},
        extra_constants={"GS": gs, "KO": k_i * gs},
        extra_fields=(StateField("sigma_o", 1, "outer integral of r - y (measured), output "
                                 f"unit x {model.time_unit}"),
                      StateField("r_e", 1, "setpoint of the auxiliary output y_e, deviation "
                                 "units (g_s r + K_o sigma_o)")),
        extra_functions={"out": ExprFunction(inputs=(tuple(x),), outputs=(h,))})
