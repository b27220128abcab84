"""The restricted expression parser refuses everything outside the grammar, fast, without executing.

Each payload must raise ExprError within a second; canaries prove that nothing
was evaluated: a file that an executed payload would create, and a builtin
that an eval would call.
"""
from __future__ import annotations

import builtins
import time

import pytest
import sympy as sp

from smcgen.errors import ModelError
from smcgen.model.expr import ExprError, parse_expr
from smcgen.model.loader import load_model_text

CANARY_CALLS: list = []

PAYLOADS = [
    ("__import__('os').system('touch {canary}')", "not allowed"),
    ('__import__("os").system("touch {canary}")', "not allowed"),
    ("__import__", "'__'"),
    ("().__class__.__bases__[0].__subclasses__()", "not allowed"),
    ("x.__class__", "not allowed"),
    ("exp.__globals__", "not allowed"),
    ("x.real", "attribute access"),
    ("eval(x)", "calling eval is not allowed"),
    ("exec(x)", "calling exec is not allowed"),
    ("open(x)", "calling open is not allowed"),
    ("smcgen_canary()", "calling smcgen_canary is not allowed"),
    ("smcgen_canary", "unknown name"),
    ("getattr(x, y)", "calling getattr"),
    ("lambda: 1", "character ':' is not allowed"),
    ("lambda x: x", "not allowed"),
    ("x[0]", "not allowed"),
    ("x if x else 1", "'if' expressions"),
    ("x == 1", "character '=' is not allowed"),
    ("x and 1", "'and'/'or'"),
    ("x if 1 else y", "'if' expressions"),
    ("max(x, min(x, y), y)(1)", "calling this is not allowed"),
    ("9**9**9**9", "exponent"),
    ("x**200", "exponent"),
    ("2.0**1e10", "exponent"),
    ("(" * 300 + "x" + ")" * 300, "nested deeper"),
    ("x+" * 50000 + "x", "over the 4000-character limit"),
    ("x\x00+1", "NUL byte"),
    ("\uff11+x", "non-ASCII character"),           # fullwidth digit one
    ("\u0663*x", "non-ASCII character"),           # Arabic-Indic digit three
    ("\uff58", "non-ASCII character"),             # fullwidth x (NFKC would make it 'x')
    ("x; import os", "not allowed"),
    ("1/0", "division by zero"),
    ("x/(2-2)", "division by zero"),
    ("log(0)", "singular"),
    ("log(-1)", "singular"),
    ("sqrt(-1)", "singular"),
    ("0**-1", "zero raised to a negative power"),
    ("(-8)**(1/3)", "not real"),
    ("exp(1000)", "singular"),
    ("1e999", "not a finite number"),
    ("sin(x, y)", "takes 1 argument"),
    ("min(x)", "takes 2 to 16 argument"),
    ("x @ x", "character '@' is not allowed"),
    ("x // 2", "operator is not allowed"),
    ("x % 2", "character '%' is not allowed"),
    ("~x", "character '~' is not allowed"),
    ("not x", "only unary + and -"),
    ("1j*x", "complex literal 1j is not allowed"),
    ("True*x", "literal True is not allowed"),
    ("x := 1", "not allowed"),
    ("-" * 3900 + "x", "nested"),
    ("exp(", "syntax error"),
    ("", "empty expression"),
    ("   ", "empty expression"),
]


@pytest.fixture(autouse=True)
def canary(tmp_path, monkeypatch):
    monkeypatch.setattr(builtins, "smcgen_canary", lambda *a: CANARY_CALLS.append(a),
                        raising=False)
    yield tmp_path / "CANARY"
    assert not (tmp_path / "CANARY").exists(), "a payload was executed"
    assert CANARY_CALLS == [], "a payload was evaluated"


def test_corpus_is_large_enough():
    assert len(PAYLOADS) >= 30


@pytest.mark.parametrize("payload, fragment", PAYLOADS,
                         ids=[f"p{i:02d}" for i in range(len(PAYLOADS))])
def test_payload_is_refused(payload, fragment, canary):
    x, y = sp.symbols("x y", real=True)
    text = payload.format(canary=canary) if "{canary}" in payload else payload
    start = time.perf_counter()
    with pytest.raises(ExprError) as info:
        parse_expr(text, {"x": x, "y": y})
    elapsed = time.perf_counter() - start
    assert elapsed < 1.0, f"refusal took {elapsed:.2f} s"
    assert fragment in info.value.message
    assert 0 <= info.value.offset <= len(text)


def _model(expr: str) -> str:
    return ("smcgen: 1\nname: m\nstates: {x: 0}\ninput: {u: 0}\noutput: x\n"
            f"dynamics:\n  x: -x + u + {expr}\n")


@pytest.mark.parametrize("payload", ["__import__('os')", "x.real", "smcgen_canary()",
                                     "9**9**9**9", "log(0)"])
def test_payload_in_a_model_file_is_located(payload):
    with pytest.raises(ModelError) as info:
        load_model_text(_model(payload), "evil.yaml")
    err = info.value
    assert err.loc.file == "evil.yaml" and err.loc.line == 7
    assert err.loc.col >= 6 + len("-x + u + ")
    assert err.path == "dynamics.x"
    assert str(err).startswith("evil.yaml:7:")


def test_column_points_at_the_offending_name():
    with pytest.raises(ModelError) as info:
        load_model_text(_model("zz"), "m.yaml")
    # '  x: -x + u + zz': the value starts at column 6, 'zz' at offset 9
    assert info.value.loc.col == 6 + 9
    assert "unknown name 'zz'" in str(info.value)


def test_grammar_that_is_allowed():
    x, y = sp.symbols("x y", real=True)
    names = {"x": x, "y": y}
    e = parse_expr("exp(-x)*sqrt(y) + log(2) - sin(x)/cos(y) + tan(x)*tanh(y) + abs(x)"
                   " + sign(y) + min(x, y) + max(x, 1, y) + x**2 - +y", names)
    assert e.free_symbols == {x, y}
    assert parse_expr("0.072", {}) == sp.Rational(72, 1000)       # exact, not a float
    assert parse_expr("1.287e12", {}) == sp.Integer(1287000000000)
    assert parse_expr("2**-2", {}) == sp.Rational(1, 4)


def test_exponent_with_a_huge_exact_denominator_is_used_as_a_double():
    """Fuzz-found (-m slow): (x/232)**(-179/-6.835e16) as an exact rational exponent made
    SymPy extract exact roots of 232 without bound (MemoryError). The exponent, whose
    denominator is over budgets.MAX_EXPONENT_DENOMINATOR, is used as a double; simple
    fractions stay exact."""
    import sympy as sp

    from smcgen.budgets import MAX_EXPONENT_DENOMINATOR
    from smcgen.model.expr import parse_expr
    x = sp.Symbol("x", real=True)
    e = parse_expr("((x)/(232))**((-179)/(-6.835089780285956e+16))", {"x": x})
    (p,) = [a for a in sp.preorder_traversal(e) if isinstance(a, sp.Pow)]
    assert p.exp.is_Float and float(p.exp) == 179 / 6.835089780285956e16
    assert parse_expr("x**(1/3)", {"x": x}) == x ** sp.Rational(1, 3)
    assert MAX_EXPONENT_DENOMINATOR >= 1000
