"""Docstring examples are part of the documentation: they must run.

Every module of the package with an example (``>>>`` in its source) is collected, so a new
module's examples run without being listed here."""
from __future__ import annotations

import doctest
import importlib

import pytest
from conftest import ROOT


def _modules_with_examples() -> list[str]:
    out = []
    for path in sorted((ROOT / "smcgen").rglob("*.py")):
        if ">>> " not in path.read_text("utf-8"):
            continue
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out.append(".".join(parts))
    return out


MODULES = _modules_with_examples()


def test_the_documented_api_is_collected():
    for name in ("smcgen", "smcgen.pipeline", "smcgen.runtime.loader",
                 "smcgen.scenario.montecarlo", "smcgen.model.loader"):
        assert name in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0
