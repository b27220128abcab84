"""Synthesis stage: :class:`~smcgen.ir.Analysis` -> :class:`~smcgen.ir.ControllerLaw` per scheme.

The scheme's synthesis function comes from the registry (:mod:`smcgen.schemes`); its
module (and SciPy, for the linear ones) is imported only when that scheme is
synthesized, which keeps a cold `smcgen compile` short.
"""
from dataclasses import replace

from smcgen.errors import SynthesisError
from smcgen.schemes import REGISTRY, get_scheme

__all__ = ["synthesize", "SCHEMES"]

#: The implemented scheme names (strings), for ``name in SCHEMES`` checks.
SCHEMES = frozenset(s.value for s in REGISTRY)


def synthesize(an, overrides=None, model_hash: str = ""):
    """Synthesize the controller of the model's scheme (``controller.scheme``)."""
    ctrl = an.model.controller
    if ctrl is None:
        raise SynthesisError("the model has no controller section; add 'controller: {scheme: "
                             "...}'")
    scheme = get_scheme((overrides or {}).get("scheme", ctrl["scheme"]))
    return replace(scheme.synthesize_function()(an, overrides), model_hash=model_hash)
