"""python-control interop (issue 13 item 2): the linearization as control objects, and
transfer-function processes from control objects.

The cross-checks are against python-control's own poles, zeros and DC gain (an
independent implementation), and the DC gain against P̃(0)/det(−A) from the analysis's
zero polynomial (4.8).
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import smcgen
from smcgen.errors import ModelError

ct = pytest.importorskip("control")

STATE_SPACE = ["ch3_cstr", "ch4_vdv_nonisothermal", "ch5_cstr", "cstr_unstable",
               "chemostat_nmp", "tanks_rd3", "ex2_4_vdv_isothermal"]


@pytest.fixture(scope="module", params=STATE_SPACE)
def analysis(request):
    return smcgen.analyze(smcgen.load_model(MODELS / f"{request.param}.yaml"))


def _close(a, b, tol=1e-7):
    a, b = np.sort_complex(np.asarray(a, complex)), np.sort_complex(np.asarray(b, complex))
    assert a.shape == b.shape, (a, b)
    assert np.allclose(a, b, rtol=tol, atol=tol), (a, b)


def test_state_space_round_trip(analysis):
    lin = analysis.linearization
    sys = lin.to_control()
    model = analysis.model
    assert sys.state_labels == list(model.state_space.states)
    assert sys.input_labels == [model.state_space.input]
    _close(ct.poles(sys), lin.poles)
    _close(ct.zeros(sys), lin.zeros, 1e-6)
    # G(0) = P̃(0) / det(0·I − A), the analysis's zero polynomial (4.8) at s = 0
    dc = lin.zero_polynomial[-1] / np.linalg.det(-np.asarray(lin.A))
    assert ct.dcgain(sys) == pytest.approx(dc, rel=1e-9)


def test_transfer_function_and_pade_delay(analysis):
    lin = analysis.linearization
    g = lin.to_control_tf()
    assert g.input_labels == [analysis.model.state_space.input]
    _close(ct.poles(g), lin.poles, 1e-6)
    sys = lin.to_control()
    for w in (0.0, 0.1, 1.0, 10.0):                         # the same frequency response
        w = w / min(abs(p) for p in lin.poles)
        assert abs(g(1j * w) - sys(1j * w)) <= 1e-8 * abs(sys(1j * w))
    gd = lin.to_control_tf(delay="pade", pade_order=3)
    dc = lin.zero_polynomial[-1] / np.linalg.det(-np.asarray(lin.A))
    assert ct.dcgain(gd) == pytest.approx(dc, rel=1e-9)    # e^{-θs} has gain 1 at s = 0
    if lin.delay > 0:
        assert len(ct.poles(gd)) == len(lin.poles) + 3
        w = 0.3 / lin.delay                                  # where Padé(3) is accurate
        exact = g(1j * w) * np.exp(-1j * w * lin.delay)
        assert abs(gd(1j * w) - exact) <= 1e-4 * abs(exact)
    with pytest.raises(ValueError):
        lin.to_control_tf(delay="exact")


def test_output_label_is_the_state_it_names():
    a = smcgen.analyze(smcgen.load_model(MODELS / "cstr_unstable.yaml"))
    assert a.linearization.to_control().output_labels == ["T"]
    assert a.linearization.delay == pytest.approx(0.1)


def test_model_from_control_siso():
    m = smcgen.model_from_control(ct.tf([-0.5, 1.0], [4.0, 4.0, 1.0]), name="sopdt_zero",
                                  delay=2.0, time_unit="min", input_limits=[-1, 1])
    an = smcgen.analyze(m)
    assert an.tf.theta == 2.0
    _close(an.tf.poles, [-0.5, -0.5], 1e-6)
    _close(an.tf.zeros, [2.0])
    assert an.tf.minimum_phase is False
    assert an.tf.gain == pytest.approx(1.0)


def test_model_from_control_state_space_and_matrix():
    sys = ct.ss([[-1.0, 0.0], [1.0, -2.0]], [[1.0], [0.0]], [[0.0, 1.0]], 0)
    m = smcgen.model_from_control(sys, name="two_lags", delay=0.5)
    assert smcgen.analyze(m).tf.gain == pytest.approx(0.5)
    wb = ct.tf([[[12.8], [-18.9]], [[6.6], [-19.4]]],
               [[[16.7, 1.0], [21.0, 1.0]], [[10.9, 1.0], [14.4, 1.0]]])
    m = smcgen.model_from_control(wb, name="wood_berry", delay=[[1, 3], [7, 3]])
    assert len(m.transfer) == 2 and m.transfer[1][0].theta == 7.0
    assert m.transfer[0][1].num == (-18.9,)


@pytest.mark.parametrize("sys,kw,message", [
    (ct.tf([1.0], [1.0, -0.5], 0.1), {}, "discrete time"),
    (ct.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [2.0, 1.0]]]), {}, "square"),
    (ct.tf([1.0], [1.0, 1.0]), {"delay": -1.0}, "delay"),
    (ct.tf([1.0], [1.0, 1.0]), {"delay": [[1.0, 2.0]]}, "delay"),
    ("not a system", {}, "control.TransferFunction"),
    (ct.tf([1.0], [1.0, 1.0]), {"name": "Bad Name"}, "name"),
])
def test_model_from_control_errors(sys, kw, message):
    kw = {"name": "p", **kw}
    with pytest.raises(ModelError, match=message):
        smcgen.model_from_control(sys, **kw)


@pytest.mark.parametrize("num,den,form", [
    ([2.0], [5.0, 1.0], "FOPDT"),
    ([1.0], [4.0, 4.0, 1.0], "SOPDT"),
    ([-0.5, 1.0], [4.0, 4.0, 1.0], "SOPDT_ZERO"),
    ([1.0], [1.0, 5.0, 10.0, 10.0, 5.0, 1.0], "RATIONAL"),
    ([1.0], [1.0, 0.0], "RATIONAL"),                       # an integrator has no named form
    ([1.0, 1.0], [1.0, 1.0, 0.0], "RATIONAL"),             # ... nor one with a zero
    ([1.0, 1.0], [1.0, -1.0, 2.0], "RATIONAL"),            # unstable: not the SOPDT of (2.20)
])
def test_named_forms_keep_the_transfer_function(num, den, form):
    """The named form of §2 chosen for a low-order element has the object's own poles,
    zeros and DC gain (python-control's, computed from ``num``/``den`` directly)."""
    sys = ct.tf(num, den)
    an = smcgen.analyze(smcgen.model_from_control(sys, name="p", delay=1.0))
    assert an.model.transfer[0][0].form.name == form
    # as monic polynomials: the roots of (s + 1)^5 are only good to ~eps^(1/5) either way
    for ours, theirs in ((an.tf.poles, ct.poles(sys)), (an.tf.zeros, ct.zeros(sys))):
        assert np.allclose(np.poly(ours), np.poly(theirs), rtol=1e-9, atol=1e-9)
    if den[-1] != 0:
        assert an.tf.gain == pytest.approx(ct.dcgain(sys), rel=1e-12)
