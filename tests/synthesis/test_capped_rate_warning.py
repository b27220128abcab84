"""A surface rate capped below what an unstable pole asks for is an assumption warning.

cstr_unstable's pole is +2.834 1/min and the rule asks for λ = 3 × 2.834 = 8.50; the sampling
cap 0.1/T_s takes λ to 5 at T_s = 0.02 min (1.76 × the pole: a thin margin) and to 2 at
T_s = 0.05 min (below the pole: the loop cannot hold the point robustly). The trial's
chemostat with T_s = 0.6 h was capped below its pole without a word and washed out.
"""
from __future__ import annotations

import pytest
from conftest import MODELS

from smcgen.model import load_model
from smcgen.pipeline import synthesize

POLE = 2.834443


def _warnings(ts: float) -> list:
    law = synthesize(load_model(MODELS / "cstr_unstable.yaml"), {"sample_time": ts})
    return [w for w in law.settings["assumption_warnings"] if "is capped" in w]


@pytest.mark.parametrize("ts, cap, what", [
    (0.02, 5.0, "the margin is thin"),
    (0.05, 2.0, "slower than the instability"),
])
def test_a_capped_rate_below_three_poles_is_said(ts, cap, what):
    said = _warnings(ts)
    assert len(said) == 1
    assert f"λ = {cap:.4g} 1/min" in said[0]
    assert f"{cap / POLE:.2g} × the unstable pole" in said[0] and what in said[0]


def test_the_shipped_design_is_not_capped():
    assert _warnings(0.01) == []                 # λ = 8.50 = 3 × the pole, cap 10
