"""Shared fixtures: shipped models and their analyses (computed once per session).

The tests are grouped by the pipeline stage they exercise (docs/architecture.md), so that
a failure names one stage: ``model/``, ``analysis/``, ``synthesis/``, ``codegen/``
(including the generated C's safety and ``generated/``), ``runtime/``, ``sim/``,
``scenario/`` (scenario runs, Monte Carlo, report files), ``cli/``; ``architecture/``
holds the layering, the scheme registry and the doctests, and ``e2e/`` the thesis claims
and full reproductions, run alone with ``pytest tests/e2e``. Test data stay here:
``corpus/`` (invalid and fuzz-found model files) and ``models/`` (test-only models).
Test module basenames are unique across the folders (there are no ``__init__.py``).
"""
from __future__ import annotations

import functools
from pathlib import Path

import pytest

import smcgen

#: tests/ itself (its corpus/ and models/ folders); test modules live in one folder per
#: stage below it and take every path from these constants, never from their own __file__.
TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
MODELS = ROOT / "models"
SHIPPED = sorted(p.stem for p in MODELS.glob("*.yaml"))
NONLINEAR = [m for m in SHIPPED if m.startswith("ch") or m == "ex2_4_vdv_isothermal"]


@functools.cache
def analysis_of(name: str):
    return smcgen.analyze(smcgen.load_model(MODELS / f"{name}.yaml"))


@functools.cache
def design_of(name: str):
    """The controller design (ε, redesign, observer gains) of a shipped model's section."""
    from smcgen.pipeline import design
    return design(analysis_of(name))


@pytest.fixture(scope="session")
def analyses():
    return analysis_of


def same_roots(a, b, rtol=1e-6, atol=1e-9) -> bool:
    """Equal multisets of complex roots: each root of ``a`` matched to its nearest unused
    root of ``b`` within ``atol + rtol |z|`` (sorting is unstable under roundoff)."""
    a, b = [complex(z) for z in a], [complex(z) for z in b]
    if len(a) != len(b):
        return False
    for z in a:
        k = min(range(len(b)), key=lambda i: abs(b[i] - z))
        if abs(b[k] - z) > atol + rtol * abs(z):
            return False
        b.pop(k)
    return True
