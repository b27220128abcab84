"""Guaranteed enclosures of SymPy expressions over boxes, and a branch-and-bound supremum.

For ``bounds: certified`` (docs/model-format.md, controller settings): the sampled
``f_max`` (3.16) and ``b_min`` (3.17) of :mod:`smcgen.analysis.bounds` can only
under-estimate a supremum; here an expression is evaluated in interval arithmetic
(mpmath's interval functions, ``mpmath.libmp.libmpi``, which round every endpoint outward,
so the enclosure holds for the real numbers and not only for doubles) over a box of its
symbols, and :func:`sup_abs` bisects the box until the largest upper bound of |expr| over
the remaining boxes is within a tolerance of the best value found at a point, or the box
budget (:data:`smcgen.budgets.MAX_BOUND_BOXES`) is spent. Either way the returned bound is
guaranteed: it is the maximum of the upper bounds of the boxes that cover the domain. Each
box's bound is the tighter of the natural enclosure and the mean-value form
f(m) + ∇f(X)·(X − m).

A sub-expression with no finite enclosure on a box — a division by an interval that
contains 0, a log or a square root of an interval that reaches below 0, a tan over a
pole — makes the whole box's bound infinite, so the box is split; where the formula is
really undefined the bound stays infinite and the caller says so.

In: a SymPy expression, its symbols and a box ``{symbol: (low, high)}``. Out: ``(low,
high)`` doubles (:func:`interval`) and :class:`Supremum` (:func:`sup_abs`).

Examples
--------
>>> import sympy as sp
>>> x = sp.Symbol("x")
>>> lo, hi = interval(sp.exp(x) - x, [x], {x: (0.0, 1.0)})
>>> lo <= 1.0 and hi >= sp.E - 1
True
>>> s = sup_abs(x * (1 - x), [x], {x: (0.0, 1.0)}, max_boxes=2000)
>>> 0.25 <= s.upper <= 0.26
True
"""
from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass

import mpmath.libmp.libmpi as mpi
import numpy as np
import sympy as sp
from mpmath.libmp import (
    finf,
    fnan,
    fninf,
    fone,
    from_float,
    from_int,
    fzero,
    mpf_abs,
    mpf_ge,
    mpf_gt,
    mpf_le,
    mpf_lt,
    round_ceiling,
    round_floor,
    to_float,
)

from smcgen import budgets
from smcgen.symbolic import expression_size, numeric_function

__all__ = ["interval", "compile_interval", "compile_intervals", "sup_abs", "Supremum"]

#: Working precision (bits) of the interval endpoints; every operation rounds outward.
# mpmath's libmpi works on (low, high) pairs of raw mpf values; calling it directly, not
# through mpmath.iv's number objects, makes a box evaluation several times cheaper.
_PREC = 53
_SPECIAL = (finf, fninf, fnan)


def _up(v) -> float:
    """The smallest double >= v (v a raw mpf)."""
    return to_float(v, rnd=round_ceiling)


def _down(v) -> float:
    """The largest double <= v."""
    return to_float(v, rnd=round_floor)


def _finite(v):
    if v is None or v[0] in _SPECIAL or v[1] in _SPECIAL:
        return None
    return v


def _point(x) -> tuple:
    return (x, x)


def _const(p: int, q: int = 1) -> tuple:
    return mpi.mpi_div(_point(from_int(p)), _point(from_int(q)), _PREC)


def _number(e: sp.Expr) -> tuple:
    """A guaranteed enclosure of a SymPy number (rationals exactly, floats as stored)."""
    if e.is_Rational:
        return _const(int(e.p), int(e.q))
    if e.is_Float:                 # its exact binary value, whatever its precision
        r = sp.Rational(e)
        return _const(int(r.p), int(r.q))
    if e is sp.pi:
        return mpi.mpi_pi(_PREC)
    if e is sp.E:
        return mpi.mpi_exp(_point(fone), _PREC)
    raise ValueError(f"no interval for the number {e}")


def _monotone(fun, v):
    """Enclosure of an increasing function from its enclosures at the two endpoints."""
    a, b = fun(_point(v[0])), fun(_point(v[1]))
    if a is None or b is None:
        return None
    return (a[0], b[1])


def _exp(v):
    return mpi.mpi_exp(v, _PREC)


def _log(v):
    return mpi.mpi_log(v, _PREC) if mpf_gt(v[0], fzero) else None


def _sqrt(v):
    return mpi.mpi_sqrt(v, _PREC) if mpf_ge(v[0], fzero) else None


def _tanh(v):
    one, two = _point(fone), _const(2)

    def at(p):       # tanh p = 1 − 2/(e^{2p} + 1), an enclosure at a point
        return mpi.mpi_sub(one, mpi.mpi_div(two, mpi.mpi_add(
            mpi.mpi_exp(mpi.mpi_mul(two, p, _PREC), _PREC), one, _PREC), _PREC), _PREC)
    return _monotone(at, v)


def _abs(v):
    return mpi.mpi_abs(v, _PREC)


def _sign(v):
    lo, hi = v

    def sgn(x):
        return -1 if mpf_lt(x, fzero) else (1 if mpf_gt(x, fzero) else 0)
    return (from_int(sgn(lo)), from_int(sgn(hi)))


def _recip(v):
    if mpf_le(v[0], fzero) and mpf_le(fzero, v[1]):
        return None
    return mpi.mpi_div(_point(fone), v, _PREC)


def _pow(base, expo: sp.Expr, expo_iv):
    """base**expo: integer powers of any base; other powers of a base >= 0 (> 0 for a
    negative or symbolic exponent), as the real function the C code evaluates."""
    if expo.is_Integer or (expo.is_Float and float(expo).is_integer()):
        n = int(expo)
        if n == 0:
            return _point(fone)
        p = mpi.mpi_pow_int(base, abs(n), _PREC)   # even powers of a base around 0: [0, …]
        return p if n > 0 else _recip(p)
    if expo.is_Rational and expo == sp.Rational(1, 2):
        return _sqrt(base)
    if expo_iv is None:
        return None
    if expo.is_number and mpf_gt(expo_iv[0], fzero):
        if mpf_lt(base[0], fzero):
            return None

        def at(p):   # x**e increases on [0, inf) for e > 0; 0**e = 0
            if p[1] == fzero:
                return _point(fzero)
            return _exp(mpi.mpi_mul(expo_iv, mpi.mpi_log(p, _PREC), _PREC))
        return _monotone(at, base)
    if mpf_le(base[0], fzero):
        return None
    return _exp(mpi.mpi_mul(expo_iv, mpi.mpi_log(base, _PREC), _PREC))


def _minmax(args, pick_min: bool):
    def pick(xs):
        out = xs[0]
        for x in xs[1:]:
            if (mpf_lt(x, out) if pick_min else mpf_gt(x, out)):
                out = x
        return out
    return (pick([a[0] for a in args]), pick([a[1] for a in args]))


_UNARY: dict = {
    sp.exp: _exp,
    sp.log: _log,
    sp.sin: lambda v: mpi.mpi_sin(v, _PREC),
    sp.cos: lambda v: mpi.mpi_cos(v, _PREC),
    sp.tan: lambda v: mpi.mpi_tan(v, _PREC),
    sp.tanh: _tanh,
    sp.Abs: _abs,
    sp.sign: _sign,
}


def compile_interval(expr, symbols) -> Callable[[list], object]:
    """A function of a list of intervals (one per symbol, (low, high) pairs of raw mpmath
    numbers) to an enclosure of ``expr``, or None when no finite enclosure was found; common
    sub-expressions are evaluated once."""
    ev = compile_intervals([expr], symbols)
    return lambda args: ev(args)[0]


def compile_intervals(exprs, symbols) -> Callable[[list], list]:
    """:func:`compile_interval` of several expressions at once, sharing their common
    sub-expressions: the function returns the list of their enclosures."""
    exprs = [sp.sympify(e) for e in exprs]
    index = {s: i for i, s in enumerate(symbols)}
    missing = set().union(*(e.free_symbols for e in exprs)) - set(index)
    if missing:
        raise ValueError(f"no interval given for {sorted(map(str, missing))}")
    reps, bodies = sp.cse(exprs, order="none")
    env: dict = {}

    def build(e: sp.Expr) -> Callable[[list], object]:
        if e in env:
            k = env[e]
            return lambda args, cache: cache[k]
        if e.is_Symbol:
            i = index[e]
            return lambda args, cache: args[i]
        if e.is_Rational or e.is_Float or e in (sp.pi, sp.E):
            c = _number(e)
            return lambda args, cache: c
        if e.is_Atom:
            raise ValueError(f"no interval for {e}")
        kids = [build(a) for a in e.args]
        if e.is_Add:
            def add(args, cache):
                out = _point(fzero)
                for k in kids:
                    v = k(args, cache)
                    if v is None:
                        return None
                    out = mpi.mpi_add(out, v, _PREC)
                return _finite(out)
            return add
        if e.is_Mul:
            def mul(args, cache):
                out = _point(fone)
                for k in kids:
                    v = k(args, cache)
                    if v is None:
                        return None
                    out = mpi.mpi_mul(out, v, _PREC)
                return _finite(out)
            return mul
        if e.is_Pow:
            base_f, expo_f = kids
            expo = e.exp

            def power(args, cache):
                b = base_f(args, cache)
                if b is None:
                    return None
                return _finite(_pow(b, expo, expo_f(args, cache)))
            return power
        if isinstance(e, (sp.Min, sp.Max)):
            pick_min = isinstance(e, sp.Min)

            def minmax(args, cache):
                vs = [k(args, cache) for k in kids]
                return None if any(v is None for v in vs) else _minmax(vs, pick_min)
            return minmax
        fun = _UNARY.get(e.func)
        if fun is None or len(kids) != 1:
            raise ValueError(f"no interval arithmetic for {e.func.__name__}()")
        (arg,) = kids

        def unary(args, cache):
            v = arg(args, cache)
            return None if v is None else _finite(fun(v))
        return unary

    steps = []
    for k, (sym, sub) in enumerate(reps):
        steps.append(build(sub))
        env[sym] = k             # later uses of the cse symbol read the cached value
    finals = [build(body) for body in bodies]

    def evaluate(args: list) -> list:
        cache: list = []
        for st in steps:
            cache.append(st(args, cache))
        return [final(args, cache) for final in finals]
    return evaluate


def _box_ivs(symbols, box) -> list:
    return [(from_float(float(box[s][0])), from_float(float(box[s][1]))) for s in symbols]


def interval(expr, symbols, box) -> tuple[float, float]:
    """(low, high), doubles enclosing ``expr`` over ``box``; (−inf, inf) when no finite
    enclosure was found (see the module docstring)."""
    v = compile_interval(expr, symbols)(_box_ivs(symbols, box))
    if v is None:
        return -math.inf, math.inf
    return _down(v[0]), _up(v[1])


@dataclass(frozen=True)
class Supremum:
    """A guaranteed upper bound of sup |expr| over a box, and how it was reached."""

    upper: float         # guaranteed: sup |expr| <= upper (inf: no finite bound found)
    lower: float         # |expr| at the best point found, in doubles (≈ <= sup |expr|)
    boxes: int           # boxes evaluated
    complete: bool       # upper - lower closed to the tolerance within the budget


def sup_abs(expr, symbols, box, *, max_boxes: int, rtol: float = 1e-3, atol: float = 1e-12,
            start: float = 0.0) -> Supremum:
    """Branch and bound on sup |expr| over ``box`` (``{symbol: (low, high)}``).

    The box with the largest upper bound is split at the middle of its widest side
    (relative to the box's); the midpoint of every box is evaluated for the best known
    value, which starts at ``start`` (a sampled supremum). The search stops when the
    largest upper bound is within ``rtol``·value + ``atol`` of the best value, or after
    ``max_boxes`` boxes; the bound returned is then the largest upper bound over the boxes
    left, which cover the whole box.
    """
    symbols = list(symbols)
    lows = [float(box[s][0]) for s in symbols]
    highs = [float(box[s][1]) for s in symbols]
    scale = [(h - lo) or 1.0 for lo, h in zip(lows, highs)]
    best = float(start)
    ev = compile_interval(expr, symbols)
    # the mean-value form f(m) + ∇f(X)·(X − m) encloses f too, and its overestimate shrinks
    # with the square of the box's width where the natural one's shrinks with the width
    moving = [i for i, (lo, h) in enumerate(zip(lows, highs)) if h > lo]
    ev_all = None
    # differentiating grows the expression about n-fold: within the derived-size budget only
    if expression_size(expr).nodes * len(moving) <= budgets.MAX_DERIVED_NODES:
        try:                  # f and ∇f in one pass: they share most sub-expressions
            ev_all = compile_intervals([expr] + [sp.diff(expr, symbols[i]) for i in moving],
                                       symbols)
        except ValueError:    # a derivative the interval arithmetic lacks (Heaviside, ...)
            pass

    def enclosure(lo, hi):
        ivs = [(from_float(a), from_float(b)) for a, b in zip(lo, hi)]
        if ev_all is None:
            return ev(ivs)
        v, *grads = ev_all(ivs)
        if v is None or any(g is None for g in grads):
            return v
        mid = [(a + b) / 2 for a, b in zip(lo, hi)]
        mv = ev([_point(from_float(m)) for m in mid])
        if mv is None:
            return v
        for g, i in zip(grads, moving):
            m = from_float(mid[i])
            # X_i − m_i, rounded outward
            d = mpi.mpi_sub((from_float(lo[i]), from_float(hi[i])), (m, m), _PREC)
            mv = mpi.mpi_add(mv, mpi.mpi_mul(g, d, _PREC), _PREC)
        if _finite(mv) is None:
            return v
        # both enclose f over the box, so their intersection does
        return (mv[0] if mpf_gt(mv[0], v[0]) else v[0], mv[1] if mpf_lt(mv[1], v[1]) else v[1])

    point = numeric_function(symbols, expr, "numpy")

    def upper_of(lo, hi) -> float:
        v = enclosure(lo, hi)
        if v is None:
            return math.inf
        a, b = mpf_abs(v[0]), mpf_abs(v[1])
        return _up(b if mpf_lt(a, b) else a)

    def point_value(p) -> float:
        # the best value found only decides when to stop; the bound is the enclosures'
        try:
            with np.errstate(all="ignore"):
                v = abs(float(point(*(np.float64(c) for c in p))))
        except (ArithmeticError, ValueError):
            return 0.0
        return v if math.isfinite(v) else 0.0

    heap: list = []
    count = 0
    tick = 0

    def push(lo, hi):
        nonlocal best, count, tick
        u = upper_of(lo, hi)
        count += 1
        best = max(best, point_value([(a + b) / 2 for a, b in zip(lo, hi)]))
        tick += 1
        heapq.heappush(heap, (-u, tick, lo, hi))

    push(lows, highs)
    while True:
        u = -heap[0][0]
        if u <= best + rtol * best + atol:
            return Supremum(u, best, count, True)
        if count + 2 > max_boxes:
            return Supremum(u, best, count, False)
        _, _, lo, hi = heapq.heappop(heap)
        k = max(range(len(lo)), key=lambda i: (hi[i] - lo[i]) / scale[i]) if lo else None
        if k is None or hi[k] <= lo[k]:
            # a point: its enclosure is as tight as the arithmetic gives
            heapq.heappush(heap, (-u, tick, lo, hi))
            return Supremum(u, best, count, u <= best + rtol * best + atol)
        mid = (lo[k] + hi[k]) / 2
        left_hi = list(hi)
        left_hi[k] = mid
        right_lo = list(lo)
        right_lo[k] = mid
        push(lo, left_hi)
        push(right_lo, hi)
