"""Shared fixtures: shipped models and their analyses (computed once per session)."""
from __future__ import annotations

import functools
from pathlib import Path

import pytest

import smcgen

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SHIPPED = sorted(p.stem for p in MODELS.glob("*.yaml"))
NONLINEAR = [m for m in SHIPPED if m.startswith("ch") or m == "ex2_4_vdv_isothermal"]


@functools.cache
def analysis_of(name: str):
    return smcgen.analyze(smcgen.load_model(MODELS / f"{name}.yaml"))


@pytest.fixture(scope="session")
def analyses():
    return analysis_of
