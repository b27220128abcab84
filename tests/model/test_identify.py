"""Identification of FOPDT/SOPDT/SOPDT-with-zero models (thesis §2.1.5, Example 2.3)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.cli import main
from smcgen.model import load_model, load_step_response
from smcgen.model.identify import _model_step, identify, step_from_data, step_from_tf


def test_example_2_3_sopdt_fit():
    # true plant e^{-2s}/(s+1)^5; thesis SOPDT a1 = 0.2291, a2 = 0.8465, b1 = 0.2291, θ = 3.3
    tau_t = 1 / math.sqrt(0.2291)
    zeta_t = 0.8465 * tau_t / 2
    t, y = step_from_tf(load_model(MODELS / "ex2_3_high_order.yaml").transfer[0][0])
    res = identify("sopdt", t, y)
    p = res.params
    assert p["K"] == pytest.approx(1.0, abs=0.01)
    assert res.nrmse < 0.02
    assert p["tau"] == pytest.approx(tau_t, rel=0.06)
    assert p["zeta"] == pytest.approx(zeta_t, rel=0.06)
    assert p["theta"] == pytest.approx(3.3, rel=0.06)
    # docs/method.md: static gain 1 and a2/a1 + θ ≈ 7, the true mean residence time (5 lags + 2)
    assert 2 * p["zeta"] * p["tau"] + p["theta"] == pytest.approx(7.0, rel=0.03)


def _write_csv(path, t, u, y):
    rows = "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(t, u, y))
    path.write_text("t,u,y\n" + rows)
    return path


@pytest.mark.parametrize("kind, truth", [
    ("sopdt", {"K": 2.0, "tau": 3.0, "zeta": 0.7, "theta": 1.5}),
    ("fopdt", {"K": -1.5, "tau": 4.0, "theta": 2.0}),
    ("sopdt", {"K": 0.5, "tau": 2.0, "zeta": 1.6, "theta": 0.8}),
])
def test_noisy_csv_recovers_known_parameters(tmp_path, kind, truth):
    t = np.arange(0.0, 50.0, 0.1)
    step_at, du, y0 = 2.0, 1.0, 3.0
    u = np.where(t >= step_at, 0.5 + du, 0.5)
    y_clean = y0 + du * _model_step(kind, truth, t - step_at) * (t >= step_at)
    rng = np.random.default_rng(4)
    y = y_clean + rng.normal(0.0, 0.01 * abs(truth["K"] * du), size=len(t))   # σ = 1 % of step
    data = load_step_response(_write_csv(tmp_path / "step.csv", t, u, y))
    res = identify(kind, *step_from_data(data))
    for k, v in truth.items():
        assert res.params[k] == pytest.approx(v, rel=0.05), (k, res.params)


def test_sopdt_with_zero_recovers_an_inverse_response():
    truth = {"b2": 1.2259, "b1": 9.1785, "a2": 10.6375, "a1": 18.2149, "theta": 1.0956}
    t = np.linspace(0, 6, 1201)
    y = _model_step("sopdt_zero", truth, t)
    assert y.min() < 0 < y[-1]                        # inverse response
    res = identify("sopdt_zero", t, y)
    for k, v in truth.items():
        assert res.params[k] == pytest.approx(v, rel=0.01), (k, res.params)
    assert res.nrmse < 1e-4


def test_cli_json_and_model_file(tmp_path, capsys):
    out = tmp_path / "ex23_sopdt.yaml"
    code = main(["identify", str(MODELS / "ex2_3_high_order.yaml"), "--model", "sopdt",
                 "--json", "--out", str(out), "--plot", str(tmp_path / "fit.png")])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(obj) == {"model", "K", "tau", "zeta", "theta", "nrmse"} and obj["model"] == "sopdt"
    m = load_model(out)                               # a valid model file ...
    assert m.transfer[0][0].params["tau"] == pytest.approx(obj["tau"], rel=1e-5)
    assert m.controller["scheme"] == "sopdt_smc"      # ... with a controller section
    assert (tmp_path / "fit.png").stat().st_size > 1000
    code = main(["identify", str(MODELS / "ex2_3_high_order.yaml"), "--model", "sopdt_zero",
                 "--json"])
    assert set(json.loads(capsys.readouterr().out)) == {"model", "b2", "b1", "a2", "a1",
                                                        "theta", "nrmse"}


@pytest.mark.parametrize("rows, fragment", [
    ("t,u,y\n0,0,0\n2,1,1\n1,1,2\n" + "".join(f"{3 + i},1,1\n" for i in range(10)),
     "does not increase"),
    ("t,u,y\n" + "".join(f"{i},{int(i > 2)},{'nan' if i == 5 else i}\n" for i in range(12)),
     "y is nan"),
    ("t,u,y\n0,0,0\n1,1,0\n2,1,1\n", "only 3 samples"),
    ("t,u,y\n" + "".join(f"{i},1,{i}\n" for i in range(12)), "no excitation"),
    ("t,u,y\n" + "".join(f"{i},{int(2 < i < 6)},{i}\n" for i in range(12)), "not a step test"),
])
def test_bad_csv_exits_2_with_reason(tmp_path, capsys, rows, fragment):
    p = tmp_path / "bad.csv"
    p.write_text(rows)
    code = main(["identify", str(p), "--model", "sopdt"])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert fragment in captured.err
