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
(docs/architecture-decisions.md, decision 89).
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence

import sympy as sp
from sympy.core.function import ArgumentIndexError, Function
from sympy.ntheory.multinomial import multinomial_coefficients_iterator

__all__ = ["Differentiator", "Substitution", "sympy_reference"]

# benchmarks/bench_analysis_scaling.py times the plain sympy.diff path beside this one
_REFERENCE = [False]


@contextlib.contextmanager
def sympy_reference() -> Iterator[None]:
    """Within the block, every new :class:`Differentiator` calls ``sympy.diff`` itself
    and the analysis keeps the whole Lie chain in SymPy (the path before decisions 89
    and 92), for timing and cross-checks only."""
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
        self._fin: dict = {}        # expr -> provably finite (see finite)
        self._at: dict = {}         # point items -> Substitution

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

    def at(self, e, point):
        """``e.xreplace(point)`` (:class:`Substitution`, one memo per point)."""
        if self.reference:
            return sp.sympify(e).xreplace(point)
        hit = self._at.get(id(point))
        if hit is None or hit[0] is not point:
            # keyed by identity (the analysis passes one at_op dict around); the dict is
            # kept so that its id is not reused, and a changed dict is not expected
            hit = self._at[id(point)] = (point, Substitution(point))
        return hit[1](e)

    def gradient(self, e, x: Sequence[sp.Symbol]) -> list:
        """[∂e/∂x_i]."""
        return [self.diff(e, xi) for xi in x]

    def directional(self, e, field: Sequence, x: Sequence[sp.Symbol]):
        """``sp.Add(*[sp.diff(e, x_i) * field_i])``, the Lie derivative (3.2).

        A product with a zero factor is left out when the other factor is provably
        finite (:meth:`finite`): SymPy makes it 0 then, after asking the whole tree.
        """
        e = sp.sympify(e)
        terms = []
        for xi, fi in zip(x, field):
            fi = sp.sympify(fi)
            di = self.diff(e, xi)
            if (fi is sp.S.Zero and self.finite(di)) or (di is sp.S.Zero and self.finite(fi)):
                continue
            terms.append(di * fi)
        return sp.Add(*terms)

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

    def finite(self, e) -> bool:
        """True only if ``e`` is finite for every value of its symbols (finite ones,
        such as ``real=True``): numbers, sums and products of finite terms, their
        positive integer powers, exp, sin and cos of them. Then SymPy cannot find
        ``e.is_finite`` False, so ``Mul(0, e)`` is 0 without asking (SymPy's question
        walks the whole tree of ``e``, the cost of a zero factor in the product rule)."""
        hit = self._fin.get(e)
        if hit is not None:
            return hit
        if e.is_Symbol:
            out = e.is_finite is True
        elif e.is_Number:
            out = e.is_finite is True
        elif e.is_NumberSymbol:
            out = True
        elif type(e) in (sp.Add, sp.Mul, sp.exp, sp.sin, sp.cos):
            out = all(self.finite(a) for a in e.args)
        elif type(e) is sp.Pow:
            out = e.exp.is_Integer and e.exp > 0 and self.finite(e.base)
        else:
            out = False
        self._fin[e] = bool(out)
        return self._fin[e]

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
                j = kvals.index(1)
                if d[j] is sp.S.Zero and all(self.finite(a) for i, a in enumerate(args)
                                             if i != j):
                    continue                # the product is 0, and Add drops a 0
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


class Substitution:
    """``e.xreplace(rule)``, memoized per sub-expression across calls.

    ``xreplace`` rebuilds the tree node by node without noticing shared
    sub-expressions, so on a long Lie derivative it costs the tree size, not the
    number of distinct nodes. This is the same rebuild (Basic._xreplace), once per
    distinct node.

    Examples
    --------
    >>> x, y = sp.symbols("x y")
    >>> at0 = Substitution({x: 0})
    >>> e = (x + y)**2 * sp.exp(x + y)
    >>> at0(e) == e.xreplace({x: 0})
    True
    """

    def __init__(self, rule) -> None:
        self.rule = dict(rule)
        self._memo: dict = {}       # expr -> (replaced, changed)

    def __call__(self, e):
        e = sp.sympify(e)
        stack = [e]
        memo, rule = self._memo, self.rule
        while stack:
            top = stack[-1]
            if top in memo:
                stack.pop()
                continue
            if not isinstance(top, sp.Basic):
                memo[top] = (top, False)
                stack.pop()
                continue
            if top in rule:
                memo[top] = (rule[top], True)
                stack.pop()
                continue
            if not rule or not top.args or type(top)._xreplace is not sp.Basic._xreplace:
                memo[top] = top._xreplace(rule)
                stack.pop()
                continue
            todo = [a for a in top.args if a not in memo]
            if todo:
                stack.extend(todo)
                continue
            stack.pop()
            parts = [memo[a] for a in top.args]
            if any(p[1] for p in parts):
                memo[top] = (top.func(*[p[0] for p in parts]), True)
            else:
                memo[top] = (top, False)
        return memo[e][0]
