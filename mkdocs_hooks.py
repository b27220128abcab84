"""MkDocs hooks of the documentation site (mkdocs.yml ``hooks:``).

The site is read offline: nothing is fetched at view time (decision A-h6). The docs write
their mathematics in Unicode, so no MathJax is shipped; mkdocs-jupyter's notebook template
still emits a MathJax loader (an empty ``<script src="">`` and its configuration block),
which is removed here. Any page that would still load a script, style sheet, font or image
from another host is reported as a warning, which ``mkdocs build --strict`` turns into a
failure.
"""
import logging
import re

log = logging.getLogger("mkdocs.hooks.smcgen")

_MATHJAX = re.compile(
    r"<!-- Load mathjax -->\s*<script src=\"\">\s*</script>.*?<!-- End of mathjax configuration -->",
    re.S)
_REMOTE = re.compile(
    r"<(?:script|img|iframe|source)\b[^>]*\bsrc=\"(?:https?:)?//[^\"]*\""
    r"|<link\b[^>]*\brel=\"(?:stylesheet|preconnect|preload|icon)\"[^>]*\bhref=\"(?:https?:)?//[^\"]*\""
    r"|@import\s+url\((?:https?:)?//[^)]*\)")


def on_post_page(output, page, config):
    output = _MATHJAX.sub("", output)
    for match in _REMOTE.finditer(output):
        log.warning("page %s loads %s from another host at view time", page.file.src_path,
                    match.group(0)[:120])
    return output
