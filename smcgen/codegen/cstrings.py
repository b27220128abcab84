"""The one way user text reaches generated C: comment text, string literals, identifiers.

A model file is untrusted input (docs/security.md). Its free text (``title``,
``time_unit``) ends up in C comments of the header and source, and its names
(model, states, input) in identifiers and comments. Every such string passes
through this module before it is substituted into a template:

- :func:`comment` makes text safe inside ``/* ... */``: control characters and
  line breaks are refused (they are not meaningful in a one-line description and
  a newline would end a ``//`` comment or a preprocessor line), ``*/`` and ``/*``
  are broken up so the comment can neither be closed nor nested, a trailing
  backslash cannot splice lines, and trigraph/`??` sequences are broken up.
- :func:`string_literal` gives a C string literal of printable ASCII, with
  everything else written as an octal escape.
- :func:`identifier` accepts only ``\\A[a-z][a-z0-9_]*\\Z`` for the model name and
  ``\\A[A-Za-z][A-Za-z0-9_]*\\Z`` for other names, matched with ``fullmatch`` (a
  trailing newline does not pass, as it would with ``re.match(...$)``).

The loader already refuses such text with a file:line message; these checks are
the second line of defence, so a string that reaches codegen by another route
(the Python API) is handled the same way.
"""
from __future__ import annotations

import re

from smcgen.errors import CodegenError

__all__ = ["comment", "string_literal", "identifier", "MODEL_NAME_RE", "NAME_RE",
           "MAX_COMMENT_CHARS"]

MODEL_NAME_RE = re.compile(r"[a-z][a-z0-9_]*")
NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
#: Longest free text put into a comment (a title is one line).
MAX_COMMENT_CHARS = 200

_CONTROL = re.compile(r"[\x00-\x1f\x7f\u0080-\u009f\u2028\u2029]")


def comment(text: str, what: str = "text") -> str:
    """``text`` made safe for a C block comment (see module docstring).

    Examples
    --------
    >>> comment("CSTR */ int x; /*")
    'CSTR * / int x; / *'
    >>> comment("line\\nbreak")
    Traceback (most recent call last):
    ...
    smcgen.errors.CodegenError: text contains a control character or line break (U+000A); \
write it on one line
    """
    text = str(text)
    bad = _CONTROL.search(text)
    if bad:
        raise CodegenError(f"{what} contains a control character or line break "
                           f"(U+{ord(bad.group()):04X}); write it on one line")
    if len(text) > MAX_COMMENT_CHARS:
        text = text[:MAX_COMMENT_CHARS - 3] + "..."
    # Non-ASCII is kept out of the emitted C entirely (some compilers and editors mangle it).
    text = text.encode("ascii", "backslashreplace").decode("ascii")
    while "*/" in text or "/*" in text:
        text = text.replace("*/", "* /").replace("/*", "/ *")
    text = text.replace("??", "? ?")          # no trigraphs (-trigraphs, old compilers)
    if text.endswith("\\"):
        text += " "                           # no line splice into the next line
    return text


def string_literal(text: str) -> str:
    """A C string literal (with the quotes) holding ``text``.

    Examples
    --------
    >>> string_literal('a "b" \\\\ c')
    '"a \\\\"b\\\\" \\\\\\\\ c"'
    """
    out = []
    for ch in str(text):
        o = ord(ch)
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif 32 <= o < 127 and ch != "?":
            out.append(ch)
        elif o < 256:
            out.append(f"\\{o:03o}")
        else:
            raise CodegenError(f"character U+{o:04X} cannot be put in a C string literal")
    return '"' + "".join(out) + '"'


def identifier(name: str, what: str = "name", model: bool = False) -> str:
    """``name`` if it is a valid C identifier part of the accepted form, else an error.

    Examples
    --------
    >>> identifier("ch3_cstr", model=True)
    'ch3_cstr'
    >>> identifier("ch3\\n", model=True)
    Traceback (most recent call last):
    ...
    smcgen.errors.CodegenError: model name 'ch3\\n' is not of the form [a-z][a-z0-9_]*
    """
    pattern = MODEL_NAME_RE if model else NAME_RE
    if not isinstance(name, str) or not pattern.fullmatch(name):
        form = "[a-z][a-z0-9_]*" if model else "[A-Za-z][A-Za-z0-9_]*"
        raise CodegenError(f"{'model name' if model else what} {name!r} is not of the form "
                           f"{form}")
    return name
