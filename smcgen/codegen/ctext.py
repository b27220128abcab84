"""C text helpers shared by the emitters: templates, float literals, flag resolution.

Templates are package data (``smcgen/codegen/templates``) read with
:mod:`importlib.resources`; floats are printed with ``repr`` (an exact round trip);
``#if USE_OBS``/``#if USE_PRED`` are resolved at emission time, so no dead code is
emitted; CasADi's helper functions are made ``static``.
"""
from __future__ import annotations

import re
from importlib import resources
from string import Template

from smcgen.codegen.cstrings import comment
from smcgen.errors import CodegenError

__all__ = ["template", "c_float", "c_list", "doc_lines", "casadi_static", "resolve_flags",
           "constant_defines"]


def template(name: str) -> Template:
    """The C template ``templates/<name>``."""
    text = resources.files("smcgen.codegen").joinpath("templates").joinpath(name).read_text("utf-8")
    return Template(text)


def c_float(v: float) -> str:
    """A C double literal that reads back as ``v`` exactly.

    Examples
    --------
    >>> c_float(2), c_float(0.1), c_float(1e-300)
    ('2.0', '0.1', '1e-300')
    """
    r = repr(float(v))
    return r if ("." in r or "e" in r or "n" in r) else r + ".0"


def c_list(values, integer: bool = False) -> str:
    """Comma-separated C initializer of floats (or ints)."""
    return ", ".join(str(int(v)) if integer else c_float(v) for v in values)


def doc_lines(items) -> str:
    """Header comment lines `` *   item``, each checked as comment text."""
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
    emitted. Other preprocessor conditionals (``#if defined(__GNUC__)``) are kept.

    Examples
    --------
    >>> resolve_flags("a\\n#if USE_OBS\\nb\\n#else\\nc\\n#endif\\n", {"USE_OBS": 0})
    'a\\nc\\n'
    """
    out: list[str] = []
    stack: list[list[bool] | None] = []     # None: a kept directive; [active]: a flag's
    for line in text.splitlines(keepends=True):
        m = _DIRECTIVE.match(line.strip())
        if m and m.group(1) == "if" and m.group(3) in flags and "(" not in line:
            val = bool(flags[m.group(3)]) != (m.group(2) == "!")
            stack.append([val])
            continue
        if m and m.group(1) in ("if", "ifdef", "ifndef", "elif") or (
                line.lstrip().startswith("#if") and not m):
            stack.append(None)
        elif m and m.group(1) == "else" and stack and (entry := stack[-1]) is not None:
            entry[0] = not entry[0]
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


#: Sizes of the state struct and of y/u, defined in the header rather than in NAME.c.
_HEADER_SIZES = ("NX", "NY", "NU", "NBUF", "NLOOP")


def constant_defines(constants, int_constants, extra=()) -> str:
    """``#define`` lines of a law's constants: floats, then ``extra`` lines, then the
    integer constants that are not header sizes."""
    lines = [f"#define {k} {c_float(v)}" for k, v in constants.items()]
    lines += list(extra)
    lines += [f"#define {k} {int(v)}" for k, v in int_constants.items()
              if k not in _HEADER_SIZES]
    return "\n".join(lines)
