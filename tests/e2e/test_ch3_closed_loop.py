"""Chapter 3 CSTR in closed loop with the compiled controller: the thesis claims as metrics.

An independent prototype (docs/method.md, Conventions) settles the nominal, disturbance,
held-parameter and delay-error cases, fails without the predictor, and leaves an
offset of ~0.02 after a physical ±25 % change of Da, φ, B with β = 0.05.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS
from scipy.integrate import solve_ivp

from smcgen.pipeline import load_model
from smcgen.scenario import run_scenario
from smcgen.scenario.plant import plant_for_scenario
from smcgen.sim.closed_loop import run_closed_loop
from smcgen.sim.metrics import settled_within

SETTLE = ["nominal", "disturbances", "disturbances_x0b", "params_plus25_held",
          "params_minus25_held", "delay_minus10", "delay_plus10"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    model = load_model(MODELS / "ch3_cstr.yaml")
    out = tmp_path_factory.mktemp("build")
    return {name: run_scenario(model, name, out) for name in model.scenarios}


@pytest.mark.parametrize("engine", ["compiled", "reference"])
def test_compiled_runner_equals_python_loop(runs, engine, tmp_path):
    """The whole-scenario C runner, the Python loop with the C step, and the Python loop
    with the Python reference step give the same closed loop."""
    model = load_model(MODELS / "ch3_cstr.yaml")
    for name in ("nominal", "disturbances", "params_minus25", "delay_plus10"):
        res, met, _ = runs[name]
        other, omet, _ = run_scenario(model, name, tmp_path, engine)
        assert np.abs(res.x - other.x).max() < 1e-9, name
        assert np.abs(res.u - other.u).max() < 1e-9, name
        assert (res.status == other.status).all()
        assert omet["iae"] == pytest.approx(met["iae"], rel=1e-9)


@pytest.mark.parametrize("name", SETTLE)
def test_settles(runs, name):
    res, met, _ = runs[name]
    t01 = settled_within(res.t, res.y, 0.01)        # |y| < 0.01 and stays
    assert t01 is not None and t01 < 30.0, t01
    assert met["max_abs_u"] <= 10.0
    assert not met["status_flags"] & 1               # no bad measurement


def test_disturbances_enter_at_20(runs):
    res, *_ = runs["disturbances"]
    before = res.t < 20
    assert np.abs(res.y[before & (res.t > 10)]).max() < 1e-3
    assert np.abs(res.y[(res.t > 20) & (res.t < 23)]).max() > 0.01   # visible kick


def test_without_predictor_fails(runs):
    res, met, _ = runs["without_predictor"]
    assert settled_within(res.t, res.y, 0.01) is None
    late = res.t > 40
    assert np.abs(res.y[late]).max() > 0.1          # diverges or limit-cycles
    assert met["saturated_time"] > 10.0
    assert met["iae"] > 20 * runs["nominal"][1]["iae"]


@pytest.mark.parametrize("name", ["params_plus25", "params_minus25"])
def test_physical_parameter_change_leaves_boundary_layer_offset(runs, name):
    res, met, _ = runs[name]
    off = abs(met["final_error"])
    assert 0.01 < off < 0.03                         # ~0.02 expected (docs/method.md)
    tail = res.y[res.t > 50]
    assert np.ptp(tail) < 1e-3                       # a steady offset, not an oscillation
    fixed, fmet, settings = runs[name + "_beta001"]
    assert settings["beta"] == 0.01
    assert abs(fmet["final_error"]) < 0.01
    assert fmet["tv_u"] < 2 * met["tv_u"] + 5        # and no chattering


def test_commands_stay_within_limits(runs):
    for name, (res, _, settings) in runs.items():
        lo, hi = settings["input_limits"]
        assert res.u.min() >= lo - 1e-12 and res.u.max() <= hi + 1e-12, name


def _radau_reference(plant, u_seq, ts, theta, horizon, dist):
    """Method of steps with solve_ivp(Radau): the delayed input is piecewise constant."""
    n_steps = int(round(horizon / ts))
    x = plant.x0.copy()
    out = [x.copy()]
    edges = set()
    for k in range(n_steps + int(theta / ts) + 2):
        edges.add(k * ts + theta)
    for _, _, start in dist:
        edges.add(start)
    grid = sorted(e for e in edges if 0 < e < horizon) + [horizon]
    t0 = 0.0
    sample_edges = [k * ts for k in range(1, n_steps + 1)]
    points = []
    for p in sorted(set(grid) | set(sample_edges)):
        if not points or p - points[-1] > 1e-9:     # floating duplicates of one instant
            points.append(p)
    for t1 in points:
        mid = 0.5 * (t0 + t1)
        j = int(np.floor((mid - theta) / ts + 1e-12))
        u = u_seq[j] if j >= 0 else 0.0
        d = np.zeros(len(x))
        for idx, val, start in dist:
            if mid >= start:
                d[idx] += val
        sol = solve_ivp(lambda _t, z, u=u, d=d: plant.rhs(z, u) + d, (t0, t1), x, method="Radau",
                        rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        if any(abs(t1 - s) < 1e-9 for s in sample_edges):
            out.append(x.copy())
        t0 = t1
    return np.array(out[:n_steps])


@pytest.mark.parametrize("delay, dist_from", [(0.5, 2.5), (0.505, 2.503)])
def test_plant_trajectory_agrees_with_radau(runs, delay, dist_from):
    model = load_model(MODELS / "ch3_cstr.yaml")
    res_nominal, *_ = runs["disturbances"]
    sc = dict(model.scenarios["disturbances"])
    sc["plant"] = {"delay": delay}
    sc["disturbances"] = [{"state": "x1", "value": 0.05, "from": dist_from},
                          {"state": "x2", "value": 0.2, "from": dist_from}]
    plant = plant_for_scenario(model, sc)
    ts, horizon = 0.01, 5.0
    u_seq = res_nominal.u[: int(horizon / ts)]
    ours = run_closed_loop(plant, None, ts, horizon, u_sequence=u_seq, fastest_rate=1.0)
    ref = _radau_reference(plant, u_seq, ts, delay, horizon, plant.disturbances)
    assert np.abs(ours.x - ref).max() < 1e-6
