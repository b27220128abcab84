"""Closed-loop metrics (docs/model-format.md §8) from a :class:`~smcgen.sim.closed_loop.SimResult`.

- iae, ise: ∫|e| dt, ∫e² dt (trapezoid on the sample grid), e = y − r;
- settling_time: first t after which |e| stays within 2% of the initial error (or of the
  setpoint step) for the rest of the horizon; None if never;
- overshoot: largest excursion beyond the target against the initial error direction,
  as a fraction of the initial error (or step);
- tv_u: total variation Σ|u_k − u_{k−1}|, the chattering measure;
- max_abs_u: max |u| of the deviation command; saturated_time: time at a limit;
- final_error: e at the end; status_flags: OR of the controller's status bits.
"""
from __future__ import annotations

import numpy as np

__all__ = ["metrics", "settled_within"]


def settled_within(t, e, band: float):
    """First time after which |e| <= band to the end, or None."""
    outside = np.nonzero(np.abs(e) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


def metrics(res) -> dict:
    t, e, u = res.t, res.y - res.r, res.u
    step = float(np.max(np.abs(np.diff(res.r)))) if len(res.r) > 1 else 0.0
    ref = step if step > 0 else abs(float(e[0]))
    band = 0.02 * ref if ref > 0 else 1e-12
    direction = np.sign(e[0]) if step == 0 else -np.sign(res.r[-1] - res.r[0])
    over = float(np.max(-direction * e)) if direction != 0 else 0.0
    lo, hi = res.u_limits
    at_limit = (u >= hi - 1e-12) | (u <= lo + 1e-12)
    return {
        "iae": float(np.trapezoid(np.abs(e), t)),
        "ise": float(np.trapezoid(e * e, t)),
        "settling_time": settled_within(t, e, band),
        "overshoot": max(0.0, over) / ref if ref > 0 else 0.0,
        "tv_u": float(np.sum(np.abs(np.diff(u)))),
        "max_abs_u": float(np.max(np.abs(u))),
        "saturated_time": float(np.count_nonzero(at_limit) * res.sample_time),
        "final_error": float(e[-1]),
        "status_flags": int(np.bitwise_or.reduce(res.status)) if len(res.status) else 0,
    }
