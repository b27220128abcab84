"""Closed-loop metrics (docs/model-format.md §8) from a :class:`~smcgen.sim.closed_loop.SimResult`.

- iae, ise: ∫|e| dt, ∫e² dt (trapezoid on the sample grid), e = y − r;
- settling_time: first t after which |e| stays within 2% of the initial error (or of the
  setpoint step) for the rest of the horizon; None if never;
- overshoot: largest excursion beyond the target against the initial error direction,
  as a fraction of the initial error (or step);
- tv_u: total variation Σ|u_k − u_{k−1}|, the chattering measure;
- max_abs_u: max |u| of the deviation command; saturated_time: time at a limit;
- final_error: e at the end; status_flags: OR of the controller's status bits.

Whole-process metrics (:func:`whole_process`, docs/json-outputs.md): left_region_time (time
with any state outside its ``region``), states ({NAME: {min, max, final}}, absolute units),
input_final (absolute) and settled (the output settled, the states stayed finite and in
their region); :func:`verdict` says it in one sentence.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

__all__ = ["metrics", "settled_within", "output_outcome", "Process", "process_metrics",
           "region_exits", "outside_region", "output_settling_time", "started_outside",
           "whole_process", "verdict", "held_measurement", "DIVERGENCE_FACTOR",
           "SETTLED_DWELL", "BAND_FLOOR", "band_floor"]


def settled_within(t, e, band: float):
    """First time after which |e| <= band to the end, or None."""
    outside = np.nonzero(np.abs(e) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return None if last == len(t) - 1 else float(t[last + 1])


#: The settling band's floor, relative to the output's magnitude (at least 1): a run whose
#: error never leaves double rounding (nothing happens, or a change with no effect) has
#: settled, where 2 % of a rounding-level excursion is below the rounding itself.
BAND_FLOOR = 1e-9


def band_floor(res) -> float:
    """The smallest settling band of a run: :data:`BAND_FLOOR` × max(1, |y|, |r|)."""
    y, r = np.asarray(res.y, float), np.asarray(res.r, float)
    mags = [1.0] + [float(np.max(np.abs(a))) for a in (y, r)
                    if a.size and np.all(np.isfinite(a))]
    return BAND_FLOOR * max(mags)


def metrics(res) -> dict:
    t, e, u = res.t, res.y - res.r, res.u
    step = float(np.max(np.abs(np.diff(res.r)))) if len(res.r) > 1 else 0.0
    ref = step if step > 0 else abs(float(e[0]))
    # a disturbance-only run (no step, no initial error): 2 % of its largest excursion
    peak = float(np.max(np.abs(e))) if len(e) and np.all(np.isfinite(e)) else 0.0
    band = max(0.02 * (ref if ref > 0 else peak), band_floor(res))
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


#: Output excursion, in multiples of the initial error or step, taken as divergence.
DIVERGENCE_FACTOR = 10.0
#: Fraction of the horizon at its end that a settled output must spend inside the band.
SETTLED_DWELL = 0.1


def output_outcome(res, settling_time) -> tuple[bool, bool]:
    """(output settled, diverged) of a run from its output error alone.

    Settled: the settling time exists and leaves at least the last ``SETTLED_DWELL`` of the
    horizon inside the band (a limit cycle that happens to cross zero at the last sample
    has not settled), and the run did not diverge; for several outputs the settling time
    is that of the worst loop against 2 % of the largest step or initial error of any loop
    (docs/decisions.md 49). Diverged: the output error is not finite or leaves
    ``DIVERGENCE_FACTOR`` times the initial error (or setpoint step); without either (a
    disturbance-only run) only a non-finite output has diverged.
    """
    e = np.asarray(res.y, float) - np.asarray(res.r, float)
    e = e.reshape(len(e), -1)
    if not np.all(np.isfinite(e)):
        return False, True
    r = np.asarray(res.r, float).reshape(len(e), -1)
    step = float(np.max(np.abs(np.diff(r, axis=0)))) if len(e) > 1 else 0.0
    scale = max(step, float(np.max(np.abs(e[0]))))
    ref = max(scale, 1e-12)
    # without a step or an initial error (a disturbance-only scenario) there is no scale
    # to diverge against: only a non-finite output has diverged
    diverged = bool(scale > 0 and np.max(np.abs(e)) > DIVERGENCE_FACTOR * ref)
    settling_time = output_settling_time(res, settling_time)
    t_end = float(np.asarray(res.t)[-1])
    ok = settling_time is not None and settling_time <= (1 - SETTLED_DWELL) * t_end
    return bool(ok and not diverged), diverged


def output_settling_time(res, settling_time):
    """The settling time that judges the output: ``settling_time`` (§8) for one output;
    for several (a transfer matrix) that of the worst loop against 2 % of the largest step
    or initial error of any loop (a loop without its own step has no band of its own,
    docs/decisions.md 49)."""
    e = np.asarray(res.y, float) - np.asarray(res.r, float)
    e = e.reshape(len(e), -1)
    if e.shape[1] == 1 or not np.all(np.isfinite(e)):
        return settling_time
    r = np.asarray(res.r, float).reshape(len(e), -1)
    step = float(np.max(np.abs(np.diff(r, axis=0)))) if len(e) > 1 else 0.0
    ref = max(step, float(np.max(np.abs(e[0]))))
    if ref == 0:                       # disturbance-only: 2 % of the largest excursion
        ref = float(np.max(np.abs(e)))
    return settled_within(np.asarray(res.t), np.max(np.abs(e), axis=1),
                          max(0.02 * ref, band_floor(res)))


@dataclass(frozen=True)
class Process:
    """What the whole-process metrics read of a run besides its output error.

    ``names`` label the columns of the trajectory; with ``outputs`` the trajectory is the
    output ``res.y`` (transfer-function models, which have no physical states), else the
    plant states ``res.x`` plus ``operating_point`` (absolute units). ``region`` maps a
    name to its ``(low, high)``, absolute units; ``input_op`` is the operating input.
    """

    names: tuple
    operating_point: tuple = ()
    region: Mapping = field(default_factory=dict)
    input_op: float = 0.0
    outputs: bool = False

    def trajectory(self, res) -> np.ndarray:
        """(samples, names) trajectory in absolute units."""
        if self.outputs:
            y = np.asarray(res.y, float)
            return y.reshape(len(y), -1)
        x = np.asarray(res.x, float).reshape(len(res.t), -1)
        return x + np.asarray(self.operating_point, float)[None, :]


def _finite_or_none(v: float):
    return float(v) if math.isfinite(v) else None


def outside_region(col, low: float, high: float) -> tuple[np.ndarray, int]:
    """(samples counted outside the region, index of the first sample inside it).

    A value that is not finite is outside. A state that starts outside its region (a
    scenario's ``initial`` chosen there) is counted only from its first sample inside:
    the start is the scenario's choice, leaving the region afterwards is the loop's
    (docs/decisions.md 71). A state that never enters is outside throughout; the first
    index is then ``len(col)``.
    """
    col = np.asarray(col, float)
    with np.errstate(invalid="ignore"):
        inside = (col >= low) & (col <= high)
    first_in = int(np.argmax(inside)) if inside.any() else len(col)
    counted = ~inside
    if first_in < len(col):
        counted[:first_in] = False
    return counted, first_in


def region_exits(res, process: Process) -> list:
    """Every state counted outside its region (:func:`outside_region`): ``{state, first,
    side, bound, worst, excess, time, entered}`` sorted by ``first`` (the first counted
    sample time outside), ``worst`` the value furthest beyond the bound (absolute units),
    ``excess`` = |worst − bound| (None when not finite), ``time`` the time counted
    outside, ``entered`` the time the state first was inside (None if never)."""
    x = process.trajectory(res)
    t = np.asarray(res.t, float)
    out = []
    for j, name in enumerate(process.names):
        if name not in process.region:
            continue
        lo, hi = (float(b) for b in process.region[name])
        bad, first_in = outside_region(x[:, j], lo, hi)
        if not bad.any():
            continue
        col = x[bad, j]
        first = int(np.argmax(bad))
        finite = np.isfinite(col)
        over = float(np.max(col[finite] - hi)) if finite.any() else -math.inf
        under = float(np.max(lo - col[finite])) if finite.any() else -math.inf
        if not finite.all() or not finite.any():
            side, bound, excess = "not finite", hi, math.nan
        elif over >= under:
            side, bound, excess = "above", hi, over
        else:
            side, bound, excess = "below", lo, under
        worst = bound + excess if side == "above" else bound - excess
        out.append({"state": name, "first": float(t[first]), "side": side, "bound": bound,
                    "worst": _finite_or_none(worst), "excess": _finite_or_none(excess),
                    "time": float(np.count_nonzero(bad) * res.sample_time),
                    "entered": float(t[first_in]) if first_in < len(t) else None})
    return sorted(out, key=lambda d: d["first"])


def started_outside(res, process: Process) -> list:
    """``(state, entered)`` of the states that start outside their region and enter it
    later (not counted as leaving it, :func:`outside_region`)."""
    x = process.trajectory(res)
    t = np.asarray(res.t, float)
    out = []
    for j, name in enumerate(process.names):
        if name in process.region:
            lo, hi = (float(b) for b in process.region[name])
            _, first_in = outside_region(x[:, j], lo, hi)
            if 0 < first_in < len(t):
                out.append((name, float(t[first_in])))
    return out


def process_metrics(res, process: Process) -> dict:
    """The whole-process metrics of a run (docs/json-outputs.md): ``left_region_time``
    (time with any state outside its region; 0 without a region), ``states`` (``{NAME:
    {min, max, final}}``, absolute units, None where not finite) and ``input_final``
    (absolute units; a list for several inputs)."""
    x = process.trajectory(res)
    states = {}
    for j, name in enumerate(process.names):
        col = x[:, j]
        fin = bool(np.all(np.isfinite(col)))
        states[name] = {"min": float(np.min(col)) if fin else None,
                        "max": float(np.max(col)) if fin else None,
                        "final": _finite_or_none(float(col[-1]))}
    outside = np.zeros(len(x), bool)
    for j, name in enumerate(process.names):
        if name in process.region:
            lo, hi = (float(b) for b in process.region[name])
            outside |= outside_region(x[:, j], lo, hi)[0]
    u = np.asarray(res.u, float)
    u_end = u[-1] + process.input_op
    return {"left_region_time": float(np.count_nonzero(outside) * res.sample_time),
            "states": states,
            "input_final": ([_finite_or_none(float(v)) for v in u_end] if np.ndim(u_end)
                            else float(u_end)),
            "_states_finite": bool(np.all(np.isfinite(x)))}


def whole_process(res, met: dict, process: Process) -> dict:
    """``met`` with the whole-process metrics and ``settled`` (docs/json-outputs.md): the
    output settled (:func:`output_outcome`), the state trajectory is finite and no state
    left its region at any sample."""
    pm = process_metrics(res, process)
    finite = pm.pop("_states_finite")
    out_ok, _ = output_outcome(res, met.get("settling_time"))
    return {**met, **pm,
            "settled": bool(out_ok and finite and pm["left_region_time"] == 0.0)}


def held_measurement(res, process: Process, time_unit: str = "time unit") -> str:
    """"" or a clause for the verdict: the controller rejected its measurement (status bit
    1: a measured value, or one computed from it, not finite or outside the controller's
    window, the region widened by its width on each side) and held its command — from when,
    for how long, and which states were outside their windows then. A process upset that
    takes a state out of its window is held as a sensor fault would be (decision 56)."""
    status = np.asarray(getattr(res, "status", ()), dtype=np.int64).ravel()
    held = np.nonzero(status & 1)[0] if status.size else np.array([], int)
    if not held.size:
        return ""
    k = int(held[0])
    t = np.asarray(res.t, float)
    x = process.trajectory(res) if not process.outputs else None
    outside = []
    if x is not None and k < len(x):
        for j, name in enumerate(process.names):
            if name not in process.region:
                continue
            lo, hi = (float(b) for b in process.region[name])
            w = hi - lo
            v = float(x[k, j])
            if not (math.isfinite(v) and lo - w <= v <= hi + w):
                outside.append(f"{name} = {v:.6g} outside its window [{lo - w:.6g}, "
                               f"{hi + w:.6g}]")
    why = ("; ".join(outside) if outside else
           "a measured or computed value not finite or outside its window")
    return (f"the controller rejected its measurement and held its command for "
            f"{held.size * res.sample_time:.4g} {time_unit} from t = {t[k]:.4g} {time_unit} "
            f"(status bit 1: {why})")


def verdict(res, met: dict, process: Process, time_unit: str = "time unit") -> str:
    """One sentence for people on a run: whether it settled and, when a state left its
    region, which state, when first and by how much (absolute units) -- a run whose output
    settles while a state leaves its region is not reported as a success."""
    st = output_settling_time(res, met.get("settling_time"))
    out_ok, diverged = output_outcome(res, st)
    exits = region_exits(res, process)
    parts = []
    for d in exits:
        if d["excess"] is None:
            parts.append(f"state {d['state']} left its region at t = {d['first']:.4g} "
                         f"{time_unit} (not finite)")
        else:
            parts.append(f"state {d['state']} left its region at t = {d['first']:.4g} "
                         f"{time_unit}, {d['excess']:.4g} {d['side']} its bound "
                         f"{d['bound']:.6g} (reached {d['worst']:.6g}; outside for "
                         f"{d['time']:.4g} {time_unit})")
    late = "".join(f"; {n} started outside its region and entered it at t = {te:.4g} "
                   f"{time_unit}" for n, te in started_outside(res, process))
    held = held_measurement(res, process, time_unit)
    late += f"; {held}" if held else ""
    if met.get("settled"):
        where = ("no state left its region" if process.region else
                 "a transfer-function model (no states)" if process.outputs else
                 "no region declared, states not checked")
        return f"settled at t = {st:.4g} {time_unit}; {where}{late}"
    if diverged:
        output = "the output diverged"
    elif out_ok:
        output = f"the output alone settled at t = {st:.4g} {time_unit}"
    elif st is None:
        output = "the output does not stay in its 2 % band to the end"
    else:
        output = (f"the output enters its 2 % band only at t = {st:.4g} {time_unit}, in "
                  "the last 10 % of the horizon")
    if not parts and out_ok:
        parts.append("a state is not finite")
    return "not settled: " + "; ".join(parts + [output]) + late
