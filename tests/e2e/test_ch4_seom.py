"""Chapter 4: ε-redesign, SEOM, sliding observer and the Van de Vusse closed loop.

Claims checked on metrics, with the figures an independent prototype measured
(docs/method.md, Conventions) in the comments.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, analysis_of, design_of

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import ReferenceController
from smcgen.scenario import run_scenario
from smcgen.scenario.plant import plant_for_scenario
from smcgen.sim.closed_loop import run_closed_loop
from smcgen.sim.metrics import settled_within
from smcgen.synthesis.zeros import redesign_epsilon

NAME = "ch4_vdv_nonisothermal"


@pytest.fixture(scope="module")
def model():
    return load_model(MODELS / f"{NAME}.yaml")


@pytest.fixture(scope="module")
def runs(model, tmp_path_factory):
    out = tmp_path_factory.mktemp("ch4")
    names = [n for n in model.scenarios if not model.scenarios[n].get("open_loop")]
    return {n: run_scenario(model, n, out) for n in names}


def test_redesign_passes_at_the_first_iteration_for_the_thesis_ranges():
    r = design_of(NAME).seom.redesign
    assert r.passed and r.iterations == 0
    assert r.epsilon[0] == pytest.approx(-6.2415e-4, rel=1e-4)
    assert r.epsilon[1] == pytest.approx(-2.5991e-3, rel=1e-4)
    assert max(complex(z).real for z in r.worst_zeros) < 0
    assert r.samples >= 200


def _design_inputs(model):
    ss = model.state_space
    nom = model.nominal_values()
    fixed = {model.symbols[k]: v for k, v in model.parameters.items()}
    f = [sp.sympify(e).xreplace(nom) for e in ss.f]
    g = [sp.sympify(e).xreplace(nom) for e in ss.g]
    df = [sp.sympify(e).xreplace(fixed) for e in ss.df]
    dg = [sp.sympify(e).xreplace(fixed) for e in ss.dg]
    at = {xi: sp.S.Zero for xi in ss.x}
    return f, g, df, dg, ss.x, at


def test_wider_ranges_force_a_shift_and_the_final_epsilon_is_minimum_phase(model):
    an = analysis_of(NAME)
    f, g, df, dg, x, at = _design_inputs(model)
    P = np.array(an.linearization.zero_polynomial)
    wide = {model.symbols["e_f"]: (0.1, 0.3), model.symbols["e_g"]: (0.2, 5.0)}
    thesis = {model.symbols["e_f"]: (0.1, 0.3), model.symbols["e_g"]: (0.2, 0.4)}
    z0 = [-5.0, -122.68]
    assert redesign_epsilon(f, g, df, dg, x, an.psi, an.linearization.C, P, z0, at, thesis,
                            shift=[0.2, 2.0]).iterations == 0
    r = redesign_epsilon(f, g, df, dg, x, an.psi, an.linearization.C, P, z0, at, wide,
                         shift=[0.2, 2.0], samples=300, seed=3)
    assert r.passed and r.iterations >= 1
    assert [complex(z).real for z in r.zeros] == pytest.approx(
        [-5.0 - 0.2 * r.iterations, -122.68 - 2.0 * r.iterations])
    # independent check of every sample: zeros of the uncertain linearization for y_e
    psi_grads = [np.array([float(sp.diff(p, xi).xreplace(at)) for xi in x])
                 for p in an.psi.functions]
    ce = an.linearization.C + sum(e * gr for e, gr in zip(r.epsilon, psi_grads))
    rng = np.random.default_rng(11)
    import control
    for e_f, e_g in rng.uniform([0.1, 0.2], [0.3, 5.0], size=(50, 2)):
        sub = {model.symbols["e_f"]: e_f, model.symbols["e_g"]: e_g}
        Am = np.array(sp.Matrix([fi + dfi for fi, dfi in zip(f, df)]).jacobian(sp.Matrix(x))
                      .xreplace(at).xreplace(sub).evalf(), float)
        Bm = np.array(sp.Matrix([gi + dgi for gi, dgi in zip(g, dg)]).xreplace(at)
                      .xreplace(sub).evalf(), float)
        zs = control.ss(Am, Bm, ce.reshape(1, -1), 0).zeros()
        assert all(z.real < 0 for z in zs)


def test_a_scenario_override_of_the_seom_zeros_changes_epsilon(model):
    """ε is controller design (decision 69): a scenario's ``seom.zeros`` (and ``shift``,
    ``samples``, ``max_iterations``) reaches the zero assignment of the law it compiles."""
    from smcgen.model import load_model_text
    text = (MODELS / f"{NAME}.yaml").read_text()
    assert "\nscenarios:\n" in text
    text = text.replace("\nscenarios:\n", "\nscenarios:\n  other_zeros:\n    horizon: 0.01\n"
                        "    controller: {seom: {zeros: [-5.0, -122.68], samples: 50}}\n", 1)
    m = load_model_text(text, f"{NAME}.yaml")
    over = m.scenarios["other_zeros"]["controller"]
    base = synthesize(m).settings["seom"]
    law = synthesize(m, over).settings["seom"]
    assert [z[0] for z in law["desired_zeros"]] == pytest.approx([-5.0, -122.68])
    assert law["epsilon"] != pytest.approx(base["epsilon"], rel=1e-3)
    from smcgen.pipeline import design
    se = design(analysis_of(NAME), over).seom
    assert list(law["epsilon"]) == list(se.epsilon) and se.redesign.samples == 50 + 4
    assert list(base["epsilon"]) == list(design_of(NAME).seom.epsilon)
    # the assignment places the overriding zeros: the zeros of P̃ + Σ ε_j Q̃_j
    assert sorted(z.real for z in se.he_zeros) == pytest.approx([-122.68, -5.0], rel=1e-8)


def test_observer_places_the_reduced_error_poles(model):
    for name, sc in model.scenarios.items():
        obs = (sc.get("controller") or {}).get("observer")
        if not obs:
            continue
        law = synthesize(model, sc["controller"])
        og = law.settings["observer"]
        ss = model.state_space
        nom = model.nominal_values()
        f = [sp.sympify(e).xreplace(nom) for e in ss.f]
        J = np.array(sp.Matrix(f).jacobian(sp.Matrix(ss.x)).xreplace(
            {xi: sp.S.Zero for xi in ss.x}).evalf(), float)
        m = list(ss.states).index(obs["measured"])
        rest = [i for i in range(3) if i != m]
        Ar, Cr = J[np.ix_(rest, rest)], J[m, rest]
        K = np.array([og["gains"][ss.states[i]] for i in rest])
        M = Ar - np.outer(K / og["gains"][obs["measured"]], Cr)
        assert np.allclose(np.poly(M), np.poly(obs["poles"]), rtol=0, atol=1e-9), name
        assert np.allclose(np.sort(np.linalg.eigvals(M).real), sorted(obs["poles"]), atol=1e-6)


class _Recorder:
    def __init__(self, ctrl):
        self.ctrl, self.xo = ctrl, []

    @property
    def status(self):
        return self.ctrl.status

    @property
    def state(self):
        return self.ctrl.state

    def step(self, y):
        self.xo.append(np.array(self.ctrl.state["xo"]))
        return self.ctrl.step(y)


def test_observer_estimation_error_converges(model, tmp_path):
    sc = model.scenarios["observer"]
    law = synthesize(model, sc["controller"])
    ctrl = load(build(generate(law), tmp_path))
    rec = _Recorder(ctrl)
    plant = plant_for_scenario(model, sc, law.measured)
    res = run_closed_loop(plant, rec, 1e-4, 0.5, fastest_rate=97.0,
                          u_limits=tuple(law.settings["input_limits"]))
    err = np.abs(np.array(rec.xo) - res.x)
    assert err[0].max() > 0.1                           # started from a wrong estimate
    assert err[-1].max() < 1e-3 * err[0].max()          # and converged


def test_compiled_seom_observer_step_equals_reference(model, tmp_path):
    sc = model.scenarios["observer"]
    law = synthesize(model, sc["controller"])
    c, ref = load(build(generate(law), tmp_path)), ReferenceController(law)
    rng = np.random.default_rng(2)
    y = np.array([0.7])
    for _ in range(1000):
        y = 0.995 * y + 0.005 * 0.9 + 0.002 * rng.standard_normal(1)
        u1, u2 = c.step(y), ref.step(y)
        assert abs(u1 - u2) <= 1e-12 * max(abs(u1), abs(u2), 1.0)
        assert c.status == ref.status
    assert np.allclose(c.state["xo"], ref.xo, rtol=1e-12, atol=1e-14)
    assert float(c.state["k_hat"][0]) == pytest.approx(ref.k_hat, rel=1e-12)


@pytest.mark.parametrize("name", ["nominal", "corner_hi_hi", "corner_lo_hi", "corner_hi_lo",
                                  "corner_lo_lo", "kinetics_minus25_held",
                                  "kinetics_plus25_held", "observer", "delay_minus50",
                                  "delay_plus50"])
def test_settles(runs, name):
    res, met, settings = runs[name]
    t01 = settled_within(res.t, res.y, 0.01)      # prototype: by ~0.07 h
    assert t01 is not None and t01 < 0.2, t01
    assert abs(met["final_error"]) < 1e-3
    lo, hi = settings["input_limits"]
    assert res.u.min() >= lo - 1e-12 and res.u.max() <= hi + 1e-12
    assert not met["status_flags"] & 1


def test_without_predictor_fails(runs):
    res, met, _ = runs["without_predictor"]
    assert settled_within(res.t, res.y, 0.01) is None
    assert met["iae"] > 10 * runs["nominal"][1]["iae"]


def test_disturbances_offsets_ys_smaller_than_ye(runs):
    ye = abs(runs["disturbances_ye"][1]["final_error"])
    ys = abs(runs["disturbances_ys"][1]["final_error"])
    assert ye > 1e-3                         # y_e leaves a constant offset
    assert ys < ye                           # y_s a smaller one ...
    assert ys / ye == pytest.approx(0.45, abs=0.1)   # prototype: ≈0.45x at 2 h
    res = runs["disturbances_ys"][0]
    tail = np.abs(res.y[res.t > 1.0])
    assert tail[-1] < tail[0]                # ... that is still shrinking (not zero in 2 h)


def test_physical_kinetic_change_is_reported(runs):
    minus = runs["kinetics_minus25"][1]
    plus = runs["kinetics_plus25"][1]
    held = runs["kinetics_minus25_held"][1]
    # -25 %: the equilibrium moves beyond L_g h_e = 0; the loop loses its regularity
    assert minus["iae"] > 10 * held["iae"]
    assert minus["status_flags"] & 4 or minus["saturated_time"] > 0.1
    # +25 %: settles near, with a boundary-layer offset
    assert 0.005 < abs(plus["final_error"]) < 0.05


def test_singular_time_warning(runs):
    _, _, settings = runs["nominal"]
    assert any("b_min margin is lost" in w for w in settings["warnings"])
    assert not any("vanishes" in w for w in settings["warnings"])   # 2 h < 2.31 h
    # the 2 h horizon passes the hold at 1.993 h (seom.hold = 0.1): said, with its bit
    assert any("blend is held from t = 1.99" in w for w in settings["warnings"])


def test_the_blend_is_held_before_the_singular_time(model, tmp_path):
    """Past t* = 2.31 h, L_g h_s(0, t) would vanish. With seom.hold = 0.1 (the default) the
    blend e^{-λ_s t} is held where L_g h_s(0, t) = 0.1 L_g h_e(0): E = (0.09 + 0.9)/1.8 =
    0.55, t = ln(1/0.55)/0.3 = 1.993 h (L_g h(0) = −0.9, L_g h_e(0) = 0.9, the thesis's
    numbers): from there bit 8 is set and the division guard never fires."""
    from dataclasses import replace

    from smcgen.ir import freeze, thaw
    sc = thaw(model.scenarios)
    sc["long"] = {**sc["nominal"], "horizon": 2.6}
    res, met, settings = run_scenario(replace(model, scenarios=freeze(sc)), "long", tmp_path)
    t_hold = np.log(1.8 / 0.99) / 0.3
    assert settings["seom"]["hold_time"] == pytest.approx(t_hold, rel=2e-3)
    held = (res.status & 8) != 0
    assert not np.any(held[res.t < t_hold - 2e-3]) and np.all(held[res.t > t_hold + 2e-3])
    assert not np.any(res.status & 4)                      # no division guard: a stays away
    assert np.all(np.isfinite(res.u))
    lo, hi = settings["input_limits"]
    assert res.u.min() >= lo - 1e-12 and res.u.max() <= hi + 1e-12


def test_running_into_the_singular_time_without_hold_is_guarded(model, tmp_path):
    """seom: {hold: null} runs the thesis's blend into t*: the step flags the guard there
    and stays bounded."""
    from dataclasses import replace

    from smcgen.ir import freeze, thaw
    sc = thaw(model.scenarios)
    sc["long"] = {**sc["nominal"], "horizon": 2.6, "controller": {"seom": {"hold": None}}}
    res, met, settings = run_scenario(replace(model, scenarios=freeze(sc)), "long", tmp_path)
    assert any("singular time" in w for w in settings["warnings"])
    assert settings["seom"]["hold_time"] is None
    near = (res.t > 2.2) & (res.t < 2.45)
    assert np.any(res.status[near] & 4)                    # division guard around t*
    assert not np.any(res.status & 8)
    assert np.all(np.isfinite(res.u))
    lo, hi = settings["input_limits"]
    assert res.u.min() >= lo - 1e-12 and res.u.max() <= hi + 1e-12


def test_observer_with_the_chapter_3_scheme(tmp_path):
    """The observer is available to adaptive_smc too: ch. 3 CSTR measuring only x2."""
    from dataclasses import replace

    from smcgen.ir import freeze, thaw
    m3 = load_model(MODELS / "ch3_cstr.yaml")
    sc = thaw(m3.scenarios)
    sc["observed"] = {**sc["nominal"], "controller": {"observer": {
        "measured": "x2", "poles": [-3.0], "switching_gain": 1.0, "boundary_layer": 0.05}}}
    res, met, settings = run_scenario(replace(m3, scenarios=freeze(sc)), "observed", tmp_path)
    assert settings["observer"]["measured"] == "x2"
    t01 = settled_within(res.t, res.y, 0.01)
    assert t01 is not None and t01 < 30
