"""SymPy's own derivative, in time linear in the expression's distinct sub-expressions.

``sympy.diff`` differentiates a tree by calling ``diff`` on every argument, and each of
those calls walks its whole sub-tree again (``free_symbols`` to exit early, ``is_zero``
on the result, a ``replace`` for unevaluated derivatives): the cost is the size times
the depth, and repeated Lie derivatives L_f^k h are deep. :class:`Differentiator`
applies exactly SymPy's rules (Add, Mul, Pow and the one-argument elementary functions,
as ``sympy.core`` 1.14 defines them) with the recursion memoized per (sub-expression,
symbol) and free symbols cached, and hands every other node (abs, sign, min, max,
Heaviside, ...) to ``sympy.diff`` itself. The result is the expression ``sympy.diff``
gives, node for node (tests/analysis/test_fast_lie.py checks it on every shipped model),
so what is printed and emitted from it does not change; only the time does
(docs/architecture-decisions.md, A-h1).
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence

import sympy as sp
from sympy.core.function import ArgumentIndexError, Function
from sympy.ntheory.multinomial import multinomial_coefficients_iterator

__all__ = ["Differentiator", "sympy_reference"]

# benchmarks/bench_analysis_scaling.py times the plain sympy.diff path beside this one
_REFERENCE = [False]


@contextlib.contextmanager
def sympy_reference() -> Iterator[None]:
    """Within the block, every new :class:`Differentiator` calls ``sympy.diff`` itself
    (the path before A-h1), for timing and cross-checks only."""
    old = _REFERENCE[0]
    _REFERENCE[0] = True
    try:
        yield
    finally:
        _REFERENCE[0] = old

# Function subclasses that differentiate by Function._eval_derivative (the chain rule
# over fdiff) and whose fdiff holds no unevaluated Derivative
_CHAIN_RULE = (sp.exp, sp.log, sp.sin, sp.cos, sp.tan, sp.tanh)


def _is_plain(cls, base) -> bool:
    """``cls`` differentiates exactly as ``base`` does (no override on the way)."""
    return (cls._eval_derivative is base._eval_derivative
            and cls._eval_derivative_n_times is base._eval_derivative_n_times)


class Differentiator:
    """∂e/∂v with SymPy's rules, memoized across calls (so along a chain L_f^k h).

    Examples
    --------
    >>> x, y = sp.symbols("x y")
    >>> d = Differentiator()
    >>> e = sp.exp(x * y) + (x + 1)**3
    >>> d.diff(e, x) == sp.diff(e, x)
    True
    """

    def __init__(self) -> None:
        self.reference = _REFERENCE[0]
        self._memo: dict = {}       # (expr, symbol) -> (derivative, fell back to SymPy)
        self._free: dict = {}       # expr -> frozenset of free symbols

    def free_symbols(self, e) -> frozenset:
        """``e.free_symbols``, cached per sub-expression."""
        hit = self._free.get(e)
        if hit is not None:
            return hit
        stack = [e]
        while stack:                     # post-order without recursion (deep chains)
            top = stack[-1]
            if top in self._free:
                stack.pop()
                continue
            if top.is_Symbol:
                self._free[top] = frozenset((top,))
                stack.pop()
                continue
            cls = type(top)
            if not (top.is_Atom or cls in (sp.Add, sp.Mul, sp.Pow) or cls in _CHAIN_RULE):
                self._free[top] = frozenset(top.free_symbols)
                stack.pop()
                continue
            todo = [a for a in top.args if a not in self._free]
            if todo:
                stack.extend(todo)
                continue
            out: frozenset = frozenset()
            for a in top.args:
                out = out | self._free[a]
            self._free[top] = out
            stack.pop()
        return self._free[e]

    def diff(self, e, v: sp.Symbol):
        """The derivative ``sympy.diff(e, v)`` of a scalar expression by a Symbol."""
        e = sp.sympify(e)
        if self.reference:
            return sp.diff(e, v)
        self._fill(e, v)
        return self._memo[(e, v)][0]

    def gradient(self, e, x: Sequence[sp.Symbol]) -> list:
        """[∂e/∂x_i]."""
        return [self.diff(e, xi) for xi in x]

    def _fill(self, e, v) -> None:
        # iterative post-order: children's derivatives first, then the node's rule
        stack = [e]
        while stack:
            top = stack[-1]
            key = (top, v)
            if key in self._memo:
                stack.pop()
                continue
            if v not in self.free_symbols(top):
                self._memo[key] = (sp.S.Zero, False)
                stack.pop()
                continue
            if top == v:
                self._memo[key] = (sp.S.One, False)
                stack.pop()
                continue
            if not self._handled(top):
                self._memo[key] = (self._fallback(top, v), True)
                stack.pop()
                continue
            todo = [a for a in top.args if (a, v) not in self._memo]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            self._memo[key] = self._rule(top, v)

    @staticmethod
    def _handled(e) -> bool:
        cls = type(e)
        if cls is sp.Add:
            return _is_plain(cls, sp.Add)
        if cls is sp.Mul:
            return cls._eval_derivative_n_times is sp.Mul._eval_derivative_n_times
        if cls is sp.Pow:
            return _is_plain(cls, sp.Pow)
        return cls in _CHAIN_RULE and _is_plain(cls, Function)

    @staticmethod
    def _fallback(e, v):
        return sp.diff(e, v)

    def _rule(self, e, v) -> tuple:
        """(∂e/∂v, whether SymPy's own diff made it), the arguments' derivatives known."""
        parts = [self._memo[(a, v)] for a in e.args]
        if any(p[1] and p[0].has(sp.Derivative) for p in parts):
            # an unevaluated Derivative below: SymPy would canonicalize it here
            return sp.diff(e, v), True
        d = [p[0] for p in parts]
        args = list(e.args)
        cls = type(e)
        if cls is sp.Add:                  # Add._eval_derivative
            obj = e.func(*d)
        elif cls is sp.Mul:                # Mul._eval_derivative_n_times(s, 1): Leibniz
            terms = []
            for kvals, c in multinomial_coefficients_iterator(len(args), 1):
                p = sp.Mul(*[d[i] if k else args[i] for i, k in enumerate(kvals)])
                terms.append(c * p)
            obj = sp.Add(*terms)
        elif cls is sp.Pow:                # Pow._eval_derivative
            dbase, dexp = d
            obj = e * (dexp * sp.log(e.base) + dbase * e.exp / e.base)
        else:                              # Function._eval_derivative: the chain rule
            terms = []
            for i, da in enumerate(d, start=1):
                if da.is_zero:
                    continue
                try:
                    df = e.fdiff(i)
                except ArgumentIndexError:
                    df = Function.fdiff(e, i)
                terms.append(df * da)
            obj = sp.Add(*terms)
        return obj, False
