"""Typed errors of the smcgen pipeline; every user-facing failure is one of these.

A :class:`ModelError` carries the location of the offending YAML node
(``file:line:col``) and the dotted key path, so the message reads
``models/x.yaml:12:5: dynamics.T: what is wrong; what to change``.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "SmcgenError",
    "Location",
    "ModelError",
    "AnalysisError",
    "SynthesisError",
    "CodegenError",
    "BuildError",
]


class SmcgenError(Exception):
    """Base class of every error smcgen raises on purpose."""


@dataclass(frozen=True)
class Location:
    """A position in a model file; ``line`` and ``col`` are 1-based."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


class ModelError(SmcgenError, ValueError):
    """The model file is invalid. Exit status 2 in the CLI.

    Parameters
    ----------
    message : str
        What is wrong and what to change.
    loc : Location, optional
        Where in the file.
    path : str, optional
        Dotted key path of the offending node, e.g. ``dynamics.T``.

    Examples
    --------
    >>> str(ModelError("unknown name 'z'; declare it", Location("m.yaml", 3, 7), "output"))
    "m.yaml:3:7: output: unknown name 'z'; declare it"
    """

    def __init__(self, message: str, loc: Location | None = None, path: str | None = None):
        self.message = message
        self.loc = loc
        self.path = path
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = []
        if self.loc is not None:
            parts.append(str(self.loc))
        if self.path:
            parts.append(self.path)
        parts.append(self.message)
        return ": ".join(parts)


class AnalysisError(SmcgenError):
    """Symbolic analysis cannot proceed (e.g. the output is not affected by the input)."""


class SynthesisError(SmcgenError):
    """The chosen scheme cannot be synthesized for this model.

    ``key``: the model-file key the message asks to change (``region``, ``uncertain``),
    whose line the error is reported at; default the ``controller`` section's.
    """

    def __init__(self, message: str = "", key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class CodegenError(SmcgenError):
    """C code generation failed."""


class BuildError(SmcgenError):
    """The C compiler failed; the message holds the command and its output."""
