"""Whole-process verdicts (issue 11, item 6): left_region_time, the state ranges, the final
input, ``settled`` with the states, and the verdict sentence.

Every trajectory here is built by hand, so the expected numbers are known without running
the code under test: a state held outside its region for exactly 0.3 time units, a start
outside the region, a state that never enters it, a non-finite state.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import MODELS

from smcgen.model import load_model
from smcgen.model.loader import load_model_text
from smcgen.scenario.montecarlo import _classify, _outcome
from smcgen.sim.closed_loop import SimResult
from smcgen.sim.metrics import (
    Process,
    metrics,
    process_metrics,
    region_exits,
    verdict,
    whole_process,
)

TS = 0.01
T = np.arange(1000) * TS          # 0 .. 9.99
OP = (1.0, 20.0)                   # operating point of states A, B (absolute)
REGION = {"A": (0.5, 1.5), "B": (10.0, 30.0)}


def _run(xa_abs, xb_abs=None, y=None, u=None):
    """A run whose output settles at once (e = 0.0 after t = 0.5) with states given in
    absolute units."""
    n = len(T)
    xb_abs = np.full(n, OP[1]) if xb_abs is None else xb_abs
    x = np.column_stack([np.asarray(xa_abs, float) - OP[0], np.asarray(xb_abs, float) - OP[1]])
    y = np.where(T < 0.5, 1.0 - 2 * T, 0.0) if y is None else y
    u = np.linspace(1.0, 0.25, n) if u is None else u
    return SimResult(t=T, x=x, y=y, u=u, r=np.zeros(n), status=np.zeros(n, np.int64),
                     delta=np.zeros(n), k_hat=np.zeros(n), sample_time=TS, u_limits=(-5, 5))


PROC = Process(("A", "B"), OP, REGION, input_op=3.0)


def _judge(res, proc=PROC):
    return whole_process(res, metrics(res), proc)


def test_a_state_outside_for_0_3_time_units():
    xa = np.full(len(T), 1.0)
    xa[(T >= 2.0 - 1e-9) & (T < 2.3 - 1e-9)] = 1.7          # 0.2 above the bound 1.5
    res = _run(xa)
    met = _judge(res)
    assert abs(met["left_region_time"] - 0.3) <= TS
    assert met["settling_time"] is not None              # the output alone settled ...
    assert met["settled"] is False                       # ... the process did not
    assert met["states"]["A"] == {"min": 1.0, "max": 1.7, "final": 1.0}
    assert met["states"]["B"] == {"min": 20.0, "max": 20.0, "final": 20.0}
    assert met["input_final"] == pytest.approx(0.25 + 3.0)    # absolute
    (ex,) = region_exits(res, PROC)
    assert ex["state"] == "A" and ex["side"] == "above" and ex["bound"] == 1.5
    assert ex["first"] == pytest.approx(2.0) and ex["excess"] == pytest.approx(0.2)
    text = verdict(res, met, PROC, "h")
    assert text.startswith("not settled: state A left its region at t = 2 h")
    assert "0.2 above its bound 1.5" in text and "reached 1.7" in text
    assert "the output alone settled" in text


def test_two_states_outside_at_overlapping_times_count_once():
    xa = np.where((T >= 1.0 - 1e-9) & (T < 1.5 - 1e-9), 0.4, 1.0)     # 0.5 below
    xb = np.where((T >= 1.2 - 1e-9) & (T < 2.0 - 1e-9), 31.0, 20.0)   # 0.8, overlap 0.3
    met = _judge(_run(xa, xb))
    assert abs(met["left_region_time"] - 1.0) <= TS      # [1.0, 2.0) in all
    exits = region_exits(_run(xa, xb), PROC)
    assert [e["state"] for e in exits] == ["A", "B"]
    assert exits[0]["side"] == "below" and exits[0]["excess"] == pytest.approx(0.1)
    assert exits[1]["excess"] == pytest.approx(1.0)


def test_a_start_outside_the_region_is_not_leaving_it():
    xa = np.where(T < 0.4 - 1e-9, 2.0, 1.0)              # starts 0.5 above, enters at 0.4
    res = _run(xa)
    met = _judge(res)
    assert met["left_region_time"] == 0.0 and met["settled"] is True
    text = verdict(res, met, PROC)
    assert text.startswith("settled") and "A started outside its region" in text
    assert "entered it at t = 0.4" in text


def test_a_state_that_never_enters_its_region_is_outside_throughout():
    met = _judge(_run(np.full(len(T), 1.6)))
    assert met["left_region_time"] == pytest.approx(len(T) * TS)
    assert met["settled"] is False


def test_a_state_that_leaves_again_after_entering_counts():
    xa = np.where(T < 0.4 - 1e-9, 2.0, np.where((T >= 5 - 1e-9) & (T < 5.5 - 1e-9), 0.3, 1.0))
    met = _judge(_run(xa))
    assert abs(met["left_region_time"] - 0.5) <= TS      # the start is not counted


def test_a_non_finite_state_is_not_settled_and_has_no_range():
    xa = np.full(len(T), 1.0)
    xa[600:] = np.nan
    res = _run(xa)
    met = _judge(res)
    assert met["settled"] is False
    assert met["states"]["A"] == {"min": None, "max": None, "final": None}
    assert abs(met["left_region_time"] - 4.0) <= TS
    # without a region the non-finite state still prevents "settled"
    free = Process(("A", "B"), OP, {}, 3.0)
    met = _judge(res, free)
    assert met["left_region_time"] == 0.0 and met["settled"] is False


def test_without_a_region_nothing_is_outside():
    xa = np.full(len(T), 50.0)
    proc = Process(("A", "B"), OP, {}, 0.0)
    res = _run(xa)
    met = _judge(res, proc)
    assert met["left_region_time"] == 0.0 and met["settled"] is True
    assert "no region declared" in verdict(res, met, proc)


def test_an_output_that_does_not_settle_is_named_in_the_verdict():
    y = 1.0 + 0.5 * np.sin(T)            # never in a 2 % band, never 10x away
    res = _run(np.full(len(T), 1.0), y=y)
    met = _judge(res)
    assert met["settled"] is False and met["left_region_time"] == 0.0
    assert "the output does not stay in its 2 % band" in verdict(res, met, PROC)


def test_transfer_function_runs_report_the_output():
    y = 0.5 * (1 - np.exp(-T))
    res = _run(np.full(len(T), 1.0), y=y)
    proc = Process(("y",), outputs=True)
    pm = process_metrics(res, proc)
    assert pm["states"] == {"y": {"min": 0.0, "max": pytest.approx(float(y.max())),
                                  "final": pytest.approx(float(y[-1]))}}
    assert pm["left_region_time"] == 0.0
    assert pm["input_final"] == pytest.approx(0.25)


def test_montecarlo_counts_the_plants_that_left_the_region():
    n = 4
    mets = {k: np.zeros(n) for k in ("iae", "left_region_time")}
    mets["left_region_time"] = np.array([0.0, 0.3, 0.0, 1.2])
    out = _outcome(mets, np.array([True, False, True, False]), np.zeros(n, bool))
    assert out["left_region"] == 2 and out["left_region_fraction"] == 0.5
    assert out["worst_left_region_time"] == pytest.approx(1.2)


def test_montecarlo_settled_needs_the_states_in_their_region():
    xa = np.full(len(T), 1.0)
    xa[200:230] = 1.7
    res = _run(xa)
    met = metrics(res)
    met.update(process_metrics(res, PROC))
    assert _classify(res, met) == (False, False)
    met = metrics(res)
    met.update(process_metrics(res, Process(("A", "B"), OP, {}, 0.0)))
    assert _classify(res, met) == (True, False)


def test_a_shipped_scenario_whose_temperature_leaves_a_tight_region(tmp_path):
    # ch. 3 CSTR, nominal: x2 undershoots its operating value 0.886 (to about 0.56) on the
    # way back from x2(0) = 1.686; a region x2 >= 0.7 is left, and the verdict says so
    text = (MODELS / "ch3_cstr.yaml").read_text().replace("  x2: [0.0, 1.5]",
                                                          "  x2: [0.7, 1.8]")
    model = load_model_text(text, "tight.yaml")
    from smcgen.scenario import simulate
    res, met, settings = simulate(model, "nominal", tmp_path, controller="reference")["nominal"]
    x2 = res.x[:, 1] + 0.886
    outside = np.count_nonzero(x2 < 0.7) * res.sample_time
    assert outside > 0
    assert met["left_region_time"] == pytest.approx(outside)
    assert met["settled"] is False and met["settling_time"] is not None
    first = float(res.t[np.argmax(x2 < 0.7)])
    assert f"state x2 left its region at t = {first:.4g} min" in met["verdict"]
    assert f"{0.7 - x2.min():.4g} below its bound 0.7" in met["verdict"]
    assert met["states"]["x2"]["min"] == pytest.approx(float(x2.min()))
    assert any("x2 left its region" in w for w in settings["warnings"])
    # the shipped region [0, 1.5]: x2 starts above it and only enters it, so it settles
    res, met, _ = simulate(load_model(MODELS / "ch3_cstr.yaml"), "nominal", tmp_path,
                           controller="reference")["nominal"]
    assert met["settled"] is True and met["left_region_time"] == 0.0
    assert math.isclose(met["input_final"], float(res.u[-1]))      # u_op = 0


def test_a_transfer_matrix_is_judged_by_its_worst_loop_against_the_largest_step():
    # loop 1 steps to 1 and settles at t = 1; loop 2 has no step of its own and moves
    # by 0.01 (1 % of loop 1's step): within the common 2 % band, so the matrix settled
    n = len(T)
    y1 = np.where(T < 1.0 - 1e-9, T, 1.0)
    y2 = 0.01 * np.exp(-T)
    r = np.column_stack([np.ones(n), np.zeros(n)])
    res = SimResult(t=T, x=np.column_stack([y1, y2]), y=np.column_stack([y1, y2]),
                    u=np.zeros((n, 2)), r=r, status=np.zeros(n, np.int64),
                    delta=np.zeros((n, 2)), k_hat=np.zeros(n), sample_time=TS,
                    u_limits=(-1, 1))
    proc = Process(("y1", "y2"), outputs=True)
    met = whole_process(res, {"settling_time": None}, proc)
    assert met["settled"] is True and met["left_region_time"] == 0.0
    assert met["input_final"] == [0.0, 0.0]
    # |e1| = 1 - t <= 0.02 from t = 0.98 on (to within one sample: rounding at the bound)
    text = verdict(res, met, proc, "min")
    assert text.startswith("settled at t = ")
    assert abs(float(text.split("t = ")[1].split()[0]) - 0.98) <= TS + 1e-12


def test_a_disturbance_only_run_has_no_scale_to_diverge_against():
    # no setpoint step and no initial error: a bounded bump is not a divergence
    y = 0.1 * T * np.exp(-T)
    res = _run(np.full(len(T), 1.0), y=y)
    from smcgen.sim.metrics import output_outcome
    assert output_outcome(res, None) == (False, False)
    y = y.copy()
    y[-1] = np.inf
    assert output_outcome(_run(np.full(len(T), 1.0), y=y), None) == (False, True)
