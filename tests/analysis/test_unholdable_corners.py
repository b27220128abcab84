"""The analysis says at which corners of the uncertain box no input within the limits can
hold the output at its operating value.

cstr_unstable with the coolant limited to T_c ∈ [290, 310] K (±10 K): fouling (UA −20 %)
with faster kinetics (k0 +10 %) needs a colder jacket than 290 K to hold T = 350 K. The input
the note gives is checked against SciPy's fsolve on the same uncertain plant (an independent
solver), and the shipped limits (±30 K) hold every corner (no note).
"""
from __future__ import annotations

import re

import numpy as np
import sympy as sp
from conftest import MODELS
from scipy.optimize import fsolve

from smcgen.analysis import analyze_model, nominal_dynamics
from smcgen.model import load_model_text

TEXT = (MODELS / "cstr_unstable.yaml").read_text()


def _notes(text):
    model = load_model_text(text)
    return model, [n for n in analyze_model(model).notes if "uncertain corner" in n]


def test_the_shipped_limits_hold_every_corner():
    assert _notes(TEXT)[1] == []


def test_a_corner_beyond_the_limits_is_named_with_its_input():
    model, notes = _notes(TEXT.replace("input_limits: [-30, 30]", "input_limits: [-10, 10]"))
    hit = [n for n in notes if "e_UA = -0.2, e_k0 = 0.1" in n]
    assert len(hit) == 1 and "outside its limits [290, 310]" in hit[0]
    need = float(re.search(r"needs the input Tc = ([-0-9.e]+)", hit[0]).group(1))
    assert need < 290.0
    # the same equilibrium by fsolve: f + Δf + (g + Δg) u = 0 with T at its operating value
    f, g, df, dg, h = nominal_dynamics(model)
    ss = model.state_space
    x, u = list(ss.x), sp.Symbol("u")
    corner = {model.symbols["e_UA"]: -0.2, model.symbols["e_k0"]: 0.1}
    eqs = [(fi + dfi + (gi + dgi) * u).xreplace(corner) for fi, gi, dfi, dgi in
           zip(f, g, df, dg)] + [h]
    fun = sp.lambdify([x + [u]], eqs, "numpy")
    sol = fsolve(lambda z: np.asarray(fun(list(z)), float), np.zeros(len(x) + 1))
    assert np.max(np.abs(fun(list(sol)))) < 1e-9
    u_op = ss.operating_point[ss.input]
    assert abs((u_op + sol[-1]) - need) <= 5e-4 * 1.0001    # the note prints 6 digits
