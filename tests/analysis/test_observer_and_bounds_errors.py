"""Former internal errors and silent wrong results of the analysis and of the observer design.

- an observer whose measured state cannot see the others (singular observability matrix;
  the gains are controller design, a SynthesisError since decision 69);
- ``bounds: auto`` over a region where the uncertainty is undefined (NaN samples were
  skipped and a finite b_min / f_max reported).

Each must end with exit 2 and a message saying what is wrong and what to change, or with
a correct result; never with an internal error (exit 1). The fitting code's counterparts
(``smcgen identify`` on very slow or very fast data) are
tests/model/test_identify_time_scale.py.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from smcgen.analysis.bounds import b_min, f_max
from smcgen.cli import main
from smcgen.errors import AnalysisError, SynthesisError
from smcgen.synthesis.observer import observer_gains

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
def test_unobservable_state_is_a_user_error(tmp_path, capsys, command):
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


def test_observer_overflowing_observability_matrix_is_a_synthesis_error():
    # entries of C A^k overflow double precision: neither an SVD failure nor "observable"
    x = sp.symbols("x1:5", real=True)
    f = [-x[0] + 1e200 * x[1], -x[1] + 1e200 * x[2], -x[2] + 1e200 * x[3], -x[3]]
    with pytest.raises(SynthesisError, match="overflows double precision.*remove the observer"):
        observer_gains(["x1", "x2", "x3", "x4"], f, list(x), "x1", [-1, -1, -1], 1.0)


def test_observer_nan_in_observability_matrix_is_a_synthesis_error():
    # inf - inf in C A^2 gives NaN, on which the rank test raised LinAlgError
    x = sp.symbols("x1:5", real=True)
    f = [1e200 * x[1] + 1e200 * x[2], 1e200 * x[3], -1e200 * x[3], -x[3]]
    with pytest.raises(SynthesisError, match="observer"):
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
