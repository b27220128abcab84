"""The Lie chain kept as an expression graph: CasADi SX with common sub-expressions.

L_f^k h as a SymPy *tree* swells: each derivative repeats the previous one's
sub-expressions (product rule), and the tree of the CSTR chain of
``benchmarks/bench_analysis_scaling.py`` doubles and more per order (L_f^10 h: 440 206
nodes). As a *graph* with shared nodes it grows polynomially (993 operations at order 10):
one forward-mode directional derivative (``casadi.jtimes``) per order, with
``casadi.cse`` merging the common sub-expressions after each, is L_f φ = ∂φ/∂x · f (3.2)
in time linear in the graph.

The analysis keeps SymPy for what is small (:data:`smcgen.budgets.SYMPY_CHAIN_NODES`;
every shipped model stays below it) and continues the chain here past it. A derivative
made here is a :class:`GraphExpr`: the analysis tests it (:meth:`LieGraph.vanishes`) and
evaluates it (:meth:`LieGraph.value`, :meth:`LieGraph.gradient`) on the graph, prints a
one-line summary of it, and hands SymPy the same expression ``sympy.diff`` makes
(``sympy.sympify(expr)``, through the SymPy chain's memo) to whoever needs the formula —
the synthesis — within :data:`~smcgen.budgets.MAX_DERIVED_NODES`
(docs/architecture-decisions.md, decision 92).

Identity test on a graph (the counterpart of :func:`smcgen.symbolic.vanishes`): zero when
the structure says so (∂φ/∂x_i structurally zero wherever the field's component is not);
not zero when, at one of a few random points of the boxes, the graph evaluated in mpmath
at 30 and at 60 digits gives the same value and that value is above 1e-10 of the sum of the
magnitudes of the terms it adds (the graph's constants are doubles, so an exact
cancellation of the SymPy form can leave a residue of the order of 1e-16 of its terms;
the magnitudes are carried through the evaluation as a running error bound, Wilkinson's
absolute-value evaluation). Otherwise undecided, and the caller falls back on SymPy.
"""
from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence

import casadi as ca
import mpmath
import sympy as sp

from smcgen import budgets, sx
from smcgen.budgets import BudgetExceeded

__all__ = ["GraphExpr", "LieGraph"]

_PREC = 30
_STABLE = 1e-20
_CANCEL = 1e-10


class GraphExpr:
    """A derivative of the Lie chain kept as a CasADi SX graph (:class:`LieGraph`).

    ``sympy.sympify(e)`` is its SymPy form (made on first use, the expression ``sympy.diff``
    gives; :class:`~smcgen.budgets.BudgetExceeded` beyond MAX_DERIVED_NODES); ``str(e)``
    a one-line summary, so that reports print a size instead of a formula of 10⁵ nodes.
    """

    def __init__(self, label: str, sx_expr, graph: LieGraph,
                 make_sympy: Callable[[], sp.Expr], parent=None, field: str = "") -> None:
        self.label = label
        self.sx = sx_expr
        self.graph = graph
        self.parent = parent             # φ as SX, when this is L_field φ (the zero test's)
        self.field = field
        self._make_sympy = make_sympy
        self._sympy: sp.Expr | None = None
        self.largest_seen = 0.0          # largest |value| at the identity test's points

    @property
    def operations(self) -> int:
        """Operations of the graph (CasADi instructions, inputs and outputs excluded)."""
        return self.graph.operations(self.sx)

    def _sympy_(self) -> sp.Expr:
        if self._sympy is None:
            self._sympy = self._make_sympy()
        return self._sympy

    def __str__(self) -> str:
        return (f"<{self.label}: an expression graph of {self.operations} operations, "
                "not printed>")

    __repr__ = __str__


class LieGraph:
    """The vector fields of ẋ = f + g u (+ Δf + Δg u) as SX, and their Lie derivatives.

    ``fields`` maps a name ("f", "g", "Δf", "Δg") to SymPy components in the states ``x``
    (and parameters: every other free symbol is an input of the graph too).
    The conversion to SX is made on first use (:meth:`available`).

    Examples
    --------
    >>> x1, x2 = sp.symbols("x1 x2", real=True)
    >>> lg = LieGraph(x2, {"f": [x2, -x1 - x2**3], "g": [0, 1]}, [x1, x2])
    >>> lg.available()
    True
    >>> phi = lg.lie(lg.output, "f")                  # L_f h = -x1 - x2**3
    >>> float(lg.value(lg.lie(phi, "g"), {x1: 0.5, x2: 2.0}))   # L_g L_f h = -3 x2**2
    -12.0
    """

    def __init__(self, h, fields: Mapping[str, Sequence], x: Sequence[sp.Symbol]) -> None:
        self._sympy_input = (sp.sympify(h), {k: [sp.sympify(c) for c in v]
                                             for k, v in fields.items()}, tuple(x))
        self._ready: bool | None = None     # converted to SX (None: not tried yet)
        self._functions: dict = {}

    def available(self) -> bool:
        """The fields converted to SX (on first call); False when one uses a function
        CasADi has no counterpart of (the analysis then stays with SymPy)."""
        if self._ready is None:
            h, fields, x = self._sympy_input
            exprs = [h] + [c for comps in fields.values() for c in comps]
            others = sorted(set().union(*(e.free_symbols for e in exprs)) - set(x), key=str)
            self.X = ca.SX.sym("x", len(x))
            self.P = ca.SX.sym("p", len(others))
            self.symbols = tuple(x) + tuple(others)   # in the order of vertcat(X, P)
            table = {s: self.X[i] for i, s in enumerate(x)}
            table.update({s: self.P[i] for i, s in enumerate(others)})
            cache: dict = {}
            try:
                self.output = sx.to_casadi(h, table, cache)
                self.fields = {name: ca.vertcat(*[sx.to_casadi(c, table, cache) for c in comps])
                               for name, comps in fields.items()}
                self._ready = True
            except sx.UnsupportedFunction:
                self._ready = False
        return self._ready

    # -- derivatives -------------------------------------------------------------------
    def lie(self, phi, field: str):
        """L_field φ = ∂φ/∂x · field (3.2), common sub-expressions merged; refused beyond
        MAX_DERIVED_NODES operations."""
        out = ca.cse(ca.jtimes(phi, self.X, self.fields[field]))
        n = self.operations(out)
        if n > budgets.MAX_DERIVED_NODES:
            raise BudgetExceeded(f"a Lie derivative of {n} graph operations, over the budget "
                                 f"of {budgets.MAX_DERIVED_NODES} "
                                 "(smcgen.budgets.MAX_DERIVED_NODES)")
        return out

    def structurally_zero(self, phi, field: str) -> bool:
        """L_field φ is zero by structure: ∂φ/∂x_i or field_i is a structural zero for
        every i (no numbers involved)."""
        fld = self.fields[field]
        if ca.jtimes(phi, self.X, fld).is_zero():
            return True
        grad = ca.jacobian(phi, self.X).sparsity()
        used = {j for _, j in zip(*grad.get_triplet())}
        return all(fld[i].is_zero() for i in used)

    # -- evaluation --------------------------------------------------------------------
    def _function(self, expr) -> ca.Function:
        # keyed by identity; the expression is kept so that its id is not reused
        hit = self._functions.get(id(expr))
        if hit is None or hit[0] is not expr:
            hit = self._functions[id(expr)] = (expr, ca.Function("phi", [self.X, self.P],
                                                                 [expr]))
        return hit[1]

    def from_sympy(self, expr):
        """A SymPy expression of the graph's symbols as SX (the graph must be
        :meth:`available`)."""
        if not self.available():
            raise sx.UnsupportedFunction("the fields use a function CasADi has no "
                                         "counterpart of")
        table = {s: (self.X[i] if i < self.X.numel() else self.P[i - self.X.numel()])
                 for i, s in enumerate(self.symbols)}
        return ca.cse(sx.to_casadi(expr, table))

    def operations(self, expr) -> int:
        fn = self._function(expr)
        skip = (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER)
        return sum(1 for k in range(fn.n_instructions()) if fn.instruction_id(k) not in skip)

    def _args(self, point: Mapping) -> tuple:
        vals = [float(point.get(s, 0.0)) for s in self.symbols]
        nx = self.X.numel()
        return vals[:nx], vals[nx:]

    def value(self, expr, point: Mapping) -> float:
        """φ at ``point`` (SymPy symbol -> number; absent symbols are 0), in doubles."""
        xs, ps = self._args(point)
        return float(self._function(expr)(xs, ps))

    def gradient(self, expr, point: Mapping) -> list:
        """∂φ/∂x at ``point``, in doubles."""
        xs, ps = self._args(point)
        jac = ca.Function("dphi", [self.X, self.P], [ca.jacobian(expr, self.X)])
        return [float(v) for v in ca.DM(jac(xs, ps)).full().ravel()]

    def vanishes(self, expr, field_phi, field: str, boxes: Mapping,
                 points: int = 4, seed: int = 0) -> tuple[bool | None, float]:
        """(whether L_field φ = ``expr`` is identically zero — None when undecided — and
        the largest |value| seen at the test points); see the module docstring."""
        if self.structurally_zero(field_phi, field):
            return True, 0.0
        rng = random.Random(seed)
        fn = self._function(expr)
        largest = 0.0
        for _ in range(points):
            point = {s: _sample(boxes.get(s, (-1.0, 1.0)), rng) for s in self.symbols}
            try:
                lo, mag = _evaluate(fn, point, self.symbols, _PREC)
                hi, _ = _evaluate(fn, point, self.symbols, 2 * _PREC)
            except (ArithmeticError, TypeError, ValueError, _Unevaluable):
                continue
            if isinstance(hi, mpmath.mpc) or isinstance(lo, mpmath.mpc):
                continue                    # outside the real domain (a log, a root)
            largest = max(largest, abs(float(hi)))
            if hi != 0 and abs(lo - hi) <= _STABLE * abs(hi) and abs(hi) > _CANCEL * mag:
                return False, largest
        return None, largest


class _Unevaluable(Exception):
    """An instruction the interpreter has no rule for."""


def _sample(box, rng: random.Random) -> mpmath.mpf:
    lo, hi = (float(v) for v in box)
    frac = mpmath.mpf(rng.randrange(1, 10**6)) / 10**6
    return mpmath.mpf(lo) + (mpmath.mpf(hi) - mpmath.mpf(lo)) * frac


def _sgn(v):
    return mpmath.mpf((v > 0) - (v < 0))


# instruction -> (value, magnitude) from the arguments' (value, magnitude) pairs; the
# magnitude bounds the sum of |terms| (Wilkinson's absolute-value evaluation)
def _unary(fn, dfn):
    return lambda a, ma: (fn(a), abs(fn(a)) + abs(dfn(a)) * ma)


_UNARY = {
    ca.OP_ASSIGN: lambda a, ma: (a, ma),
    ca.OP_NEG: lambda a, ma: (-a, ma),
    ca.OP_SQ: lambda a, ma: (a * a, ma * ma),
    ca.OP_TWICE: lambda a, ma: (2 * a, 2 * ma),
    ca.OP_INV: lambda a, ma: (1 / a, ma / (a * a)),
    ca.OP_FABS: lambda a, ma: (abs(a), ma),
    ca.OP_SIGN: lambda a, ma: (_sgn(a), mpmath.mpf(1)),
    ca.OP_EXP: _unary(mpmath.exp, mpmath.exp),
    ca.OP_LOG: _unary(mpmath.log, lambda a: 1 / a),
    ca.OP_SQRT: _unary(mpmath.sqrt, lambda a: 1 / (2 * mpmath.sqrt(a))),
    ca.OP_SIN: _unary(mpmath.sin, mpmath.cos),
    ca.OP_COS: _unary(mpmath.cos, mpmath.sin),
    ca.OP_TAN: _unary(mpmath.tan, lambda a: 1 / mpmath.cos(a) ** 2),
    ca.OP_TANH: _unary(mpmath.tanh, lambda a: 1 / mpmath.cosh(a) ** 2),
}
_BINARY = {
    ca.OP_ADD: lambda a, b, ma, mb: (a + b, ma + mb),
    ca.OP_SUB: lambda a, b, ma, mb: (a - b, ma + mb),
    ca.OP_MUL: lambda a, b, ma, mb: (a * b, ma * mb),
    ca.OP_DIV: lambda a, b, ma, mb: (a / b, ma / abs(b) + abs(a) * mb / (b * b)),
    ca.OP_POW: lambda a, b, ma, mb: (mpmath.power(a, b), abs(mpmath.power(a, b))
                                     * (1 + abs(b) * ma / abs(a) + mb * abs(mpmath.log(a)))),
    ca.OP_CONSTPOW: lambda a, b, ma, mb: (mpmath.power(a, b), abs(mpmath.power(a, b))
                                          + abs(b) * abs(mpmath.power(a, b - 1)) * ma),
    ca.OP_FMIN: lambda a, b, ma, mb: (min(a, b), max(ma, mb)),
    ca.OP_FMAX: lambda a, b, ma, mb: (max(a, b), max(ma, mb)),
}


def _evaluate(fn: ca.Function, point: Mapping, symbols: Sequence, dps: int) -> tuple:
    """The scalar output of ``fn(x, p)`` and its magnitude, at ``dps`` digits."""
    with mpmath.workdps(dps):
        args = [[mpmath.mpf(point[s]) for s in symbols[:fn.size1_in(0)]],
                [mpmath.mpf(point[s]) for s in symbols[fn.size1_in(0):]]]
        w: list = [None] * fn.sz_w()
        out = (mpmath.mpf(0), mpmath.mpf(0))
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            ins, outs = fn.instruction_input(k), fn.instruction_output(k)
            if op == ca.OP_INPUT:
                v = args[ins[0]][ins[1]]
                w[outs[0]] = (v, abs(v))
            elif op == ca.OP_CONST:
                v = mpmath.mpf(fn.instruction_constant(k))
                w[outs[0]] = (v, abs(v))
            elif op == ca.OP_OUTPUT:
                out = w[ins[0]]
            elif op in _UNARY:
                a, ma = w[ins[0]]
                w[outs[0]] = _UNARY[op](a, ma)
            elif op in _BINARY:
                (a, ma), (b, mb) = w[ins[0]], w[ins[1]]
                w[outs[0]] = _BINARY[op](a, b, ma, mb)
            else:
                raise _Unevaluable(op)
        return out
