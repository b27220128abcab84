"""The defaults of the nonlinear schemes, derived from the model's scales
(smcgen/synthesis/defaults.py), recomputed independently (issue 11).

The poles come from a central-difference Jacobian of a hand-written NumPy right-hand side
of each YAML model (tests/numpy_plants.py), not from smcgen's SymPy linearization; the rule
numbers are then evaluated here from the documented rules:

* λ = min(max(3/τ_dom, 3 p_u), 1/θ, 0.1/T_s), τ_dom = 1/min|Re p| over the stable poles,
  p_u the largest unstable pole;
* the surface (s + λ)^(ρ−1) (s + λ_I), λ_I = 1/(4 (1/λ + θ)) (np.poly);
* β = max(f_max/(b_min (K − k0)), 0.005 span λ^(ρ−1)) with the layer gain
  K = min(0.5/T_s, 0.05 × half input range × |a(0)|/σ_δ), σ_δ the declared sensor noise
  through ∇δ(0) = Σ c_i C A^(i−1) and a(0) = C A^(ρ−1) B (f_max and b_min are the law's:
  their sup over the region is another test's business);
* k0 = κ = λ, γ = λ²/β², leakage λ/10, dead zone β, k_max = max(k0, 1/T_s).

Then the same CSTR written with time in seconds (every rate / 60) must give the same
controller in physical time: every rate-like constant / 60, the rest unchanged, and the
same closed-loop trajectory at the same physical times.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp
import yaml
from conftest import MODELS
from numpy_plants import Chemostat, Cstr, Tanks, jacobian, linearization, simulate

from smcgen.model.loader import load_model_text
from smcgen.pipeline import load_model, synthesize
from smcgen.runtime.reference import make_reference

#: name -> (independent plant, relative degree of the sliding output, has integral action)
CASES = {
    "cstr_unstable": (Cstr, 1, True),
    "tanks_rd3": (Tanks, 3, True),
    "chemostat_nmp": (Chemostat, 1, False),     # nmp_smc: its integral is the outer loop
}


@functools.cache
def law_of(name: str):
    return synthesize(load_model(MODELS / f"{name}.yaml"))


def _he_function(law):
    """h_e(x_abs) from the law's δ output (nmp_smc's auxiliary output), as a float function."""
    fl = law.functions["law"]
    fn = sp.lambdify([list(fl.inputs[0]), list(fl.inputs[1])], fl.outputs[0], "math")
    xop = np.array([law.operating_point[s] for s in law.states])
    return lambda x: fn(list(np.asarray(x, float) - xop), [1.0])


def expected_defaults(name: str, law) -> dict:
    """Every rule number of defaults.py, computed here (module docstring)."""
    cls, rho, integral = CASES[name]
    plant = cls()
    A, B, C = linearization(plant)
    poles = np.linalg.eigvals(A)
    stable = [-p.real for p in poles if p.real < 0]
    unstable = [p.real for p in poles if p.real > 0]
    theta, ts = plant.delay, plant.ts
    wants = [3.0 / (1.0 / min(stable))] + ([3.0 * max(unstable)] if unstable else [])
    caps = [0.1 / ts] + ([1.0 / theta] if theta > 0 else [])
    lam = min(max(wants), min(caps))
    lam_i = 1.0 / (4.0 * (1.0 / lam + theta))
    if integral:
        poly = np.poly([-lam] * (rho - 1) + [-lam_i])        # s^ρ + ... + c_0
        c_all = poly[::-1]                                    # c_0, c_1, ..., c_ρ = 1
        c0, c = c_all[0], c_all[1:]
    else:
        c0, c = 0.0, np.atleast_1d(np.poly([-lam] * (rho - 1)))[::-1]
    if name == "chemostat_nmp":
        grad = jacobian(_he_function(law), plant.x_op)[0]      # ∇h_e(0)
        a_op = float(grad @ B[:, 0])
    else:
        grad = sum(c[i] * (C @ np.linalg.matrix_power(A, i))[0] for i in range(rho))
        a_op = float((C @ np.linalg.matrix_power(A, rho - 1) @ B)[0, 0])
    sigma = np.sqrt(sum((grad[i] * plant.noise[s]) ** 2 for i, s in enumerate(plant.states)))
    half = 0.5 * (plant.limits[1] - plant.limits[0])
    k_noise = 0.05 * half * abs(a_op) / sigma
    k_layer = min(0.5 / ts, k_noise)
    f_max, b_min = law.constants["FMAX"], law.constants["BMIN"]
    out_state = {"cstr_unstable": "T", "tanks_rd3": "h3", "chemostat_nmp": "X"}[name]
    lo, hi = plant.region[out_state]
    span = hi - lo
    # at least half the layer's gain is left to the switching term (defaults.boundary_layer)
    beta = max(f_max / (b_min * max(k_layer - lam, 0.5 * k_layer)),
               0.005 * span * lam ** (rho - 1))
    return {"poles": poles, "lambda": lam, "lambda_I": lam_i, "c0": c0, "c": tuple(c),
            "k0": lam, "kappa": lam, "leakage": lam / 10.0, "beta": beta,
            "dead_zone": beta, "gamma": lam * lam / beta ** 2,
            "k_max": max(lam, 1.0 / ts), "a_op": a_op, "sigma_delta": sigma}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_law_uses_the_rule_numbers(name):
    law = law_of(name)
    want = expected_defaults(name, law)
    const, st = law.constants, law.settings
    # λ is the law's k0 and κ (it is not stored on its own)
    assert const["K0"] == pytest.approx(want["lambda"], rel=1e-7)
    assert const["KAPPA"] == pytest.approx(want["lambda"], rel=1e-7)
    assert st["gain"]["k0"] == pytest.approx(want["k0"], rel=1e-7)
    assert st["gain"]["kappa"] == pytest.approx(want["kappa"], rel=1e-7)
    assert const["LEAK"] == pytest.approx(want["leakage"], rel=1e-7)
    assert st["gain"]["leakage"] == pytest.approx(want["leakage"], rel=1e-7)
    assert list(st["sliding"]["c"]) == pytest.approx(list(want["c"]), rel=1e-7)
    assert const["C1"] == pytest.approx(want["c"][0], rel=1e-7)
    assert const["CI"] == pytest.approx(want["c0"], rel=1e-7, abs=1e-300)
    if CASES[name][2]:
        # integral.gain is the integral rate λ_I; c0 the coefficient it makes
        assert st["integral"]["gain"] == pytest.approx(want["lambda_I"], rel=1e-7)
        assert st["integral"]["c0"] == pytest.approx(want["c0"], rel=1e-7)
        assert st["integral"]["anti_windup"] == "conditional"
    else:
        assert st["integral"] is None
    # β is the difference of two nearly equal gains on tanks_rd3 (K − k0 = 1.4e-4 of
    # K = 0.0375): the Jacobian's ~1e-9 relative error is amplified ~270 times
    assert const["BETA"] == pytest.approx(want["beta"], rel=1e-5)
    assert st["beta"] == pytest.approx(want["beta"], rel=1e-5)
    assert const["DEADZONE"] == pytest.approx(want["dead_zone"], rel=1e-5)
    assert const["GAMMA"] == pytest.approx(want["gamma"], rel=2e-5)
    assert st["gain"]["gamma"] == pytest.approx(want["gamma"], rel=2e-5)
    assert const["KMAX"] == pytest.approx(want["k_max"], rel=1e-7)


def test_the_rule_numbers_themselves():
    """The independent numbers, written out (so a change of the rules shows here too)."""
    cstr = expected_defaults("cstr_unstable", law_of("cstr_unstable"))
    assert sorted(cstr["poles"].real) == pytest.approx([-0.454227, 2.834443], abs=2e-6)
    assert cstr["lambda"] == pytest.approx(3 * 2.834443, rel=1e-6)       # 3 p_u, below 1/θ
    assert cstr["lambda_I"] == pytest.approx(1.148892, rel=1e-6)
    assert cstr["a_op"] == pytest.approx(5e4 / (100 * 1000 * 0.239), rel=1e-7)
    tanks = expected_defaults("tanks_rd3", law_of("tanks_rd3"))
    assert tanks["lambda"] == pytest.approx(3 * 0.0124503, rel=1e-5)     # 3/τ_dom, τ = 80.3 s
    assert tanks["lambda_I"] == pytest.approx(tanks["lambda"] / 4, rel=1e-12)   # θ = 0
    chem = expected_defaults("chemostat_nmp", law_of("chemostat_nmp"))
    assert sorted(chem["poles"].real) == pytest.approx([-7.158668, -0.115245], abs=2e-6)
    assert chem["lambda"] == pytest.approx(3 * 0.115245, rel=1e-5)
    assert chem["c"] == (1.0,)


def test_without_sensor_noise_the_sampled_loop_bound_sets_beta():
    """cstr_unstable without its sensor_noise: the layer gain is K = 0.5/T_s = 50 1/min, so
    β = f_max/(b_min (K − λ)) = 85.97/(0.8 (50 − 8.503)) = 2.590 K (with the noise: 14.95)."""
    text = (MODELS / "cstr_unstable.yaml").read_text()
    line = "sensor_noise: {CA: 0.002, T: 0.2}   # mol/L, K: the sensors' standard deviations\n"
    assert line in text
    law = synthesize(load_model_text(text.replace(line, ""), "cstr_no_noise.yaml"))
    lam = expected_defaults("cstr_unstable", law)["lambda"]
    c = law.constants
    beta = c["FMAX"] / (c["BMIN"] * (0.5 / Cstr.ts - lam))
    assert beta == pytest.approx(2.5898, rel=1e-4)
    assert c["BETA"] == pytest.approx(beta, rel=1e-7)
    assert c["GAMMA"] == pytest.approx(lam ** 2 / beta ** 2, rel=1e-6)
    assert c["DEADZONE"] == pytest.approx(beta, rel=1e-7)


# --- scale invariance: the same process in another time unit ---------------------------

SCALE = 60.0        # the new time unit is 1/60 of the model's (min -> s, h -> min)

#: model -> (new time unit, parameters that are rates, whether the input is a rate)
RESCALED = {"cstr_unstable": ("s", ("q", "k0", "UA"), False),
            "chemostat_nmp": ("min", ("m", "mu_max", "D_s"), True)}


def in_finer_time_unit(name: str) -> str:
    """The model file with every rate / 60 and every time x 60 (the nominal scenario
    only)."""
    unit, rates, input_is_rate = RESCALED[name]
    doc = yaml.safe_load((MODELS / f"{name}.yaml").read_text())
    doc["name"] = f"{name}_{unit}"
    doc["time_unit"] = unit
    for p in rates:                  # PyYAML reads 7.2e10 as a string: float() it
        doc["parameters"][p] = float(doc["parameters"][p]) / SCALE
    if input_is_rate:
        doc["input_limits"] = [v / SCALE for v in doc["input_limits"]]
    if "delay" in doc:
        doc["delay"] = doc["delay"] * SCALE
    doc["controller"]["sample_time"] = doc["controller"]["sample_time"] * SCALE
    nominal = doc["scenarios"]["nominal"]
    doc["scenarios"] = {"nominal": {**nominal, "horizon": nominal["horizon"] * SCALE}}
    return yaml.safe_dump(doc, sort_keys=False)     # keep the states' order


@functools.cache
def law_rescaled(name: str):
    return synthesize(load_model_text(in_finer_time_unit(name), f"{name}_rescaled.yaml"))


#: constant -> power of the time unit it carries (value_new = value / 60**power)
RATE_POWERS = {"K0": 1, "KAPPA": 1, "LEAK": 1, "CI": 1, "GAMMA": 2, "FMAX": 1, "KMAX": 1,
               "TS": -1, "BETA": 0, "DEADZONE": 0, "BMIN": 0, "C1": 0, "YOP": 0, "RLO": 0,
               "RHI": 0, "ASIGN": 0, "KMIN": 1, "LAMBDA_S": 1,   # the last two are 0 here
               "EHOLD": 0, "FILT_A": 0}
#: the input's constants: a temperature (CSTR), a rate (chemostat's dilution rate)
INPUT_KEYS = ("ULO", "UHI", "UOP")


@pytest.mark.parametrize("name", sorted(RESCALED))
def test_defaults_scale_with_the_time_unit(name):
    lm, ls = law_of(name), law_rescaled(name)
    input_is_rate = RESCALED[name][2]
    powers = {**RATE_POWERS, **{k: int(input_is_rate) for k in INPUT_KEYS},
              # a(x) = L_g(...): per unit input; rate/rate for the chemostat's D
              "AGUARD": 0 if input_is_rate else 1}
    if name == "chemostat_nmp":
        powers.update({"GS": 0, "KO": 1})
    for key, power in powers.items():
        want = lm.constants[key] / SCALE ** power
        # f_max is a numerical supremum over the region (found to ~1e-9 relative), β from it
        assert ls.constants[key] == pytest.approx(want, rel=1e-8, abs=1e-300), key
    assert set(powers) == set(lm.constants)
    assert ls.int_constants == lm.int_constants
    assert ls.settings["rk4_substeps"] == lm.settings["rk4_substeps"]
    if lm.settings["predictor"]:
        assert ls.settings["predictor"]["delay"] == pytest.approx(
            lm.settings["predictor"]["delay"] * SCALE)
    if name == "chemostat_nmp":
        a, b = lm.settings["nmp"], ls.settings["nmp"]
        assert b["desired_zeros"][0][0] == pytest.approx(a["desired_zeros"][0][0] / SCALE)
        assert b["outer_gain"] == pytest.approx(a["outer_gain"] / SCALE)
        assert b["lg_he_range"] == pytest.approx(a["lg_he_range"], rel=1e-9)


#: model -> (plant class, deviation start, index of the output, horizon in the model's unit)
CLOSED_LOOPS = {"cstr_unstable": (Cstr, (0.0, 2.0), 1, 10.0),
                "chemostat_nmp": (Chemostat, (-0.3, 0.0), 0, 40.0)}


@pytest.mark.parametrize("name", sorted(RESCALED))
def test_the_closed_loop_is_the_same_in_physical_time(name):
    """The nominal start, both controllers against the same plant written in each time
    unit: the same states and commands at the same physical times."""
    cls, start, out, horizon = CLOSED_LOOPS[name]
    input_is_rate = RESCALED[name][2]
    runs = []
    for law, scale in ((law_of(name), 1.0), (law_rescaled(name), SCALE)):
        plant = cls(time_scale=scale)
        t, X, U = simulate(plant, make_reference(law), horizon * scale,
                           x0=np.array(plant.x_op) + np.array(start),
                           ts=plant.ts * scale, delay=plant.delay * scale)
        runs.append((t / scale, X, U * (scale if input_is_rate else 1.0)))
    (tm, Xm, Um), (tn, Xn, Un) = runs
    assert tn == pytest.approx(tm, abs=1e-9)
    # the same arithmetic up to rounding (measured: CSTR 3e-13 K, chemostat 5e-11 g/L)
    scale_x = np.max(np.abs(Xm), axis=0)
    assert np.all(np.max(np.abs(Xn - Xm), axis=0) < 1e-9 * scale_x)
    assert np.max(np.abs(Un - Um)) < 1e-8 * np.max(np.abs(Um))
    # and the loop did something: it settles from its start with a saturated command
    assert abs(Xm[-1, out] - cls().x_op[out]) < 2e-3
    assert np.max(np.abs(Um - cls().u_op)) == pytest.approx(-cls.limits[0])


def test_without_predictor_the_integral_rate_still_counts_the_delay():
    law = synthesize(load_model(MODELS / "cstr_unstable.yaml"), {"predictor": None})
    assert law.settings["predictor"] is None
    lam = law.constants["K0"]
    assert lam == pytest.approx(3 * 2.834443, rel=1e-6)
    assert law.constants["CI"] == pytest.approx(1.0 / (4.0 * (1.0 / lam + Cstr.delay)),
                                                rel=1e-9)
