"""The transfer-function plant of a linear model (thesis §2.1) in the open loop of
smcgen.sim.closed_loop, against an independent method-of-steps integration."""
from __future__ import annotations

import numpy as np
from conftest import MODELS
from scipy.integrate import solve_ivp

from smcgen.pipeline import load_model
from smcgen.scenario.plant import plant_for_scenario
from smcgen.sim.closed_loop import run_closed_loop


def test_transfer_function_plant_against_method_of_steps():
    """SOPDT plant with delay (Ex 2.2 mismatch) vs solve_ivp of y'' = ... with u(t − θ)."""
    model = load_model(MODELS / "ex2_2_sopdt.yaml")
    sc = model.scenarios["mismatch"]
    plant = plant_for_scenario(model, sc, ["y"])
    ts, horizon, theta = 0.1, 30.0, 6.0
    rng = np.random.default_rng(0)
    u_seq = np.repeat(rng.uniform(-1, 1, 30), 10)            # a staircase input
    ours = run_closed_loop(plant, None, ts, horizon, u_sequence=u_seq, fastest_rate=0.3)
    # 11 y'' + 2 y' + y = u(t − 6), integrated piece by piece (no Padé approximation)
    z = np.zeros(2)
    ref = [0.0]
    for k in range(int(horizon / ts) - 1):
        j = k - int(round(theta / ts))
        u = u_seq[j] if j >= 0 else 0.0
        sol = solve_ivp(lambda _t, v, u=u: [v[1], (u - 2 * v[1] - v[0]) / 11.0],
                        (k * ts, (k + 1) * ts), z, method="Radau", rtol=1e-10, atol=1e-12)
        z = sol.y[:, -1]
        ref.append(z[0])
    assert np.abs(ours.y - np.array(ref)).max() < 1e-6
