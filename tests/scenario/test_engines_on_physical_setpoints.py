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
