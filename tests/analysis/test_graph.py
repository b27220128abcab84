"""The Lie chain as a CasADi expression graph (smcgen.analysis.graph, decision 92).

Cross-checks against the independent SymPy path: the graph's derivatives (forward-mode AD)
equal SymPy's symbolic ones at random points on every shipped state-space model; an analysis
forced onto the graph from the first derivative (SYMPY_CHAIN_NODES = 0) reaches the same
relative degrees, matching, gain at the operating point and zero dynamics as the default
SymPy analysis, and the same control law; the identity test's three outcomes on cases whose
answer is known; the 10-tank CSTR chain, refused before, analysed under the shipped budgets
with L_g L_f^9 h = D^10 (the one path from the input to the output, g = (D, 0, …, 0)).
"""
from __future__ import annotations

import math
import random
import sys

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, ROOT, SHIPPED, same_roots

from smcgen import budgets
from smcgen.analysis import analyze_model, nominal_dynamics
from smcgen.analysis.derivative import Differentiator, Substitution
from smcgen.analysis.graph import GraphExpr, LieGraph
from smcgen.analysis.lie import lie_derivative
from smcgen.budgets import BudgetExceeded
from smcgen.codegen.emit import law_hash
from smcgen.ir import ProcessKind
from smcgen.model import load_model, load_model_text
from smcgen.pipeline import synthesize

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_analysis_scaling import cstr_chain_yaml  # noqa: E402  (the benchmark's chain)


def _state_space(name):
    model = load_model(MODELS / f"{name}.yaml")
    return model if model.kind is ProcessKind.STATE_SPACE else None


STATE_SPACE = [n for n in SHIPPED if _state_space(n) is not None]


def _point(model, rng) -> dict:
    """A random deviation state inside the region (±10 % of the operating point outside
    it) and random uncertain parameters inside their boxes."""
    ss = model.state_space
    pt = {}
    for name, xs in zip(ss.states, ss.x):
        op = ss.operating_point[name]
        lo, hi = model.region.get(name, (op - 0.1 * max(abs(op), 1), op + 0.1 * max(abs(op), 1)))
        pt[xs] = rng.uniform(lo, hi) - op
    for k, p in model.uncertain.items():
        pt[model.symbols[k]] = rng.uniform(p.low, p.high)
    return pt


@pytest.mark.parametrize("name", STATE_SPACE)
def test_graph_derivatives_equal_sympys(name):
    model = _state_space(name)
    f, g, df, dg, h = nominal_dynamics(model)
    x = model.state_space.x
    graph = LieGraph(h, {"f": f, "g": g, "Δf": df, "Δg": dg}, x)
    if not graph.available():
        pytest.skip("a function outside CasADi's: the analysis stays with SymPy")
    d = Differentiator()
    rng = random.Random(7)
    points = [_point(model, rng) for _ in range(3)]
    phi_s, phi_g = h, graph.output
    for _ in range(len(x) + 1):
        for name_f, field in (("g", g), ("Δf", df), ("Δg", dg), ("f", f)):
            ls, lg = lie_derivative(phi_s, field, x, d), graph.lie(phi_g, name_f)
            for pt in points:
                exact = {k: sp.Float(v, 30) for k, v in pt.items()}
                want = complex(sp.sympify(Substitution(exact)(ls)).evalf(20))
                got = graph.value(lg, pt)
                assert abs(want.imag) < 1e-12
                assert math.isclose(got, want.real, rel_tol=1e-9, abs_tol=1e-12), (name_f, pt)
        phi_s, phi_g = ls, lg


def _facts(an) -> dict:
    nf = an.normal_form
    return {"rho": an.relative_degree, "kappa": an.kappa, "w": an.w, "matching": an.matching,
            "mp": an.minimum_phase, "eta": None if nf is None else [str(e) for e in nf.eta],
            "zd": None if nf is None else np.sort_complex(nf.zd_eigenvalues)}


@pytest.mark.parametrize("name", STATE_SPACE)
def test_analysis_on_the_graph_reaches_sympys_results(name, monkeypatch):
    model = _state_space(name)
    default = analyze_model(model)
    monkeypatch.setattr(budgets, "SYMPY_CHAIN_NODES", 0)   # the graph from L_f h on
    forced = analyze_model(model)
    if not any(isinstance(e, GraphExpr) for e in forced.lie):
        pytest.skip("no graph: a function outside CasADi's")
    a, b = _facts(default), _facts(forced)
    assert {k: v for k, v in a.items() if k != "zd"} == {k: v for k, v in b.items()
                                                         if k != "zd"}
    if a["zd"] is not None:
        assert same_roots(a["zd"], b["zd"], rtol=1e-9, atol=1e-12)
    assert math.isclose(forced.lg_at_op, default.lg_at_op, rel_tol=1e-9, abs_tol=1e-15)


@pytest.mark.parametrize("name", ["ch3_cstr", "tanks_rd3", "cstr_unstable"])
def test_the_law_is_the_same_when_the_chain_was_a_graph(name, monkeypatch):
    # the synthesis asks for the SymPy form of a GraphExpr: the expressions sympy.diff makes
    model = load_model(MODELS / f"{name}.yaml")
    want = law_hash(synthesize(analyze_model(model)))
    monkeypatch.setattr(budgets, "SYMPY_CHAIN_NODES", 0)
    an = analyze_model(model)
    assert any(isinstance(e, GraphExpr) for e in an.lie)
    assert law_hash(synthesize(an)) == want


def _graph():
    x1, x2 = sp.symbols("x1 x2", real=True)
    return LieGraph(x2, {"f": [x2, -x1], "g": [0, 1]}, [x1, x2]), x1, x2


def test_identity_test_structural_zero():
    graph, x1, x2 = _graph()
    assert graph.available()
    phi = graph.from_sympy(sp.exp(x1) * x1**3)        # no x2: L_g φ = 0 by structure
    assert graph.vanishes(graph.lie(phi, "g"), phi, "g", {}) == (True, 0.0)


def test_identity_test_proves_a_tiny_value_nonzero():
    graph, x1, x2 = _graph()
    phi = graph.from_sympy(sp.Float(1e-40) * x1 * x2)  # L_g φ = 1e-40 x1: tiny, not zero
    zero, largest = graph.vanishes(graph.lie(phi, "g"), phi, "g", {})
    assert zero is False and 0 < largest < 1e-39


def test_identity_test_leaves_cancellation_undecided():
    graph, x1, x2 = _graph()
    # sin² + cos² − 1: zero, but only after simplification (the values shrink with precision)
    phi = graph.from_sympy(x2 * (sp.sin(x1)**2 + sp.cos(x1)**2))
    expr = graph.lie(phi, "g") - 1
    assert graph.vanishes(expr, phi, "g", {})[0] is None
    # 0.1 sin x + 0.2 sin x − 0.3 sin x with the tenths rounded to doubles: a residue of
    # 5.6e-17 sin x, the same at every precision, far below the terms it comes from: not
    # taken for a non-zero value (exactly zero in SymPy's rationals)
    X = graph.X
    s = ca.sin(X[0])
    residue = 0.1 * s + 0.2 * s - 0.3 * s
    assert float(ca.Function("r", [X], [residue])([0.5, 0.0])) != 0.0
    assert graph.vanishes(residue, phi, "g", {})[0] is None


def test_cstr_chain_of_ten_under_the_shipped_budgets(monkeypatch):
    model = load_model_text(cstr_chain_yaml(10))
    an = analyze_model(model)
    assert an.relative_degree == 10
    assert math.isclose(an.lg_at_op, 0.5**10, rel_tol=1e-12)        # D^10
    assert an.minimum_phase and len(an.linearization.zeros) == 0
    last = an.lie[-1]
    assert isinstance(last, GraphExpr) and "expression graph" in str(last)
    assert last.operations < 10_000                  # the tree has 440 206 nodes
    with pytest.raises(BudgetExceeded, match=r"L_f\^10 h"):
        sp.sympify(last)                             # its SymPy tree is over budget
    # the graph's L_f^10 h at a point equals SymPy's tree evaluated there
    monkeypatch.setattr(budgets, "MAX_DERIVED_NODES", 10**6)
    tree = sp.sympify(last)
    rng = random.Random(3)
    pt = {xs: rng.uniform(-0.05, 0.05) for xs in model.state_space.x}
    want = float(Substitution({k: sp.Float(v, 30) for k, v in pt.items()})(tree))
    assert math.isclose(last.graph.value(last.sx, pt), want, rel_tol=1e-9)


def _with_controller(n: int) -> str:
    return cstr_chain_yaml(n).replace("input:", "input_limits: [0.0, 4.0]\ncontroller:\n"
                                      "  scheme: adaptive_smc\n  sample_time: 0.05\ninput:")


def test_cstr_chain_of_ten_compile_is_refused_clearly():
    # the analysis goes on as a graph; the synthesis needs the SymPy tree, which is too large
    with pytest.raises(BudgetExceeded, match=r"L_f\^10 h has 440 206 nodes"):
        synthesize(load_model_text(_with_controller(10)))


def test_report_of_a_graph_chain_prints_its_size(tmp_path, capsys):
    from smcgen.cli import main
    path = tmp_path / "chain.yaml"
    path.write_text(_with_controller(7))
    assert main(["report", str(path), "--out", str(tmp_path / "rep"), "--format", "md"]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "kept as expression graphs" in text and "L_f^6 h" in text
    assert main(["analyze", str(path)]) == 0
    assert "<L_f^6 h: an expression graph of" in capsys.readouterr().out   # in ξ
