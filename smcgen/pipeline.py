"""The named pipeline stages, each adding its stage and file context to errors.

``load_model`` (model) -> ``analyze`` (analysis). Later stages (synthesis,
codegen, build, simulation) are added here as they are implemented.
"""
from __future__ import annotations

from smcgen.analysis import analyze_model
from smcgen.errors import AnalysisError, SmcgenError
from smcgen.ir import Analysis, ProcessModel
from smcgen.model import load_model as _load_model

__all__ = ["load_model", "analyze", "StageError"]


class StageError(SmcgenError):
    """An error raised inside a stage, with the stage and model file named."""


def load_model(path) -> ProcessModel:
    """Model stage: read and validate a model file (raises ModelError)."""
    return _load_model(path)


def analyze(model: ProcessModel) -> Analysis:
    """Analysis stage; an AnalysisError is re-raised with the stage and file as context."""
    try:
        return analyze_model(model)
    except AnalysisError as exc:
        raise AnalysisError(f"stage analysis ({model.where('output')}): {exc}") from exc
