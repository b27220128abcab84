"""Monte-Carlo report: summary JSON and Markdown, every sample as CSV, one figure (PNG).

In: a :class:`~smcgen.scenario.montecarlo.MonteCarloResult`. Out: files in the report folder,
rendered in memory and written together at the end (:class:`~smcgen.files.Staged`),
so a failure or an interrupted run leaves the old report (or none), never half of one.

The figure has three panels for people: the output envelope (5-95 % and min-max of all
samples, the median, and the undrawn scenario in the same axes), the distribution of
the IAE, and the IAE against the drawn quantity it depends on most (Spearman).
"""
from __future__ import annotations

import csv
import io
import json
import textwrap
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from smcgen.files import Staged, figure_png, literal
from smcgen.sim.units import OUTPUT_FALLBACK, product

__all__ = ["write_montecarlo_report", "montecarlo_markdown", "montecarlo_figure", "percent"]


def percent(v: float) -> str:
    """A fraction as a percentage with two decimals (99.96 %, not a rounded 100.0 %)."""
    return f"{100 * v:.2f}"


def _line(text) -> str:
    """User text on one Markdown line (a YAML block scalar may hold newlines)."""
    return " ".join(str(text).split())


def _g(v) -> str:
    return "—" if v is None else f"{v:.4g}"


def montecarlo_markdown(res) -> str:
    s = res.summary
    lo, hi = s["settled_fraction_ci95"]
    lines = [f"# {_line(res.title)}: Monte Carlo of scenario `{_line(res.scenario)}`", "",
             f"{s['samples']} samples, seed {s['seed']}, engine: {s['engine']}. "
             f"Settled (in the 2 % band for at least the last 10 % of the horizon, states "
             f"finite and never outside their region): "
             f"**{s['settled']} of {s['samples']}** ({percent(s['settled_fraction'])} %, 95 % "
             f"interval {percent(lo)}–{percent(hi)} %); diverged: {s['diverged']}; "
             f"left the region (a state outside its region at some time, so not settled): "
             f"{s['left_region']} ({percent(s['left_region_fraction'])} %), longest time "
             f"outside {_g(s['worst_left_region_time'])} {_line(res.time_unit)}.", "",
             "| drawn | drawn on | low | high | scenario's value | Spearman ρ with IAE |",
             "|---|---|---|---|---|---|"]
    for nm, d in s["drawn"].items():
        box = (f"[{d['box'][0]:.5g}, {d['box'][1]:.5g}]" if d.get("box") else "—")
        lines.append(f"| {nm} | {box} | {d['low']:.5g} | {d['high']:.5g} | "
                     f"{d['centre']:.5g} | {_g(s['iae_rank_correlation'].get(nm))} |")
    lines += ["", "| metric | min | 5 % | median | 95 % | max |", "|---|---|---|---|---|---|"]
    for key, q in s["metrics"].items():
        if q is None:
            lines.append(f"| {key} | — | — | — | — | — |")
        else:
            lines.append(f"| {key} | " + " | ".join(_g(q[c]) for c in
                                                   ("min", "p5", "median", "p95", "max")) + " |")
    if s.get("baselines"):
        lines += ["", "Baselines on the same draws:", "",
                  "| controller | settled | left region | longest outside | median IAE | "
                  "95 % IAE | controller's IAE lower |",
                  "|---|---|---|---|---|---|---|",
                  f"| smcgen controller ({s['engine']}) | {s['settled']} | "
                  f"{s['left_region']} | {_g(s['worst_left_region_time'])} | "
                  f"{_g((s['metrics']['iae'] or {}).get('median'))} | "
                  f"{_g((s['metrics']['iae'] or {}).get('p95'))} | — |"]
        for label, b in s["baselines"].items():
            q = b["metrics"]["iae"] or {}
            lines.append(f"| {label} | {b['settled']} | {b['left_region']} | "
                         f"{_g(b['worst_left_region_time'])} | {_g(q.get('median'))} | "
                         f"{_g(q.get('p95'))} | {percent(b['controller_lower_iae_fraction'])} % |")
    w = s["worst"]
    lines += ["", f"Worst sample (largest IAE): #{w['sample']}, IAE {_g(w['iae'])}, "
                  f"{'settled' if w['settled'] else 'not settled'}; "
              + ", ".join(f"{k} = {v:.5g}" for k, v in w["draw"].items()) + ".",
              "", "Settling time percentiles are over the settled samples. Controller flags "
                  f"(samples): saturated {s['flagged']['saturated']}, bad measurement "
                  f"{s['flagged']['bad_measurement']}, division guard "
                  f"{s['flagged']['division_guard']}."]
    return "\n".join(lines) + "\n"


def _csv(res) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = list(res.metrics)
    labels = list(res.baselines)

    def num(v):
        return "" if not np.isfinite(v) else f"{v:.10g}"
    w.writerow(["sample", *res.names, *keys, "settled", "diverged", "status_flags",
                *(f"{c} [{label}]" for label in labels for c in ("iae", "settled"))])
    for k in range(len(res.settled)):
        w.writerow([k, *(f"{v:.10g}" for v in res.draws[k]),
                    *(num(res.metrics[m][k]) for m in keys),
                    int(res.settled[k]), int(res.diverged[k]), int(res.flags[k]),
                    *(v for label in labels for v in
                      (num(res.baselines[label]["metrics"]["iae"][k]),
                       int(res.baselines[label]["settled"][k])))])
    return buf.getvalue()


def _output_label(res) -> str:
    """The envelope's y label: the output's deviation in its declared unit."""
    name, unit = res.output, res.output_unit or OUTPUT_FALLBACK
    what = ("output y (deviation from the operating point)" if name == "y"
            else f"{name} − {name}_op")
    return f"{what} [{unit}]"


def _iae_label(res) -> str:
    """The IAE's unit: output × time."""
    return f"IAE [{product(res.output_unit or OUTPUT_FALLBACK, res.time_unit)}]"


def _figure(res) -> bytes:
    """The three panels as PNG bytes."""
    return figure_png(montecarlo_figure(res))


def montecarlo_figure(res) -> Figure:
    """The three panels as a :class:`~matplotlib.figure.Figure` (not registered with pyplot);
    user text (title, scenario, names, units) literal."""
    t, y = res.t, res.y.astype(float)
    fig = Figure(figsize=(15, 4.4))
    axes = fig.subplots(1, 3)
    ax = axes[0]
    for j in range(y.shape[2]):
        yj = y[:, :, j]
        label = "" if y.shape[2] == 1 else f" y{j + 1}"
        ok = np.all(np.isfinite(yj), axis=1)
        if ok.any():
            q = np.percentile(yj[ok], [0, 5, 50, 95, 100], axis=0)
            ax.fill_between(t, q[0], q[4], color=f"C{j}", alpha=0.12,
                            label=f"min–max{label}")
            ax.fill_between(t, q[1], q[3], color=f"C{j}", alpha=0.3, label=f"5–95 %{label}")
            ax.plot(t, q[2], color=f"C{j}", lw=1.2, label=f"median{label}")
        ax.plot(t, res.y_nominal[:, j], color="k", lw=1, ls="--",
                label=f"scenario plant{label}")
    if np.any(res.r):
        ax.plot(t, res.r[:, 0], color="grey", lw=0.8, ls=":", label="setpoint")
    ax.set_xlabel(literal(f"time [{res.time_unit}]"))
    ax.set_ylabel(literal(_output_label(res)))
    ax.set_title("output envelope")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    iae = res.metrics["iae"]
    fin = iae[np.isfinite(iae)]
    ax = axes[1]
    if len(fin):
        every = [fin] + [b["metrics"]["iae"][np.isfinite(b["metrics"]["iae"])]
                         for b in res.baselines.values()]
        edges = np.histogram_bin_edges(np.concatenate(every),
                                       bins=min(50, max(5, len(fin) // 10)))
        ax.hist(fin, bins=edges, color="C0", label="smcgen controller" if res.baselines else None)
        for c, (label, b) in enumerate(res.baselines.items(), start=1):
            v = b["metrics"]["iae"]
            ax.hist(v[np.isfinite(v)], bins=edges, histtype="step", color=f"C{c}", lw=1.5,
                    label=literal(label))
        if res.baselines:
            ax.legend(fontsize=7)
    ax.set_xlabel(literal(_iae_label(res)))
    ax.set_ylabel("samples")
    ax.set_title("IAE distribution")
    ax.grid(alpha=0.3)
    ax = axes[2]
    corr = res.summary.get("iae_rank_correlation", {})
    ranked = sorted((abs(v), k) for k, v in corr.items() if v is not None)
    name = ranked[-1][1] if ranked else res.names[0]
    j = list(res.names).index(name)
    ok = np.isfinite(iae)
    ax.scatter(res.draws[ok & res.settled, j], iae[ok & res.settled], s=6, c="C0",
               label="settled")
    ax.scatter(res.draws[ok & ~res.settled, j], iae[ok & ~res.settled], s=8, c="C3",
               marker="x", label="not settled")
    ax.axvline(res.nominal_draw[j], color="k", ls="--", lw=0.8, label="scenario value")
    ax.set_xlabel(literal(f"{name} (drawn)"))
    ax.set_ylabel(literal(_iae_label(res)))
    rho = corr.get(name)
    ax.set_title(literal(f"IAE vs {name}"
                         + (f" (Spearman ρ = {rho:.2f})" if rho is not None else "")))
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig_label = f", thesis Fig. {res.figure} scenario" if res.figure else ""
    fig.suptitle(literal(textwrap.fill(f"{res.title}: Monte Carlo, {len(res.settled)} plants "
                                       f"drawn for scenario '{res.scenario}'{fig_label}",
                                       110)),
                 fontsize=11)
    fig.tight_layout()
    return fig


def write_montecarlo_report(res, out_dir) -> list:
    """Write montecarlo.json/.md, samples.csv and montecarlo.png; returns the paths."""
    out = Path(out_dir)
    st = Staged()
    st.add(out / "montecarlo.json", json.dumps(res.summary, indent=2, allow_nan=False) + "\n")
    st.add(out / "montecarlo.md", montecarlo_markdown(res))
    st.add(out / "samples.csv", _csv(res))
    st.add(out / "montecarlo.png", _figure(res))
    return st.commit()
