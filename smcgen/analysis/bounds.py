"""Uncertainty bound b_min = 1 − sup |Δa/a|, eq. (3.17), over the uncertain box and region.

The supremum is taken over the corners of the uncertain-parameter box and, in the
operating region (``region:`` in the model file; without it, at the operating point
only, which the report says), its corners, a deterministic sample and a local
maximisation from the best samples — as for f_max. If a(x)
changes sign in the region, the bound does not exist and b_min is −inf. If a(x),
Δa(x) or the f_max function is undefined (NaN) or infinite at a sample, the bound
does not exist either: an AnalysisError names the sample (narrow the region or fix
the formula); such samples are never skipped.

Sampling can only under-estimate a supremum. With ``certified=True`` (the controller
setting ``bounds: certified``) the same supremum is also bounded from above by interval
branch and bound over region × uncertain box (:mod:`smcgen.analysis.intervals`, budget
:data:`smcgen.budgets.MAX_BOUND_BOXES`), reported as :class:`Certified` beside the
sampled value: a guaranteed f_max >= the true sup and b_min <= the true inf.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import product

import numpy as np
import sympy as sp

from smcgen import budgets
from smcgen.analysis.intervals import sup_abs
from smcgen.errors import AnalysisError
from smcgen.symbolic import numeric_function

__all__ = ["BMin", "b_min", "FMax", "f_max", "Certified", "certified_requested"]

_SAMPLES = 4000


def _point(names, values) -> str:
    """``x1 = x1_op + 0.25, e_f = 0.04``: a sample of the region (states are deviations)."""
    parts = []
    for sym, v in zip(names, values):
        v = float(v)
        if isinstance(sym, tuple):           # (state symbol,) marks a deviation state
            sign = "-" if v < 0 else "+"
            parts.append(f"{sym[0]} = {sym[0]}_op {sign} {abs(v):.6g}" if v != 0
                         else f"{sym[0]} = {sym[0]}_op")
        else:
            parts.append(f"{sym} = {v:.6g}")
    return ", ".join(parts)


def _not_finite(what: str, value: float, names, values, over: str) -> AnalysisError:
    kind = "undefined (NaN)" if np.isnan(value) else "infinite"
    where = (" of the region" if over == "region" else "")
    fix = ("narrow `region` to where the model's formulas are defined (a sqrt or log of a "
           "state needs it >= 0 or > 0, a division by a state needs it non-zero) or fix the "
           "formula" if over == "region" else
           "fix the formula or choose another operating point")
    return AnalysisError(f"bounds: auto: {what} is {kind} at the point{where} "
                         f"{_point(names, values)}, so the bound over the {over} does not "
                         f"exist; {fix}")


def certified_requested(bounds, quantity: str) -> bool:
    """Whether the controller's ``bounds`` setting asks for the certified ``quantity``
    (``"f_max"`` or ``"b_min"``): ``bounds: certified`` or ``{quantity: certified}``."""
    if bounds == "certified":
        return True
    return isinstance(bounds, Mapping) and bounds.get(quantity) == "certified"


@dataclass(frozen=True)
class Certified:
    """A guaranteed bound of the supremum beside the sampled one (``bounds: certified``).

    ``value`` is an upper bound of f_max or a lower bound of b_min over region ×
    uncertain box, valid whether or not the search closed its gap (``complete``): it is
    the worst bound over the boxes left when the budget of ``boxes`` ran out.
    """

    value: float         # guaranteed: f_max <= value, resp. b_min >= value (±inf: none)
    sampled: float       # the sampled value it stands beside
    boxes: int           # boxes evaluated by the branch and bound
    complete: bool       # the gap closed to the tolerance within the budget

    @property
    def gap(self) -> float:
        """|certified − sampled|: how much the sampling may have missed at most."""
        return abs(self.value - self.sampled)

    def summary(self, name: str) -> str:
        """``certified f_max = 1.2 (sampled 1.19, gap 0.01, 311 boxes)``."""
        budget = ("" if self.complete else
                  f", the budget of {budgets.MAX_BOUND_BOXES} boxes "
                  "(smcgen.budgets.MAX_BOUND_BOXES) spent before the gap closed")
        return (f"certified {name} = {self.value:.6g} (sampled {self.sampled:.6g}, gap "
                f"{self.gap:.3g}, {self.boxes} boxes{budget})")


def _certified_sup(expr, symbols, box: dict, start: float, what: str):
    try:
        return sup_abs(expr, symbols, box, max_boxes=budgets.MAX_BOUND_BOXES, start=start)
    except ValueError as exc:
        raise AnalysisError(f"bounds: certified: {what} cannot be bounded by interval "
                            f"arithmetic: {exc}; use bounds: auto") from None


@dataclass(frozen=True)
class BMin:
    value: float
    over: str            # "operating point" | "region"
    constant: bool       # Δa/a does not depend on the states
    #: when a(x) changes sign (value −inf): "a = … at <point> and … at <point>"
    sign_change: str | None = None
    #: the guaranteed lower bound, when asked for (``certified=True``)
    certified: Certified | None = None


def b_min(a, da, x, op_dev_box: dict, unc_boxes: dict, nominal: dict, seed: int = 0,
          certified: bool = False) -> BMin:
    """1 − sup |Δa/a| (3.17); ``op_dev_box`` maps deviation states to (low, high).

    ``certified``: also a guaranteed lower bound (:class:`Certified`), unless a(x) is
    seen to change sign.
    """
    a = sp.sympify(a).xreplace(nominal)
    da = sp.sympify(da)
    unc = sorted((da.free_symbols | a.free_symbols) - set(x), key=str)
    da = da.xreplace({k: v for k, v in nominal.items() if k not in unc})
    # no simplify(): a and Δa of a SEOM output are large; "constant" is a structural test
    constant = not ((da.free_symbols | (a.free_symbols if da != 0 else set())) & set(x))
    fa = numeric_function(list(x) + unc, a, "numpy")
    fd = numeric_function(list(x) + unc, da, "numpy")
    rng = np.random.default_rng(seed)
    if op_dev_box:
        lo_x = np.array([op_dev_box.get(xi, (0.0, 0.0))[0] for xi in x], float)
        hi_x = np.array([op_dev_box.get(xi, (0.0, 0.0))[1] for xi in x], float)
        # the operating point, the region's corners (every one, as f_max visits them, while
        # they are at most MAX_UNCERTAIN_CORNERS; else the lowest and the highest) and
        # uniform samples; columns are points
        if 2 ** len(x) <= budgets.MAX_UNCERTAIN_CORNERS:
            corners = [np.where(np.array(c, bool), hi_x, lo_x)
                       for c in product([0, 1], repeat=len(x))]
        else:
            corners = [lo_x, hi_x]
        samples = np.array([rng.uniform(lo, hi, _SAMPLES) for lo, hi in zip(lo_x, hi_x)])
        states = np.hstack([np.zeros((len(x), 1)), np.array(corners).T,
                            samples.reshape(len(x), _SAMPLES)])
        over = "region"
    else:
        states = np.zeros((len(x), 1))
        over = "operating point"
    worst = 0.0
    starts: list = []            # (|Δa/a|, sample, uncertain corner) to refine from
    corners = list(product(*[unc_boxes.get(s, (float(nominal.get(s, 0)),) * 2) for s in unc]))
    for corner in corners or [()]:
        args = [states[i] for i in range(len(x))] + [np.full(states.shape[1], v) for v in corner]
        with np.errstate(all="ignore"):
            av = np.broadcast_to(np.asarray(fa(*args), dtype=float), (states.shape[1],))
            dv = np.broadcast_to(np.asarray(fd(*args), dtype=float), (states.shape[1],))
        for what, v in (("the input gain a(x) = L_g L_f^(rho-1) h", av),
                        ("its uncertainty Δa(x) (3.17)", dv)):
            bad = np.nonzero(~np.isfinite(v))[0]
            if bad.size:
                k = int(bad[0])
                raise _not_finite(what, float(v[k]), [(str(xi),) for xi in x] + unc,
                                  [states[i][k] for i in range(len(x))] + list(corner), over)
        if np.any(av == 0) or (av.min() < 0 < av.max()):
            names = [(str(xi),) for xi in x] + unc
            k_lo, k_hi = int(np.argmin(av)), int(np.argmax(av))
            pts = [_point(names, [states[i][k] for i in range(len(x))] + list(corner))
                   for k in (k_lo, k_hi)]
            where = " and ".join(f"a = {av[k]:.4g} at {p}" for k, p in zip((k_lo, k_hi), pts))
            return BMin(-np.inf, over, constant, where)
        ratio = np.abs(dv / av)
        worst = max(worst, float(np.max(ratio)))
        for i in np.argsort(ratio)[-5:]:            # the best starts over every corner
            starts.append((float(ratio[i]), int(i), corner))
    if op_dev_box and not constant:
        starts.sort(key=lambda t: t[0])
        worst = max(worst, _refine_ratio(fa, fd, states, starts[-5:], lo_x, hi_x))
    cert = None
    if certified:
        box = {**{xi: op_dev_box.get(xi, (0.0, 0.0)) for xi in x},
               **{s: unc_boxes.get(s, (float(nominal.get(s, 0)),) * 2) for s in unc}}
        sup = _certified_sup(da / a, list(x) + unc, box, worst, "Δa/a (3.17)")
        # 1 − upper, rounded down: the bound stays a lower bound in doubles
        low = math.nextafter(1.0 - sup.upper, -math.inf) if math.isfinite(sup.upper) else -math.inf
        cert = Certified(low, 1.0 - worst, sup.boxes, sup.complete)
    return BMin(1.0 - worst, over, constant, certified=cert)


def _refine_ratio(fa, fd, states, starts, lo_x, hi_x) -> float:
    """max |Δa/a| by local maximisation over the region from the best samples (each with
    its uncertain corner held), as f_max is refined: sampling alone can only
    under-estimate the supremum. Points where a or Δa is not finite, or a is 0, are left
    to the samples' checks (the sign test and the finiteness errors above)."""
    from scipy.optimize import minimize

    best = 0.0
    for _, i, corner in starts:
        def objective(z, corner=corner):
            with np.errstate(all="ignore"):
                av = float(fa(*z, *corner))
                dv = float(fd(*z, *corner))
            if not (np.isfinite(av) and np.isfinite(dv)) or av == 0:
                return 0.0
            return -abs(dv / av)

        res = minimize(objective, states[:, i], method="L-BFGS-B",
                       bounds=list(zip(lo_x, hi_x)))
        if np.isfinite(res.fun):
            best = max(best, -float(res.fun))
    return best


@dataclass(frozen=True)
class FMax:
    value: float
    over: str
    #: the guaranteed upper bound, when asked for (``certified=True``)
    certified: Certified | None = None


def f_max(a, b, da, db, x, op_dev_box: dict, unc_boxes: dict, nominal: dict,
          seed: int = 0, certified: bool = False) -> FMax:
    """f_max = sup |Δb − Δa b/a| (3.16) by sampling, then local maximisation from the best.

    Over the uncertain box (corners and samples) and the region (without one, at the
    operating point only). ``certified``: also a guaranteed upper bound (:class:`Certified`).
    """
    from scipy.optimize import minimize

    a = sp.sympify(a).xreplace(nominal)
    b = sp.sympify(b).xreplace(nominal)
    unc = sorted((sp.sympify(da).free_symbols | sp.sympify(db).free_symbols) - set(x), key=str)
    fixed = {k: v for k, v in nominal.items() if k not in unc}
    expr = sp.sympify(db).xreplace(fixed) - sp.sympify(da).xreplace(fixed) * b / a
    fun = numeric_function(list(x) + unc, expr, "numpy")
    rng = np.random.default_rng(seed)
    lows = [op_dev_box.get(xi, (0.0, 0.0))[0] for xi in x] + [unc_boxes.get(s, (0, 0))[0]
                                                              for s in unc]
    highs = [op_dev_box.get(xi, (0.0, 0.0))[1] for xi in x] + [unc_boxes.get(s, (0, 0))[1]
                                                               for s in unc]
    lows, highs = np.array(lows, float), np.array(highs, float)
    pts = rng.uniform(lows, highs, size=(_SAMPLES, len(lows)))
    pts = np.vstack([pts, [np.where(np.array(c), highs, lows)
                           for c in product([0, 1], repeat=len(lows))]])
    over = "region" if op_dev_box else "operating point"
    names = [(str(xi),) for xi in x] + unc
    what = "the uncertainty f(x) = Δb − Δa b/a (3.16)"
    with np.errstate(all="ignore"):
        vals = np.abs(np.broadcast_to(np.asarray(fun(*pts.T), dtype=float), (len(pts),)))
    bad = np.nonzero(~np.isfinite(vals))[0]
    if bad.size:
        raise _not_finite(what, float(vals[bad[0]]), names, pts[bad[0]], over)
    best = float(vals.max())

    def objective(p):
        with np.errstate(all="ignore"):
            v = float(fun(*p))
        if not np.isfinite(v):
            raise _not_finite(what, v, names, p, over)
        return -abs(v)

    for i in np.argsort(vals)[-5:]:
        res = minimize(objective, pts[i], method="L-BFGS-B", bounds=list(zip(lows, highs)))
        if res.success and np.isfinite(res.fun):
            best = max(best, -float(res.fun))
    cert = None
    if certified:
        syms = list(x) + unc
        sup = _certified_sup(expr, syms, {s: (lo, hi) for s, lo, hi in zip(syms, lows, highs)},
                             best, "f(x) = Δb − Δa b/a (3.16)")
        cert = Certified(sup.upper, best, sup.boxes, sup.complete)
    return FMax(best, over, cert)
