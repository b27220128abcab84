"""The scheme registry: one :class:`Scheme` per control scheme, and the status bits.

A scheme is everything the stages need to know about one control law: its name
(:class:`SchemeName`), where in the thesis it comes from, which processes it
applies to, whether it tracks a setpoint or runs several loops, and lazy
references (``"module:attribute"``) to its typed settings, its synthesis
function, its code-generation emitter and C template, and its Python reference
step. The stage modules are imported only when a scheme's part is asked for,
so this module stays at the bottom of the import graph (it imports
:mod:`smcgen.ir` and :mod:`smcgen.errors` only), and loading a cached
controller imports neither SymPy nor CasADi.

Adding a scheme: a synthesis module, a C template with its emitter, a settings
class, a Python reference and one entry of :data:`REGISTRY`.

Examples
--------
>>> get_scheme("fopdt_smc").tracks_setpoint
True
>>> [s.value for s in SchemeName][:2]
['adaptive_smc', 'seom_smc']
>>> int(Status.SATURATED | Status.A_GUARD)
6
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntFlag
from importlib import import_module

from smcgen.errors import SynthesisError
from smcgen.ir import ProcessKind

__all__ = ["SchemeName", "Status", "Tunable", "Scheme", "REGISTRY", "get_scheme", "scheme_names",
           "BASELINES", "MATRIX_BASELINES"]


class SchemeName(str, Enum):
    """The names of the control schemes, as written in ``controller.scheme``."""

    ADAPTIVE = "adaptive_smc"
    SEOM = "seom_smc"
    SOPDT = "sopdt_smc"
    FOPDT = "fopdt_smc"
    DECENTRALIZED = "decentralized_smc"
    NFC = "smc_nfc"
    NMP = "nmp_smc"

    def __str__(self) -> str:
        return self.value


class Status(IntFlag):
    """Status bits a controller step returns (C header, Python references, reports).

    Defined here once: the header's ``NAME_STATUS_*`` defines are rendered from it
    (:meth:`c_defines`, :meth:`c_doc`), the Python references OR these values, and
    :meth:`describe` gives the legend of a report's ``status_flags`` column.
    """

    BAD_MEASUREMENT = 1   # non-finite/out-of-range measurement or intermediate: held
    SATURATED = 2         # command clipped to the input limits
    A_GUARD = 4           # |a(x̂)| below its guard: divided by ±guard instead
    BLEND_HELD = 8        # seom_smc: the blend e^{-λ_s t} is held before the singular time

    @classmethod
    def c_defines(cls, name: str) -> str:
        """The ``#define NAME_STATUS_*`` lines of the generated header."""
        return "\n".join(f"#define {name}_STATUS_{m.name} {int(m)}" for m in cls)

    @classmethod
    def c_doc(cls, name: str) -> str:
        """The header comment lines documenting each bit."""
        lines = []
        for m in cls:
            first, *rest = _STATUS_DOC[str(m.name)]
            lines.append(f" *   {name}_{'STATUS_' + str(m.name):<22}  {first}")
            lines += [f" *{' ' * 35}{text}" for text in rest]
        return "\n".join(lines)

    @classmethod
    def describe(cls) -> str:
        """Legend of the status bits for reports.

        Examples
        --------
        >>> Status.describe()
        '1 bad measurement held, 2 saturated, 4 division guard, 8 SEOM blend held'
        """
        return ", ".join(f"{int(m)} {_STATUS_SHORT[str(m.name)]}" for m in cls)


#: Header documentation of each bit (the first line follows the define's name).
_STATUS_DOC = {
    "BAD_MEASUREMENT": ("y not finite, out of range, or the law not finite:",
                        "the last command is held"),
    "SATURATED": ("the command was clipped to the input limits",),
    "A_GUARD": ("|a(x^)| below its guard: bounded fallback, no division by ~0",),
    "BLEND_HELD": ("seom_smc: the SEOM blend exp(-lambda_s t) is held before the",
                   "singular time (y_s stays a fixed statically equivalent output)"),
}
_STATUS_SHORT = {"BAD_MEASUREMENT": "bad measurement held", "SATURATED": "saturated",
                 "A_GUARD": "division guard", "BLEND_HELD": "SEOM blend held"}


@dataclass(frozen=True)
class Tunable:
    """One setting ``smcgen tune`` may change (docs/tuning.md, Automatic tuning).

    ``path`` is the dotted key under ``controller:``; the value tried is the untuned design's
    (the resolved setting, derived or written) changed by a factor a in [``low``, ``high``],
    searched in log a. ``rule`` says how a acts: ``scale`` multiplies the number (or every
    number of a list); ``roots`` scales every root of the sliding polynomial by a (c_i times
    a^(degree - i), the integral root included when integral action is on), so the
    surface's shape is kept and only its rate changes.

    Examples
    --------
    >>> Tunable("beta", "scale", doc="boundary layer").low
    0.2
    """

    path: str
    rule: str = "scale"
    low: float = 0.2
    high: float = 5.0
    doc: str = ""


def _resolve(ref: str):
    module, _, attr = ref.partition(":")
    return getattr(import_module(module), attr)


@dataclass(frozen=True)
class Scheme:
    """One control scheme: its flags and lazy references to its stage parts.

    ``settings``, ``synthesis``, ``emitter`` and ``reference`` are ``"module:attribute"``
    paths resolved on first use (:meth:`settings_class`, :meth:`synthesize_function`,
    :meth:`emitter_function`, :meth:`reference_class`); ``template`` is the file name of
    the step's C template in ``smcgen/codegen/templates``.
    """

    name: SchemeName
    title: str
    thesis: str                      # thesis section and equations
    process_kinds: frozenset         # ProcessKind values the scheme accepts
    tracks_setpoint: bool            # False: a regulator holding the operating point
    multi_loop: bool                 # several outputs and inputs (NAME_set_setpoint(s, i, r))
    settings: str
    synthesis: str
    emitter: str
    template: str
    reference: str
    note: str = ""                   # appended to the thesis citation in NAME.c's first line
    tunables: tuple = ()             # the Tunable settings of ``smcgen tune``

    def settings_class(self):
        """The frozen dataclass of the scheme's settings."""
        return _resolve(self.settings)

    def synthesize_function(self):
        """``f(analysis, overrides) -> ControllerLaw``."""
        return _resolve(self.synthesis)

    def emitter_function(self):
        """``f(law, common) -> dict`` of the scheme's template substitutions."""
        return _resolve(self.emitter)

    def reference_class(self):
        """The Python reference step of the scheme (``cls(law)``)."""
        return _resolve(self.reference)

    def settings_schema(self) -> dict:
        """JSON-schema fragment of the scheme's own settings (docs/model-format.md §3): property
        name -> schema, without ``scheme`` and ``sample_time`` (common to all)."""
        return self.settings_class().json_schema()


_SS, _TF, _TM = ProcessKind.STATE_SPACE, ProcessKind.TRANSFER_FUNCTION, ProcessKind.TRANSFER_MATRIX
_SET = "smcgen.settings"
_EMIT = "smcgen.codegen.emitters"
_REF = "smcgen.runtime.reference"

# What `smcgen tune` changes: the rates and gains that trade speed against command activity.
# Structural choices (scheme, predictor, integral on or off, observer, bounds, which are facts
# of the uncertainty, not knobs) stay the user's.
_SURFACE = Tunable("sliding.c", "roots", doc="surface rate: every root of the sliding "
                   "polynomial scaled by a (relative degree >= 2)")
_NONLINEAR = (
    _SURFACE,
    Tunable("beta", doc="boundary layer (delta unit)"),
    Tunable("gain.k0", doc="initial/base adaptive gain k^(0) (1/time)"),
    Tunable("gain.gamma", doc="adaptation rate gamma~ of (3.22)"),
    Tunable("integral.gain", doc="integral rate lambda_I (1/time), when integral action is on"),
)
_LINEAR = (_SURFACE, Tunable("alpha", doc="reaching gain alpha (2.15, 2.27)"),
           Tunable("beta", doc="boundary layer (delta unit)"))

#: Every implemented scheme, in the order of the thesis' chapters 3, 4, 2, 5, then beyond it.
REGISTRY: dict[SchemeName, Scheme] = {s.name: s for s in (
    Scheme(SchemeName.ADAPTIVE, "predictor + adaptive-gain sliding mode control",
           "ch. 3, eqs. (3.14)-(3.23)", frozenset({_SS}), True, False,
           f"{_SET}:AdaptiveSettings", "smcgen.synthesis.adaptive:synthesize_adaptive",
           f"{_EMIT}:emit_nonlinear", "nonlinear_smc.c.tmpl", f"{_REF}:ReferenceController",
           tunables=_NONLINEAR),
    Scheme(SchemeName.SEOM, "adaptive SMC on a statically equivalent output",
           "ch. 4, eqs. (4.4)-(4.34)", frozenset({_SS}), True, False,
           f"{_SET}:SeomSettings", "smcgen.synthesis.seom:synthesize_seom",
           f"{_EMIT}:emit_nonlinear", "nonlinear_smc.c.tmpl", f"{_REF}:ReferenceController",
           note=" on the statically equivalent output, ch. 4", tunables=_NONLINEAR),
    Scheme(SchemeName.SOPDT, "SMC on a second-order-plus-dead-time model",
           "§2.1, eqs. (2.2)-(2.19)", frozenset({_SS, _TF}), True, False,
           f"{_SET}:LinearSettings", "smcgen.synthesis.linear:synthesize_linear",
           f"{_EMIT}:emit_linear", "linear_smc.c.tmpl", f"{_REF}:LinearReference",
           tunables=_LINEAR),
    Scheme(SchemeName.FOPDT, "SMC on a first-order-plus-dead-time model",
           "§2.1, eqs. (2.23)-(2.31)", frozenset({_SS, _TF}), True, False,
           f"{_SET}:LinearSettings", "smcgen.synthesis.linear:synthesize_linear",
           f"{_EMIT}:emit_linear", "linear_smc.c.tmpl", f"{_REF}:LinearReference",
           tunables=_LINEAR),
    Scheme(SchemeName.DECENTRALIZED, "decentralized FOPDT SMC loops with static decouplers",
           "§2.2, eqs. (2.32)-(2.39)", frozenset({_TM}), True, True,
           f"{_SET}:DecentralizedSettings",
           "smcgen.synthesis.decentralized:synthesize_decentralized",
           f"{_EMIT}:emit_decentralized", "decentralized_smc.c.tmpl",
           f"{_REF}:DecentralizedReference", tunables=_LINEAR),
    Scheme(SchemeName.NFC, "SMC blended with a neural fuzzy controller",
           "ch. 5, eqs. (5.17)-(5.50)", frozenset({_SS}), True, False,
           f"{_SET}:NfcSettings", "smcgen.synthesis.nfc:synthesize_nfc",
           f"{_EMIT}:emit_nfc", "nfc_smc.c.tmpl", "smcgen.runtime.nfc_reference:NfcReference",
           tunables=(_SURFACE, Tunable("gamma", doc="reaching margin gamma of (5.18)"),
                     Tunable("nfc.alpha", doc="input scalings of M (5.22), both by a"),
                     Tunable("nfc.psi", doc="blend width psi (5.49), delta unit"))),
    Scheme(SchemeName.NMP, "SMC on a minimum-phase auxiliary output with an outer integral "
           "loop (non-minimum-phase processes)", "h_e (4.4)-(4.10), ch. 3 law (3.22)-(3.23); "
           "beyond the thesis", frozenset({_SS}), True, False,
           f"{_SET}:NmpSettings", "smcgen.synthesis.nmp:synthesize_nmp",
           f"{_EMIT}:emit_nonlinear", "nmp_smc.c.tmpl", f"{_REF}:NmpReference",
           note=" on the auxiliary output h_e for all time, with an outer integral loop",
           tunables=_NONLINEAR[:4] + (Tunable("nmp.outer_gain", low=0.2, high=1.5,
                                              doc="outer integral gain k_I (1/time); above "
                                              "1.5x the rule it nears half the RHP zero"),)),
)}


def scheme_names() -> tuple:
    """The implemented scheme names as strings, sorted."""
    return tuple(sorted(s.value for s in REGISTRY))


def get_scheme(name) -> Scheme:
    """The :class:`Scheme` called ``name`` (a string or :class:`SchemeName`).

    Raises
    ------
    SynthesisError
        for a name that is not a scheme; the message lists the available ones.

    Examples
    --------
    >>> get_scheme("smc_nfc").thesis
    'ch. 5, eqs. (5.17)-(5.50)'
    >>> get_scheme("pid")
    Traceback (most recent call last):
    ...
    smcgen.errors.SynthesisError: scheme pid is not implemented (available: adaptive_smc, \
decentralized_smc, fopdt_smc, nmp_smc, seom_smc, smc_nfc, sopdt_smc)
    """
    try:
        return REGISTRY[SchemeName(name)]
    except (ValueError, KeyError):
        raise SynthesisError(f"scheme {name} is not implemented (available: "
                             f"{', '.join(scheme_names())})") from None


#: Baseline controllers of a SISO process (a scenario's ``compare:``), implemented in
#: :mod:`smcgen.synthesis.baselines`; the names are here so that the model loader checks
#: ``compare:`` lists without importing the controllers (and SciPy).
BASELINES = ("camacho_2000", "camacho_2003", "pi_blt", "roh_oh_1999", "pidsmc")
#: Multi-loop baselines of an n×n transfer matrix (diagonal pairing).
MATRIX_BASELINES = ("pi_blt", "pi_sequential", "camacho_rojas_2000")
