"""Scheme registry, status bits, typed settings and the typed synthesis -> codegen hand-off."""
from __future__ import annotations

import doctest
import importlib
import re
import subprocess
import sys

import pytest
import sympy as sp
from conftest import ROOT

from smcgen.errors import SynthesisError
from smcgen.ir import ExprFunction, ProcessKind, RK4Function
from smcgen.schemes import REGISTRY, SchemeName, Status, get_scheme
from smcgen.settings import (
    AdaptiveSettings,
    DecentralizedSettings,
    LinearSettings,
    NfcSettings,
    SeomSettings,
)

TEMPLATES = ROOT / "smcgen" / "codegen" / "templates"


def test_registry_lists_the_seven_schemes_with_their_flags():
    assert {s.value for s in REGISTRY} == {"adaptive_smc", "seom_smc", "sopdt_smc",
                                           "fopdt_smc", "decentralized_smc", "smc_nfc",
                                           "nmp_smc"}
    assert all(REGISTRY[n].name is n for n in REGISTRY)
    tracking = {n.value for n, s in REGISTRY.items() if s.tracks_setpoint}
    assert tracking == {s.value for s in REGISTRY}      # every scheme tracks a setpoint
    assert {n.value for n, s in REGISTRY.items() if s.multi_loop} == {"decentralized_smc"}
    ss, tf, tm = ProcessKind.STATE_SPACE, ProcessKind.TRANSFER_FUNCTION, \
        ProcessKind.TRANSFER_MATRIX
    kinds = {n.value: s.process_kinds for n, s in REGISTRY.items()}
    assert kinds == {"adaptive_smc": {ss}, "seom_smc": {ss}, "smc_nfc": {ss},
                     "sopdt_smc": {ss, tf}, "fopdt_smc": {ss, tf},
                     "decentralized_smc": {tm}, "nmp_smc": {ss}}


@pytest.mark.parametrize("name", list(SchemeName))
def test_every_part_of_a_scheme_resolves(name):
    s = get_scheme(name.value)
    assert callable(s.synthesize_function())
    assert callable(s.emitter_function())
    assert isinstance(s.reference_class(), type)
    assert (TEMPLATES / s.template).is_file()
    assert s.settings_class().__dataclass_params__.frozen


def test_unknown_scheme_error_lists_the_available_ones():
    with pytest.raises(SynthesisError) as exc:
        get_scheme("pid_smc")
    for n in SchemeName:
        assert n.value in str(exc.value)
    assert "pid_smc" in str(exc.value)


def test_synthesize_an_unknown_scheme_override_is_refused(tmp_path):
    from conftest import MODELS

    from smcgen.pipeline import analyze, load_model
    from smcgen.synthesis import synthesize
    an = analyze(load_model(MODELS / "ex2_1_fopdt.yaml"))
    with pytest.raises(SynthesisError, match="available: adaptive_smc, decentralized_smc"):
        synthesize(an, {"scheme": "lqr"})


def test_schemes_module_imports_no_stage():
    out = subprocess.run([sys.executable, "-c", "import sys, smcgen.schemes; print(sorted("
                          "m for m in sys.modules if m.startswith(('smcgen', 'sympy', "
                          "'casadi'))))"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ("['smcgen', 'smcgen.errors', 'smcgen.ir', 'smcgen.schemes', "
                                   "'smcgen.version']")


def test_settings_schema_equals_the_model_schema():
    # the model loader's JSON schema of each scheme's settings (model/schema.py SCHEMES)
    # can be derived from the registry: the two agree key for key
    from smcgen.model.schema import SCHEMES
    for n, s in REGISTRY.items():
        assert s.settings_schema() == SCHEMES[n.value], n


def test_status_bits_equal_the_headers_defines():
    headers = sorted((ROOT / "generated").glob("*/*.h"))
    assert headers
    for h in headers:
        defines = dict(re.findall(r"^#define \w+?_STATUS_(\w+) (\d+)$", h.read_text(), re.M))
        assert {k: int(v) for k, v in defines.items()} == {m.name: int(m) for m in Status}, h


def test_status_is_one_flag_per_bit():
    assert [int(m) for m in Status] == [1, 2, 4, 8]
    assert Status.describe() == ("1 bad measurement held, 2 saturated, 4 division guard, "
                                 "8 SEOM blend held")
    from smcgen.runtime import reference
    assert reference.STATUS_A_GUARD is Status.A_GUARD


def test_typed_settings_fill_defaults():
    s = AdaptiveSettings.from_mapping({"scheme": "adaptive_smc", "sample_time": 0.01,
                                       "gain": {"gamma": 2}})
    # left out: derived from the model's scales by the synthesis (synthesis/defaults.py)
    assert (s.beta, s.gain.k0, s.gain.gamma, s.gain.k_max) == (None, None, 2, None)
    assert s.predictor == "auto" and s.integral == "auto" and s.observer is None
    # an explicit null is "none", distinct from an absent (automatic) predictor
    off = AdaptiveSettings.from_mapping({"sample_time": 0.01, "predictor": None,
                                         "integral": None})
    assert off.predictor is None and off.integral is None
    n = NfcSettings.from_mapping({"sample_time": 0.1, "nfc": {"psi": 0.1}})
    assert (n.gamma, n.nfc.terms, n.nfc.psi, n.nfc.mode, n.estimator.hidden) == \
        (50.0, 7, 0.1, "blend", 5)
    assert LinearSettings.from_mapping({"sample_time": 1}).delta == 0.25
    d = DecentralizedSettings.from_mapping({"sample_time": 1})
    assert (d.pairing, d.decoupler) == ("auto", "inverted")
    assert SeomSettings.from_mapping({"sample_time": 1}).seom.lambda_s is None


@pytest.mark.parametrize("section, message", [
    ({}, "controller.sample_time is required"),
    ({"sample_time": 0}, "controller.sample_time = 0 must be > 0"),
    ({"sample_time": 0.1, "beta": -1}, "controller.beta = -1 must be > 0"),
    ({"sample_time": 0.1, "gain": {"k0": -1}}, "controller.gain.k0 = -1 must be >= 0"),
    ({"sample_time": 0.1, "gain": {"gamma": float("nan")}}, "controller.gain.gamma"),
    ({"sample_time": 0.1, "gain": 3}, "controller.gain must be a mapping"),
    ({"sample_time": 0.1, "beta": "wide"}, "controller.beta = 'wide' must be a finite"),
    ({"sample_time": 0.1, "gamma": 1}, "controller.gamma is not a setting here"),
])
def test_typed_settings_reject_bad_values(section, message):
    with pytest.raises(SynthesisError, match=re.escape(message)):
        AdaptiveSettings.from_mapping(section)


def test_typed_settings_reject_bad_nested_values():
    with pytest.raises(SynthesisError, match=re.escape("controller.nfc.alpha[1] = 'x'")):
        NfcSettings.from_mapping({"sample_time": 0.1, "nfc": {"alpha": [1, "x"]}})
    with pytest.raises(SynthesisError, match=re.escape("controller.seom.lambda_s = -1")):
        SeomSettings.from_mapping({"sample_time": 0.1, "seom": {"lambda_s": -1}})
    with pytest.raises(SynthesisError, match=re.escape("controller.delta[0] = nan")):
        LinearSettings.from_mapping({"sample_time": 0.1, "delta": [float("nan"), 0.1]})


def test_settings_are_frozen_and_documented():
    s = LinearSettings.from_mapping({"sample_time": 1})
    with pytest.raises(AttributeError):
        s.beta = 1.0
    unit, doc, default = AdaptiveSettings.documentation()["beta"]
    assert default is None and "boundary layer" in doc and unit == "δ unit"


def test_typed_hand_off_hashes_as_the_tagged_mapping_it_replaced():
    # the law hash of an unchanged law stays the same across the switch (decisions 62, 65)
    from smcgen.codegen.emit import _canonical
    x, u, e = sp.symbols("x u e")
    expr = ExprFunction(inputs=((x,), (e,)), outputs=(x * e, sp.exp(x)))
    assert _canonical(expr) == _canonical({"kind": "expr", "inputs": [[x], [e]],
                                           "outputs": [x * e, sp.exp(x)]})
    rk4 = RK4Function(x=(x,), u=u, extra=(), rhs=(-x + u,), steps=3, h=0.1 / 3)
    assert _canonical(rk4) == _canonical({"kind": "rk4", "x": [x], "u": u, "extra": [],
                                          "rhs": [-x + u], "steps": 3, "h": 0.1 / 3})


def test_an_unknown_hand_off_function_is_a_codegen_error():
    from smcgen.codegen.casadi_bridge import casadi_function
    from smcgen.errors import CodegenError
    with pytest.raises(CodegenError, match="no code generation for a dict"):
        casadi_function({"kind": "expr"}, "m_law")


@pytest.mark.parametrize("name", ["smcgen.schemes", "smcgen.codegen.ctext",
                                  "smcgen.settings"])
def test_doctests(name):
    result = doctest.testmod(importlib.import_module(name),
                             optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted > 0
