"""The design of ``nmp_smc`` on chemostat_nmp, checked independently (issue 11).

Everything is linearized numerically here: A, B, C from central differences of a
hand-written NumPy chemostat (tests/numpy_plants.py), C_e from central differences of the
law's δ output h_e(x) at the operating point, zeros from scipy.signal.ss2tf (the
numerator of C (sI − A)⁻¹ B = C adj(sI − A) B / det(sI − A)). The checks:

* the zero of h_e is the desired zero the law reports;
* the RHP zero of y = X is the analytic −D + μ'(S) X m/D (docs/models.md) and the desired
  zero is its mirror image scaled by 1.5⁻² (the nearer scales 1, 1.5, 1/1.5, 1.5² leave
  L_g h_e changing sign, so synthesis with them given must fail);
* L_g h_e = ∇h_e · g keeps one sign on a 41 × 41 grid over the region, g(x) = ∂f/∂D
  written by hand;
* g_s = ∇h_e·A⁻¹B / C·A⁻¹B, and k_I = 0.3 min(RHP zero, |assigned zero|), K_o = k_I g_s;
* in closed loop under μ_max −10 % the outer loop removes the offset that the inner loop
  alone leaves.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from numpy_plants import Chemostat, jacobian, linearization, simulate, zeros_of

from smcgen.errors import SynthesisError
from smcgen.pipeline import analyze, load_model, synthesize
from smcgen.runtime.reference import make_reference

PLANT = Chemostat()
XOP = np.array(PLANT.x_op)


@functools.cache
def analysis():
    return analyze(load_model(MODELS / "chemostat_nmp.yaml"))


@functools.cache
def law():
    return synthesize(analysis())


@functools.cache
def law_outputs():
    """(h_e, L_g h_e) of the law as functions of the absolute state."""
    fl = law().functions["law"]
    fn = sp.lambdify([list(fl.inputs[0]), list(fl.inputs[1])], list(fl.outputs), "math")
    return (lambda x: fn(list(np.asarray(x, float) - XOP), [1.0])[0],
            lambda x: fn(list(np.asarray(x, float) - XOP), [1.0])[1])


def c_e(x=XOP) -> np.ndarray:
    return jacobian(law_outputs()[0], x)


def rhp_zero_analytic() -> float:
    p, d = PLANT, PLANT.u_op
    s, bx = p.x_op[1], p.x_op[0]
    mu_prime = p.mu_max * p.Ks / (p.Ks + s) ** 2
    return -d + mu_prime * bx * p.m / d


def test_the_process_output_has_the_documented_rhp_zero():
    A, B, C = linearization(PLANT)
    z = zeros_of(A, B, C)
    assert z.shape == (1,)
    assert z[0].real == pytest.approx(rhp_zero_analytic(), rel=1e-7)
    assert rhp_zero_analytic() == pytest.approx(0.9760870, rel=1e-6)
    assert law().scheme == "nmp_smc"


def test_the_zero_of_h_e_is_the_desired_zero():
    A, B, _ = linearization(PLANT)
    z_e = zeros_of(A, B, c_e())
    desired = [complex(re, im) for re, im in law().settings["nmp"]["desired_zeros"]]
    assert len(z_e) == len(desired) == 1
    assert z_e[0].real == pytest.approx(desired[0].real, rel=1e-6)
    assert abs(z_e[0].imag) < 1e-9 and desired[0].imag == 0.0
    # the rule: the mirrored RHP zero, scaled by 1.5^-2
    assert desired[0].real == pytest.approx(-rhp_zero_analytic() / 1.5 ** 2, rel=1e-9)


@pytest.mark.parametrize("scale", [1.0, 1.5, 1 / 1.5, 1.5 ** 2])
def test_nearer_desired_zeros_leave_lg_he_changing_sign(scale):
    zero = -rhp_zero_analytic() * scale
    with pytest.raises(SynthesisError, match="changes sign"):
        synthesize(analysis(), {"nmp": {"zeros": [zero]}})


def test_the_chosen_zero_given_explicitly_reproduces_the_design():
    zero = law().settings["nmp"]["desired_zeros"][0][0]
    given = synthesize(analysis(), {"nmp": {"zeros": [zero]}})
    assert given.settings["nmp"]["epsilon"] == pytest.approx(law().settings["nmp"]["epsilon"],
                                                             rel=1e-9)
    assert given.settings["nmp"]["zeros_rule"] == "as given"


def test_lg_he_keeps_one_sign_over_the_region():
    he, lg_law = law_outputs()
    (x_lo, x_hi), (s_lo, s_hi) = PLANT.region["X"], PLANT.region["S"]
    values = []
    for bx in np.linspace(x_lo, x_hi, 41):
        for s in np.linspace(s_lo, s_hi, 41):
            x = np.array([bx, s])
            lg = float(jacobian(he, x)[0] @ PLANT.g(x))        # ∇h_e · ∂f/∂D
            assert lg_law(x) == pytest.approx(lg, rel=1e-6)     # the law's a = L_g h_e
            values.append(lg)
    values = np.array(values)
    assert np.all(values > 0.0)
    assert law().constants["ASIGN"] == 1.0
    lo, hi = law().settings["nmp"]["lg_he_range"]
    # measured: 0.8128 .. 25.53 here and in the law's report (both have the corners)
    assert values.min() == pytest.approx(lo, rel=1e-3)
    assert values.max() == pytest.approx(hi, rel=1e-3)


def test_static_gain_and_outer_gain():
    A, B, C = linearization(PLANT)
    dx = np.linalg.solve(A, B)
    g_s = float((c_e() @ dx)[0, 0] / (C @ dx)[0, 0])
    c = law().constants
    nmp = law().settings["nmp"]
    assert c["GS"] == pytest.approx(g_s, rel=1e-7)
    assert nmp["static_gain"] == pytest.approx(g_s, rel=1e-7)
    assert g_s == pytest.approx(1.0, rel=1e-7)      # Ψ vanishes on the equilibrium curve
    z_rhp = zeros_of(A, B, C)[0].real
    z_e = zeros_of(A, B, c_e())[0].real
    k_i = 0.3 * min(z_rhp, abs(z_e))
    assert k_i == pytest.approx(0.3 * 0.4338164, rel=1e-6)   # the assigned zero is slower
    assert nmp["outer_gain"] == pytest.approx(k_i, rel=1e-6)
    assert c["KO"] == pytest.approx(k_i * g_s, rel=1e-6)


def test_the_outer_loop_removes_the_offset_of_a_growth_rate_error():
    """μ_max −10 % (the model's growth_rate_error scenario), start X_op − 0.3 g/L, 40 h.
    Measured: final error 3.8e-4 g/L with the outer loop, 1.04e-2 g/L with it switched off
    (outer_gain 1e-9 1/h)."""
    e_mu = dict(load_model(MODELS / "chemostat_nmp.yaml")
                .scenarios["growth_rate_error"]["plant"])["e_mu"]
    plant = Chemostat(e_mu=e_mu)
    x0 = [XOP[0] - 0.3, XOP[1]]
    _, X, _ = simulate(plant, make_reference(law()), 40.0, x0=x0, substeps=2)
    off = synthesize(analysis(), {"nmp": {"outer_gain": 1e-9}})
    _, X0, _ = simulate(plant, make_reference(off), 40.0, x0=x0, substeps=2)
    assert abs(X[-1, 0] - XOP[0]) < 2e-3
    assert abs(X0[-1, 0] - XOP[0]) > 5e-3
