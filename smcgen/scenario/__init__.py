"""Scenario layer: a model's scenarios run end to end, and Monte Carlo over drawn plants.

In: a :class:`~smcgen.ir.ProcessModel` (or its file) and scenario names. Out:
:class:`~smcgen.sim.SimResult` with metrics (:func:`run_scenario`, :func:`simulate`) or a
:class:`MonteCarloResult` (:func:`run_montecarlo`). This is the one layer that strings
the stages together for a scenario: the controller through :mod:`smcgen.pipeline`
(compiled, or the Python reference of :mod:`smcgen.runtime.reference`), the true plant
(:mod:`smcgen.scenario.plant`), the engines of :mod:`smcgen.sim` and the baselines of
:mod:`smcgen.synthesis.baselines`. ``run`` (one scenario), ``montecarlo`` (many draws),
``plant`` (the true plant as numeric functions and as the compiled runner's model),
``derivation`` (the derivation report of ``smcgen report``, rendered by ``document``).
"""
from smcgen.scenario.montecarlo import MonteCarloResult, MonteCarloSpec, run_montecarlo
from smcgen.scenario.run import compile_runner, controller_dir, run_scenario, simulate

__all__ = ["run_scenario", "simulate", "compile_runner", "controller_dir", "run_montecarlo",
           "MonteCarloSpec", "MonteCarloResult"]
