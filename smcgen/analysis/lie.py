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
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from smcgen.analysis.derivative import Differentiator
from smcgen.budgets import BudgetExceeded
from smcgen.errors import AnalysisError
from smcgen.symbolic import (
    Undecidable,
    bounded_expand,
    check_derived_size,
    to_float,
    vanishes,
)

__all__ = ["lie_derivative", "RelativeDegree", "relative_degree", "first_nonvanishing"]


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


def _scale(expr, at_op) -> float:
    """Largest |term| at the operating point (of the expansion, when within budget)."""
    try:
        terms = sp.Add.make_args(bounded_expand(expr))
    except BudgetExceeded:
        terms = sp.Add.make_args(expr)
    return max(abs(to_float(t.xreplace(at_op))) for t in terms)


def _is_zero(expr, boxes, what: str) -> bool:
    try:
        return vanishes(expr, boxes)
    except BudgetExceeded as exc:
        raise BudgetExceeded(f"{what}: {exc}") from None
    except Undecidable:
        raise AnalysisError(f"cannot decide whether {what} vanishes: it is zero at every test "
                            "point but does not simplify to zero; rewrite the model in a "
                            "simpler form (e.g. expand or cancel common factors)") from None


@dataclass(frozen=True)
class RelativeDegree:
    """ρ with the chain L_f^k h (k = 0..ρ) and the first non-vanishing L_g L_f^{ρ-1} h."""

    rho: int
    lf: tuple               # L_f^k h, k = 0..ρ
    lg: sp.Expr             # L_g L_f^{ρ-1} h
    lg_at_op: float         # its value at the operating point
    vanishing_at_op: bool   # not identically zero, but zero at the operating point
    diff: Differentiator | None = dataclasses.field(default=None, compare=False, repr=False)
    """the memo the chain was made with, for the later derivatives of the same chain"""


def relative_degree(h, f, g, x, boxes, at_op: dict,
                    diff: Differentiator | None = None) -> RelativeDegree:
    """Relative degree of y = h(x) for ẋ = f + g u, eq. (3.3).

    Raises
    ------
    AnalysisError
        If every L_g L_f^{m-1} h, m = 1..n, vanishes (the input never reaches the output).
    """
    n = len(x)
    d = Differentiator() if diff is None else diff
    lf = [h]
    for m in range(1, n + 1):
        lg = _lie(lf[-1], g, x, f"L_g L_f^{m - 1} h", d)
        if not _is_zero(lg, boxes, f"L_g L_f^{m - 1} h"):
            value = to_float(d.at(lg, at_op))
            scale = max(1.0, _scale(lg, at_op))
            lf.append(_lie(lf[-1], f, x, f"L_f^{m} h", d))
            return RelativeDegree(m, tuple(lf), lg, value, abs(value) < 1e-12 * scale, d)
        lf.append(_lie(lf[-1], f, x, f"L_f^{m} h", d))
    raise AnalysisError(f"the input never reaches the output: L_g L_f^k h vanishes for "
                        f"k = 0..{n - 1}; choose an output that the input affects")


def first_nonvanishing(lf: Sequence[sp.Expr], field: Sequence[sp.Expr], x, boxes, f=None,
                       name: str = "Δ", diff: Differentiator | None = None) -> int | None:
    """min{m : L_field L_f^{m-1} h ≠ 0} over m = 1..n, or None
    (κ, w of docs/model-format.md §6).

    ``lf`` holds L_f^k h for k = 0.. at least ρ-1; it is extended with ``f`` as needed.
    """
    if all(_is_zero(c, boxes, f"{name} component") for c in field):
        return None
    d = Differentiator() if diff is None else diff
    chain = list(lf)
    n = len(x)
    for m in range(1, n + 1):
        while len(chain) < m:
            chain.append(_lie(chain[-1], f, x, f"L_f^{len(chain)} h", d))
        if not _is_zero(_lie(chain[m - 1], field, x, f"L_{name} L_f^{m - 1} h", d), boxes,
                        f"L_{name} L_f^{m - 1} h"):
            return m
    return None
