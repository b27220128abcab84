"""Synthesis stage: :class:`~smcgen.ir.Analysis` -> :class:`~smcgen.ir.ControllerLaw` per scheme.

The scheme's synthesis function comes from the registry (:mod:`smcgen.schemes`); its
module (and SciPy, for the linear ones) is imported only when that scheme is
synthesized, which keeps a cold `smcgen compile` short.

:func:`design` is the controller-dependent design on its own (the SEOM's ε and its
redesign, :mod:`smcgen.synthesis.zeros`; the observer gains,
:mod:`smcgen.synthesis.observer`), which ``smcgen analyze`` reports beside the process
analysis (docs/architecture-decisions.md, 69).
"""
from dataclasses import replace

from smcgen.errors import SynthesisError
from smcgen.ir import ControllerDesign, ProcessKind
from smcgen.schemes import REGISTRY, SchemeName, get_scheme
from smcgen.settings import SeomOptions, controller_section

__all__ = ["synthesize", "design", "SCHEMES"]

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


def design(an, overrides=None) -> ControllerDesign:
    """The controller design of a state-space process, without the law.

    ``seom``: the zero assignment of the auxiliary output, its ε-redesign and the SEOM's
    singular and margin-lost times (:func:`smcgen.synthesis.zeros.design_zeros`) when the
    output is non-minimum phase or the scheme is ``seom_smc`` (and there are at least two
    states), with the controller's ``seom`` settings (defaults without them) and numeric
    ``bounds.b_min``. ``observer``: the sliding-observer gains of ``controller.observer``.
    ``overrides`` are merged into the controller section as for :func:`synthesize`.
    """
    model = an.model
    if model.kind is not ProcessKind.STATE_SPACE:
        return ControllerDesign()
    ctrl = controller_section(model.controller, overrides) if model.controller is not None else {}
    notes: tuple = ()
    seom = None
    if ((not an.minimum_phase or ctrl.get("scheme") == SchemeName.SEOM.value)
            and len(model.state_space.x) >= 2):
        from smcgen.synthesis.zeros import b_min_hat_of, design_zeros
        options = SeomOptions.from_mapping(ctrl.get("seom"), "controller.seom")
        seom, notes = design_zeros(an, options, b_min_hat_of(ctrl.get("bounds")))
    observer = None
    if ctrl.get("observer"):
        from smcgen.synthesis.observer import observer_design
        observer = observer_design(model, ctrl["observer"])
    return ControllerDesign(seom=seom, observer=observer, notes=notes)
