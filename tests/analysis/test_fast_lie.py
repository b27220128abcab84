"""The memoized derivative and substitution (smcgen.analysis.derivative) against SymPy's own.

The analysis prints and emits the Lie derivatives, so the fast path must give the very
expressions ``sympy.diff`` and ``xreplace`` give (node for node, ``srepr``), not only
equal values: on every shipped state-space model and test-corpus model that loads, on
random expressions, and on the CSTR chain of benchmarks/bench_analysis_scaling.py, whose
relative degree is its length.
"""
from __future__ import annotations

import math
import random
import sys

import pytest
import sympy as sp
from conftest import MODELS, ROOT

from smcgen import budgets
from smcgen.analysis import nominal_dynamics
from smcgen.analysis.derivative import Differentiator, Substitution, sympy_reference
from smcgen.analysis.lie import lie_derivative, relative_degree
from smcgen.errors import SmcgenError
from smcgen.model import load_model, load_model_text

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_analysis_scaling import cstr_chain_yaml  # noqa: E402  (the benchmark's chain)

CORPUS = sorted((ROOT / "tests" / "corpus" / "fuzz").glob("*.yaml"))
FILES = sorted(MODELS.glob("*.yaml")) + CORPUS + [ROOT / "tests" / "models" / "guard_test.yaml"]


def _same(a, b) -> bool:
    return a == b and sp.srepr(a) == sp.srepr(b)


def _dynamics(path):
    try:
        model = load_model(path)
    except SmcgenError:
        return None                     # the corpus files that the loader refuses
    if model.state_space is None:
        return None
    f, g, df, dg, h = nominal_dynamics(model)
    return model.state_space.x, f, g, df, dg, h


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_lie_chain_is_sympys_node_for_node(path):
    dyn = _dynamics(path)
    if dyn is None:
        pytest.skip("not a loadable state-space model")
    x, f, g, df, dg, h = dyn
    d = Differentiator()
    mine, ref = [h], [h]
    for _ in range(min(len(x), 2) + 1):
        for field in (g, df, dg):
            assert _same(lie_derivative(mine[-1], field, x, d),
                         sp.Add(*[sp.diff(ref[-1], xi) * fi for xi, fi in zip(x, field)]))
        mine.append(lie_derivative(mine[-1], f, x, d))
        ref.append(sp.Add(*[sp.diff(ref[-1], xi) * fi for xi, fi in zip(x, f)]))
        assert _same(mine[-1], ref[-1])
        if len(sp.srepr(ref[-1])) > 20000:
            break
    for fi in f:
        for xi in x:
            assert _same(d.diff(fi, xi), sp.diff(fi, xi))
    at0 = {xi: sp.Integer(0) for xi in x}
    for e in mine:
        assert _same(d.at(e, at0), e.xreplace(at0))


_X = sp.symbols("x1:4", real=True)
_P = sp.Symbol("p", positive=True)


def _random_expr(rng: random.Random, depth: int):
    if depth == 0 or rng.random() < 0.2:
        return rng.choice([*_X, _P, sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)),
                           sp.Float(rng.uniform(-3, 3)), sp.pi])
    kind = rng.choice(["add", "mul", "pow", "ipow", "exp", "log", "sin", "cos", "tan",
                       "tanh", "abs", "sign", "max", "sqrt", "div"])
    a = _random_expr(rng, depth - 1)
    b = _random_expr(rng, depth - 1)
    make = {"add": lambda: a + b, "mul": lambda: a * b, "pow": lambda: a**b,
            "ipow": lambda: a**rng.randint(2, 4), "exp": lambda: sp.exp(a),
            "log": lambda: sp.log(a), "sin": lambda: sp.sin(a), "cos": lambda: sp.cos(a),
            "tan": lambda: sp.tan(a), "tanh": lambda: sp.tanh(a), "abs": lambda: sp.Abs(a),
            "sign": lambda: sp.sign(a), "max": lambda: sp.Max(a, b),
            "sqrt": lambda: sp.sqrt(a), "div": lambda: a / b}[kind]
    try:
        return make()
    except (ValueError, TypeError, ZeroDivisionError):
        return a                         # e.g. max() of a complex constant


@pytest.mark.parametrize("seed", range(40))
def test_random_expressions_differentiate_as_sympy(seed):
    rng = random.Random(seed)
    d = Differentiator()
    field = [_random_expr(rng, 2) for _ in _X]
    for _ in range(3):
        e = _random_expr(rng, 4)
        for v in (*_X, _P):
            assert _same(d.diff(e, v), sp.diff(e, v))
        assert _same(lie_derivative(e, field, _X, d),
                     sp.Add(*[sp.diff(e, xi) * fi for xi, fi in zip(_X, field)]))
        rule = {_X[0]: sp.Integer(0), _P: sp.Rational(1, 3)}
        assert _same(Substitution(rule)(e), e.xreplace(rule))


def test_finite_is_never_claimed_for_a_possibly_infinite_factor():
    d = Differentiator()
    x = sp.Symbol("x", real=True)
    y = sp.Symbol("y")                       # no assumptions: may be infinite
    assert d.finite((x + 1)**3 * sp.exp(x))
    assert not d.finite(1 / x)
    assert not d.finite(y)
    assert not d.finite(sp.tan(x))
    # Mul(oo-able, 0) is not 0 for SymPy: the product rule must keep asking there
    e = y * sp.sin(x)
    assert _same(d.diff(e, x), sp.diff(e, x))


def test_reference_switch_uses_sympy():
    with sympy_reference():
        assert Differentiator().reference
    assert not Differentiator().reference


def test_cstr_chain_of_ten_has_relative_degree_ten(monkeypatch):
    # L_f^10 h has 440 206 tree nodes: over the shipped MAX_DERIVED_NODES (100 000)
    monkeypatch.setattr(budgets, "MAX_DERIVED_NODES", 10**6)
    model = load_model_text(cstr_chain_yaml(10))
    f, g, _, _, h = nominal_dynamics(model)
    x = model.state_space.x
    at0 = {xi: sp.Integer(0) for xi in x}
    rd = relative_degree(h, f, g, x, {}, at0)
    assert rd.rho == 10
    assert math.isclose(rd.lg_at_op, 0.5**10, rel_tol=1e-12)   # D^10, g = (D, 0, ...)


def test_cstr_chain_matches_the_reference_path():
    model = load_model_text(cstr_chain_yaml(5))
    f, g, _, _, h = nominal_dynamics(model)
    x = model.state_space.x
    at0 = {xi: sp.Integer(0) for xi in x}
    fast = relative_degree(h, f, g, x, {}, at0)
    with sympy_reference():
        ref = relative_degree(h, f, g, x, {}, at0)
    assert fast.rho == ref.rho == 5
    assert all(_same(a, b) for a, b in zip(fast.lf, ref.lf))
    assert _same(fast.lg, ref.lg)
