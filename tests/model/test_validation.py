"""Every number of a model file is validated at load (issue #9, item 4).

``tests/corpus/invalid/NAME.yaml`` are shipped models with one value changed; each
``NAME.expected`` lists substrings (one a line) of the error. Both ``analyze`` and
``simulate`` must refuse the file with exit status 2, a ``file:line:col`` location and the
expected message, never with an internal error (exit 1) or a traceback.
"""
from __future__ import annotations

import re

import pytest
from conftest import ROOT, TESTS

from smcgen.cli import main
from smcgen.errors import ModelError
from smcgen.model.loader import load_model, load_model_text
from smcgen.model.schema import MAX_DISTURBANCES, number_problem

CORPUS = TESTS / "corpus" / "invalid"
FILES = sorted(CORPUS.glob("*.yaml"))
MODELS = sorted((ROOT / "models").glob("*.yaml"))


def test_corpus_covers_the_issue():
    names = {f.stem for f in FILES}
    # the probes of the issue: NaN/Inf settings, scenario overrides, and the former
    # internal errors (ZeroDivisionError, IndexError, LinAlgError, TypeError, ValueError)
    for probe in ("nan_equilibrium_tolerance", "inf_adaptive_gain", "override_negative_f_max",
                  "override_negative_delay", "override_unknown_key", "camacho_without_dead_time",
                  "horizon_shorter_than_sample", "seom_zero_at_origin",
                  "log_of_negative_parameter", "huge_integer", "camacho_delay_line_too_long"):
        assert probe in names
    assert all(f.with_suffix(".expected").is_file() for f in FILES)


@pytest.mark.parametrize("command", ["analyze", "simulate"])
@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_invalid_model_is_refused_with_a_location(path, command, capsys, tmp_path):
    argv = [command, str(path)] + (["--out", str(tmp_path / "out")] if command == "simulate"
                                   else [])
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "internal error" not in err and "Traceback" not in err, err
    assert re.search(rf"{re.escape(path.name)}:\d+:\d+: ", err), err
    for fragment in path.with_suffix(".expected").read_text().splitlines():
        if fragment.strip():
            assert fragment in err, err
    assert not (tmp_path / "out").exists()      # refused before anything was built


@pytest.mark.parametrize("path", MODELS, ids=[m.stem for m in MODELS])
def test_shipped_models_pass_the_number_checks(path):
    # their scenario overrides (predictor: null, partial bounds, other observer poles, ...)
    # are valid merged controller sections
    model = load_model(path)
    assert model.scenarios


TF = """smcgen: 1
name: g
transfer_function: {K: 1.0, tau: 4.0, theta: 8.0}
controller: {scheme: fopdt_smc, sample_time: 0.1, predictor: {delay: 8.0}}
scenarios:
  s:
    horizon: 10
    controller: OVERRIDE
"""


def test_null_override_allowed_where_the_schema_allows_null():
    m = load_model_text(TF.replace("OVERRIDE", "{predictor: null}"), "g.yaml")
    assert m.scenarios["s"]["controller"]["predictor"] is None


def test_null_override_of_an_unknown_key_is_an_error():
    with pytest.raises(ModelError, match=r"^g\.yaml:8:18: scenarios\.s\.controller\.gain: "
                                         r"unknown key 'gain'"):
        load_model_text(TF.replace("OVERRIDE", "{gain: null}"), "g.yaml")


def test_override_sample_time_checked_against_the_horizon():
    with pytest.raises(ModelError, match=r"^g\.yaml:7:14: scenarios\.s\.horizon: horizon 10 "
                                         r"is shorter than one sample"):
        load_model_text(TF.replace("OVERRIDE", "{sample_time: 20}"), "g.yaml")


def test_number_problem_rules():
    assert number_problem(float("nan"), ".nan")
    assert number_problem(float("-inf"), "-.inf")
    assert number_problem(float("inf"), "1e400")             # literal beyond the range
    assert number_problem(0.0, "1e-400")                     # underflows to zero
    assert number_problem(5e-324)                            # subnormal
    assert number_problem(10 ** 400)                         # int beyond the range
    for fine in (0.0, -0.0, 2.2250738585072014e-308, 1.7e308, 10 ** 300, True, "x"):
        assert number_problem(fine, None) is None
    assert number_problem(0.0, "0.000") is None and number_problem(0.0, "0e5") is None


def test_disturbance_limit_matches_the_compiled_runner():
    from smcgen.codegen.plant import MAX_DISTURBANCES as RUNNER_LIMIT
    assert MAX_DISTURBANCES == RUNNER_LIMIT


def test_montecarlo_refuses_a_default_spread_of_100_percent(tmp_path, capsys):
    # a transfer function's default spread is its controller.delta: at 1 a draw would have a
    # zero gain (and the integrator's rate margin divided by zero)
    src = (ROOT / "models" / "ex2_1_fopdt.yaml").read_text()
    path = tmp_path / "wide.yaml"
    path.write_text(src.replace("delta: 0.25 ", "delta: 1.0 "))
    rc = main(["montecarlo", str(path), "--samples", "2", "--no-progress",
               "--out", str(tmp_path / "mc")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert re.search(r"wide\.yaml:\d+: controller\.delta: delta = 1 is the default Monte "
                     r"Carlo spread", err), err
    assert "give --spread and --delay-spread" in err
    assert main(["montecarlo", str(path), "--samples", "2", "--no-progress", "--spread", "0.2",
                 "--delay-spread", "0.2", "--out", str(tmp_path / "mc2")]) == 0


@pytest.mark.parametrize("command", ["simulate", "montecarlo"])
def test_a_process_far_stiffer_than_its_sample_time_is_refused(command, tmp_path, capsys):
    # tau = 1e-200 needs ~1e203 plant RK4 steps: refused before anything is built, instead
    # of a simulation that never ends
    src = (ROOT / "models" / "ex2_1_fopdt.yaml").read_text()
    path = tmp_path / "stiff.yaml"
    path.write_text(src.replace("tau: 4.0,", "tau: 1e-200,"))
    extra = ["--samples", "2", "--no-progress"] if command == "montecarlo" else []
    rc = main([command, str(path), *extra, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert re.search(r"stiff\.yaml:\d+: scenarios\.nominal: the plant's fastest pole", err), err
    assert "check the time constants" in err
    assert not (tmp_path / "out" / "build").exists()


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_a_diverging_loop_is_reported_with_null_metrics(tmp_path, capsys):
    # K = 1e200 is a finite, valid gain; e² overflows a double. The report says so instead
    # of failing to write JSON (exit 1)
    import json
    src = (ROOT / "models" / "ex2_1_fopdt.yaml").read_text()
    path = tmp_path / "huge_gain.yaml"
    path.write_text(src.replace("K: 1.0,", "K: 1e200,"))
    rc = main(["simulate", str(path), "--scenario", "nominal", "--controller", "reference",
               "--json", "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 0
    met = json.loads(out)["scenarios"]["nominal"]["controller"]
    assert met["ise"] is None and met["tv_u"] is not None
    assert json.loads((tmp_path / "out" / "metrics.json").read_text()) == json.loads(out)


def _step_csv(path, scale_u=1.0, scale_y=1.0):
    import math
    rows = [(0.1 * k, scale_u * (k >= 5), scale_y * (k >= 10) * (1 - math.exp(-(0.1 * k - 1))))
            for k in range(200)]
    path.write_text("t,u,y\n" + "".join(f"{t},{u},{y}\n" for t, u, y in rows))
    return path


@pytest.mark.parametrize("scale_u, scale_y, fragment", [
    (1e-310, 1.0, "the input does not change"),          # a subnormal step (was IndexError)
    (1.0, 1e300, "too large to fit in double precision"),  # residual squares overflow
])
def test_identify_refuses_unusable_step_data(tmp_path, capsys, scale_u, scale_y, fragment):
    csv = _step_csv(tmp_path / "step.csv", scale_u, scale_y)
    rc = main(["identify", str(csv), "--model", "fopdt"])
    err = capsys.readouterr().err
    assert rc == 2 and fragment in err and "step.csv" in err, err
    assert main(["identify", str(_step_csv(tmp_path / "ok.csv")), "--model", "fopdt"]) == 0


def test_a_plant_leaving_the_domain_of_its_equations_runs_on_as_nan():
    # dh/dt = -sqrt(h) - 5 drains the tank below h = 0, where sqrt is undefined: the
    # Python plant loop goes on with NaN as the compiled runner's C does (was ValueError)
    import math
    from types import SimpleNamespace

    import numpy as np

    from smcgen.sim.closed_loop import run_closed_loop
    plant = SimpleNamespace(
        x0=np.array([1.0]), measured_idx=(0,), disturbances=(), delay=0.0,
        rhs=lambda x, u: np.array([-math.sqrt(x[0]) - 5.0 + u]),
        output=lambda x: float(x[0]), measure=None, operating_point=np.array([0.0]),
        input_op=0.0, output_op=0.0)
    ctrl = SimpleNamespace(step=lambda y: 0.0, status=0, state={})
    res = run_closed_loop(plant, ctrl, 0.1, 2.0)
    assert res.y[0] == 1.0 and np.isnan(res.y[-1])


def test_pidsmc_on_a_non_minimum_phase_output_is_a_clear_error(tmp_path, capsys):
    """The PIDSMC baseline needs a normal form; on ch. 4 (non-minimum phase) it is a
    SynthesisError (exit 2) naming the baseline, not an AttributeError (exit 1)."""
    from smcgen.cli import main
    text = (ROOT / "models" / "ch4_vdv_nonisothermal.yaml").read_text()
    assert "  nominal:\n" in text
    path = tmp_path / "ch4.yaml"
    path.write_text(text.replace("  nominal:\n", "  nominal:\n    compare: [pidsmc]\n", 1))
    rc = main(["simulate", str(path), "--scenario", "nominal", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "pidsmc" in err and "non-minimum phase" in err and "internal error" not in err
