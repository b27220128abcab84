"""Former internal errors and silent wrong results of the analysis and the fitting code.

- an observer whose measured state cannot see the others (singular observability matrix);
- ``bounds: auto`` over a region where the uncertainty is undefined (NaN samples were
  skipped and a finite b_min / f_max reported);
- ``smcgen identify`` on very slow or very fast data (the starting guess fell outside the
  fixed bounds of the fit: scipy's ValueError, exit 1).

Each must end with exit 2 and a message saying what is wrong and what to change, or with
a correct result; never with an internal error (exit 1).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

from smcgen.analysis.bounds import b_min, f_max
from smcgen.analysis.observer import observer_gains
from smcgen.cli import main
from smcgen.errors import AnalysisError
from smcgen.model.identify import _model_step, identify

# ---------------------------------------------------------------- observer observability

OBSERVER_MODEL = """\
smcgen: 1
name: decoupled_observer
title: x3 is decoupled from the measured x1
time_unit: s
states:
  x1: 0.0
  x2: 0.0
  x3: 0.0
input:
  u: 0.0
output: x1
dynamics:
  x1: -x1 + x2 + u
  x2: -2*x2
  x3: -3*x3
measured: [x1]
input_limits: [-5, 5]
controller:
  scheme: adaptive_smc
  sample_time: 0.01
  sliding: {c: [1.0]}
  beta: 0.05
  gain: {k0: 1.0, gamma: 1.0}
  bounds: {f_max: 0.5, b_min: 0.6}
  observer:
    measured: x1
    poles: [-4, -4]
    switching_gain: 2.0
    boundary_layer: 0.01
"""

UNOBSERVABLE = ("the states x3 are not observable from x1 (the observability matrix of the "
                "linearization is singular); measure another state or remove the observer")


def _run(argv, capsys):
    rc = main(argv)
    out = capsys.readouterr()
    assert "internal error" not in out.err and "Traceback" not in out.err, out.err
    return rc, out


@pytest.mark.parametrize("command", ["analyze", "compile"])
def test_unobservable_state_is_an_analysis_error(tmp_path, capsys, command):
    path = tmp_path / "decoupled_observer.yaml"
    path.write_text(OBSERVER_MODEL)
    argv = [command, str(path)] + (["--out", str(tmp_path / "out")] if command == "compile"
                                   else [])
    rc, out = _run(argv, capsys)
    assert rc == 2, out.err
    assert UNOBSERVABLE in out.err, out.err


def test_observable_variant_still_compiles(tmp_path, capsys):
    # x3 coupled into x2: all three states are seen from x1
    path = tmp_path / "coupled_observer.yaml"
    path.write_text(OBSERVER_MODEL.replace("x2: -2*x2", "x2: -2*x2 + x3"))
    rc, out = _run(["analyze", str(path)], capsys)
    assert rc == 0, out.err


def test_observer_overflowing_observability_matrix_is_an_analysis_error():
    # entries of C A^k overflow double precision: neither an SVD failure nor "observable"
    x = sp.symbols("x1:5", real=True)
    f = [-x[0] + 1e200 * x[1], -x[1] + 1e200 * x[2], -x[2] + 1e200 * x[3], -x[3]]
    with pytest.raises(AnalysisError, match="overflows double precision.*remove the observer"):
        observer_gains(["x1", "x2", "x3", "x4"], f, list(x), "x1", [-1, -1, -1], 1.0)


def test_observer_nan_in_observability_matrix_is_an_analysis_error():
    # inf - inf in C A^2 gives NaN, on which the rank test raised LinAlgError
    x = sp.symbols("x1:5", real=True)
    f = [1e200 * x[1] + 1e200 * x[2], 1e200 * x[3], -1e200 * x[3], -x[3]]
    with pytest.raises(AnalysisError, match="observer"):
        observer_gains(["x1", "x2", "x3", "x4"], f, list(x), "x1", [-1, -1, -1], 1.0)


# ---------------------------------------------------------------- bounds: auto, NaN samples

TANK_MODEL = """\
smcgen: 1
name: tank
title: tank with an outflow through a valve
time_unit: s
uncertain:
  e_g: {nominal: 0.0, range: [-0.1, 0.1]}
states:
  h: 1.0
input:
  u: 1.0
output: h
dynamics:
  h: -sqrt(h) + u
uncertainty:
  h: UNCERTAINTY
input_limits: [-1, 1]
region:
  h: [LOW, 2.0]
controller:
  scheme: adaptive_smc
  sample_time: 0.01
  sliding: {c: [1.0]}
  beta: 0.05
  gain: {k0: 1.0, gamma: 1.0}
  bounds: auto
"""


def _tank(tmp_path, uncertainty, low):
    path = tmp_path / "tank.yaml"
    path.write_text(TANK_MODEL.replace("UNCERTAINTY", uncertainty).replace("LOW", str(low)))
    return path


def test_b_min_over_a_region_where_the_uncertainty_is_undefined(tmp_path, capsys):
    # Δa = e_g sqrt(h) is NaN for h < 0; b_min was reported as 1 (every sample skipped)
    path = _tank(tmp_path, "e_g*sqrt(h)*u", -0.5)
    for argv in (["analyze", str(path)], ["compile", str(path), "--out", str(tmp_path / "o")]):
        rc, out = _run(argv, capsys)
        assert rc == 2, out.err
        for fragment in ("bounds: auto", "Δa(x) (3.17) is undefined (NaN)", "h = h_op - ",
                         "e_g = ", "narrow `region`", "fix the formula"):
            assert fragment in out.err, out.err


def test_f_max_over_a_region_where_the_uncertainty_is_undefined(tmp_path, capsys):
    # b = -sqrt(h) enters f = Δb - Δa b/a: NaN for h < 0, silently replaced by 0 before
    path = _tank(tmp_path, "e_g*u", -0.5)
    rc, out = _run(["compile", str(path), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2, out.err
    for fragment in ("f(x) = Δb − Δa b/a (3.16) is undefined (NaN)", "h = h_op - ", "e_g = ",
                     "narrow `region`"):
        assert fragment in out.err, out.err


@pytest.mark.parametrize("uncertainty", ["e_g*sqrt(h)*u", "e_g*u"])
def test_bounds_over_a_region_where_the_model_is_defined(tmp_path, capsys, uncertainty):
    path = _tank(tmp_path, uncertainty, 0.1)
    rc, out = _run(["compile", str(path), "--out", str(tmp_path / "o")], capsys)
    assert rc == 0, out.err


def test_bounds_functions_name_the_point():
    h, e = sp.symbols("h e_g", real=True)
    box, unc = {h: (-1.5, 1.0)}, {e: (-0.1, 0.1)}
    # a(x) = 1, Δa = e sqrt(1 + h) (deviation h from h_op = 1)
    with pytest.raises(AnalysisError, match=r"undefined \(NaN\) at the point of the region "
                                            r"h = h_op - [0-9.]+, e_g = -?0\.1"):
        b_min(1, e * sp.sqrt(1 + h), [h], box, unc, {})
    with pytest.raises(AnalysisError, match=r"f\(x\).*undefined \(NaN\).*h = h_op - "):
        f_max(1, -sp.sqrt(1 + h), e, 0, [h], box, unc, {})
    # an uncertainty infinite in the region (here at its corner h = h_op - 1.5) has no
    # bound either
    with pytest.raises(AnalysisError, match="is infinite at the point of the region "
                                            "h = h_op - 1.5, e_g = "):
        f_max(1, 0, 0, e / (h + 1.5), [h], box, unc, {})
    # defined over the whole region: the former values
    assert b_min(1, e * sp.sqrt(2 + h), [h], box, unc, {}).value == pytest.approx(
        1 - 0.1 * np.sqrt(3), rel=1e-3)
    assert f_max(1, -sp.sqrt(2 + h), e, 0, [h], box, unc, {}).value == pytest.approx(
        0.1 * np.sqrt(3), rel=1e-6)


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
