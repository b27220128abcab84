"""``smcgen report``: files written, formats, and a model without a controller (exit 2)."""
from __future__ import annotations

from conftest import MODELS

from smcgen.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_report_writes_html_and_plots(tmp_path, capsys):
    out = tmp_path / "rep"
    code, stdout, err = _run(capsys, "report", str(MODELS / "ex2_1_fopdt.yaml"), "--out",
                             str(out), "--scenario", "nominal")
    assert code == 0, err
    assert f"wrote {out / 'report.html'}" in stdout and f"wrote {out / 'fig2_2.png'}" in stdout
    assert (out / "report.html").read_text().startswith("<!DOCTYPE html>")


def test_report_markdown(tmp_path, capsys):
    out = tmp_path / "rep"
    code, stdout, err = _run(capsys, "report", str(MODELS / "ex2_1_fopdt.yaml"), "--format",
                             "md", "--out", str(out), "--scenario", "nominal")
    assert code == 0, err
    text = (out / "report.md").read_text()
    assert text.startswith("# Derivation report: ") and "$$" in text
    assert "![Thesis Fig. 2.2: nominal](fig2_2.png)" in text


def test_report_without_controller_exits_2(tmp_path, capsys):
    text = (MODELS / "ch5_cstr.yaml").read_text()
    p = tmp_path / "process_only.yaml"
    p.write_text(text[:text.index("\ncontroller:")] + "\n")
    code, out, err = _run(capsys, "report", str(p), "--out", str(tmp_path / "r"))
    assert code == 2 and "no controller section" in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_report_unknown_scenario_exits_2(tmp_path, capsys):
    code, out, err = _run(capsys, "report", str(MODELS / "ex2_1_fopdt.yaml"), "--out",
                          str(tmp_path / "r"), "--scenario", "nope")
    assert code == 2 and "no scenario 'nope'" in err
    assert not (tmp_path / "r" / "report.html").exists()
