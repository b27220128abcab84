"""An unsettled run whose design cannot settle within its horizon says so.

cstr_unstable's fouling plant (UA −10 %, k0 +5 %) with the integral rate λ_I lowered to
0.05 1/min: the offset the boundary layer leaves is removed by the integral alone, in about
ln(50)/0.05 = 78 min. A 10-min horizon cannot show it (the run is not settled, and the
warning gives the rate and the time); 150 min can (the run settles at 64 min, no warning).
The numbers in the message are computed here from the rate, not read back.
"""
from __future__ import annotations

import math

import pytest
from conftest import MODELS

from smcgen.model import load_model_text
from smcgen.scenario.run import designed_rate, simulate

RATE = 0.05


def _run(tmp_path, horizon: float):
    text = (MODELS / "cstr_unstable.yaml").read_text()
    text = text.replace("scenarios:\n", "scenarios:\n  slow:\n    title: slow integral\n"
                        f"    horizon: {horizon}\n    plant: {{e_UA: -0.1, e_k0: 0.05}}\n"
                        f"    controller: {{integral: {{gain: {RATE}}}}}\n", 1)
    path = tmp_path / "cstr_slow.yaml"
    path.write_text(text)
    model = load_model_text(text, str(path))
    _, met, settings = simulate(model, "slow", tmp_path / f"b{horizon:g}")["slow"]
    return met, [w for w in settings["warnings"] if "slowest closed-loop rate" in w]


def test_a_short_horizon_for_the_design_is_said(tmp_path):
    met, said = _run(tmp_path, 10.0)
    assert not met["settled"]
    assert len(said) == 1
    need = math.log(50.0) / RATE
    assert f"{need:.4g} min" in said[0] and "integral rate λ_I" in said[0]
    assert f"{0.9 * 10.0:.4g} min the horizon leaves" in said[0]


def test_a_long_enough_horizon_settles_without_it(tmp_path):
    met, said = _run(tmp_path, 150.0)
    assert met["settled"] and not said


@pytest.mark.parametrize("settings, rate", [
    ({"sliding": {"c": [0.06, 0.5, 1.0]}}, 0.2),                 # (s + 0.2)(s + 0.3)
    ({"sliding": {"c": [1.0]}, "integral": None}, None),           # ρ = 1, no integral
    ({"sliding": {"c": [-1.0, 1.0]}}, None),                       # not Hurwitz: no claim
])
def test_designed_rate(settings, rate):
    got = designed_rate(settings)
    assert (got is None) if rate is None else got[0] == pytest.approx(rate, rel=1e-12)
