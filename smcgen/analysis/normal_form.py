"""Normal form (3.4)-(3.12) and zero dynamics of a minimum-phase candidate output.

ξ = (h, L_f h, …, L_f^{ρ-1} h); η with L_g η = 0, either given in the model
file (verified) or found automatically: for a constant g, rows of the null
space of gᵀ (unit vectors first, so η is a state when possible, as the thesis
chooses in (3.35) and (5.60)); for a state-dependent g, the states x_j with
g_j ≡ 0. When these are too few and ``fallback`` is set (a minimum-phase output), the
missing η are linear, ∂η/∂x · g(0) = 0 (rows of the null space of g(0)ᵀ): the *local*
zero dynamics of the linearization at the operating point, whose eigenvalues are the
linearization zeros (eta_source "linearized", with a note). T = (ξ, η) must be a local
diffeomorphism at 0. The zero dynamics
η̇ = q(0, η) (3.10) are linearized as ∂q/∂η = ∇(L_f η)(0) · (∂T/∂x(0))⁻¹[:, ρ:],
and written out symbolically when ξ = 0 can be solved for the other states.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen import budgets
from smcgen.analysis.derivative import Differentiator
from smcgen.analysis.graph import GraphExpr, LieGraph
from smcgen.analysis.lie import chain_lie, lie_derivative
from smcgen.budgets import BudgetExceeded
from smcgen.errors import AnalysisError
from smcgen.symbolic import (
    Undecidable,
    bounded_expand,
    check_derived_size,
    expansion_size,
    expression_size,
    vanishes,
)

__all__ = ["NormalFormResult", "normal_form"]

_eta = sp.Symbol("eta", real=True)


@dataclass(frozen=True)
class NormalFormResult:
    xi: tuple
    eta: tuple
    eta_source: str                  # "given" | "auto" | "linearized"
    a: sp.Expr                       # L_g L_f^{ρ-1} h          (3.6)
    b: sp.Expr                       # L_f^ρ h                  (3.8)
    da: sp.Expr                      # L_Δg L_f^{ρ-1} h         (3.7)
    db: sp.Expr                      # L_Δf L_f^{ρ-1} h         (3.9)
    q: tuple                         # L_f η_i                  (3.10), in x
    phi: tuple                       # (L_Δf η_i, L_Δg η_i): φ_i = first + second·u  (3.11)
    zero_dynamics: tuple | None      # q(0, η) in the η symbols, when solvable
    eta_symbols: tuple
    zd_matrix: np.ndarray            # linearization of the zero dynamics
    zd_eigenvalues: np.ndarray
    note: str | None = None          # what the analysis should tell (the linearized fallback)


def _rank(rows: list) -> int:
    if not rows:
        return 0
    return int(np.linalg.matrix_rank(np.array(rows, dtype=float), tol=1e-9))


def _grad0(e, x, at_op, diff: Differentiator | None = None):
    if isinstance(e, GraphExpr):
        return e.graph.gradient(e.sx, at_op)
    d = Differentiator() if diff is None else diff
    out = []
    for xi in x:
        dx = d.diff(e, xi)
        out.append(0.0 if dx is sp.S.Zero else float(d.at(dx, at_op).evalf(30)))
    return out


def _null_space_candidates(g_nom, x) -> list:
    """Linear η with ∂η/∂x · g = 0 for the constant vector ``g_nom``: the states whose
    entry is 0 first (η is a state where possible), then the null space of g_nomᵀ."""
    gv = sp.Matrix([[sp.nsimplify(gi) for gi in g_nom]])
    out = [x[j] for j in range(len(x)) if gv[j] == 0]
    for vec in gv.nullspace():
        vec = vec / max(abs(v) for v in vec)
        out.append(sp.Add(*[c * xj for c, xj in zip(vec, x)]))
    return out


def _pick(candidates, rows, need, x, at_op, diff: Differentiator | None = None) -> list:
    """Candidates whose gradients at 0 are independent of ``rows`` (extended in place)."""
    chosen = []
    for c in candidates:
        if len(chosen) == need:
            break
        r = _grad0(c, x, at_op, diff)
        if _rank(rows + [r]) == len(rows) + 1:
            rows.append(r)
            chosen.append(c)
    return chosen


def _auto_eta(xi, g, x, at_op, boxes, fallback: bool = False,
              diff: Differentiator | None = None) -> tuple[list, bool]:
    """(η, whether some of it is the linearized fallback)."""
    n, rho = len(x), len(xi)
    need = n - rho
    rows = [_grad0(e, x, at_op, diff) for e in xi]
    g_nom = [gi.xreplace(at_op) for gi in g]
    candidates: list = []
    if all(sp.sympify(gi).is_number for gi in g):
        candidates = _null_space_candidates(g_nom, x)
    else:
        for j in range(n):
            try:
                if vanishes(g[j], boxes):
                    candidates.append(x[j])
            except Undecidable:
                continue
    chosen = _pick(candidates, rows, need, x, at_op, diff)
    linear = False
    if len(chosen) < need and fallback:
        more = _pick(_null_space_candidates(g_nom, x), rows, need - len(chosen), x, at_op,
                     diff)
        chosen += more
        linear = bool(more)
    if len(chosen) < need:
        raise AnalysisError(
            f"no coordinates η with L_g η = 0 found automatically ({len(chosen)} of {need}); "
            "give them in the model file as normal_form: {eta: [...]} (expressions of the "
            "states with ∂η/∂x · g(x) = 0, independent of the output derivatives)")
    return chosen, linear


def _symbolic_zero_dynamics(xi, eta, q, x):
    """q(0, η) with η the new symbols, if η are states and ξ = 0 is solvable."""
    if not all(e in x for e in eta):
        return None, None
    if any(isinstance(e, GraphExpr) for e in xi):      # far beyond what solve() can do
        return None, None
    others = [xi_ for xi_ in x if xi_ not in eta]
    eta_syms = tuple(sp.Symbol(f"eta{i + 1}" if len(eta) > 1 else "eta", real=True)
                     for i in range(len(eta)))
    eqs = list(xi)
    # Poly() and solve() expand: beyond the budget the zero dynamics stay numeric only
    if any(expansion_size(e) > budgets.MAX_EXPANDED_TERMS for e in eqs):
        return None, eta_syms
    if not others:
        sol = {}
    else:
        try:
            if not all(sp.Poly(e, *others).total_degree() <= 2 for e in eqs) or len(others) > 3:
                return None, eta_syms
        except sp.PolynomialError:
            return None, eta_syms
        subs_eta = dict(zip(eta, eta_syms))
        sols = sp.solve([e.xreplace(subs_eta) for e in eqs], others, dict=True)
        at_zero = {s: sp.S.Zero for s in eta_syms}
        good = [s for s in sols if all(abs(complex(v.xreplace(at_zero).evalf())) < 1e-12
                                       for v in s.values())]
        if len(good) != 1:
            return None, eta_syms
        sol = good[0]
    subs = {**dict(zip(eta, eta_syms)), **sol}
    # expand + factor_terms gives the thesis's form (3.41), −η(1 + …), at a fraction of
    # simplify()'s first-call cost (it is on the compile path)
    try:
        zd = tuple(sp.factor_terms(bounded_expand(qi.xreplace(subs))) for qi in q)
    except BudgetExceeded:
        return None, eta_syms
    return zd, eta_syms


def normal_form(lf, rho, f, g, df, dg, x, eta_given, at_op, boxes,
                fallback: bool = False, diff: Differentiator | None = None,
                graph: LieGraph | None = None) -> NormalFormResult:
    """Normal form quantities (3.4)-(3.11) and the zero dynamics; see module docstring.

    ``fallback``: when η is not given and not found with L_g η ≡ 0, complete it with
    linear coordinates at the operating point (local zero dynamics) instead of raising.
    ``diff``: the memo the chain ``lf`` was made with (the derivatives below are of the
    same expressions); ``graph``: the chain's expression graph, for members of ``lf`` that
    are :class:`~smcgen.analysis.graph.GraphExpr` (a, Δa, Δb are then graphs too).
    """
    n = len(x)
    d = Differentiator() if diff is None else diff
    xi = tuple(lf[:rho])
    if eta_given is not None:
        if len(eta_given) != n - rho:
            raise AnalysisError(f"normal_form.eta has {len(eta_given)} entries; with n = {n} "
                                f"and relative degree {rho} it needs {n - rho}")
        for i, e in enumerate(eta_given):
            lg = lie_derivative(e, g, x, d)
            try:
                ok = vanishes(lg, boxes)
            except Undecidable:
                ok = False
            if not ok:
                # simplify() only within its budget: it has no bound of its own
                small = expression_size(lg).nodes <= budgets.MAX_SIMPLIFY_NODES
                shown = sp.simplify(lg) if small else lg
                raise AnalysisError(f"normal_form.eta[{i}] = {e} does not satisfy L_g η = 0 "
                                    f"(L_g η = {shown}); choose "
                                    "η with ∂η/∂x · g(x) = 0")
        eta, source = tuple(eta_given), "given"
    else:
        found, linear = _auto_eta(xi, g, x, at_op, boxes, fallback, d)
        eta, source = tuple(found), "linearized" if linear else "auto"
    J = np.array([_grad0(e, x, at_op, d) for e in xi + eta], dtype=float)
    if np.linalg.matrix_rank(J, tol=1e-9) < n:
        raise AnalysisError("T(x) = (ξ, η) is not a local diffeomorphism at the operating "
                            "point (its Jacobian is singular); choose other η")
    last = lf[rho - 1]
    a = chain_lie(last, g, "g", x, "L_g L_f^{ρ-1} h", d, graph, grow=True)
    b = lf[rho]
    da = chain_lie(last, dg, "Δg", x, "L_Δg L_f^{ρ-1} h", d, graph, grow=True)
    db = chain_lie(last, df, "Δf", x, "L_Δf L_f^{ρ-1} h", d, graph, grow=True)
    q = tuple(lie_derivative(e, f, x, d) for e in eta)
    phi = tuple((lie_derivative(e, df, x, d), lie_derivative(e, dg, x, d)) for e in eta)
    for what, e in [("L_g L_f^{ρ-1} h", a), ("L_Δg L_f^{ρ-1} h", da), ("L_Δf L_f^{ρ-1} h", db),
                    *[(f"L_f η_{i + 1}", qi) for i, qi in enumerate(q)],
                    *[(f"L_Δ η_{i + 1}", p) for i, pair in enumerate(phi) for p in pair]]:
        if not isinstance(e, GraphExpr):      # a graph is measured as it is made
            check_derived_size(e, what)
    Jinv = np.linalg.inv(J)
    if n > rho:
        dq = np.array([_grad0(qi, x, at_op, d) for qi in q], dtype=float)
        zd_matrix = dq @ Jinv[:, rho:]
        eig = np.sort_complex(np.linalg.eigvals(zd_matrix).astype(complex))
    else:
        zd_matrix = np.zeros((0, 0))
        eig = np.array([], dtype=complex)
    zd, eta_syms = (None, ()) if n == rho else _symbolic_zero_dynamics(xi, eta, q, x)
    note = None
    if source == "linearized":
        # L_g η vanishes only at the operating point: q(0, η) is not the nonlinear zero
        # dynamics, only its linearization (whose eigenvalues are the linearization zeros)
        zd = None
        note = ("η with L_g η ≡ 0 not found automatically (g depends on the states); the "
                f"zero dynamics are the local ones at the operating point, η = "
                f"({', '.join(str(e) for e in eta)}) with ∂η/∂x · g(0) = 0, and the "
                "minimum-phase verdict comes from the linearization zeros; give "
                "normal_form: {eta: [...]} for the nonlinear zero dynamics")
    return NormalFormResult(xi, eta, source, a, b, da, db, q, phi, zd,
                            tuple(eta_syms or ()), zd_matrix, eig, note)
