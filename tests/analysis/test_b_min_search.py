"""b_min = 1 − sup|Δa/a| (3.17) visits every corner of the region and refines locally.

Two cases whose supremum is known by hand, where the former sampling (the region's lowest
and highest corners, 4000 uniform samples) only came near it, from the safe-looking side
(a b_min too large, the sliding gain too small):

- a = 3 + x1 − x2, Δa = e on x1, x2 ∈ [−1, 1], e ∈ [−0.5, 0.5]: a is smallest, 1, at the
  mixed corner (x1, x2) = (−1, 1), so b_min = 1 − 0.5/1 = 0.5;
- a = 1 + x1², Δa = e x2 on the same box: |Δa/a| is largest on the edges' midpoints
  x1 = 0, |x2| = 1 (neither a corner nor the operating point): b_min = 0.5 again.
"""
from __future__ import annotations

import pytest
import sympy as sp

from smcgen.analysis.bounds import b_min

x1, x2, e = sp.symbols("x1 x2 e", real=True)
BOX = {x1: (-1.0, 1.0), x2: (-1.0, 1.0)}
UNC = {e: (-0.5, 0.5)}


@pytest.mark.parametrize("a, da", [(3 + x1 - x2, e), (1 + x1**2, e * x2)],
                         ids=["mixed-corner", "edge-midpoint"])
def test_b_min_finds_the_supremum(a, da):
    got = b_min(a, da, [x1, x2], BOX, UNC, {e: 0.0})
    assert got.over == "region"
    assert got.value == pytest.approx(0.5, abs=1e-7)
    assert got.value <= 0.5 + 1e-9            # never above the true bound


def test_a_zero_at_a_mixed_corner_is_found():
    got = b_min(2 + x1 - x2, e, [x1, x2], BOX, UNC, {e: 0.0})   # a(−1, 1) = 0
    assert got.value == float("-inf")


PARTIAL = """smcgen: 1
name: partial_region
parameters: {k: 1.0}
uncertain:
  e: {nominal: 0.0, range: [-0.5, 0.5]}
states: {x1: 0.0, x2: 1.0}
input: {u: 0.0}
output: x1
dynamics:
  x1: -x1 + (1 + x2)*u
  x2: -k*(x2 - 1)
uncertainty:
  x1: e*u
region:
  x1: [-1.0, 1.0]
"""


def test_a_state_without_a_region_is_held_at_its_operating_value():
    # a = 1 + x2 = 2 at x2's operating value: b_min = 1 - 0.5/2 = 0.75, over the same box
    # as f_max (before, x2 got a ±10 % band here only: 1 - 0.5/1.9)
    from smcgen.analysis import analyze_model
    from smcgen.model import load_model_text
    an = analyze_model(load_model_text(PARTIAL))
    assert an.b_min.value == pytest.approx(0.75, rel=1e-12)
