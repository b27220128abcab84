"""Structural validation of a model file (docs/model-format.md §1-§4) with located errors.

In: a :class:`~smcgen.model.yamlsafe.Document`. Out: nothing, or the first
structural problem (in file order) as a :class:`~smcgen.errors.ModelError`:
unknown or missing keys, wrong types, bad names. The schema is checked by
``jsonschema``; this module only owns the schema and turns validator errors
into messages that say what to change. Meaning (declared names, expressions,
equilibrium) is checked later by the loader.
"""
from __future__ import annotations

import difflib
import math
import re
import sys

import jsonschema

from smcgen.errors import ModelError
from smcgen.model.yamlsafe import Document, format_path
from smcgen.schemes import REGISTRY
from smcgen.settings import controller_section

__all__ = ["MODEL_SCHEMA", "SCHEMES", "CONTROLLER", "validate_structure",
           "validate_scenario_controllers", "number_problem"]

#: Most disturbances of one scenario (the compiled runner's fixed tables, equal to
#: ``smcgen.codegen.plant.MAX_DISTURBANCES``; a test keeps the two equal).
MAX_DISTURBANCES = 16

# \Z, not $: jsonschema searches with Python's re, where $ also matches before a trailing
# newline ("ch3\n" would pass and reach the generated C as part of an identifier).
NAME = r"^[A-Za-z][A-Za-z0-9_]*\Z"
MODEL_NAME = r"^[a-z][a-z0-9_]*\Z"
#: One line of text without control characters: title and time_unit reach C comments.
ONE_LINE = r"^[^\x00-\x1f\x7f\x80-\x9f\u2028\u2029]*\Z"
_line = {"type": "string", "pattern": ONE_LINE, "maxLength": 200}

_num = {"type": "number"}
_pos = {"type": "number", "exclusiveMinimum": 0}
_nonneg = {"type": "number", "minimum": 0}
#: A number, or a constant expression of the parameters (e.g. ``4/7``, ``-um_op``).
_numexpr = {"type": ["number", "string"]}
_expr = {"type": ["number", "string"]}
_pair = {"type": "array", "items": _numexpr, "minItems": 2, "maxItems": 2}


def _map(values: dict, min_props: int = 0) -> dict:
    return {"type": "object", "propertyNames": {"pattern": NAME},
            "additionalProperties": values, "minProperties": min_props}


def _obj(props: dict, required: tuple = ()) -> dict:
    return {"type": "object", "properties": props, "required": list(required),
            "additionalProperties": False}


_fopdt = _obj({"K": _numexpr, "tau": _numexpr, "theta": _numexpr}, ("K", "tau", "theta"))
_sopdt = _obj({"K": _numexpr, "tau": _numexpr, "zeta": _numexpr, "theta": _numexpr},
              ("K", "tau", "zeta", "theta"))
_sopdt_zero = _obj({"b2": _numexpr, "b1": _numexpr, "a2": _numexpr, "a1": _numexpr,
                    "theta": _numexpr}, ("b2", "b1", "a2", "a1", "theta"))
_rational = _obj({"num": {"type": "array", "items": _numexpr, "minItems": 1},
                  "den": {"type": "array", "items": _numexpr, "minItems": 1},
                  "theta": _numexpr}, ("num", "den"))
TRANSFER_FUNCTION = {"type": "object", "oneOf": [_fopdt, _sopdt, _sopdt_zero, _rational]}

_COMMON = {"scheme": {"type": "string"}, "sample_time": _pos}
#: Settings each scheme uses (docs/model-format.md §3); anything else is an error. Each
#: scheme's part is its settings dataclass's schema (smcgen.settings), from the registry.
SCHEMES: dict[str, dict] = {s.value: REGISTRY[s].settings_schema() for s in REGISTRY}
CONTROLLER = {
    "type": "object", "required": ["scheme"],
    "properties": {"scheme": {"enum": sorted(SCHEMES)}},
    "allOf": [
        {"if": {"properties": {"scheme": {"const": name}}},
         "then": {"properties": {**_COMMON, **props}, "additionalProperties": False}}
        for name, props in SCHEMES.items()
    ],
}

_plant_value = {"oneOf": [_numexpr, _obj({"scale": _num}, ("scale",))]}
SCENARIO = _obj({
    "title": {"type": "string"},
    "figure": {"type": "string"},
    "horizon": _pos,
    "initial": _map(_numexpr),
    "setpoint": {"oneOf": [_num, _obj({"value": {"oneOf": [_num, {"type": "array",
                                                                    "items": _num}]},
                                        "at": _nonneg}, ("value",))]},
    "plant": {"type": "object", "propertyNames": {"pattern": NAME},
              "properties": {"delay": _nonneg, "transfer_function": TRANSFER_FUNCTION,
                             "transfer_matrix_scale": _obj({"K": _pos, "tau": _pos,
                                                            "theta": _pos})},
              "additionalProperties": _plant_value},
    # at most MAX_DISTURBANCES of smcgen.codegen.plant: the compiled runner's tables
    "disturbances": {"type": "array", "maxItems": MAX_DISTURBANCES, "items": {"oneOf": [
        _obj({"state": {"type": "string", "pattern": NAME}, "value": _num, "from": _nonneg},
             ("state", "value")),
        _obj({"transfer_functions": {"type": "array", "items": TRANSFER_FUNCTION},
              "value": _num, "from": _nonneg}, ("transfer_functions",)),
    ]}},
    # noise_std: one number for every measured state, or {STATE: number} per state
    "measurement": _obj({"offset": _num, "from": _nonneg,
                         "noise_std": {"oneOf": [_nonneg, _map(_nonneg)]},
                         "seed": {"type": "integer", "minimum": 0}}),
    "hold_operating_point": {"type": "boolean"},
    "controller": {"type": "object"},
    "compare": {"type": "array", "items": {"type": "string", "pattern": NAME}},
    "open_loop": {"type": "boolean"},
    "seom_lambdas": {"type": "array", "items": _nonneg},
}, ("horizon",))

MODEL_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "required": ["smcgen", "name"],
    "properties": {
        "smcgen": {"const": 1},
        "name": {"type": "string", "pattern": MODEL_NAME, "maxLength": 48},
        "title": _line,
        "description": {"type": "string"},
        "time_unit": _line | {"maxLength": 40},
        "parameters": _map(_numexpr),
        "uncertain": _map(_obj({"nominal": _numexpr, "range": _pair}, ("nominal", "range"))),
        "states": _map(_numexpr, 1),
        "input": _map(_numexpr, 1) | {"maxProperties": 1},
        "output": _expr,
        "let": _map(_expr),
        "dynamics": _map(_expr, 1),
        "uncertainty": _map(_expr),
        "delay": _numexpr,
        "input_limits": _pair,
        "measured": {"type": "array", "items": {"type": "string", "pattern": NAME},
                     "minItems": 1},
        "normal_form": _obj({"eta": {"type": "array", "items": _expr, "minItems": 1}},
                            ("eta",)),
        "region": _map(_pair),
        # the sensors' noise the controller is designed for: one number for every measured
        # value, or {STATE: std} (docs/model-format.md, sensor_noise; docs/tuning.md)
        "sensor_noise": {"oneOf": [_nonneg, _map(_nonneg)]},
        # the setpoints a user may ask for (absolute output units): the analysis checks the
        # equilibria and zero dynamics over it, the C accepts setpoints inside it
        "setpoint_range": _pair,
        # engineering units of states and input, for the FMU's modelDescription.xml and
        # reports (docs/model-format.md §1, units); free one-line text
        "units": _map(_line | {"maxLength": 32, "minLength": 1}),
        "equilibrium_tolerance": _pos,
        "transfer_function": TRANSFER_FUNCTION,
        "transfer_matrix": {"type": "array", "minItems": 1,
                            "items": {"type": "array", "minItems": 1,
                                      "items": TRANSFER_FUNCTION}},
        "identify": {"enum": ["fopdt", "sopdt", "sopdt_zero"]},
        "design_model": _obj({"transfer_function": TRANSFER_FUNCTION}, ("transfer_function",)),
        "controller": CONTROLLER,
        "baselines": _obj({
            "pi_sequential": _obj({"kc": {"type": "array", "items": _num, "minItems": 1},
                                   "ki": {"type": "array", "items": _num, "minItems": 1}},
                                  ("kc", "ki")),
            "camacho_rojas_2000": _obj({"lambda1": {"type": "array", "items": _pos},
                                        "lambda0": {"type": "array", "items": _nonneg}}),
            "pidsmc": _obj({"Kp": _nonneg, "Ki": _nonneg, "Kd": _nonneg, "lambda": _pos,
                            "gamma": {"oneOf": [_nonneg, {"type": "array", "items": _nonneg,
                                                          "minItems": 1}]}})}),
        "scenarios": _map(SCENARIO),
    },
    "additionalProperties": False,
}

_TYPE_WORDS = {"number": "a number", "string": "text", "object": "a mapping (key: value)",
               "array": "a list [..]", "integer": "a whole number", "boolean": "true or false",
               "null": "null"}


def _describe(value) -> str:
    if isinstance(value, bool):
        return f"{str(value).lower()}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    text = repr(value)
    return text if len(text) < 40 else text[:37] + "..."


def _message(err: jsonschema.ValidationError) -> tuple[str, tuple, bool]:
    """(message, path, point at key?) for one validator error."""
    path = tuple(err.absolute_path)
    v = err.validator
    inst = err.instance
    if v == "additionalProperties" and isinstance(inst, dict):
        allowed = sorted(err.schema.get("properties", {}))
        pats = err.schema.get("patternProperties", {})
        extra = [k for k in inst if k not in allowed and not pats]
        key = extra[0] if extra else "?"
        hint = f"allowed keys: {', '.join(allowed)}" if allowed else "remove it"
        close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.75)
        guess = f" (did you mean '{close[0]}'?)" if close else ""
        return f"unknown key '{key}'{guess}; {hint}", path + (key,), True
    if v == "required":
        missing = [k for k in err.validator_value if k not in inst]
        return f"missing required key '{missing[0]}'; add it", path, False
    if v == "propertyNames":
        bad = next((k for k in inst if not isinstance(k, str)), None)
        return ("names must start with a letter and use only letters, digits and '_'"
                + (f" (found {bad!r})" if bad else ""), path, True)
    if v == "pattern" and err.validator_value == ONE_LINE:
        bad = next((c for c in inst if re.fullmatch(ONE_LINE, c) is None), "?")
        return (f"must be one line of text without control characters (found U+{ord(bad):04X});"
                " write it on one line", path, False)
    if v == "pattern" and path and isinstance(inst, str):
        return (f"{inst!r} is not a valid name; use a letter followed by letters, digits "
                "or '_'" + (" (lower case only)" if err.validator_value == MODEL_NAME else ""),
                path, False)
    if v == "pattern":
        # propertyNames failure reported on the key itself
        return (f"key {inst!r} is not a valid name; use a letter followed by letters, digits "
                "or '_'", path + (inst,), True)
    if v == "type":
        want = err.validator_value
        want = [want] if isinstance(want, str) else want
        words = " or ".join(_TYPE_WORDS.get(w, w) for w in want)
        return f"expected {words}, found {_describe(inst)}", path, False
    if v == "enum":
        opts = ", ".join(str(o) for o in err.validator_value)
        return f"{_describe(inst)} is not one of: {opts}", path, False
    if v == "const":
        return f"expected {err.validator_value!r}, found {_describe(inst)}", path, False
    if v in ("minItems", "maxItems"):
        n = err.validator_value
        word = "at least" if v == "minItems" else "at most"
        return f"needs {word} {n} item(s), found {len(inst)}", path, False
    if v in ("minProperties", "maxProperties"):
        n = err.validator_value
        word = "at least" if v == "minProperties" else "at most"
        return f"needs {word} {n} entr{'y' if n == 1 else 'ies'}, found {len(inst)}", path, False
    if v in ("minimum", "exclusiveMinimum"):
        op = ">=" if v == "minimum" else ">"
        return f"must be {op} {err.validator_value}, found {_describe(inst)}", path, False
    if v in ("maximum", "exclusiveMaximum"):
        op = "<=" if v == "maximum" else "<"
        why = (" (a pole or zero in the open left half-plane)"
               if v == "exclusiveMaximum" and err.validator_value == 0 else "")
        return (f"must be {op} {err.validator_value}{why}, found {_describe(inst)}", path,
                False)
    if v == "maxLength":
        return f"is longer than {err.validator_value} characters", path, False
    if v == "oneOf":
        return (f"{_describe(inst)} matches none of the accepted forms; see "
                "docs/model-format.md for this key", path, False)
    return f"invalid value: {err.message}", path, False


def _best(errors: list) -> jsonschema.ValidationError:
    # Descend into oneOf alternatives when exactly one alternative has the right type,
    # so "unknown key 'tua'" is reported instead of "matches none of the forms".
    err = min(errors, key=lambda e: (-len(e.absolute_path), str(e.validator)))
    while err.validator == "oneOf" and err.context:
        typed = [e for e in err.context if e.validator not in ("type", "const", "enum")]
        if not typed:
            break
        err = min(typed, key=lambda e: (-len(e.absolute_path), len(e.schema_path)))
    return err


_MIN_NORMAL = sys.float_info.min
_NONZERO_MANTISSA = re.compile(r"^[-+]?[0-9.]*[1-9]")


def number_problem(value, raw: str | None = None) -> str | None:
    """What is wrong with a number of a model file, or None if it is usable.

    NaN and infinities are refused (a NaN tolerance turns a check off, an infinite
    gain reaches the C code), as are literals beyond the double range, subnormal
    numbers (below 2.2e-308 they have lost precision: no physical setting is that
    small in any unit) and literals that underflow to zero (docs/decisions.md).

    Examples
    --------
    >>> number_problem(float("nan"), ".nan")
    '.nan is not a finite number; write a number'
    >>> number_problem(5e-320) is not None, number_problem(1e-300)
    (True, None)
    """
    text = raw if raw is not None else repr(value)
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        if abs(value) > sys.float_info.max:
            return (f"{text[:20]}... is beyond the double range (about ±1.8e308); write a "
                    "smaller number")
        return None
    if not isinstance(value, float):
        return None
    if math.isnan(value) or (math.isinf(value) and text.lstrip("+-").lower() == ".inf"):
        return f"{text} is not a finite number; write a number"
    if math.isinf(value):
        return f"{text} is beyond the double range (about ±1.8e308); write a smaller number"
    if value == 0.0 and raw is not None and _NONZERO_MANTISSA.match(raw.split("e")[0]
                                                                    .split("E")[0]):
        return (f"{text} underflows to 0 in double precision; write 0 or a number of at "
                "least 2.2e-308 in magnitude")
    if 0.0 < abs(value) < _MIN_NORMAL:
        return (f"{text} is a subnormal number (below 2.2e-308 in magnitude); write 0 or a "
                "larger number")
    return None


def _number_errors(doc: Document) -> list:
    """(loc, message, path) of every unusable number of the document, in file order."""
    out = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, path + (k,))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, path + (i,))
        else:
            problem = number_problem(node, doc.raw(path))
            if problem:
                out.append((doc.loc(path), problem, path))

    walk(doc.data, ())
    return out


def _located(doc: Document, errors, prefix: tuple = (), own: tuple | None = None) -> list:
    """Candidates (line, prio, col, message, path, loc) for validator errors.

    ``prefix`` places the validated instance in the document; an error whose path is not
    written under ``own`` (a merged value the document does not hold there) is located at
    its nearest ancestor that is.
    """
    out = []
    for err in errors:
        best = _best([err])
        msg, path, at_key = _message(best)
        full = prefix + tuple(path)
        loc = doc.key_loc(full) if at_key else doc.loc(full)
        if own is not None and full not in doc._info:
            msg += ("; the value comes from the model's controller section, merged with "
                    "this scenario's overrides")
        # file order; on the same line an unknown key is the likelier cause than a missing one
        prio = 0 if best.validator == "additionalProperties" else 1
        out.append((loc.line, prio, loc.col, msg, full, loc, best.validator,
                    prefix + tuple(best.absolute_path)))
    # a mapping with an unknown key and a missing one: the unknown key is the likelier cause
    # (a misspelt required key, `horizn`), whatever the lines
    unknown = {c[7] for c in out if c[6] == "additionalProperties"}
    return [c[:6] for c in out if not (c[6] == "required" and c[7] in unknown)]


def validate_structure(doc: Document) -> None:
    """Raise :class:`ModelError` for the first structural problem of ``doc``.

    Examples
    --------
    >>> from smcgen.model.yamlsafe import read_yaml
    >>> doc = read_yaml(b"smcgen: 1\\nname: m\\nstates: {x: 0}\\ntypo: 1\\n", "m.yaml")
    >>> try:
    ...     validate_structure(doc)
    ... except ModelError as e:
    ...     print(e)
    m.yaml:4:1: typo: unknown key 'typo'; allowed keys: baselines, controller, ...
    """
    validator = jsonschema.Draft202012Validator(MODEL_SCHEMA)
    candidates = _located(doc, validator.iter_errors(doc.data))
    candidates += [(loc.line, 1, loc.col, msg, path, loc) for loc, msg, path in
                   _number_errors(doc)]
    if not candidates:
        return
    _, _, _, msg, path, loc = min(candidates, key=lambda c: c[:3])
    raise ModelError(msg, loc, format_path(path))


def validate_scenario_controllers(doc: Document) -> None:
    """Validate each scenario's ``controller:`` overrides as the controller section itself.

    The model's section merged with the overrides (as synthesis merges them,
    docs/model-format.md §4) must satisfy :data:`CONTROLLER` for its scheme; a ``null``
    override is checked in
    place, so it is allowed only where the schema allows null (``predictor: null``,
    ``observer: null``) and an unknown key is an error even when null. Errors point at the
    override. Call after :func:`validate_structure`.

    Examples
    --------
    >>> from smcgen.model.yamlsafe import read_yaml
    >>> doc = read_yaml(b"controller: {scheme: fopdt_smc, beta: 0.4}\\n"
    ...                 b"scenarios:\\n  s: {horizon: 1, controller: {beta: -1}}\\n", "m.yaml")
    >>> try:
    ...     validate_scenario_controllers(doc)
    ... except ModelError as e:
    ...     print(e)
    m.yaml:3:38: scenarios.s.controller.beta: must be > 0, found -1
    """
    validator = jsonschema.Draft202012Validator(CONTROLLER)
    base = doc.data.get("controller")
    candidates = []
    for name, sc in (doc.data.get("scenarios") or {}).items():
        if not isinstance(sc, dict) or not isinstance(sc.get("controller"), dict):
            continue
        prefix = ("scenarios", name, "controller")
        if base is None:
            loc = doc.key_loc(prefix)
            candidates.append((loc.line, 1, loc.col, "the model has no controller section "
                               "to override; add 'controller:' at the top level or remove "
                               "this override", prefix, loc))
            continue
        merged = controller_section(base, sc["controller"], keep_null=True)
        candidates += _located(doc, validator.iter_errors(merged), prefix, own=prefix)
    if candidates:
        _, _, _, msg, path, loc = min(candidates, key=lambda c: c[:3])
        raise ModelError(msg, loc, format_path(path))
