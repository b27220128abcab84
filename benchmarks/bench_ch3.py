"""Chapter 3 controller performance, every alternative timed side by side in one run.

    python benchmarks/bench_ch3.py [--quick]

Prints a table of medians (of 5 repetitions) and the ratios that issue #3 sets as
targets. The Python reference integrates the delayed model x~ as (3.20b) prints it; the
generated and the hand-written C read x~ from the history of x* (an exact identity,
docs/decisions.md 21), so the table also gives the ratio against the reference without
that integration. Instruction counts per step come from valgrind's callgrind when it is
installed (the stable figure: timings move with machine load, instruction counts
do not). Nothing here is asserted by the test suite.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from smcgen.pipeline import load_model, synthesize  # noqa: E402
from smcgen.runtime.reference import ReferenceController  # noqa: E402
from smcgen.scenario import compile_runner, run_scenario  # noqa: E402
from smcgen.scenario.plant import plant_for_scenario, plant_model, scenario_parameters  # noqa: E402
from smcgen.sim.closed_loop import run_closed_loop  # noqa: E402

MODEL = ROOT / "models" / "ch3_cstr.yaml"
HERE = Path(__file__).resolve().parent


def median_time(fn, reps=5):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def c_driver(gen_dir: Path, work: Path) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    exe = work / "driver"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    f"-I{gen_dir}", f"-I{HERE}", "-o", str(exe), str(HERE / "driver.c"),
                    str(gen_dir / "ch3_cstr.c"), str(HERE / "handwritten_ch3.c"), "-lm"],
                   check=True)
    return exe


def run_driver(exe: Path, n: int, mode: str) -> tuple[float, float]:
    out = subprocess.run([str(exe), str(n), mode], capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[2]), float(out[4])


def instructions(exe: Path, n: int, mode: str) -> float | None:
    if shutil.which("valgrind") is None:
        return None
    counts = []
    for steps in (n, 2 * n):
        with tempfile.TemporaryDirectory() as tmp:
            proc = subprocess.run(["valgrind", "--tool=callgrind",
                                   f"--callgrind-out-file={tmp}/cg.out", str(exe), str(steps),
                                   mode], capture_output=True, text=True, check=True)
        m = re.search(r"Collected : (\d+)", proc.stderr)
        counts.append(int(m.group(1)))
    return (counts[1] - counts[0]) / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps (smoke run)")
    args = ap.parse_args()
    scale = 0.1 if args.quick else 1.0
    model = load_model(MODEL)
    law = synthesize(model)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        ctrl, runner = compile_runner(model, work / "build")
        ref = ReferenceController(law)
        y = [0.2, 0.9]

        n_ref = int(20000 * scale)
        t_ref = median_time(lambda: [ref.step(y) for _ in range(n_ref)]) / n_ref
        # the reference integrates the delayed model (3.20b) as printed; the C reads it from
        # the x* history (decision 21): time that integration to show both comparisons
        from smcgen.synthesis.integrate import rk4
        xt0 = list(ref.xt)
        t_xt = median_time(lambda: [rk4(ref._rhs, xt0, 0.1, ref._h, ref._steps)
                                    for _ in range(n_ref)]) / n_ref
        n_ffi = int(200000 * scale)
        step = ctrl.step
        t_ffi = median_time(lambda: [step(y) for _ in range(n_ffi)]) / n_ffi
        raw = ctrl.library.ch3_cstr_step
        sp_, yp, up = ctrl.state_address, ctrl._yp, ctrl._up
        t_raw = median_time(lambda: [raw(sp_, yp, up) for _ in range(n_ffi)]) / n_ffi

        exe = c_driver(ctrl.directory, work)
        n_c = int(2_000_000 * scale)
        gen_ns = statistics.median(run_driver(exe, n_c, "gen")[0] for _ in range(5))
        hw_ns = statistics.median(run_driver(exe, n_c, "hw")[0] for _ in range(5))
        _, maxdiff = run_driver(exe, 100000, "check")
        ins_gen = instructions(exe, int(20000 * scale) or 2000, "gen")
        ins_hw = instructions(exe, int(20000 * scale) or 2000, "hw")

        sc = model.scenarios["nominal"]
        plant = plant_for_scenario(model, sc)
        p, shift = scenario_parameters(model, plant_model(model), sc)
        ts, horizon = 0.01, float(sc["horizon"])
        n_steps = int(round(horizon / ts))

        def whole():
            runner.run(x0=plant.x0, p=p, shift=shift, ts=ts, horizon=horizon, delay=plant.delay,
                       fastest_rate=0.8957, u_limits=(-10, 10))

        def py_ref_loop():
            run_closed_loop(plant, ReferenceController(law), ts, horizon, fastest_rate=0.8957)

        def py_c_loop():
            ctrl.reset()
            run_closed_loop(plant, ctrl, ts, horizon, fastest_rate=0.8957)

        t_whole = median_time(whole)
        t_pyref = median_time(py_ref_loop, reps=3)
        t_pyc = median_time(py_c_loop, reps=3)
        check = run_scenario(model, "nominal", work / "build")[1]["iae"]

        env = dict(os.environ)
        compile_times = {}
        for label, path in (("ch. 3", MODEL),
                            ("ch. 4 (with ε-redesign)", ROOT / "models" /
                             "ch4_vdv_nonisothermal.yaml")):
            cold = []
            for i in range(3):
                d = work / f"cold{i}-{path.stem}"
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "smcgen.cli", "compile", str(path), "-o",
                                str(d)], check=True, capture_output=True, cwd=ROOT, env=env)
                cold.append(time.perf_counter() - t0)
            hit = []
            for _ in range(5):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "smcgen.cli", "compile", str(path), "-o",
                                str(work / f"cold0-{path.stem}")], check=True,
                               capture_output=True, cwd=ROOT, env=env)
                hit.append(time.perf_counter() - t0)
            compile_times[label] = (statistics.median(cold), statistics.median(hit))

    rows += [
        ("Python reference step", f"{t_ref * 1e6:.2f} µs", "", ""),
        ("generated step, C loop", f"{gen_ns:.1f} ns", f"{t_ref * 1e9 / gen_ns:.0f}x faster "
         "than the Python reference", ">= 80x"),
        ("  reference less its x~ integration", f"{(t_ref - t_xt) * 1e6:.2f} µs",
         f"{(t_ref - t_xt) * 1e9 / gen_ns:.0f}x (the C's algorithm in Python)", ""),
        ("hand-written step, C loop", f"{hw_ns:.1f} ns",
         f"generated/hand-written = {gen_ns / hw_ns:.2f}", "<= 1.5"),
        ("  |u_generated - u_hand| max", f"{maxdiff:.2g}", "", ""),
        ("instructions/step generated", "n/a" if ins_gen is None else f"{ins_gen:.0f}",
         "" if ins_gen is None or ins_hw is None else f"ratio {ins_gen / ins_hw:.2f}", ""),
        ("instructions/step hand-written", "n/a" if ins_hw is None else f"{ins_hw:.0f}", "", ""),
        ("step() from Python (ctypes)", f"{t_ffi * 1e6:.3f} µs", "incl. copying y", "<= 1 µs"),
        ("raw ctypes call, int addresses", f"{t_raw * 1e6:.3f} µs", "", ""),
        ("whole scenario, compiled runner", f"{t_whole * 1e3:.2f} ms",
         f"{t_whole / n_steps * 1e6:.2f} µs per simulated step", ""),
        ("Python loop + Python reference", f"{t_pyref * 1e3:.0f} ms",
         f"compiled runner {t_pyref / t_whole:.0f}x faster", ">= 100x"),
        ("Python loop + compiled step", f"{t_pyc * 1e3:.0f} ms",
         f"compiled runner {t_pyc / t_whole:.0f}x faster", ""),
        ("compile ch. 3, fresh process, cold", f"{compile_times['ch. 3'][0]:.2f} s", "",
         "<= 2 s"),
        ("compile ch. 4, fresh process, cold",
         f"{compile_times['ch. 4 (with ε-redesign)'][0]:.2f} s", "with the ε-redesign", "<= 4 s"),
        ("compile ch. 3, cache hit", f"{compile_times['ch. 3'][1]:.3f} s", "", "<= 0.3 s"),
        ("(check) nominal IAE", f"{check:.4f}", "", ""),
    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'measurement':{w}s}  {'median':>12s}  {'ratio':40s}  target")
    for name, med, ratio, target in rows:
        print(f"{name:{w}s}  {med:>12s}  {ratio:40s}  {target}")


if __name__ == "__main__":
    main()
