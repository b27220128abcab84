"""The --compare baselines, Python plant loop against the compiled runner, side by side.

    python benchmarks/bench_compiled_baselines.py [--quick] [--reps N]

For every shipped scenario with a ``compare:`` list that this table covers, each baseline
runs the scenario in the Python plant loop (:func:`smcgen.sim.closed_loop.run_closed_loop`,
:func:`smcgen.sim.tf_matrix.run_matrix_loop`) and in its compiled runner
(:mod:`smcgen.sim.compiled_baselines`), in this one process; the table gives the median
seconds per run of each (``--reps`` repetitions, default 5; ``--quick``: 1 and the
first scenario of each model), their ratio and the largest difference of u, relative to
its magnitude. The model's own controller in its compiled runner is listed for scale.
Builds are done before timing. Nothing here is asserted by the test suite.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from smcgen.pipeline import load_model, synthesize  # noqa: E402
from smcgen.scenario.plant import (  # noqa: E402
    measurement_for,
    plant_for_scenario,
    plant_model,
    scenario_parameters,
)
from smcgen.scenario.run import (  # noqa: E402
    compile_runner,
    controller_dir,
    fastest_rate,
    matrix_plant,
    matrix_setpoint,
    scenario_setpoint,
)
from smcgen.sim.closed_loop import run_closed_loop  # noqa: E402
from smcgen.sim.compiled_baselines import compile_baselines  # noqa: E402
from smcgen.sim.tf_matrix import run_matrix_loop  # noqa: E402
from smcgen.synthesis.baselines import make_baselines, make_matrix_baseline  # noqa: E402

CASES = [("ex2_1_fopdt", "nominal"), ("ex2_2_sopdt", "nominal"), ("ex2_2_sopdt", "mismatch"),
         ("ex2_3_high_order", "nominal"), ("ex2_4_vdv_isothermal", "nominal"),
         ("ex2_5_wood_berry", "decoupled"), ("ch5_cstr", "pidsmc_comparison")]


def median_time(fn, reps):
    times, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def scenario_runs(model_name, scenario, out_dir, max_steps=None):
    """(controller run, {label: (python run, compiled run)}) as zero-argument callables;
    ``max_steps`` caps the horizon in samples (tests/sim/test_compiled_baselines.py)."""
    model = load_model(ROOT / "models" / f"{model_name}.yaml")
    sc = model.scenarios[scenario]
    overrides = sc.get("controller") or None
    ctrl, runner = compile_runner(model, controller_dir(out_dir, model.name, overrides),
                                  overrides)
    st = ctrl.manifest["settings"]
    ts, limits, horizon = float(st["sample_time"]), tuple(st["input_limits"]), float(sc["horizon"])
    if max_steps is not None:
        horizon = min(horizon, max_steps * ts)
    law = synthesize(model, overrides)
    folder = ctrl.directory / "baselines"
    runs = {}
    if model.transfer is not None and len(model.transfer) > 1:
        plant = matrix_plant(model, sc)
        spv, at = matrix_setpoint(sc, len(plant.elements))
        kw = dict(setpoint=spv, setpoint_at=at, u_limits=limits,
                  measurement=sc.get("measurement"))
        made = {nm: make_matrix_baseline(nm, model, ts, limits) for nm in sc["compare"]}
        compiled = compile_baselines(made, law, None, folder).runners
        for label, base in made.items():
            c = compiled[label]
            runs[label] = (lambda b=base: (b.reset(), run_matrix_loop(plant, b, ts, horizon,
                                                                      **kw))[1],
                           lambda c=c: c.run(plant, ts, horizon, **kw))
        return (lambda: runner.run(plant, ts, horizon, **kw)), runs
    measured = list(ctrl.manifest["measured"])
    pm = plant_model(model)
    p, shift = scenario_parameters(model, pm, sc)
    plant = plant_for_scenario(model, sc, measured)
    meas = measurement_for(model, sc.get("measurement"), measured)
    value, at = scenario_setpoint(sc)
    rate = fastest_rate(model)
    made = {}
    for nm in sc["compare"]:
        made.update(make_baselines(nm, model, ts, limits, plant.output_op, plant.input_op))
    compiled = compile_baselines(made, law, pm, folder).runners
    ckw = dict(x0=plant.x0, p=p, shift=shift, ts=ts, horizon=horizon, delay=plant.delay,
               disturbances=plant.disturbances, measurement=meas, fastest_rate=rate,
               u_limits=limits, setpoint=value, setpoint_at=at)
    for label, base in made.items():
        c = compiled[label]
        runs[label] = (lambda b=base: (b.reset(), run_closed_loop(
                           plant, b, ts, horizon, measurement=meas, fastest_rate=rate,
                           u_limits=limits, setpoint=value, setpoint_at=at))[1],
                       lambda c=c: c.run(**ckw))
    return (lambda: runner.run(**ckw)), runs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)
    reps = 1 if args.quick else args.reps
    cases = CASES
    if args.quick:
        seen: set = set()
        cases = [c for c in CASES if not (c[0] in seen or seen.add(c[0]))]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for model_name, scenario in cases:
            own, runs = scenario_runs(model_name, scenario, tmp)
            t_own, _ = median_time(own, reps)
            rows.append((f"{model_name}/{scenario}", "(controller, compiled runner)", None,
                         t_own, None, None))
            for label, (py, c) in runs.items():
                t_py, r_py = median_time(py, reps)
                t_c, r_c = median_time(c, reps)
                du = float(np.max(np.abs(np.asarray(r_py.u) - np.asarray(r_c.u))))
                scale = max(float(np.max(np.abs(r_py.u))), 1e-12)
                rows.append((f"{model_name}/{scenario}", label, t_py, t_c, t_py / t_c,
                             du / scale))
    head = (f"{'scenario':38} {'baseline':32} {'python s/run':>12} {'compiled s/run':>14} "
            f"{'ratio':>8} {'max|du|/|u|':>11}")
    print(head)
    print("-" * len(head))
    for scen, label, t_py, t_c, ratio, du in rows:
        print(f"{scen:38} {label:32} "
              f"{'' if t_py is None else f'{t_py:.4f}':>12} {t_c:14.5f} "
              f"{'' if ratio is None else f'{ratio:.0f}x':>8} "
              f"{'' if du is None else f'{du:.1e}':>11}")
    print(f"(median of {reps} run(s) each; builds excluded)")


if __name__ == "__main__":
    main()
