"""Thesis chapter 2 claims on metrics, against the Camacho & Smith (2000) baseline, and the
BLT tuning of Luyben (1986) for Wood-Berry.

Figures in brackets are an independent prototype's (issue #5); ours differ in value (the
horizon and discretisation of that prototype are not known) but not in ordering.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import load_model
from smcgen.scenario import run_scenario
from smcgen.synthesis.baselines.camacho import two_point_fopdt
from smcgen.synthesis.baselines.pi import blt_tuning, ultimate_gain_fopdt


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch2")
    res = {}
    for name in ("ex2_1_fopdt", "ex2_2_sopdt", "ex2_3_high_order"):
        model = load_model(MODELS / f"{name}.yaml")
        for sc in model.scenarios:
            res[(name, sc)] = run_scenario(model, sc, out)
    return res


@pytest.mark.parametrize("case", [("ex2_1_fopdt", "nominal"), ("ex2_1_fopdt", "mismatch"),
                                  ("ex2_2_sopdt", "nominal"), ("ex2_2_sopdt", "mismatch"),
                                  ("ex2_3_high_order", "nominal"),
                                  ("ex2_3_high_order", "mismatch")])
def test_proposed_smc_beats_camacho_on_iae_and_smoothness(runs, case):
    # [2.1: 7.2 vs 10.3 nominal, 17.3 vs 25.4 mismatch; 2.3: 3.7 vs 6.0]
    _, met, settings = runs[case]
    _, cam = settings["baselines"]["camacho_2000"]
    assert met["iae"] < cam["iae"]
    assert met["tv_u"] < cam["tv_u"]


def test_example_2_3_iae_close_to_the_prototype(runs):
    _, met, settings = runs[("ex2_3_high_order", "nominal")]
    assert met["iae"] == pytest.approx(3.7, rel=0.1)


def test_example_2_2_optimal_surface_is_smoother_not_faster(runs):
    # the thesis's "better performance" of the optimal surface holds for smoothness only
    _, opt, _ = runs[("ex2_2_sopdt", "nominal")]
    _, arb, _ = runs[("ex2_2_sopdt", "arbitrary_c")]
    assert opt["tv_u"] < arb["tv_u"]
    assert opt["overshoot"] <= arb["overshoot"]
    assert arb["iae"] < 0.8 * opt["iae"]         # ~30 % lower IAE with the arbitrary c


def test_blt_reproduces_luyben_for_wood_berry():
    model = load_model(MODELS / "ex2_5_wood_berry.yaml")
    rows = [[(e.params["K"], e.params["tau"], e.params["theta"]) for e in row]
            for row in model.transfer]
    tun = blt_tuning(rows)
    assert abs(tun.Kc[0]) == pytest.approx(0.375, rel=0.03)
    assert abs(tun.Kc[1]) == pytest.approx(0.075, rel=0.03)
    assert tun.tau_i[0] == pytest.approx(8.29, rel=0.03)
    assert tun.tau_i[1] == pytest.approx(23.6, rel=0.03)
    assert tun.F == pytest.approx(2.55, rel=0.03)
    assert tun.max_lcm_db == pytest.approx(4.0, abs=1e-6)      # 2n dB, n = 2


def test_ultimate_gain_is_where_the_phase_is_minus_pi():
    K, tau, theta = 12.8, 16.7, 1.0
    ku, pu = ultimate_gain_fopdt(K, tau, theta)
    w = 2 * math.pi / pu
    assert theta * w + math.atan(tau * w) == pytest.approx(math.pi, rel=1e-12)
    assert ku * K / math.sqrt(1 + (tau * w) ** 2) == pytest.approx(1.0, rel=1e-12)


def test_two_point_fit_of_a_fopdt_is_exact():
    t = np.linspace(0, 60, 60001)
    y = np.where(t >= 3, 2.0 * (1 - np.exp(-(t - 3) / 5.0)), 0.0)
    K, tau, theta = two_point_fopdt(t, y)
    assert (K, tau, theta) == pytest.approx((2.0, 5.0, 3.0), rel=1e-3)


@pytest.fixture(scope="module")
def wood_berry(tmp_path_factory):
    model = load_model(MODELS / "ex2_5_wood_berry.yaml")
    out = tmp_path_factory.mktemp("wb")
    return {sc: run_scenario(model, sc, out) for sc in model.scenarios}


def test_wood_berry_decoupled_beats_undecoupled_and_blt_pi(wood_berry):
    # total IAE [8.6 vs 90 vs 21]
    _, dec, settings = wood_berry["decoupled"]
    _, undec, _ = wood_berry["undecoupled"]
    _, blt = settings["baselines"]["pi_blt"]
    assert dec["iae"] < blt["iae"] < undec["iae"] or dec["iae"] < undec["iae"] < blt["iae"]
    assert dec["iae"] == pytest.approx(8.6, rel=0.1)
    assert blt["iae"] == pytest.approx(21, rel=0.15)
    assert abs(undec["final_error"]) > 0.1               # the undecoupled loop's offset
    assert abs(dec["final_error"]) < 0.01                # inverted decouplers: offset-free


def test_wood_berry_variation_stays_stable(wood_berry):
    res, met, _ = wood_berry["variation_decoupled"]
    tail = res.y[res.t > 80]
    assert abs(met["final_error"]) < 0.1 and np.ptp(tail, axis=0).max() < 0.05


def test_decentralized_compiled_equals_reference(tmp_path):
    from smcgen.pipeline import generate, synthesize
    from smcgen.runtime import build, load
    from smcgen.runtime.reference import make_reference
    law = synthesize(load_model(MODELS / "ex2_5_wood_berry.yaml"))
    c, ref = load(build(generate(law), tmp_path)), make_reference(law)
    c.set_setpoint([0.5, -0.2])
    ref.set_setpoint([0.5, -0.2])
    rng = np.random.default_rng(3)
    for _ in range(1000):
        y = 0.2 * rng.standard_normal(2)
        u1, u2 = c.step(y), ref.step(y)
        assert np.allclose(u1, u2, rtol=1e-12, atol=1e-12)
        assert c.status == ref.status


def test_sequential_pi_goes_unstable_under_the_variation_where_smc_does_not(wood_berry):
    res, met, settings = wood_berry["variation_decoupled"]
    seq, seq_met = settings["baselines"]["pi_sequential"]
    early = np.ptp(seq.y[(seq.t > 40) & (seq.t < 60)], axis=0).max()
    late = np.ptp(seq.y[seq.t > 80], axis=0).max()
    assert late > 1.5 * early                     # a growing oscillation
    assert seq_met["iae"] > 5 * met["iae"]
    assert np.ptp(res.y[res.t > 80], axis=0).max() < 0.05
    _, nominal_seq = wood_berry["decoupled"][2]["baselines"]["pi_sequential"]
    assert nominal_seq["iae"] < 20               # it is stable on the nominal plant


@pytest.mark.parametrize("scenario", ["nominal", "plus50", "minus50"])
def test_example_2_4_nonlinear_reactor(scenario, tmp_path):
    """sopdt_smc on the equivalent SOPDT of the identified NMP model regulates the nonlinear
    isothermal Van de Vusse reactor, nominal and with ±50 % parameters and delay; the
    Camacho et al. (2003) controller chatters (nominal, +50 %) or fails (−50 %)."""
    model = load_model(MODELS / "ex2_4_vdv_isothermal.yaml")
    res, met, settings = run_scenario(model, scenario, tmp_path)
    _, cam = settings["baselines"]["camacho_2003"]
    assert abs(met["final_error"]) < 1e-3 and met["saturated_time"] == 0.0
    assert met["iae"] < cam["iae"]
    if scenario == "minus50":
        assert abs(cam["final_error"]) > 0.05                     # fails to regulate
    else:
        assert cam["tv_u"] > 100 * met["tv_u"]                    # chatters


@pytest.mark.parametrize("case", [("ex2_2_sopdt", "nominal"), ("ex2_2_sopdt", "mismatch"),
                                  ("ex2_3_high_order", "nominal"),
                                  ("ex2_3_high_order", "mismatch")])
def test_proposed_smc_is_smoother_than_roh_oh(runs, case):
    _, met, settings = runs[case]
    _, roh = settings["baselines"]["roh_oh_1999"]
    assert met["tv_u"] < 0.01 * roh["tv_u"]          # the discontinuous law chatters


def test_forward_decoupler_leaves_the_17_percent_offset(wood_berry):
    # K D = diag(6.37, 9.65) instead of the 12.8, 19.4 the loops were designed on; with
    # c1 = 0 (no integral action) y1 keeps a 17 % offset (docs/method.md)
    _, fwd, settings = wood_berry["forward_decoupler"]
    assert settings["decoupler"] == "forward"
    assert fwd["per_loop"][0]["final_error"] == pytest.approx(-0.17, abs=0.02)


def test_decentralized_smc_beats_camacho_rojas(wood_berry):
    _, dec, settings = wood_berry["decoupled"]
    _, cr = settings["baselines"]["camacho_rojas_2000"]
    assert dec["iae"] < cr["iae"]
