"""smcgen: a symbolic-to-C sliding mode controller compiler for chemical processes.

A process model (YAML) is analysed symbolically (relative degree, normal form,
zero dynamics, zero polynomials), then a sliding mode controller of the
chosen scheme of Peng (2004) is synthesized, emitted as C, compiled and
validated in closed loop.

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
>>> m.analyze().relative_degree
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
from smcgen.ir import Analysis, ProcessKind, ProcessModel
from smcgen.model import load_model_text, load_step_response
from smcgen.pipeline import analyze, load_model

__version__ = "0.1.0"

__all__ = [
    "__version__", "load_model", "load_model_text", "load_step_response", "analyze",
    "ProcessModel", "Analysis", "ProcessKind",
    "SmcgenError", "ModelError", "AnalysisError", "SynthesisError", "CodegenError",
    "BuildError", "Location",
]
