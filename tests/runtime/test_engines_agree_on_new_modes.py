"""The two engines agree on the modes beyond the thesis: the generated C (CasADi) and the
Python reference (SymPy lambdify) give the same commands, status bits and state over long
runs that exercise the re-anchored predictor, the integral action with its conditional
integration, setpoint changes (and a refused one), saturation and the outer loop of
``nmp_smc``."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import build, load
from smcgen.runtime.reference import make_reference

CASES = {
    # model: (settings the case must exercise, setpoint step in output units)
    "cstr_unstable": ({"REANCHOR": 1, "USE_INT": 1, "ANTI_WINDUP": 1}, 2.0),
    "tanks_rd3": ({"REANCHOR": 0, "USE_INT": 1}, 1.0),
    "chemostat_nmp": ({"USE_OUT": 1}, 0.1),
    "ch5_cstr": ({"USE_OBS": 1}, 0.05),      # smc_nfc: its setpoint, with the observer
}


def _close(a, b, rel=1e-9, scale=1.0):
    return abs(a - b) <= rel * max(abs(a), abs(b), scale)


@pytest.fixture(scope="module", params=sorted(CASES))
def engines(request, tmp_path_factory):
    name = request.param
    law = synthesize(load_model(MODELS / f"{name}.yaml"))
    built = build(generate(law), tmp_path_factory.mktemp(name))
    return name, law, load(built), make_reference(law)


def test_the_case_exercises_its_modes(engines):
    name, law, _, _ = engines
    want, _ = CASES[name]
    assert {k: law.int_constants[k] for k in want} == want
    if name == "chemostat_nmp":
        assert law.scheme == "nmp_smc"


def test_compiled_and_reference_agree_over_a_long_noisy_run(engines):
    name, law, c, ref = engines
    _, step = CASES[name]
    rng = np.random.default_rng(11)
    op = np.array([law.operating_point[s] for s in law.measured])
    span = np.array([max(abs(law.arrays["YHI"][j]), 1e-9) for j in range(len(op))])
    y = op + 0.05 * span
    yop = law.constants["YOP"]
    saturated = False
    for k in range(3000):
        if k == 500:
            c.set_setpoint(yop + step)
            ref.set_setpoint(yop + step)
        if k == 2000:                    # outside the output's region: refused by both
            with pytest.raises(ValueError):
                c.set_setpoint(yop + 1e9)
            with pytest.raises(ValueError):
                ref.set_setpoint(yop + 1e9)
        # a slowly wandering measurement with noise, pushed far out for a while (saturation)
        push = 0.6 if 1200 <= k < 1400 else 0.0
        y = 0.99 * y + 0.01 * (op + push * span) + 0.002 * span * rng.standard_normal(len(op))
        u1, u2 = c.step(y), ref.step(y)
        assert _close(u1, u2), (k, u1, u2)
        assert c.status == ref.status, k
        saturated |= bool(c.status & 2)
    assert saturated
    st = c.state
    if "k_hat" in st:
        assert _close(float(st["k_hat"][0]), ref.k_hat)
    assert _close(float(st["r"][0]), ref.r) and ref.r != 0.0
    if law.int_constants.get("USE_INT"):
        assert _close(float(st["sigma"][0]), ref.sigma, scale=1e-6)
        assert ref.sigma != 0.0
    if law.scheme == "nmp_smc":
        assert _close(float(st["sigma_o"][0]), ref.sigma_o, scale=1e-6)
        assert _close(float(st["r_e"][0]), ref.r_e, scale=1e-6)
    assert list(st["ubuf"]) == pytest.approx(ref.ubuf, rel=1e-9, abs=1e-12)
