"""Issue 11 acceptance: the new models' scenarios and Monte Carlo, the predictors side by side
on the unstable CSTR, seom_smc against nmp_smc on the chemostat and the ch. 4 reactor.

    python benchmarks/bench_issue11_acceptance.py [--quick] [--out DIR]

Prints, criterion by criterion, tables of the numbers and ratios side by side, and writes
the comparison plots (PNG) into ``--out`` (default ``build/issue11``):

1. every scenario of models/cstr_unstable.yaml, chemostat_nmp.yaml and tanks_rd3.yaml with
   the shipped controller (only ``scheme`` and ``sample_time``): the end error of the *true*
   output (RMS over the last 10 % of the horizon, so that a noisy run is not judged on one
   sample) against a physical tolerance (``TOLERANCE``; in a scenario with noise on the
   output's sensor, at least that sensor's σ: a loop is not judged finer than its
   sensor), and ``left_region_time`` 0;
2. Monte Carlo of each model's ``nominal`` scenario over 200 plants (``--quick``: 40):
   the uncertain parameters over their design ranges and the input delay ±10 %
   (``box``), and in addition every physical parameter ±10 % (``spread``; with the
   operating point held, ``spread+hold``); ≥ 90 % settled (metrics ``settled``: 2 % band,
   no state outside its region);
3. cstr_unstable: the thesis predictor (3.20) against the re-anchored one on every scenario
   (scenario override ``controller: {predictor: {form: ...}}``);
3b. the cost of the two predictor forms in C: the compiled step of cstr_unstable timed
   side by side (ctypes; the re-anchored one integrates θ/T_s = 10 RK4 steps per sample).
4. seom_smc against nmp_smc on chemostat_nmp under μ_max −10 % (``growth_rate_error_seom`` /
   ``growth_rate_error``) and on the
   ch. 4 Van de Vusse reactor under the Fig 4.6 disturbances for 10 h (|e| < 1e-3 at the
   end, no singular time, F = F/V·V >= 0, i.e. the absolute dilution rate um >= 0).

The ch. 4 runs and the predictor variants use model copies written into ``DIR/models``; the
ch. 4 comparison switches the scheme by a scenario override (``controller: {scheme:
nmp_smc}`` keeps the thesis's settings that nmp_smc has: surface, β, gains, bounds,
predictor). Nothing here is asserted by the default test suite;
tests/e2e/test_issue11_acceptance.py (``-m slow``) asserts the criteria.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from smcgen.errors import SmcgenError  # noqa: E402
from smcgen.pipeline import load_model  # noqa: E402
from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo  # noqa: E402
from smcgen.scenario.run import run_scenario  # noqa: E402

MODELS = ROOT / "models"
NEW_MODELS = ("cstr_unstable", "chemostat_nmp", "tanks_rd3")

#: Physical tolerance on the end error of the controlled output, absolute units:
#: cstr_unstable T: 0.1 K (a class-A Pt100 RTD at 350 K is +-0.15 K + 0.2 % of 77 °C = 0.3 K;
#: 0.1 K is what a calibrated one repeats, half the declared noise sigma 0.2 K);
#: chemostat_nmp X: 0.01 g/L (the declared biomass-probe sigma, 0.23 % of X_op = 4.30 g/L);
#: tanks_rd3 h3: 0.05 cm (half the declared level-sensor sigma 0.1 cm, 0.8 % of h3_op).
TOLERANCE = {"cstr_unstable": (0.1, "K"), "chemostat_nmp": (0.01, "g/L"),
             "tanks_rd3": (0.05, "cm")}
#: The output's state of each model: with measurement noise on it, a scenario's tolerance is
#: at least the sensor's standard deviation (a loop is not judged finer than its sensor).
OUTPUT_STATE = {"cstr_unstable": "T", "chemostat_nmp": "X", "tanks_rd3": "h3"}


def tolerance_of(model, name: str, scenario: str) -> float:
    """TOLERANCE, or the scenario's noise level on the output's state when that is larger."""
    tol = TOLERANCE[name][0]
    noise = ((model.scenarios[scenario].get("measurement") or {}).get("noise_std")) or 0.0
    if hasattr(noise, "get"):
        noise = noise.get(OUTPUT_STATE[name], 0.0)
    return max(tol, float(noise))
#: Units of the output, the input and time of every model the plots show.
UNITS = {"cstr_unstable": ("T", "K", "T_c", "K", "min"),
         "chemostat_nmp": ("X", "g/L", "D", "1/h", "h"),
         "tanks_rd3": ("h3", "cm", "q", "cm³/s", "s"),
         "ch4_vdv_nonisothermal": ("C_B", "mol/L", "F/V", "1/h", "h")}
SETTLED_FRACTION = 0.9
MC_SAMPLES = 200
#: ch. 4 criterion: |e| at the end of the 10 h run
CH4_END_ERROR = 1e-3


# -- helpers ------------------------------------------------------------------------------
def end_error(res) -> dict:
    """|e(T)|, max |e| and RMS of e over the last 10 % of the horizon (true output)."""
    e = np.asarray(res.y, float) - np.asarray(res.r, float)
    n = max(1, len(e) // 10)
    tail = e[-n:]
    finite = bool(np.all(np.isfinite(tail)))
    return {"abs_final": float(abs(e[-1])) if finite else math.inf,
            "max_tail": float(np.max(np.abs(tail))) if finite else math.inf,
            "rms_tail": float(np.sqrt(np.mean(tail ** 2))) if finite else math.inf}


def model_copy(out: Path, src: str, name: str, controller: str | None = None,
               scenarios: str | None = None, replace: tuple = ()) -> Path:
    """A copy of models/SRC.yaml as DIR/models/NAME.yaml: the ``controller:`` section replaced
    by ``controller`` (YAML text, without the key), the scenarios replaced by ``scenarios``
    (YAML text under ``scenarios:``) or extended with them, and ``replace`` pairs of text
    substitutions applied (a region bound, ...)."""
    text = (MODELS / f"{src}.yaml").read_text()
    head, rest = text.split("\ncontroller:", 1)
    ctrl, scen = rest.split("\nscenarios:", 1)
    if controller is not None:
        ctrl = "\n" + controller.strip("\n").rstrip() + "\n"
    if scenarios is not None and controller is not None:
        scen = "\n" + scenarios.rstrip() + "\n"
    elif scenarios is not None:
        scen = scen.rstrip() + "\n" + scenarios.rstrip() + "\n"
    text = head + "\ncontroller:" + ctrl + "\nscenarios:" + scen
    for old, new in replace:
        if old not in text:
            raise ValueError(f"{src}: {old!r} not in the model text")
        text = text.replace(old, new)
    path = out / "models" / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def run(model, name: str, build: Path) -> dict:
    """One scenario: its result, metrics, settings, end error and time; or its error."""
    t0 = time.perf_counter()
    try:
        res, met, st = run_scenario(model, name, build)
    except SmcgenError as exc:
        return {"scenario": name, "error": f"{type(exc).__name__}: {exc}",
                "seconds": time.perf_counter() - t0}
    from smcgen.scenario.run import process_of
    process = process_of(model)
    u = np.asarray(res.u, float)
    u_op = float(process.input_op)
    return {"scenario": name, "res": res, "met": met, "settings": st, "end": end_error(res),
            "u_abs_min": float(np.nanmin(u)) + u_op, "u_op": u_op,
            "x_op": dict(zip(process.names, (float(v) for v in process.operating_point))),
            "region": {k: tuple(float(b) for b in v) for k, v in process.region.items()},
            "seconds": time.perf_counter() - t0}


def _fmt(v, spec=".3g"):
    if v is None:
        return "—"
    if isinstance(v, float) and not math.isfinite(v):
        return "inf/nan"
    return format(v, spec) if isinstance(v, (int, float)) else str(v)


def table(rows: list, header: tuple) -> str:
    cells = [tuple(_fmt(c) for c in r) for r in rows]
    w = [max(len(str(h)), *(len(c[i]) for c in cells)) for i, h in enumerate(header)]
    lines = ["  ".join(f"{h:{w[i]}s}" for i, h in enumerate(header)),
             "  ".join("-" * x for x in w)]
    lines += ["  ".join(f"{c[i]:{w[i]}s}" for i in range(len(header))) for c in cells]
    return "\n".join(lines)


# -- 1. scenarios -------------------------------------------------------------------------
def scenarios_of(name: str, build: Path) -> list:
    """Every scenario of a new model with its verdict against ``TOLERANCE``."""
    m = load_model(MODELS / f"{name}.yaml")
    tol, unit = TOLERANCE[name]
    out = []
    for sc in m.scenarios:
        r = run(m, sc, build)
        tol = tolerance_of(m, name, sc)
        r["model"], r["tolerance"], r["unit"] = name, tol, unit
        st = (r.get("settings") or {}).get("scheme")
        r["scheme"] = st
        if "error" in r:
            r["pass"] = False
        else:
            lrt = r["met"]["left_region_time"]
            # the thesis's scheme run for comparison (growth_rate_error_seom): part 4
            r["comparison"] = st != m.controller["scheme"]
            r["pass"] = bool(r["end"]["rms_tail"] <= tol and lrt == 0)
        out.append(r)
    return out


def scenario_rows(runs: list) -> list:
    rows = []
    for r in runs:
        if "error" in r:
            rows.append((r["model"], r["scenario"], "—", "—", "—", "—", "—", "—", "—",
                         "ERROR " + r["error"][:60]))
            continue
        met, end = r["met"], r["end"]
        verdict = "PASS" if r["pass"] else "FAIL"
        if r.get("comparison"):
            verdict += " (comparison run, part 4)"
        rows.append((r["model"], r["scenario"], r["scheme"], f"{end['rms_tail']:.3g}",
                     f"{r['tolerance']:g} {r['unit']}", f"{end['rms_tail'] / r['tolerance']:.3g}",
                     f"{met['left_region_time']:g}", met["settling_time"],
                     f"{met['tv_u']:.3g}", verdict))
    return rows


# -- 2. Monte Carlo -----------------------------------------------------------------------
MC_VARIANTS = {   # label -> (spread, delay_spread, hold_operating_point)
    "box": (0.0, 0.1, None),
    "spread": (0.1, 0.1, None),
    "spread+hold": (0.1, 0.1, True),
}


def montecarlo_of(name: str, samples: int, build: Path, variants=("box", "spread",
                                                                   "spread+hold")) -> list:
    m = load_model(MODELS / f"{name}.yaml")
    out = []
    for label in variants:
        spread, dspread, hold = MC_VARIANTS[label]
        t0 = time.perf_counter()
        mc = run_montecarlo(m, "nominal", MonteCarloSpec(samples=samples, seed=0, spread=spread,
                                                         delay_spread=dspread,
                                                         hold_operating_point=hold), build)
        s = mc.summary
        # the draws whose uncertain parameters are all within ±10 % of their nominal value
        # (cstr_unstable's e_UA is designed for ±20 %)
        within = np.ones(samples, bool)
        for j, nm in enumerate(mc.names):
            if nm in m.uncertain:
                within &= np.abs(mc.draws[:, j] - m.uncertain[nm].nominal) <= 0.1 + 1e-12
        bad = np.nonzero(~mc.settled)[0]
        worst = []
        for k in bad[:5]:
            draw = {nm: float(mc.draws[k, j]) for j, nm in enumerate(mc.names)}
            worst.append((int(k), draw, float(mc.metrics["final_abs_error"][k]),
                          float(mc.metrics["left_region_time"][k]),
                          float(mc.metrics["saturated_time"][k]), bool(mc.diverged[k])))
        out.append({"model": name, "variant": label, "spread": spread, "delay_spread": dspread,
                    "hold": bool(hold), "delay_drawn": "delay" in mc.names,
                    "drawn": list(mc.names), "samples": samples, "settled": s["settled"],
                    "fraction": s["settled_fraction"], "ci": s["settled_fraction_ci95"],
                    "diverged": s["diverged"], "left_region": s["left_region"],
                    "worst_lrt": s["worst_left_region_time"],
                    "rank": s["iae_rank_correlation"], "unsettled": worst,
                    "within10": (int(np.count_nonzero(mc.settled & within)),
                                 int(np.count_nonzero(within))),
                    "pass": s["settled_fraction"] >= SETTLED_FRACTION,
                    "seconds": time.perf_counter() - t0, "result": mc})
    return out


def mc_rows(mcs: list) -> list:
    rows = []
    for r in mcs:
        drawn = "uncertain ranges" if r["spread"] == 0 else "all parameters ±10 %"
        delay = "±10 %" if r["delay_drawn"] else "none (delay-free model)"
        rows.append((r["model"], r["variant"], drawn + (", op. held" if r["hold"] else ""),
                     delay, f"{r['settled']}/{r['samples']}", f"{r['fraction']:.3f}",
                     f"[{r['ci'][0]:.3f}, {r['ci'][1]:.3f}]",
                     f"{r['within10'][0]}/{r['within10'][1]}", r["diverged"], r["left_region"],
                     "PASS" if r["pass"] else "FAIL", f"{r['seconds']:.1f}"))
    return rows


# -- 3. predictors on the unstable CSTR -------------------------------------------------------
def predictor_models(out: Path) -> Path:
    """cstr_unstable with every scenario twice: ``NAME__thesis`` and ``NAME__reanchored``."""
    import yaml
    m = yaml.safe_load((MODELS / "cstr_unstable.yaml").read_text())
    blocks = []
    for sc, body in m["scenarios"].items():
        for form in ("thesis", "reanchored"):
            b = dict(body)
            b["controller"] = {**(b.get("controller") or {}), "predictor": {"form": form}}
            b["title"] = f"{body.get('title', sc)} ({form} predictor)"
            blocks.append(yaml.safe_dump({f"{sc}__{form}": b}, default_flow_style=None,
                                         sort_keys=False))
    text = "".join("  " + line + "\n" for blk in blocks for line in blk.splitlines())
    return model_copy(out, "cstr_unstable", "cstr_unstable_predictors", scenarios=text)


def predictor_runs(out: Path, build: Path) -> list:
    m = load_model(predictor_models(out))
    base = [n for n in m.scenarios if "__" not in n]
    pairs = []
    for sc in base:
        pairs.append((sc, run(m, f"{sc}__thesis", build), run(m, f"{sc}__reanchored", build)))
    return pairs


def _peak(r, state):
    st = r["met"]["states"][state]
    return st["min"], st["max"]


def predictor_rows(pairs: list) -> list:
    rows = []
    tol = TOLERANCE["cstr_unstable"][0]
    for sc, th, re in pairs:
        row = [sc]
        for r in (th, re):
            if "error" in r:
                row += ["ERROR", "—", "—", "—", "—"]
                continue
            lo, hi = _peak(r, "T")
            row += [f"{r['end']['rms_tail']:.3g}", f"{r['met']['iae']:.3g}",
                    f"{lo:.1f}–{hi:.1f}", f"{r['met']['left_region_time']:g}",
                    f"{r['met']['tv_u']:.3g}"]
        ok = [("error" not in r and r["end"]["rms_tail"] <= tol
               and r["met"]["left_region_time"] == 0) for r in (th, re)]
        ratio = (th["met"]["iae"] / re["met"]["iae"]
                 if "error" not in th and "error" not in re and re["met"]["iae"] else math.nan)
        row += [f"{ratio:.3g}", "/".join("ok" if o else "fail" for o in ok)]
        rows.append(tuple(row))
    return rows


# -- 4. seom_smc against nmp_smc ------------------------------------------------------------
CH4_SCENARIO = """  fig46_10h:
    title: Fig 4.6 disturbances d1 = 0.5 mol/(L h) on C_B, d2 = 2 K/h on T, 10 h
    figure: "4.6"
    horizon: 10.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    disturbances:
      - {state: CB, value: 0.5}
      - {state: T, value: 2.0}
"""


def ch4_models(out: Path) -> dict:
    """label -> model path of the ch. 4 comparison: the thesis controller (seom_smc, f_max 10
    as in Fig 4.6); nmp_smc with the same (thesis) settings, by a scheme override; nmp_smc
    with only scheme and sample_time (refused: b_min auto does not exist, L_g h_e changes
    sign over the thesis's region); nmp_smc with T's region narrowed to [406, 410] K."""
    src = (MODELS / "ch4_vdv_nonisothermal.yaml").read_text()
    ctrl = src.split("\ncontroller:", 1)[1].split("\nscenarios:", 1)[0]
    seom = model_copy(out, "ch4_vdv_nonisothermal", "ch4_seom_10h",
                      controller=ctrl,
                      scenarios=CH4_SCENARIO + "    controller: {bounds: {f_max: 10.0}}\n")
    nmp = model_copy(out, "ch4_vdv_nonisothermal", "ch4_nmp_10h",
                     controller="  scheme: nmp_smc\n  sample_time: 1.0e-4",
                     scenarios=CH4_SCENARIO)
    nmp_r = model_copy(out, "ch4_vdv_nonisothermal", "ch4_nmp_10h_narrow",
                       controller="  scheme: nmp_smc\n  sample_time: 1.0e-4\n"
                                  "  bounds: {f_max: 10.0, b_min: 0.3}",
                       scenarios=CH4_SCENARIO,
                       replace=(("  T: [400.0, 412.0]", "  T: [406.0, 410.0]"),))
    nmp_t = model_copy(out, "ch4_vdv_nonisothermal", "ch4_nmp_10h_thesis",
                       controller=ctrl,
                       scenarios=CH4_SCENARIO
                       + "    controller: {scheme: nmp_smc, bounds: {f_max: 10.0}}\n")
    return {"seom_smc (thesis settings)": seom,
            "nmp_smc (thesis settings)": nmp_t,
            "nmp_smc (scheme + sample_time)": nmp,
            "nmp_smc (T region 406-410 K, thesis bounds)": nmp_r}


def nmp_runs(out: Path, build: Path) -> dict:
    chem = load_model(MODELS / "chemostat_nmp.yaml")
    res = {"chemostat_nmp": {"seom_smc": run(chem, "growth_rate_error_seom", build),
                             "nmp_smc": run(chem, "growth_rate_error", build)}}
    res["ch4_vdv_nonisothermal"] = {label: run(load_model(p), "fig46_10h", build)
                                    for label, p in ch4_models(out).items()}
    return res


def nmp_judgement(model: str, r: dict) -> dict:
    """|e| at the end, the singular time reached, the smallest absolute input (F >= 0)."""
    if "error" in r:
        return {"pass": False, "why": r["error"]}
    end = r["end"]["abs_final"]
    seom = r["settings"].get("seom") or {}
    t_star = seom.get("singular_time") if seom.get("lambda_s", 0) else None
    horizon = float(r["res"].t[-1])
    t_hold = seom.get("hold_time")
    # reached only if the blend is not held before it (seom.hold, status bit 8)
    singular = (t_star is not None and t_star <= horizon
                and (t_hold is None or t_hold >= t_star))
    tol = CH4_END_ERROR if model.startswith("ch4") else TOLERANCE[model][0]
    ok = (end < tol and not singular and r["u_abs_min"] >= 0
          and r["met"]["left_region_time"] == 0)
    return {"pass": bool(ok), "end": end, "tol": tol, "singular": t_star if singular else None,
            "u_abs_min": r["u_abs_min"]}


def nmp_rows(runs: dict) -> list:
    rows = []
    for model, by in runs.items():
        for label, r in by.items():
            j = nmp_judgement(model, r)
            if "error" in r:
                rows.append((model, label, "ERROR", "—", "—", "—", "—", "—", "FAIL: "
                             + r["error"].split(":", 1)[-1].strip()[:110]))
                continue
            met = r["met"]
            rows.append((model, label, f"{j['end']:.3g}", f"{j['tol']:g}",
                         _fmt(j["singular"]), f"{j['u_abs_min']:.4g}",
                         f"{met['left_region_time']:.3g}", met["status_flags"],
                         "PASS" if j["pass"] else "FAIL"))
    return rows


# -- plots --------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


OUTPUT_STATE = {"cstr_unstable": "T", "chemostat_nmp": "X", "tanks_rd3": "h3",
                "ch4_vdv_nonisothermal": "CB"}


def _trace(ax_y, ax_u, r, label, model, style="-", setpoint=False, color=None):
    """The output state and the input of a run, absolute units, into two axes."""
    if "error" in r:
        return
    res, met = r["res"], r["met"]
    state = OUTPUT_STATE[model]
    j = list(met["states"]).index(state)
    x = np.asarray(res.x, float).reshape(len(res.t), -1)[:, j]
    y_op = r["x_op"][state]                                # operating point, absolute
    ax_y.plot(res.t, x + y_op, style, label=label, lw=1, color=color)
    if state in r["region"]:                               # a diverging run off the axes
        lo, hi = r["region"][state]
        pad = 0.25 * (hi - lo)
        ax_y.set_ylim(lo - pad, hi + pad)
    if setpoint:
        ax_y.plot(res.t, np.asarray(res.r, float) + y_op, "k:", lw=0.8, label="setpoint")
    ax_u.plot(res.t, np.asarray(res.u, float) + r["u_op"], style, label=label, lw=0.8,
              color=color)


def plot_pairs(path: Path, title: str, model: str, panels: list) -> None:
    """``panels``: [(subtitle, [(label, run), ...]), ...] -> one column per panel, output
    above, input below, all runs of a panel in the same axes (the first solid, the
    baselines dashed)."""
    plt = _plt()
    yname, yunit, uname, uunit, tunit = UNITS[model]
    fig, axes = plt.subplots(2, len(panels), figsize=(max(7.0, 4.2 * len(panels)), 6),
                             squeeze=False,
                             sharex="col")
    for c, (sub, runs) in enumerate(panels):
        first = True
        for i, (label, r) in enumerate(runs):
            if "error" in r:
                axes[0, c].plot([], [], " ", label=f"{label}: not synthesized")
                continue
            _trace(axes[0, c], axes[1, c], r, label, model, "-" if i == 0 else "--",
                   setpoint=first, color=f"C{i}")
            first = False
        axes[0, c].set_title(sub, fontsize=9)
        axes[0, c].set_ylabel(f"{yname} [{yunit}]")
        axes[1, c].set_ylabel(f"{uname} [{uunit}]")
        axes[1, c].set_xlabel(f"t [{tunit}]")
        axes[0, c].legend(fontsize=7)
        for a in axes[:, c]:
            a.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_montecarlo(path: Path, mcs: list) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(mcs), figsize=(4.2 * len(mcs), 3.6), squeeze=False)
    for ax, r in zip(axes[0], mcs):
        mc = r["result"]
        yname, yunit, _, _, tunit = UNITS[r["model"]]
        y = mc.y[:, :, 0]
        ok = mc.settled
        if (~ok).any():
            ax.plot(mc.t, y[~ok].T, color="tab:red", lw=0.5, alpha=0.6)
        ax.plot(mc.t, y[ok].T, color="tab:blue", lw=0.3, alpha=0.25)
        ax.plot(mc.t, mc.y_nominal[:, 0], "k", lw=1.2, label="nominal plant")
        ax.plot(mc.t, mc.r[:, 0], "k:", lw=0.8, label="setpoint")
        ax.set_title(f"{r['model']} nominal, {r['variant']}: {r['settled']}/{r['samples']} "
                     "settled (red: not)", fontsize=8)
        ax.set_xlabel(f"t [{tunit}]")
        ax.set_ylabel(f"{yname} − {yname}_op [{yunit}]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- main ---------------------------------------------------------------------------------
def predictor_cost_rows(out: Path) -> list:
    """The compiled step of cstr_unstable with the thesis predictor (one RK4 step per
    sample, x~ from the x* history) and with the re-anchored one (θ/T_s = 10 RK4 steps from
    the measured state), timed side by side in this process through ctypes."""
    import statistics

    from smcgen.pipeline import compile as compile_model
    rows, base = [], None
    model = load_model(MODELS / "cstr_unstable.yaml")
    y = [model.state_space.operating_point[s] + 0.01 for s in model.measured]
    for form in ("thesis", "reanchored"):
        ctrl = compile_model(model, out / "cost" / form,
                             overrides={"predictor": {"form": form}})
        times = []
        for _ in range(5):
            ctrl.reset()
            t0 = time.perf_counter()
            for _ in range(2000):
                ctrl.step(y)
            times.append((time.perf_counter() - t0) / 2000 * 1e6)
        med = statistics.median(times)
        base = base or med
        rows.append((form, ctrl.manifest["int_constants"]["DELAY_STEPS"], f"{med:.2f}",
                     f"{med / base:.2f}"))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true",
                    help="40 Monte-Carlo samples instead of 200 and only the 'box' draws")
    ap.add_argument("--out", default="build/issue11", help="folder of the plots and copies")
    args = ap.parse_args()
    out = Path(args.out).resolve()
    build = out / "build"
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    samples = 40 if args.quick else MC_SAMPLES
    variants = ("box",) if args.quick else tuple(MC_VARIANTS)

    print("== 1. scenarios of the new models (shipped controller: scheme + sample_time) ==")
    print("end error = RMS of the true output's error over the last 10 % of the horizon")
    runs = [r for nm in NEW_MODELS for r in scenarios_of(nm, build)]
    print(table(scenario_rows(runs), ("model", "scenario", "scheme", "end error", "tolerance",
                                       "ratio", "left_region", "settling", "tv_u",
                                       "verdict")))
    for nm in NEW_MODELS:
        mine = [r for r in runs if r["model"] == nm and "error" not in r]
        plot_pairs(out / f"{nm}_scenarios.png", f"{nm}: every scenario (issue 11 acceptance 1)",
                   nm, [(r["scenario"], [(r["scheme"], r)]) for r in mine])

    print(f"\n== 2. Monte Carlo, scenario nominal, {samples} plants, seed 0 ==")
    mcs = [r for nm in NEW_MODELS for r in montecarlo_of(nm, samples, build, variants)]
    print(table(mc_rows(mcs), ("model", "draws", "parameters", "delay", "settled", "fraction",
                               "95 % CI", "settled, uncertain ±10 %", "diverged",
                               "left region", "≥ 0.9", "s")))
    for r in mcs:
        for k, draw, fe, lrt, sat, div in r["unsettled"]:
            d = ", ".join(f"{n}={v:.4g}" for n, v in draw.items())
            print(f"  {r['model']} {r['variant']} unsettled #{k}: {d}; |e(T)|={fe:.3g} "
                  f"left_region={lrt:.3g} saturated={sat:.3g} diverged={div}")
    plot_montecarlo(out / "montecarlo_box.png", [r for r in mcs if r["variant"] == "box"])

    print("\n== 3. cstr_unstable: thesis predictor (3.20) vs re-anchored ==")
    pairs = predictor_runs(out, build)
    print(table(predictor_rows(pairs),
                ("scenario", "thesis end [K]", "IAE [K min]", "T range [K]", "left_region",
                 "tv_u [K]", "reanch. end [K]", "IAE [K min]", "T range [K]", "left_region",
                 "tv_u [K]", "IAE thesis/reanch.", "thesis/reanch.")))
    plot_pairs(out / "cstr_unstable_predictors.png",
               "cstr_unstable: thesis predictor (3.20) vs re-anchored, every scenario",
               "cstr_unstable",
               [(sc, [("thesis", th), ("re-anchored", re)]) for sc, th, re in pairs])

    print("\n== 3b. cost of the predictor forms in C (ctypes step, median of 5 x 2000) ==")
    print(table(predictor_cost_rows(out), ("predictor", "samples in flight", "µs/step",
                                            "ratio to thesis")))

    print("\n== 4. seom_smc vs nmp_smc ==")
    nr = nmp_runs(out, build)
    print(table(nmp_rows(nr), ("model", "controller", "|e(T)|", "tolerance", "singular t*",
                               "min input (abs.)", "left_region", "status", "verdict")))
    plot_pairs(out / "chemostat_seom_vs_nmp.png",
               "chemostat_nmp, μ_max −10 %: seom_smc vs nmp_smc, X(0) = X_op − 0.3",
               "chemostat_nmp",
               [("nominal start", [("nmp_smc", nr["chemostat_nmp"]["nmp_smc"]),
                                   ("seom_smc", nr["chemostat_nmp"]["seom_smc"])])])
    plot_pairs(out / "ch4_fig4_6_seom_vs_nmp_10h.png",
               "ch. 4 Van de Vusse, Fig 4.6 disturbances, 10 h: seom_smc vs nmp_smc",
               "ch4_vdv_nonisothermal",
               [("Fig 4.6, 10 h", list(nr["ch4_vdv_nonisothermal"].items()))])
    print(f"\nplots and model copies in {out}; total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
