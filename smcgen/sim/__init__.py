"""Simulation stage: closed-loop runs, metrics and plots (numeric only, no SymPy)."""
from smcgen.sim.closed_loop import SimResult, run_closed_loop
from smcgen.sim.metrics import metrics

__all__ = ["SimResult", "run_closed_loop", "metrics", "simulate"]


def simulate(model, scenario=None, out_dir="build", controller="runner"):
    """Run scenarios of a model; see :func:`smcgen.pipeline.simulate`."""
    from smcgen.pipeline import simulate as _simulate
    return _simulate(model, scenario, out_dir, controller)
