"""For relative degree ρ ≥ 2 the equivalent control includes Σ c_i L_f^i h (issue 11).

On tanks_rd3 (ρ = 3) the sliding variable is δ = c_0 σ + c_1 e + c_2 ė + ë with
e = h3 − r. Its derivative is c_0 e + c_1 ė + c_2 ë + L_f³ h + a u; the law's u cancels all
but v = −k̂ δ − sat(δ/β)(f_max + κ|δ|)/b_min only if its b holds c_1 L_f h + c_2 L_f² h as well
as L_f³ h. Here δ is recomputed from the true state of a hand-written NumPy plant
(tests/numpy_plants.py; ė and ë from its right-hand side and a central-difference
gradient), and along the closed loop δ_{k+1} − δ_k must be T_s v_k up to the O(T_s²) of the
sampling, far below the c_1 L_f h + c_2 L_f² h that a law without those terms would leave.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from numpy_plants import Tanks, jacobian, simulate

from smcgen.pipeline import load_model, synthesize
from smcgen.runtime.reference import make_reference


def test_sliding_variable_follows_the_reaching_law():
    # on exact measurements (the model's default filter, for its sensor_noise, is off here)
    law = synthesize(load_model(MODELS / "tanks_rd3.yaml"), {"measurement_filter": None})
    c, (c1, c2, c3) = law.constants, law.settings["sliding"]["c"]
    assert c3 == 1.0 and law.int_constants["USE_PRED"] == 0
    plant = Tanks()
    xop = np.array(plant.x_op)
    ref = make_reference(law)
    seen = []
    simulate(plant, ref, 300.0, x0=[xop[0], xop[1], xop[2] - 2.0], substeps=4,
             before_step=lambda k, x: seen.append((x.copy(), ref.sigma, ref.k_hat)))
    delta, v, extra = [], [], []
    for x, sigma, k_hat in seen:
        lf = plant.rhs(x, 0.0)[2]                                   # L_f h (L_g h = 0)
        lf2 = jacobian(lambda z: plant.rhs(z, 0.0)[2], x)[0] @ plant.rhs(x, 0.0)   # L_f² h
        d = c["CI"] * sigma + c1 * (x[2] - xop[2]) + c2 * lf + lf2
        sat = max(-1.0, min(1.0, d / c["BETA"]))
        delta.append(d)
        v.append(-k_hat * d - sat * (c["FMAX"] + c["KAPPA"] * abs(d)) / c["BMIN"])
        extra.append(c1 * lf + c2 * lf2)
    delta, v, extra = np.array(delta), np.array(v), np.array(extra)
    ts = c["TS"]
    step = ts * np.max(np.abs(v))
    residual = np.max(np.abs(delta[1:] - delta[:-1] - ts * v[:-1]))
    # measured: residual 2.8e-7, T_s max|v| 5.3e-5, T_s max|c_1 L_f h + c_2 L_f² h| 2.9e-5
    assert residual < 0.02 * step
    assert ts * np.max(np.abs(extra)) > 0.3 * step          # the test can tell the difference
    # and δ is the law's own: the reference reports the same at the last step
    assert ref.delta == pytest.approx(delta[-1], rel=1e-5, abs=1e-12)
