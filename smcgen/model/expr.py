"""Restricted expression parser: model-file text -> SymPy expression, never evaluated.

The grammar is that of docs/model-format.md §1: numbers, declared names,
``+ - * / **``, parentheses and the functions exp, log, sqrt, sin, cos, tan,
tanh, abs, sign, min, max. The text is checked character by character, parsed
by Python's :mod:`ast` (a parser, not an evaluator), and every node is checked
against a whitelist while the SymPy object is built directly from it. Nothing
ever passes through ``eval``, ``sympify`` or ``parse_expr``.

Numbers become exact SymPy rationals (``0.072`` is ``9/125``), so that
"symbolically zero" in the analysis means exactly zero. Constant
sub-expressions are also evaluated in floating point to reject singular ones
(``1/0``, ``log(0)``, ``sqrt(-1)``) and ones too large for a double
(``9**9**9**9``) before SymPy is asked to build them; a name that stands for
a constant (a parameter in a constant formula) takes part in those checks, so
``2**n`` with ``n: 1e9`` is refused like ``2**1e9``.

Expressions that use ``let:`` helpers are measured with the helpers written
out (tree size, depth, polynomial degree): a chain of helpers that each use
the previous one twice, or nested powers of sums, is refused before any later
stage walks or expands it (budgets in :mod:`smcgen.budgets`, docs/budgets.md).
"""
from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy as sp

from smcgen.budgets import (
    MAX_CONSTANT,
    MAX_DEGREE,
    MAX_EXPONENT,
    MAX_EXPONENT_DENOMINATOR,
    MAX_EXPR_CHARS,
    MAX_EXPR_DEPTH,
    MAX_EXPR_NODES,
    MAX_MINMAX_NODES,
    MAX_NESTING,
    MAX_ROOT_DIGITS,
)
from smcgen.symbolic import expression_size

__all__ = [
    "ExprError",
    "parse_expr",
    "FUNCTIONS",
    "MAX_EXPR_CHARS",
    "MAX_NESTING",
    "MAX_EXPONENT",
]

# MAX_EXPR_CHARS, MAX_NESTING, MAX_EXPONENT and MAX_CONSTANT live in smcgen.budgets with
# the other budgets and are re-exported here, where they apply.

_ALLOWED_CHARS = frozenset(
    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_.+-*/(), \t\n"
)


def _real_log(v: float) -> float:
    if v <= 0:
        raise ValueError("log of a non-positive number")
    return math.log(v)


def _real_sqrt(v: float) -> float:
    if v < 0:
        raise ValueError("square root of a negative number")
    return math.sqrt(v)


def _sign(v: float) -> float:
    return float((v > 0) - (v < 0))


# name -> (SymPy constructor, float evaluator, min args, max args)
FUNCTIONS: dict = {
    "exp": (sp.exp, math.exp, 1, 1),
    "log": (sp.log, _real_log, 1, 1),
    "sqrt": (sp.sqrt, _real_sqrt, 1, 1),
    "sin": (sp.sin, math.sin, 1, 1),
    "cos": (sp.cos, math.cos, 1, 1),
    "tan": (sp.tan, math.tan, 1, 1),
    "tanh": (sp.tanh, math.tanh, 1, 1),
    "abs": (sp.Abs, abs, 1, 1),
    "sign": (sp.sign, _sign, 1, 1),
    "min": (sp.Min, min, 2, 16),
    "max": (sp.Max, max, 2, 16),
}

_GRAMMAR = ("use numbers, declared names, + - * / **, parentheses and the functions "
            + ", ".join(FUNCTIONS))

_NODE_WORDS = {
    ast.Attribute: "attribute access ('.')",
    ast.Subscript: "subscripts ('[]')",
    ast.Lambda: "lambda",
    ast.Compare: "comparisons",
    ast.BoolOp: "'and'/'or'",
    ast.IfExp: "'if' expressions",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Dict: "dicts",
    ast.Set: "sets",
    ast.JoinedStr: "strings",
    ast.Starred: "'*' unpacking",
}


class ExprError(ValueError):
    """Invalid expression; ``offset`` is the 0-based character position of the problem."""

    def __init__(self, message: str, offset: int = 0):
        super().__init__(message)
        self.message = message
        self.offset = offset


def _prescan(text: str) -> None:
    if len(text) > MAX_EXPR_CHARS:
        raise ExprError(f"expression is {len(text)} characters long, over the "
                        f"{MAX_EXPR_CHARS}-character limit; split it with 'let:' helpers", 0)
    if not text.strip():
        raise ExprError("empty expression; write a number or a formula", 0)
    depth = 0
    for i, ch in enumerate(text):
        if ch not in _ALLOWED_CHARS:
            if ch == "\x00":
                what = "NUL byte"
            elif ord(ch) > 127:
                what = f"non-ASCII character {ch!r} (U+{ord(ch):04X})"
            else:
                what = f"character {ch!r}"
            raise ExprError(f"{what} is not allowed in an expression; {_GRAMMAR}", i)
        if ch == "(":
            depth += 1
            if depth > MAX_NESTING:
                raise ExprError(f"parentheses nested deeper than {MAX_NESTING} levels; "
                                "simplify the expression or use 'let:' helpers", i)
        elif ch == ")":
            depth -= 1
    if "__" in text:
        i = text.index("__")
        raise ExprError("names with '__' are not allowed; " + _GRAMMAR, i)


def _short(e: sp.Expr) -> bool:
    """Not a rational number with more than MAX_ROOT_DIGITS digits above or below the line."""
    return not e.is_Rational or max(abs(e.p), e.q) < 10**MAX_ROOT_DIGITS


class _Builder:
    def __init__(self, text: str, names: Mapping[str, sp.Expr]):
        self.text = text
        self.names = names
        self.used: set = set()
        self.line_starts = [0]
        for i, ch in enumerate(text):
            if ch == "\n":
                self.line_starts.append(i + 1)

    def offset(self, node: ast.AST) -> int:
        line = getattr(node, "lineno", 1)
        col = getattr(node, "col_offset", 0)
        return self.line_starts[min(line, len(self.line_starts)) - 1] + col

    def fail(self, node: ast.AST, msg: str) -> ExprError:
        return ExprError(msg, self.offset(node))

    def check_const(self, node: ast.AST, value: float, what: str) -> float:
        if not math.isfinite(value) or abs(value) > MAX_CONSTANT:
            raise self.fail(node, f"constant {what} is not a finite number of double size; "
                                  "check the formula")
        return value

    def constant_value(self, node: ast.AST, value) -> float | None:
        """The float value of a name that stands for a constant, else None."""
        value = sp.sympify(value)
        if not value.is_number:
            return None
        try:
            fv = complex(value.evalf(20))
        except (TypeError, ValueError, OverflowError):
            return None
        if fv.imag != 0:
            return None
        return self.check_const(node, fv.real, f"'{node.id}'")

    def build(self, node: ast.AST, depth: int = 0):
        """Return (SymPy expression, float value if constant else None)."""
        if depth > MAX_NESTING:
            raise self.fail(node, f"expression nested deeper than {MAX_NESTING} levels; "
                                  "use 'let:' helpers")
        if isinstance(node, ast.Expression):
            return self.build(node.body, depth + 1)
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(node, f"{type(v).__name__} literal {v!r} is not allowed; "
                                      + _GRAMMAR)
            fv = float(v) if abs(v) < 1e308 else math.inf
            self.check_const(node, fv, "literal")
            exact = sp.Integer(v) if isinstance(v, int) else sp.Rational(repr(v))
            return exact, fv
        if isinstance(node, ast.Name):
            if node.id not in self.names:
                raise self.fail(node, f"unknown name '{node.id}'; declare it (parameters, "
                                      "uncertain, states, input, let) or fix the spelling")
            self.used.add(node.id)
            value = self.names[node.id]
            return value, self.constant_value(node, value)
        if isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, (ast.UAdd, ast.USub)):
                raise self.fail(node, "only unary + and - are allowed; " + _GRAMMAR)
            e, v = self.build(node.operand, depth + 1)
            if isinstance(node.op, ast.USub):
                return -e, (None if v is None else -v)
            return e, v
        if isinstance(node, ast.BinOp):
            return self.binop(node, depth)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        word = _NODE_WORDS.get(type(node), type(node).__name__)
        raise self.fail(node, f"{word} is not allowed in an expression; " + _GRAMMAR)

    def binop(self, node: ast.BinOp, depth: int):
        a, va = self.build(node.left, depth + 1)
        b, vb = self.build(node.right, depth + 1)
        op = node.op
        const = va is not None and vb is not None
        try:
            return self._binop(node, op, a, va, b, vb, const)
        except (OverflowError, ZeroDivisionError):
            raise self.fail(node, "constant sub-expression is not a finite number of double "
                                  "size; check the formula") from None

    def _binop(self, node, op, a, va, b, vb, const: bool):
        if isinstance(op, ast.Add):
            return a + b, (self.check_const(node, va + vb, "sum") if const else None)
        if isinstance(op, ast.Sub):
            return a - b, (self.check_const(node, va - vb, "difference") if const else None)
        if isinstance(op, ast.Mult):
            return a * b, (self.check_const(node, va * vb, "product") if const else None)
        if isinstance(op, ast.Div):
            if vb is not None and vb == 0.0:
                raise self.fail(node, "division by zero; fix the denominator")
            return a / b, (self.check_const(node, va / vb, "quotient") if const else None)
        if isinstance(op, ast.Pow):
            if vb is not None and abs(vb) > MAX_EXPONENT:
                raise self.fail(node, f"exponent {vb:g} is larger than {MAX_EXPONENT} in "
                                      "magnitude; check the formula")
            if (vb is not None and isinstance(b, sp.Rational) and not b.is_Integer
                    and b.q > MAX_EXPONENT_DENOMINATOR):
                # an exact exponent p/q with a huge q (179/68350897802859560 from a float
                # literal) makes SymPy extract exact roots of every numeric factor of the
                # base without bound (a fuzz-found MemoryError); as a double it is harmless
                b = sp.Float(vb)
            if const:
                if va == 0.0 and vb < 0:
                    raise self.fail(node, "zero raised to a negative power; fix the formula")
                if va < 0 and vb != int(vb):
                    raise self.fail(node, "negative number raised to a fractional power is "
                                          "not real; fix the formula")
                if va != 0.0 and vb * math.log10(abs(va)) > math.log10(MAX_CONSTANT):
                    raise self.fail(node, "constant power is too large for a double; "
                                          "check the formula")
                if va != 0.0 and vb * math.log10(abs(va)) < -math.log10(MAX_CONSTANT):
                    # exact, it would have thousands of digits; as a double it is zero
                    raise self.fail(node, "constant power is too small for a double (below "
                                          f"{1 / MAX_CONSTANT:g}); check the formula")
                value = self.check_const(node, va ** vb, "power")
                if vb != int(vb) and not (_short(a) and _short(b)):
                    # SymPy looks for exact roots of a rational with dozens of digits
                    # without bound: such a power is kept to 30 digits instead
                    return sp.Pow(a, b, evaluate=False).evalf(30), value
                return a ** b, value
            if not _short(a) and not b.is_Integer:
                # SymPy splits off the numeric part of the exponent and looks for exact
                # roots of the long number by factoring it, without bound
                raise self.fail(node, f"a number with more than {MAX_ROOT_DIGITS} digits "
                                      "raised to a non-integer or symbolic power "
                                      "(smcgen.budgets.MAX_ROOT_DIGITS); round it or write "
                                      "exp(exponent*log(number))")
            return a ** b, None
        raise self.fail(node, "operator is not allowed; " + _GRAMMAR)

    def call(self, node: ast.Call, depth: int):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
            name = node.func.id if isinstance(node.func, ast.Name) else "this"
            raise self.fail(node, f"calling {name!s} is not allowed; only the functions "
                                  + ", ".join(FUNCTIONS) + " may be called")
        if node.keywords:
            raise self.fail(node, f"{node.func.id}() takes no keyword arguments")
        sym_fn, num_fn, lo, hi = FUNCTIONS[node.func.id]
        if not lo <= len(node.args) <= hi:
            want = str(lo) if lo == hi else f"{lo} to {hi}"
            raise self.fail(node, f"{node.func.id}() takes {want} argument(s), "
                                  f"got {len(node.args)}")
        built = [self.build(arg, depth + 1) for arg in node.args]
        exprs = [e for e, _ in built]
        # min/max compare their arguments symbolically when built, in time that grows
        # with their size: measure them first (let helpers can make them large)
        limit = MAX_MINMAX_NODES if sym_fn in (sp.Min, sp.Max) else MAX_EXPR_NODES
        nodes = sum(expression_size(e).nodes for e in exprs)
        if nodes > limit:
            name = "MAX_MINMAX_NODES" if limit == MAX_MINMAX_NODES else "MAX_EXPR_NODES"
            raise self.fail(node, f"the arguments of {node.func.id}() have {nodes} nodes with "
                                  "the let helpers they use written out, over the budget of "
                                  f"{limit} (smcgen.budgets.{name}); use simpler arguments "
                                  "or fewer nested helpers")
        vals = [v for _, v in built]
        if all(v is not None for v in vals):
            try:
                value = num_fn(*vals)
            except (ValueError, OverflowError, ZeroDivisionError) as exc:
                raise self.fail(node, f"{node.func.id}() of a constant is singular "
                                      f"({exc}); fix the argument") from None
            self.check_const(node, value, f"{node.func.id}()")
            return sym_fn(*exprs), value
        return sym_fn(*exprs), None


def _check_size(expr: sp.Expr, used: set, names: Mapping[str, sp.Expr], offset: int) -> None:
    """Refuse an expression that is too large once its let helpers are written out."""
    size = expression_size(expr)
    over = [(size.nodes, MAX_EXPR_NODES, "MAX_EXPR_NODES", "has {} nodes",
             "a let helper that uses the previous one twice doubles the size at each step: "
             "use fewer nested helpers, or helpers that use each other once"),
            (size.depth, MAX_EXPR_DEPTH, "MAX_EXPR_DEPTH", "is nested {} levels deep",
             "use fewer helpers nested inside each other"),
            (size.degree, MAX_DEGREE, "MAX_DEGREE", "has polynomial degree {}",
             "nested powers multiply the degree: use lower powers or fewer nested powers")]
    for value, limit, name, words, advice in over:
        if value <= limit:
            continue
        helpers = sorted((n for n in used if expression_size(names[n]).nodes > 3),
                         key=lambda n: -expression_size(names[n]).nodes)
        shown = f"{value:,}".replace(",", " ") if value < 10**30 else "more than 1e30"
        via = (f" with the helpers it uses ({', '.join(helpers[:3])}) written out"
               if helpers else "")
        raise ExprError(f"expression {words.format(shown)}{via}, over the budget of {limit} "
                        f"(smcgen.budgets.{name}); {advice}", offset)


def parse_expr(text, names: Mapping[str, sp.Expr]) -> sp.Expr:
    """Parse one model-file expression.

    Parameters
    ----------
    text : str, int or float
        The expression (YAML may hand over a plain number).
    names : mapping
        Every name the expression may use, mapped to its SymPy value.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExprError
        With a message saying what to change and the offset of the problem.

    Examples
    --------
    >>> x = sp.Symbol("x", real=True)
    >>> parse_expr("2*exp(-x) + 0.5", {"x": x}) == 2*sp.exp(-x) + sp.Rational(1, 2)
    True
    >>> parse_expr("__import__('os')", {})
    Traceback (most recent call last):
    ...
    smcgen.model.expr.ExprError: character "'" is not allowed in an expression; use numbers, \
declared names, + - * / **, parentheses and the functions exp, log, sqrt, sin, cos, tan, tanh, \
abs, sign, min, max
    """
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ExprError(f"expected an expression (text or number), found "
                        f"{type(text).__name__}", 0)
    text = str(text) if not isinstance(text, str) else text
    _prescan(text)
    try:
        tree = ast.parse(text.replace("\n", " ").replace("\t", " ").strip(), mode="eval")
    except SyntaxError as exc:
        off = max((exc.offset or 1) - 1, 0) + (len(text) - len(text.lstrip()))
        raise ExprError(f"syntax error ({exc.msg}); " + _GRAMMAR, off) from None
    except (RecursionError, MemoryError, ValueError):
        raise ExprError("expression is too deeply nested or too large to parse; "
                        "use 'let:' helpers", 0) from None
    lead = len(text) - len(text.lstrip())
    builder = _Builder(" " * lead + text.strip(), names)
    expr, _ = builder.build(tree)
    _check_size(expr, builder.used, names, lead)
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo, sp.I):
        raise ExprError("expression is not a finite real quantity; fix the formula", 0)
    return expr
