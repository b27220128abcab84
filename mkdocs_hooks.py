"""MkDocs hooks of the documentation site (mkdocs.yml ``hooks:``).

The site is read offline: nothing is fetched at view time (decision A-h6). The docs write
their mathematics in Unicode, so no MathJax is shipped; mkdocs-jupyter's notebook template
still emits a MathJax loader (an empty ``<script src="">`` and its configuration block),
which is removed here. Any page that would still load a script, style sheet, font or image
from another host is reported as a warning, which ``mkdocs build --strict`` turns into a
failure. The docstrings cite other objects with Sphinx roles (``:func:`analyze```), which
mkdocstrings prints as written; they are shown as the plain name (``~`` keeps the last part,
as in Sphinx).
"""
import logging
import re

log = logging.getLogger("mkdocs.hooks.smcgen")

_MATHJAX = re.compile(
    r"<!-- Load mathjax -->\s*<script src=\"\">\s*</script>"
    r".*?<!-- End of mathjax configuration -->", re.S)
_REMOTE = re.compile(
    r"<(?:script|img|iframe|source)\b[^>]*\bsrc=\"(?:https?:)?//[^\"]*\""
    r"|<link\b[^>]*\brel=\"(?:stylesheet|preconnect|preload|icon)\"[^>]*\bhref=\"(?:https?:)?//[^\"]*\""
    r"|@import\s+url\((?:https?:)?//[^)]*\)")

_ROLE = re.compile(r":(?:class|func|meth|attr|mod|data|exc|obj):<code>(~?)([\w.]+)</code>")


def _role(match):
    name = match.group(2).rsplit(".", 1)[-1] if match.group(1) else match.group(2)
    return f"<code>{name}</code>"


def on_post_page(output, page, config):
    output = _MATHJAX.sub("", output)
    output = _ROLE.sub(_role, output)
    for match in _REMOTE.finditer(output):
        log.warning("page %s loads %s from another host at view time", page.file.src_path,
                    match.group(0)[:120])
    return output
