"""SymPy expressions as CasADi SX graphs, shared by the analysis (the Lie chain kept as a
graph, :mod:`smcgen.analysis.graph`) and the code generator (:mod:`smcgen.codegen`).

Shared SymPy sub-expressions become shared SX nodes (a cache keyed on the SymPy node).
Only the functions of the model grammar (and what differentiation makes of them) are
supported; anything else is an :class:`UnsupportedFunction`, which each stage reports in
its own terms.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

from smcgen.errors import SmcgenError

__all__ = ["to_casadi", "UnsupportedFunction"]


class UnsupportedFunction(SmcgenError):
    """A SymPy node with no CasADi counterpart (outside the model grammar)."""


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
            raise UnsupportedFunction(f"symbol {e} has no value in the generated code")
        out = symbols[e]
    elif e.is_Number or e.is_NumberSymbol:
        if not e.is_real:
            raise UnsupportedFunction(f"complex constant {e} in a control law")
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
        raise UnsupportedFunction(f"cannot generate code for {e.func.__name__} in {e}; the "
                                  "control law uses a function outside the model grammar")
    cache[e] = out
    return out
