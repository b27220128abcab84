"""Chapter 5 smc_nfc: the law against the thesis's printed expressions, the learning rules
against finite differences, the generated C against the Python reference, faults, and
the closed-loop claims of docs/method.md / Conventions."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import STATUS_BAD_MEASUREMENT, make_reference
from smcgen.scenario import run_scenario
from smcgen.synthesis.nfc import table_5_1_weights

DA1, DA2, DA3, X2D = 3.0, 0.5, 1.0, 0.8796


@pytest.fixture(scope="module")
def ch5():
    return load_model(MODELS / "ch5_cstr.yaml")


@pytest.fixture(scope="module")
def law(ch5):
    return synthesize(ch5)


@pytest.fixture(scope="module")
def built(law, tmp_path_factory):
    return build(generate(law), tmp_path_factory.mktemp("ch5"))


@pytest.fixture(scope="module")
def runs(ch5, tmp_path_factory):
    out = tmp_path_factory.mktemp("ch5-runs")
    names = ["nominal", "observer_poles_2", "psi_0_1", "psi_15", "nfc_only", "smc_only",
             "disturbances", "measurement_offset_noise"]
    return {n: run_scenario(ch5, n, out) for n in names}


def test_table_5_1_as_printed():
    # rows: M2 = NB..PB; columns: M1 = NB..PB (thesis Table 5.1, in thirds)
    printed = [[-3, -3, -2, -2, -1, -1, 0],
               [-3, -2, -2, -1, -1, 0, 1],
               [-2, -2, -1, -1, 0, 1, 1],
               [-2, -1, -1, 0, 1, 1, 2],
               [-1, -1, 0, 1, 1, 2, 2],
               [-1, 0, 1, 1, 2, 2, 3],
               [0, 1, 1, 2, 2, 3, 3]]
    w = table_5_1_weights(7).reshape(7, 7)      # w[j, l]: M1 term j, M2 term l (5.26)
    assert np.allclose(3 * w.T, printed)
    assert w[0, 0] == -1 and w[0, 1] == -1 and w[6, 6] == 1      # w1, w2, w49 as labelled


def test_law_matches_the_printed_equations(law):
    """δ (5.71), ũ (5.73), B (5.67), A (5.68) at random deviation states."""
    ref = make_reference(law)
    rng = np.random.default_rng(0)
    for _ in range(200):
        x1, x2, x3 = rng.uniform(-0.3, 0.3, 3)
        delta, a, b, cxi, B, A = ref._law([x1, x2, x3])
        f2 = DA1 * x1 - (1 + 2 * DA2 * X2D + 2 * DA3 * X2D) * x2 - (DA2 + DA3) * x2 ** 2
        xi2 = DA3 * x2 ** 2 + 2 * DA3 * X2D * x2 - x3
        assert delta == pytest.approx(100 * x3 + xi2, rel=1e-9, abs=1e-12)
        assert a == pytest.approx(2 * DA3 * (x2 + X2D), rel=1e-12)
        u_tilde = (-100 * xi2 + xi2 - 2 * DA3 * (x2 + X2D) * f2) / (2 * DA3 * (x2 + X2D))
        assert (-cxi - b) / a == pytest.approx(u_tilde, rel=1e-9, abs=1e-12)
        assert B == pytest.approx(2 * DA3 * (0.05 + 0.01) * abs(x2 ** 2 + X2D * x2), rel=1e-12,
                                  abs=1e-15)
        assert A == pytest.approx(2 * 0.3 * DA3 * abs(x2 + X2D) * 5, rel=1e-12)


def _clone(ref):
    """A copy of the reference whose parameter lists are its own."""
    new = copy.copy(ref)
    for k, v in vars(ref).items():
        if isinstance(v, list):
            setattr(new, k, list(v))
    return new


def _ustar(ref, m1, m2):
    return ref._nfc_pass(m1, m2)[0]


def test_nfc_learning_steps_are_gradients(law):
    """(5.30)-(5.35): each parameter moves by −η_r δ (∂δ/∂u*) ∂u*/∂χ, ∂u*/∂χ by finite
    differences of the forward pass."""
    ref = make_reference(law)
    rng = np.random.default_rng(1)
    ref.ac = list(np.asarray(ref.ac) + rng.uniform(-0.05, 0.05, len(ref.ac)))
    ref.bw = list(np.asarray(ref.bw) + rng.uniform(-0.05, 0.05, len(ref.bw)))
    ref.w = list(np.asarray(ref.w) + rng.uniform(-0.1, 0.1, len(ref.w)))
    m1, m2 = 0.23, -0.41
    ref.m_prev, ref.dsens, delta = [m1, m2], 0.37, 1.3
    before = _clone(ref)
    ref._learn(delta)
    g = delta * 0.37 * law.constants["ETA_R"]
    h = 1e-6
    # the terms near M1 = 0.23 (centres 0, 1/3) and M2 = -0.41 (centre -1/3), and the
    # rules they form, where the gradients are well above finite-difference noise
    for name, indices in (("w", (3 * 7 + 2, 4 * 7 + 2, 4 * 7 + 1)), ("ac", (3, 4, 7 + 2)),
                          ("bw", (3, 4, 7 + 2))):
        for idx in indices:
            plus, minus = _clone(before), _clone(before)
            getattr(plus, name)[idx] += h
            getattr(minus, name)[idx] -= h
            fd = (_ustar(plus, m1, m2) - _ustar(minus, m1, m2)) / (2 * h)
            moved = getattr(ref, name)[idx] - getattr(before, name)[idx]
            assert moved == pytest.approx(-g * fd, rel=1e-6, abs=1e-12), (name, idx)


def _mnn_out(ref, s1):
    mi, mh = ref.i["MI"], ref.i["MH"]
    net3 = ref.th3[0]
    for hh in range(mh):
        net = ref.th2[hh] + sum(ref.w2[hh * mi + j] * s1[j] for j in range(mi))
        net3 += ref.w3[hh] * math.tanh(0.5 * net)
    return ref.at[0] * math.tanh(0.5 * net3)


def test_mnn_rules_and_sensitivity_are_gradients(law):
    """(5.41)-(5.45) move each parameter by η_s (δ − δ̃) ∂δ̃/∂χ; (5.48) is ∂δ̃/∂u*."""
    ref = make_reference(law)
    rng = np.random.default_rng(2)
    ref.w2 = list(rng.uniform(-0.5, 0.5, len(ref.w2)))
    ref.w3 = list(rng.uniform(-0.5, 0.5, len(ref.w3)))
    ref.th2 = list(rng.uniform(-0.2, 0.2, len(ref.th2)))
    ref.at = [1.3]
    ref.dhist, ref.uhist = [0.4, -0.1], [0.2, 0.05]
    ref._mnn_forward(0.7, -0.3)
    s1 = list(ref.s1)
    assert s1 == [0.7, 0.4, -0.3, 0.2]               # δ(k), δ(k−1), u_NFC(k), u_NFC(k−1)
    k3, h = law.constants["K3"], 1e-6
    up, dn = list(s1), list(s1)
    up[2] += h * k3
    dn[2] -= h * k3
    assert ref.dsens == pytest.approx((_mnn_out(ref, up) - _mnn_out(ref, dn)) / (2 * h),
                                      rel=1e-6)
    before = _clone(ref)
    target = 0.9
    ref.m_prev, ref.dsens = [0.0, 0.0], 0.0          # isolate the MNN part of _learn
    ref._learn(target)
    err = target - before.dtil
    for name in ("w2", "w3", "th2", "th3", "at"):
        for idx in range(min(3, len(getattr(before, name)))):
            plus, minus = _clone(before), _clone(before)
            getattr(plus, name)[idx] += h
            getattr(minus, name)[idx] -= h
            fd = (_mnn_out(plus, s1) - _mnn_out(minus, s1)) / (2 * h)
            moved = getattr(ref, name)[idx] - getattr(before, name)[idx]
            assert moved == pytest.approx(law.constants["ETA_S"] * err * fd, rel=1e-5,
                                          abs=1e-12), (name, idx)


@pytest.mark.parametrize("mode", ["blend", "nfc_only", "smc_only"])
def test_compiled_step_equals_reference(ch5, mode, tmp_path):
    law = synthesize(ch5, {"nfc": {"mode": mode}})
    c, ref = load(build(generate(law), tmp_path)), make_reference(law)
    rng = np.random.default_rng(5)
    y = np.array([0.7737 + 0.5])
    for k in range(1500):
        y = 0.995 * y + 0.005 * 0.7737 + 0.003 * rng.standard_normal(1)
        u1, u2 = c.step(y), ref.step(y)
        assert abs(u1 - u2) <= 1e-12 * max(1.0, abs(u1)), (k, u1, u2)
        assert c.status == ref.status
    st = c.state
    for key in ("w", "ac", "bw", "w2", "w3", "xo"):
        assert np.allclose(st[key], ref.state[key], rtol=1e-12, atol=1e-15), key
    assert float(st["dsens"][0]) == pytest.approx(ref.dsens, rel=1e-9, abs=1e-18)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e308])
def test_bad_measurement_holds_and_recovers(built, law, bad):
    c = load(built)
    good = [0.7737 + 0.1]
    u_prev = [c.step(good) for _ in range(5)][-1]
    w_before = np.array(c.state["w"])
    u_bad = c.step([bad])
    assert c.status & STATUS_BAD_MEASUREMENT and u_bad == u_prev
    assert np.array_equal(np.array(c.state["w"]), w_before)      # no learning on a fault
    u_next = c.step(good)
    assert not c.status & STATUS_BAD_MEASUREMENT and math.isfinite(u_next)


def test_runner_equals_python_loop_with_reference(ch5, runs, tmp_path):
    res_ref, met_ref, _ = run_scenario(ch5, "nominal", tmp_path, controller="reference")
    res, met, _ = runs["nominal"]
    assert np.max(np.abs(res.u - res_ref.u)) < 1e-8
    assert met["iae"] == pytest.approx(met_ref["iae"], rel=1e-9)


def test_settles_in_about_0_8_and_smoothly(runs):
    """docs/method.md: settles ~0.8 time units; the blend TV(u) ≈ 16 vs SMC alone ≈ 68 000."""
    met = runs["nominal"][1]
    assert 0.6 < met["settling_time"] < 1.0
    assert abs(met["final_error"]) < 1e-4
    tv_blend, tv_smc = met["tv_u"], runs["smc_only"][1]["tv_u"]
    assert tv_blend < 20
    assert tv_smc > 1e4 and tv_smc / tv_blend > 1000
    res = runs["nominal"][0]
    below = np.count_nonzero(res.u < -1.0) * res.sample_time   # a negative feed of B
    assert 0.6 < below < 0.9


def test_boundary_layer_and_nfc_alone(runs):
    """Fig 5.5: ψ = 15 and the NFC alone are slower than ψ = 3; ψ = 0.1 does not chatter
    at T_s = 0.001 (docs/method.md: only from T_s ≥ 0.004)."""
    t3 = runs["nominal"][1]["settling_time"]
    assert runs["psi_15"][1]["settling_time"] > 1.2 * t3
    assert runs["nfc_only"][1]["settling_time"] > 2.5 * t3
    assert runs["psi_0_1"][1]["tv_u"] < 100
    assert runs["psi_0_1"][1]["settling_time"] < 1.2


def test_observer_poles_minus_2_estimate_slower(runs):
    # Figs 5.3-5.4: the slower observer poles give a slower, still robust loop
    assert runs["observer_poles_2"][1]["settling_time"] > runs["nominal"][1]["settling_time"]
    assert abs(runs["observer_poles_2"][1]["final_error"]) < 1e-3


def test_disturbances_leave_a_small_offset(runs):
    """docs/method.md: under the Fig 5.7 disturbances a steady 4e−3 offset remains."""
    res, met, _ = runs["disturbances"]
    assert met["final_error"] == pytest.approx(4e-3, abs=1e-3)
    late = res.t > 8
    assert np.ptp(res.y[late]) < 1e-4                # steady, not oscillating


def test_measurement_offset_and_noise(runs):
    """Fig 5.8: the loop regulates the offset measurement (true output −offset) and,
    fed the observer's estimate, passes the σ = 0.003 noise as std(u) ≈ 0.8 (docs/method.md)."""
    res, met, _ = runs["measurement_offset_noise"]
    assert met["final_error"] == pytest.approx(-0.1, abs=0.01)
    sel = (res.t > 1.0) & (res.t < 2.5)
    assert 0.5 < np.std(res.u[sel]) < 1.5


def test_learning_is_negligible_with_the_thesis_settings(law, ch5):
    """docs/method.md Conventions: with the thesis's settings ∂δ/∂u* stays tiny (the MNN output
    shape collapses) and the NFC runs on its Table 5.1 rule base."""
    from smcgen.scenario.plant import plant_for_scenario
    from smcgen.scenario.run import fastest_rate
    from smcgen.sim.closed_loop import run_closed_loop
    ref = make_reference(law)
    plant = plant_for_scenario(ch5, ch5.scenarios["nominal"], list(law.measured))
    sens = []
    forward = ref._mnn_forward

    def spy(d, u):
        forward(d, u)
        sens.append(abs(ref.dsens))
    ref._mnn_forward = spy
    run_closed_loop(plant, ref, 0.001, 2.0, fastest_rate=fastest_rate(ch5), u_limits=(-5, 5))
    assert max(sens) < 1e-4
    assert np.max(np.abs(np.array(ref.w) - np.array(law.arrays["W0"]))) < 1e-2
    assert ref.at[0] < 1e-2                           # ã(0) = 1 has collapsed


def test_pidsmc_law_is_the_printed_structure(ch5, law):
    """One PIDSMC step from a known observer state against its equation, written out with
    the chapter 5 expressions: s = ξ2 + λ ξ1, u = (−b − λ ξ2 − K_p s − K_i ∫s − K_d ṡ)/a."""
    from smcgen.pipeline import analyze
    from smcgen.synthesis.baselines.pidsmc import PidSmc
    ctrl = PidSmc(analyze(ch5), law, 0.1, {"Kp": 6, "Ki": 0.2, "Kd": 0.5, "lambda": 2})
    x1, x2, x3 = 0.1, -0.2, 0.3
    ctrl.xo = [x1, x2, x3]
    u = ctrl.step([0.7737 + x3]) - 1.0
    f2 = DA1 * x1 - (1 + 2 * DA2 * X2D + 2 * DA3 * X2D) * x2 - (DA2 + DA3) * x2 ** 2
    xi2 = DA3 * x2 ** 2 + 2 * DA3 * X2D * x2 - x3
    a = 2 * DA3 * (x2 + X2D)
    b = a * f2 - xi2
    s = xi2 + 2 * x3
    assert u == pytest.approx((-b - 2 * xi2 - 6 * s) / a, rel=1e-12)   # ∫s = 0, ṡ = 0
    assert ctrl.kp == pytest.approx(6 + 0.1 * s * s, rel=1e-12)


def test_against_pidsmc(ch5, tmp_path):
    """Figs 5.6-5.7: the proposed scheme beats PIDSMC on IAE for every γ; a larger γ gives
    PIDSMC a faster start and larger moves; under the disturbances PIDSMC keeps a
    significant offset (thesis §5.4.4)."""
    _, met, st = run_scenario(ch5, "pidsmc_comparison", tmp_path)
    base = st["baselines"]
    assert len(base) == 3
    iae = {k: m["iae"] for k, (_, m) in base.items()}
    assert all(met["iae"] < v for v in iae.values())
    slow, fast = base["pidsmc (γ1 = γ2 = 0.01)"][1], base["pidsmc (γ1 = γ2 = 0.2)"][1]
    assert fast["iae"] < slow["iae"] and fast["max_abs_u"] > slow["max_abs_u"]
    _, dmet, dst = run_scenario(ch5, "disturbances", tmp_path)
    for _, m in dst["baselines"].values():
        assert abs(m["final_error"]) > 5 * abs(dmet["final_error"])


def test_small_boundary_layer_chatters_only_at_coarse_sampling(ch5, tmp_path):
    """docs/method.md Conventions: ψ = 0.1 chatters only for T_s ≥ 0.004; ψ = 3 does not."""
    from dataclasses import replace
    from types import MappingProxyType
    tv = {}
    for ts, psi in ((0.002, 0.1), (0.004, 0.1), (0.004, 3.0)):
        sc = {**ch5.scenarios["psi_0_1"],
              "controller": {"sample_time": ts, "nfc": {"psi": psi}}}
        model = replace(ch5, scenarios=MappingProxyType({**ch5.scenarios, "x": sc}))
        tv[ts, psi] = run_scenario(model, "x", tmp_path)[1]["tv_u"]
    assert tv[0.004, 0.1] > 50 * tv[0.002, 0.1]
    assert tv[0.004, 3.0] < 20 and tv[0.002, 0.1] < 100


NFC_DELAY_MODEL = """
smcgen: 1
name: nfc_delay
states: {x1: 0.0, x2: 0.0}
input: {u: 0.0}
output: x1
parameters: {k: 2.0}
uncertain:
  e_f: {nominal: 0.1, range: [0.05, 0.15]}
dynamics:
  x1: -x1 + x2
  x2: -k*x2 + (1 + 0.5*x1**2)*u
uncertainty:
  x2: -e_f*x2
delay: 0.05
input_limits: [-4, 4]
controller:
  scheme: smc_nfc
  sample_time: 0.01
  sliding: {c: [2.0]}
  gamma: 1
  predictor: {delay: 0.05}
  nfc: {psi: 1}
"""


@pytest.mark.parametrize("errors", [
    ({"gamma": 0}, "gamma must be > 0"),
    ({"bounds": {"f_max": 1.0}}, "bounds: auto"),
    ({"nfc": {"mode": "fast"}}, "mode"),
])
def test_bad_nfc_settings_are_clear_errors(ch5, errors):
    from smcgen.errors import ModelError, SynthesisError
    override, message = errors
    with pytest.raises((SynthesisError, ModelError), match=message):
        synthesize(ch5, override)


def test_predictor_with_nfc_equals_reference(tmp_path):
    """smc_nfc with the ch. 3 predictor (x~ from the x* history in C, integrated in the
    reference) on a delayed two-state process with full measurement."""
    from smcgen.model import load_model_text
    model = load_model_text(NFC_DELAY_MODEL)
    law = synthesize(model)
    assert law.int_constants["DELAY_STEPS"] == 5 and not law.int_constants["USE_OBS"]
    c, ref = load(build(generate(law), tmp_path)), make_reference(law)
    rng = np.random.default_rng(3)
    y = np.array([0.3, -0.1])
    for k in range(800):
        y = 0.99 * y + 0.01 * rng.standard_normal(2)
        u1, u2 = c.step(y), ref.step(y)
        assert abs(u1 - u2) <= 1e-12 * max(1.0, abs(u1)), (k, u1, u2)
        assert c.status == ref.status
    assert np.allclose(c.state["xt"], ref.xt, rtol=1e-12, atol=1e-15)
    assert np.any(np.abs(ref.xt) > 1e-3)


def test_division_guard_when_a_vanishes(built, law):
    """a = 2 Da3 (x2 + x2d) vanishes at x2 = −x2d: the step flags it and stays bounded."""
    from smcgen.runtime.reference import STATUS_A_GUARD
    c, ref = load(built), make_reference(law)
    for obj in (c._struct.xo, ref.xo):
        obj[0], obj[1], obj[2] = 0.0, -X2D, 0.0
    u1, u2 = c.step([0.7737]), ref.step([0.7737])
    assert c.status & STATUS_A_GUARD and ref.status & STATUS_A_GUARD
    assert math.isfinite(u1) and law.constants["ULO"] + 1.0 <= u1 <= law.constants["UHI"] + 1.0
    assert u1 == pytest.approx(u2, rel=1e-12)


@pytest.mark.parametrize("n", [3, 5, 7, 9])
def test_rule_table_generalises(n):
    """Any n: antisymmetric about the anti-diagonal, ±1 in the corners, monotone in j + l."""
    w = table_5_1_weights(n).reshape(n, n)
    assert w[0, 0] == -1 and w[-1, -1] == 1
    assert np.allclose(w, -w[::-1, ::-1])
    assert np.allclose(w, w.T)
    sums = {}
    for j in range(n):
        for l in range(n):
            sums.setdefault(j + l, set()).add(round(float(w[j, l]), 12))
    assert all(len(v) == 1 for v in sums.values())           # a function of j + l only
    levels = [next(iter(sums[s])) for s in sorted(sums)]
    assert all(a <= b for a, b in zip(levels, levels[1:]))


def test_observer_estimate_is_recorded_alike_by_both_engines(ch5, runs, tmp_path):
    """x_hat = the observer estimate each step uses: the compiled runner and the Python loop
    agree, it starts at the observer's initial state and converges (Figs 5.3-5.4)."""
    res = runs["nominal"][0]
    res_py = run_scenario(ch5, "nominal", tmp_path, controller="compiled")[0]
    assert res.x_hat is not None and res.x_hat.shape == res.x.shape
    assert np.max(np.abs(res.x_hat - res_py.x_hat)) < 1e-9
    assert res.x_hat[0] == pytest.approx([0.55, 0.45, 0.5], abs=1e-12)
    late = res.t > 2.0
    assert np.max(np.abs(res.x_hat[late] - res.x[late])) < 1e-2
    slow = runs["observer_poles_2"][0]
    err_fast = np.max(np.abs(res.x_hat - res.x)[res.t > 0.5])
    err_slow = np.max(np.abs(slow.x_hat - slow.x)[slow.t > 0.5])
    assert err_slow > err_fast          # poles -2, -2 estimate more slowly than -4, -4


@pytest.mark.parametrize("override", [
    {"nfc": {"terms": 5, "momentum": 0.2, "eta": 2.0}, "estimator": {"q": 1, "hidden": 3}},
    {"nfc": {"terms": 9}, "estimator": {"q": 4, "hidden": 7, "eta": 0.05, "seed": 7}},
])
def test_other_network_sizes_equal_reference(ch5, override, tmp_path):
    """The C networks are sized by the settings (terms, q, hidden) and keep matching the
    reference, momentum included."""
    law = synthesize(ch5, override)
    c, ref = load(build(generate(law), tmp_path)), make_reference(law)
    rng = np.random.default_rng(11)
    y = np.array([0.7737 + 0.3])
    for k in range(600):
        y = 0.99 * y + 0.01 * 0.7737 + 0.005 * rng.standard_normal(1)
        u1, u2 = c.step(y), ref.step(y)
        assert abs(u1 - u2) <= 1e-12 * max(1.0, abs(u1)), (k, u1, u2)
    # the learning parameters carry 600 steps of rounding (law in CasADi vs lambdify)
    # through fast-learning networks: ~1e-11 relative here, while u agrees to 1e-12
    for key in ("w", "ac", "bw", "w2"):
        assert np.allclose(c.state[key], ref.state[key], rtol=1e-9, atol=1e-12), key
    assert np.any(np.array(ref.w) != np.array(law.arrays["W0"]))      # it learned
