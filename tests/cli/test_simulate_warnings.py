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


def test_the_console_table_has_the_baselines(tmp_path, capsys):
    # the scenario's compare: baselines were only in metrics.md and the plot
    assert main(["simulate", str(MODELS / "ex2_1_fopdt.yaml"), "--scenario", "nominal",
                 "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    row = next(i for i, ln in enumerate(lines) if ln.startswith("nominal "))
    assert lines[row + 1].startswith("  vs camacho")
    assert len(lines[row + 1].split()) >= 8                 # its metrics, not a bare label


def test_analyze_says_when_the_derived_design_rests_on_failed_assumptions(capsys):
    assert main(["analyze", str(MODELS / "tanks_rd3.yaml")]) == 0
    out = capsys.readouterr().out
    assert "WARNING: the adaptive_smc design rests on 1 assumption(s) that do not hold" in out
    assert "  - the uncertainty is unmatched" in out
    assert main(["analyze", str(MODELS / "ch3_cstr.yaml")]) == 0
    assert "WARNING: the" not in capsys.readouterr().out
