"""η of the normal form (issue 11, item 7.5): a hand-given η may use parameters (taken at
their nominal values, as in the f and g it is checked against), and a minimum-phase output
whose η is neither given nor found falls back to the local zero dynamics of the
linearization, with a note.

The process: dx1/dt = -2 x1 + (1 + k x1) u, dx2/dt = -x2 + x1 + u, y = x2, k = 1/2. By
hand: A = [[-2, 0], [1, -1]], B = (1, 1), C = (0, 1), so
G(s) = (s + 3)/((s + 1)(s + 2)): one zero at -3, minimum phase, relative degree 1. g is
state dependent with no zero entry, so no state is an η; the exact one solves
(1 + k x1) ∂η/∂x1 + ∂η/∂x2 = 0: η = log(1 + k x1)/k - x2.
"""
from __future__ import annotations

import numpy as np
import pytest

from smcgen.errors import AnalysisError
from smcgen.model.loader import load_model_text
from smcgen.pipeline import analyze

BASE = """smcgen: 1
name: fb
parameters: {k: 0.5}
states: {x1: 0, x2: 0}
input: {u: 0}
output: x2
ETA
dynamics:
  x1: -2*x1 + (1 + k*x1)*u
  x2: -x2 + X1TERM + u
"""


def _model(eta: str = "", x1term: str = "x1"):
    return load_model_text(BASE.replace("ETA", eta).replace("X1TERM", x1term), "fb.yaml")


def test_a_given_eta_with_a_parameter_is_accepted():
    an = analyze(_model("normal_form: {eta: [log(1 + k*x1)/k - x2]}"))
    nf = an.normal_form
    assert nf.eta_source == "given"
    assert an.minimum_phase
    np.testing.assert_allclose(np.real(nf.zd_eigenvalues), [-3.0], atol=1e-9)
    assert not any("linearization zeros" in n for n in an.notes)


def test_a_given_eta_with_a_parameter_is_still_checked():
    # k*x1 - x2: L_g η = k (1 + k x1) - 1, not zero
    with pytest.raises(AnalysisError, match=r"normal_form\.eta\[0\].*does not satisfy L_g η = 0"):
        analyze(_model("normal_form: {eta: [k*x1 - x2]}"))


def test_no_eta_falls_back_to_the_linearized_zero_dynamics():
    an = analyze(_model())
    nf = an.normal_form
    assert an.minimum_phase
    assert nf.eta_source == "linearized"
    # η = w·x with w·g(0) = 0, g(0) = (1, 1): a multiple of x1 - x2
    w = [float(nf.eta[0].diff(x)) for x in an.model.state_space.x]
    assert w[0] == pytest.approx(-w[1]) and w[0] != 0
    np.testing.assert_allclose(np.real(nf.zd_eigenvalues), [-3.0], atol=1e-9)
    assert nf.zero_dynamics is None            # no nonlinear q(0, η) is claimed
    (note,) = [n for n in an.notes if "local ones at the operating point" in n]
    assert "linearization zeros" in note and "normal_form: {eta" in note
    # the controller laws need only ξ: synthesis goes on
    assert nf.a is not None


def test_a_non_minimum_phase_output_without_eta_is_unchanged():
    # x2' = -x2 - 3 x1 + u: G(s) = (s - 1)/((s + 1)(s + 2)), a zero at +1
    an = analyze(_model(x1term="-3*x1"))
    assert not an.minimum_phase and an.normal_form is None
    assert any("normal form of the (non-minimum-phase) output not computed" in n
               for n in an.notes)
