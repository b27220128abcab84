"""Code generation stage: ControllerLaw -> GeneratedCode (C sources, header, manifest)."""
from smcgen.codegen.emit import generate

__all__ = ["generate"]
