"""Linear-model schemes (thesis §2.1) in scenario runs: setpoint tracking, the arbitrary-c
override, the compiled runners against the Python loop.

The other stages of the same schemes: tests/synthesis/test_linear_synthesis.py (sliding
coefficients), tests/runtime/test_linear_reference.py (C equals the Python reference),
tests/sim/test_tf_plant.py (the transfer-function plant against the method of steps)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import load_model
from smcgen.scenario import run_scenario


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
