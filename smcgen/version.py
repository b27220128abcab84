"""smcgen's version, at the bottom of the import graph (code generation stamps it into the C)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
