"""Per-state measurement noise (issue 11, item 7.3): ``measurement: {noise_std: {STATE:
std}}`` in a scenario, ordered by the values the controller reads, and applied where the
noise is added (:func:`smcgen.sim.closed_loop.measurement_perturbation`).

The invalid files (unknown or unmeasured state, negative, NaN, a transfer function) are
cases of ``tests/corpus/invalid`` (``noise_per_state_*``).
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

from smcgen.model.loader import load_model_text
from smcgen.scenario.plant import measurement_for
from smcgen.sim.closed_loop import measurement_perturbation

T = np.arange(20000) * 0.01


def test_one_standard_deviation_per_column():
    pert = measurement_perturbation(T, 3, {"noise_std": [0.0, 0.1, 2.0], "seed": 4})
    assert np.all(pert[:, 0] == 0.0)                        # a state without noise
    assert np.std(pert[:, 1]) == pytest.approx(0.1, rel=0.03)
    assert np.std(pert[:, 2]) == pytest.approx(2.0, rel=0.03)
    assert abs(np.corrcoef(pert[:, 1], pert[:, 2])[0, 1]) < 0.05   # independent


def test_the_same_level_on_every_column_is_the_single_number():
    one = measurement_perturbation(T, 2, {"noise_std": 0.3, "seed": 7, "offset": 1.0,
                                          "from": 5.0})
    each = measurement_perturbation(T, 2, {"noise_std": [0.3, 0.3], "seed": 7, "offset": 1.0,
                                           "from": 5.0})
    np.testing.assert_array_equal(one, each)
    # and the single number is what it always was: seeded N(0, std) plus the offset
    rng = np.random.default_rng(7)
    expected = rng.normal(0.0, 0.3, size=(len(T), 2)) + np.where(T >= 5.0, 1.0, 0.0)[:, None]
    np.testing.assert_array_equal(one, expected)


def test_a_wrong_number_of_levels_is_refused():
    with pytest.raises(ValueError, match="2 values for 3"):
        measurement_perturbation(T, 3, {"noise_std": [0.1, 0.2]})


def _with_noise(base: str, scenario: str, noise: str):
    text = (MODELS / f"{base}.yaml").read_text()
    marker = f"  {scenario}:\n"
    i = text.index(marker) + len(marker)
    return load_model_text(text[:i] + f"    measurement: {{noise_std: {noise}, seed: 2}}\n"
                           + text[i:], f"{base}.yaml")


def test_levels_follow_the_controllers_measured_order():
    m = _with_noise("ch4_vdv_nonisothermal", "nominal", "{T: 0.5, CA: 0.01}")
    sc = m.scenarios["nominal"]
    assert measurement_for(m, sc["measurement"], ["CA", "CB", "T"])["noise_std"] == \
        [0.01, 0.0, 0.5]
    assert measurement_for(m, sc["measurement"], ["T", "CA"])["noise_std"] == [0.5, 0.01]
    # an observer reads CB only: CB has no noise of its own here
    assert measurement_for(m, sc["measurement"], ["CB"])["noise_std"] == [0.0]
    # a chapter 2 scheme reads the output, CB
    assert measurement_for(m, {"noise_std": {"CB": 0.2}}, ["y"])["noise_std"] == [0.2]
    # a single number is left alone: every measured value
    assert measurement_for(m, {"noise_std": 0.1}, ["CA"]) == {"noise_std": 0.1}
    assert measurement_for(m, None, ["CA"]) is None


class _Recorder:
    """A controller that holds the operating input and keeps what it was given."""

    status = 0
    state: dict = {}

    def __init__(self):
        self.seen = []

    def step(self, y):
        self.seen.append(np.array(y, float))
        return 0.0


def test_per_state_noise_reaches_only_its_state_in_a_run():
    from smcgen.scenario.plant import plant_for_scenario
    from smcgen.sim.closed_loop import run_closed_loop
    m = _with_noise("ch3_cstr", "nominal", "{x1: 0.02}")
    sc = m.scenarios["nominal"]
    plant = plant_for_scenario(m, sc)
    ctrl = _Recorder()
    res = run_closed_loop(plant, ctrl, 0.01, 60.0, fastest_rate=5.0,
                          measurement=measurement_for(m, sc["measurement"], m.measured))
    seen = np.array(ctrl.seen)
    true = res.x + plant.operating_point[None, :]
    np.testing.assert_array_equal(seen[:, 1], true[:, 1])          # x2: no noise
    assert np.std(seen[:, 0] - true[:, 0]) == pytest.approx(0.02, rel=0.05)
