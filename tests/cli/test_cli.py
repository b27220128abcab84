"""The ``smcgen analyze`` command: report, JSON contract (model-format §6), exit codes."""
from __future__ import annotations

import json
import subprocess
import sys
from importlib import resources

import jsonschema
import pytest
from conftest import MODELS, SHIPPED

from smcgen.cli import main

SCHEMA = json.loads(resources.files("smcgen").joinpath("schemas/analyze.schema.json").read_text())


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", SHIPPED)
def test_json_validates_against_schema(name, capsys):
    code, out, err = _run(capsys, "analyze", str(MODELS / f"{name}.yaml"), "--json")
    assert code == 0, err
    obj = json.loads(out)
    jsonschema.Draft202012Validator(SCHEMA).validate(obj)
    assert obj["name"] == name
    # the schema leaves the scheme names to the registry (one entry adds a scheme)
    from smcgen.schemes import scheme_names
    assert obj["recommended_scheme"] in scheme_names()
    if obj.get("controller"):
        assert obj["controller"]["scheme"] in scheme_names()


def test_schema_rejects_a_broken_object():
    bad = {"name": "x", "process": "state_space", "recommended_scheme": "seom_smc", "notes": []}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, SCHEMA)   # state-space objects need the §6 keys


def test_json_values_for_ch4(capsys):
    code, out, _ = _run(capsys, "analyze", str(MODELS / "ch4_vdv_nonisothermal.yaml"), "--json")
    obj = json.loads(out)
    assert obj["states"] == ["CA", "CB", "T"]
    assert obj["operating_point"] == {"CA": 1.25, "CB": 0.9, "T": 407.15, "um": 19.5218}
    assert obj["relative_degree"] == 1 and obj["minimum_phase"] is False
    assert obj["zero_polynomial"] == pytest.approx([-0.9, 100.3636, 1233.0296], rel=1e-4)
    assert obj["seom"]["epsilon"] == pytest.approx([-6.2415e-4, -2.5991e-3], rel=1e-4)
    assert all(len(z) == 2 for z in obj["linearization"]["zeros"])    # [re, im]


@pytest.mark.parametrize("name", ["ch3_cstr", "ch4_vdv_nonisothermal", "ex2_5_wood_berry"])
def test_text_report(name, capsys):
    code, out, _ = _run(capsys, "analyze", str(MODELS / f"{name}.yaml"))
    assert code == 0
    assert "Recommended scheme:" in out
    if name == "ch3_cstr":
        assert "MINIMUM PHASE" in out and "zero dynamics" in out
    if name == "ch4_vdv_nonisothermal":
        assert "NON-MINIMUM PHASE" in out and "singular time" in out


def test_invalid_model_exits_2_with_one_line(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("smcgen: 1\nname: m\nstates: {x: 0}\ninput: {u: 0}\noutput: x\n"
                 "dynamics: {x: -x + u**2}\n")
    code, out, err = _run(capsys, "analyze", str(p), "--json")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"{p}:6:" in err and "not affine" in err


def test_unanalysable_model_exits_2(tmp_path, capsys):
    p = tmp_path / "deaf.yaml"
    p.write_text("smcgen: 1\nname: m\nstates: {x: 0, z: 0}\ninput: {u: 0}\noutput: x\n"
                 "dynamics: {x: -x, z: -z + u}\n")
    code, out, err = _run(capsys, "analyze", str(p))
    assert code == 2 and out == ""
    assert "stage analysis" in err and "never reaches the output" in err


def test_subprocess_exit_codes_and_version(tmp_path):
    exe = [sys.executable, "-m", "smcgen.cli"]
    r = subprocess.run(exe + ["--version"], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and r.stdout.startswith("smcgen ")
    r = subprocess.run(exe + ["--help"], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and "analyze" in r.stdout
    r = subprocess.run(exe + ["analyze", str(tmp_path / "missing.yaml")], capture_output=True,
                       text=True, check=False)
    assert r.returncode == 2 and r.stdout == "" and "cannot read model file" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run(exe + ["--debug", "analyze", str(tmp_path / "missing.yaml")],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 2 and "Traceback" in r.stderr


def test_compile_prints_files_and_library(tmp_path, capsys):
    code, out, err = _run(capsys, "compile", str(MODELS / "ch3_cstr.yaml"), "-o",
                          str(tmp_path / "gen"))
    assert code == 0, err
    assert f"library {tmp_path / 'gen' / 'libch3_cstr.so'}" in out
    assert (tmp_path / "gen" / "libch3_cstr.so").is_file()
    assert "wrote" in out and "ch3_cstr.h" in out


def _process_only(tmp_path):
    """The chapter 5 process without its controller and scenarios."""
    text = (MODELS / "ch5_cstr.yaml").read_text()
    p = tmp_path / "process_only.yaml"
    p.write_text(text[:text.index("\ncontroller:")] + "\n")
    return p


def test_compile_without_controller_exits_2(tmp_path, capsys):
    code, out, err = _run(capsys, "compile", str(_process_only(tmp_path)), "-o",
                          str(tmp_path / "b"))
    assert code == 2 and "no controller section" in err


def test_simulate_json(tmp_path, capsys):
    code, out, err = _run(capsys, "simulate", str(MODELS / "ch3_cstr.yaml"), "--scenario",
                          "nominal", "--out", str(tmp_path / "rep"), "--json")
    assert code == 0, err
    obj = json.loads(out)
    met = obj["scenarios"]["nominal"]["controller"]
    assert set(met) >= {"iae", "ise", "settling_time", "overshoot", "tv_u", "max_abs_u",
                        "saturated_time", "final_error"}
    assert obj["scenarios"]["nominal"]["status_flags"] == 0
    assert (tmp_path / "rep" / "fig3_2.png").is_file()
    assert (tmp_path / "rep" / "metrics.md").read_text().startswith("# ")
    assert json.loads((tmp_path / "rep" / "metrics.json").read_text()) == obj


def test_simulate_unknown_scenario_exits_2(tmp_path, capsys):
    code, out, err = _run(capsys, "simulate", str(MODELS / "ch3_cstr.yaml"), "--scenario",
                          "nope", "--out", str(tmp_path))
    assert code == 2 and "no scenario 'nope'" in err and out == ""


def test_analyze_prints_the_settings_used(tmp_path, capsys):
    text = (MODELS / "ch3_cstr.yaml").read_text().replace("  beta: 0.05\n", "")
    p = tmp_path / "nobeta.yaml"
    p.write_text(text)
    code, out, _ = _run(capsys, "analyze", str(p), "--json")
    settings = json.loads(out)["controller"]["settings"]
    # the derived boundary layer (docs/tuning.md): the sampled loop's bound
    # f_max / (b_min (0.5/T_s - k0)) with f_max = 0.5, b_min = 0.6667, T_s = 0.01, k0 = 1,
    # larger here than 0.5 % of x2's region
    beta = 0.5 / (0.6667 * (0.5 / 0.01 - 1.0))
    assert code == 0 and settings["beta"] == pytest.approx(beta, rel=1e-12)
    assert "monotone" in settings["derived"]["beta"]
    assert settings["predictor"] == {"delay": 0.5, "samples": 50, "form": "thesis"}
    code, out, _ = _run(capsys, "analyze", str(p))
    assert "Controller settings used (defaults filled):" in out and f"beta: {beta!r}" in out


def test_simulate_without_scenarios_exits_2(tmp_path, capsys):
    code, out, err = _run(capsys, "simulate", str(_process_only(tmp_path)), "--out",
                          str(tmp_path / "r"))
    assert code == 2 and out == "" and "no scenarios" in err
    assert not (tmp_path / "r").exists()                  # nothing written half-way


@pytest.mark.parametrize("args", [["compile", "-o"], ["simulate", "--out"],
                                  ["montecarlo", "--samples", "2", "--out"]])
def test_an_output_folder_that_is_a_file_is_a_usage_error(args, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep me")
    cmd, *opts = args
    code, out, err = _run(capsys, cmd, str(MODELS / "ch3_cstr.yaml"), *opts, str(f))
    assert code == 2 and "is a file; give a folder" in err and "Traceback" not in err
    assert f.read_text() == "keep me"


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    import smcgen.pipeline

    def interrupted(*args, **kw):
        raise KeyboardInterrupt
    monkeypatch.setattr(smcgen.pipeline, "analyze", interrupted)
    code, out, err = _run(capsys, "analyze", str(MODELS / "ch3_cstr.yaml"))
    assert code == 130 and out == "" and err == "smcgen: interrupted\n"
    code, out, err = _run(capsys, "--debug", "analyze", str(MODELS / "ch3_cstr.yaml"))
    assert code == 130 and "Traceback" in err and err.endswith("smcgen: interrupted\n")
