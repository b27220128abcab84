"""Docstring examples are part of the documentation: they must run."""
from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["smcgen", "smcgen.errors", "smcgen.symbolic", "smcgen.model.expr",
           "smcgen.model.yamlsafe", "smcgen.model.schema", "smcgen.model.loader",
           "smcgen.analysis.lie", "smcgen.analysis.linear", "smcgen.analysis.tf",
           "smcgen.synthesis.observer", "smcgen.synthesis.integrate", "smcgen.scenario.run",
           "smcgen.pipeline", "smcgen.runtime.loader", "smcgen.scenario.montecarlo",
           "smcgen.scenario.parallel"]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0
