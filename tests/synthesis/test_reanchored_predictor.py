"""The re-anchored predictor (issue 11): with the exact model it predicts the plant.

x̂(t+θ|t) is the nominal model integrated by RK4 from the measured x(t) over the θ/T_s
commands in flight. The plant here is a hand-written NumPy right-hand side
(tests/numpy_plants.py) integrated by SciPy's DOP853 with rtol 1e-10, its input the
controller's commands held over each sample and delayed by θ; the reference controller
runs the closed loop on it. At every sample, before the step, the reference's
``_predict`` of the true state must equal the true state θ later.

The tolerance is the RK4 error itself, estimated at each sample by Richardson
extrapolation of an independent RK4 over the same commands with step h and h/2
(error(h) ≈ 16/15 |x_h − x_{h/2}|), plus the ODE solver's tolerance.

The thesis predictor (3.20) on the same unstable CSTR integrates its models open loop:
they leave the region (to the lower steady state) within half a minute, and a start below
the operating point runs the reactor away, which the re-anchored form does not.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from conftest import MODELS
from numpy_plants import Cstr, Tanks, rk4_step, simulate
from scipy.integrate import solve_ivp

from smcgen.pipeline import load_model, synthesize
from smcgen.runtime.reference import make_reference

#: model -> (plant class, overrides forcing/choosing the predictor, deviation start)
CASES = {
    # the model's own choice: unstable pole -> re-anchored (checked below)
    "cstr_unstable": (Cstr, None, (0.0, 2.0)),
    # a stable ρ = 3 process with sqrt outflows, a 10 s delay given to the predictor
    "tanks_rd3": (Tanks, {"predictor": {"delay": 10.0, "form": "reanchored"}},
                  (0.0, 0.0, -2.0)),
}
SOLVER_RTOL = 1e-10


@functools.cache
def law_of(name: str, form: str | None = None):
    _, over, _ = CASES[name]
    if form is not None:
        over = {"predictor": {"form": form}}
    return synthesize(load_model(MODELS / f"{name}.yaml"), over)


def closed_loop_predictions(name: str, n: int):
    """Closed loop on the SciPy plant; per sample k the reference's x̂ (before its step),
    an independent RK4 prediction with h and h/2, and the true states X."""
    cls, _, x0 = CASES[name]
    plant = cls()
    law = law_of(name)
    ref = make_reference(law)
    ints = law.int_constants
    d, nbuf = ints["DELAY_STEPS"], ints["NBUF"]
    ts = law.constants["TS"]
    pred = law.functions["pred"]
    h, sub = float(pred.h), int(pred.steps)
    xop = np.array(plant.x_op)

    def f(xd, u):                       # deviation coordinates: rtol acts on the deviation
        return plant.rhs(xop + xd, u)

    x = np.array(x0, float)
    X, XH, RK, U = [], [], [], []
    for k in range(n):
        X.append(x.copy())
        XH.append(np.array(ref._predict(list(x))))
        in_flight = [plant.u_op + ref.ubuf[(ref.head + j) % nbuf] for j in range(d)]
        xa, xb = x.copy(), x.copy()
        for u in in_flight:
            xa = rk4_step(f, xa, u, h, sub)
            xb = rk4_step(f, xb, u, h / 2, 2 * sub)
        RK.append(16.0 / 15.0 * np.abs(xa - xb))
        U.append(ref.step(list(xop + x)))
        ua = U[k - d] if k >= d else plant.u_op      # delayed by θ = d samples
        sol = solve_ivp(lambda t, z, ua=ua: f(z, ua), (0.0, ts), x, method="DOP853",
                        rtol=SOLVER_RTOL, atol=1e-12)
        assert sol.success
        x = sol.y[:, -1]
    return law, np.array(X), np.array(XH), np.array(RK), np.array(U)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_prediction_is_the_state_one_delay_later(name):
    law, X, XH, est, U = closed_loop_predictions(name, 300)
    d = law.int_constants["DELAY_STEPS"]
    assert law.int_constants["REANCHOR"] == 1 and d == 10
    assert law.settings["predictor"]["form"] == "reanchored"
    err = np.abs(XH[:-d] - X[d:])              # x̂(t_k + θ | t_k) vs x(t_k + θ)
    # solver: rtol on deviations of at most ~10 units over d samples
    floor = d * SOLVER_RTOL * 10.0 + 1e-10
    tol = 1.5 * est[:-d] + floor
    worst = np.unravel_index(np.argmax(err - tol), err.shape)
    assert np.all(err <= tol), (worst, err[worst], tol[worst])
    # the check bites: the commands moved (saturated start), the state moved by whole units
    assert np.ptp(U) > 3.0
    assert np.max(np.abs(X[d:] - X[:-d])) > 0.5
    # and the error is small in absolute terms: RK4 at λ_max h = 0.03 is ~2e-7 of a kelvin
    assert err.max() < 1e-6


def test_the_thesis_form_mispredicts_where_the_reanchored_one_is_exact():
    """Same check with predictor.form = thesis on the CSTR: x̂ = x + x* − x̃ is exact for a
    linear model only; its open-loop models drift to the lower steady state."""
    plant = Cstr()
    law = law_of("cstr_unstable", "thesis")
    assert law.int_constants["REANCHOR"] == 0
    assert any("diverges" in n for n in law.notes)
    ref = make_reference(law)
    d = law.int_constants["DELAY_STEPS"]
    xs = []
    t, X, U = simulate(plant, ref, 2.0, x0=[plant.x_op[0], plant.x_op[1] + 2.0],
                       before_step=lambda k, x: xs.append(list(ref.xs)),
                       substeps=20)
    xs = np.array(xs)
    # the delay-free model x* runs open loop to the lower steady state (T = 324.5 K)
    assert np.max(np.abs(xs[:, 1])) > 20.0
    assert t[np.argmax(np.abs(xs[:, 1]) > 10.0)] < 0.6        # out of the ±10 K region
    # prediction error of the thesis form along this run, in kelvin
    ref2 = make_reference(law)
    errs = []
    for k in range(len(t) - d):
        xk = list(X[k] - np.array(plant.x_op))
        errs.append(abs(ref2._predict(xk)[1] - (X[k + d, 1] - plant.x_op[1])))
        ref2.step(list(X[k]))
    # measured 1.87 K (at t = 0.57 min); the re-anchored form's error is 2e-7 K
    assert max(errs) > 1.0


@pytest.mark.parametrize("start, thesis_max, reanchored_max", [
    # the nominal scenario (T_op + 2 K): both hold; the thesis's models drift to the lower
    # steady state, where x* − x̃ still approximates the response: max |T − T_op| = 3.18 K
    # for both (the peak is the first 0.1 min, before anything is predicted)
    (+2.0, (3.0, 3.4), (3.0, 3.4)),
    # the mirrored start (T_op − 2 K): heating drives x* towards the upper steady state
    # and the thesis loop runs the reactor away (+123 K); re-anchored: 2.86 K
    (-2.0, (100.0, np.inf), (2.5, 3.2)),
])
def test_thesis_versus_reanchored_in_closed_loop(start, thesis_max, reanchored_max):
    plant = Cstr()
    peaks, finals = {}, {}
    for form in ("thesis", "reanchored"):
        _, X, _ = simulate(plant, make_reference(law_of("cstr_unstable", form)), 10.0,
                           x0=[plant.x_op[0], plant.x_op[1] + start])
        peaks[form] = float(np.nanmax(np.abs(X[:, 1] - plant.x_op[1])))
        finals[form] = abs(X[-1, 1] - plant.x_op[1])
    assert finals["reanchored"] < 1e-3
    assert thesis_max[0] < peaks["thesis"] < thesis_max[1], peaks
    assert reanchored_max[0] < peaks["reanchored"] < reanchored_max[1], peaks


def test_the_full_state_measured_in_another_order_is_the_full_state():
    from smcgen.model.loader import load_model_text
    text = (MODELS / "cstr_unstable.yaml").read_text()
    assert "measured: [CA, T]" in text
    swapped = synthesize(load_model_text(text.replace("measured: [CA, T]", "measured: [T, CA]"),
                                         "cstr_swapped.yaml"))
    assert list(swapped.measured) == ["T", "CA"]
    a, b = make_reference(law_of("cstr_unstable")), make_reference(swapped)
    ca, t = Cstr.x_op[0], Cstr.x_op[1] + 2.0
    for _ in range(20):
        assert b.step([t, ca]) == pytest.approx(a.step([ca, t]), rel=1e-12)
