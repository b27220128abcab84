"""Guaranteed enclosures of SymPy expressions over boxes, and a branch-and-bound supremum.

For ``bounds: certified`` (docs/model-format.md, controller settings): the sampled
``f_max`` (3.16) and ``b_min`` (3.17) of :mod:`smcgen.analysis.bounds` can only
under-estimate a supremum; here an expression is evaluated in interval arithmetic
(mpmath's ``iv`` context, which rounds every endpoint outward, so the enclosure holds for
the real numbers and not only for doubles) over a box of its symbols, and
:func:`sup_abs` bisects the box until the largest upper bound of |expr| over the remaining
boxes is within a tolerance of the best value found at a point, or the box budget
(:data:`smcgen.budgets.MAX_BOUND_BOXES`) is spent. Either way the returned bound is
guaranteed: it is the maximum of the upper bounds of the boxes that cover the domain.

A sub-expression with no finite enclosure on a box — a division by an interval that
contains 0, a log or a square root of an interval that reaches below 0, a tan over a
pole — makes the whole box's bound infinite, so the box is split; where the formula is
really undefined the bound stays infinite and the caller says so.

In: a SymPy expression, its symbols and a box ``{symbol: (low, high)}``. Out:
:class:`Enclosure` (``interval``) and :class:`Supremum` (``sup_abs``).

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

import mpmath
import sympy as sp
from mpmath import iv

__all__ = ["interval", "compile_interval", "sup_abs", "Supremum"]

def _up(v) -> float:
    """The smallest double >= v (v an mpmath number)."""
    f = float(v)
    return math.nextafter(f, math.inf) if f < v else f


def _down(v) -> float:
    """The largest double <= v."""
    f = float(v)
    return math.nextafter(f, -math.inf) if f > v else f


def _ends(v) -> tuple:
    lo, hi = v._mpi_
    return mpmath.mpf(lo), mpmath.mpf(hi)


def _finite(v):
    if v is None:
        return None
    lo, hi = _ends(v)
    return v if mpmath.isfinite(lo) and mpmath.isfinite(hi) else None


def _number(e: sp.Expr):
    """A guaranteed enclosure of a SymPy number (rationals exactly, floats as stored)."""
    if e.is_Integer:
        return iv.mpf(int(e))
    if e.is_Rational:
        return iv.mpf(int(e.p)) / iv.mpf(int(e.q))
    if e.is_Float:                 # its exact binary value, whatever its precision
        r = sp.Rational(e)
        return iv.mpf(int(r.p)) / iv.mpf(int(r.q))
    if e is sp.pi:
        return iv.pi
    if e is sp.E:
        return iv.e
    raise ValueError(f"no interval for the number {e}")


def _monotone(fun, v, increasing=True):
    """Enclosure of a monotone function from its enclosures at the two endpoints."""
    lo, hi = _ends(v)
    a, b = fun(iv.mpf(lo)), fun(iv.mpf(hi))
    if a is None or b is None:
        return None
    if not increasing:
        a, b = b, a
    return iv.mpf([_ends(a)[0], _ends(b)[1]])


def _log(v):
    lo, _ = _ends(v)
    return iv.log(v) if lo > 0 else None


def _sqrt(v):
    lo, _ = _ends(v)
    return iv.sqrt(v) if lo >= 0 else None


def _tanh(v):
    return _monotone(lambda p: 1 - 2 / (iv.exp(2 * p) + 1), v)


def _abs(v):
    lo, hi = _ends(v)
    if lo >= 0:
        return v
    if hi <= 0:
        return -v
    return iv.mpf([0, max(-lo, hi)])


def _sign(v):
    lo, hi = _ends(v)
    return iv.mpf([-1 if lo < 0 else (0 if lo == 0 else 1),
                   1 if hi > 0 else (0 if hi == 0 else -1)])


def _recip(v):
    lo, hi = _ends(v)
    return None if lo <= 0 <= hi else 1 / v


def _pow(base, expo: sp.Expr, expo_iv):
    """base**expo: integer powers of any base; other powers of a base >= 0 (> 0 for a
    negative or symbolic exponent), as the real function the C code evaluates."""
    if expo.is_Integer or (expo.is_Float and float(expo).is_integer()):
        n = int(expo)
        if n == 0:
            return iv.mpf(1)
        p = base ** abs(n)         # mpmath's integer power is exact about even powers
        return p if n > 0 else _recip(p)
    lo, _ = _ends(base)
    if expo.is_number and expo.is_Rational and expo == sp.Rational(1, 2):
        return _sqrt(base)
    if expo.is_number and expo_iv is not None and _ends(expo_iv)[0] > 0:
        if lo < 0:
            return None
        e = expo_iv
        # x**e increases on [0, inf) for e > 0; 0**e = 0
        return _monotone(lambda p: iv.mpf(0) if _ends(p)[1] == 0 else iv.exp(e * iv.log(p)),
                         base)
    if lo <= 0 or expo_iv is None:
        return None
    return iv.exp(expo_iv * iv.log(base))


def _minmax(args, pick):
    ends = [_ends(a) for a in args]
    return iv.mpf([pick(e[0] for e in ends), pick(e[1] for e in ends)])


_UNARY: dict = {
    sp.exp: iv.exp,
    sp.log: _log,
    sp.sin: iv.sin,
    sp.cos: iv.cos,
    sp.tan: iv.tan,
    sp.tanh: _tanh,
    sp.Abs: _abs,
    sp.sign: _sign,
}


def compile_interval(expr, symbols) -> Callable[[list], object]:
    """A function of a list of intervals (one per symbol) to an enclosure of ``expr``, or
    None when no finite enclosure was found; common sub-expressions are evaluated once."""
    expr = sp.sympify(expr)
    index = {s: i for i, s in enumerate(symbols)}
    missing = expr.free_symbols - set(index)
    if missing:
        raise ValueError(f"no interval given for {sorted(map(str, missing))}")
    reps, (body,) = sp.cse(expr, order="none")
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
                out = iv.mpf(0)
                for k in kids:
                    v = k(args, cache)
                    if v is None:
                        return None
                    out = out + v
                return _finite(out)
            return add
        if e.is_Mul:
            def mul(args, cache):
                out = iv.mpf(1)
                for k in kids:
                    v = k(args, cache)
                    if v is None:
                        return None
                    out = out * v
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
            pick = min if isinstance(e, sp.Min) else max

            def minmax(args, cache):
                vs = [k(args, cache) for k in kids]
                return None if any(v is None for v in vs) else _minmax(vs, pick)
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
    final = build(body)

    def evaluate(args: list):
        cache: list = []
        for st in steps:
            cache.append(st(args, cache))
        return final(args, cache)
    return evaluate


def _box_ivs(symbols, box) -> list:
    out = []
    for s in symbols:
        lo, hi = box[s]
        out.append(iv.mpf([float(lo), float(hi)]))
    return out


def interval(expr, symbols, box) -> tuple[float, float]:
    """(low, high), doubles enclosing ``expr`` over ``box``; (−inf, inf) when no finite
    enclosure was found (see the module docstring)."""
    v = compile_interval(expr, symbols)(_box_ivs(symbols, box))
    if v is None:
        return -math.inf, math.inf
    lo, hi = _ends(v)
    return _down(lo), _up(hi)


@dataclass(frozen=True)
class Supremum:
    """A guaranteed upper bound of sup |expr| over a box, and how it was reached."""

    upper: float         # guaranteed: sup |expr| <= upper (inf: no finite bound found)
    lower: float         # |expr| at the best point found (sup |expr| >= lower)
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
    ev = compile_interval(expr, symbols)
    lows = [float(box[s][0]) for s in symbols]
    highs = [float(box[s][1]) for s in symbols]
    scale = [(h - lo) or 1.0 for lo, h in zip(lows, highs)]
    best = float(start)

    def upper_of(lo, hi) -> float:
        v = ev([iv.mpf([a, b]) for a, b in zip(lo, hi)])
        if v is None:
            return math.inf
        a, b = _ends(v)
        return _up(max(abs(a), abs(b)))

    def point_value(p) -> float:
        v = ev([iv.mpf(c) for c in p])
        if v is None:
            return 0.0
        a, b = _ends(v)
        return float(min(abs(a), abs(b))) if a * b > 0 or a == b else 0.0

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
