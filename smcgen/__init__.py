"""smcgen: a symbolic-to-C sliding mode controller compiler for chemical processes.

A process model (YAML) is analysed symbolically (relative degree, normal form,
zero dynamics, zero polynomials), then a sliding mode controller of the
chosen scheme of Peng (2004) is synthesized, emitted as C, compiled and
validated in closed loop. Heavy modules (SymPy, CasADi) are imported on first
use, so loading a cached controller stays fast.

Examples
--------
>>> import smcgen
>>> m = smcgen.load_model_text('''
... smcgen: 1
... name: tank
... states: {h: 1.0}
... input: {q: 1.0}
... output: h
... dynamics: {h: -h + q}
... ''')
>>> smcgen.analyze(m).relative_degree
1
"""
from smcgen.errors import (
    AnalysisError,
    BuildError,
    CodegenError,
    Location,
    ModelError,
    SmcgenError,
    SynthesisError,
)
from smcgen.version import __version__

_LAZY = {
    "load_model": "smcgen.pipeline", "analyze": "smcgen.pipeline",
    "synthesize": "smcgen.pipeline", "generate": "smcgen.pipeline",
    "compile": "smcgen.pipeline", "export_fmu": "smcgen.pipeline",
    "load_model_text": "smcgen.model", "load_step_response": "smcgen.model",
    "model_from_control": "smcgen.model",
    "ProcessModel": "smcgen.ir", "Analysis": "smcgen.ir", "ProcessKind": "smcgen.ir",
    "ControllerLaw": "smcgen.ir",
    "CompiledController": "smcgen.runtime.loader", "StaleLibraryError": "smcgen.runtime.loader",
    "SimResult": "smcgen.sim",
    "simulate": "smcgen.scenario", "run_montecarlo": "smcgen.scenario",
    "MonteCarloSpec": "smcgen.scenario",
    "tune": "smcgen.scenario.tune", "TuneSpec": "smcgen.scenario.tune",
}

__all__ = ["__version__", "SmcgenError", "ModelError", "AnalysisError", "SynthesisError",
           "CodegenError", "BuildError", "Location", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'smcgen' has no attribute {name!r}")
