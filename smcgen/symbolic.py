"""Shared symbolic helpers: the "vanishes" test and exact-to-float evaluation.

"Vanishes" (docs/method.md, Analysis) means *symbolically zero after
simplification*. Deciding it by ``simplify`` alone is slow and, for large
expressions, unreliable; so :func:`vanishes` first evaluates the expression at
random rational points, at 30 and at 60 digits. A value that is the same to
20 digits at both precisions is a true value, and a non-zero one proves that
the expression does not vanish (however small it is: ``1e-40*x`` is not zero).
A value that shrinks with the precision is cancellation residue. If the
expression is numerically zero everywhere, simplification must confirm it; if
simplification cannot, the case is undecidable and an error, never a silent
guess.

Every step is bounded (docs/budgets.md): an expression over
:data:`~smcgen.budgets.MAX_DERIVED_NODES` is not evaluated, a power whose
exponent at a test point is over :data:`~smcgen.budgets.MAX_EXPONENT` is not
computed in exact arithmetic, and the simplifiers are only tried on
expressions within :data:`~smcgen.budgets.MAX_SIMPLIFY_NODES` whose
expansion stays within :data:`~smcgen.budgets.MAX_EXPANDED_TERMS`. Beyond a
budget the answer is :class:`~smcgen.budgets.BudgetExceeded` or
:class:`Undecidable`, never an unbounded computation.
"""
from __future__ import annotations

import cmath
import math
import random
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from smcgen import budgets
from smcgen.budgets import BudgetExceeded

__all__ = ["Undecidable", "vanishes", "to_float", "sample_point", "ExprSize",
           "expression_size", "expansion_size", "bounded_expand", "check_exponents",
           "check_derived_size", "float_value", "numeric_function", "short_str", "readable"]

_PREC = 30
_STABLE = 1e-20


class Undecidable(ArithmeticError):
    """An expression is zero at every test point but does not simplify to zero."""


# Sizes are capped here: beyond it every budget is exceeded anyway, and the cap keeps
# the arithmetic of nested powers (degree 100**depth) on small integers.
_CAP = 10**30


def _postorder(expr: sp.Basic):
    """Each distinct sub-expression once, arguments before the node (no recursion)."""
    seen = set()
    stack = [(expr, False)]
    while stack:
        node, done = stack.pop()
        if done:
            yield node
            continue
        if node in seen:
            continue
        seen.add(node)
        stack.append((node, True))
        stack.extend((a, False) for a in node.args if a not in seen)


@dataclass(frozen=True)
class ExprSize:
    """Size of an expression *as a tree*: shared sub-expressions are counted at every use.

    ``nodes`` is the tree size, ``depth`` its height, ``degree`` a bound on the
    polynomial degree (nested powers multiply; a function counts as its argument).
    """

    nodes: int
    depth: int
    degree: int


def expression_size(expr) -> ExprSize:
    """Tree size, depth and degree bound of ``expr``, in time linear in its distinct nodes.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> a1 = x + 1
    >>> a2 = a1*x + a1                     # a1 written out twice
    >>> expression_size(a2)
    ExprSize(nodes=8, depth=4, degree=2)
    >>> expression_size((x**3 + 1)**50).degree
    150
    """
    expr = sp.sympify(expr)
    nodes: dict = {}
    depth: dict = {}
    degree: dict = {}
    for e in _postorder(expr):
        args = e.args
        nodes[e] = min(_CAP, 1 + sum(nodes[a] for a in args))
        depth[e] = 1 + max((depth[a] for a in args), default=0)
        if e.is_Symbol:
            d = 1
        elif not args or e.is_number:
            d = 0
        elif e.is_Mul:
            d = sum(degree[a] for a in args)
        elif e.is_Pow:
            b, ex = args
            if ex.is_Number:
                d = degree[b] * math.ceil(min(abs(float(ex)), _CAP))
            else:
                d = degree[b] + degree[ex]
        else:                               # Add, functions, Min/Max: the largest argument
            d = max(degree[a] for a in args)
        degree[e] = min(_CAP, d)
    return ExprSize(nodes[expr], depth[expr], degree[expr])


def expansion_size(expr) -> int:
    """Upper bound on the number of terms ``sympy.expand`` produces anywhere in ``expr``.

    A sum adds the terms of its arguments, a product multiplies them, and the
    n-th power (integer part of the exponent) of a k-term sum has
    C(n + k - 1, k - 1) terms. Denominators and function arguments are expanded
    too (``expand`` is deep), so the bound is the largest over all sub-expressions.

    Examples
    --------
    >>> x, y, z = sp.symbols("x y z")
    >>> expansion_size((x + y + z + 1)**100)
    176851
    >>> len(sp.expand((x + 1)*(y + 1)).args) <= expansion_size((x + 1)*(y + 1))
    True
    """
    expr = sp.sympify(expr)
    terms: dict = {}
    worst = 1
    for e in _postorder(expr):
        args = e.args
        if e.is_Add:
            t = sum(terms[a] for a in args)
        elif e.is_Mul:
            t = 1
            for a in args:
                t = min(_CAP, t * terms[a])
        elif e.is_Pow:
            b, ex = args
            k = terms[b]
            if ex.is_Add:                   # b**(n + y) = b**n * b**y (expand's power_exp)
                ex = sum((a for a in ex.args if a.is_Number), sp.S.Zero)
            n = math.floor(min(abs(float(ex)), _CAP)) if ex.is_Number else 0
            full = 1 if k == 1 or n == 0 else min(_CAP, math.comb(min(n, 10**6) + k - 1, k - 1))
            t = full if ex.is_Number and ex > 0 else 1
            worst = max(worst, full)
        else:                               # atoms, functions: one term (args counted below)
            t = 1
        terms[e] = min(_CAP, t)
        worst = max(worst, terms[e])
    return worst


def bounded_expand(expr, what: str = "the expression"):
    """``sympy.expand(expr)`` if its :func:`expansion_size` is within the budget.

    Raises
    ------
    BudgetExceeded
        Naming ``what`` and the estimated number of terms.
    """
    est = expansion_size(expr)
    if est > budgets.MAX_EXPANDED_TERMS:
        raise BudgetExceeded(
            f"expanding {what} would give up to {_count(est)} terms, over the budget of "
            f"{budgets.MAX_EXPANDED_TERMS} (smcgen.budgets.MAX_EXPANDED_TERMS); write it "
            "with lower powers of sums or fewer nested let helpers")
    return sp.expand(expr)


def check_derived_size(expr, what: str) -> None:
    """Raise BudgetExceeded if a derived expression (a Lie derivative, Ψ_j) is too large."""
    n = expression_size(expr).nodes
    if n > budgets.MAX_DERIVED_NODES:
        raise BudgetExceeded(
            f"{what} has {_count(n)} nodes, over the budget of {budgets.MAX_DERIVED_NODES} "
            "(smcgen.budgets.MAX_DERIVED_NODES): repeated differentiation makes it too large; "
            "simplify the dynamics or the output (fewer nested let helpers, lower powers), "
            "or choose an output of lower relative degree")


def _count(n: int) -> str:
    return f"{n:,}".replace(",", " ") if n < _CAP else f"more than {_CAP:.0e}"


def check_exponents(expr, values: Mapping, boxes: Mapping | None = None,
                    what: str = "the expression") -> None:
    """Raise BudgetExceeded if a power's exponent is over MAX_EXPONENT once ``values``
    are substituted.

    Exponents that still hold symbols after the substitution are evaluated at
    the ends of their ``boxes`` (other symbols at -1 and 1, as :func:`vanishes`
    samples them). Nothing of ``expr`` outside the exponents is evaluated, so
    the check itself is cheap even where the substitution would not be (``2**n``
    with ``n = 10**9``).

    Examples
    --------
    >>> x, n = sp.symbols("x n")
    >>> check_exponents(x**n, {n: 3})
    >>> try:
    ...     check_exponents(x**n, {n: 10**9}, what="dynamics.x")
    ... except BudgetExceeded as exc:
    ...     print(str(exc)[:52])
    dynamics.x: the exponent n of a power is 1e+09 after
    """
    expr = sp.sympify(expr)
    boxes = boxes or {}
    limit = budgets.MAX_EXPONENT
    for e in _postorder(expr):
        if not e.is_Pow:
            continue
        ex = e.exp
        if ex.is_Number:
            vals = [ex]
        else:
            sub = sp.sympify(ex.xreplace(dict(values)))
            rest = sorted(sub.free_symbols, key=lambda s: s.name)
            if not rest:
                vals = [sub]
            else:
                ends = [[boxes.get(s, (-1, 1))[i] for s in rest] for i in (0, 1)]
                vals = [sub.xreplace({s: sp.Float(v) for s, v in zip(rest, end)})
                        for end in ends]
        if len(vals) == 1 and vals[0].is_Rational and not vals[0].is_Integer:
            base = sp.sympify(e.base.xreplace(dict(values)))
            if base.is_Rational and max(abs(base.p), base.q) >= 10**budgets.MAX_ROOT_DIGITS:
                raise BudgetExceeded(
                    f"{what}: a fractional power of an exact number with "
                    f"{int(max(abs(base.p), base.q).bit_length() * 0.30103) + 1} digits (more than "
                    f"{budgets.MAX_ROOT_DIGITS}, smcgen.budgets.MAX_ROOT_DIGITS) at the "
                    "operating point or a test point; round the numbers in the formula")
        for v in vals:
            try:
                mag = abs(complex(sp.sympify(v).evalf(15)))
            except (TypeError, ValueError, OverflowError):
                continue                   # not a number (yet): to_float reports it later
            if not mag <= limit:
                if math.isnan(mag):
                    continue
                shown = "" if ex.is_Number else f" {ex}"
                raise BudgetExceeded(
                    f"{what}: the exponent{shown} of a power is {mag:.3g} after substituting "
                    f"the parameters and operating values, over {limit} in magnitude "
                    "(smcgen.budgets.MAX_EXPONENT); check the formula and the parameter "
                    "values")


def sample_point(symbols: Sequence[sp.Symbol], boxes: Mapping[sp.Symbol, tuple],
                 rng: random.Random) -> dict:
    """Random exact rational values, one per symbol, inside the given boxes."""
    point = {}
    for s in symbols:
        lo, hi = boxes.get(s, (-1, 1))
        frac = sp.Rational(rng.randrange(1, 10**6), 10**6)
        point[s] = sp.nsimplify(lo) + (sp.nsimplify(hi) - sp.nsimplify(lo)) * frac
    return point


_CMATH = {sp.exp: cmath.exp, sp.log: cmath.log, sp.sin: cmath.sin, sp.cos: cmath.cos,
          sp.tan: cmath.tan, sp.tanh: cmath.tanh}


def _finite_complex(v: complex) -> complex:
    if not (math.isfinite(v.real) and math.isfinite(v.imag)):
        raise OverflowError("a value is outside the range of a double")
    return v


def float_value(expr, point: Mapping) -> complex:
    """Value of ``expr`` at ``point`` in double-precision complex arithmetic.

    Raises OverflowError when the value or any intermediate value is not a
    finite double (``exp(exp(exp(x)))`` at x = 10): exact evaluation of such an
    expression would not end, so :func:`vanishes` skips that test point and the
    loader refuses a formula that overflows at the operating point. Linear in
    the number of distinct sub-expressions.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> float_value(sp.sqrt(x) + 1, {x: 4})
    (3+0j)
    >>> float_value(sp.exp(sp.exp(sp.exp(x))), {x: 10})
    Traceback (most recent call last):
    ...
    OverflowError: a value is outside the range of a double
    """
    expr = sp.sympify(expr)
    val: dict = {}
    for e in _postorder(expr):
        if e in point:
            v = complex(float(sp.sympify(point[e]))) if not isinstance(point[e], complex) \
                else point[e]
        elif e.is_Number or e.is_NumberSymbol:
            v = complex(float(e))              # OverflowError for a huge integer
        elif e.is_Symbol:
            raise TypeError(f"no value for {e}")
        else:
            a = [val[x] for x in e.args]
            try:
                if e.is_Add:
                    v = sum(a, 0j)
                elif e.is_Mul:
                    v = 1 + 0j
                    for t in a:
                        v *= t
                elif e.is_Pow:
                    v = 0j if a[0] == 0 and a[1].real > 0 else a[0] ** a[1]
                elif e.func in _CMATH:
                    v = _CMATH[e.func](a[0])
                elif isinstance(e, sp.Abs):
                    v = complex(abs(a[0]))
                elif isinstance(e, (sp.Min, sp.Max)):
                    pick = min if isinstance(e, sp.Min) else max
                    v = complex(pick(t.real for t in a))
                else:                          # sign, Heaviside, DiracDelta, ...: by SymPy
                    v = complex(e.func(*[sp.Float(t.real) if t.imag == 0 else
                                         sp.Float(t.real) + sp.I * sp.Float(t.imag)
                                         for t in a]).evalf(15))
            except OverflowError:
                raise OverflowError("a value is outside the range of a double") from None
        val[e] = _finite_complex(v)
    return val[expr]


def _evaluable(e):
    e = sp.sympify(e)
    # the printer writes a rational's digits, and Python refuses over 4300 of them
    big = {r: sp.Float(r, 30) for r in e.atoms(sp.Rational)
           if max(abs(r.p), r.q) > 10**1000}
    if big:
        e = e.xreplace(big)
    if not e.has(sp.DiracDelta, sp.Heaviside):
        return e
    return (e.replace(sp.DiracDelta, lambda *a: sp.S.Zero)
             .replace(sp.Heaviside, lambda a, *rest: (sp.sign(a) + 1) / 2))


def numeric_function(args, expr, module: str = "numpy"):
    """``sympy.lambdify(args, expr, module)`` that also works for derivatives of abs, sign,
    min and max.

    Differentiating them gives DiracDelta and Heaviside: NumPy has no DiracDelta,
    and SymPy's printer writes Heaviside as a Piecewise by solving an inequality,
    without bound for an argument of high degree. Away from its jump DiracDelta
    is 0, and Heaviside(a) = (sign(a) + 1)/2 everywhere (1/2 at 0, as SymPy's).

    Examples
    --------
    >>> x = sp.Symbol("x", real=True)
    >>> float(numeric_function([x], sp.diff(sp.Max(x**3, 1), x))(2.0))
    12.0
    """
    if isinstance(expr, sp.MatrixBase):
        expr = expr.applyfunc(_evaluable)
    elif isinstance(expr, (list, tuple)):
        expr = [_evaluable(e) for e in expr]
    else:
        expr = _evaluable(expr)
    return sp.lambdify(args, expr, module)


def _value(expr: sp.Expr, point: dict, prec: int = _PREC):
    if any(p.is_Pow and not p.exp.is_Number for p in _postorder(expr)):
        # a symbolic exponent at a rational point is an exact root of a rational, which
        # SymPy searches by factoring without bound: substitute numerically instead
        v = expr.evalf(prec, subs=point)
    else:
        v = expr.xreplace(point).evalf(prec)
    if not v.is_number:
        raise Undecidable(f"could not evaluate {short_str(expr)} numerically")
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
    size = expression_size(expr)
    if size.nodes > budgets.MAX_DERIVED_NODES:
        raise BudgetExceeded(
            f"an expression of {_count(size.nodes)} nodes is too large to test for zero "
            f"(budget {budgets.MAX_DERIVED_NODES}, smcgen.budgets.MAX_DERIVED_NODES); "
            "simplify the model's formulas")
    boxes = dict(boxes or {})
    rng = random.Random(seed)
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    for _ in range(points if syms else 1):
        point = sample_point(syms, boxes, rng)
        check_exponents(expr, point, what="an expression tested for zero")
        try:
            # exact evaluation only where every intermediate value fits a double
            float_value(expr, point)
            if _truly_nonzero(expr, point):
                return False
        except (ZeroDivisionError, TypeError, OverflowError, ValueError):
            continue
    # The simplifiers have no bound of their own: try them only on small expressions.
    expand_ok = expansion_size(expr) <= budgets.MAX_EXPANDED_TERMS
    small = expand_ok and size.nodes <= budgets.MAX_SIMPLIFY_NODES
    tried = [(sp.expand, expand_ok), (lambda e: sp.cancel(sp.together(e)), small),
             (sp.simplify, small)]
    for simplifier, allowed in tried:
        if allowed and simplifier(expr) == 0:
            return True
    if not small:
        raise Undecidable(f"an expression of {_count(size.nodes)} nodes is zero at every "
                          "test point, and is too large for simplification to prove it "
                          f"(budgets MAX_SIMPLIFY_NODES = {budgets.MAX_SIMPLIFY_NODES}, "
                          f"MAX_EXPANDED_TERMS = {budgets.MAX_EXPANDED_TERMS})")
    raise Undecidable(f"{short_str(expr)} is zero at every test point but does not simplify "
                      "to zero")


def readable(expr, max_q: int = 1000):
    """``expr`` with long exact rationals (the deviation offsets, 249991431/500000000) as
    8-digit floats: those with a denominator over ``max_q`` or a numerator over
    1000 ``max_q``; small ones (1/10, 99/23) stay exact. For display only. Above the
    default ``max_q`` the arguments of functions are left alone (a float there is evaluated:
    exp(8860/10443) would become a number).

    >>> x = sp.Symbol("x")
    >>> readable(x / 10 + sp.Rational(249991431, 500000000))
    x/10 + 0.49998286
    """
    expr = sp.sympify(expr)
    big = {r: sp.Float(r, 8) for r in _rationals(expr, functions=max_q <= 1000)
           if not r.is_Integer and (abs(r.q) > max_q or abs(r.p) > 1000 * max_q)}
    return expr.xreplace(big) if big else expr


def _rationals(expr, functions: bool) -> set:
    """The Rational atoms of ``expr``; without ``functions``, not those inside a function's
    arguments (a float there is evaluated, and exp(−E/(R T)) would become one number)."""
    if functions:
        return expr.atoms(sp.Rational)
    out, stack = set(), [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, sp.Rational):
            out.add(e)
        elif not isinstance(e, sp.Function):
            stack.extend(e.args)
    return out


def short_str(expr, limit: int = 200) -> str:
    """str(expr), shortened; Python refuses to print integers of over 4300 digits."""
    try:
        text = str(expr)
    except ValueError:
        return "an expression with very long numbers"
    return text if len(text) <= limit else text[:limit] + " ..."


def to_float(expr) -> float:
    """Evaluate an exact constant SymPy expression to a Python float."""
    v = sp.sympify(expr).evalf(30)
    if not v.is_number or v.has(sp.I) or not v.is_finite:
        raise ValueError(f"{short_str(expr)} is not a finite real number")
    return float(v)
