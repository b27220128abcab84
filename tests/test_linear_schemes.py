"""Linear-model schemes (thesis §2.1): sliding coefficients through the pipeline, C equals the
Python reference, transfer-function plant against the method of steps, setpoint tracking."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS
from scipy.integrate import solve_ivp

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import make_reference
from smcgen.scenario import run_scenario
from smcgen.scenario.plant import plant_for_scenario
from smcgen.sim.closed_loop import run_closed_loop


def test_sliding_coefficients_and_equivalent_delay_from_the_pipeline():
    law = synthesize(load_model(MODELS / "ex2_2_sopdt.yaml"))
    c1, c2 = law.settings["sliding"]["c"]
    assert round(c1, 4) == 0.2449 and c2 == 2.0
    law = synthesize(load_model(MODELS / "ex2_3_high_order.yaml"))
    assert law.settings["sliding"]["c"] == pytest.approx([0.6, 1.2])
    assert law.settings["design_model"]["identified"] is True
    law = synthesize(load_model(MODELS / "ex2_4_vdv_isothermal.yaml"))
    assert round(law.settings["design_model"]["theta"], 4) == 1.2292     # θ + b2/b1
    assert law.settings["predictor"]["samples"] == 123                  # 1.23 min at 0.01


@pytest.mark.parametrize("name", ["ex2_1_fopdt", "ex2_2_sopdt", "ex2_3_high_order",
                                  "ex2_4_vdv_isothermal"])
def test_compiled_step_equals_reference(name, tmp_path):
    law = synthesize(load_model(MODELS / f"{name}.yaml"))
    c, ref = load(build(generate(law), tmp_path)), make_reference(law)
    y_op = law.constants["YOP"]
    c.set_setpoint(y_op + 0.3)
    ref.set_setpoint(y_op + 0.3)
    rng = np.random.default_rng(1)
    for k in range(1000):
        y = [y_op + 0.3 * math.sin(0.01 * k) + 0.01 * rng.standard_normal()]
        u1, u2 = c.step(y), ref.step(y)
        assert abs(u1 - u2) <= 1e-12 * max(abs(u1), abs(u2), 1.0)
        assert c.status == ref.status
    u_bad = c.step([math.nan])
    assert c.status & 1 and math.isfinite(u_bad)


def test_transfer_function_plant_against_method_of_steps():
    """SOPDT plant with delay (Ex 2.2 mismatch) vs solve_ivp of y'' = ... with u(t − θ)."""
    model = load_model(MODELS / "ex2_2_sopdt.yaml")
    sc = model.scenarios["mismatch"]
    plant = plant_for_scenario(model, sc, ["y"])
    ts, horizon, theta = 0.1, 30.0, 6.0
    rng = np.random.default_rng(0)
    u_seq = np.repeat(rng.uniform(-1, 1, 30), 10)            # a staircase input
    ours = run_closed_loop(plant, None, ts, horizon, u_sequence=u_seq, fastest_rate=0.3)
    # 11 y'' + 2 y' + y = u(t − 6), integrated piece by piece (no Padé approximation)
    z = np.zeros(2)
    ref = [0.0]
    for k in range(int(horizon / ts) - 1):
        j = k - int(round(theta / ts))
        u = u_seq[j] if j >= 0 else 0.0
        sol = solve_ivp(lambda _t, v, u=u: [v[1], (u - 2 * v[1] - v[0]) / 11.0],
                        (k * ts, (k + 1) * ts), z, method="Radau", rtol=1e-10, atol=1e-12)
        z = sol.y[:, -1]
        ref.append(z[0])
    assert np.abs(ours.y - np.array(ref)).max() < 1e-6


@pytest.mark.parametrize("name, scenario", [("ex2_1_fopdt", "nominal"),
                                            ("ex2_2_sopdt", "nominal"),
                                            ("ex2_2_sopdt", "mismatch")])
def test_setpoint_is_tracked(name, scenario, tmp_path):
    res, met, settings = run_scenario(load_model(MODELS / f"{name}.yaml"), scenario, tmp_path)
    assert res.r[-1] == 0.5
    assert abs(met["final_error"]) < 0.01
    lo, hi = settings["input_limits"]
    assert res.u.min() >= lo and res.u.max() <= hi


def test_arbitrary_c_override_replaces_the_optimal_surface(tmp_path):
    model = load_model(MODELS / "ex2_2_sopdt.yaml")
    _, _, s_opt = run_scenario(model, "nominal", tmp_path)
    _, met, s_arb = run_scenario(model, "arbitrary_c", tmp_path)
    assert s_arb["sliding"]["c"] == [0.5, 1.5]
    assert s_opt["sliding"]["c"][0] == pytest.approx(math.sqrt(0.06))


@pytest.mark.parametrize("name, scenario", [("ex2_1_fopdt", "mismatch"),
                                            ("ex2_2_sopdt", "arbitrary_c"),
                                            ("ex2_3_high_order", "nominal"),
                                            ("ex2_4_vdv_isothermal", "plus50")])
def test_compiled_runner_equals_the_python_loop(name, scenario, tmp_path):
    """The runner's linear-scheme path (output measurement, setpoint step, the transfer
    function's realization as runtime parameters) against the Python plant loop."""
    model = load_model(MODELS / f"{name}.yaml")
    r1, m1, _ = run_scenario(model, scenario, tmp_path, controller="runner")
    r2, m2, _ = run_scenario(model, scenario, tmp_path, controller="compiled")
    assert np.max(np.abs(r1.u - r2.u)) < 1e-12 and np.max(np.abs(r1.y - r2.y)) < 1e-12
    assert np.array_equal(r1.r, r2.r)
    assert np.any(r1.r != 0) == (name != "ex2_4_vdv_isothermal")   # Ex 2.4 regulates
    assert m1["iae"] == pytest.approx(m2["iae"], rel=1e-12)


@pytest.mark.parametrize("scenario", ["decoupled", "feed_disturbance"])
def test_matrix_runner_equals_the_python_loop(scenario, tmp_path):
    """Wood-Berry in the compiled matrix runner: the same numbers as tf_matrix's loop
    (element by element, exact pieces), even in the chattering feed-disturbance case."""
    model = load_model(MODELS / "ex2_5_wood_berry.yaml")
    r1, m1, _ = run_scenario(model, scenario, tmp_path, controller="runner")
    r2, m2, _ = run_scenario(model, scenario, tmp_path, controller="compiled")
    assert np.max(np.abs(r1.u - r2.u)) <= 1e-12 and np.max(np.abs(r1.y - r2.y)) <= 1e-12
    assert m1["iae"] == pytest.approx(m2["iae"], rel=1e-12)
