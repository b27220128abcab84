"""Simulation stage: closed-loop runs, metrics and plots (numeric only, no SymPy).

Scenario runs of a model (controller, true plant, engine, baselines) are
:func:`smcgen.scenario.simulate`, one layer up.
"""
from smcgen.sim.closed_loop import SimResult, run_closed_loop
from smcgen.sim.metrics import metrics

__all__ = ["SimResult", "run_closed_loop", "metrics"]
