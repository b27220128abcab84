"""Analysis stage: :class:`~smcgen.ir.ProcessModel` -> :class:`~smcgen.ir.Analysis`.

For a state-space process (docs/method.md, Analysis): Lie derivatives and the
relative degrees ρ, κ, w (3.3); the matching class; the linearization, its
poles, zeros and zero polynomial (4.8); the minimum-phase verdict; the normal
form and zero dynamics (3.4)-(3.12); Ψ_j, their zero polynomials Q̃_j (4.5), (4.9)
and the default desired zeros z⁰ when the output is non-minimum phase; b_min (3.17);
the refined steady state. For transfer functions and matrices: low-order parameters,
equivalent delay, RGA, pairing and decouplers (ch. 2).

Every derivative is SymPy's, made once per distinct sub-expression
(:mod:`smcgen.analysis.derivative`), until the chain L_f^k h is over
:data:`~smcgen.budgets.SYMPY_CHAIN_NODES` tree nodes: from there it is a CasADi
expression graph (:mod:`smcgen.analysis.graph`, decision 92). An affine process of
:data:`lti.MIN_STATES` states or more is linearized, and its zeros and steady state found,
in doubles
(:mod:`smcgen.analysis.lti`; docs/architecture-decisions.md, decision 89).

The analysis is about the process only: what depends on the controller settings — the
ε zero assignment (4.6)-(4.10) and its redesign (Fig. 4.2), the SEOM's singular time,
the observer gains (4.56) — is designed by the synthesis (:mod:`smcgen.synthesis.zeros`,
:mod:`smcgen.synthesis.observer`; docs/architecture-decisions.md, 69).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import sympy as sp

from smcgen import budgets
from smcgen.analysis import lti
from smcgen.analysis.bounds import b_min as compute_b_min
from smcgen.analysis.bounds import certified_requested
from smcgen.analysis.derivative import Differentiator
from smcgen.analysis.graph import GraphExpr, LieGraph
from smcgen.analysis.lie import first_nonvanishing, relative_degree
from smcgen.analysis.linear import (
    adjugate_numerator,
    is_hurwitz,
    jacobian_at,
    polynomial_roots,
    vector_at,
)
from smcgen.analysis.lti import affine_model
from smcgen.analysis.normal_form import normal_form
from smcgen.analysis.seom import PsiAnalysis, psi_analysis
from smcgen.analysis.setpoints import setpoint_sweep, unholdable_corners
from smcgen.analysis.steady import refine_steady_state
from smcgen.analysis.tf import analyze_matrix, analyze_tf, optimal_sliding_coefficients
from smcgen.budgets import BudgetExceeded
from smcgen.errors import AnalysisError
from smcgen.ir import Analysis, Linearization, ProcessKind, ProcessModel, freeze

__all__ = ["analyze_model", "process_psi", "nominal_dynamics"]



def _output_name(model) -> str:
    """The output's label: the state it is, else ``y`` (an output formula has no name)."""
    ss = model.state_space
    h = ss.h
    for name, xs in zip(ss.states, ss.x):
        if h == xs:
            return name
    return "y"

def _controller_section(model: ProcessModel, notes: list) -> dict | None:
    if model.controller is None:
        return None
    from smcgen.ir import thaw
    ctrl = thaw(model.controller)
    sliding = ctrl.get("sliding") or {}
    if "Q" in sliding:
        try:
            c1, c2 = optimal_sliding_coefficients(sliding["Q"])
        except ValueError as exc:
            raise AnalysisError(f"controller.sliding.Q: {exc}") from None
        ctrl["sliding"] = {**sliding, "c": [c1, c2], "from": "optimal surface (2.14)"}
    return ctrl


def nominal_dynamics(model: ProcessModel) -> tuple:
    """(f, g, df, dg, h) of a state-space model in deviation variables: f, g and h at the
    nominal parameters, the uncertainty Δf, Δg with the fixed parameters substituted and the
    uncertain ones left as symbols (what the analysis and every synthesis start from)."""
    ss = model.state_space
    nominal = model.nominal_values()
    fixed = {model.symbols[k]: v for k, v in model.parameters.items()}
    return ([sp.sympify(e).xreplace(nominal) for e in ss.f],
            [sp.sympify(e).xreplace(nominal) for e in ss.g],
            [sp.sympify(e).xreplace(fixed) for e in ss.df],
            [sp.sympify(e).xreplace(fixed) for e in ss.dg],
            sp.sympify(ss.h).xreplace(nominal))


def _dev_boxes(model: ProcessModel) -> dict:
    ss = model.state_space
    boxes = {}
    for name, xs in zip(ss.states, ss.x):
        op = ss.operating_point[name]
        if name in model.region:
            lo, hi = model.region[name]
            boxes[xs] = (lo - op, hi - op)
        else:
            half = 0.1 * max(abs(op), 1.0)
            boxes[xs] = (-half, half)
    return boxes


def _steady_state(model: ProcessModel, f, x, notes: list,
                  affine: lti.AffineModel | None = None) -> dict | None:
    ss = model.state_space
    if affine is not None:             # one linear solve in doubles
        sol = lti.steady_state(replace(affine, r=affine.r + np.array(
            [float(r) for r in ss.residual], dtype=float)))
    else:
        f_abs = [fi + r for fi, r in zip(f, ss.residual)]
        sol = refine_steady_state(f_abs, x)
    if sol is None:
        notes.append("the steady state could not be refined by Newton's method from the "
                     "given operating point")
        return None
    return {name: float(ss.operating_point[name] + sol[i]) for i, name in enumerate(ss.states)}


def _check_budgets(model: ProcessModel) -> None:
    """The state and uncertain-parameter counts the analysis is bounded for (docs/budgets.md)."""
    n = len(model.state_space.states)
    if n > budgets.MAX_LINEAR_STATES:
        raise BudgetExceeded(f"the process has {n} states, over the budget of "
                             f"{budgets.MAX_LINEAR_STATES} (smcgen.budgets.MAX_LINEAR_STATES) "
                             "even for an affine model; reduce the model")
    k = len(model.uncertain)
    if 2 ** k > budgets.MAX_UNCERTAIN_CORNERS:
        raise BudgetExceeded(f"{k} uncertain parameters span 2^{k} corners, over the budget "
                             f"of {budgets.MAX_UNCERTAIN_CORNERS} "
                             "(smcgen.budgets.MAX_UNCERTAIN_CORNERS) that the bounds and the "
                             "ε-redesign visit; fix some of them as parameters")


def _analyze_state_space(model: ProcessModel) -> Analysis:
    ss = model.state_space
    _check_budgets(model)
    notes: list[str] = []
    x = ss.x
    nominal = model.nominal_values()
    f, g, df, dg, h = nominal_dynamics(model)
    at_op = {xs: sp.Integer(0) for xs in x}
    unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    dev_boxes = _dev_boxes(model)
    boxes = {**dev_boxes, **unc_boxes}

    diff = Differentiator()            # one memo for every derivative of f, g, h below
    if len(x) > budgets.MAX_STATES and affine_model(f, g, h, x, diff) is None:
        raise BudgetExceeded(f"the process has {len(x)} states, over the budget of "
                             f"{budgets.MAX_STATES} (smcgen.budgets.MAX_STATES) for the "
                             "symbolic analysis of a nonlinear model (an affine one may have "
                             f"up to {budgets.MAX_LINEAR_STATES}); reduce the model")
    # past SYMPY_CHAIN_NODES the chain L_f^k h continues as an expression graph (graph.py)
    graph = (None if diff.reference         # the SymPy-only path, for timing (benchmarks/)
             else LieGraph(h, {"f": f, "g": g, "Δf": df, "Δg": dg}, x))
    rd = relative_degree(h, f, g, x, boxes, at_op, diff, graph)
    if rd.vanishing_at_op:
        notes.append(f"L_g L_f^{rd.rho - 1} h is not identically zero but vanishes at the "
                     "operating point: the relative degree is not defined there")
    kappa = (first_nonvanishing(rd.lf, df, x, boxes, f, "Δf", diff, graph)
             if ss.uncertainty_given else None)
    w = (first_nonvanishing(rd.lf, dg, x, boxes, f, "Δg", diff, graph)
         if ss.uncertainty_given else None)
    matching = ("generalized" if (kappa is None or kappa >= rd.rho)
                and (w is None or w >= rd.rho) else "unmatched")

    # an affine model of MIN_STATES states or more: numeric linear algebra (lti.py)
    affine = affine_model(f, g, h, x, diff) if len(x) >= lti.MIN_STATES else None
    if affine is None:
        A = jacobian_at(f, x, at_op, diff)
        B = vector_at(g, at_op)
        C = jacobian_at([h], x, at_op, diff)
        P = adjugate_numerator(C, A, B)
    else:
        A = B = C = None                # SymPy matrices only where psi_analysis needs them
        lin_zeros = lti.invariant_zeros(affine.A, affine.B, affine.C)
        P = lti.zero_polynomial(affine.A, affine.B, affine.C, lin_zeros, rd.rho)
    if not np.any(P):
        raise AnalysisError("the linearization has a zero transfer function (C Adj(sI-A) B = 0):"
                            " the output does not respond to the input at the operating point")
    if affine is None:
        An = np.array(A.tolist(), dtype=float)
        Bn = np.array(B.tolist(), float).ravel()
        Cn = np.array(C.tolist(), float).ravel()
    else:
        An, Bn, Cn = affine.A, affine.B, affine.C
    poles = tuple(np.sort_complex(np.linalg.eigvals(An).astype(complex)))
    zeros = tuple(polynomial_roots(P)) if affine is None else tuple(lin_zeros)
    mp = is_hurwitz(zeros)
    lin = Linearization(An, Bn, Cn, poles, zeros, tuple(P),
                        tuple(ss.states), ss.input, _output_name(model), float(model.delay))

    nf = None
    if rd.vanishing_at_op:
        notes.append("normal form not computed: it needs L_g L_f^{ρ-1} h ≠ 0 at the operating "
                     "point; the verdict comes from the linearization")
    else:
        try:
            nf = normal_form(rd.lf, rd.rho, f, g, df, dg, x, ss.eta, at_op, boxes,
                             fallback=mp, diff=diff, graph=graph)
            if nf.note:
                notes.append(nf.note)
        except AnalysisError as exc:
            if mp or ss.eta is not None:
                raise
            notes.append(f"normal form of the (non-minimum-phase) output not computed: {exc}")
    if nf is not None and len(nf.zd_eigenvalues) and len(zeros) == len(nf.zd_eigenvalues):
        if not np.allclose(np.sort_complex(nf.zd_eigenvalues), np.sort_complex(zeros),
                           rtol=1e-6, atol=1e-9):
            notes.append("zero-dynamics eigenvalues differ from the linearization zeros")

    ctrl = _controller_section(model, notes)
    psi = None
    if not mp and len(x) >= 2:
        if affine is not None:
            A, B = sp.Matrix(affine.A), sp.Matrix(affine.B)
        psi = psi_analysis(f, g, x, A, B, zeros, at_op)
    bm = None
    if ss.uncertainty_given and nf is not None:
        # over the declared region, a state without one held at its operating value: the
        # box the synthesis takes f_max over (synthesis.adaptive.assemble)
        region = {xs: dev_boxes[xs] for name, xs in zip(ss.states, x) if name in model.region}
        graphs = isinstance(nf.a, GraphExpr) or isinstance(nf.da, GraphExpr)
        try:                 # the bounds are sampled on the SymPy forms of a and Δa
            bm = compute_b_min(nf.a, nf.da, x, region, unc_boxes, nominal,
                               certified=certified_requested((ctrl or {}).get("bounds"),
                                                             "b_min"))
        except BudgetExceeded as exc:
            if not graphs:
                raise
            notes.append(f"b_min not computed: {exc}")
    if bm is not None:
        if bm.value <= 0:
            notes.append(f"b_min = 1 - sup|Δa/a| = {bm.value:.4g} <= 0 over the {bm.over}: the "
                         "uncertainty in the input gain is too large for the sliding law (3.17)")
        elif bm.certified is not None and not bm.certified.value > 0:
            notes.append(f"bounds: certified: the guaranteed lower bound of b_min is "
                         f"{bm.certified.value:.4g} <= 0 over the {bm.over}: the sliding "
                         "condition (3.17) is not guaranteed")
    steady = _steady_state(model, f, x, notes, affine)
    sweep = setpoint_sweep(model, f, g, h, x)
    if sweep is not None and sweep.changes:
        notes.append(sweep.summary())
    if ss.uncertainty_given and affine is None:
        notes.extend(unholdable_corners(model, f, g, df, dg, h, x))
    # a non-minimum-phase output: nmp_smc holds the auxiliary output for all time (the
    # thesis's seom_smc reaches its singular time t*, docs/method.md)
    rec = "adaptive_smc" if mp else "nmp_smc"
    return Analysis(model=model, relative_degree=rd.rho, lg_at_op=rd.lg_at_op, kappa=kappa, w=w,
                    matching=matching, lie=rd.lf, linearization=lin, minimum_phase=mp,
                    normal_form=nf, psi=psi, b_min=bm, setpoints=sweep,
                    steady_state=None if steady is None else freeze(steady),
                    controller=freeze(ctrl), recommended_scheme=rec, notes=tuple(notes))


def process_psi(model: ProcessModel, zeros) -> PsiAnalysis:
    """Ψ_j, Q̃_j and z⁰ (:func:`~smcgen.analysis.seom.psi_analysis`) of a state-space process
    with at least two states whose linearization has the zeros ``zeros``.

    :func:`analyze_model` keeps them for a non-minimum-phase output (``Analysis.psi``); the
    synthesis asks for them when a minimum-phase output is given a SEOM all the same.
    """
    ss = model.state_space
    nominal = model.nominal_values()
    x = ss.x
    f = [sp.sympify(e).xreplace(nominal) for e in ss.f]
    g = [sp.sympify(e).xreplace(nominal) for e in ss.g]
    at_op = {xs: sp.Integer(0) for xs in x}
    return psi_analysis(f, g, x, jacobian_at(f, x, at_op), vector_at(g, at_op), zeros, at_op)


def analyze_model(model: ProcessModel) -> Analysis:
    """Analyse a process model; see the module docstring for what is computed."""
    an = _analyze_process(model)
    if model.design_model is not None:
        an = replace(an, design_model=analyze_tf(model.design_model))
    return an


def _analyze_process(model: ProcessModel) -> Analysis:
    notes: list[str] = []
    if model.kind is ProcessKind.STATE_SPACE:
        return _analyze_state_space(model)
    ctrl = _controller_section(model, notes)
    if model.kind is ProcessKind.TRANSFER_FUNCTION:
        tfa = analyze_tf(model.transfer[0][0])
        rec = "fopdt_smc" if tfa.form == "fopdt" else "sopdt_smc"
        if tfa.form == "rational":
            notes.append("not a FOPDT/SOPDT model: identify one from its step response "
                         "(identify: sopdt) before designing the ch. 2 controllers")
        return Analysis(model=model, tf=tfa, controller=freeze(ctrl), recommended_scheme=rec,
                        minimum_phase=tfa.minimum_phase, notes=tuple(notes))
    try:
        ma = analyze_matrix(model.transfer)
    except ValueError as exc:
        raise AnalysisError(str(exc)) from None
    return Analysis(model=model, matrix=ma, controller=freeze(ctrl),
                    recommended_scheme="decentralized_smc", notes=tuple(notes))
