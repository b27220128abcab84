"""``smcgen simulate`` runs a scenario's compare: baselines in their compiled runners.

With the default engine (the compiled scenario runner) each baseline now runs in its own
compiled runner (decision 88, as Monte Carlo already did) instead of the Python plant loop:
the trial's column comparison took 50 s, now 10 s. Every shipped compare scenario of a short
horizon: the runner's baseline metrics equal the Python loop's (engine ``compiled``) to
1e-8 (Roh & Oh's switching law amplifies the plants' last-bit rounding, decision 88), and
the runner engine does not call the Python loop for them at all.
"""
from __future__ import annotations

import pytest
from conftest import MODELS

import smcgen.sim.closed_loop as closed_loop
from smcgen.model import load_model
from smcgen.scenario.run import simulate

CASES = [("ex2_1_fopdt", "nominal"), ("ex2_2_sopdt", None), ("ex2_4_vdv_isothermal", None)]
KEYS = ("iae", "ise", "tv_u", "max_abs_u", "final_error")


def _compare_scenario(model, name):
    if name is not None:
        return name
    return next(n for n, sc in model.scenarios.items() if sc.get("compare"))


@pytest.mark.parametrize("model_name, scenario", CASES)
def test_runner_baselines_equal_the_python_loop(model_name, scenario, tmp_path, monkeypatch):
    model = load_model(MODELS / f"{model_name}.yaml")
    name = _compare_scenario(model, scenario)
    loop = simulate(model, name, tmp_path / "py", controller="compiled")[name][2]["baselines"]

    def refuse(*args, **kwargs):
        raise AssertionError("a baseline ran in the Python loop")

    monkeypatch.setattr(closed_loop, "run_closed_loop", refuse)
    runner = simulate(model, name, tmp_path / "c")[name][2]["baselines"]
    assert set(runner) == set(loop) and runner
    for label in loop:
        for key in KEYS:
            want, got = loop[label][1][key], runner[label][1][key]
            assert got == pytest.approx(want, rel=1e-8, abs=1e-12), (label, key)
