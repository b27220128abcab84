"""Setpoints of the nonlinear schemes (issue 11): the range check and the tracking.

Both engines, the generated C (through ctypes) and the Python reference, accept a
setpoint (absolute units) inside the region of the output's state, bounds included, and
refuse one outside it or not finite with a ValueError, keeping the previous setpoint.
In closed loop on a hand-written NumPy plant (tests/numpy_plants.py) each model's
setpoint_step scenario reaches the new setpoint; the non-minimum-phase chemostat first
moves the wrong way.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS
from numpy_plants import Chemostat, Cstr, Tanks, simulate

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import make_reference

#: model -> (plant class, output state, index of the output in the state)
CASES = {
    "cstr_unstable": (Cstr, "T", 1),
    "tanks_rd3": (Tanks, "h3", 2),
    "chemostat_nmp": (Chemostat, "X", 0),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def engines(request, tmp_path_factory):
    name = request.param
    model = load_model(MODELS / f"{name}.yaml")
    law = synthesize(model)
    compiled = load(build(generate(law), tmp_path_factory.mktemp(name)))
    return name, model, law, compiled


def _r(engine) -> float:
    """The engine's setpoint (deviation units) from its state."""
    return float(np.asarray(engine.state["r"]).ravel()[0])


def test_setpoints_inside_the_region_are_accepted_outside_refused(engines):
    name, model, law, c = engines
    cls, out, _ = CASES[name]
    # the declared setpoint_range (docs/model-format.md), else the output state's region
    lo, hi = model.setpoint_range or model.region[out]
    yop = cls().x_op[CASES[name][2]]
    assert law.constants["YOP"] == pytest.approx(yop, rel=1e-9)
    width = hi - lo
    for eng in (c, make_reference(law)):
        eng.reset()
        assert _r(eng) == 0.0
        inside = lo + 0.25 * width
        eng.set_setpoint(inside)
        assert _r(eng) == pytest.approx(inside - yop, rel=1e-12, abs=1e-12)
        for bad in (hi + 1e-3 * width, lo - 1e-3 * width, hi + 10 * width, math.nan,
                    math.inf, -math.inf):
            with pytest.raises(ValueError):
                eng.set_setpoint(bad)
            assert _r(eng) == pytest.approx(inside - yop, rel=1e-12, abs=1e-12), bad
        # the region's bounds themselves are setpoints of the output
        for edge in (lo, hi):
            eng.set_setpoint(edge)
            assert _r(eng) == pytest.approx(edge - yop, rel=1e-12, abs=1e-12)
        eng.reset()
        assert _r(eng) == 0.0


def test_seom_smc_checks_its_setpoints_against_the_output_region():
    """The thesis scheme on the chemostat (its growth_rate_error_seom scenario's settings): the same
    range, the declared setpoint_range of X."""
    model = load_model(MODELS / "chemostat_nmp.yaml")
    law = synthesize(model, dict(model.scenarios["growth_rate_error_seom"]["controller"]))
    assert law.scheme == "seom_smc"
    ref = make_reference(law)
    lo, hi = model.setpoint_range
    ref.set_setpoint(lo)
    with pytest.raises(ValueError):
        ref.set_setpoint(hi + 0.01)
    assert ref.r == pytest.approx(lo - law.constants["YOP"], rel=1e-12)
    ref.set_setpoint(hi)
    assert ref.r == pytest.approx(hi - law.constants["YOP"], rel=1e-12)


#: model -> (setpoint step in output units, at, horizon, final error bound); measured final
#: errors: 1.4e-6 K, 2.0e-6 cm, 1.3e-4 g/L (the same for both engines)
STEPS = {"cstr_unstable": (2.0, 1.0, 10.0, 1e-3),
         "tanks_rd3": (1.0, 50.0, 1500.0, 1e-3),
         "chemostat_nmp": (0.1, 1.0, 40.0, 2e-3)}


def test_a_setpoint_step_is_reached_in_closed_loop(engines):
    name, model, law, c = engines
    cls, _, idx = CASES[name]
    sc = model.scenarios["setpoint_step"]["setpoint"]
    step, at, horizon, tol = STEPS[name]
    assert (sc["value"], sc["at"], model.scenarios["setpoint_step"]["horizon"]) == (
        step, at, horizon)
    plant = cls()
    target = plant.x_op[idx] + step
    ys = []
    for eng in (c, make_reference(law)):
        eng.reset()
        t, X, _ = simulate(plant, eng, horizon, setpoint=(at, target), substeps=2)
        y = X[:, idx]
        assert abs(y[-1] - target) < tol, (type(eng).__name__, y[-1] - target)
        assert np.all(np.abs(y[t < at] - plant.x_op[idx]) < 1e-6)     # at rest before
        ys.append(y)
    assert np.max(np.abs(ys[0] - ys[1])) < 1e-6 * max(1.0, abs(target))
    if name == "chemostat_nmp":
        # the RHP zero: after the step up the biomass first falls (measured −0.022 g/L)
        assert np.min(ys[0] - plant.x_op[idx]) < -0.01


def test_the_scenario_runner_sends_the_setpoint_like_the_plant_here(engines, tmp_path):
    """The compiled scenario runner (plant and controller in one C call, the setpoint as
    YOUT_OP + step) on the setpoint_step scenario gives the output this file's own
    simulation gives (measured: within 1e-8 of the step)."""
    from smcgen.scenario.run import run_scenario
    name, model, law, c = engines
    cls, _, idx = CASES[name]
    step, at, horizon, _ = STEPS[name]
    res, _, _ = run_scenario(model, "setpoint_step", tmp_path, controller="runner")
    plant = cls()
    c.reset()
    _, X, U = simulate(plant, c, horizon, setpoint=(at, plant.x_op[idx] + step), substeps=4)
    assert len(res.y) == len(X)
    assert np.max(np.abs(res.y - (X[:, idx] - plant.x_op[idx]))) < 1e-6 * step
    assert np.max(np.abs(res.r - np.where(res.t >= at - 1e-12, step, 0.0))) == 0.0
