"""Issue 12 item 5 acceptance: ``smcgen tune`` with the physical ±25 % spread, judged out of
sample — the tuned model file, loaded with smcgen's own loader and run on draws neither the
tuning nor its own check saw, has a lower median IAE, a settled fraction at least as high and
a median TV(u) at most twice the original's. On ch3_cstr (about a fifth of the plants do not
settle untuned) and on tanks_rd3 (a physical-unit model whose controller section names only
scheme and sample_time: every tuned value starts from a derived one).

Run with ``pytest -m slow tests/e2e/test_tune_acceptance.py`` (a few minutes per model);
``python benchmarks/bench_tune.py`` prints the same numbers.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

import smcgen
from smcgen.cli import main
from smcgen.scenario import MonteCarloSpec, run_montecarlo

#: (model, tuning samples, candidates); the check uses CHECK_SAMPLES new draws. On tanks_rd3
#: (2026-12-15, decision 93): median IAE 237.4 -> 208.4 s·cm, settled 87.25 % -> 87.5 %
#: (1 plant lost, 2 won), TV(u) 9.55 -> 12.5; before decision 93 the selection kept a design that
#: lost 2 of these 400 plants and won none. On ch3_cstr: median IAE 1.030 -> 0.775, settled
#: 80 % -> 98.5 %, TV(u) 13.3 -> 18.8 (before decision 93: 1.021, 82.75 %, 17.6).
CASES = [("ch3_cstr", 200, 40), ("tanks_rd3", 200, 40)]
SPREAD = 0.25
CHECK_SEED, CHECK_SAMPLES = 2024, 400


def _judge(path, build):
    mc = run_montecarlo(smcgen.load_model(path), None,
                        MonteCarloSpec(samples=CHECK_SAMPLES, seed=CHECK_SEED, spread=SPREAD),
                        build)
    iae = np.where(np.isfinite(mc.metrics["iae"]), mc.metrics["iae"], np.inf)
    tv = mc.metrics["tv_u"]
    return {"median_iae": float(np.median(iae)), "settled": float(np.mean(mc.settled)),
            "median_tv_u": float(np.median(tv[np.isfinite(tv)]))}


@pytest.mark.slow
@pytest.mark.parametrize("name, samples, evals", CASES)
def test_tuned_file_is_better_out_of_sample(name, samples, evals, tmp_path, capsys):
    model = MODELS / f"{name}.yaml"
    tuned = tmp_path / f"{name}.tuned.yaml"
    code = main(["tune", str(model), "--spread", str(SPREAD), "--samples", str(samples),
                 "--max-evals", str(evals), "--out", str(tuned), "--report", str(tmp_path),
                 "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 0, err
    before, after = _judge(model, tmp_path / "b0"), _judge(tuned, tmp_path / "b1")
    print(name, before, after)
    assert after["median_iae"] < before["median_iae"]
    assert after["settled"] >= before["settled"]
    assert after["median_tv_u"] <= 2 * before["median_tv_u"]
