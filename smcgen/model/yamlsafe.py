"""Safe YAML reading that keeps the file position of every node.

In: the bytes of a model file. Out: a :class:`Document` holding plain Python
data (dicts, lists, str, int, float, bool, None) and the ``line:col`` of every
node, addressed by its key path. Only ``yaml.SafeLoader`` is used; on top of
it, anchors and aliases, explicit tags, several documents, duplicate keys,
non-string keys, non-UTF-8 text, NUL bytes and oversized files are rejected
with a located :class:`~smcgen.errors.ModelError`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from smcgen.errors import Location, ModelError

__all__ = ["Document", "Path", "read_yaml", "format_path", "MAX_FILE_BYTES"]


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 core-schema scalars.

    PyYAML follows YAML 1.1, where ``1e-4`` is a *string* (a float needs a dot
    and a signed exponent), ``on``/``no`` are booleans and ``010`` is octal.
    Engineers write ``sample_time: 1e-4``; under 1.1 that would fail far from
    its cause. Here numbers are what they look like, and booleans are only
    true/false.
    """


_BOOL = "tag:yaml.org,2002:bool"
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_BOOL, _INT, _FLOAT)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))
_Loader.add_implicit_resolver(_INT, re.compile(r"^[-+]?(?:0|[1-9][0-9]*)$"),
                              list("-+0123456789"))
_Loader.add_implicit_resolver(
    _FLOAT,
    re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))

#: Largest model file accepted; thesis models are a few kilobytes.
MAX_FILE_BYTES = 1 << 20

Path = tuple  # tuple of str keys and int indices


def format_path(path: Path) -> str:
    """``("dynamics", "T")`` -> ``"dynamics.T"``, ``("a", 0)`` -> ``"a[0]"``."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


@dataclass(frozen=True)
class _NodeInfo:
    line: int
    col: int
    key_line: int
    key_col: int
    style: str | None  # YAML scalar style: None (plain), "'", '"', "|", ">"
    single_line: bool
    raw: str | None  # the scalar's source text (for expressions and exact numbers)


@dataclass(frozen=True)
class Document:
    """A parsed model file: data plus positions.

    Examples
    --------
    >>> doc = read_yaml(b"a:\\n  b: 1.5\\n", "m.yaml")
    >>> doc.data
    {'a': {'b': 1.5}}
    >>> str(doc.loc(("a", "b")))
    'm.yaml:2:6'
    """

    data: Any
    file: str
    _info: dict = field(repr=False, default_factory=dict)

    def _nearest(self, path: Path) -> _NodeInfo | None:
        path = tuple(path)
        while path not in self._info and path:
            path = path[:-1]
        return self._info.get(path)

    def loc(self, path: Path, offset: int | None = None) -> Location:
        """Location of the value at ``path`` (or its nearest existing parent).

        ``offset`` is a character offset inside a single-line scalar, used to
        point at the column of an error inside an expression.
        """
        info = self._nearest(path)
        if info is None:
            return Location(self.file, 1, 1)
        col = info.col
        if offset is not None and info.single_line and info.style in (None, "'", '"'):
            col += offset + (0 if info.style is None else 1)
        return Location(self.file, info.line, col)

    def key_loc(self, path: Path) -> Location:
        """Location of the mapping key that introduces ``path``."""
        info = self._nearest(path)
        if info is None:
            return Location(self.file, 1, 1)
        return Location(self.file, info.key_line, info.key_col)

    def raw(self, path: Path) -> str | None:
        """Source text of the scalar at ``path`` (None for mappings/sequences)."""
        info = self._info.get(tuple(path))
        return None if info is None else info.raw


def _mark_loc(file: str, mark) -> Location:
    if mark is None:
        return Location(file, 1, 1)
    return Location(file, mark.line + 1, mark.column + 1)


def _decode(data: bytes, file: str) -> str:
    if len(data) > MAX_FILE_BYTES:
        raise ModelError(
            f"file is {len(data)} bytes, larger than the {MAX_FILE_BYTES}-byte limit; "
            "a model file is a few kilobytes: split data out of it",
            Location(file, 1, 1),
        )
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ModelError(
            f"file is not valid UTF-8 (byte 0x{data[exc.start]:02x}); save it as UTF-8",
            Location(file, line, col),
        ) from None
    nul = text.find("\x00")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        col = nul - (text.rfind("\n", 0, nul) + 1) + 1
        raise ModelError("NUL byte in file; a model file is plain text",
                         Location(file, line, col))
    return text


_STD_TAGS = {
    "tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null", "tag:yaml.org,2002:map",
    "tag:yaml.org,2002:seq",
}


def _check_events(text: str, file: str) -> None:
    """Reject aliases, anchors, explicit tags and multiple documents at event level.

    Working on events means an alias bomb is refused before anything expands.
    """
    docs = 0
    try:
        for ev in yaml.parse(text, Loader=_Loader):
            if isinstance(ev, yaml.DocumentStartEvent):
                docs += 1
                if docs > 1:
                    raise ModelError("more than one YAML document; a model file holds one",
                                     _mark_loc(file, ev.start_mark))
            elif isinstance(ev, yaml.AliasEvent):
                raise ModelError(f"YAML alias '*{ev.anchor}' is not allowed; write the value out",
                                 _mark_loc(file, ev.start_mark))
            elif isinstance(ev, (yaml.ScalarEvent, yaml.MappingStartEvent,
                                 yaml.SequenceStartEvent)):
                if ev.anchor is not None:
                    raise ModelError(
                        f"YAML anchor '&{ev.anchor}' is not allowed; write values out in full",
                        _mark_loc(file, ev.start_mark))
                if ev.tag is not None and ev.tag not in _STD_TAGS and ev.tag != "!":
                    raise ModelError(f"YAML tag '{ev.tag}' is not allowed; remove it",
                                     _mark_loc(file, ev.start_mark))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc)
        raise ModelError(f"invalid YAML: {problem}", _mark_loc(file, mark)) from None


def read_yaml(data: bytes, file: str) -> Document:
    """Parse model-file bytes into a :class:`Document` (see module docstring)."""
    text = _decode(data, file)
    _check_events(text, file)
    try:
        root = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError as exc:  # pragma: no cover - already caught by _check_events
        mark = getattr(exc, "problem_mark", None)
        raise ModelError(f"invalid YAML: {exc}", _mark_loc(file, mark)) from None
    if root is None:
        raise ModelError("file is empty; start with 'smcgen: 1'", Location(file, 1, 1))
    info: dict = {}
    constructor = yaml.constructor.SafeConstructor()

    def walk(node, path: Path, key_mark) -> Any:
        km = key_mark or node.start_mark
        single = node.start_mark.line == node.end_mark.line
        if isinstance(node, yaml.ScalarNode):
            info[path] = _NodeInfo(node.start_mark.line + 1, node.start_mark.column + 1,
                                   km.line + 1, km.column + 1, node.style, single, node.value)
            try:
                return constructor.construct_object(node, deep=True)
            except yaml.YAMLError as exc:
                raise ModelError(f"invalid value: {getattr(exc, 'problem', exc)}",
                                 _mark_loc(file, node.start_mark), format_path(path)) from None
        info[path] = _NodeInfo(node.start_mark.line + 1, node.start_mark.column + 1,
                               km.line + 1, km.column + 1, None, single, None)
        if isinstance(node, yaml.SequenceNode):
            return [walk(child, path + (i,), None) for i, child in enumerate(node.value)]
        out: dict = {}
        for knode, vnode in node.value:
            if not isinstance(knode, yaml.ScalarNode) or knode.tag != "tag:yaml.org,2002:str":
                raise ModelError(
                    "mapping keys must be plain names (quote keys such as 'on', 'no', '1')",
                    _mark_loc(file, knode.start_mark), format_path(path))
            key = knode.value
            if key in out:
                first = info[path + (key,)]
                raise ModelError(
                    f"duplicate key '{key}' (first defined at line {first.key_line}); "
                    "keep one of them",
                    _mark_loc(file, knode.start_mark), format_path(path))
            out[key] = walk(vnode, path + (key,), knode.start_mark)
        return out

    data_obj = walk(root, (), None)
    return Document(data_obj, file, info)
