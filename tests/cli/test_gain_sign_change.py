"""An input gain that changes sign over the region: analyze's verdict and compile's error
say so at the key to change.

The trial's distillation column with a wide region: ``analyze`` printed "adaptive_smc
applies" above a note that b_min does not exist, and ``compile``'s error (narrow `region`)
pointed at the controller section. Here a(x) = 1 + x1 on x1 ∈ [−1.5, 2.5] (deviation −2..2).
"""
from __future__ import annotations

from smcgen.cli import main

MODEL = """smcgen: 1
name: sign_change
uncertain:
  e: {nominal: 0.0, range: [-0.1, 0.1]}
states: {x1: 0.5, x2: 0.0}
input: {u: 0.0}
output: x2
dynamics:
  x1: -(x1 - 0.5)
  x2: -x2 + (0.5 + x1)*u
uncertainty:
  x2: e*u
input_limits: [-1, 1]
region:
  x1: [-1.5, 2.5]
  x2: [-1.0, 1.0]
controller:
  scheme: adaptive_smc
  sample_time: 0.01
"""


def test_analyze_and_compile_say_where(tmp_path, capsys):
    path = tmp_path / "sign.yaml"
    path.write_text(MODEL)
    assert main(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Verdict: MINIMUM PHASE, but adaptive_smc does NOT apply" in out
    assert "changes sign over the region" in out
    assert main(["compile", str(path), "-o", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    region_line = MODEL.splitlines().index("region:") + 1
    assert f"sign.yaml:{region_line}" in err or f"sign.yaml:{region_line + 1}" in err
    assert "narrow `region`" in err
