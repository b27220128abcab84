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
import sympy as sp  # noqa: F401  (the example of to_casadi)

from smcgen import sx
from smcgen.errors import CodegenError
from smcgen.ir import ExprFunction, RK4Function

__all__ = ["to_casadi", "casadi_function"]


def to_casadi(expr, symbols: dict, cache: dict | None = None):
    """:func:`smcgen.sx.to_casadi`, a node outside the model grammar a CodegenError.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> to_casadi(sp.besselj(0, x), {x: ca.SX.sym("x")})
    Traceback (most recent call last):
    ...
    smcgen.errors.CodegenError: cannot generate code for besselj in besselj(0, x); ...
    """
    try:
        return sx.to_casadi(expr, symbols, cache)
    except sx.UnsupportedFunction as exc:
        raise CodegenError(str(exc)) from None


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
