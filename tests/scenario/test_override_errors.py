"""Errors of a scenario's own keys name the scenario and point at its line (issue 11,
item 7.4): a controller override that synthesis refuses, a baseline of ``compare:`` that
cannot be built. Structural errors of an override were already located at the override
(tests/model/test_validation.py, corpus ``override_*``); these come later, from synthesis.

The expected line is found in the file text, not taken from smcgen.
"""
from __future__ import annotations

import pytest
from conftest import MODELS

from smcgen.cli import main
from smcgen.errors import SynthesisError
from smcgen.model.loader import load_model_text
from smcgen.scenario import simulate
from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo


def _line_of(text: str, fragment: str) -> int:
    (line,) = [i for i, ln in enumerate(text.splitlines(), 1) if fragment in ln]
    return line


def _cstr(override: str) -> str:
    text = (MODELS / "ch3_cstr.yaml").read_text()
    old = "    controller: {predictor: null}"
    assert text.count(old) == 1
    return text.replace(old, f"    controller: {override}")


@pytest.mark.parametrize("override, key, words", [
    ("{predictor: null, bounds: {f_max: 0.5, b_min: -0.5}}", "bounds.b_min", "b_min = -0.5"),
    ("{predictor: {delay: 0.503}}", "predictor.delay", "not a whole number of samples"),
])
def test_a_refused_override_names_the_scenario_and_its_line(override, key, words, tmp_path):
    text = _cstr(override)
    model = load_model_text(text, "cstr.yaml")
    line = _line_of(text, f"controller: {override}")
    controller_line = _line_of(text, "scheme: adaptive_smc")
    with pytest.raises(SynthesisError) as info:
        simulate(model, "without_predictor", tmp_path, controller="reference")
    msg = str(info.value)
    assert f"cstr.yaml:{line})" in msg and f"cstr.yaml:{controller_line})" not in msg
    assert f"scenarios.without_predictor.controller.{key}:" in msg
    assert "scenario without_predictor" in msg and words in msg
    # Monte Carlo reports it the same way
    with pytest.raises(SynthesisError) as info:
        run_montecarlo(model, "without_predictor", MonteCarloSpec(samples=1), tmp_path)
    assert f"cstr.yaml:{line})" in str(info.value)
    assert "scenario without_predictor" in str(info.value)


def test_the_command_line_exits_2_with_the_override_line(tmp_path, capsys):
    text = _cstr("{predictor: {delay: 0.503}}")
    path = tmp_path / "cstr.yaml"
    path.write_text(text)
    rc = main(["simulate", str(path), "--scenario", "without_predictor", "--out",
               str(tmp_path / "out"), "--controller", "reference"])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"cstr.yaml:{_line_of(text, 'delay: 0.503')})" in err
    assert "scenario without_predictor" in err


def test_a_scenario_without_override_keeps_the_controller_sections_line(tmp_path):
    text = (MODELS / "ch3_cstr.yaml").read_text().replace(
        "  bounds: {f_max: 0.5, b_min: 0.6667}", "  bounds: {f_max: 0.5, b_min: -0.6}")
    model = load_model_text(text, "cstr.yaml")
    with pytest.raises(SynthesisError) as info:
        simulate(model, "nominal", tmp_path, controller="reference")
    assert f"cstr.yaml:{_line_of(text, 'scheme: adaptive_smc')})" \
        in str(info.value)


def test_a_baseline_that_cannot_be_built_names_the_scenario_and_compare(tmp_path):
    text = (MODELS / "ex2_5_wood_berry.yaml").read_text()
    drop = "  pi_sequential: {kc: [0.61, 0.09], ki: [0.065, 0.016]}\n"
    assert drop in text
    text = text.replace(drop, "")
    model = load_model_text(text, "wb.yaml")
    with pytest.raises(SynthesisError) as info:
        simulate(model, "variation_decoupled", tmp_path, controller="reference")
    msg = str(info.value)
    assert msg.startswith(f"wb.yaml:{_line_of(text, 'compare: [pi_blt, pi_sequential]')}: "
                          "scenarios.variation_decoupled.compare[1]: scenario "
                          "variation_decoupled: pi_sequential needs its settings"), msg
