"""Malformed model files: each gives a located error (file:line), fast, and executes nothing."""
from __future__ import annotations

import time

import pytest

from smcgen.errors import ModelError
from smcgen.model.loader import load_model, load_model_text

BASE = """smcgen: 1
name: tank
parameters:
  k: 0.5
states:
  h: 2.0
input:
  q: 1.0
output: h
dynamics:
  h: -k*h + q
"""

BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
    for i in range(8))

CASES = [
    # (id, text, line, fragment)
    ("duplicate_key", BASE + "output: q\n", 12, "duplicate key 'output' (first defined at line 9)"),
    ("alias_bomb", BOMB, 1, "anchor '&a' is not allowed"),
    ("alias", BASE.replace("k: 0.5", "k: 0.5\n  k2: *k"), 5, "alias '*k' is not allowed"),
    ("two_documents", BASE + "---\nsmcgen: 1\n", 12, "more than one YAML document"),
    ("python_tag", BASE + "title: !!python/object/apply:os.system ['touch {canary}']\n", 12,
     "tag 'tag:yaml.org,2002:python/object/apply:os.system' is not allowed"),
    ("unknown_key", BASE + "sampel_time: 0.1\n", 12, "unknown key 'sampel_time'"),
    # a misspelt required key: the unknown key is named (with the likely one), not the
    # missing one on the mapping's first line (new-user trial)
    ("misspelt_required_key", BASE + "scenarios:\n  s1:\n    title: t\n    horizn: 5\n", 15,
     "unknown key 'horizn' (did you mean 'horizon'?)"),
    ("unknown_nested_key", BASE + "uncertain:\n  e: {nominal: 1, rang: [0, 2]}\n", 13,
     "unknown key 'rang'"),
    ("non_affine_input", BASE.replace("h: -k*h + q", "h: -k*h + q**2"), 11,
     "not affine in the input: term 'q**2'"),
    ("non_affine_exp", BASE.replace("h: -k*h + q", "h: -k*h + exp(q)"), 11, "not affine"),
    ("not_an_equilibrium", BASE.replace("h: 2.0", "h: 3.0"), 6,
     "not an equilibrium: dh/dt = -0.5"),
    ("undefined_name", BASE.replace("h: -k*h + q", "h: -kk*h + q"), 11, "unknown name 'kk'"),
    ("undefined_in_output", BASE.replace("output: h", "output: H"), 9, "unknown name 'H'"),
    ("let_used_before_defined", BASE + "let:\n  r1: 2*r2\n  r2: k\n", 13, "unknown name 'r2'"),
    ("code_injection_in_dynamics",
     BASE.replace("h: -k*h + q", "h: __import__('os').system('touch {canary}')"), 11,
     "not allowed"),
    ("missing_output", BASE.replace("output: h\n", ""), 1, "missing required key 'output'"),
    ("dynamics_of_non_state", BASE + "  z: 1\n", 12, "'z' is not a state"),
    ("missing_equation", BASE.replace("states:\n  h: 2.0", "states:\n  h: 2.0\n  z: 0"), 11,
     "no equation for state 'z'"),
    ("bad_model_name", BASE.replace("name: tank", "name: Tank-1"), 2, "not a valid name"),
    ("format_version", BASE.replace("smcgen: 1", "smcgen: 2"), 1, "expected 1, found 2"),
    ("nominal_outside_range", BASE + "uncertain:\n  e: {nominal: 3, range: [0, 2]}\n", 13,
     "nominal 3 is outside its range [0, 2]"),
    ("limits_reversed", BASE + "input_limits: [1, -1]\n", 12, "low < high"),
    ("output_uses_input", BASE.replace("output: h", "output: h + q"), 9,
     "the output depends on the input"),
    ("measured_unknown", BASE + "measured: [h, w]\n", 12, "'w' is not a state"),
    ("parameter_not_constant", BASE.replace("k: 0.5", "k: 0.5*h"), 4,
     "must be a constant, but uses h"),
    ("scenario_unknown_state", BASE + "scenarios:\n  s1:\n    horizon: 1\n    initial: {w: 1}\n",
     15, "'w' is not a state"),
    ("setting_not_used_by_scheme", BASE + "controller:\n  scheme: adaptive_smc\n  alpha: 1\n", 14,
     "unknown key 'alpha'"),
    ("unknown_scheme", BASE + "controller:\n  scheme: pid\n", 13, "'pid' is not one of"),
    ("negative_tau", "smcgen: 1\nname: g\ntransfer_function: {K: 1, tau: -4, theta: 1}\n", 3,
     "tau = -4 must be > 0"),
    ("state_named_like_function", BASE.replace("  h: 2.0", "  exp: 2.0"), 6,
     "'exp' is a function name"),
    ("reserved_op_suffix", BASE.replace("k: 0.5", "k_op: 0.5"), 4, "reserved"),
    ("empty_file", "", 1, "file is empty"),
    ("not_a_mapping", "- 1\n- 2\n", 1, "expected a mapping"),
    ("both_forms", BASE + "transfer_function: {K: 1, tau: 4, theta: 1}\n", 1,
     "exactly one of dynamics"),
    ("bad_yaml", BASE + "title: [unclosed\n", 13, "invalid YAML"),
]


@pytest.fixture
def canary(tmp_path):
    path = tmp_path / "CANARY"
    yield path
    assert not path.exists(), "a payload was executed"


def test_corpus_is_large_enough():
    assert len(CASES) >= 15


@pytest.mark.parametrize("text, line, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_malformed_model(text, line, fragment, canary):
    text = text.replace("{canary}", str(canary))
    start = time.perf_counter()
    with pytest.raises(ModelError) as info:
        load_model_text(text, "bad.yaml")
    assert time.perf_counter() - start < 1.0
    msg = str(info.value)
    assert msg.startswith(f"bad.yaml:{line}:"), msg
    assert fragment in msg, msg


def test_non_utf8_file(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(BASE.replace("tank", "t\xe4nk").encode("latin-1"))
    with pytest.raises(ModelError, match=r"latin1.yaml:2:8: file is not valid UTF-8"):
        load_model(p)


def test_nul_byte(tmp_path):
    p = tmp_path / "nul.yaml"
    p.write_bytes(BASE.encode() + b"title: a\x00b\n")
    with pytest.raises(ModelError, match=r"nul.yaml:12:9: NUL byte"):
        load_model(p)


def test_oversized_file(tmp_path):
    p = tmp_path / "big.yaml"
    p.write_bytes(BASE.encode() + b"# " + b"x" * (2 << 20) + b"\n")
    start = time.perf_counter()
    with pytest.raises(ModelError, match=r"big.yaml:1:1: file is \d+ bytes, larger than"):
        load_model(p)
    assert time.perf_counter() - start < 1.0


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match="cannot read model file"):
        load_model(tmp_path / "nope.yaml")


def test_yaml_1_2_numbers():
    # PyYAML alone reads 1e-4 as a string; model files use YAML 1.2 numbers
    m = load_model_text(BASE.replace("k: 0.5", "k: 5e-1") + "delay: 1e-2\n")
    assert m.delay == 0.01
