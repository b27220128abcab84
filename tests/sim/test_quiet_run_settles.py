"""A run in which nothing happens has settled.

A scenario with no step, no initial error and no disturbance, or a plant change without
effect, leaves an error of double rounding only (an operating point that is an equilibrium
to the last bits: the trial's Haldane chemostat, 3e-15 g/L). Its 2 % band was 2 % of that
rounding, which the rounding itself crossed, so a perfect run read "not settled: the output
does not stay in its 2 % band". The band now has a floor of 1e-9 of the output's magnitude
(at least 1).
"""
from __future__ import annotations

import numpy as np
from conftest import MODELS

from smcgen.model import load_model_text
from smcgen.scenario.run import simulate
from smcgen.sim.closed_loop import SimResult
from smcgen.sim.metrics import BAND_FLOOR, metrics, output_outcome


def _run(e):
    n = len(e)
    t = np.arange(n) * 0.01
    z = np.zeros(n)
    return SimResult(t=t, x=z[:, None], y=np.asarray(e, float), u=z, r=z,
                     status=np.zeros(n, int), delta=z, k_hat=z, sample_time=0.01,
                     u_limits=(-1.0, 1.0))


def test_rounding_only_is_settled_at_once():
    rng = np.random.default_rng(0)
    res = _run(3e-15 * rng.standard_normal(500))          # the trial's chemostat, in size
    met = metrics(res)
    assert met["settling_time"] == 0.0
    assert output_outcome(res, met["settling_time"]) == (True, False)


def test_an_excursion_above_the_floor_keeps_its_two_percent_band():
    # a decaying excursion of 1e-6: its 2 % band (2e-8) is above the floor (1e-9), and the
    # run settles where |e| first stays below 2e-8: t = ln(50)/λ with e = 1e-6 e^{-λt}
    lam, t = 2.0, np.arange(2000) * 0.01
    res = _run(1e-6 * np.exp(-lam * t) * (t > 0.5))
    st = metrics(res)["settling_time"]
    assert abs(st - (0.5 + np.log(50.0) / lam)) < 0.02
    assert 0.02 * 1e-6 > 10 * BAND_FLOOR


def test_a_shipped_disturbance_scenario_is_unchanged(tmp_path):
    model = load_model_text((MODELS / "cstr_unstable.yaml").read_text(),
                            str(MODELS / "cstr_unstable.yaml"))
    res, met, _ = simulate(model, "feed_temperature", tmp_path / "b")["feed_temperature"]
    peak = float(np.max(np.abs(res.y - res.r)))
    assert 0.02 * peak > 1e3 * BAND_FLOOR
    assert met["settled"] and met["settling_time"] > 2.0          # after the onset at 2
