"""Synthesis stage: :class:`~smcgen.ir.Analysis` -> :class:`~smcgen.ir.ControllerLaw` per scheme."""
from smcgen.errors import SynthesisError
from smcgen.synthesis.adaptive import synthesize_adaptive
from smcgen.synthesis.decentralized import synthesize_decentralized
from smcgen.synthesis.linear import synthesize_linear
from smcgen.synthesis.seom import synthesize_seom

__all__ = ["synthesize", "SCHEMES"]

SCHEMES = {"adaptive_smc": synthesize_adaptive, "seom_smc": synthesize_seom,
           "sopdt_smc": synthesize_linear, "fopdt_smc": synthesize_linear,
           "decentralized_smc": synthesize_decentralized}


def synthesize(an, overrides=None, model_hash: str = ""):
    """Synthesize the controller of the model's scheme (``controller.scheme``)."""
    from dataclasses import replace
    ctrl = an.model.controller
    if ctrl is None:
        raise SynthesisError("the model has no controller section; add 'controller: {scheme: "
                             "...}'")
    scheme = (overrides or {}).get("scheme", ctrl["scheme"])
    if scheme not in SCHEMES:
        raise SynthesisError(f"scheme {scheme} is not implemented yet (available: "
                             f"{', '.join(sorted(SCHEMES))})")
    return replace(SCHEMES[scheme](an, overrides), model_hash=model_hash)
