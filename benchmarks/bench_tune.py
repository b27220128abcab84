"""``smcgen tune`` acceptance numbers (issue 12 item 5), judged out of sample.

    python benchmarks/bench_tune.py [--quick] [--models ch3_cstr tanks_rd3]

For each model: tune with the physical ±25 % spread (``--samples`` draws, seed 0,
``--max-evals`` candidates), then load the written file with smcgen's own loader and run
the original and the tuned model on ``--check-samples`` new draws (seed 2024, which neither
the tuning nor its own check used). Prints median IAE, settled fraction and median TV(u)
before and after, and whether the acceptance holds (lower median IAE, settled fraction at
least as high, median TV(u) at most twice). Exit status 1 when it does not.
tests/e2e/test_tune_acceptance.py asserts the same (``pytest -m slow``).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import smcgen  # noqa: E402
from smcgen.scenario import MonteCarloSpec, run_montecarlo  # noqa: E402
from smcgen.scenario.tune import TuneSpec, tune, write_tune_report  # noqa: E402

SPREAD, CHECK_SEED = 0.25, 2024


def judge(model, samples, build):
    mc = run_montecarlo(model, None, MonteCarloSpec(samples=samples, seed=CHECK_SEED,
                                                    spread=SPREAD), build)
    iae = np.where(np.isfinite(mc.metrics["iae"]), mc.metrics["iae"], np.inf)
    tv = mc.metrics["tv_u"]
    return float(np.median(iae)), float(np.mean(mc.settled)), float(np.median(tv[np.isfinite(tv)]))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small budgets (a smoke run)")
    ap.add_argument("--models", nargs="+", default=["ch3_cstr", "tanks_rd3"])
    ap.add_argument("--samples", type=int, default=None)
    ap.add_argument("--max-evals", type=int, default=None)
    ap.add_argument("--check-samples", type=int, default=None)
    a = ap.parse_args()
    samples = a.samples or (20 if a.quick else 200)
    evals = a.max_evals or (5 if a.quick else 40)
    check = a.check_samples or (40 if a.quick else 400)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.models:
            path = ROOT / "models" / f"{name}.yaml"
            t0 = time.time()
            res = tune(path, None, TuneSpec(samples=samples, seed=0, spread=SPREAD,
                                            max_evals=evals), Path(tmp) / name / "build")
            tuned = Path(tmp) / name / f"{name}.tuned.yaml"
            write_tune_report(res, Path(tmp) / name, tuned)
            elapsed = time.time() - t0
            b = judge(smcgen.load_model(path), check, Path(tmp) / name / "b0")
            t = judge(smcgen.load_model(tuned), check, Path(tmp) / name / "b1")
            good = t[0] < b[0] and t[1] >= b[1] and t[2] <= 2 * b[2]
            ok &= good
            print(f"{name}: {len(res.history)} candidates, {samples} draws, {elapsed:.0f} s")
            for tun in res.tunables:
                print(f"  {tun['path']}: {tun['untuned']} -> {tun['tuned']}")
            val = res.validation["after"]
            n_val = res.validation["before"]["samples"]
            if "lost_settled" in val:        # the chosen design, paired with the untuned one
                print(f"  selection ({n_val} draws, seed {res.validation['seed']}): "
                      f"{round(val['won_settled'] * n_val)} plants won, "
                      f"{round(val['lost_settled'] * n_val)} lost")
            print(f"  out of sample ({check} draws, seed {CHECK_SEED}):")
            print(f"  {'':8s}{'median IAE':>14s}{'settled':>10s}{'median TV(u)':>14s}")
            for label, v in (("before", b), ("after", t)):
                print(f"  {label:8s}{v[0]:14.4g}{100 * v[1]:9.2f}%{v[2]:14.4g}")
            print(f"  acceptance: {'holds' if good else 'FAILS'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
