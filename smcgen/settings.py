"""Controller settings: the model's section merged with overrides, typed, defaults filled.

A scenario's ``controller:`` overrides (docs/model-format.md §4) are merged key by key
into the model's section (:func:`merge_settings`); a ``null`` removes a setting
(``predictor: null`` runs without predictor). The merged section becomes the
scheme's frozen settings dataclass (``AdaptiveSettings.from_mapping(section)``),
whose fields carry the defaults, units, documentation and JSON schema;
``smcgen analyze`` prints the values used.
"""
from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, cast

from smcgen.errors import SynthesisError
from smcgen.ir import freeze, thaw

__all__ = ["merge_settings", "controller_section", "surface_polynomial", "Settings",
           "setting", "AUTO",
           "NULL_IS_DEFAULT", "GainSettings", "SeomOptions", "AdaptiveSettings",
           "SeomSettings", "NfcNetwork", "EstimatorSettings", "NfcSettings", "LinearSettings",
           "DecentralizedSettings", "NmpOptions", "NmpSettings"]


#: Settings whose forms exclude each other (``sliding: {c}`` or ``{Q}``): an override
#: replaces them whole instead of merging.
REPLACED_WHOLE = ("sliding",)


def _fields(obj) -> tuple:
    """dataclasses.fields of a Settings subclass or instance (the base class itself is not a
    dataclass, which the type checker cannot see through)."""
    return fields(cast(Any, obj))


def merge_settings(base: Mapping | None, overrides: Mapping | None,
                   keep_null: bool = False) -> dict:
    """Deep-merge ``overrides`` into ``base``; a None value deletes the key.

    With ``keep_null`` a None value stays in place instead: the model loader validates
    that merge, so a null is accepted only where the controller schema allows one.

    Examples
    --------
    >>> merge_settings({"a": 1, "p": {"delay": 0.5}, "g": {"k0": 1}},
    ...                {"p": None, "g": {"gamma": 2}})
    {'a': 1, 'g': {'k0': 1, 'gamma': 2}}
    >>> merge_settings({"a": 1, "p": {"delay": 0.5}}, {"p": None}, keep_null=True)
    {'a': 1, 'p': None}
    """
    out = copy.deepcopy(thaw(base) if base is not None else {})
    for k, v in (thaw(overrides) if overrides else {}).items():
        if v is None and not keep_null:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict) and k not in REPLACED_WHOLE:
            out[k] = merge_settings(out[k], v, keep_null)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _scheme_fields(name) -> set | None:
    """The setting names of scheme ``name`` (None for an unknown scheme)."""
    from smcgen.schemes import REGISTRY, SchemeName
    try:
        cls = REGISTRY[SchemeName(name)].settings_class()
    except (ValueError, KeyError):
        return None
    return {f.name for f in _fields(cls)}


def controller_section(base: Mapping | None, overrides: Mapping | None,
                       keep_null: bool = False) -> dict:
    """A scenario's controller section: ``overrides`` merged into the model's ``base``
    (:func:`merge_settings`). An override that switches ``scheme`` keeps only the model's
    settings the new scheme has: the model's ``seom:`` does not follow a switch to
    ``nmp_smc``, its ``sliding`` and ``sample_time`` do.

    Examples
    --------
    >>> controller_section({"scheme": "seom_smc", "sample_time": 1, "seom": {"lambda_s": 0.3}},
    ...                    {"scheme": "nmp_smc"})
    {'scheme': 'nmp_smc', 'sample_time': 1}
    """
    new = (overrides or {}).get("scheme")
    if base is not None and new is not None and new != base.get("scheme"):
        keep = _scheme_fields(new)
        if keep is not None:
            base = {k: v for k, v in thaw(base).items() if k in keep}
    return merge_settings(base, overrides, keep_null)


# --- typed settings --------------------------------------------------------------------
# One frozen dataclass per scheme (the registry, smcgen.schemes, names each scheme's).
# A field's metadata carries its unit, its documentation, the JSON-schema fragment of the
# model file (docs/model-format.md §3) and the check ``from_mapping`` applies; nested sections
# (``gain``, ``nfc``, ``estimator``, ``seom``) are dataclasses of their own. Numbers are
# kept as written (an int stays an int): the resolved settings of a law, and so its law
# hash and manifest, are built from them exactly as from the dicts before. Sections of
# several forms (``sliding``, ``bounds``, ``predictor``, ``observer``) stay read-only
# mappings, validated by the model loader's schema and read by the synthesis.

_num = {"type": "number"}
_pos = {"type": "number", "exclusiveMinimum": 0}
_nonneg = {"type": "number", "minimum": 0}
_numexpr = {"type": ["number", "string"]}
_numpair = {"type": "array", "items": _num, "minItems": 2, "maxItems": 2}
_stable = {"type": "number", "exclusiveMaximum": 0}
_NAME = r"^[A-Za-z][A-Za-z0-9_]*\Z"     # model/schema.py NAME: the whole text


def _obj(props: dict, required: tuple = ()) -> dict:
    return {"type": "object", "properties": props, "required": list(required),
            "additionalProperties": False}


_SLIDING = {"type": "object", "additionalProperties": False, "maxProperties": 1,
            "minProperties": 1,
            "properties": {
                "c": {"type": "array", "items": _num, "minItems": 1},
                "Q": {"type": "array", "minItems": 2, "maxItems": 2,
                      "items": {"type": "array", "items": _num, "minItems": 2, "maxItems": 2}}}}
#: ``auto``: sampled; ``certified``: also a guaranteed bound by interval branch and bound
_BOUNDS = {"oneOf": [{"enum": ["auto", "certified"]},
                     _obj({"f_max": {"oneOf": [_nonneg, {"enum": ["auto", "certified"]}]},
                           "b_min": {"oneOf": [_num, {"enum": ["auto", "certified"]}]}})]}
_PREDICTOR = {"oneOf": [{"type": "null"}, _obj({
    "delay": _nonneg, "form": {"enum": ["auto", "thesis", "reanchored"]}})]}
#: ``integral:`` of the nonlinear schemes: null/false (off) or the integral sliding surface.
_INTEGRAL = {"oneOf": [{"type": "null"}, {"const": False}, _obj({
    "gain": _pos, "c0": _pos, "anti_windup": {"enum": ["conditional", "none"]}})]}
_OBSERVER = {"oneOf": [{"type": "null"}, _obj({
    "measured": {"type": "string", "pattern": _NAME},
    "poles": {"type": "array", "items": _stable, "minItems": 1},
    "switching_gain": _pos, "boundary_layer": _pos,
    "initial": {"type": "object", "propertyNames": {"pattern": _NAME},
                "additionalProperties": _numexpr, "minProperties": 0}},
    ("poles", "switching_gain", "boundary_layer"))]}
_DELTA = {"oneOf": [_nonneg, {"type": "array", "items": _nonneg, "minItems": 1}]}


def _positive(path: str, v) -> None:
    if not v > 0:
        raise SynthesisError(f"{path} = {v:g} must be > 0")


def _nonnegative(path: str, v) -> None:
    if not v >= 0:
        raise SynthesisError(f"{path} = {v:g} must be >= 0")


def _number(path: str, v) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise SynthesisError(f"{path} = {v!r} must be a finite number")


#: ``null=`` of :func:`setting`: an explicit null takes the default (the usual case).
NULL_IS_DEFAULT = object()


def setting(default=MISSING, *, schema: dict, doc: str, unit: str = "", check=None,
            nested=None, null=NULL_IS_DEFAULT):
    """A settings field: its default (none: required), JSON schema, documentation,
    unit, the check of ``from_mapping`` and, for a section, its dataclass.

    ``null`` is the value an explicit ``null`` in the section stands for, when it differs
    from the default (``predictor: null`` is "no predictor", an absent predictor the
    automatic one): the section must then be merged with ``keep_null`` so that the null
    of an override survives the merge."""
    meta = {"schema": schema, "doc": doc, "unit": unit, "check": check, "nested": nested,
            "null": null}
    if nested is not None:
        return field(default_factory=nested, metadata=meta)
    return field(default=default, metadata=meta)


class Settings:
    """Mixin of the settings dataclasses: construction from a controller section,
    the JSON schema of the model file, the documentation of each field."""

    @classmethod
    def from_mapping(cls, section: Mapping | None, path: str = "controller"):
        """The settings of a (merged) controller section, checked; defaults filled.

        A missing or null value takes the default; a required one (no default) is an
        error, as is a key that is not a setting of the scheme.
        """
        section = dict(section or {})
        names = [f.name for f in _fields(cls)]
        unknown = sorted(set(section) - set(names))
        if unknown:
            owner = f"of {section['scheme']}" if isinstance(section.get("scheme"), str) else "here"
            raise SynthesisError(f"{path}.{unknown[0]} is not a setting {owner} (its settings: "
                                 f"{', '.join(names)})")
        values = {}
        for f in _fields(cls):
            where, raw = f"{path}.{f.name}", section.get(f.name)
            nested, check = f.metadata["nested"], f.metadata["check"]
            if nested is not None:
                if raw is not None and not isinstance(raw, Mapping):
                    raise SynthesisError(f"{where} must be a mapping, not {raw!r}")
                values[f.name] = nested.from_mapping(raw, where)
                continue
            if raw is None and f.name in section and f.metadata["null"] is not NULL_IS_DEFAULT:
                values[f.name] = f.metadata["null"]
                continue
            if raw is None:
                if f.default is MISSING:
                    raise SynthesisError(f"{where} is required for this scheme; add it")
                values[f.name] = f.default
                continue
            if check is not None:
                check(where, raw)
            values[f.name] = freeze(raw)
        return cls(**values)

    @classmethod
    def json_schema(cls) -> dict:
        """Property name -> JSON schema of the scheme's own settings (docs/model-format.md §3;
        ``scheme`` and ``sample_time`` are common to all and not included)."""
        return {f.name: f.metadata["schema"] for f in _fields(cls)
                if f.name not in ("scheme", "sample_time")}

    def as_dict(self) -> dict:
        """Field name -> value (nested sections as dicts), values as written."""
        return {f.name: (getattr(self, f.name).as_dict() if f.metadata["nested"] is not None
                         else getattr(self, f.name)) for f in _fields(self)}

    @classmethod
    def documentation(cls) -> dict:
        """Field name -> (unit, documentation, default) of the settings."""
        out = {}
        for f in _fields(cls):
            default = (f.default if f.default is not MISSING else
                       (f.default_factory() if f.default_factory is not MISSING else None))
            out[f.name] = (f.metadata["unit"], f.metadata["doc"], default)
        return out


def _check_number(extra=None):
    def check(path, v):
        _number(path, v)
        if extra is not None:
            extra(path, v)
    return check


def _check_numbers(path, v) -> None:
    for i, x in enumerate(v if isinstance(v, (list, tuple)) else [v]):
        _number(f"{path}[{i}]" if isinstance(v, (list, tuple)) else path, x)


_SCHEME = setting(None, schema={"type": "string"}, doc="the scheme's name (smcgen.schemes)")


def _sample_time():
    return setting(schema=_pos, unit="time unit of the model",
                   doc="sample time Ts of the controller (required)",
                   check=_check_number(_positive))


@dataclass(frozen=True, kw_only=True)
class GainSettings(Settings):
    """``gain:`` of the ch. 3/4 law: the adaptive gain k̂ (3.22).

    A field left out is derived from the model's scales (:mod:`smcgen.synthesis.defaults`;
    docs/tuning.md); the thesis models give the thesis's numbers."""

    k0: float | None = setting(None, schema=_nonneg, unit="1/time unit",
                               doc="initial adaptive gain k̂(0) (3.22); default λ",
                               check=_check_number(_nonnegative))
    gamma: float | None = setting(None, schema=_pos, unit="1/(time unit² · δ unit²)",
                                  doc="adaptation rate γ̃, k̂' = γ̃ δ̂² (3.22); default λ²/β²",
                                  check=_check_number(_positive))
    k_max: float | None = setting(None, schema=_pos, unit="1/time unit",
                                  doc="projection bound of k̂ (default: guards.default_k_max)",
                                  check=_check_number(_positive))
    leakage: float | None = setting(None, schema=_nonneg, unit="1/time unit",
                                    doc="σ-modification: k̂' = γ̃ δ_Δ² − leakage (k̂ − k̂(0)); "
                                    "default λ/10, thesis 0", check=_check_number(_nonnegative))
    dead_zone: float | None = setting(None, schema=_nonneg, unit="δ unit",
                                      doc="no adaptation while |δ̂| <= dead_zone (δ_Δ = |δ̂| − "
                                      "dead_zone); default β, thesis 0",
                                      check=_check_number(_nonnegative))
    kappa: float | None = setting(None, schema=_nonneg, unit="1/time unit",
                                  doc="weight of |δ̂| in the switching term (f̂_max + κ|δ̂|)/b̂_min "
                                  "(3.22, κ = 1 in the thesis's dimensionless time); default λ",
                                  check=_check_number(_nonnegative))


@dataclass(frozen=True, kw_only=True)
class SeomOptions(Settings):
    """``seom:`` the statically equivalent output (ch. 4; designed by synthesis.zeros)."""

    zeros: object = setting(None, schema={"oneOf": [{"const": "auto"}, {
        "type": "array", "items": _stable, "minItems": 1}]},
        doc="desired zeros of the auxiliary output h_e (4.9), or auto")
    shift: tuple | None = setting(None, schema={"type": "array", "items": _nonneg,
                                                "minItems": 1},
                                  doc="shifts of the ε-redesign (Fig. 4.2)")
    lambda_s: float | None = setting(None, schema=_nonneg, unit="1/time unit",
                                     doc="decay rate of the SEOM, y_s -> y (4.11); default "
                                     "1/(10 τ_dom) (synthesis.defaults.default_lambda_s)",
                                     check=_check_number(_nonnegative))
    hold: float | None = setting(0.1, schema={"type": "number", "minimum": 0,
                                              "exclusiveMaximum": 1}, null=None,
                                 doc="hold the blend e^{-λ_s t} once |L_g h_s(0, t)| falls to "
                                 "this fraction of |L_g h_e(0)| (before the singular time); "
                                 "0 or null: never hold", check=_check_number(_nonnegative))
    # bounded so that the ε-redesign ends: each sample solves a polynomial
    samples: int | None = setting(None, schema={"type": "integer", "minimum": 1,
                                                "maximum": 100_000},
                                  doc="samples of the uncertain box in the ε-redesign")
    max_iterations: int | None = setting(None, schema={"type": "integer", "minimum": 1,
                                                       "maximum": 1000},
                                         doc="iterations of the ε-redesign")


#: The default of ``predictor`` and ``integral`` of the nonlinear schemes: resolved by
#: the synthesis from the model (:mod:`smcgen.synthesis.defaults`).
AUTO = "auto"


@dataclass(frozen=True, kw_only=True)
class AdaptiveSettings(Settings):
    """``adaptive_smc``: a field left out is derived from the model's own scales
    (:mod:`smcgen.synthesis.defaults`, docs/tuning.md); the thesis models pin the ch. 3
    values."""

    scheme: str | None = _SCHEME
    sample_time: float = _sample_time()
    sliding: Mapping | None = setting(None, schema=_SLIDING,
                                      doc="sliding surface: c (c_1..c_ρ) or Q (ρ = 2) (3.18); "
                                      "default all roots at −λ")
    beta: float | None = setting(None, schema=_pos, unit="δ unit",
                                 doc="boundary layer β (3.19); default from f_max, T_s and the "
                                 "output's range", check=_check_number(_positive))
    gain: GainSettings = setting(schema=_obj({f.name: f.metadata["schema"]
                                              for f in fields(GainSettings)}),
                                 doc="adaptive gain (3.22)", nested=GainSettings)
    bounds: object = setting(None, schema=_BOUNDS,
                             doc="f_max (3.16), b_min (3.17): numbers, auto (sampled) or "
                             "certified (guaranteed by interval branch and bound)")
    predictor: object = setting(AUTO, schema=_PREDICTOR, null=None,
                                doc="predictor (3.20) {delay, form: auto|thesis|reanchored}; "
                                "absent: the model's delay, form auto (re-anchored when the "
                                "linearization is unstable); null: none")
    integral: object = setting(AUTO, schema=_INTEGRAL, null=None,
                               doc="integral sliding surface on the measured error {gain: the "
                               "integral rate λ_I (1/time unit), anti_windup}; absent: on, "
                               "λ_I = 1/(4 (1/λ + θ)); null or false: off")
    observer: Mapping | None = setting(None, schema=_OBSERVER,
                                       doc="sliding observer (4.56) of unmeasured states")
    measurement_filter: object = setting(
        AUTO, schema={"oneOf": [{"type": "null"}, {"const": False},
                                _obj({"time_constant": _pos})]}, null=None,
        unit="time unit", doc="first-order filter of the measurements {time_constant}; absent: "
        "on with 0.1/λ when the model declares sensor_noise; null or false: off")


@dataclass(frozen=True, kw_only=True)
class SeomSettings(AdaptiveSettings):
    """``seom_smc``: the ch. 3 settings and the SEOM's (ch. 4)."""

    seom: SeomOptions = setting(schema=_obj({f.name: f.metadata["schema"]
                                             for f in fields(SeomOptions)}),
                                doc="statically equivalent output (4.4)-(4.11)",
                                nested=SeomOptions)


@dataclass(frozen=True, kw_only=True)
class NmpOptions(Settings):
    """``nmp:`` the auxiliary output and the outer loop of ``nmp_smc``."""

    zeros: object = setting("auto", schema={"oneOf": [{"const": "auto"}, {
        "type": "array", "items": _stable, "minItems": 1}]},
        doc="desired zeros of the auxiliary output h_e (4.9); auto: the RHP zeros mirrored, "
        "moved left until L_g h_e keeps one sign over the region")
    outer_gain: float | None = setting(None, schema=_pos, unit="1/time unit",
                                       doc="k_I of the outer integral loop on y; default "
                                       "0.3 × min(smallest RHP zero, slowest assigned zero of "
                                       "h_e)", check=_check_number(
                                           _positive))


@dataclass(frozen=True, kw_only=True)
class NmpSettings(AdaptiveSettings):
    """``nmp_smc``: the ch. 3 law on the minimum-phase auxiliary output for all time, and an
    outer integral loop on the measured output (``integral`` is that outer loop: leave it
    out)."""

    nmp: NmpOptions = setting(schema=_obj({f.name: f.metadata["schema"]
                                           for f in fields(NmpOptions)}),
                              doc="auxiliary output and outer loop", nested=NmpOptions)


@dataclass(frozen=True, kw_only=True)
class NfcNetwork(Settings):
    """``nfc:`` the neural fuzzy controller (§5.3; §5.4, Table 5.1 defaults)."""

    terms: int = setting(7, schema={"type": "integer", "minimum": 2, "maximum": 15},
                         doc="Gaussian terms per input (5.24)")
    alpha: tuple | None = setting(None, schema=_numpair,
                                  doc="input scaling α of M = (1 - e^-αs)/(1 + e^-αs) (5.22); "
                                  "default (1/δ_ref, 1/(λ δ_ref)), thesis (1, 0.01)",
                                  check=_check_numbers)
    K3: float = setting(0.5, schema=_num, doc="output gain u_NFC = K3 u* (5.29)",
                        check=_check_number())
    eta: float = setting(0.5, schema=_nonneg, doc="learning rate of the rules (5.30)",
                         check=_check_number(_nonnegative))
    momentum: float = setting(0.0, schema=_nonneg, doc="momentum of the rules (5.30)",
                              check=_check_number(_nonnegative))
    psi: float | None = setting(None, schema=_pos,
                                doc="blend width ψ, d_s = min(|δ|/ψ, 1) (5.49); default δ_ref, "
                                "thesis 3", check=_check_number(_positive))
    width: float = setting(0.25, schema=_pos, doc="initial membership width b_ij (5.24)",
                           check=_check_number(_positive))
    mode: str = setting("blend", schema={"enum": ["blend", "nfc_only", "smc_only"]},
                        doc="blend (5.50), or the comparisons of Fig. 5.5")


@dataclass(frozen=True, kw_only=True)
class EstimatorSettings(Settings):
    """``estimator:`` the MNN 2q-m2-1 estimator of dδ/du* (5.36)-(5.48), §5.4 defaults."""

    q: int = setting(2, schema={"type": "integer", "minimum": 1, "maximum": 20},
                     doc="delays of δ and u_NFC fed to the network")
    hidden: int = setting(5, schema={"type": "integer", "minimum": 1, "maximum": 100},
                          doc="hidden neurons m2")
    eta: float = setting(0.3, schema=_nonneg, doc="learning rate (5.41)-(5.45)",
                         check=_check_number(_nonnegative))
    momentum: float = setting(0.01, schema=_nonneg, doc="momentum (5.41)-(5.45)",
                              check=_check_number(_nonnegative))
    init: float = setting(0.01, schema=_nonneg, doc="initial weights drawn in ±init",
                          check=_check_number(_nonnegative))
    seed: int = setting(1, schema={"type": "integer", "minimum": 0},
                        doc="seed of the initial weights")


@dataclass(frozen=True, kw_only=True)
class NfcSettings(Settings):
    """``smc_nfc`` (thesis §5.4 defaults)."""

    scheme: str | None = _SCHEME
    sample_time: float = _sample_time()
    sliding: Mapping | None = setting(None, schema=_SLIDING, doc="sliding surface (5.17)")
    gamma: float = setting(50.0, schema=_nonneg, doc="reaching margin γ of (5.18)",
                           check=_check_number())
    bounds: object = setting("auto", schema=_BOUNDS,
                             doc="B(x), A(x) from the uncertainty (5.15)-(5.16): auto")
    predictor: Mapping | None = setting(None, schema=_PREDICTOR,
                                        doc="predictor (3.20); absent or null: none")
    observer: Mapping | None = setting(None, schema=_OBSERVER,
                                       doc="sliding observer (4.56) of unmeasured states")
    nfc: NfcNetwork = setting(schema=_obj({f.name: f.metadata["schema"]
                                           for f in fields(NfcNetwork)}),
                              doc="neural fuzzy controller (5.22)-(5.35)", nested=NfcNetwork)
    estimator: EstimatorSettings = setting(
        schema=_obj({f.name: f.metadata["schema"] for f in fields(EstimatorSettings)}),
        doc="MNN estimator (5.36)-(5.48)", nested=EstimatorSettings)


@dataclass(frozen=True, kw_only=True)
class LinearSettings(Settings):
    """``sopdt_smc``, ``fopdt_smc`` (thesis ch. 2; α = 0.1, β = 0.4, Δ = ±25 %:
    docs/method.md, sopdt_smc and fopdt_smc)."""

    scheme: str | None = _SCHEME
    sample_time: float = _sample_time()
    sliding: Mapping | None = setting(None, schema=_SLIDING,
                                      doc="c: [c1, c2] (2.16, 2.26), or Q (2.14, SOPDT)")
    alpha: float = setting(0.1, schema=_nonneg, doc="reaching gain α (2.15, 2.27)",
                           check=_check_number(_nonnegative))
    beta: float = setting(0.4, schema=_pos, doc="boundary layer β of sat(δ/β)",
                          check=_check_number(_positive))
    delta: object = setting(0.25, schema=_DELTA,
                            doc="relative uncertainties Δ1..Δn (2.19, 2.31), or one number",
                            check=_check_numbers)
    predictor: Mapping | None = setting(None, schema=_PREDICTOR,
                                        doc="Smith-type predictor (2.2)-(2.4); absent or "
                                        "null: none")


@dataclass(frozen=True, kw_only=True)
class DecentralizedSettings(Settings):
    """``decentralized_smc`` (thesis §2.2)."""

    scheme: str | None = _SCHEME
    sample_time: float = _sample_time()
    sliding: Mapping | None = setting(None, schema=_SLIDING, doc="c: [c1, c2] of every loop")
    alpha: float = setting(0.1, schema=_nonneg, doc="reaching gain α of every loop (2.27)",
                           check=_check_number(_nonnegative))
    beta: float = setting(0.4, schema=_pos, doc="boundary layer β of every loop",
                          check=_check_number(_positive))
    delta: object = setting(0.25, schema=_DELTA, doc="relative uncertainties Δ1, Δ2 (2.31)",
                            check=_check_numbers)
    w_max: float | None = setting(None, schema=_nonneg,
                                  doc="constant bound of the loop uncertainty (default: 2.31)",
                                  check=_check_number(_nonnegative))
    predictor: Mapping | None = setting(None, schema=_PREDICTOR,
                                        doc="the loops' predictors (always on, each with "
                                        "its element's delay)")
    pairing: object = setting("auto", schema={"oneOf": [{"const": "auto"}, {
        "type": "array", "items": {"type": "integer", "minimum": 1}}]},
        doc="input (1-based) of each output, or auto (RGA)")
    decoupler: str = setting("inverted", schema={"enum": ["inverted", "forward", "none"]},
                             doc="static decoupler form (2.39)")


def surface_polynomial(resolved: Mapping) -> tuple[list, bool] | None:
    """The sliding surface of resolved settings as a polynomial: ``(c_0, c_1, …, c_ρ)`` with
    integral action (``integral.c0`` > 0), ``(c_1, …)`` without, and whether c_0 is in it;
    None without a numeric ``sliding.c``.

    >>> surface_polynomial({"sliding": {"c": [0.5, 1.0]}, "integral": {"c0": 0.1}})
    ([0.1, 0.5, 1.0], True)
    >>> surface_polynomial({"sliding": None}) is None
    True
    """
    sliding = resolved.get("sliding")
    c = sliding.get("c") if isinstance(sliding, Mapping) else None
    if not isinstance(c, (list, tuple)) or not c or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in c):
        return None
    integral = resolved.get("integral")
    c0 = integral.get("c0") if isinstance(integral, Mapping) else None
    cs = [float(v) for v in c]
    if isinstance(c0, (int, float)) and not isinstance(c0, bool) and c0 > 0:
        return [float(c0)] + cs, True
    return cs, False
