"""Linear-model schemes (thesis §2.1): the compiled controller's steps equal the Python
reference's, and a bad measurement sets the status bit with a finite command."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import make_reference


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
