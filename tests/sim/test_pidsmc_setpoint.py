"""The PIDSMC baseline follows a scenario's setpoint, in Python and in C.

It had no ``set_setpoint`` (a setpoint scenario comparing it was an internal error) and its
C ignored the setpoint; now the deviation r enters s as −λ^{ρ−1} r. A baseline that ignores a
+0.1 step ends 0.1 away from it: each γ of PIDSMC must end within a fifth of the step, the
compiled runner (the baseline's C) must equal the Python plant loop, and both must see the
same controller.
"""
from __future__ import annotations

import json

import pytest
from conftest import MODELS

from smcgen.cli import main

STEP = 0.1
SCENARIO = ("  sp_step:\n    title: output setpoint +0.1 at t = 1\n    horizon: 5\n"
            f"    setpoint: {{value: {STEP}, at: 1.0}}\n    compare: [pidsmc]\n")


def _rows(tmp_path, engine: str) -> dict:
    path = tmp_path / "ch5_setpoint.yaml"
    path.write_text((MODELS / "ch5_cstr.yaml").read_text().replace(
        "scenarios:\n", "scenarios:\n" + SCENARIO, 1))
    out = tmp_path / engine
    assert main(["simulate", str(path), "--scenario", "sp_step", "--out", str(out),
                 "--controller", engine]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    return doc["scenarios"]["sp_step"]


def test_pidsmc_tracks_the_setpoint_in_python_and_in_c(tmp_path, capsys):
    runner, loop = _rows(tmp_path, "runner"), _rows(tmp_path, "compiled")
    capsys.readouterr()
    labels = [k for k in runner if k.startswith("pidsmc")]
    assert len(labels) == 3                                  # γ1 = γ2 = 0.01, 0.1, 0.2
    for label in labels:
        assert abs(runner[label]["final_error"]) < 0.2 * STEP, label
        for key in ("iae", "ise", "final_error", "tv_u"):
            assert runner[label][key] == pytest.approx(loop[label][key], rel=1e-9, abs=1e-12)
    assert runner["controller"]["iae"] == pytest.approx(loop["controller"]["iae"], rel=1e-9)
