"""Issue 12 item 1: the symbolic analysis against the relative degree, three paths in one run.

    python benchmarks/bench_analysis_scaling.py [--quick] [--max-n N] [--linear-states N]

Builds, as model files (docs/model-format.md §1), a chain of n isothermal CSTRs in series
with a second-order reaction in each, the feed concentration of the first as the input and
the last concentration as the output (relative degree n), for n = 2..10:

    dc_1/dt = D (c_in - c_1) - k c_1^2,   dc_i/dt = D (c_{i-1} - c_i) - k c_i^2,   y = c_n,

and times ``analyze_model`` on each, side by side in one run, each timing in a fresh
interpreter (SymPy keeps state between two analyses of the same expressions in one
process, and the second path timed there looked up to 3x faster than it is):

- ``sympy.diff``: the plain ``sympy.diff``/``xreplace`` SymPy tree of before decision 89
  (``smcgen.analysis.derivative.sympy_reference``);
- ``memo``: the memoized SymPy derivative of decision 89, the whole chain as a SymPy tree
  (``SYMPY_CHAIN_NODES`` raised out of reach);
- ``graph``: what ships (decision 92): SymPy while L_f^k h is within SYMPY_CHAIN_NODES tree
  nodes, a CasADi expression graph from there.

The three must give the same ``lie`` chain (``srepr`` digest of its SymPy forms, made after
the timing). It prints the table and the ratio t(n = 10)/t(n = 5) of each path (the goal of
the issue: at most 4).

L_f^10 h of the 10-tank chain has 440 206 tree nodes, over MAX_DERIVED_NODES (100 000): with
the shipped budgets the SymPy paths refuse it, while the graph path analyses it (the shipped
budgets' result is printed as well); the table is made with the budget raised to 10^6 so that
all paths finish and their chains can be compared.

Then a linear model of ``--linear-states`` (default 150) states: a tank cascade with
back-mixing (tridiagonal A), fed and measured at the first tank (relative degree 1, 149
zeros), analysed under the shipped budgets (an affine model may have MAX_LINEAR_STATES = 200).

``--quick`` times the ``sympy.diff`` path only up to n = 8 (at n = 10 it takes minutes).
Nothing here is asserted by the test suite.
"""
from __future__ import annotations

import argparse
import hashlib
import math
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import sympy as sp  # noqa: E402
from sympy.core.cache import clear_cache  # noqa: E402

from smcgen import budgets  # noqa: E402
from smcgen.analysis import analyze_model  # noqa: E402
from smcgen.analysis.derivative import sympy_reference  # noqa: E402
from smcgen.errors import SmcgenError  # noqa: E402
from smcgen.model import load_model_text  # noqa: E402


def cstr_chain_yaml(n: int, D: float = 0.5, k: float = 0.2, c_in: float = 2.0) -> str:
    """n isothermal CSTRs in series, A -> B second order, at their exact steady state."""
    ops, prev = [], c_in
    for _ in range(n):
        prev = (-D + math.sqrt(D * D + 4 * k * D * prev)) / (2 * k)
        ops.append(prev)
    states = "".join(f"  c{i + 1}: {c!r}\n" for i, c in enumerate(ops))
    dyn = "  c1: D*(c_in - c1) - k*c1**2\n" + "".join(
        f"  c{i + 1}: D*(c{i} - c{i + 1}) - k*c{i + 1}**2\n" for i in range(1, n))
    return (f"smcgen: 1\nname: cstr_chain_{n}\nparameters:\n  D: {D}\n  k: {k}\n"
            f"states:\n{states}input:\n  c_in: {c_in}\noutput: c{n}\ndynamics:\n{dyn}")


def backmixed_cascade_yaml(n: int, D: float = 1.0, R: float = 0.5, k: float = 0.2) -> str:
    """n tanks with forward flow D, back-mixing R and a first-order reaction, fed and
    measured at tank 1; linear, written around the origin (a steady state for u = 0)."""
    states = "".join(f"  x{i}: 0.0\n" for i in range(1, n + 1))
    dyn = []
    for i in range(1, n + 1):
        inflow = "u" if i == 1 else f"x{i - 1}"
        back = f" + R*(x{i + 1} - x{i})" if i < n else ""
        dyn.append(f"  x{i}: D*({inflow} - x{i}){back} - k*x{i}\n")
    return (f"smcgen: 1\nname: cascade_{n}\nparameters:\n  D: {D}\n  R: {R}\n  k: {k}\n"
            f"states:\n{states}input:\n  u: 0.0\noutput: x1\ndynamics:\n{''.join(dyn)}")


PATHS = ("sympy.diff", "memo", "graph")


def _time_in_child(text: str, path: str, max_nodes: int, max_states: int) -> tuple:
    """(seconds, relative degree or the error, digest of the lie chain) of one analysis by
    ``path`` (one of PATHS), in a fresh interpreter: SymPy keeps state between analyses of
    the same expressions (object caches, assumptions), which made the second of two paths in
    one process look faster."""
    budgets.MAX_DERIVED_NODES = max_nodes
    budgets.MAX_STATES = max_states
    if path == "memo":
        budgets.SYMPY_CHAIN_NODES = 10**12
    analyze_model(load_model_text(cstr_chain_yaml(2)))          # imports, first-call costs
    model = load_model_text(text)
    clear_cache()
    start = time.perf_counter()
    try:
        if path == "sympy.diff":
            with sympy_reference():
                an = analyze_model(model)
        else:
            an = analyze_model(model)
    except SmcgenError as exc:
        return time.perf_counter() - start, f"refused: {exc}", None
    seconds = time.perf_counter() - start
    summary = (an.relative_degree, len(an.linearization.zeros), an.minimum_phase)
    try:      # the SymPy forms (made here, after the timing, for a graph's members)
        digest = hashlib.sha256("|".join(sp.srepr(sp.sympify(e)) for e in an.lie)
                                .encode()).hexdigest()
    except SmcgenError:
        digest = None
    return seconds, summary, digest


def timed(text: str, path: str, max_nodes: int = budgets.MAX_DERIVED_NODES,
          max_states: int = budgets.MAX_STATES) -> tuple:
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        return pool.submit(_time_in_child, text, path, max_nodes, max_states).result()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="old path only up to n = 8")
    ap.add_argument("--max-n", type=int, default=10)
    ap.add_argument("--linear-states", type=int, default=150)
    args = ap.parse_args(argv)

    print("CSTR chain, relative degree n (MAX_DERIVED_NODES raised to 10^6; each timing in a "
          "fresh interpreter):")
    print(f"{'n':>3} " + " ".join(f"{p + ' [s]':>15}" for p in PATHS)
          + f" {'diff/graph':>10} {'memo/graph':>10}  rho  same lie chain")
    times: dict = {}
    for n in range(2, args.max_n + 1):
        text = cstr_chain_yaml(n)
        row, digests, rho = {}, set(), None
        for path in PATHS:
            if path == "sympy.diff" and args.quick and n > 8:
                row[path] = math.nan
                continue
            t, got, digest = timed(text, path, max_nodes=10**6)
            row[path] = t
            digests.add(digest)
            rho = got[0] if isinstance(got, tuple) else got
        times[n] = row
        print(f"{n:>3} " + " ".join(f"{row[p]:>15.3f}" for p in PATHS)
              + f" {row['sympy.diff'] / row['graph']:>10.1f} {row['memo'] / row['graph']:>10.1f}"
              f"  {rho!s:>3}  {len(digests) == 1 and None not in digests}", flush=True)
    if 5 in times and args.max_n in times:
        hi = args.max_n
        print(f"ratio t({hi})/t(5): " + ", ".join(
            f"{p} {times[hi][p] / times[5][p]:.1f}" for p in PATHS))
    if args.max_n >= 10:
        for path in ("memo", "graph"):
            t, got, _ = timed(cstr_chain_yaml(10), path)
            print(f"n = 10 with the shipped MAX_DERIVED_NODES, {path}: {t:.2f} s to "
                  f"{got[:70] + ' ...' if isinstance(got, str) else 'the analysis'}")

    n = args.linear_states
    print(f"\nlinear cascade, {n} states (shipped budgets):")
    t_new, got, _ = timed(backmixed_cascade_yaml(n), "graph")
    if isinstance(got, str):
        print(f"  after: {t_new:.2f} s, {got}")
    else:
        print(f"  after: {t_new:.2f} s, relative degree {got[0]}, {got[1]} zeros, "
              f"minimum phase {got[2]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
