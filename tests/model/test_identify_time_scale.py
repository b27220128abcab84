"""Former internal errors of the fitting code: ``smcgen identify`` on very slow or very fast
data (the starting guess fell outside the fixed bounds of the fit: scipy's ValueError,
exit 1).

Each must end with exit 2 and a message saying what is wrong and what to change, or with
a correct result; never with an internal error (exit 1). The analysis's counterparts are
tests/analysis/test_observer_and_bounds_errors.py.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from smcgen.cli import main
from smcgen.model.identify import _model_step, identify


def _run(argv, capsys):
    rc = main(argv)
    out = capsys.readouterr()
    assert "internal error" not in out.err and "Traceback" not in out.err, out.err
    return rc, out


# ---------------------------------------------------------------- identify: time scale

def _tf_model(tmp_path, num, den):
    path = tmp_path / "tf.yaml"
    path.write_text(f"smcgen: 1\nname: tf\ntitle: tf\ntime_unit: s\n"
                    f"transfer_function: {{num: {num}, den: {den}}}\n")
    return path


def _identify_json(argv, capsys):
    rc, out = _run(argv + ["--json"], capsys)
    assert rc == 0, out.err
    return json.loads(out.out)


@pytest.mark.parametrize("kind", ["fopdt", "sopdt", "sopdt_zero"])
@pytest.mark.parametrize("time_constant", [1e9, 1e-9])
def test_identify_a_very_slow_or_very_fast_lag(tmp_path, capsys, kind, time_constant):
    # 1/(τ s + 1) with τ = 1e9 or 1e-9: the guess left the fixed bounds (exit 1)
    path = _tf_model(tmp_path, "[1]", f"[{time_constant}, 1]")
    obj = _identify_json(["identify", str(path), "--model", kind], capsys)
    assert obj["nrmse"] < 2e-4
    if kind == "sopdt_zero":
        assert obj["b1"] / obj["a1"] == pytest.approx(1.0, rel=1e-3)       # static gain
        # mean residence time of (−b2 s + b1) e^{−θs}/(s² + a2 s + a1)
        assert obj["a2"] / obj["a1"] + obj["b2"] / obj["b1"] + obj["theta"] == pytest.approx(
            time_constant, rel=1e-2)
    else:
        assert obj["K"] == pytest.approx(1.0, rel=1e-3)
        lag = obj["tau"] if kind == "fopdt" else 2 * obj["zeta"] * obj["tau"]
        assert lag + obj["theta"] == pytest.approx(time_constant, rel=1e-2)


def test_identify_sopdt_zero_on_the_brief_example(tmp_path, capsys):
    # den [1, 1e-9]: 1e-9 ... a settling time of 8e9
    path = _tf_model(tmp_path, "[1e-9]", "[1, 1e-9]")
    obj = _identify_json(["identify", str(path), "--model", "sopdt_zero"], capsys)
    assert obj["nrmse"] < 1e-4
    assert obj["b1"] / obj["a1"] == pytest.approx(1.0, rel=1e-3)


def test_identify_a_long_csv_step_test(tmp_path, capsys):
    # a step test of 2e5 time units (beyond ~6e4, a1 = 4/τ0² fell below its bound 1e-9)
    truth = {"b2": 0.0, "b1": 2.0e-9, "a2": 1.0e-4, "a1": 1.0e-9, "theta": 5.0e3}
    t = np.linspace(0.0, 2.0e5, 2001)
    u = np.where(t >= 1.0e3, 1.0, 0.0)
    y = 5.0 + np.where(t >= 1.0e3, _model_step("sopdt_zero", truth, t - 1.0e3), 0.0)
    path = tmp_path / "long.csv"
    path.write_text("t,u,y\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n"
                                        for a, b, c in zip(t, u, y)))
    for kind in ("fopdt", "sopdt", "sopdt_zero"):
        obj = _identify_json(["identify", str(path), "--model", kind], capsys)
        assert obj["nrmse"] < 0.02, obj
    assert obj["b1"] / obj["a1"] == pytest.approx(2.0, rel=1e-3)
    assert obj["a1"] == pytest.approx(1.0e-9, rel=0.02)
    assert obj["theta"] == pytest.approx(5.0e3, rel=0.02)


def test_identify_is_invariant_under_a_change_of_time_unit():
    truth = {"K": 2.0, "tau": 3.0, "zeta": 0.7, "theta": 1.5}
    t = np.linspace(0.0, 40.0, 801)
    y = _model_step("sopdt", truth, t)
    ref = identify("sopdt", t, y).params
    for scale in (1e-7, 1e7):
        p = identify("sopdt", t * scale, y).params
        assert p["K"] == pytest.approx(ref["K"], rel=1e-6)
        assert p["zeta"] == pytest.approx(ref["zeta"], rel=1e-6)
        assert p["tau"] == pytest.approx(ref["tau"] * scale, rel=1e-6)
        assert p["theta"] == pytest.approx(ref["theta"] * scale, rel=1e-6, abs=1e-9 * scale)


def test_identify_data_that_cannot_be_fitted_is_a_model_error():
    from smcgen.errors import ModelError
    with pytest.raises(ModelError, match="at least 3 samples"):
        identify("fopdt", [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(ModelError, match="covers no time"):
        identify("fopdt", [0.0, 0.0, 0.0], [0.0, 1.0, 1.0])
