"""FMI 2.0 co-simulation interface of a generated controller: wrapper C and model description.

In: the :class:`~smcgen.ir.GeneratedCode` of a controller and an :class:`FmuInterface` (what
the model says about units, the output and its setpoints). Out: the files an FMU adds to the
controller's sources, in memory and deterministic — ``fmi2_NAME.c`` (the fmi2* functions
around ``NAME_init``/``NAME_step``/``NAME_set_setpoint``, template ``fmi2_cs.c.tmpl``) and
``modelDescription.xml`` (FMI 2.0 standard, Modelica Association, 2014; §2.2 the model
description, §4 co-simulation). :mod:`smcgen.runtime.fmu` compiles and zips them.

The interface (docs/fmu.md):

- inputs (Real, value references 0..NY−1): the measured values of ``y[]``, absolute units,
  start = their operating values;
- outputs: the commands ``u[]`` (Real, discrete, absolute units, start = the operating input)
  and ``status`` (Integer, the status bits of the last step, docs/c-contract.md);
- parameters (Real, tunable): the setpoint of the output in absolute units (``setpoint``),
  or one per loop in deviation units for ``decentralized_smc`` (``setpoint_1``, …);
- one ``fmi2DoStep`` is one sample; the communication step is the sample time, in seconds
  when the model's ``time_unit`` is a unit of time smcgen knows (s, min, h, d), else in the
  model's own time unit.

Every user text reaches the XML through ElementTree (escaped) and the C through
:mod:`smcgen.codegen.cstrings`.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field

from smcgen.codegen.cstrings import comment, identifier
from smcgen.codegen.ctext import c_float, c_list, template
from smcgen.errors import CodegenError
from smcgen.ir import GeneratedCode
from smcgen.schemes import Status

__all__ = ["FmuInterface", "emit_fmu_files", "seconds_per_time_unit", "fmu_guid",
           "variable_names", "duplicate_name"]

#: time_unit spellings with their length in seconds (FMI time is conventionally seconds)
_SECONDS = {"ms": 1e-3, "msec": 1e-3, "millisecond": 1e-3, "milliseconds": 1e-3,
            "s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0,
            "min": 60.0, "mins": 60.0, "minute": 60.0, "minutes": 60.0,
            "h": 3600.0, "hr": 3600.0, "hrs": 3600.0, "hour": 3600.0, "hours": 3600.0,
            "d": 86400.0, "day": 86400.0, "days": 86400.0}


@dataclass(frozen=True)
class FmuInterface:
    """What the FMU needs from the model beyond the generated code."""

    units: Mapping = field(default_factory=dict)   # state/input name (or y/u) -> unit text
    output: str = "y"                              # the controlled output's label
    output_op: float = 0.0                         # its operating value, absolute units
    output_unit: str | None = None
    description: str = ""


def seconds_per_time_unit(time_unit: str) -> float | None:
    """Seconds in one ``time_unit``, or None when it is not a unit of time smcgen knows.

    Examples
    --------
    >>> seconds_per_time_unit("min"), seconds_per_time_unit("h"), seconds_per_time_unit("batch")
    (60.0, 3600.0, None)
    """
    return _SECONDS.get(time_unit.strip().lower())


def fmu_guid(law_hash: str) -> str:
    """The FMU's GUID: its law hash (32 hex digits) in GUID form.

    Examples
    --------
    >>> fmu_guid("dccb156e9d7111f0d2a690bbe26ae00f")
    '{dccb156e-9d71-11f0-d2a6-90bbe26ae00f}'
    """
    h = law_hash.lower()
    if len(h) != 32 or any(c not in "0123456789abcdef" for c in h):
        raise CodegenError(f"law hash {law_hash!r} is not 32 hex digits")
    return "{" + "-".join((h[:8], h[8:12], h[12:16], h[16:20], h[20:])) + "}"


def _variables(gen: GeneratedCode, iface: FmuInterface) -> tuple[list, dict]:
    """[(name, vr, kind, attributes, real attributes)] of every variable, and facts."""
    man = gen.manifest
    sizes = man["sizes"]
    ny, nu = int(sizes["NY"]), int(sizes["NU"])
    const = man.get("constants", {})
    op = man.get("operating_point", {})
    multi = man["scheme"] == "decentralized_smc"
    units = dict(iface.units)
    tf = "u" in units or "y" in units or not man.get("states")
    out = []
    measured = list(man["measured"])
    for i, m in enumerate(measured):
        unit = units.get(m) or (units.get("y") if tf else None)
        out.append((m, i, "input", {"causality": "input", "variability": "continuous",
                                    "description": f"measured {m}{_in(unit)}, "
                                    + ("deviation units" if tf else "absolute")},
                    {"start": float(op.get(m, 0.0)), "unit": unit}))
    u_name = man["input"]
    u_op = float(const.get("UOP", op.get(u_name, 0.0)))
    lo, hi = const.get("ULO"), const.get("UHI")
    for j in range(nu):
        name = u_name if nu == 1 else f"{u_name}{j + 1}"
        unit_u = units.get(u_name) or units.get("u")
        attrs: dict = {"start": u_op if nu == 1 else 0.0, "unit": unit_u}
        if nu == 1 and lo is not None and hi is not None and max(abs(lo), abs(hi)) < 1e12:
            attrs["min"], attrs["max"] = u_op + float(lo), u_op + float(hi)
        out.append((name, ny + j, "output",
                    {"causality": "output", "variability": "discrete", "initial": "exact",
                     "description": f"command {name}{_in(unit_u)}, "
                                    + ("deviation units" if tf else "absolute") + ", held "
                                    "between steps"},
                    attrs))
    setpoints: list[tuple[str, float, tuple[float, float] | None]]
    if multi:
        setpoints = [(f"setpoint_{i + 1}", 0.0, None) for i in range(ny)]
        sp_doc = "setpoint of loop {i}, deviation units"
    else:
        bounds = None
        if "RLO" in const and "RHI" in const:
            bounds = (iface.output_op + float(const["RLO"]), iface.output_op + float(const["RHI"]))
        setpoints = [("setpoint", iface.output_op, bounds)]
        sp_doc = (f"setpoint of the output {iface.output}{_in(iface.output_unit)}, "
                  + ("deviation units" if tf else "absolute"))
    for i, (name, start, bounds) in enumerate(setpoints):
        attrs = {"start": start, "unit": iface.output_unit if not multi else None}
        if bounds is not None:
            attrs["min"], attrs["max"] = bounds
        out.append((name, ny + nu + i, "parameter",
                    {"causality": "parameter", "variability": "tunable",
                     "description": sp_doc.format(i=i + 1)}, attrs))
    facts = {"ny": ny, "nu": nu, "nr": len(setpoints), "multi": multi, "u_op": u_op,
             "y_start": [float(op.get(m, 0.0)) for m in measured],
             "r_start": [s for _, s, _ in setpoints]}
    return out, facts


def variable_names(gen: GeneratedCode, iface: FmuInterface) -> list:
    """The FMU's variable names in model-description order (``status`` last)."""
    return [v[0] for v in _variables(gen, iface)[0]] + ["status"]


def duplicate_name(names: list) -> str | None:
    """The first name that occurs twice, or None."""
    seen: set = set()
    for n in names:
        if n in seen:
            return n
        seen.add(n)
    return None


def _check_unique(names: list) -> None:
    """FMI variable names are unique (FMI 2.0 §2.2.7): a model state or input called like
    one of the FMU's own variables (``status``, ``setpoint``, ...) is refused by name."""
    n = duplicate_name(names)
    if n is not None:
        raise CodegenError(f"the FMU would have two variables named '{n}'; rename the state "
                           "or input")


def _in(unit: str | None) -> str:
    return f" in {unit}" if unit else ""


def _status_doc() -> str:
    bits = ", ".join(f"{int(s)} {str(s.name).lower()}" for s in Status)
    return f"status bits of the last step ({bits}; docs/c-contract.md)"


def _xml(gen: GeneratedCode, iface: FmuInterface, variables: list, step: float,
         seconds: float | None) -> bytes:
    man = gen.manifest
    name = gen.name
    settings = man.get("settings", {})
    title = str(settings.get("title", name))
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": title, "guid": fmu_guid(man["law_hash"]),
        "description": (iface.description or f"{man['scheme']} controller of {name}")
        + ("" if seconds is not None else
           f" (FMI time in the model's time unit: {settings.get('time_unit', '')})"),
        "generationTool": f"smcgen {man['smcgen']}", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": name, "canHandleVariableCommunicationStepSize": "false",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    files = ET.SubElement(cs, "SourceFiles")
    for f in (f"{name}.c", f"fmi2_{name}.c"):
        ET.SubElement(files, "File", {"name": f})
    units = sorted({a["unit"] for *_, a in variables if a.get("unit")})
    if units:
        defs = ET.SubElement(root, "UnitDefinitions")
        for u in units:
            ET.SubElement(defs, "Unit", {"name": u})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": repr(step)})
    mv = ET.SubElement(root, "ModelVariables")
    outputs = []
    for vname, vr, _kind, attrs, real in variables:
        sv = ET.SubElement(mv, "ScalarVariable", {"name": vname, "valueReference": str(vr),
                                                   **attrs})
        ET.SubElement(sv, "Real", {k: (repr(float(v)) if k != "unit" else v)
                                   for k, v in real.items() if v is not None})
        if attrs["causality"] == "output":
            outputs.append(len(mv))
    sv = ET.SubElement(mv, "ScalarVariable", {
        "name": "status", "valueReference": "0", "causality": "output",
        "variability": "discrete", "initial": "exact", "description": _status_doc()})
    ET.SubElement(sv, "Integer", {"start": "0"})
    outputs.append(len(mv))
    ms = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(ms, "Outputs")
    for index in outputs:        # sampled: an output moves only in fmi2DoStep, no feedthrough
        ET.SubElement(outs, "Unknown", {"index": str(index), "dependencies": ""})
    # the comment holds no user text (a comment cannot be escaped, only refused); the time
    # unit is named in the description attribute, which ElementTree escapes
    time_doc = "seconds" if seconds is not None else "the model's time unit"
    root.insert(0, ET.Comment(f" smcgen {man['smcgen']} {name}, law hash {man['law_hash']};"
                              f" FMI time in {time_doc} "))
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "utf-8") + b"\n"


def _apply_setpoints(name: str, facts: dict) -> str:
    if facts["multi"]:
        return (f"    for (k = 0; k < NR; ++k) {{\n"
                f"        rc = {name}_set_setpoint(&c->s, k, c->r[k]);\n"
                f"        if (rc != 0) return fail(c, \"setpoint refused by the controller\");\n"
                f"    }}")
    return (f"    rc = {name}_set_setpoint(&c->s, c->r[0]);\n"
            f"    if (rc != 0) return fail(c, \"setpoint outside the interval the controller "
            f"accepts (see the variable's min and max)\");")


def emit_fmu_files(gen: GeneratedCode, iface: FmuInterface) -> dict:
    """``{"fmi2_NAME.c": bytes, "modelDescription.xml": bytes}`` (see the module)."""
    man = gen.manifest
    name = identifier(gen.name, "model name", model=True)
    settings = man.get("settings", {})
    ts = float(settings.get("sample_time", man.get("constants", {}).get("TS", math.nan)))
    if not (math.isfinite(ts) and ts > 0):
        raise CodegenError(f"{name}: the manifest has no sample time")
    seconds = seconds_per_time_unit(str(settings.get("time_unit", "")))
    step = ts * (seconds or 1.0)
    variables, facts = _variables(gen, iface)
    _check_unique([v[0] for v in variables] + ["status"])
    src = template("fmi2_cs.c.tmpl").substitute(
        name=name, version=comment(man["smcgen"]), law_hash=comment(man["law_hash"]),
        title=comment(settings.get("title", name), "title"),
        step_doc=comment(f"{ts:g} {settings.get('time_unit', '')}"
                         + (f" = {step:g} s" if seconds is not None else "")
                         + " (FMI time in " + ("seconds)" if seconds is not None
                                               else "the model's time unit)")),
        guid=fmu_guid(man["law_hash"]), step_size=c_float(step), nr=facts["nr"],
        y_start=c_list(facts["y_start"]),
        u_start=c_list([facts["u_op"]] if facts["nu"] == 1 else [0.0] * facts["nu"]),
        r_start=c_list(facts["r_start"]), apply_setpoints=_apply_setpoints(name, facts))
    return {f"fmi2_{name}.c": src.encode("ascii"),
            "modelDescription.xml": _xml(gen, iface, variables, step, seconds)}
