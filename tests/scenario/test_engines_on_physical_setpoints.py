"""The three scenario engines agree on a setpoint step of a model in physical units.

Regression: the Python plant loop (engines ``compiled`` and ``reference``) sent the
controller y_op + r with y_op = 0 when the controller measures states, i.e. a setpoint of
2 K absolute on a reactor at 350 K, which the C refused; the compiled runner was right.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import load_model
from smcgen.scenario import run_scenario


@pytest.mark.parametrize("name,scenario", [("cstr_unstable", "setpoint_step"),
                                           ("tanks_rd3", "setpoint_step")])
def test_engines_agree_on_a_physical_setpoint_step(tmp_path, name, scenario):
    model = load_model(MODELS / f"{name}.yaml")
    if scenario not in model.scenarios:
        pytest.skip(f"{name} has no {scenario}")
    runs = {eng: run_scenario(model, scenario, tmp_path, controller=eng)[0]
            for eng in ("runner", "compiled", "reference")}
    step = float(np.max(np.abs(runs["runner"].r)))
    assert step > 0
    for eng in ("compiled", "reference"):
        for a, b in ((runs[eng].y, runs["runner"].y), (runs[eng].u, runs["runner"].u)):
            assert np.max(np.abs(np.asarray(a) - np.asarray(b))) <= 1e-9 * max(
                1.0, float(np.max(np.abs(b))))
    # and the loop reaches the step (1 % of it), not a setpoint near 0 absolute
    assert abs(runs["runner"].y[-1] - runs["runner"].r[-1]) < 0.01 * step


def test_output_baseline_on_a_model_whose_controller_measures_states(tmp_path):
    """An output-feedback baseline (PI) reads the output, not the first measured state.

    Regression: on tanks_rd3 (the controller measures h1, h2, h3; the output is h3) the
    PI baseline was handed the vector of measured states and the run failed. The FOPDT
    below is the linearization's DC gain (1.62 cm per cm³/s) and the sum of its time
    constants (171 s) split into a lag of 120 s and a dead time of 50 s (the usual FOPDT
    reading of three lags); a PI tuned on it must bring h3 to the setpoint step."""
    text = (MODELS / "tanks_rd3.yaml").read_text()
    text = text.replace("\nsensor_noise:", "\ndesign_model: {transfer_function: "
                        "{K: 1.62, tau: 120.0, theta: 50.0}}\nsensor_noise:", 1)
    text = text.replace("  setpoint_step:\n", "  setpoint_step:\n    compare: [pi_blt]\n", 1)
    path = tmp_path / "tanks_rd3.yaml"
    path.write_text(text)
    model = load_model(path)
    res, _, settings = run_scenario(model, "setpoint_step", tmp_path)
    (bres, bmet), = settings["baselines"].values()
    step = float(np.max(np.abs(res.r)))
    assert np.all(np.isfinite(bres.u))
    assert abs(bres.y[-1] - bres.r[-1]) < 0.05 * step      # it tracked h3's setpoint


def test_output_baseline_in_monte_carlo_on_a_state_measuring_controller(tmp_path):
    """The same in Monte Carlo --compare: the PI baseline runs on the plant that measures the
    output (Python loop) and tracks h3 on the drawn plants (a PI reading h1 would hold h1,
    not h3, at the setpoint)."""
    from smcgen.scenario import MonteCarloSpec, run_montecarlo
    text = (MODELS / "tanks_rd3.yaml").read_text()
    text = text.replace("\nsensor_noise:", "\ndesign_model: {transfer_function: "
                        "{K: 1.62, tau: 120.0, theta: 50.0}}\nsensor_noise:", 1)
    text = text.replace("  setpoint_step:\n", "  setpoint_step:\n    compare: [pi_blt]\n", 1)
    path = tmp_path / "tanks_rd3.yaml"
    path.write_text(text)
    spec = MonteCarloSpec(samples=4, seed=3, compare=True)
    mc = run_montecarlo(path, "setpoint_step", spec, tmp_path / "b", workers=1)
    final = mc.baselines["pi_blt"]["metrics"]["final_abs_error"]
    assert np.all(np.isfinite(final))
    assert np.median(final) < 0.05                  # cm, of a 1 cm step


def test_a_scenario_setpoint_the_controller_refuses_is_an_error(tmp_path):
    """A step to 356 K on cstr_unstable (setpoint_range [345, 355]): the C would keep its old
    setpoint while the metrics are taken against the new one; simulate and Monte Carlo
    refuse the scenario instead, naming its line."""
    from smcgen.errors import ModelError
    from smcgen.scenario import MonteCarloSpec, run_montecarlo
    text = (MODELS / "cstr_unstable.yaml").read_text()
    assert "setpoint: {value: 2.0, at: 1.0}" in text
    path = tmp_path / "cstr_unstable.yaml"
    path.write_text(text.replace("setpoint: {value: 2.0, at: 1.0}",
                                 "setpoint: {value: 6.0, at: 1.0}"))
    model = load_model(path)
    with pytest.raises(ModelError, match=r"outside \[345, 355\]") as err:
        run_scenario(model, "setpoint_step", tmp_path / "b")
    assert f"{path}:" in str(err.value)
    with pytest.raises(ModelError, match="outside"):
        run_montecarlo(model, "setpoint_step", MonteCarloSpec(samples=2), tmp_path / "m",
                       workers=1)
