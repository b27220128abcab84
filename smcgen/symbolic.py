"""Shared symbolic helpers: the "vanishes" test and exact-to-float evaluation.

"Vanishes" (SPEC, Pipeline stage 2) means *symbolically zero after
simplification*. Deciding it by ``simplify`` alone is slow and, for large
expressions, unreliable; so :func:`vanishes` first evaluates the expression at
random rational points, at 30 and at 60 digits. A value that is the same to
20 digits at both precisions is a true value, and a non-zero one proves that
the expression does not vanish (however small it is: ``1e-40*x`` is not zero).
A value that shrinks with the precision is cancellation residue. If the
expression is numerically zero everywhere, simplification must confirm it; if
simplification cannot, the case is undecidable and an error, never a silent
guess.
"""
from __future__ import annotations

import random
from collections.abc import Mapping, Sequence

import sympy as sp

__all__ = ["Undecidable", "vanishes", "to_float", "sample_point"]

_PREC = 30
_STABLE = 1e-20


class Undecidable(ArithmeticError):
    """An expression is zero at every test point but does not simplify to zero."""


def sample_point(symbols: Sequence[sp.Symbol], boxes: Mapping[sp.Symbol, tuple],
                 rng: random.Random) -> dict:
    """Random exact rational values, one per symbol, inside the given boxes."""
    point = {}
    for s in symbols:
        lo, hi = boxes.get(s, (-1, 1))
        frac = sp.Rational(rng.randrange(1, 10**6), 10**6)
        point[s] = sp.nsimplify(lo) + (sp.nsimplify(hi) - sp.nsimplify(lo)) * frac
    return point


def _value(expr: sp.Expr, point: dict, prec: int = _PREC):
    v = expr.xreplace(point).evalf(prec)
    if not v.is_number:
        raise Undecidable(f"could not evaluate {expr} numerically")
    return v


def _truly_nonzero(expr: sp.Expr, point: dict) -> bool:
    """The value at ``point`` is non-zero and stable under a doubling of precision."""
    lo = complex(_value(expr, point, _PREC))
    hi = complex(_value(expr, point, 2 * _PREC))
    if hi == 0:
        return False
    return abs(lo - hi) <= _STABLE * abs(hi)


def vanishes(expr: sp.Expr, boxes: Mapping[sp.Symbol, tuple] | None = None,
             points: int = 4, seed: int = 0) -> bool:
    """True iff ``expr`` is identically zero (over the symbols' boxes).

    Parameters
    ----------
    expr : sympy.Expr
    boxes : mapping, optional
        Symbol -> (low, high) sampling box; other symbols use (-1, 1).
    points : int
        Number of random test points.

    Raises
    ------
    Undecidable
        Zero at every test point, but simplification does not prove it.

    Examples
    --------
    >>> x = sp.Symbol("x", real=True)
    >>> vanishes(sp.sin(x)**2 + sp.cos(x)**2 - 1)
    True
    >>> vanishes(x * sp.exp(x))
    False
    """
    expr = sp.sympify(expr)
    if expr == 0:
        return True
    boxes = dict(boxes or {})
    rng = random.Random(seed)
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    for _ in range(points if syms else 1):
        try:
            if _truly_nonzero(expr, sample_point(syms, boxes, rng)):
                return False
        except (ZeroDivisionError, TypeError, OverflowError):
            continue
    for simplifier in (sp.expand, lambda e: sp.cancel(sp.together(e)), sp.simplify):
        if simplifier(expr) == 0:
            return True
    raise Undecidable(f"{expr} is zero at every test point but does not simplify to zero")


def to_float(expr) -> float:
    """Evaluate an exact constant SymPy expression to a Python float."""
    v = sp.sympify(expr).evalf(30)
    if not v.is_number or v.has(sp.I) or not v.is_finite:
        raise ValueError(f"{expr} is not a finite real number")
    return float(v)
