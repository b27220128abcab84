"""Linear-model schemes (thesis §2.1): sliding coefficients, the identified design model and
the equivalent delay of the predictor, through the pipeline's synthesis."""
from __future__ import annotations

import pytest
from conftest import MODELS

from smcgen.pipeline import load_model, synthesize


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
