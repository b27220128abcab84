"""A model edited and simulated again into the same build folder, in the same process, runs
the new controller.

Regression: the compiled scenario runner ``libNAME_sim.so`` is rebuilt at the same path, and
dlopen() handed back the library already loaded from that path — the old controller — while
the returned settings were the new ones (found by a new-user trial in a notebook)."""
from __future__ import annotations

import pytest
from conftest import MODELS

import smcgen


def test_simulate_after_an_edit_uses_the_new_controller(tmp_path):
    src = (MODELS / "cstr_unstable.yaml").read_text()
    path = tmp_path / "m.yaml"
    path.write_text(src)
    first = smcgen.simulate(str(path), "setpoint_step", tmp_path / "b")["setpoint_step"][1]
    edited = src.replace("  sample_time: 0.01 ", "  integral: null\n  sample_time: 0.01 ", 1)
    assert edited != src
    path.write_text(edited)
    again = smcgen.simulate(str(path), "setpoint_step", tmp_path / "b")["setpoint_step"][1]
    fresh = smcgen.simulate(str(path), "setpoint_step", tmp_path / "c")["setpoint_step"][1]
    assert again["iae"] == pytest.approx(fresh["iae"], rel=1e-12)
    assert again["iae"] != pytest.approx(first["iae"], rel=1e-3)
