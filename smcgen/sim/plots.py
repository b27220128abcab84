"""Closed-loop plots for people: output, input, sliding variable (and adaptive gain) (PNG).

Axes carry units (the model's time unit and variables; δ and k̂ in the units
:mod:`smcgen.sim.units` derives), the title names the thesis figure, and compared
controllers share the axes. Multi-loop results get one line per loop (y1, y2, ...); the
adaptive-gain panel appears only for our schemes that adapt a gain, and shows only their
k̂: a baseline's own internal gain (PIDSMC's K_p) is another quantity and is not drawn.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from smcgen.files import figure_png, literal

__all__ = ["scenario_png", "scenario_figure"]


def _key(label: str) -> str:
    """A legend entry: literal, and short enough for the legend to fit beside the axes
    (the whole scenario name is in metrics.md)."""
    label = str(label)
    return literal(label if len(label) <= 60 else label[:59] + "…")


def _ylabel(ax, name: str, unit: str | None) -> None:
    """The axis label ``name [unit]``; a unit that would not fit beside the panel
    (``(output unit)/(dimensionless time)``) goes on a second line, in a smaller font."""
    if not unit:
        ax.set_ylabel(literal(name))
    elif len(name) + len(unit) <= 30:
        ax.set_ylabel(literal(f"{name} [{unit}]"))
    else:
        ax.set_ylabel(literal(f"{name}\n[{unit}]"), fontsize=8)


def _lines(ax, t, values, label, **kw):
    v = np.asarray(values)
    if v.ndim == 1:
        return ax.plot(t, v, label=_key(label), **kw)
    return [ax.plot(t, v[:, i], label=_key(f"{label}: {i + 1}"), **kw)
            for i in range(v.shape[1])]


def scenario_png(runs: dict, *, title: str, time_unit: str, output: str, input_name: str,
                 input_op: float, states=None, units=None, delta_unit: str | None = None,
                 gain_unit: str | None = None, baselines=()) -> bytes:
    """One figure as PNG bytes; ``runs`` maps a label to a SimResult.

    ``units`` (optional) maps the output's state and the input to their units, shown in
    the axis labels (``T − T_op [K]``); ``delta_unit`` and ``gain_unit`` label the δ̂ and
    k̂ axes (:func:`smcgen.sim.units.delta_unit`, :func:`~smcgen.sim.units.gain_unit`).
    ``baselines`` names the runs that are compared baselines: their δ is drawn, their
    ``k_hat`` (an internal gain of their own, if any) is not.

    Every user text (title, labels, variable names, units) is shown literally. The
    figure is a bare :class:`~matplotlib.figure.Figure`, not registered with pyplot, so
    nothing outlives the call, whatever fails.
    """
    fig = scenario_figure(runs, title=title, time_unit=time_unit, output=output,
                          input_name=input_name, input_op=input_op, states=states, units=units,
                          delta_unit=delta_unit, gain_unit=gain_unit, baselines=baselines)
    return figure_png(fig)


def scenario_figure(runs: dict, *, title: str, time_unit: str, output: str, input_name: str,
                    input_op: float, states=None, units=None, delta_unit: str | None = None,
                    gain_unit: str | None = None, baselines=()) -> Figure:
    """The :class:`~matplotlib.figure.Figure` of :func:`scenario_png` (for tests that
    read its axes)."""
    baselines = set(baselines)
    adaptive = any(np.any(np.asarray(r.k_hat) != 0) for label, r in runs.items()
                   if label not in baselines)
    observed = [(label, r) for label, r in runs.items() if r.x_hat is not None]
    n_ax = 3 + adaptive + bool(observed)
    fig = Figure(figsize=(8, 2.3 * n_ax + 0.6))
    axes = fig.subplots(n_ax, 1, sharex=True)
    _draw(axes, runs, adaptive, observed, time_unit=time_unit, output=output,
          input_name=input_name, input_op=input_op, states=states, units=units or {},
          delta_unit=delta_unit, gain_unit=gain_unit, baselines=baselines)
    fig.suptitle(literal(title), fontsize=10)
    fig.tight_layout()
    return fig


def _draw(axes, runs, adaptive, observed, *, time_unit, output, input_name, input_op,
          states, units, delta_unit, gain_unit, baselines):
    for label, res in runs.items():
        _lines(axes[0], res.t, res.y, label if not res.extra else f"y, {label}")
        for name, values in res.extra.items():
            axes[0].plot(res.t, values, linestyle="--", label=_key(f"{name}, {label}"))
        _lines(axes[1], res.t, np.asarray(res.u) + input_op, label, drawstyle="steps-post")
        _lines(axes[2], res.t, res.delta, label)
        if adaptive and label not in baselines:
            axes[3].plot(res.t, res.k_hat, label=_key(label))
    if observed:
        ax = axes[-1]
        for label, res in observed:
            err = np.asarray(res.x) - np.asarray(res.x_hat)
            for i, name in enumerate(states or [f"x{j + 1}" for j in range(err.shape[1])]):
                ax.plot(res.t, err[:, i], label=_key(f"{name}, {label}"))
        names = list(states or [])
        declared = {units.get(n) for n in names}
        # one unit when every state declares the same; else each its own
        _ylabel(ax, "observer error x − x̂", declared.pop() if len(declared) == 1 and
                None not in declared else "each state's unit")
        ax.legend(loc="best", fontsize=7)
    first = next(iter(runs.values()))
    r = np.asarray(first.r)
    for i in range(1 if r.ndim == 1 else r.shape[1]):
        axes[0].plot(first.t, r if r.ndim == 1 else r[:, i], "k--", linewidth=0.8,
                     label="setpoint" if i == 0 else None)
    out_unit = f" [{units[output]}]" if output in units else ""
    in_unit = f" [{units[input_name]}]" if input_name in units else ""
    axes[0].set_ylabel(literal((f"{output} − {output}_op" if output != "y" else "y (deviation)")
                               + out_unit))
    axes[1].set_ylabel(literal(input_name + in_unit))
    lo, hi = first.u_limits
    for lim in (lo, hi):
        if np.isfinite(lim) and abs(lim) < 1e9:      # "no limit" is not drawn
            axes[1].axhline(lim + input_op, color="grey", linewidth=0.6, linestyle=":")
    _ylabel(axes[2], "sliding variable δ̂", delta_unit)
    if adaptive:
        _ylabel(axes[3], "adaptive gain k̂", gain_unit)
    axes[-1].set_xlabel(literal(f"time [{time_unit}]"))
    for ax in axes:
        ax.grid(True, linewidth=0.3)
    axes[0].legend(loc="best", fontsize=7)
