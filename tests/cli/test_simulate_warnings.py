"""``smcgen simulate`` prints a failed assumption of the design once, not once per scenario.

tanks_rd3's uncertainty is unmatched (κ = 1 < ρ = 3) in every one of its scenarios: the
warning is printed once, for every scenario, where it was printed five times.
"""
from __future__ import annotations

from conftest import MODELS

from smcgen.cli import main


def test_the_design_warning_is_printed_once(tmp_path, capsys):
    assert main(["simulate", str(MODELS / "tanks_rd3.yaml"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if "the uncertainty is unmatched" in ln]
    assert len(lines) == 1 and lines[0].startswith("warning: every scenario: ")
