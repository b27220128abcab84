"""Rewrite a model file's ``controller:`` block, keeping the user's comments and layout.

In: the text of a model file and controller settings (nested as under ``controller:``).
Out: the new text, in which only those keys changed (``smcgen tune`` writes its result with
it). The block goes through a YAML round trip with ruamel.yaml, which keeps comments, key
order, flow or block style and quoting; the text outside the block is copied byte for byte;
the result is read back with smcgen's own loader (:mod:`smcgen.model.loader` and its YAML 1.2
safe layer, which stays the only reader of model files).
"""
from __future__ import annotations

from smcgen.errors import ModelError, SmcgenError

__all__ = ["tuned_model_text"]


def tuned_model_text(text: str, overrides: dict, file: str = "<model>",
                     check: bool = True) -> str:
    r"""The model file's ``text`` with ``overrides`` written under ``controller:``.

    Only the lines of the top-level ``controller:`` block are touched: that block goes
    through a YAML round trip (ruamel.yaml), which keeps its comments, key order, flow or
    block style of each mapping and the quoting; a tuned key keeps its place, a missing one
    is appended to its mapping, and ``sliding`` is replaced whole, as a scenario's override
    replaces it. Everything outside the block is copied byte for byte. With ``check``, the
    result is loaded with smcgen's own loader and its controller section compared with the
    original's merged with ``overrides``.

    Examples
    --------
    >>> text = "controller:      # mine\n  scheme: adaptive_smc\n  beta: 0.05  # layer\n"
    >>> print(tuned_model_text(text, {"beta": 0.02, "gain": {"k0": 2.0}}, check=False), end="")
    controller:      # mine
      scheme: adaptive_smc
      beta: 0.02  # layer
      gain: {k0: 2.0}
    """
    import io
    import re

    from ruamel.yaml import YAML
    from ruamel.yaml.util import load_yaml_guess_indent
    lines = text.splitlines(keepends=True)
    start = next((i for i, ln in enumerate(lines) if re.match(r"controller\s*:", ln)), None)
    if start is None:
        raise ModelError("no top-level 'controller:' line to write the tuned settings under",
                         None, file)
    end = next((i for i in range(start + 1, len(lines)) if re.match(r"[^\s#]", lines[i])),
               len(lines))
    while end > start + 1 and (not lines[end - 1].strip() or lines[end - 1].startswith("#")):
        end -= 1                       # blank lines and comments that head the next section
    block = "".join(lines[start:end])
    if not block.endswith("\n"):
        block += "\n"
    doc, indent, seq_indent = load_yaml_guess_indent(block)
    ctrl = doc.get("controller")
    if not hasattr(ctrl, "fa"):
        raise ModelError("controller: is not a mapping", None, file)
    for key, value in overrides.items():
        _assign(ctrl, key, value, whole=key == "sliding")
    yaml = YAML(typ="rt")
    yaml.preserve_quotes = True
    yaml.width = 4096
    # null as written in the model files (ruamel's default prints nothing after the colon)
    yaml.representer.add_representer(
        type(None), lambda r, _: r.represent_scalar("tag:yaml.org,2002:null", "null"))
    ind, off = indent or 2, seq_indent or 0
    yaml.indent(mapping=ind, sequence=ind + off, offset=off)
    buf = io.StringIO()
    yaml.dump(doc, buf)
    new = "".join(lines[:start]) + buf.getvalue() + "".join(lines[end:])
    if check:
        _check_written(text, new, overrides, file)
    return new


def _flow(value):
    """A new YAML node of ``value`` in flow style ({a: 1}, [1, 2])."""
    from ruamel.yaml.comments import CommentedMap, CommentedSeq
    if isinstance(value, dict):
        node = CommentedMap((k, _flow(v)) for k, v in value.items())
    elif isinstance(value, list):
        node = CommentedSeq(_flow(v) for v in value)
    else:
        return value
    node.fa.set_flow_style()
    return node


def _assign(node, key: str, value, whole: bool = False) -> None:
    """Set ``node[key]`` to ``value`` keeping the existing node (its style, its comments)."""
    old = node.get(key)
    if isinstance(value, dict) and hasattr(old, "fa") and isinstance(old, dict):
        if whole:
            for k in [k for k in old if k not in value]:
                del old[k]
        for k, v in value.items():
            _assign(old, k, v)
    elif isinstance(value, list) and isinstance(old, list):
        del old[:]
        old.extend(_flow(v) for v in value)
    else:
        node[key] = _flow(value)


def _check_written(text: str, new: str, overrides: dict, file: str) -> None:
    from smcgen.ir import thaw
    from smcgen.model.loader import load_model_text
    from smcgen.settings import merge_settings
    before = load_model_text(text, file)
    after = load_model_text(new, file)
    want = merge_settings(before.controller, overrides, keep_null=True)
    if thaw(after.controller) != want:
        raise SmcgenError(f"{file}: the tuned controller section does not read back as "
                          f"written: {thaw(after.controller)} != {want} (report this)")
