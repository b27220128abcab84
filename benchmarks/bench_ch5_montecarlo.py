"""Chapter 5 step and Monte-Carlo throughput, every alternative timed side by side in one run.

    python benchmarks/bench_ch5_montecarlo.py [--quick]

Prints a table of medians (of 5 repetitions) and ratios:
- the smc_nfc step (SMC + 49-rule NFC + 4-5-1 MNN, both learning, and the observer):
  the Python reference against the generated C called from Python (ctypes);
- one Monte-Carlo sample of the ch. 3 nominal scenario (6000 steps): the compiled
  runner that `smcgen montecarlo` uses, against the Python plant loop with the compiled
  step and with the Python reference step; and one of Ex 2.1 (a transfer function,
  1000 steps), runner against the Python loop.
Nothing here is asserted by the test suite.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from smcgen.pipeline import compile, load_model, synthesize  # noqa: E402
from smcgen.runtime.reference import make_reference  # noqa: E402
from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo  # noqa: E402
from smcgen.scenario.plant import plant_for_scenario  # noqa: E402
from smcgen.scenario.run import fastest_rate  # noqa: E402
from smcgen.sim.closed_loop import run_closed_loop  # noqa: E402


def median_time(fn, reps=5):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and samples (smoke run)")
    args = ap.parse_args()
    scale = 0.1 if args.quick else 1.0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        ch5 = load_model(ROOT / "models" / "ch5_cstr.yaml")
        law5 = synthesize(ch5)
        ctrl5 = compile(ch5, work / "ch5")
        y = [0.7737 + 0.1]
        n = int(2000 * scale) or 200

        def ref_steps():
            ref = make_reference(law5)
            for _ in range(n):
                ref.step(y)

        def c_steps():
            ctrl5.reset()
            for _ in range(n):
                ctrl5.step(y)
        t_ref5 = median_time(ref_steps) / n
        t_c5 = median_time(c_steps) / n
        rows += [("smc_nfc step, Python reference", f"{t_ref5 * 1e6:.1f} µs", "", ),
                 ("smc_nfc step, generated C via ctypes", f"{t_c5 * 1e6:.2f} µs",
                  f"{t_ref5 / t_c5:.0f}x faster than the reference")]

        ch3 = load_model(ROOT / "models" / "ch3_cstr.yaml")
        law3 = synthesize(ch3)
        samples = int(200 * scale) or 20
        run_montecarlo(ch3, "nominal", MonteCarloSpec(samples=2), work / "mc")   # build
        t_mc = median_time(lambda: run_montecarlo(ch3, "nominal",
                                                  MonteCarloSpec(samples=samples),
                                                  work / "mc"), reps=3) / samples
        sc = ch3.scenarios["nominal"]
        plant = plant_for_scenario(ch3, sc)
        rate = fastest_rate(ch3)
        ctrl3 = compile(ch3, work / "ch3")

        def loop_c():
            ctrl3.reset()
            run_closed_loop(plant, ctrl3, 0.01, 60.0, fastest_rate=rate, u_limits=(-10, 10))

        def loop_ref():
            run_closed_loop(plant, make_reference(law3), 0.01, 60.0, fastest_rate=rate,
                            u_limits=(-10, 10))
        t_loop_c = median_time(loop_c, reps=3)
        t_loop_ref = median_time(loop_ref, reps=3)
        rows += [("Monte-Carlo sample, compiled runner", f"{t_mc * 1e3:.2f} ms",
                  f"{3600 / t_mc:.0f} samples per hour"),
                 ("  Python loop + compiled step", f"{t_loop_c * 1e3:.0f} ms",
                  f"runner {t_loop_c / t_mc:.0f}x faster"),
                 ("  Python loop + Python reference", f"{t_loop_ref * 1e3:.0f} ms",
                  f"runner {t_loop_ref / t_mc:.0f}x faster")]
        # a transfer-function model (Ex 2.1, 1000 steps): runner against the Python loop
        ex21 = load_model(ROOT / "models" / "ex2_1_fopdt.yaml")
        samples_tf = int(100 * scale) or 10
        run_montecarlo(ex21, "nominal", MonteCarloSpec(samples=2), work / "mc21")
        t_tf = median_time(lambda: run_montecarlo(ex21, "nominal",
                                                  MonteCarloSpec(samples=samples_tf),
                                                  work / "mc21"), reps=3) / samples_tf
        plant21 = plant_for_scenario(ex21, ex21.scenarios["nominal"])
        ctrl21 = compile(ex21, work / "ex21")

        def loop21():
            ctrl21.reset()
            run_closed_loop(plant21, ctrl21, 0.1, 100.0, setpoint=0.5,
                            fastest_rate=fastest_rate(ex21), u_limits=(-1, 1))
        t_loop21 = median_time(loop21, reps=3)
        rows += [("Monte-Carlo sample Ex 2.1 (TF), runner", f"{t_tf * 1e3:.2f} ms", ""),
                 ("  Python loop + compiled step", f"{t_loop21 * 1e3:.0f} ms",
                  f"runner {t_loop21 / t_tf:.0f}x faster")]
    w = max(len(r[0]) for r in rows)
    print(f"{'measurement':{w}s}  {'median':>12s}  ratio")
    for row in rows:
        name, med, *ratio = row
        print(f"{name:{w}s}  {med:>12s}  {ratio[0] if ratio else ''}")


if __name__ == "__main__":
    main()
