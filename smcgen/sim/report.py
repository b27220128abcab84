"""Write a simulation report: metrics (JSON, Markdown) and one plot per thesis figure.

In: the model's name/title/units and ``{scenario: (SimResult, metrics, settings)}``.
Out: files in the report folder (``metrics.json`` in the docs/model-format.md §8 shape,
``metrics.md``, ``fig<N>.png`` with every scenario of a thesis figure in the same
axes, ``<scenario>.png`` for a scenario without a figure), and the JSON object itself.
Everything is rendered in memory and the files are written together at the end
(:class:`~smcgen.files.Staged`), so a failure leaves the previous report or none.
"""
from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

from smcgen.files import Staged, unique_filenames
from smcgen.schemes import Status
from smcgen.sim.plots import scenario_png
from smcgen.sim.units import delta_unit, gain_unit

__all__ = ["report_json", "metrics_markdown", "figure_files", "figure_pngs", "write_report",
           "METRIC_KEYS", "PROCESS_KEYS"]

METRIC_KEYS = ("iae", "ise", "settling_time", "overshoot", "tv_u", "max_abs_u",
               "saturated_time", "final_error")
#: Whole-process metrics (docs/json-outputs.md), after METRIC_KEYS in every entry.
PROCESS_KEYS = ("settled", "left_region_time", "input_final", "states")


def _entry(met: dict) -> dict:
    """The metrics of one controller as in the JSON: METRIC_KEYS, then the whole-process
    keys the run has (a run built by hand may have only METRIC_KEYS)."""
    return {k: met[k] for k in METRIC_KEYS} | {k: met[k] for k in PROCESS_KEYS if k in met}


def report_json(results: dict) -> dict:
    """``{"scenarios": {NAME: {"controller": {...metrics}, "status_flags": N}}}``
    (docs/model-format.md §8)."""
    out = {}
    for name, (_, met, settings) in results.items():
        entry = {"controller": _entry(met) | {
            "status_flags": met["status_flags"]}, "status_flags": met["status_flags"],
            "scheme": settings.get("scheme")}
        if "verdict" in met:
            entry["verdict"] = met["verdict"]
        for bname, (_, bmet) in (settings.get("baselines") or {}).items():
            entry[bname] = _entry(bmet) | ({"verdict": bmet["verdict"]} if "verdict" in bmet
                                           else {})
        out[name] = entry
    return {"scenarios": out}


def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, int):
        return str(v)
    return f"{v:.4g}"


def _cell(text) -> str:
    """User text in a Markdown table cell: one line, ``|`` escaped."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _settled(v) -> str:
    return "—" if v is None else ("yes" if v else "no")


def _input_final(v) -> str:
    if isinstance(v, list):
        return ", ".join(_fmt(x) for x in v)
    return _fmt(v)


def _process_cells(met: dict) -> list:
    return [_settled(met.get("settled")), _fmt(met.get("left_region_time")),
            _input_final(met.get("input_final"))]


def _range(d: dict) -> str:
    return (f"{_fmt(d['min'])} … {_fmt(d['max'])} (end {_fmt(d['final'])})"
            if d else "—")


def metrics_markdown(title: str, results: dict, scenarios) -> str:
    cols = ["scenario", "figure", *METRIC_KEYS, "status_flags", "settled", "left_region_time",
            "input_final"]
    lines = [f"# {' '.join(str(title).split())}: closed-loop metrics", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    names: list = []
    for name, (_, met, settings) in results.items():
        fig = scenarios[name].get("figure") or ""
        row = [_cell(name), _cell(fig), *(_fmt(met[k]) for k in METRIC_KEYS),
               str(met["status_flags"]), *_process_cells(met)]
        lines.append("| " + " | ".join(row) + " |")
        for bname, (_, bmet) in (settings.get("baselines") or {}).items():
            row = ([f"↳ {_cell(bname)}", ""] + [_fmt(bmet[k]) for k in METRIC_KEYS] + ["—"]
                   + _process_cells(bmet))
            lines.append("| " + " | ".join(row) + " |")
        for n in met.get("states") or {}:
            if n not in names:
                names.append(n)
    lines += ["", "iae, ise: integral of |e|, e²; settling_time: within 2 % of the initial error "
              "for the rest of the horizon (— if never); tv_u: total variation of u "
              f"(chattering); u in deviation units; status_flags: {Status.describe()}; "
              "settled: the output settled (in its band for the last 10 % of the horizon) "
              "and no state left its region; left_region_time: time with any state outside "
              "its region (0 without a region); input_final in absolute units."]
    if names:
        lines += ["", "State ranges (min … max, end value; absolute units):", "",
                  "| scenario | " + " | ".join(_cell(n) for n in names) + " |",
                  "|" + "---|" * (len(names) + 1)]
        for name, (_, met, settings) in results.items():
            runs = [(_cell(name), met)] + [(f"↳ {_cell(b)}", bm) for b, (_, bm) in
                                           (settings.get("baselines") or {}).items()]
            for label, m in runs:
                st = m.get("states") or {}
                lines.append(f"| {label} | " + " | ".join(_range(st.get(n, {})) for n in names)
                             + " |")
    verdicts = [(name, met["verdict"]) for name, (_, met, _) in results.items()
                if "verdict" in met]
    if verdicts:
        lines += ["", "Verdicts:", ""] + [f"- {_cell(n)}: {_cell(v)}" for n, v in verdicts]
    return "\n".join(lines) + "\n"


def figure_files(results: dict, scenarios) -> dict:
    """``{file name: [scenario, ...]}``: one PNG per thesis figure (its scenarios share
    the axes), one per scenario without a figure; names safe and bounded
    (:func:`~smcgen.files.unique_filenames`)."""
    groups: dict = {}
    for name in results:
        fig = scenarios[name].get("figure")
        key = ("figure", str(fig)) if fig else ("scenario", name)
        groups.setdefault(key, []).append(name)
    # "4.5 (uncertainty corners)" -> fig4_5_uncertainty_corners.png
    files = unique_filenames({k: "fig" + re.sub(r"[^0-9a-z]+", "_", k[1].lower()).strip("_")
                              if k[0] == "figure" else k[1] for k in groups}, ".png")
    return {files[k]: names for k, names in groups.items()}


def _shared_unit(units: list):
    """The unit of an axis several scenarios share: theirs if they agree, else None."""
    return units[0] if units and len(set(units)) == 1 else None


def figure_pngs(results: dict, scenarios, *, title: str, time_unit: str, output: str,
                input_name: str, input_op: float, states=None, units=None) -> dict:
    """``{file name: PNG bytes}`` of :func:`figure_files`: each figure's scenarios (and
    their baselines) in the same axes, the thesis figure in the title; ``units`` maps a
    state or input name to its unit for the axis labels.

    In a figure with baselines our controller is labelled by its scheme (``adaptive_smc``,
    with the scenario's title when several scenarios share the figure), beside the
    baselines' names; without baselines, by the scenario's title.
    """
    units = units or {}
    pngs: dict = {}
    for fname, names in figure_files(results, scenarios).items():
        fig = scenarios[names[0]].get("figure")
        label = f" (thesis Fig. {fig})" if fig else ""
        # several scenarios share the axes and are told apart by the legend
        what = scenarios[names[0]].get("title", names[0]) if len(names) == 1 else ""
        full = textwrap.fill(f"{title}{': ' + what if what else ''}{label}", 90)
        compared = any(results[n][2].get("baselines") for n in names)
        runs = {}
        for n in names:
            entry = scenarios[n].get("title", n)
            scheme = results[n][2].get("scheme")
            if compared and scheme:
                entry = f"{scheme} (smcgen)" if len(names) == 1 else f"{scheme}: {entry}"
            # two scenarios of one figure with the same title both stay in the legend
            runs[entry if entry not in runs else f"{entry} ({n})"] = results[n][0]
        # a baseline is drawn once per figure (its first scenario): the scenarios of one
        # thesis figure share the plant, and the baselines do not depend on our settings
        base: list = []
        for n in names:
            for bname, (bres, _) in (results[n][2].get("baselines") or {}).items():
                if bname not in runs:
                    runs[bname] = bres
                    base.append(bname)
        settings = [results[n][2] for n in names]
        pngs[fname] = scenario_png(
            runs, title=full, states=states, time_unit=time_unit, output=output,
            input_name=input_name, input_op=input_op, units=units,
            delta_unit=_shared_unit([delta_unit(s, units.get(output), time_unit)
                                     for s in settings]),
            # the k̂ axis shows the scenarios that adapt a gain (the others draw no k̂)
            gain_unit=_shared_unit([g for s in settings if (g := gain_unit(s, time_unit))]),
            baselines=base)
    return pngs


def write_report(out_dir, *, title: str, time_unit: str, output: str, input_name: str,
                 input_op: float, results: dict, scenarios, states=None, units=None) -> dict:
    """Write metrics and plots; returns ``{"json": obj, "files": [paths]}``.

    The folder is created if missing; the files replace earlier ones of the same name
    (a symbolic link among them is replaced, never written through).
    """
    out = Path(out_dir)
    obj = report_json(results)
    st = Staged()
    st.add(out / "metrics.json", json.dumps(obj, indent=2, allow_nan=False) + "\n")
    st.add(out / "metrics.md", metrics_markdown(title, results, scenarios))
    for fname, data in figure_pngs(results, scenarios, title=title, time_unit=time_unit,
                                   output=output, input_name=input_name, input_op=input_op,
                                   states=states, units=units).items():
        st.add(out / fname, data)
    return {"json": obj, "files": st.commit()}
