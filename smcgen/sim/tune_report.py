"""Report of ``smcgen tune``: JSON, Markdown and one figure, written with the tuned model.

In: a :class:`~smcgen.scenario.tune.TuneResult` (read by attribute: the report knows no
stage). Out: ``tune.json`` (docs/json-outputs.md), ``tune.md`` and ``tune.png`` (before and
after in the same axes, on the out-of-sample draws: output envelope, IAE and TV(u)
distributions) in the report folder, and the tuned model file, rendered in memory and written
together (:class:`~smcgen.files.Staged`).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["tune_json", "tune_markdown", "tune_text", "write_tune_report"]


def tune_json(res, tuned_file=None) -> dict:
    """The object ``smcgen tune --json`` prints (docs/json-outputs.md)."""
    s = res.spec
    return {
        "model": res.model, "source": res.source, "scenario": res.scenario,
        "scheme": res.scheme, "tuned_model": None if tuned_file is None else str(tuned_file),
        "objective": "mean IAE (capped), constraints by penalty, best feasible candidate kept",
        "optimizer": "scipy.optimize.minimize, Nelder-Mead in log of the factors",
        "samples": s.samples, "seed": s.seed, "check_seed": s.out_of_sample_seed,
        "spread": res.ensembles[("before", "in")].spread,
        "delay_spread": res.ensembles[("before", "in")].delay_spread,
        "max_evals": s.max_evals, "evaluations": len(res.history),
        "constraints": res.constraints,
        "settings": res.overrides, "changed": bool(res.overrides),
        "tunables": list(res.tunables), "skipped": list(res.skipped),
        "before": res.before, "after": res.after,
        "validation": res.validation,
        "check": {"seed": s.out_of_sample_seed, "before": res.check_before,
                  "after": res.check_after},
        "command_noise": res.command_noise,
        "history": [{k: v for k, v in h.items()} for h in res.history],
    }


def _g(v) -> str:
    return "—" if v is None else f"{v:.4g}"


def tune_markdown(res, tuned_file=None) -> str:
    """The before/after report in Markdown."""
    from smcgen.sim.mc_report import percent
    j = tune_json(res, tuned_file)
    lines = [f"# Tuning of `{res.model}` ({res.scheme}) on scenario `{res.scenario}`", "",
             f"{j['samples']} drawn plants (seed {j['seed']}, spread ±{100 * j['spread']:g} %, "
             f"delay spread ±{100 * j['delay_spread']:g} %), the same for every candidate "
             f"(common random numbers); {j['evaluations']} candidates of at most "
             f"{j['max_evals']} ({j['optimizer']}). Objective: mean IAE, a draw's IAE capped "
             f"at {_g(res.constraints['iae_cap'])}; constraints: settled fraction ≥ "
             f"{percent(res.constraints['settled_fraction_min'])} %, median TV(u) ≤ "
             f"{_g(res.constraints['tv_u_median_max'])}. The result is the best of the search's "
             f"last improvements ({res.validation['candidates']} re-scored) on "
             f"{res.validation['before']['samples']} validation draws "
             f"(seed {res.validation['seed']}), checked on "
             f"{j['samples']} draws neither step saw (seed {j['check_seed']}).", ""]
    if tuned_file is not None:
        lines += [f"Tuned model: `{tuned_file}`" + ("" if res.overrides else
                  " (unchanged: no feasible candidate beat the untuned design)"), ""]
    lines += ["| setting | rule | bounds | untuned | tuned | factor | search factor |",
              "|---|---|---|---|---|---|---|"]
    for t in res.tunables:
        lines.append(f"| `{t['path']}` | {t['rule']} | ×{t['bounds'][0]:g}–{t['bounds'][1]:g} | "
                     f"{t['untuned']} | {t['tuned']} | {t['factor']:.4g} | "
                     f"{t.get('search_factor', t['factor']):.4g} |")
    for sk in res.skipped:
        lines.append(f"| `{sk['path']}` | not tuned: {sk['reason']} | | | | | |")
    lines += ["", "Untuned: as `smcgen analyze` resolves it (written or derived); tuned: as the "
              "tuned file writes it; factor: their ratio (of the roots, for `sliding.c`); "
              "search factor: the optimizer's."]
    for t in res.tunables:
        if t.get("note"):
            lines += ["", f"`{t['path']}`: {t['note']}."]
    for line in _noise_lines(res):
        lines += ["", line]
    lines += ["", "| draws | design | settled | diverged | mean IAE | median IAE | "
                  "median TV(u) |", "|---|---|---|---|---|---|---|"]
    val = res.validation
    for label, pair in ((f"tuning (seed {j['seed']})", (res.before, res.after)),
                        (f"selection (seed {val['seed']})", (val["before"], val["after"])),
                        (f"check (seed {j['check_seed']})", (res.check_before, res.check_after))):
        for name, o in zip(("before", "after"), pair):
            lines.append(f"| {label} | {name} | {percent(o['settled_fraction'])} % | "
                         f"{o['diverged']} | {_g(o['mean_iae'])} | {_g(o['median_iae'])} | "
                         f"{_g(o['tv_u_median'])} |")
    lines += ["", f"IAE in output × {res.time_unit}; TV(u) (total variation of the command) in "
                  "input units; settled: in the 2 % band for the last 10 % of the horizon, "
                  "states finite and inside their region (docs/model-format.md §8).", ""]
    return "\n".join(lines)


def _noise_lines(res) -> list:
    """The command-noise comparison (and its warning), or nothing without sensor_noise."""
    cn = res.command_noise
    if not cn:
        return []
    b, a = cn["untuned"], cn["tuned"]

    def state(o):
        return "above" if o["chatters"] else "below"
    line = (f"Command noise from the declared `sensor_noise` (the synthesis's linear estimate "
            f"σ_u at the operating point): {b['sigma_u']:.3g} → {a['sigma_u']:.3g}, "
            f"{100 * b['share']:.3g} → {100 * a['share']:.3g} % of the half input range "
            f"(untuned {state(b)}, tuned {state(a)} the synthesis's chatter threshold); the "
            "objective does not weigh it.")
    return [line] + ([f"**Warning:** {cn['warning']}."] if cn.get("warning") else [])


def tune_text(res, files=()) -> str:
    """The summary ``smcgen tune`` prints without ``--json``: the tuned settings, before and
    after on the tuning and the check draws, the command noise, and the files written."""
    from smcgen.sim.mc_report import percent
    lines = [f"{res.model}, scenario {res.scenario}: {len(res.history)} candidates "
             f"({res.scheme}); " + ("tuned:" if res.overrides else
                                    "no feasible candidate beat the untuned design")]
    for t in res.tunables:
        lines.append(f"  {t['path']}: {t['untuned']} -> {t['tuned']} (x{t['factor']:.3g})")
        if t.get("note"):
            lines.append(f"    ({t['note']})")
    nan = float("nan")
    for where, b, a in (("tuning draws", res.before, res.after),
                        ("out of sample", res.check_before, res.check_after)):
        lines.append(f"{where} (seed {b['seed']}): median IAE "
                     f"{b['median_iae'] or nan:.4g} -> {a['median_iae'] or nan:.4g}, "
                     f"settled {percent(b['settled_fraction'])} -> "
                     f"{percent(a['settled_fraction'])} %, median TV(u) "
                     f"{b['tv_u_median'] or nan:.4g} -> {a['tv_u_median'] or nan:.4g}")
    cn = res.command_noise
    if cn:
        b, a = cn["untuned"], cn["tuned"]
        lines.append(f"command noise (sensor_noise, linear estimate): sigma_u "
                     f"{b['sigma_u']:.3g} -> {a['sigma_u']:.3g}, {100 * b['share']:.3g} -> "
                     f"{100 * a['share']:.3g} % of the half input range"
                     + (" (both above the chatter threshold)" if a["chatters"] and b["chatters"]
                        else ""))
        if cn.get("warning"):
            lines.append(f"warning: {cn['warning']}")
    lines += [f"wrote {f}" for f in files]
    return "\n".join(lines)


def _figure(res) -> bytes:
    """Before vs after on the check draws: output envelope, IAE and TV(u) distributions."""
    from matplotlib.figure import Figure

    from smcgen.files import figure_png, literal
    fig = Figure(figsize=(15, 4.4))
    axes = fig.subplots(1, 3)
    ens = {"before": res.ensembles[("before", "out")], "after": res.ensembles[("after", "out")]}
    ax = axes[0]
    for c, (label, mc) in enumerate(ens.items()):
        y = mc.y[:, :, 0].astype(float)
        ok = np.all(np.isfinite(y), axis=1)
        if ok.any():
            q = np.percentile(y[ok], [5, 50, 95], axis=0)
            ax.fill_between(mc.t, q[0], q[2], color=f"C{c}", alpha=0.25,
                            label=f"{label}: 5–95 %")
            ax.plot(mc.t, q[1], color=f"C{c}", lw=1.3, label=f"{label}: median")
    first = ens["before"]
    if np.any(first.r):
        ax.plot(first.t, first.r[:, 0], color="grey", lw=0.8, ls=":", label="setpoint")
    ax.set_xlabel(literal(f"time [{res.time_unit}]"))
    ax.set_ylabel("output y [output unit, deviation from the operating point]")
    ax.set_title("output envelope, check draws")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    for ax, key, unit, title in (
            (axes[1], "iae", f"IAE [output unit × {res.time_unit}]", "IAE per draw"),
            (axes[2], "tv_u", "TV(u) [input unit]", "command total variation per draw")):
        vals = {k: np.asarray(mc.metrics[key], float) for k, mc in ens.items()}
        fin = [v[np.isfinite(v)] for v in vals.values()]
        if sum(len(v) for v in fin):
            edges = np.histogram_bin_edges(np.concatenate(fin), bins=30)
            for c, (label, v) in enumerate(zip(vals, fin)):
                ax.hist(v, bins=edges, histtype="step", lw=1.6, color=f"C{c}",
                        label=f"{label} (median {np.median(v):.3g})" if len(v) else label)
        if key == "tv_u":
            ax.axvline(res.constraints["tv_u_median_max"], color="k", ls="--", lw=0.8,
                       label="2 × untuned median (tuning)")
        ax.set_xlabel(literal(unit))
        ax.set_ylabel("draws")
        ax.set_title(title)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(literal(f"{res.model}: {res.scheme} before and after smcgen tune, "
                         f"{first.spec.samples} check draws for scenario '{res.scenario}' "
                         f"(seed {first.spec.seed})"), fontsize=11)
    fig.tight_layout()
    return figure_png(fig)


def write_tune_report(res, out_dir, tuned_file) -> list:
    """Write the tuned model file, tune.json, tune.md and tune.png together; their paths.

    The model file is rendered (and read back) before anything is written.
    """
    from smcgen.files import Staged
    from smcgen.model.rewrite import tuned_model_text
    text = Path(res.source).read_text(encoding="utf-8")
    new = tuned_model_text(text, res.overrides, res.source) if res.overrides else text
    out = Path(out_dir)
    st = Staged()
    st.add(tuned_file, new)
    st.add(out / "tune.json", json.dumps(tune_json(res, tuned_file), indent=2,
                                         allow_nan=False) + "\n")
    st.add(out / "tune.md", tune_markdown(res, tuned_file))
    st.add(out / "tune.png", _figure(res))
    return st.commit()
