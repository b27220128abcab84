"""generated/ is up to date, and the embedding example reproduces the Python closed loop."""
from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from conftest import MODELS, ROOT

from smcgen.pipeline import load_model, regenerate
from smcgen.scenario import run_scenario


def test_generated_folder_is_not_stale():
    rows = regenerate(ROOT / "models", ROOT / "generated", check=True)
    stale = [name for name, status in rows if status == "stale"]
    assert stale == [], f"run `smcgen regenerate`: stale {stale}"
    assert ("ch3_cstr", "ok") in rows
    for name, status in rows:
        if status == "ok":
            folder = ROOT / "generated" / name
            manifest = json.loads((folder / f"{name}.manifest.json").read_text())
            files = sorted(p.name for p in folder.iterdir())
            assert files == sorted(manifest["files"] + [f"{name}.manifest.json"])
            assert not any(f.endswith((".so", ".o")) for f in files)   # no binaries committed


def test_regenerate_writes_and_detects_changes(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(MODELS / "ch3_cstr.yaml", models)
    out = tmp_path / "gen"
    assert regenerate(models, out) == [("ch3_cstr", "written")]
    assert regenerate(models, out, check=True) == [("ch3_cstr", "ok")]
    (out / "ch3_cstr" / "ch3_cstr.c").write_text("/* edited */\n")
    assert regenerate(models, out, check=True) == [("ch3_cstr", "stale")]


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_embed_example_matches_python_closed_loop(tmp_path):
    src = ROOT / "examples" / "embed"
    work = tmp_path / "embed"
    shutil.copytree(src, work)
    subprocess.run(["make", f"GEN={ROOT / 'generated' / 'ch3_cstr'}"], cwd=work, check=True,
                   capture_output=True)
    run = subprocess.run([str(work / "closed_loop")], capture_output=True, text=True, check=True)
    data = np.genfromtxt(run.stdout.splitlines(), delimiter=",", names=True)
    model = load_model(MODELS / "ch3_cstr.yaml")
    res, met, _ = run_scenario(model, "nominal", tmp_path / "build")
    op = np.array([0.144, 0.886])
    assert len(data) == len(res.t)
    assert np.abs(data["x1"] - (res.x[:, 0] + op[0])).max() < 1e-9
    assert np.abs(data["x2"] - (res.x[:, 1] + op[1])).max() < 1e-9
    assert np.abs(data["u"] - res.u).max() < 1e-9
    assert "status bits 0" in run.stderr


GENERATED = sorted(p.name for p in (ROOT / "generated").iterdir() if p.is_dir())
LIBM = {"exp", "log", "sqrt", "sin", "cos", "tan", "tanh", "pow", "fabs", "fmin", "fmax",
        "__cxa_finalize", "_ITM_deregisterTMCloneTable", "_ITM_registerTMCloneTable",
        "__gmon_start__"}


@pytest.mark.parametrize("name", GENERATED)
def test_committed_sources_build_strictly_and_export_only_their_names(name, tmp_path):
    """What an embedder compiles: generated/NAME with warnings as errors; only NAME_*
    exported, nothing undefined beyond libm, no heap."""
    cc = shutil.which("cc") or shutil.which("gcc")
    lib = tmp_path / f"lib{name}.so"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC",
                    "-shared", "-fvisibility=hidden", "-o", str(lib),
                    str(ROOT / "generated" / name / f"{name}.c"), "-lm"], check=True)

    def nm(*args):
        out = subprocess.run(["nm", *args, str(lib)], capture_output=True, text=True,
                             check=True).stdout
        return {line.split()[-1].split("@")[0] for line in out.splitlines() if line.strip()}
    assert nm("-u") <= LIBM
    exported = nm("-D", "--defined-only")
    assert exported and all(s.startswith(f"{name}_") for s in exported), exported
    assert {f"{name}_init", f"{name}_step", f"{name}_version"} <= exported
    # no global mutable state: no writable data symbols of the controller's own code
    out = subprocess.run(["nm", "--defined-only", str(lib)], capture_output=True, text=True,
                         check=True).stdout
    toolchain = {"_DYNAMIC", "_GLOBAL_OFFSET_TABLE_", "__TMC_END__", "__dso_handle",
                 "__do_global_dtors_aux_fini_array_entry", "__frame_dummy_init_array_entry"}
    writable = [ln.split()[2] for ln in out.splitlines()
                if len(ln.split()) == 3 and ln.split()[1] in "BbDd"
                and not ln.split()[2].startswith("completed.")]     # crtstuff's flag
    assert set(writable) <= toolchain, set(writable) - toolchain


def test_provenance_is_by_content_not_by_smcgen_sources(tmp_path, monkeypatch):
    """A change to smcgen that does not change what is emitted (a comment in any module:
    a new source fingerprint) changes the build's cache key but not one byte of
    generated/; the header and the version string carry the law hash, which follows the
    synthesized law (a changed setting gives another)."""
    import smcgen.pipeline as pl
    from smcgen.codegen.emit import law_hash
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(MODELS / "ch3_cstr.yaml", models)
    out = tmp_path / "gen"
    assert regenerate(models, out) == [("ch3_cstr", "written")]
    model = load_model(models / "ch3_cstr.yaml")
    key = pl.model_hash(model)
    monkeypatch.setattr(pl, "_FINGERPRINT", ["a comment was added somewhere"])
    assert pl.model_hash(model) != key
    assert regenerate(models, out, check=True) == [("ch3_cstr", "ok")]
    law = pl.synthesize(model)
    h = law_hash(law)
    header = (out / "ch3_cstr" / "ch3_cstr.h").read_text()
    assert f"law hash {h}" in header and key not in header
    manifest = json.loads((out / "ch3_cstr" / "ch3_cstr.manifest.json").read_text())
    assert manifest["law_hash"] == h and "model_hash" not in manifest
    from dataclasses import replace
    assert law_hash(replace(law, constants={**law.constants, "BETA": 0.04})) != h
