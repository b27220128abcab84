"""Translate SymPy expressions into CasADi SX graphs (for C code generation).

Shared SymPy sub-expressions become shared SX nodes (a cache keyed on the
SymPy node), and CasADi's common-subexpression elimination runs on the result,
so an ``exp`` that appears in a, b and δ is evaluated once per call.
Only the functions of the model grammar (and what differentiation makes of
them) are supported; anything else is a :class:`~smcgen.errors.CodegenError`.
"""
from __future__ import annotations

from functools import singledispatch

import casadi as ca
import sympy as sp

from smcgen.errors import CodegenError
from smcgen.ir import ExprFunction, RK4Function

__all__ = ["to_casadi", "casadi_function"]

_UNARY = {
    sp.exp: ca.exp, sp.log: ca.log, sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
    sp.tanh: ca.tanh, sp.Abs: ca.fabs, sp.sign: ca.sign,
}


def to_casadi(expr, symbols: dict, cache: dict | None = None):
    """SymPy expression -> CasADi SX, with ``symbols`` mapping SymPy symbols to SX.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> X = ca.SX.sym("x")
    >>> f = ca.Function("f", [X], [to_casadi(2 * sp.exp(x) + sp.Rational(1, 2), {x: X})])
    >>> float(f(0.0))
    2.5
    """
    cache = {} if cache is None else cache
    return _conv(sp.sympify(expr), symbols, cache)


def _conv(e, symbols, cache):
    hit = cache.get(e)
    if hit is not None:
        return hit
    if e.is_Symbol:
        if e not in symbols:
            raise CodegenError(f"symbol {e} has no value in the generated code")
        out = symbols[e]
    elif e.is_Number or e.is_NumberSymbol:
        if not e.is_real:
            raise CodegenError(f"complex constant {e} in a control law")
        out = ca.SX(float(e))
    elif e.is_Add:
        args = [_conv(a, symbols, cache) for a in e.args]
        out = args[0]
        for a in args[1:]:
            out = out + a
    elif e.is_Mul:
        args = [_conv(a, symbols, cache) for a in e.args]
        out = args[0]
        for a in args[1:]:
            out = out * a
    elif e.is_Pow:
        base, expo = e.args
        b = _conv(base, symbols, cache)
        if expo == -1:
            out = 1 / b
        elif expo == sp.Rational(1, 2):
            out = ca.sqrt(b)
        elif expo == 2:
            out = b * b
        elif expo.is_Integer and expo > 0:
            out = ca.constpow(b, float(expo))
        elif expo.is_Integer:
            out = 1 / ca.constpow(b, float(-expo))
        else:
            out = ca.power(b, _conv(expo, symbols, cache))
    elif e.func in _UNARY:
        out = _UNARY[e.func](_conv(e.args[0], symbols, cache))
    elif isinstance(e, (sp.Min, sp.Max)):
        fn = ca.fmin if isinstance(e, sp.Min) else ca.fmax
        args = [_conv(a, symbols, cache) for a in e.args]
        out = args[0]
        for a in args[1:]:
            out = fn(out, a)
    else:
        raise CodegenError(f"cannot generate code for {e.func.__name__} in {e}; the control law "
                           "uses a function outside the model grammar")
    cache[e] = out
    return out


@singledispatch
def casadi_function(spec, full_name: str) -> ca.Function:
    """The CasADi function ``full_name`` of one hand-off function of the law
    (:class:`~smcgen.ir.ExprFunction` or :class:`~smcgen.ir.RK4Function`)."""
    raise CodegenError(f"no code generation for a {type(spec).__name__} ({full_name})")


@casadi_function.register
def _expr(spec: ExprFunction, full_name: str) -> ca.Function:
    syms = [list(v) if isinstance(v, (list, tuple)) else [v] for v in spec.inputs]
    ins = [ca.SX.sym(f"in{i}", len(s)) for i, s in enumerate(syms)]
    table = {s: ins[i][j] for i, group in enumerate(syms) for j, s in enumerate(group)}
    cache: dict = {}
    outs = [to_casadi(e, table, cache) for e in spec.outputs]
    return ca.Function(full_name, ins, ca.cse([ca.vertcat(*outs)]))


@casadi_function.register
def _rk4(spec: RK4Function, full_name: str) -> ca.Function:
    # RK4 over one sample, u (and any extra input, e.g. the measurement) held
    X = ca.SX.sym("x", len(spec.x))
    U = ca.SX.sym("u")
    extras = [ca.SX.sym(f"e{i}") for i in range(len(spec.extra))]
    table = {s: X[j] for j, s in enumerate(spec.x)}
    table[spec.u] = U
    table.update({s: extras[i] for i, s in enumerate(spec.extra)})
    rhs = ca.vertcat(*[to_casadi(e, table, {}) for e in spec.rhs])
    fdyn = ca.Function("dyn", [X, U, *extras], [rhs])
    h = float(spec.h)
    x = X
    for _ in range(int(spec.steps)):
        k1 = fdyn(x, U, *extras)
        k2 = fdyn(x + 0.5 * h * k1, U, *extras)
        k3 = fdyn(x + 0.5 * h * k2, U, *extras)
        k4 = fdyn(x + h * k3, U, *extras)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function(full_name, [X, U, *extras], ca.cse([x]))
