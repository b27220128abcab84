"""Lie derivatives and relative degrees, eqs. (3.2)-(3.3).

L_v φ(x) = ∂φ/∂x · v(x). The relative degree ρ = min{m : L_g L_f^{m-1} h ≠ 0}
(3.3); κ and w are the same index for Δf and Δg. "≠ 0" is decided by
:func:`smcgen.symbolic.vanishes` (symbolically zero after simplification);
a derivative that is not identically zero but is zero at the operating point
is reported, never taken as zero.

The derivatives are SymPy's, made by :class:`~smcgen.analysis.derivative.Differentiator`
(the same expressions in time linear in their distinct sub-expressions), one memo shared
along the chain L_f^k h and its L_g, L_Δf, L_Δg.

Every derivative is measured as it is made: one over
smcgen.budgets.MAX_DERIVED_NODES ends the analysis with an error naming it
(docs/budgets.md), before it is tested, expanded or passed on.

Given a :class:`~smcgen.analysis.graph.LieGraph`, the chain continues as an expression
graph once L_f^k h is over :data:`~smcgen.budgets.SYMPY_CHAIN_NODES` tree nodes: the later
derivatives are :class:`~smcgen.analysis.graph.GraphExpr`, tested for zero and evaluated
on the graph, their SymPy form made only when asked for (decision 92).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from smcgen import budgets
from smcgen.analysis.derivative import Differentiator
from smcgen.analysis.graph import GraphExpr, LieGraph
from smcgen.budgets import BudgetExceeded
from smcgen.errors import AnalysisError
from smcgen.symbolic import (
    Undecidable,
    bounded_expand,
    check_derived_size,
    expression_size,
    to_float,
    vanishes,
)

__all__ = ["lie_derivative", "chain_lie", "RelativeDegree", "relative_degree",
           "first_nonvanishing"]


def lie_derivative(phi: sp.Expr, field: Sequence[sp.Expr], x: Sequence[sp.Symbol],
                   diff: Differentiator | None = None) -> sp.Expr:
    """L_field φ = Σ_i ∂φ/∂x_i field_i, eq. (3.2).

    ``diff`` keeps its memo across calls (pass one along a chain of derivatives); the
    result is ``sp.Add(*[sp.diff(phi, x_i) * field_i])`` either way.

    Examples
    --------
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> lie_derivative(x1 * x2, [x2, -x1], [x1, x2])
    -x1**2 + x2**2
    """
    d = Differentiator() if diff is None else diff
    if d.reference:
        return sp.Add(*[sp.diff(phi, xi) * fi for xi, fi in zip(x, field)])
    return d.directional(phi, field, x)


def _lie(phi, field, x, what: str, diff: Differentiator | None = None) -> sp.Expr:
    """lie_derivative, refused when over the derived-size budget."""
    out = lie_derivative(phi, field, x, diff)
    check_derived_size(out, what)
    return out


def chain_lie(phi, field: Sequence[sp.Expr], name: str, x: Sequence[sp.Symbol], what: str,
              diff: Differentiator, graph: LieGraph | None = None, grow: bool = False):
    """L_field φ of a member of the chain: SymPy for a SymPy φ, a GraphExpr for a GraphExpr φ
    (``name`` is the field's name in ``graph``: "f", "g", "Δf" or "Δg").

    ``grow``: a SymPy φ over :data:`~smcgen.budgets.SYMPY_CHAIN_NODES` tree nodes has its
    derivative made on ``graph`` (when one is given): the chain leaves SymPy there.
    """
    if isinstance(phi, GraphExpr):
        return GraphExpr(what, phi.graph.lie(phi.sx, name), phi.graph,
                         lambda: _lie(sp.sympify(phi), field, x, what, diff), phi.sx, name)
    if (grow and graph is not None and expression_size(phi).nodes > budgets.SYMPY_CHAIN_NODES
            and graph.available()):
        phi_sx = graph.from_sympy(phi)
        return GraphExpr(what, graph.lie(phi_sx, name), graph,
                         lambda: _lie(phi, field, x, what, diff), phi_sx, name)
    return _lie(phi, field, x, what, diff)


def _scale(expr, at_op) -> float:
    """Largest |term| at the operating point (of the expansion, when within budget)."""
    try:
        terms = sp.Add.make_args(bounded_expand(expr))
    except BudgetExceeded:
        terms = sp.Add.make_args(expr)
    return max(abs(to_float(t.xreplace(at_op))) for t in terms)


def _is_zero(expr, boxes, what: str) -> bool:
    """Whether ``expr`` vanishes identically: SymPy's test (:func:`vanishes`) for a SymPy
    expression; for a GraphExpr (L_field φ, which knows its φ and field) the graph's, and
    SymPy's when the graph cannot decide."""
    if isinstance(expr, GraphExpr):
        zero, expr.largest_seen = expr.graph.vanishes(expr.sx, expr.parent, expr.field, boxes)
        if zero is not None:
            return zero
        try:
            expr = sp.sympify(expr)
        except BudgetExceeded:
            raise AnalysisError(f"cannot decide whether {what} vanishes: it is zero at every "
                                "test point of its expression graph, and its SymPy form is "
                                "over the budget for simplification; rewrite the model in a "
                                "simpler form") from None
    try:
        return vanishes(expr, boxes)
    except BudgetExceeded as exc:
        raise BudgetExceeded(f"{what}: {exc}") from None
    except Undecidable:
        raise AnalysisError(f"cannot decide whether {what} vanishes: it is zero at every test "
                            "point but does not simplify to zero; rewrite the model in a "
                            "simpler form (e.g. expand or cancel common factors)") from None


def _value_at_op(lg, at_op: dict, d: Differentiator) -> tuple[float, float]:
    """(L_g L_f^{ρ-1} h at the operating point, the scale it is compared with)."""
    if isinstance(lg, GraphExpr):
        # the scale of a graph: its largest |value| at the identity test's points
        value = lg.graph.value(lg.sx, at_op)
        return value, max(1.0, abs(value), lg.largest_seen)
    return to_float(d.at(lg, at_op)), max(1.0, _scale(lg, at_op))


@dataclass(frozen=True)
class RelativeDegree:
    """ρ with the chain L_f^k h (k = 0..ρ) and the first non-vanishing L_g L_f^{ρ-1} h."""

    rho: int
    lf: tuple               # L_f^k h, k = 0..ρ (SymPy, or GraphExpr past SYMPY_CHAIN_NODES)
    lg: sp.Expr             # L_g L_f^{ρ-1} h
    lg_at_op: float         # its value at the operating point
    vanishing_at_op: bool   # not identically zero, but zero at the operating point
    diff: Differentiator | None = dataclasses.field(default=None, compare=False, repr=False)
    """the memo the chain was made with, for the later derivatives of the same chain"""


def relative_degree(h, f, g, x, boxes, at_op: dict,
                    diff: Differentiator | None = None,
                    graph: LieGraph | None = None) -> RelativeDegree:
    """Relative degree of y = h(x) for ẋ = f + g u, eq. (3.3).

    ``graph``: the fields f and g as a :class:`~smcgen.analysis.graph.LieGraph`, for the
    chain past :data:`~smcgen.budgets.SYMPY_CHAIN_NODES`.

    Raises
    ------
    AnalysisError
        If every L_g L_f^{m-1} h, m = 1..n, vanishes (the input never reaches the output).
    """
    n = len(x)
    d = Differentiator() if diff is None else diff
    lf = [h]
    for m in range(1, n + 1):
        what = f"L_g L_f^{m - 1} h"
        lg = chain_lie(lf[-1], g, "g", x, what, d, graph, grow=True)
        if not _is_zero(lg, boxes, what):
            value, scale = _value_at_op(lg, at_op, d)
            lf.append(chain_lie(lf[-1], f, "f", x, f"L_f^{m} h", d, graph, grow=True))
            return RelativeDegree(m, tuple(lf), lg, value, abs(value) < 1e-12 * scale, d)
        lf.append(chain_lie(lf[-1], f, "f", x, f"L_f^{m} h", d, graph, grow=True))
    raise AnalysisError(f"the input never reaches the output: L_g L_f^k h vanishes for "
                        f"k = 0..{n - 1}; choose an output that the input affects")


def first_nonvanishing(lf: Sequence[sp.Expr], field: Sequence[sp.Expr], x, boxes, f=None,
                       name: str = "Δ", diff: Differentiator | None = None,
                       graph: LieGraph | None = None) -> int | None:
    """min{m : L_field L_f^{m-1} h ≠ 0} over m = 1..n, or None
    (κ, w of docs/model-format.md §6).

    ``lf`` holds L_f^k h for k = 0.. at least ρ-1; it is extended with ``f`` as needed.
    ``name`` is the field's name ("Δf" or "Δg", also its name in ``graph``).
    """
    if all(_is_zero(c, boxes, f"{name} component") for c in field):
        return None
    d = Differentiator() if diff is None else diff
    chain = list(lf)
    n = len(x)
    for m in range(1, n + 1):
        while len(chain) < m:
            chain.append(chain_lie(chain[-1], f, "f", x, f"L_f^{len(chain)} h", d, graph,
                                   grow=True))
        what = f"L_{name} L_f^{m - 1} h"
        if not _is_zero(chain_lie(chain[m - 1], field, name, x, what, d, graph, grow=True),
                        boxes, what):
            return m
    return None
