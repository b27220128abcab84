"""Uncertainty bound b_min = 1 − sup |Δa/a|, eq. (3.17), over the uncertain box and region.

The supremum is taken over the corners of the uncertain-parameter box and a
deterministic sample of the operating region (``region:`` in the model file;
without it, at the operating point only, which the report says). If a(x)
changes sign in the region, the bound does not exist and b_min is −inf. If a(x),
Δa(x) or the f_max function is undefined (NaN) or infinite at a sample, the bound
does not exist either: an AnalysisError names the sample (narrow the region or fix
the formula); such samples are never skipped.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
import sympy as sp

from smcgen.errors import AnalysisError
from smcgen.symbolic import numeric_function

__all__ = ["BMin", "b_min", "FMax", "f_max"]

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


@dataclass(frozen=True)
class BMin:
    value: float
    over: str            # "operating point" | "region"
    constant: bool       # Δa/a does not depend on the states
    #: when a(x) changes sign (value −inf): "a = … at <point> and … at <point>"
    sign_change: str | None = None


def b_min(a, da, x, op_dev_box: dict, unc_boxes: dict, nominal: dict, seed: int = 0) -> BMin:
    """1 − sup |Δa/a| (3.17); ``op_dev_box`` maps deviation states to (low, high)."""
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
        cols = []
        for xi in x:
            lo, hi = op_dev_box.get(xi, (0.0, 0.0))
            cols.append(np.concatenate([[0.0, lo, hi], rng.uniform(lo, hi, _SAMPLES)]))
        states = np.array(cols)
        over = "region"
    else:
        states = np.zeros((len(x), 1))
        over = "operating point"
    worst = 0.0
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
        worst = max(worst, float(np.max(np.abs(dv / av))))
    return BMin(1.0 - worst, over, constant)


@dataclass(frozen=True)
class FMax:
    value: float
    over: str


def f_max(a, b, da, db, x, op_dev_box: dict, unc_boxes: dict, nominal: dict,
          seed: int = 0) -> FMax:
    """f_max = sup |Δb − Δa b/a| (3.16) by sampling, then local maximisation from the best.

    Over the uncertain box (corners and samples) and the region (without one, at the
    operating point only).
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
    return FMax(best, over)
