"""Analysis rules beyond the thesis examples: given η, missing η, the vanishing rule, matching."""
from __future__ import annotations

import pytest
import sympy as sp

import smcgen
from smcgen import symbolic
from smcgen.errors import AnalysisError

# ẋ = −x + u, ż = −2z + z u, y = x: g = (1, z) is state dependent and no state has g_j ≡ 0,
# so η must be given; η = z e^{−x} satisfies L_g η = e^{−x}(−z + z) = 0.
TWO_STATE = """smcgen: 1
name: twostate
states: {x: 0, z: 0}
input: {u: 0}
output: x
dynamics:
  x: -x + u
  z: -2*z + z*u
"""


def test_missing_eta_for_minimum_phase_output_says_how_to_supply_it():
    # no η with L_g η ≡ 0 is found: the local zero dynamics at the operating point
    # (g(0) = (1, 0), so η = z, whose ż = -2z there), and a note says how to give η
    an = smcgen.analyze(smcgen.load_model_text(TWO_STATE))
    assert an.normal_form.eta_source == "linearized"
    assert an.normal_form.zd_eigenvalues[0].real == pytest.approx(-2.0, rel=1e-12)
    assert any("normal_form: {eta: [...]}" in n for n in an.notes)


def test_given_eta_is_verified_and_used():
    an = smcgen.analyze(smcgen.load_model_text(TWO_STATE + "normal_form: {eta: [z*exp(-x)]}\n"))
    assert an.normal_form.eta_source == "given"
    assert an.normal_form.zd_eigenvalues[0].real == pytest.approx(-2.0, rel=1e-12)
    assert an.minimum_phase is True


def test_wrong_eta_is_refused():
    with pytest.raises(AnalysisError, match=r"does not satisfy L_g η = 0"):
        smcgen.analyze(smcgen.load_model_text(TWO_STATE + "normal_form: {eta: [z]}\n"))


def test_eta_count_must_match():
    with pytest.raises(AnalysisError, match="needs 1"):
        smcgen.analyze(smcgen.load_model_text(TWO_STATE + "normal_form: {eta: [z, x]}\n"))


def test_relative_degree_zero_only_at_operating_point_is_reported():
    # L_g h = x: not identically zero, but zero at the operating point x = 0
    text = ("smcgen: 1\nname: m\nstates: {x: 0, z: 0}\ninput: {u: 0}\noutput: x\n"
            "dynamics:\n  x: -x + x*u + z\n  z: -z + u\n")
    an = smcgen.analyze(smcgen.load_model_text(text))
    assert an.relative_degree == 1 and an.lg_at_op == 0.0
    assert any("vanishes at the operating point" in n for n in an.notes)


def test_unmatched_uncertainty():
    # Δf enters the first state, the input only the second: κ = 1 < ρ = 2
    text = ("smcgen: 1\nname: m\nuncertain: {e: {nominal: 0.1, range: [0, 0.2]}}\n"
            "states: {x: 0, z: 0}\ninput: {u: 0}\noutput: x\n"
            "dynamics:\n  x: -x + z\n  z: -z + u\nuncertainty:\n  x: e*x\n")
    an = smcgen.analyze(smcgen.load_model_text(text))
    assert (an.relative_degree, an.kappa, an.w) == (2, 1, None)
    assert an.matching == "unmatched"


def test_undecidable_vanishing_is_an_error(monkeypatch):
    x = sp.Symbol("x", real=True)
    expr = sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1     # zero, but only simplify() proves it
    monkeypatch.setattr(symbolic.sp, "simplify", lambda e: e)
    with pytest.raises(symbolic.Undecidable):
        symbolic.vanishes(expr)


def test_vanishes_is_exact_not_approximate():
    x = sp.Symbol("x", real=True)
    assert symbolic.vanishes(sp.exp(x) * sp.exp(-x) - 1)
    assert not symbolic.vanishes(sp.Rational(1, 10**40) * x)   # tiny but not zero
