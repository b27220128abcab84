"""A small document model rendered as HTML (presentation MathML) or Markdown (LaTeX math).

In: headings, paragraphs, key/value tables, formulas (SymPy expressions) and images, added
in order to a :class:`Document`. Out: the whole page as one string (:meth:`Document.html`,
:meth:`Document.markdown`); the derivation report (:mod:`smcgen.scenario.derivation`) is
built on it. User text is escaped in HTML (``html.escape``) and in Markdown table cells.

Formulas: HTML gets presentation MathML (SymPy's ``mathml(printer="presentation")``),
which browsers render natively (MathML Core; Chromium since 109), so the page needs no
script and fetches nothing (docs/architecture-decisions.md decision 91); Markdown gets
``$...$``/``$$...$$`` LaTeX (``sympy.latex``). An expression of more than
:data:`MAX_OPS` operations is not typeset: the page says how large it is instead.
"""
from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass, field
from html.entities import html5

import sympy as sp
from sympy.printing.mathml import mathml

from smcgen.symbolic import readable

__all__ = ["Document", "Math", "MAX_OPS", "MATHML_CORE", "fmt_value", "mathml_core", "readable"]

#: Largest expression (``sympy.count_ops``) typeset; larger ones are summarized.
MAX_OPS = 250

#: The MathML Core elements (w3.org/TR/mathml-core): what the HTML may contain.
MATHML_CORE = frozenset(
    "math maction annotation annotation-xml merror mfrac mi mmultiscripts mn mo mover "
    "mpadded mphantom mprescripts mroot mrow ms mspace msqrt mstyle msub msubsup msup mtable "
    "mtd mtext mtr munder munderover semantics none".split())

_ENTITY = re.compile(r"&([A-Za-z][A-Za-z0-9]*);")
_TAG = re.compile(r"<(/?)([a-zA-Z][a-zA-Z0-9-]*)([^>]*)>")


def _numeric_entities(text: str) -> str:
    """Named character references (``&InvisibleTimes;``) as numeric ones, which every
    parser reads the same; XML's five are kept."""
    def sub(m):
        name = m.group(1)
        if name in ("amp", "lt", "gt", "quot", "apos"):
            return m.group(0)
        ch = html5.get(name + ";")
        return "".join(f"&#x{ord(c):X};" for c in ch) if ch else m.group(0)
    return _ENTITY.sub(sub, text)


def _unfence(text: str) -> str:
    """``<mfenced>`` (deprecated, not in MathML Core) as an ``<mrow>`` with ``<mo>`` fences
    (open/close attributes honoured; separators dropped — SymPy does not emit them)."""
    out, stack, pos = [], [], 0
    for m in _TAG.finditer(text):
        out.append(text[pos:m.start()])
        pos = m.end()
        closing, name, attrs = m.group(1), m.group(2), m.group(3)
        if name != "mfenced":
            out.append(m.group(0))
            continue
        if closing:
            out.append(f"<mo>{stack.pop() if stack else ')'}</mo></mrow>")
        else:
            op = re.search(r'open="([^"]*)"', attrs)
            cl = re.search(r'close="([^"]*)"', attrs)
            stack.append(cl.group(1) if cl else ")")
            out.append(f"<mrow><mo>{op.group(1) if op else '('}</mo>")
            if attrs.rstrip().endswith("/"):
                out.append(f"<mo>{stack.pop()}</mo></mrow>")
    out.append(text[pos:])
    return "".join(out)


def mathml_core(expr) -> str:
    """The presentation MathML of ``expr`` restricted to MathML Core (no ``<mfenced>``,
    numeric character references)."""
    return _numeric_entities(_unfence(mathml(expr, printer="presentation")))


@dataclass(frozen=True)
class Math:
    """A formula ``lhs = rhs``: ``lhs`` as (MathML, LaTeX) markup, ``rhs`` a SymPy
    expression (or None: the lhs alone)."""

    lhs: tuple = ("", "")
    rhs: object = None

    def _big(self) -> int | None:
        if self.rhs is None:
            return None
        n = int(sp.count_ops(self.rhs))
        return n if n > MAX_OPS else None

    def html(self, display: bool = True) -> str:
        big = self._big()
        parts = [self.lhs[0]] if self.lhs[0] else []
        if self.rhs is not None:
            if parts:
                parts.append("<mo>=</mo>")
            parts.append(f"<mtext>(expression of {big} operations, see smcgen analyze --json)"
                         "</mtext>" if big else mathml_core(readable(self.rhs)))
        mode = ' display="block"' if display else ""
        return f'<math xmlns="http://www.w3.org/1998/Math/MathML"{mode}>{"".join(parts)}</math>'

    def markdown(self, display: bool = True) -> str:
        big = self._big()
        lhs = self.lhs[1]
        if big:
            head = f"${lhs}$ = " if lhs else ""
            return f"{head}(expression of {big} operations, see `smcgen analyze --json`)"
        rhs = "" if self.rhs is None else sp.latex(readable(self.rhs))
        body = f"{lhs} = {rhs}" if lhs and rhs else (lhs or rhs)
        return f"$$\n{body}\n$$" if display else f"${body}$"


def fmt_value(v) -> str:
    """A number (or list of numbers, ``[re, im]`` pairs as complex) for a table cell."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.8g}" if math.isfinite(v) else str(v)
    if isinstance(v, complex):
        if abs(v.imag) <= 1e-12 * max(1.0, abs(v.real)):
            return fmt_value(float(v.real))
        return f"{v.real:.8g}{'+' if v.imag >= 0 else '-'}{abs(v.imag):.8g}i"
    if isinstance(v, (list, tuple)):
        return ", ".join(fmt_value(e) for e in v) if v else "none"
    return str(v)


def _md_cell(text) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


@dataclass
class Document:
    """The report as a list of blocks, rendered whole in either format."""

    title: str
    blocks: list = field(default_factory=list)

    def heading(self, text: str, anchor: str) -> None:
        self.blocks.append(("h2", text, anchor))

    def subheading(self, text: str) -> None:
        self.blocks.append(("h3", text))

    def para(self, *parts) -> None:
        """A paragraph of text strings and inline :class:`Math`."""
        self.blocks.append(("p", parts))

    def formula(self, m: Math) -> None:
        self.blocks.append(("math", m))

    def items(self, lines) -> None:
        """A bulleted list of plain texts."""
        lines = list(lines)
        if lines:
            self.blocks.append(("ul", lines))

    def table(self, header, rows, keys=None) -> None:
        """Rows of cells (text, numbers via :func:`fmt_value`, or :class:`Math`); ``keys``
        names each row's number (a dotted path of the JSON it came from)."""
        self.blocks.append(("table", list(header), [list(r) for r in rows],
                            None if keys is None else list(keys)))

    def image(self, file: str, alt: str) -> None:
        self.blocks.append(("img", file, alt))

    # --- HTML -------------------------------------------------------------------------
    @staticmethod
    def _h_cell(c) -> str:
        if isinstance(c, Math):
            return c.html(display=False)
        if isinstance(c, str):
            return html.escape(c)
        return html.escape(fmt_value(c))

    def html(self) -> str:
        e = html.escape
        out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
               f"<title>{e(self.title)}</title>",
               "<style>body{font-family:sans-serif;max-width:72em;margin:1em auto;"
               "padding:0 1em;line-height:1.4}table{border-collapse:collapse;margin:.5em 0}"
               "td,th{border:1px solid #bbb;padding:.2em .5em;text-align:left;"
               "vertical-align:top}math[display=block]{margin:.3em 0 .3em 2em;"
               "padding:.2em 0;overflow-x:auto;overflow-y:hidden}"
               "img{max-width:100%}code{font-size:90%}</style>",
               "</head>", "<body>", f"<h1>{e(self.title)}</h1>"]
        toc = [b for b in self.blocks if b[0] == "h2"]
        out.append("<nav><ol>" + "".join(f'<li><a href="#{b[2]}">{e(b[1])}</a></li>'
                                         for b in toc) + "</ol></nav>")
        for b in self.blocks:
            kind = b[0]
            if kind == "h2":
                out.append(f'<h2 id="{b[2]}">{e(b[1])}</h2>')
            elif kind == "h3":
                out.append(f"<h3>{e(b[1])}</h3>")
            elif kind == "p":
                out.append("<p>" + "".join(self._h_cell(p) for p in b[1]) + "</p>")
            elif kind == "math":
                out.append(b[1].html())
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{e(t)}</li>" for t in b[1]) + "</ul>")
            elif kind == "table":
                _, header, rows, keys = b
                out.append("<table><thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in header)
                           + "</tr></thead><tbody>")
                for i, r in enumerate(rows):
                    attr = f' data-key="{e(keys[i])}"' if keys and keys[i] else ""
                    out.append(f"<tr{attr}>" + "".join(f"<td>{self._h_cell(c)}</td>"
                                                       for c in r) + "</tr>")
                out.append("</tbody></table>")
            elif kind == "img":
                out.append(f'<figure><img src="{e(b[1])}" alt="{e(b[2])}">'
                           f"<figcaption>{e(b[2])}</figcaption></figure>")
        out += ["</body>", "</html>"]
        return "\n".join(out) + "\n"

    # --- Markdown ---------------------------------------------------------------------
    @staticmethod
    def _m_cell(c) -> str:
        if isinstance(c, Math):
            return _md_cell(c.markdown(display=False))
        return _md_cell(c if isinstance(c, str) else fmt_value(c))

    def markdown(self) -> str:
        out = [f"# {' '.join(self.title.split())}", ""]
        for b in self.blocks:
            kind = b[0]
            if kind == "h2":
                out += [f"## {b[1]}", ""]
            elif kind == "h3":
                out += [f"### {b[1]}", ""]
            elif kind == "p":
                out += ["".join(p.markdown(display=False) if isinstance(p, Math) else str(p)
                                for p in b[1]), ""]
            elif kind == "math":
                out += [b[1].markdown(), ""]
            elif kind == "ul":
                out += [f"- {' '.join(str(t).split())}" for t in b[1]] + [""]
            elif kind == "table":
                _, header, rows, keys = b
                out.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(self._m_cell(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "img":
                out += [f"![{_md_cell(b[2])}]({b[1]})", ""]
        return "\n".join(out).rstrip("\n") + "\n"
