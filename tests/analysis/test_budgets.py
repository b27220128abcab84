"""The budgets of smcgen.budgets (issue #9, item 5): each ends a too-large input in a clear,
located error within a few seconds, and every shipped model is far inside all of them."""
from __future__ import annotations

import json
import re
import time

import pytest
import sympy as sp
from conftest import MODELS, ROOT

from smcgen import budgets
from smcgen.analysis.lie import lie_derivative
from smcgen.analysis.steady import refine_steady_state
from smcgen.budgets import BudgetExceeded
from smcgen.errors import AnalysisError, ModelError
from smcgen.model.loader import load_model, load_model_text
from smcgen.pipeline import analyze
from smcgen.symbolic import (
    Undecidable,
    bounded_expand,
    expansion_size,
    expression_size,
    float_value,
    vanishes,
)

SHIPPED = sorted(MODELS.glob("*.yaml"))
BUDGET_NAMES = [n for n in budgets.__all__ if n.isupper()]

HEAD = "smcgen: 1\nname: m\nstates: {x: 2.0}\ninput: {u: 0}\noutput: x\n"


def _refused(text: str, *fragments, error=ModelError, seconds: float = 5.0) -> str:
    start = time.perf_counter()
    with pytest.raises(error) as info:
        analyze(load_model_text(text, "m.yaml"))
    assert time.perf_counter() - start < seconds
    for f in fragments:
        assert f in str(info.value), str(info.value)
    return str(info.value)


def test_every_budget_is_documented_in_the_module_and_in_docs():
    doc = budgets.__doc__
    page = (ROOT / "docs" / "budgets.md").read_text()
    for name in BUDGET_NAMES:
        assert re.search(rf"^{name}$", doc, re.M), name
        assert name in page, name
        assert isinstance(getattr(budgets, name), (int, float))


def test_budget_error_is_an_analysis_error_so_the_cli_exits_2():
    assert issubclass(BudgetExceeded, AnalysisError)


def test_parameter_as_exponent_is_checked_like_a_literal():
    _refused(HEAD + "parameters: {n: 1e9, m: 2**n}\ndynamics: {x: -x + x_op + u}\n",
             "parameters.m", "exponent 1e+09 is larger than 100")
    msg = _refused(HEAD + "parameters: {n: 1e9}\ndynamics: {x: -(x - x_op) + u + x**n}\n",
                   "dynamics.x", "MAX_EXPONENT")
    assert msg.startswith("m.yaml:")
    # within the budget it is an ordinary model
    load_model_text(HEAD + "parameters: {n: 3}\ndynamics: {x: -(x - x_op) + u + "
                           "1e-9*(x - x_op)**n}\n")


def test_let_chain_that_doubles_is_refused_at_the_helper_that_crosses_the_budget():
    lets = "".join(f"  a{i}: a{i - 1}*x + a{i - 1}\n" for i in range(1, 40))
    msg = _refused(HEAD + "let:\n  a0: x - x_op\n" + lets + "dynamics: {x: -(x - x_op) + u"
                   " + 1e-9*a39}\n", "MAX_EXPR_NODES")
    k = int(re.search(r"let\.a(\d+)", msg).group(1))
    # the tree roughly doubles per helper: the first one over the budget is named
    assert 2 ** (k - 1) <= budgets.MAX_EXPR_NODES < 2 ** (k + 3)


def test_nested_powers_of_sums_are_refused_by_degree():
    lets = "let:\n  a1: x - x_op\n  a2: (a1 + 1)**50\n  a3: (a2 - 1)**50\n"
    _refused(HEAD + lets + "dynamics: {x: -(x - x_op) + u + 1e-9*a3}\n", "let.a3",
             "MAX_DEGREE", "degree 2 500")


def test_large_power_of_a_sum_is_not_expanded():
    x, y, z = sp.symbols("x y z")
    big = (x + y + z + 1) ** 100
    assert expansion_size(big) == 176851          # C(103, 3): the multinomial count
    with pytest.raises(BudgetExceeded, match="MAX_EXPANDED_TERMS"):
        bounded_expand(big, "the balance")
    small = (x + y + 1) ** 5
    assert len(sp.expand(small).args) <= expansion_size(small)
    # a model with it loads and is analysed in bounded time
    text = ("smcgen: 1\nname: m\nstates: {x: 0, y: 0, z: 0}\ninput: {u: 0}\noutput: x\n"
            "dynamics: {x: -x + u + 1e-9*((x + y + z + 1)**100 - 1), y: -y, z: -z}\n"
            "equilibrium_tolerance: 1.0e-6\n")
    start = time.perf_counter()
    assert analyze(load_model_text(text)).relative_degree == 1
    assert time.perf_counter() - start < 10


def test_expression_size_counts_helpers_at_every_use():
    x = sp.Symbol("x")
    a = x + 1
    for _ in range(30):
        a = a * x + a                    # a DAG of 30 levels, a tree of ~2**30 nodes
    size = expression_size(a)
    assert size.nodes > 2 ** 30 and size.depth > 30


def test_vanishes_does_not_simplify_large_expressions(monkeypatch):
    x = sp.Symbol("x", real=True)
    zero = sum((sp.sin(x + k) ** 2 + sp.cos(x + k) ** 2 - 1) for k in range(200))
    assert expression_size(zero).nodes > budgets.MAX_SIMPLIFY_NODES
    called = []
    monkeypatch.setattr(sp, "simplify", lambda e, *a, **k: called.append(e) or e)
    with pytest.raises(Undecidable, match="too large for simplification"):
        vanishes(zero)
    assert not called
    # a small one is still proved zero
    monkeypatch.undo()
    assert vanishes(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)


def test_overflowing_intermediate_values_are_not_evaluated_exactly():
    x = sp.Symbol("x")
    with pytest.raises(OverflowError):
        float_value(sp.exp(sp.exp(sp.exp(x))), {x: 10})
    text = ("smcgen: 1\nname: m\nstates: {x: 10.0}\ninput: {u: 0}\noutput: x\n"
            "dynamics: {x: -(x - x_op) + u + 1e-300*exp(exp(exp(x)))}\n")
    _refused(text, "dynamics.x", "outside the range of a double")


def test_lie_derivatives_over_budget_end_the_analysis(monkeypatch):
    monkeypatch.setattr(budgets, "MAX_DERIVED_NODES", 20)
    text = ("smcgen: 1\nname: m\nstates: {x1: 0, x2: 0, x3: 0}\ninput: {u: 0}\noutput: x1\n"
            "dynamics: {x1: -x1 + tanh(x2)*exp(x1), x2: -x2 + sin(x3)*x1, x3: -x3 + u}\n")
    _refused(text, "MAX_DERIVED_NODES", "L_", error=AnalysisError)


def test_too_many_states_or_uncertain_corners():
    n = budgets.MAX_STATES + 1                   # nonlinear: the symbolic budget
    states = ", ".join(f"x{i}: 0" for i in range(n))
    dyn = ", ".join(f"x{i}: -x{i} - x{i}**3" + (" + u" if i == 0 else "") for i in range(n))
    _refused(f"smcgen: 1\nname: m\nstates: {{{states}}}\ninput: {{u: 0}}\noutput: x0\n"
             f"dynamics: {{{dyn}}}\n", "MAX_STATES", error=AnalysisError)
    n = budgets.MAX_LINEAR_STATES + 1            # affine: the numeric path's budget
    states = ", ".join(f"x{i}: 0" for i in range(n))
    dyn = ", ".join(f"x{i}: -x{i}" + (" + u" if i == 0 else "") for i in range(n))
    _refused(f"smcgen: 1\nname: m\nstates: {{{states}}}\ninput: {{u: 0}}\noutput: x0\n"
             f"dynamics: {{{dyn}}}\n", "MAX_LINEAR_STATES", error=AnalysisError)
    k = budgets.MAX_UNCERTAIN_CORNERS.bit_length()       # 2**k corners > the budget
    unc = ", ".join(f"e{i}: {{nominal: 0, range: [-1, 1]}}" for i in range(k))
    _refused(HEAD + f"uncertain: {{{unc}}}\ndynamics: {{x: -(x - x_op) + u}}\n",
             "MAX_UNCERTAIN_CORNERS", error=AnalysisError)


def test_singular_jacobian_at_the_operating_point_is_an_analysis_error():
    text = ("smcgen: 1\nname: tank\nparameters: {k: 0.5}\nstates: {h: 0.0}\ninput: {q: 0.0}\n"
            "output: h\ndynamics: {h: q - k*sqrt(h)}\n")
    _refused(text, "Jacobian", "not a finite real number", error=AnalysisError)


@pytest.mark.parametrize("h, q, k", [(1e-6, 1.0, 0.5), (4.0, 1e300, 0.5), (4.0, 1.0, 1e-300),
                                     (4.0, 1e-30, 1e-30), (0.01, 1.0, 0.5)])
def test_square_root_tank_steady_state_ends(h, q, k):
    text = (f"smcgen: 1\nname: tank\nparameters: {{k: {k}}}\nstates: {{h: {h}}}\n"
            f"input: {{q: {q}}}\noutput: h\nequilibrium_tolerance: 1e300\n"
            "dynamics: {h: q - k*sqrt(h)}\n")
    start = time.perf_counter()
    an = analyze(load_model_text(text))
    assert time.perf_counter() - start < 5
    if an.steady_state is not None:           # then it is a steady state: q = k sqrt(h)
        hs = an.steady_state["h"]
        assert abs(q - k * hs ** 0.5) <= 1e-9 * max(q, 1.0)
    else:
        assert any("could not be refined" in n for n in an.notes)


def test_newton_refinement_finds_the_tank_level():
    x = sp.Symbol("x", real=True)
    # q = 1, k = 0.5: the steady level is 4; the model is written around 3.9
    dev = refine_steady_state([1 - sp.Rational(1, 2) * sp.sqrt(x + sp.Rational(39, 10))], [x])
    assert abs(float(dev[0]) - 0.1) < 1e-15
    # no root: bounded, None
    assert refine_steady_state([sp.exp(x) + 1], [x]) is None


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_models_are_far_inside_the_budgets(path):
    model = load_model(path)
    ss = model.state_space
    if ss is None:
        return
    assert len(ss.states) * 5 <= budgets.MAX_STATES
    exprs = [sp.sympify(e) for e in (*ss.f, *ss.g, ss.h)]
    for e in exprs:
        s = expression_size(e)
        assert s.nodes * 10 <= budgets.MAX_EXPR_NODES
        assert s.depth * 5 <= budgets.MAX_EXPR_DEPTH
        assert s.degree * 10 <= budgets.MAX_DEGREE
    lf = sp.sympify(ss.h)
    for _ in range(len(ss.states) + 1):
        lf = lie_derivative(lf, [sp.sympify(e) for e in ss.f], ss.x)
        assert expression_size(lf).nodes * 10 <= budgets.MAX_DERIVED_NODES
    an = analyze(model)
    json.dumps(an.notes)
