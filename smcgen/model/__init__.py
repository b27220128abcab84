"""Model stage: YAML model files -> :class:`~smcgen.ir.ProcessModel` (see loader)."""
from smcgen.model.control_interop import model_document_from_control, model_from_control
from smcgen.model.loader import load_model, load_model_text
from smcgen.model.stepdata import load_step_response

__all__ = ["load_model", "load_model_text", "load_step_response", "model_from_control",
           "model_document_from_control"]
