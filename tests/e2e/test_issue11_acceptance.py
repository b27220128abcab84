"""Issue 11 acceptance (benchmarks/bench_issue11_acceptance.py has the tables and plots).

``pytest -m slow tests/e2e/test_issue11_acceptance.py`` reproduces every criterion:

1. every scenario of the three new models reaches its setpoint (RMS of the true output's
   error over the last 10 % of the horizon within the physical tolerance ``TOLERANCE`` of
   the benchmark: 0.1 K, 0.01 g/L, 0.05 cm, or the output sensor's σ in a scenario that
   adds noise on it: 0.2 K for the CSTR) with left_region_time 0, with the shipped
   controller (only ``scheme`` and ``sample_time``);
2. Monte Carlo of ``nominal`` over 200 plants settles >= 90 %: the uncertain parameters over
   their design ranges with the delay ±10 % (``box``), and every physical parameter ±10 %
   (``spread``; ``spread+hold`` with the operating point held). The chemostat and the tank
   chain have no input delay: nothing to vary there;
3. the re-anchored predictor against the thesis's on cstr_unstable;
4. nmp_smc against seom_smc on the chemostat and on ch. 4 under the Fig 4.6 disturbances
   for 10 h (|e| < 1e-3 at the end, no singular time, F >= 0).

Criteria that fail today are marked ``xfail(strict=True)`` with the numbers measured when
they were written: a fix makes them XPASS, which fails the run until the mark is removed.
The non-slow tests are one cheap smoke run per new model.
"""
from __future__ import annotations

import sys

import pytest
from conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_issue11_acceptance as bench  # noqa: E402

from smcgen.pipeline import load_model  # noqa: E402

SCENARIOS = [(m, s) for m in bench.NEW_MODELS
             for s in load_model(bench.MODELS / f"{m}.yaml").scenarios
             if s != "growth_rate_error_seom"]      # the comparison run: part 4

#: (model, scenario) -> reason, for the criteria that fail (numbers of 2026-12-15).
SCENARIO_FAILS: dict = {}     # the noise scenarios are judged against the sensor's σ
#: (model, variant) -> reason; the settled counts are of the per-draw seeds (decision 87),
#: the finer counts inside each reason of the earlier single-stream draws (same causes)
MONTECARLO_FAILS = {
    ("cstr_unstable", "spread"):
        "36/200: ±10 % on Tf (±35 K) and E/R (k x/÷ 12) move the equilibrium; only 109 draws "
        "can hold T_op with T_c in [270, 330] K",
    ("cstr_unstable", "spread+hold"):
        "130/200: held, ±10 % on E/R gives unstable poles >= 10 1/min in 75 draws "
        "(p·θ >= 1 with θ = 0.1 min), none settles",
    ("chemostat_nmp", "spread"):
        "112/200: X_op = 4.304 g/L is a steady state with D in [0.05, 0.15] 1/h in only 119 "
        "draws (107 of them settle)",
    ("chemostat_nmp", "spread+hold"):
        "162/200: 16 draws reverse the static gain dX/dD (none settles), 20 with a small "
        "positive gain settle too slowly for the 40 h horizon (179/200 in 80 h)",
}


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return tmp_path_factory.mktemp("issue11")


def _marks(key, table):
    return [pytest.mark.xfail(strict=True, reason=table[key])] if key in table else []


# -- 1. scenarios ----------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("model,scenario", [pytest.param(m, s, marks=_marks((m, s),
                                                                           SCENARIO_FAILS))
                                             for m, s in SCENARIOS])
def test_scenario_reaches_setpoint(model, scenario, build):
    m = load_model(bench.MODELS / f"{model}.yaml")
    r = bench.run(m, scenario, build)
    assert "error" not in r, r.get("error")
    unit = bench.TOLERANCE[model][1]
    tol = bench.tolerance_of(m, model, scenario)   # the sensor's σ with noise on the output
    assert r["met"]["left_region_time"] == 0, r["met"]["verdict"]
    assert r["end"]["rms_tail"] <= tol, (f"end error {r['end']['rms_tail']:.3g} {unit} > "
                                         f"{tol:g} {unit}")


# -- 2. Monte Carlo --------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("model,variant", [pytest.param(m, v, marks=_marks((m, v),
                                                                          MONTECARLO_FAILS))
                                           for m in bench.NEW_MODELS for v in bench.MC_VARIANTS])
def test_montecarlo_settles_90_percent(model, variant, build):
    (r,) = bench.montecarlo_of(model, bench.MC_SAMPLES, build, (variant,))
    assert r["delay_drawn"] == (model == "cstr_unstable")   # the others have no delay
    assert r["fraction"] >= bench.SETTLED_FRACTION, (
        f"{r['settled']}/{r['samples']} settled, {r['diverged']} diverged, "
        f"{r['left_region']} left the region")


# -- 3. predictors -----------------------------------------------------------------------------
@pytest.mark.slow
def test_reanchored_predictor_beats_the_thesis_predictor_on_the_unstable_cstr(tmp_path, build):
    pairs = bench.predictor_runs(tmp_path, build)
    tol = bench.TOLERANCE["cstr_unstable"][0]
    for sc, thesis, reanchored in pairs:
        assert reanchored["met"]["iae"] < thesis["met"]["iae"], sc
        if sc != "measurement_noise":    # criterion 1 has that one
            assert reanchored["end"]["rms_tail"] <= tol, sc
            assert reanchored["met"]["left_region_time"] == 0, sc
    # the thesis predictor integrates the unstable model open loop: the setpoint step runs
    # away after ~7 min (T up to 463 K)
    thesis_step = dict((sc, th) for sc, th, _ in pairs)["setpoint_step"]
    assert thesis_step["met"]["left_region_time"] > 0


# -- 4. seom_smc vs nmp_smc ------------------------------------------------------------------
@pytest.fixture(scope="module")
def nmp_runs(tmp_path_factory, build):
    return bench.nmp_runs(tmp_path_factory.mktemp("issue11_models"), build)


@pytest.mark.slow
def test_chemostat_nmp_smc_settles_where_seom_smc_does_not(nmp_runs):
    runs = nmp_runs["chemostat_nmp"]
    assert bench.nmp_judgement("chemostat_nmp", runs["nmp_smc"])["pass"]
    seom = bench.nmp_judgement("chemostat_nmp", runs["seom_smc"])
    # under μ_max −10 %: the held blend (1.99 h, before t* = 2.31 h) avoids the singular
    # time but keeps the offset the model error puts on Ψ; nmp_smc's outer loop removes it
    assert not seom["pass"] and seom["singular"] is None and seom["end"] > 0.05


@pytest.mark.slow
def test_ch4_fig46_nmp_smc_10h(nmp_runs):
    """The thesis's ch. 4 settings with the scheme switched to nmp_smc: |e(10 h)| < 1e-3,
    no singular time, F >= 0 (the issue's acceptance)."""
    r = nmp_runs["ch4_vdv_nonisothermal"]["nmp_smc (thesis settings)"]
    j = bench.nmp_judgement("ch4_vdv_nonisothermal", r)
    assert j["pass"], j


@pytest.mark.slow
def test_ch4_fig46_seom_smc_holds_its_blend_and_keeps_an_offset_in_10h(nmp_runs):
    r = nmp_runs["ch4_vdv_nonisothermal"]["seom_smc (thesis settings)"]
    j = bench.nmp_judgement("ch4_vdv_nonisothermal", r)
    assert not j["pass"] and j["singular"] is None and j["end"] > 1e-3
    assert r["met"]["status_flags"] & 8                    # the blend was held


# -- smoke (not slow): one scenario per new model, < 10 s each --------------------------------
@pytest.mark.parametrize("model", bench.NEW_MODELS)
def test_smoke_nominal_settles(model, build):
    r = bench.run(load_model(bench.MODELS / f"{model}.yaml"), "nominal", build)
    assert "error" not in r, r.get("error")
    assert r["met"]["settled"], r["met"]["verdict"]
    assert r["end"]["rms_tail"] <= bench.TOLERANCE[model][0]
