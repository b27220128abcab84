"""Monte Carlo: draws, cross-checks of single samples against independently built
scenarios, the thesis's robustness claims, the report and the CLI."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from importlib import resources
from types import MappingProxyType

import jsonschema
import numpy as np
import pytest
from conftest import MODELS
from scipy import stats

from smcgen.cli import main
from smcgen.errors import ModelError
from smcgen.pipeline import load_model
from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo, wilson_interval
from smcgen.scenario.run import run_scenario
from smcgen.sim.mc_report import write_montecarlo_report

SCHEMA = json.loads(resources.files("smcgen").joinpath("schemas/montecarlo.schema.json")
                    .read_text())


@pytest.fixture(scope="module")
def ch3():
    return load_model(MODELS / "ch3_cstr.yaml")


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return tmp_path_factory.mktemp("mc-build")


def _with_scenario(model, name, sc):
    return replace(model, scenarios=MappingProxyType({**model.scenarios, name: sc}))


def test_draws_are_uniform_over_the_ranges_and_reproducible(ch3, build):
    a = run_montecarlo(ch3, None, MonteCarloSpec(samples=300, seed=4), build)
    b = run_montecarlo(ch3, None, MonteCarloSpec(samples=300, seed=4), build)
    c = run_montecarlo(ch3, None, MonteCarloSpec(samples=300, seed=5), build)
    assert a.names == ("e_f",)               # e_g's range has no width: not drawn
    col = a.draws[:, 0]
    assert col.min() >= 0.1 and col.max() <= 0.3
    assert stats.kstest((col - 0.1) / 0.2, "uniform").pvalue > 1e-3
    # drawn on e_f's declared range, whatever the scenario's value (the summary says both)
    assert a.summary["drawn"]["e_f"]["box"] == pytest.approx([0.1, 0.3], abs=1e-15)
    assert np.array_equal(a.draws, b.draws)
    assert np.array_equal(a.metrics["iae"], b.metrics["iae"])
    assert not np.array_equal(a.draws, c.draws)
    jsonschema.validate(a.summary, SCHEMA)


def test_a_sample_equals_the_scenario_built_from_its_draw(ch3, build):
    """The runner's p/shift per sample vs run_scenario's plant from exact overrides."""
    spec = MonteCarloSpec(samples=3, seed=2, spread=0.2, delay_spread=0.1,
                          hold_operating_point=True)
    mc = run_montecarlo(ch3, "nominal", spec, build)
    assert set(mc.names) == {"Da", "phi", "B", "delta", "e_f", "delay"}
    for k in range(3):
        draw = dict(zip(mc.names, mc.draws[k]))
        sc = {**ch3.scenarios["nominal"], "hold_operating_point": True,
              "plant": {key: float(v) for key, v in draw.items()}}
        model = _with_scenario(ch3, "mc_check", sc)
        _, met, _ = run_scenario(model, "mc_check", build, controller="compiled")
        assert mc.metrics["iae"][k] == pytest.approx(met["iae"], rel=1e-6)
        assert mc.metrics["tv_u"][k] == pytest.approx(met["tv_u"], rel=1e-6)


def test_transfer_function_time_scaling_equals_the_rescaled_model(build):
    """G(s) -> K_s G(s_τ s): the polynomial scaling vs a FOPDT written with K, τ, θ."""
    model = load_model(MODELS / "ex2_1_fopdt.yaml")
    mc = run_montecarlo(model, "nominal", MonteCarloSpec(samples=2, seed=1), build)
    assert mc.spread == 0.25 and mc.delay_spread == 0.25     # the design's delta (2.31)
    for k in range(2):
        d = dict(zip(mc.names, mc.draws[k]))
        sc = {**model.scenarios["nominal"],
              "plant": {"transfer_function": {"K": 1.0 * d["K"], "tau": 4.0 * d["time_scale"],
                                              "theta": d["theta"]}}}
        _, met, _ = run_scenario(_with_scenario(model, "mc_check", sc), "mc_check", build)
        assert mc.metrics["iae"][k] == pytest.approx(met["iae"], rel=1e-9)


def test_chapter3_design_covers_its_uncertain_range(ch3, build):
    # f_max = 0.5 is chosen to cover e_f in [0.1, 0.3] (3.16): every draw settles, no flag
    mc = run_montecarlo(ch3, "nominal", MonteCarloSpec(samples=40, seed=0), build)
    assert mc.settled.all() and not mc.diverged.any()
    assert np.nanmax(mc.metrics["final_abs_error"]) < 1e-6
    assert mc.summary["settled_fraction"] == 1.0
    assert not (mc.flags & 5).any()


def test_without_predictor_no_draw_settles(ch3, build):
    # docs/method.md Conventions: the chapter 3 loop fails without the predictor
    mc = run_montecarlo(ch3, "without_predictor", MonteCarloSpec(samples=8, seed=0), build)
    assert not mc.settled.any()


def test_physical_spread_with_held_operating_point_settles(ch3, build):
    # the held reading of a ±25 % change of Da, φ, B settles (docs/method.md, Fig 3.4)
    mc = run_montecarlo(ch3, "nominal", MonteCarloSpec(samples=20, seed=3, spread=0.25,
                                                       hold_operating_point=True), build)
    assert mc.settled.all()


def test_matrix_draws_every_element(build):
    model = load_model(MODELS / "ex2_5_wood_berry.yaml")
    mc = run_montecarlo(model, "decoupled", MonteCarloSpec(samples=3, seed=0, spread=0.1),
                        build)
    assert len(mc.names) == 8 and mc.y.shape[2] == 2       # K and τ of the four elements
    nominal = run_scenario(model, "decoupled", build)[1]
    assert mc.summary["drawn"]["K11"]["centre"] == 12.8
    # the undrawn centre reproduces the scenario
    assert float(np.trapezoid(np.abs(mc.y_nominal - mc.r).sum(axis=1), mc.t)) == \
        pytest.approx(nominal["iae"], rel=0.05)            # 400-point trapezoid of the IAE


def test_wilson_interval_closed_forms():
    z = 1.959964
    assert wilson_interval(0, 200) == pytest.approx((0.0, z * z / (200 + z * z)), abs=1e-12)
    lo, hi = wilson_interval(200, 200)
    assert hi == pytest.approx(1.0, abs=1e-12)
    assert lo == pytest.approx(200 / (200 + z * z), abs=1e-12)
    lo, hi = wilson_interval(50, 100)
    half = z * math.sqrt(0.25 / 100 + z * z / 40000) / (1 + z * z / 100)
    assert (lo, hi) == pytest.approx((0.5 - half, 0.5 + half), abs=1e-12)


def test_report_files(ch3, build, tmp_path):
    mc = run_montecarlo(ch3, None, MonteCarloSpec(samples=12, seed=0), build)
    files = write_montecarlo_report(mc, tmp_path)
    assert {f.name for f in files} == {"montecarlo.json", "montecarlo.md", "samples.csv",
                                       "montecarlo.png"}
    rows = list(csv.DictReader((tmp_path / "samples.csv").open()))
    assert len(rows) == 12
    assert [float(r["e_f"]) for r in rows] == pytest.approx(list(mc.draws[:, 0]), rel=1e-9)
    assert all(r["settled"] == "1" for r in rows)
    assert "12 of 12" in (tmp_path / "montecarlo.md").read_text()
    assert (tmp_path / "montecarlo.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.glob(".*"))        # no temporary file left behind


def test_cli_json(tmp_path, capsys):
    out = tmp_path / "mc"
    rc = main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "5", "--json",
               "--no-progress", "--out", str(out)])
    assert rc == 0
    obj = json.loads(capsys.readouterr().out)
    jsonschema.validate(obj, SCHEMA)
    assert obj["samples"] == 5 and (out / "samples.csv").is_file()


@pytest.mark.parametrize("args, message", [
    (["--samples", "0"], "outside 1"),
    (["--samples", "many"], "not a whole number"),
    (["--spread", "1.5"], "fraction in [0, 1)"),
    (["--delay-spread", "-0.1"], "fraction in [0, 1)"),
    (["--seed", "-1"], "below 0"),
])
def test_cli_rejects_bad_options(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), *args, "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("model, args, message", [
    ("ch3_cstr", ["--scenario", "nope"], "no scenario 'nope'"),
    ("ch4_vdv_nonisothermal", ["--scenario", "open_loop_seom"], "open loop"),
    ("ex2_4_vdv_isothermal", [], "nothing to draw"),
    ("process_only", [], "no scenarios"),
])
def test_cli_model_errors_exit_2_and_write_nothing(model, args, message, tmp_path, capsys):
    path = MODELS / f"{model}.yaml"
    if model == "process_only":        # the ch. 5 process without controller and scenarios
        text = (MODELS / "ch5_cstr.yaml").read_text()
        path = tmp_path / "process_only.yaml"
        path.write_text(text[:text.index("\ncontroller:")] + "\n")
    rc = main(["montecarlo", str(path), *args, "--no-progress", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_spec_validation():
    with pytest.raises(ModelError, match="whole number"):
        MonteCarloSpec(samples=0)
    with pytest.raises(ModelError, match="fraction"):
        MonteCarloSpec(spread=float("nan"))
    with pytest.raises(ModelError, match="seed"):
        MonteCarloSpec(seed=-3)


@pytest.mark.slow
def test_ten_thousand_draws_of_the_chapter3_design(ch3, build):
    """The `smcgen montecarlo ... --samples 10000` on the ch. 3 design."""
    mc = run_montecarlo(ch3, "nominal", MonteCarloSpec(samples=10_000, seed=0), build)
    assert mc.settled.all()
    lo, _ = mc.summary["settled_fraction_ci95"]
    assert lo > 0.999


def test_an_interrupted_run_writes_no_report(ch3, build, tmp_path):
    def stop(k):
        if k == 3:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        mc = run_montecarlo(ch3, None, MonteCarloSpec(samples=10), build, progress=stop)
        write_montecarlo_report(mc, tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_baselines_run_on_the_same_draws(build):
    """--compare: each baseline's metrics on a draw equal run_scenario's baseline on the
    scenario written with that draw's plant."""
    model = load_model(MODELS / "ex2_1_fopdt.yaml")
    mc = run_montecarlo(model, "nominal", MonteCarloSpec(samples=2, seed=3, compare=True),
                        build)
    assert list(mc.baselines) == ["camacho_2000"]
    jsonschema.validate(mc.summary, SCHEMA)
    b = mc.baselines["camacho_2000"]
    for k in range(2):
        d = dict(zip(mc.names, mc.draws[k]))
        sc = {**model.scenarios["nominal"],
              "plant": {"transfer_function": {"K": d["K"], "tau": 4.0 * d["time_scale"],
                                              "theta": d["theta"]}}}
        _, _, st = run_scenario(_with_scenario(model, "mc_check", sc), "mc_check", build)
        assert b["metrics"]["iae"][k] == pytest.approx(st["baselines"]["camacho_2000"][1]["iae"],
                                                        rel=1e-9)
    frac = mc.summary["baselines"]["camacho_2000"]["controller_lower_iae_fraction"]
    assert frac == np.mean(mc.metrics["iae"] < b["metrics"]["iae"])


def test_compare_without_a_compare_list_is_an_error(tmp_path, capsys):
    rc = main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "2", "--compare",
               "--no-progress", "--out", str(tmp_path / "x")])
    assert rc == 2 and "no 'compare:' list" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_transfer_function_without_delta_spreads_by_the_default_delta(tmp_path):
    """docs/model-format.md §9: a transfer function's default spreads are the controller's Δ;
    with ``delta`` left to its default (0.25) the draws equal those with ``delta: 0.25``
    written out (regression: the default was read as 0 and the run refused)."""
    text = (MODELS / "ex2_1_fopdt.yaml").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith("  delta: 0.25"))
    path = tmp_path / "ex2_1_fopdt.yaml"
    path.write_text(text.replace(line + "\n", ""))
    implicit = run_montecarlo(load_model(path), "nominal", MonteCarloSpec(samples=4, seed=5),
                              tmp_path / "a")
    explicit = run_montecarlo(load_model(MODELS / "ex2_1_fopdt.yaml"), "nominal",
                              MonteCarloSpec(samples=4, seed=5), tmp_path / "b")
    assert implicit.spread == explicit.spread == 0.25
    assert np.array_equal(implicit.draws, explicit.draws)
