"""Uncertainty bound b_min = 1 − sup |Δa/a|, eq. (3.17), over the uncertain box and region.

The supremum is taken over the corners of the uncertain-parameter box and a
deterministic sample of the operating region (``region:`` in the model file;
without it, at the operating point only, which the report says). If a(x)
changes sign in the region, the bound does not exist and b_min is −inf.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
import sympy as sp

from smcgen.symbolic import numeric_function

__all__ = ["BMin", "b_min"]

_SAMPLES = 4000


@dataclass(frozen=True)
class BMin:
    value: float
    over: str            # "operating point" | "region"
    constant: bool       # Δa/a does not depend on the states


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
        av = np.broadcast_to(np.asarray(fa(*args), dtype=float), (states.shape[1],))
        dv = np.broadcast_to(np.asarray(fd(*args), dtype=float), (states.shape[1],))
        if np.any(av == 0) or (av.min() < 0 < av.max()):
            return BMin(-np.inf, over, constant)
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
    vals = np.abs(np.broadcast_to(np.asarray(fun(*pts.T), dtype=float), (len(pts),)))
    vals = np.where(np.isfinite(vals), vals, 0.0)
    best = float(vals.max())
    for i in np.argsort(vals)[-5:]:
        res = minimize(lambda p: -abs(float(fun(*p))), pts[i], method="L-BFGS-B",
                       bounds=list(zip(lows, highs)))
        if res.success and np.isfinite(res.fun):
            best = max(best, -float(res.fun))
    return FMax(best, "region" if op_dev_box else "operating point")
