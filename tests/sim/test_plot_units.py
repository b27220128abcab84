"""Units and legends of the report plots (smcgen/sim/plots.py, report.py, mc_report.py,
units.py) and the derivation report's unit column.

- the δ̂ and k̂ axes of ``smcgen simulate`` carry the model's declared units: δ in output
  units × (1/time unit)^{ρ−1}, k̂ in 1/time unit; "output unit" only when none is declared;
- a compare plot names our controller by its scheme and does not draw a baseline's own
  gain (PIDSMC's K_p) on the k̂ axis;
- the Monte-Carlo figure's axes carry the declared output unit;
- the derivation report's settings table has a unit column.

Synthetic runs (no C build) except the Monte-Carlo and report checks on a shipped model.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MODELS

import smcgen
from smcgen.scenario.derivation import derivation_report
from smcgen.sim import report
from smcgen.sim.closed_loop import SimResult
from smcgen.sim.mc_report import montecarlo_figure
from smcgen.sim.metrics import metrics
from smcgen.sim.plots import scenario_figure
from smcgen.sim.units import delta_unit, gain_unit, per_time, setting_units


def _result(k_hat: float = 0.0, seed: int = 0) -> SimResult:
    t = np.linspace(0.0, 5.0, 51)
    y = 0.5 * (1 - np.exp(-t)) + 0.01 * seed
    n = len(t)
    return SimResult(t=t, x=np.column_stack([y, -y]), y=y, u=np.tanh(0.5 - y),
                     r=np.full(n, 0.5), status=np.zeros(n, np.int32), delta=0.5 - y,
                     k_hat=np.full(n, k_hat), sample_time=t[1] - t[0], u_limits=(-1.0, 1.0))


def _settings(scheme="adaptive_smc", c=(1.0,), baselines=None) -> dict:
    return {"scheme": scheme, "sliding": {"c": list(c)}, "baselines": baselines or {}}


def _figures(monkeypatch, results, scenarios, units, output="S", time_unit="h"):
    """The figures :func:`report.figure_pngs` draws, as Figure objects: the arguments it
    passes to ``scenario_png`` are given to :func:`scenario_figure` instead."""
    seen = []

    def spy(runs, **kw):
        seen.append(scenario_figure(runs, **kw))
        return b""
    monkeypatch.setattr(report, "scenario_png", spy)
    report.figure_pngs(results, scenarios, title="chemostat", time_unit=time_unit,
                       output=output, input_name="D", input_op=0.3, states=["X", "S"],
                       units=units)
    return seen


def _labels(fig) -> list:
    """The y labels, one line each (a long unit is put on a second line)."""
    return [ax.get_ylabel().replace("\n", " ") for ax in fig.axes]


def _legend(ax) -> list:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


def test_delta_and_gain_axes_carry_the_declared_units(monkeypatch):
    res = _result(k_hat=0.9)
    results = {"nominal": (res, metrics(res), _settings())}
    (fig,) = _figures(monkeypatch, results, {"nominal": {"title": "start above"}},
                      {"X": "g/L", "S": "g/L", "D": "1/h"})
    labels = _labels(fig)
    assert labels[0] == "S − S_op [g/L]" and labels[1] == "D [1/h]"
    assert labels[2] == "sliding variable δ̂ [g/L]"         # ρ = 1: the output's unit
    assert labels[3] == "adaptive gain k̂ [1/h]"
    assert fig.axes[-1].get_xlabel() == "time [h]"


def test_delta_of_relative_degree_three_is_per_time_squared(monkeypatch):
    res = _result(k_hat=0.04)
    results = {"nominal": (res, metrics(res), _settings(c=(0.002, 0.08, 1.0)))}
    (fig,) = _figures(monkeypatch, results, {"nominal": {}}, {"h3": "cm", "q": "cm^3/s"},
                      output="h3", time_unit="s")
    assert _labels(fig)[2] == "sliding variable δ̂ [cm/s²]"
    assert _labels(fig)[3] == "adaptive gain k̂ [1/s]"


def test_without_declared_units_the_axes_say_output_unit(monkeypatch):
    res = _result(k_hat=1.0)
    results = {"nominal": (res, metrics(res), _settings(c=(100.0, 1.0)))}
    (fig,) = _figures(monkeypatch, results, {"nominal": {}}, None, output="y",
                      time_unit="min")
    assert _labels(fig)[2] == "sliding variable δ̂ [(output unit)/min]"
    assert _labels(fig)[3] == "adaptive gain k̂ [1/min]"


def test_compare_plot_names_the_scheme_and_keeps_pidsmc_gain_off_the_k_hat_axis(monkeypatch):
    ours, base = _result(k_hat=0.9), _result(k_hat=6.0, seed=1)
    bname = "pidsmc (γ1 = γ2 = 0.01)"
    title = "setpoint -0.2 g/L at t = 2 h, against the PIDSMC of Li, Wang & Gao 2001"
    results = {"compare_pidsmc": (ours, metrics(ours), _settings(
        baselines={bname: (base, metrics(base))}))}
    (fig,) = _figures(monkeypatch, results, {"compare_pidsmc": {"title": title}},
                      {"S": "g/L", "D": "1/h"})
    legend = _legend(fig.axes[0])
    assert "adaptive_smc (smcgen)" in legend and bname in legend
    assert not any(title in entry for entry in legend)
    # the δ̂ panel has both (PIDSMC's s is the same kind of surface); k̂ only ours
    assert len(fig.axes[2].lines) == 2
    k_axis = fig.axes[3]
    assert k_axis.get_ylabel() == "adaptive gain k̂ [1/h]"
    assert [ln.get_label() for ln in k_axis.lines] == ["adaptive_smc (smcgen)"]
    assert np.allclose(k_axis.lines[0].get_ydata(), 0.9)


def test_a_baseline_gain_alone_opens_no_k_hat_panel(monkeypatch):
    # smc_nfc reports no k̂; PIDSMC's K_p must not make a k̂ panel of its own
    ours, base = _result(k_hat=0.0), _result(k_hat=6.0, seed=1)
    results = {"fig": (ours, metrics(ours), _settings("smc_nfc", (100.0, 1.0), baselines={
        "pidsmc (γ1 = γ2 = 0.1)": (base, metrics(base))}))}
    (fig,) = _figures(monkeypatch, results, {"fig": {"figure": "5.6"}}, {}, output="y",
                      time_unit="dimensionless time")
    assert len(fig.axes) == 3
    assert not any("k̂" in label for label in _labels(fig))
    assert "smc_nfc (smcgen)" in _legend(fig.axes[0])


def test_several_scenarios_of_a_compare_figure_keep_their_titles_after_the_scheme(monkeypatch):
    a, b, base = _result(0.9), _result(0.8, seed=2), _result(6.0, seed=1)
    results = {"a": (a, metrics(a), _settings(baselines={"camacho_2000": (base, metrics(base))})),
               "b": (b, metrics(b), _settings())}
    (fig,) = _figures(monkeypatch, results,
                      {"a": {"figure": "5.7", "title": "first"},
                       "b": {"figure": "5.7", "title": "second"}}, {"S": "g/L"})
    legend = _legend(fig.axes[0])
    assert {"adaptive_smc: first", "adaptive_smc: second", "camacho_2000"} <= set(legend)


def test_unit_texts():
    assert per_time("K", "min", 2) == "K/min²"
    assert per_time("(g/L)/h", "h") == "(g/L)/h²"
    assert per_time("g/L", "dimensionless time") == "(g/L)/(dimensionless time)"
    assert delta_unit(_settings("nmp_smc"), "g/L", "h") == "g/L"
    assert delta_unit({"scheme": "sopdt_smc"}, "K", "min") == "c₂ × K/min"
    assert delta_unit({"scheme": "open_loop"}, "K", "min") is None
    assert gain_unit(_settings("smc_nfc", (100.0, 1.0)), "min") is None
    u = setting_units(_settings(c=(0.002, 0.08, 1.0)), time_unit="s", output_unit="cm",
                      input_unit="cm^3/s")
    assert u["sliding.c"] == "1/s², 1/s, 1"
    assert u["beta"] == u["gain.dead_zone"] == "cm/s²"
    assert u["bounds.f_max"] == "cm/s³"
    assert u["bounds.b_min"] == "dimensionless"
    assert u["gain.k0"] == u["gain.leakage"] == u["gain.kappa"] == "1/s"
    assert u["integral.c0"] == "1/s³" and u["sample_time"] == "s"
    assert u["input_limits"] == "cm^3/s"
    # a linear scheme's surface weights have no unit smcgen can state
    assert "beta" not in setting_units({"scheme": "fopdt_smc"}, time_unit="min")


def _mc(output_unit):
    t = np.linspace(0.0, 10.0, 40)
    y = np.stack([np.exp(-t) * (1 + 0.1 * k) for k in range(6)])[:, :, None]
    iae = np.linspace(1.0, 2.0, 6)
    return SimpleNamespace(
        t=t, y=y, y_nominal=y[0], r=np.zeros((len(t), 1)), metrics={"iae": iae},
        baselines={}, summary={"iae_rank_correlation": {"e_mu": 0.5}}, names=("e_mu",),
        draws=np.linspace(-0.1, 0.1, 6)[:, None], settled=np.ones(6, bool),
        nominal_draw=np.zeros(1), time_unit="h", title="chemostat", scenario="nominal",
        figure=None, output="S", output_unit=output_unit)


def test_montecarlo_axes_carry_the_declared_output_unit():
    fig = montecarlo_figure(_mc("g/L"))
    env, hist, scatter = fig.axes
    assert env.get_ylabel() == "S − S_op [g/L]"
    assert hist.get_xlabel() == "IAE [(g/L) × h]"
    assert scatter.get_ylabel() == "IAE [(g/L) × h]"
    fig = montecarlo_figure(_mc(None))
    assert fig.axes[0].get_ylabel() == "S − S_op [output unit]"
    assert fig.axes[1].get_xlabel() == "IAE [(output unit) × h]"


def test_montecarlo_result_carries_the_models_output_unit(tmp_path):
    from smcgen.scenario import MonteCarloSpec, run_montecarlo
    model = smcgen.load_model(MODELS / "cstr_unstable.yaml")
    mc = run_montecarlo(model, "nominal", MonteCarloSpec(samples=2, seed=0), tmp_path)
    assert (mc.output, mc.output_unit) == ("T", "K")
    assert montecarlo_figure(mc).axes[0].get_ylabel() == "T − T_op [K]"


@pytest.mark.parametrize("fmt", ["md", "html"])
def test_derivation_settings_table_has_a_unit_column(fmt):
    text, _ = derivation_report(smcgen.load_model(MODELS / "cstr_unstable.yaml"), fmt,
                                "unused-build", scenarios=())
    if fmt == "md":
        assert "| quantity | JSON path | value | unit |" in text
        assert "| controller.settings.beta | 13.698553 | K |" in text
        assert "| controller.settings.gain.k0 | 8.5033294 | 1/min |" in text
        assert "| controller.settings.bounds.f_max | 85.974182 | K/min |" in text
        assert "| controller.settings.bounds.b_min | 0.8 | dimensionless |" in text
    else:
        assert "<th>unit</th>" in text
        assert '<tr data-key="controller.settings.sample_time">' in text
        row = text.split('<tr data-key="controller.settings.sample_time">')[1].split("</tr>")[0]
        assert row.endswith("<td>min</td>")


def test_observer_error_axis_has_the_states_common_unit(monkeypatch):
    from dataclasses import replace
    res = _result(k_hat=0.9)
    res = replace(res, x_hat=res.x * 0.9)
    results = {"nominal": (res, metrics(res), _settings())}
    (fig,) = _figures(monkeypatch, results, {"nominal": {}}, {"X": "g/L", "S": "g/L"})
    assert _labels(fig)[-1] == "observer error x − x̂ [g/L]"
    (fig,) = _figures(monkeypatch, results, {"nominal": {}}, {"X": "g/L"})
    assert _labels(fig)[-1] == "observer error x − x̂ [each state's unit]"
