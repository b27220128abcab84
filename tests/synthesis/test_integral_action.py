"""Integral action on the measured error and its conditional integration (issue 11).

Offset: the plant is a hand-written NumPy model (tests/numpy_plants.py) with the
scenario's changed physical parameters; the reference controller is designed on the
nominal model. With the default integral action the final error vanishes; with
``integral: null`` the boundary layer leaves a steady offset (the numbers below are the
measured ones, the bounds round them down).

Anti-windup: the reference controller is fed a constant measurement far from the
setpoint, so it saturates on every sample; σ (the integral of y − r) must not move in
the direction that deepens the saturation, and once the error reverses the command must
leave its limit at once; an error that unwinds the clipped command is integrated. The
same on the CSTR written with the input w = −T_c (input gain < 0) and on the outer loop of
``nmp_smc``. With ``anti_windup: none`` σ winds up by T_s (y − r) per sample and the
command stays at the limit for over a thousand samples.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import MODELS
from numpy_plants import Chemostat, Cstr, Tanks, simulate

from smcgen.model.loader import load_model_text
from smcgen.pipeline import load_model, synthesize
from smcgen.runtime.reference import make_reference


@functools.cache
def model(name: str):
    return load_model(MODELS / f"{name}.yaml")


#: These tests look at the integral action itself on exact measurements: the models'
#: default measurement filter (they declare sensor_noise) would add its lag to every
#: sample-by-sample claim, so it is off here (it is tested in the closed loops).
NO_FILTER = {"measurement_filter": None}


@functools.cache
def law_of(name: str, integral: str = "default"):
    over = {"default": {}, "off": {"integral": None},
            "none": {"integral": {"anti_windup": "none"}}}[integral]
    return synthesize(model(name), {**over, **NO_FILTER})


def _offset_run(name: str, scenario: str, integral: str) -> np.ndarray:
    """The output error y − y_op of the scenario's changed plant under the law."""
    plant_values = dict(model(name).scenarios[scenario]["plant"])
    if name == "cstr_unstable":
        plant = Cstr(**plant_values)
        x0, horizon, out = list(plant.x_op), 10.0, 1
    else:
        plant = Tanks(e_a=tuple(plant_values[f"e_a{i}"] for i in (1, 2, 3)))
        x0, horizon, out = [plant.x_op[0], plant.x_op[1], plant.x_op[2] - 2.0], 1500.0, 2
    _, X, _ = simulate(plant, make_reference(law_of(name, integral)), horizon, x0=x0,
                       substeps=2)
    return X[:, out] - plant.x_op[out]


# (model, scenario, final error bound with integral action, offset without it); measured:
# CSTR 1.6e-5 K vs 3.97 K (UA −10 %, k0 +5 %), tanks 1.6e-4 cm vs −1.49 cm
OFFSETS = [("cstr_unstable", "fouling_and_kinetics", 1e-3, 3.5),
           ("tanks_rd3", "outlet_errors", 1e-3, 1.3)]


@pytest.mark.parametrize("name, scenario, tol, offset", OFFSETS)
def test_integral_action_removes_the_offset_of_a_parameter_error(name, scenario, tol, offset):
    assert law_of(name).int_constants["USE_INT"] == 1
    assert law_of(name, "off").int_constants["USE_INT"] == 0
    assert law_of(name, "off").settings["integral"] is None
    with_int = _offset_run(name, scenario, "default")
    without = _offset_run(name, scenario, "off")
    assert abs(with_int[-1]) < tol
    assert np.max(np.abs(with_int[-len(with_int) // 10:])) < tol     # settled, not passing
    # without integral action a steady offset remains: the last tenth is flat
    assert abs(without[-1]) > offset
    assert np.ptp(without[-len(without) // 10:]) < 1e-3 * abs(without[-1])


def test_the_resolved_settings_reproduce_the_law():
    """All the resolved surface settings given back as overrides: the same constants."""
    law = law_of("tanks_rd3")
    st = law.settings
    again = synthesize(model("tanks_rd3"), {
        "sliding": {"c": list(st["sliding"]["c"])}, "integral": dict(st["integral"]),
        "beta": st["beta"], "gain": dict(st["gain"]), "bounds": dict(st["bounds"]),
        **NO_FILTER})
    assert dict(again.constants) == dict(law.constants)


def test_the_resolved_integral_gain_means_the_same_when_given_back():
    law = law_of("tanks_rd3")
    gain = law.settings["integral"]["gain"]
    again = synthesize(model("tanks_rd3"), {"integral": {"gain": gain}})
    assert again.settings["integral"]["gain"] == pytest.approx(gain, rel=1e-12)
    assert again.constants["CI"] == pytest.approx(law.constants["CI"], rel=1e-12)


# --- anti-windup ------------------------------------------------------------------------

def _negated_input_cstr():
    """The CSTR with the input w = −T_c: the input gain a(x) < 0 (ASIGN = −1), so the sign
    logic of the conditional integration is exercised both ways."""
    text = (MODELS / "cstr_unstable.yaml").read_text()
    old_input = "  Tc: 300.0          # K, jacket (coolant) temperature"
    assert old_input in text and "UA/(V*rho*Cp)*(Tc - T)" in text
    text = text.replace(old_input, "  w: -300.0          # K, minus the jacket temperature")
    text = text.replace("UA/(V*rho*Cp)*(Tc - T)", "UA/(V*rho*Cp)*(-w - T)")
    text = text.replace("Tc: K}", "w: K}")                      # the units line
    return load_model_text(text, "cstr_negated_input.yaml")


@functools.cache
def cstr_law(variant: str, anti_windup: str):
    m = model("cstr_unstable") if variant == "Tc" else _negated_input_cstr()
    law = synthesize(m, NO_FILTER if anti_windup == "conditional"
                     else {"integral": {"anti_windup": anti_windup}, **NO_FILTER})
    assert law.constants["ASIGN"] == (1.0 if variant == "Tc" else -1.0)
    return law


def _saturate(ref, push: float, samples: int):
    """Feed T = T_op + push (C_A at its operating value); return σ, commands, status."""
    y = [Cstr.x_op[0], Cstr.x_op[1] + push]
    sig, cmds, status = [], [], []
    for _ in range(samples):
        cmds.append(ref.step(y))
        sig.append(ref.sigma)
        status.append(ref.status)
    return np.array(sig), np.array(cmds), status


def _samples_to_leave(ref, y, limit: float, most: int = 3000):
    for k in range(most):
        if ref.step(y) != limit:
            return k + 1
    return None


#: +8 K: full cooling is commanded and held; −8 K: full heating. The error then reverses.
DIRECTIONS = [(+8.0, -2.0), (-8.0, +2.0)]
HOLD = 500           # samples (5 min) at the limit


@pytest.mark.parametrize("variant", ["Tc", "minus_Tc"])
@pytest.mark.parametrize("push, back", DIRECTIONS)
def test_conditional_integration_does_not_wind_up(variant, push, back):
    law = cstr_law(variant, "conditional")
    assert law.int_constants["ANTI_WINDUP"] == 1
    assert law.settings["integral"]["anti_windup"] == "conditional"
    ref = make_reference(law)
    sig, cmds, status = _saturate(ref, push, HOLD)
    limit = cmds[0]
    assert limit in (law.constants["UOP"] + law.constants["ULO"],
                     law.constants["UOP"] + law.constants["UHI"])
    assert np.all(cmds == limit) and all(s & 2 for s in status)
    # the error y − r = push has the sign that deepens the saturation: σ never moves that way
    deepening = np.sign(push)
    assert np.all(deepening * np.diff(np.concatenate([[0.0], sig])) <= 0.0)
    assert abs(sig[-1]) < 1e-12
    # reverse the error: the command leaves the limit on the first samples
    n = _samples_to_leave(ref, [Cstr.x_op[0], Cstr.x_op[1] + back], limit)
    assert n is not None and n <= 3


@pytest.mark.parametrize("variant", ["Tc", "minus_Tc"])
def test_while_clipped_an_error_that_unwinds_is_integrated(variant):
    """Full cooling in flight, then T = T_op + 1 K: the prediction (x̂ 0.1 min ahead, with
    that cooling) is far below the setpoint, so the command is clipped at full heating,
    while the measured error +1 K pushes it back inside: it is integrated, T_s × 1 K."""
    law = cstr_law(variant, "conditional")
    ref = make_reference(law)
    _saturate(ref, +8.0, 100)
    heating = law.constants["UOP"] + (law.constants["UHI"] if variant == "Tc"
                                      else law.constants["ULO"])
    before = ref.sigma
    u = ref.step([Cstr.x_op[0], Cstr.x_op[1] + 1.0])
    assert u == heating and ref.status & 2
    assert ref.sigma - before == pytest.approx(law.constants["TS"] * 1.0, rel=1e-9)


@pytest.mark.parametrize("variant", ["Tc", "minus_Tc"])
@pytest.mark.parametrize("push, back", DIRECTIONS)
def test_without_anti_windup_the_integral_winds_up_and_holds_the_limit(variant, push, back):
    law = cstr_law(variant, "none")
    assert law.int_constants["ANTI_WINDUP"] == 0 and law.int_constants["USE_INT"] == 1
    ref = make_reference(law)
    sig, cmds, _ = _saturate(ref, push, HOLD)
    assert np.all(cmds == cmds[0])
    # σ = Σ T_s (y − r): 5 min × 8 K = 40 K min, in the deepening direction
    assert sig[-1] == pytest.approx(HOLD * law.constants["TS"] * push, rel=1e-9)
    n = _samples_to_leave(ref, [Cstr.x_op[0], Cstr.x_op[1] + back], cmds[0])
    # measured: 1371 (cooling) and 1155 (heating) samples at the limit after the reversal
    assert n is None or n > 1000


@pytest.mark.parametrize("bad", [float("nan"), 400.0])      # 400 K: outside [320, 380] K
def test_a_rejected_measurement_freezes_the_integral_and_the_gain(bad):
    law = cstr_law("Tc", "conditional")
    ref = make_reference(law)
    for _ in range(30):
        ref.step([Cstr.x_op[0], Cstr.x_op[1] + 1.0])
    sigma, k_hat, u_last = ref.sigma, ref.k_hat, ref.u_last
    assert sigma != 0.0
    u = ref.step([Cstr.x_op[0], bad])
    assert ref.status & 1
    assert u == pytest.approx(law.constants["UOP"] + u_last, rel=1e-15)
    assert (ref.sigma, ref.k_hat) == (sigma, k_hat)


def test_the_outer_loop_of_nmp_smc_does_not_wind_up():
    """chemostat_nmp fed X = X_op − 0.4 g/L: σ_o' = r − y = +0.4 raises r_e until the dilution
    rate is clipped at 0.15 1/h (measured: after 99 samples); from then on σ_o is frozen
    (integrating would deepen it), and when the error reverses the command leaves the limit
    at once."""
    law = synthesize(model("chemostat_nmp"), NO_FILTER)
    ref = make_reference(law)
    xop = Chemostat().x_op
    y = [xop[0] - 0.4, xop[1]]
    sig, cmds = [], []
    for _ in range(HOLD):
        cmds.append(ref.step(y))
        sig.append(ref.sigma_o)
    cmds, sig = np.array(cmds), np.array(sig)
    top = law.constants["UOP"] + law.constants["UHI"]
    first = int(np.argmax(cmds == top))
    assert 0 < first < 200 and np.all(cmds[first:] == top)
    assert np.all(np.diff(sig[:first]) > 0)                 # integrating before the clip
    assert np.all(sig[first:] == sig[first])                # frozen while clipped
    assert _samples_to_leave(ref, [xop[0] + 0.1, xop[1]], top) == 1
