"""Code generation stage: :class:`~smcgen.ir.ControllerLaw` -> :class:`~smcgen.ir.GeneratedCode`.

CasADi generates C for the numeric functions of the law (``NAME_law``,
``NAME_pred``: an RK4 step unrolled in SX, with common-subexpression
elimination; :mod:`smcgen.codegen.casadi_bridge`); a hand-written template
(package data) holds the persistent state and the step of the scheme, and
exposes the embedding contract (docs/c-contract.md). :func:`generate` fills what every
template shares; the scheme's emitter (:mod:`smcgen.codegen.emitters`, named by
the registry :mod:`smcgen.schemes`) adds its own parts. Output is produced in
memory and is deterministic: no timestamps, no paths, floats printed with
``repr`` (exact round trip).
"""
from __future__ import annotations

import hashlib
import json
import tempfile
from collections.abc import Mapping
from pathlib import Path

import casadi as ca
import sympy as sp

from smcgen.codegen.casadi_bridge import casadi_function
from smcgen.codegen.cstrings import comment, identifier, string_literal
from smcgen.codegen.ctext import (
    c_float,
    c_list,
    casadi_static,
    constant_defines,
    doc_lines,
    resolve_flags,
    template,
)
from smcgen.errors import CodegenError, SmcgenError
from smcgen.ir import ControllerLaw, GeneratedCode, thaw
from smcgen.schemes import Status, get_scheme
from smcgen.version import __version__

__all__ = ["generate", "law_hash", "casadi_static", "resolve_flags"]

#: The versions of the two generators whose output is emitted (pinned in pyproject.toml).
CASADI_VERSION: str = ca.__version__  # type: ignore[attr-defined]
SYMPY_VERSION: str = sp.__version__

#: The integer constants whose ``#if`` branches are resolved at emission (ctext.resolve_flags).
EMISSION_FLAGS = ("USE_OBS", "USE_PRED", "REANCHOR", "USE_INT", "USE_OUT", "ANTI_WINDUP",
                  "USE_FILT")


def _canonical(obj):
    """JSON-ready canonical form of a law's content: SymPy objects by ``srepr``, floats
    by ``repr`` (exact), mappings with sorted keys, dataclasses by their fields (and
    their ``kind`` tag, so a typed hand-off function hashes as the tagged mapping it
    replaced: the law hash of an unchanged law stays the same)."""
    if isinstance(obj, sp.Basic):
        return "sympy:" + sp.srepr(obj)
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, float):
        return "float:" + repr(obj)
    if obj is None or isinstance(obj, (str, int, bool)):
        return obj
    if hasattr(obj, "__dataclass_fields__"):
        out = {f: _canonical(getattr(obj, f)) for f in obj.__dataclass_fields__
               if f != "kind"}
        kind = getattr(type(obj), "kind", None)
        if isinstance(kind, str):
            out["kind"] = kind
        return out
    return "repr:" + repr(obj)


def law_hash(law: ControllerLaw) -> str:
    """Provenance by content: sha256 of the synthesized law (every field but the build's
    cache key) and the CasADi/SymPy versions that turn it into C, 32 hex digits.

    Unlike a fingerprint of smcgen's sources, it changes only when what is emitted can
    change, so ``generated/`` is rewritten only for a real change of the code."""
    fields = {f: getattr(law, f) for f in law.__dataclass_fields__ if f != "model_hash"}
    doc = {"law": _canonical(fields), "casadi": CASADI_VERSION, "sympy": SYMPY_VERSION}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:32]


def _casadi(law: ControllerLaw, name: str) -> tuple:
    """(CasADi functions of the law, their C with every helper static, or None)."""
    funcs = [casadi_function(spec, f"{law.name}_{key}") for key, spec in law.functions.items()]
    if not funcs:
        return funcs, None
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_casadi.c", {"with_header": False, "verbose": False})
        for fn in funcs:
            cg.add(fn)
        cg.generate(str(Path(tmp)) + "/")
        return funcs, casadi_static((Path(tmp) / f"{name}_casadi.c").read_bytes())


def _base(law: ControllerLaw, name: str, lhash: str, note: str) -> dict:
    """The substitutions every template shares (header, sizes, tables, provenance)."""
    ic = law.int_constants
    lo, hi = law.constants["ULO"], law.constants["UHI"]
    uop = law.constants.get("UOP", 0.0)
    state_doc = [f"{f.name}[{f.length}]: {f.doc.replace('NAME', name)}" for f in law.state_fields]
    state_doc.append("head, status: ring-buffer index, status bits of the last step")
    return {
        "NAME": name, "SCHEME": law.scheme, "VERSION": __version__, "HASH": lhash,
        "CASADI_VERSION": CASADI_VERSION, "SYMPY_VERSION": SYMPY_VERSION,
        "TITLE": comment(law.settings.get("title", name), "title"),
        "TIME_UNIT": comment(law.settings.get("time_unit", "time units"), "time_unit"),
        "INPUT": law.input, "U_ABS_LO": c_float(uop + lo), "U_ABS_HI": c_float(uop + hi),
        "U_DOC": (" * u[] -- the manipulated input in absolute units:\n"
                  f" *   u[0] = {law.input}, limited to [{c_float(uop + lo)}, "
                  f"{c_float(uop + hi)}]"),
        "Y_DOC": doc_lines(f"y[{j}] = {m} (operating value {law.operating_point[m]!r})"
                           for j, m in enumerate(law.measured)),
        "STATE_DOC": doc_lines(state_doc),
        "STATUS_DOC": Status.c_doc(name),
        "STATUS_DEFINES": Status.c_defines(name),
        "GUARD": f"SMCGEN_{name.upper()}_H",
        "FIELDS": "\n".join(f"    double {identifier(f.name)}[{int(f.length)}];  "
                            f"/* {comment(f.doc.replace('NAME', name))} */"
                            for f in law.state_fields),
        "NX": ic["NX"], "NY": ic["NY"], "NU": ic["NU"], "NBUF": ic["NBUF"],
        "TS": c_float(law.constants["TS"]),
        "CONSTANTS": constant_defines(law.constants, ic),
        "XOP": c_list(law.arrays["XOP"]), "YLO": c_list(law.arrays["YLO"]),
        "YHI": c_list(law.arrays["YHI"]), "XO0": c_list(law.arrays["XO0"]),
        "MEAS_IDX": c_list(law.arrays["MEAS_IDX"], integer=True),
        "VERSION_STRING": string_literal(f"smcgen {__version__} {name} {lhash}"),
        "SCHEME_NOTE": note, "EXTRA_API": "",
    }


def generate(law: ControllerLaw) -> GeneratedCode:
    """Emit ``NAME.h``, ``NAME.c``, ``NAME_casadi.inc`` and the manifest for ``law``.

    ``NAME_casadi.inc`` (CasADi's functions, all ``static``) is included by ``NAME.c``
    and is not a translation unit of its own, so ``cc -c *.c`` builds the controller.
    """
    name = identifier(law.name, model=True)
    for n in (*law.states, law.input, *law.measured):
        identifier(n, "state or input name")
    try:
        scheme = get_scheme(law.scheme)
    except SmcgenError:
        raise CodegenError(f"no C template for scheme {law.scheme}") from None
    funcs, casadi_c = _casadi(law, name)
    lhash = law_hash(law)
    subst = _base(law, name, lhash, scheme.note)
    try:
        subst.update(scheme.emitter_function()(law, subst, funcs))
        header = template("controller.h.tmpl").substitute(subst)
        source = template(scheme.template).substitute(subst)
    except KeyError as exc:  # pragma: no cover - template and emitter out of step
        raise CodegenError(f"template placeholder {exc} has no value") from None
    ic = dict(law.int_constants)
    source = resolve_flags(source, {k: ic[k] for k in EMISSION_FLAGS if k in ic})
    files = {f"{name}.h": header.encode(), f"{name}.c": source.encode()}
    if casadi_c is not None:
        files[f"{name}_casadi.inc"] = casadi_c
    content_hash = content_digest(files)
    manifest = _manifest(law, name, lhash, content_hash, sorted(files))
    files[f"{name}.manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True)
                                      + "\n").encode()
    return GeneratedCode(name, files, manifest, content_hash, law.model_hash)


def content_digest(files: Mapping) -> str:
    """sha256 of the emitted files (name and bytes, in name order)."""
    digest = hashlib.sha256()
    for fname in sorted(files):
        digest.update(fname.encode() + b"\0" + files[fname] + b"\0")
    return digest.hexdigest()


def _manifest(law: ControllerLaw, name: str, lhash: str, content_hash: str,
              file_names: list) -> dict:
    ic = dict(law.int_constants)
    return {
        "smcgen": __version__, "name": name, "scheme": law.scheme,
        "law_hash": lhash, "content_hash": content_hash,
        "versions": {"casadi": CASADI_VERSION, "sympy": SYMPY_VERSION},
        "version_string": f"smcgen {__version__} {name} {lhash}",
        "sizes": {"NX": ic["NX"], "NY": ic["NY"], "NU": ic["NU"], "NBUF": ic["NBUF"]},
        "state_fields": [{"name": f.name, "length": f.length, "doc": f.doc}
                         for f in law.state_fields],
        "measured": list(law.measured), "states": list(law.states), "input": law.input,
        "operating_point": dict(law.operating_point),
        "settings": thaw(law.settings),
        "constants": dict(law.constants), "int_constants": ic,
        "files": file_names,
    }
