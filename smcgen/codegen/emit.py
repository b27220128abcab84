"""Code generation stage: :class:`~smcgen.ir.ControllerLaw` -> :class:`~smcgen.ir.GeneratedCode`.

CasADi generates C for the numeric functions of the law (``NAME_law``,
``NAME_pred``: an RK4 step unrolled in SX, with common-subexpression
elimination); a hand-written template (package data) holds the persistent
state and the step of the scheme, and exposes the embedding contract of the
SPEC. Output is produced in memory and is deterministic: no timestamps, no
paths, floats printed with ``repr`` (exact round trip).
"""
from __future__ import annotations

import hashlib
import json
import re
import tempfile
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from string import Template

import casadi as ca
import sympy as sp

from smcgen import __version__
from smcgen.codegen.casadi_bridge import to_casadi
from smcgen.codegen.cstrings import comment, identifier, string_literal
from smcgen.errors import CodegenError
from smcgen.ir import ControllerLaw, GeneratedCode, thaw

__all__ = ["generate", "TEMPLATES"]

TEMPLATES = {"adaptive_smc": "nonlinear_smc.c.tmpl", "seom_smc": "nonlinear_smc.c.tmpl",
             "sopdt_smc": "linear_smc.c.tmpl", "fopdt_smc": "linear_smc.c.tmpl",
             "decentralized_smc": "decentralized_smc.c.tmpl", "smc_nfc": "nfc_smc.c.tmpl"}
_NOTES = {"adaptive_smc": "", "seom_smc": " on the statically equivalent output, ch. 4",
          "sopdt_smc": "", "fopdt_smc": "", "decentralized_smc": "", "smc_nfc": ""}
#: Step templates that take the shared nonlinear parts (${COMMON}, ${ADVANCE}).
_NONLINEAR_TEMPLATES = ("nonlinear_smc.c.tmpl", "nfc_smc.c.tmpl")
#: Constant arrays of the smc_nfc networks (initial parameters), emitted as static tables.
_NFC_ARRAYS = ("W0", "AC0", "BW0", "W20", "TH20", "W30", "TH30")
_LINEAR = ("sopdt_smc", "fopdt_smc")

# The law of the linear schemes, in C (the template holds predictor, guards and buffer).
_LAW = {
    "sopdt_smc": ("2.2-2.19", """\
        /* output correction (2.4), sliding function (2.16), bound (2.19), law (2.15) */
        double xh1 = s->xs[0] + yd - s->xt[0], xh2 = s->xs[1];
        double dmax = D1 * A1 * fabs(xh1) + D2 * A2 * fabs(xh2) + D3 * B1 * UBAR;
        delta = C1 * (xh1 - s->r[0]) + C2 * xh2;
        sat = delta / BETA;
        if (sat > 1.0) sat = 1.0; else if (sat < -1.0) sat = -1.0;
        cmd = (A1 * xh1 + (A2 - C1 / C2) * xh2) / B1 - (ALPHA + C2 * dmax) * sat / (B1 * C2);""",
                  ""),
    "fopdt_smc": ("2.23-2.31", """\
        /* corrected prediction of the output, sliding function on the integral state,
         * bound (2.31), law (2.27) with the r/K feed-forward of the equivalent control */
        double xh2 = s->xs[0] + yd - s->xt[0];
        double wmax = D1 * AA * fabs(xh2) + D2 * BB * UBAR;
        delta = C1 * s->xint[0] + C2 * (xh2 - s->r[0]);
        sat = delta / BETA;
        if (sat > 1.0) sat = 1.0; else if (sat < -1.0) sat = -1.0;
        cmd = ((AA * C2 - C1) * xh2 + C1 * s->r[0] - (ALPHA + C2 * wmax) * sat) / (BB * C2);""",
                  """\
            s->xint[0] += TS * (s->xs[0] + yd - s->xt[0] - s->r[0]);"""),
}


def _template(name: str) -> Template:
    text = resources.files("smcgen.codegen").joinpath("templates", name).read_text("utf-8")
    return Template(text)


def _f(v: float) -> str:
    r = repr(float(v))
    return r if ("." in r or "e" in r or "n" in r) else r + ".0"


def _casadi_functions(law: ControllerLaw) -> list:
    funcs = []
    for fname, spec in law.functions.items():
        full = f"{law.name}_{fname}"
        if spec["kind"] == "expr":
            syms = [list(v) if isinstance(v, (list, tuple)) else [v] for v in spec["inputs"]]
            ins = [ca.SX.sym(f"in{i}", len(s)) for i, s in enumerate(syms)]
            table = {s: ins[i][j] for i, group in enumerate(syms) for j, s in enumerate(group)}
            cache: dict = {}
            outs = [to_casadi(e, table, cache) for e in spec["outputs"]]
            outs = ca.cse([ca.vertcat(*outs)])
            funcs.append(ca.Function(full, ins, outs))
        elif spec["kind"] == "rk4":
            # RK4 over one sample, u (and any extra input, e.g. the measurement) held
            xs = list(spec["x"])
            X = ca.SX.sym("x", len(xs))
            U = ca.SX.sym("u")
            extras = [ca.SX.sym(f"e{i}") for i in range(len(spec.get("extra", [])))]
            table = {s: X[j] for j, s in enumerate(xs)}
            table[spec["u"]] = U
            table.update({s: extras[i] for i, s in enumerate(spec.get("extra", []))})
            rhs = ca.vertcat(*[to_casadi(e, table, {}) for e in spec["rhs"]])
            fdyn = ca.Function("dyn", [X, U, *extras], [rhs])
            h = float(spec["h"])
            x = X
            for _ in range(int(spec["steps"])):
                k1 = fdyn(x, U, *extras)
                k2 = fdyn(x + 0.5 * h * k1, U, *extras)
                k3 = fdyn(x + 0.5 * h * k2, U, *extras)
                k4 = fdyn(x + h * k3, U, *extras)
                x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            funcs.append(ca.Function(full, [X, U, *extras], ca.cse([x])))
        else:  # pragma: no cover - synthesis only emits the kinds above
            raise CodegenError(f"unknown function kind {spec['kind']}")
    return funcs


def _doc_lines(items) -> str:
    return "\n".join(f" *   {comment(line, 'a documentation line')}" for line in items)


#: CasADi's auxiliary functions (casadi_sq, casadi_fmax, ...) are emitted without
#: ``static``; made static here, so that only NAME_* is exported and the file can be
#: compiled into NAME.c alone (it is included there, never compiled on its own).
_CASADI_HELPER = re.compile(r"^(casadi_real|casadi_int|void|int) (casadi_\w+\()", re.M)


def casadi_static(source: bytes) -> bytes:
    """CasADi's generated C with every file-scope helper definition made ``static``."""
    return _CASADI_HELPER.sub(r"static \1 \2", source.decode()).encode()


_DIRECTIVE = re.compile(r"^#\s*(if|ifdef|ifndef|else|elif|endif)\b\s*(!?)\s*(\w*)\s*$")


def resolve_flags(text: str, flags: dict) -> str:
    """Evaluate ``#if FLAG`` / ``#if !FLAG`` / ``#else`` / ``#endif`` on the emission-time
    flags (USE_OBS, USE_PRED): the disabled branch is dropped, so no dead code is
    emitted. Other preprocessor conditionals (``#if defined(__GNUC__)``) are kept."""
    out, stack = [], []          # stack entries: None (kept directive) or [active, taken]
    for line in text.splitlines(keepends=True):
        m = _DIRECTIVE.match(line.strip())
        if m and m.group(1) == "if" and m.group(3) in flags and "(" not in line:
            val = bool(flags[m.group(3)]) != (m.group(2) == "!")
            stack.append([val])
            continue
        if m and m.group(1) in ("if", "ifdef", "ifndef", "elif") or (
                line.lstrip().startswith("#if") and not m):
            stack.append(None)
        elif m and m.group(1) == "else" and stack and stack[-1] is not None:
            stack[-1][0] = not stack[-1][0]
            continue
        elif m and m.group(1) == "endif":
            top = stack.pop() if stack else None
            if top is not None:
                continue
        if all(e is None or e[0] for e in stack):
            out.append(line)
    if stack:  # pragma: no cover - a template bug
        raise CodegenError("unbalanced #if in a C template")
    return "".join(out)


def _canonical(obj):
    """JSON-ready canonical form of a law's content: SymPy objects by ``srepr``, floats
    by ``repr`` (exact), mappings with sorted keys."""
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
        return {f: _canonical(getattr(obj, f)) for f in obj.__dataclass_fields__}
    return "repr:" + repr(obj)


def law_hash(law: ControllerLaw) -> str:
    """Provenance by content: sha256 of the synthesized law (every field but the build's
    cache key) and the CasADi/SymPy versions that turn it into C, 32 hex digits.

    Unlike a fingerprint of smcgen's sources, it changes only when what is emitted can
    change, so ``generated/`` is rewritten only for a real change of the code."""
    fields = {f: getattr(law, f) for f in law.__dataclass_fields__ if f != "model_hash"}
    doc = {"law": _canonical(fields), "casadi": ca.__version__, "sympy": sp.__version__}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:32]


def generate(law: ControllerLaw) -> GeneratedCode:
    """Emit ``NAME.h``, ``NAME.c``, ``NAME_casadi.inc`` and the manifest for ``law``.

    ``NAME_casadi.inc`` (CasADi's functions, all ``static``) is included by ``NAME.c``
    and is not a translation unit of its own, so ``cc -c *.c`` builds the controller.
    """
    name = identifier(law.name, model=True)
    for n in (*law.states, law.input, *law.measured):
        identifier(n, "state or input name")
    if law.scheme not in TEMPLATES:
        raise CodegenError(f"no C template for scheme {law.scheme}")
    funcs = _casadi_functions(law)
    casadi_c = None
    if funcs:
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator(f"{name}_casadi.c", {"with_header": False, "verbose": False})
            for fn in funcs:
                cg.add(fn)
            cg.generate(str(Path(tmp)) + "/")
            casadi_c = casadi_static((Path(tmp) / f"{name}_casadi.c").read_bytes())
    sizes = {f"OBS_SZ_{k}": 1 for k in ("ARG", "RES", "IW", "W")}
    for fn in funcs:
        key = fn.name()[len(name) + 1:].upper()
        sizes.update({f"{key}_SZ_ARG": max(1, fn.sz_arg()), f"{key}_SZ_RES": max(1, fn.sz_res()),
                      f"{key}_SZ_IW": max(1, fn.sz_iw()), f"{key}_SZ_W": max(1, fn.sz_w())})
    ic = dict(law.int_constants)
    consts = [f"#define {k} {_f(v)}" for k, v in law.constants.items()]
    if law.scheme in _LINEAR:
        consts.append(f"#define YLO {_f(law.arrays['YLO'][0])}")
        consts.append(f"#define YHI {_f(law.arrays['YHI'][0])}")
    consts += [f"#define {k} {int(v)}" for k, v in ic.items()
               if k not in ("NX", "NY", "NU", "NBUF", "NLOOP")]
    lo, hi = law.constants["ULO"], law.constants["UHI"]
    uop = law.constants.get("UOP", 0.0)
    lhash = law_hash(law)
    version_string = f"smcgen {__version__} {name} {lhash}"
    title = comment(law.settings.get("title", name), "title")
    time_unit = comment(law.settings.get("time_unit", "time units"), "time_unit")
    fields = [f"    double {identifier(f.name)}[{int(f.length)}];  "
              f"/* {comment(f.doc.replace('NAME', name))} */" for f in law.state_fields]
    state_doc = [f"{f.name}[{f.length}]: {f.doc.replace('NAME', name)}" for f in law.state_fields]
    state_doc.append("head, status: ring-buffer index, status bits of the last step")
    y_doc = [f"y[{j}] = {m} (operating value {law.operating_point[m]!r})"
             for j, m in enumerate(law.measured)]
    linear = law.scheme in _LINEAR
    extra_api = ""
    if law.scheme == "decentralized_smc":
        y_doc = [f"y[{i}] = output {i + 1} (deviation units)" for i in range(ic["NY"])]
        extra_api = ("\n/* setpoint of output i (0-based), deviation units */"
                     f"\n{name}_API int {name}_set_setpoint({name}_state *s, int i, double r);")
    if linear:
        y_doc = [f"y[0] = the process output (operating value {law.constants['YOP']!r})"]
        extra_api = ("\n/* setpoint of the output, absolute units (default: operating value) */"
                     f"\n{name}_API int {name}_set_setpoint({name}_state *s, double r);")
    subst = {
        "NAME": name, "SCHEME": law.scheme, "VERSION": __version__, "HASH": lhash,
        "CASADI_VERSION": ca.__version__, "SYMPY_VERSION": sp.__version__,
        "TITLE": title, "TIME_UNIT": time_unit,
        "INPUT": law.input, "U_ABS_LO": _f(uop + lo), "U_ABS_HI": _f(uop + hi),
        "Y_DOC": _doc_lines(y_doc), "STATE_DOC": _doc_lines(state_doc),
        "GUARD": f"SMCGEN_{name.upper()}_H", "FIELDS": "\n".join(fields),
        "NX": ic["NX"], "NY": ic["NY"], "NU": ic["NU"], "NBUF": ic["NBUF"],
        "TS": _f(law.constants["TS"]), "CONSTANTS": "\n".join(consts),
        "XOP": ", ".join(_f(v) for v in law.arrays["XOP"]),
        "YLO": ", ".join(_f(v) for v in law.arrays["YLO"]),
        "YHI": ", ".join(_f(v) for v in law.arrays["YHI"]),
        "MEAS_IDX": ", ".join(str(int(v)) for v in law.arrays["MEAS_IDX"]),
        "VERSION_STRING": string_literal(version_string), "SCHEME_NOTE": _NOTES[law.scheme],
        "EXTRA_API": extra_api,
        "EQUATIONS": _LAW[law.scheme][0] if linear else "",
        "LAW": _LAW[law.scheme][1] if linear else "",
        "LAW_COMMIT": _LAW[law.scheme][2] if linear else "",
        "DESIGN": comment(", ".join(f"{k} = {v}" for k, v in
                                    dict(law.settings.get("design_model") or {}).items())),
        "PHI": ", ".join(_f(v) for v in law.arrays.get("PHI", ())),
        "GAM": ", ".join(_f(v) for v in law.arrays.get("GAM", ())),
        "AA": ", ".join(_f(v) for v in law.arrays.get("AA", ())),
        "BB": ", ".join(_f(v) for v in law.arrays.get("BB", ())),
        "MDEC": ", ".join(_f(v) for v in law.arrays.get("MDEC", ())),
        "DELAY": ", ".join(str(int(v)) for v in law.arrays.get("DELAY", ())),
        "PAIR": ", ".join(str(int(v)) for v in law.arrays.get("PAIR", ())),
        "PAIRING": comment(str([int(v) for v in law.settings.get("pairing") or []])),
        "XO0": ", ".join(_f(v) for v in law.arrays["XO0"]), **sizes,
        "ARRAYS": "\n".join(f"static const double {k}[{len(law.arrays[k])}] = "
                            f"{{{', '.join(_f(v) for v in law.arrays[k])}}};"
                            for k in _NFC_ARRAYS if k in law.arrays),
    }
    try:
        if TEMPLATES[law.scheme] in _NONLINEAR_TEMPLATES:   # shared predictor/observer parts
            subst["COMMON"] = _template("nonlinear_common.c.tmpl").substitute(subst)
            subst["ADVANCE"] = _template("nonlinear_advance.c.tmpl").substitute(subst)
        header = _template("controller.h.tmpl").substitute(subst)
        source = _template(TEMPLATES[law.scheme]).substitute(subst)
    except KeyError as exc:  # pragma: no cover - template and emitter out of step
        raise CodegenError(f"template placeholder {exc} has no value") from None
    flags = {k: ic[k] for k in ("USE_OBS", "USE_PRED") if k in ic}
    source = resolve_flags(source, flags)
    files = {f"{name}.h": header.encode(), f"{name}.c": source.encode()}
    if casadi_c is not None:
        files[f"{name}_casadi.inc"] = casadi_c
    digest = hashlib.sha256()
    for fname in sorted(files):
        digest.update(fname.encode() + b"\0" + files[fname] + b"\0")
    content_hash = digest.hexdigest()
    manifest = {
        "smcgen": __version__, "name": name, "scheme": law.scheme,
        "law_hash": lhash, "content_hash": content_hash,
        "versions": {"casadi": ca.__version__, "sympy": sp.__version__},
        "version_string": version_string,
        "sizes": {"NX": ic["NX"], "NY": ic["NY"], "NU": ic["NU"], "NBUF": ic["NBUF"]},
        "state_fields": [{"name": f.name, "length": f.length, "doc": f.doc}
                         for f in law.state_fields],
        "measured": list(law.measured), "states": list(law.states), "input": law.input,
        "operating_point": dict(law.operating_point),
        "settings": thaw(law.settings),
        "constants": dict(law.constants), "int_constants": ic,
        "files": sorted(files),
    }
    files[f"{name}.manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=True)
                                      + "\n").encode()
    return GeneratedCode(name, files, manifest, content_hash, law.model_hash)
