"""Parallel and distributed Monte Carlo throughput, side by side in one run.

    python benchmarks/bench_montecarlo_parallel.py [--samples N] [--quick]

Runs the same ch. 3 nominal draws (default 5000) in one process (``workers=1``), with two
local worker processes (``workers=2``) and on a Dask ``LocalCluster`` of two single-thread
worker processes, checks that the three summaries and IAE arrays are identical, and prints
the wall time, draws per second (in all and per worker), the ratio to one process, and
Dask's overhead per chunk: the round trip of an empty task through the same cluster, and
the cluster run's time above the local two-worker run, per chunk. The controller is
compiled before the timings; each parallel run includes its workers' start (about a
second per worker: Python, NumPy, SymPy, loading the library), which a longer run
amortises. Timings on a loaded machine are not the machine's: rerun on an idle one.
Nothing here is asserted by the test suite.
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

from smcgen.pipeline import load_model  # noqa: E402
from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo  # noqa: E402


def _noop(x):
    return x


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=5000, help="draws per run (default 5000)")
    ap.add_argument("--quick", action="store_true", help="200 draws (smoke run)")
    args = ap.parse_args()
    n = 200 if args.quick else args.samples
    model = load_model(ROOT / "models" / "ch3_cstr.yaml")
    spec = MonteCarloSpec(samples=n, seed=0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        build = Path(tmp) / "build"
        run_montecarlo(model, "nominal", MonteCarloSpec(samples=1), build, workers=1)

        def timed(label, workers_used, **kw):
            t0 = time.perf_counter()
            res = run_montecarlo(model, "nominal", spec, build, **kw)
            rows.append((label, workers_used, time.perf_counter() - t0, res))
            return res

        one = timed("1 process (workers=1)", 1, workers=1)
        timed("2 local processes (workers=2)", 2, workers=2)
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            LocalCluster = None
            print("dask distributed not installed: pip install -e '.[distributed]'; "
                  "no cluster row")
        overhead = None
        if LocalCluster is not None:
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                timed("Dask LocalCluster, 2 workers", 2, scheduler=cluster.scheduler_address)
                with Client(cluster.scheduler_address, set_as_default=False) as client:
                    client.gather(client.map(_noop, range(20), pure=False))     # warm-up
                    reps = []
                    for _ in range(5):
                        t0 = time.perf_counter()
                        client.gather(client.map(_noop, range(64), pure=False))
                        reps.append((time.perf_counter() - t0) / 64)
                    overhead = statistics.median(reps)
    print(f"ch3_cstr nominal, {n} draws (load average {_load()})")
    print(f"{'engine':34s}{'wall s':>9s}{'draws/s':>10s}{'per worker':>12s}{'ratio':>8s}"
          f"{'chunks':>8s}{'same':>6s}")
    t1 = rows[0][2]
    for label, k, t, res in rows:
        same = (res.summary == one.summary and
                np.array_equal(res.metrics["iae"], one.metrics["iae"], equal_nan=True))
        print(f"{label:34s}{t:9.2f}{n / t:10.1f}{n / t / k:12.1f}{t1 / t:8.2f}"
              f"{res.execution['chunks']:8d}{'yes' if same else 'NO':>6s}")
    if overhead is not None:
        dask_row, local_row = rows[2], rows[1]
        per_chunk = (dask_row[2] - local_row[2]) / dask_row[3].execution["chunks"]
        print(f"Dask overhead per chunk: {overhead * 1e3:.2f} ms round trip of an empty task; "
              f"{per_chunk * 1e3:+.1f} ms per chunk against the local 2-process run")


def _load() -> str:
    try:
        import os
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except (AttributeError, OSError):
        return "n/a"


if __name__ == "__main__":
    main()
