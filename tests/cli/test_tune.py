"""``smcgen tune``: tiny budgets on ch3_cstr — the tuned file loads and keeps the original's
comments and key order, bad options exit 2 with one clear line, the objective with common
random numbers is deterministic, and the execution options reach run_montecarlo."""
from __future__ import annotations

import doctest
import json
import re

import pytest
from conftest import MODELS

import smcgen
from smcgen import schemes
from smcgen.cli import main
from smcgen.errors import ModelError
from smcgen.ir import thaw
from smcgen.model import rewrite
from smcgen.model.loader import load_model_text
from smcgen.scenario import tune as tune_mod
from smcgen.scenario.tune import TuneSpec, tune, tuned_model_text
from smcgen.schemes import REGISTRY
from smcgen.settings import merge_settings

CH3 = MODELS / "ch3_cstr.yaml"
TINY = ["--samples", "8", "--max-evals", "3", "--spread", "0.25", "--no-progress"]


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """One build folder for the module: a candidate compiled once is reused (the cache)."""
    return tmp_path_factory.mktemp("tune_build")


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _top_keys(text: str) -> list:
    return re.findall(r"^([A-Za-z_]\w*)\s*:", text, flags=re.M)


def _block(text: str, key: str) -> str:
    m = re.search(rf"^{key}:.*?(?=^\S)", text, flags=re.M | re.S)
    return m.group(0)


def test_tune_writes_a_model_that_loads_and_keeps_the_layout(tmp_path, capsys):
    rep = tmp_path / "rep"
    code, out, err = _run(capsys, "tune", CH3, *TINY, "--report", rep, "--json")
    assert code == 0, err
    obj = json.loads(out)
    tuned = rep / "ch3_cstr.tuned.yaml"
    assert obj["tuned_model"] == str(tuned) and tuned.is_file()
    assert obj["evaluations"] <= 3 and len(obj["history"]) == obj["evaluations"]
    assert {t["path"] for t in obj["tunables"]} == {"beta", "gain.k0", "gain.gamma"}
    assert {s["path"] for s in obj["skipped"]} == {"sliding.c", "integral.gain"}
    for f in ("tune.json", "tune.md", "tune.png"):
        assert (rep / f).is_file()
    assert json.loads((rep / "tune.json").read_text()) == obj
    original, text = CH3.read_text(), tuned.read_text()
    # the written file is a model of smcgen's own loader with exactly the tuned keys changed
    model, before = smcgen.load_model(tuned), smcgen.load_model(CH3)
    assert thaw(model.controller) == merge_settings(before.controller, obj["settings"])
    # comments, key order and everything outside controller: as in the original
    for comment in ("# Damkoehler number", "# thesis §3.2", "# (3.20)",
                    "# the thesis law as printed: no dead zone"):
        assert comment in text
    assert _top_keys(text) == _top_keys(original)
    ctrl_keys = re.findall(r"^  (\w+):", _block(text, "controller"), flags=re.M)
    assert ctrl_keys == re.findall(r"^  (\w+):", _block(original, "controller"), flags=re.M)
    assert text.split("controller:")[0] == original.split("controller:")[0]
    assert text.split("\nscenarios:")[1] == original.split("\nscenarios:")[1]
    assert "gain: {k0: " in text                  # the flow mapping stays a flow mapping


def test_text_report_and_default_file_name(tmp_path, capsys):
    code, out, err = _run(capsys, "tune", CH3, *TINY, "--max-evals", "1", "--report",
                          tmp_path, "--out", tmp_path / "mine.yaml")
    assert code == 0, err
    assert "out of sample (seed 2): median IAE" in out
    assert f"wrote {tmp_path / 'mine.yaml'}" in out
    # one candidate is the untuned design: the file is the original, byte for byte
    assert (tmp_path / "mine.yaml").read_text() == CH3.read_text()


@pytest.mark.parametrize("argv, message", [
    (["--samples", "0"], "0 is outside 1"),
    (["--max-evals", "zero"], "'zero' is not a whole number"),
    (["--spread", "1.5"], "not a fraction in [0, 1)"),
    (["--workers", "2", "--scheduler", "tcp://h:8786"], "not allowed with argument"),
])
def test_bad_options_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["tune", str(CH3), *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--out", str(CH3)], "is the model file itself"),
    (["--out", "x.txt"], "give a .yaml file name"),
    (["--seed", "3", "--check-seed", "3"], "needs other draws than the tuning's"),
    (["--seed", "3", "--check-seed", "4"], "and the selection's (seed + 1)"),
    (["--scenario", "nope"], "no scenario 'nope'"),
    (["--scheduler", " "], "--scheduler needs an address"),
])
def test_unusable_options_exit_2_with_one_line(argv, message, tmp_path, capsys):
    code, out, err = _run(capsys, "tune", CH3, "--report", tmp_path, *argv)
    assert code == 2 and out == ""
    assert err.startswith("smcgen: error: ") and message in err and err.count("\n") == 1


def test_objective_with_common_random_numbers_is_deterministic(build):
    spec = TuneSpec(samples=8, seed=5, spread=0.25, max_evals=3)
    a = tune(CH3, "nominal", spec, build)
    b = tune(CH3, "nominal", spec, build)
    assert [h["objective"] for h in a.history] == [h["objective"] for h in b.history]
    assert a.overrides == b.overrides and a.after == b.after
    assert a.check_after == b.check_after
    # the same draws for every candidate: the plants of the untuned and the tuned ensembles
    ens = a.ensembles
    assert (ens[("before", "in")].draws == ens[("after", "in")].draws).all()
    assert (ens[("before", "out")].draws == ens[("after", "out")].draws).all()
    assert not (ens[("before", "in")].draws == ens[("before", "out")].draws).all()


def test_execution_options_are_forwarded_when_run_montecarlo_has_them(monkeypatch, build):
    seen = {}

    def with_options(model, scenario, spec, out_dir, progress=None, *, workers=None,
                     scheduler=None):
        seen.update(workers=workers, scheduler=scheduler)
        return "ensemble"

    def without(model, scenario, spec, out_dir, progress=None):
        return "ensemble"
    model = smcgen.load_model(CH3)
    spec = TuneSpec(samples=2).mc(0)
    monkeypatch.setattr(tune_mod, "run_montecarlo", with_options)
    assert tune_mod.evaluate(model, "nominal", {}, spec, build, workers=3) == "ensemble"
    assert seen == {"workers": 3, "scheduler": None}
    tune_mod.evaluate(model, "nominal", {}, spec, build, scheduler="tcp://h:8786")
    assert seen == {"workers": None, "scheduler": "tcp://h:8786"}
    monkeypatch.setattr(tune_mod, "run_montecarlo", without)
    assert tune_mod.evaluate(model, "nominal", {}, spec, build) == "ensemble"
    with pytest.raises(ModelError, match="--workers is not available"):
        tune_mod.evaluate(model, "nominal", {}, spec, build, workers=2)


def test_tuned_text_appends_missing_keys_and_replaces_sliding_whole():
    text = (MODELS / "ex2_2_sopdt.yaml").read_text()
    over = {"sliding": {"c": [0.5, 1.0]}, "alpha": 0.2, "beta": 0.3}
    new = tuned_model_text(text, over, "ex2_2_sopdt.yaml")
    before, after = smcgen.load_model(MODELS / "ex2_2_sopdt.yaml"), load_model_text(new)
    assert thaw(after.controller) == merge_settings(before.controller, over)
    assert [ln for ln in text.splitlines() if ln.lstrip().startswith("#")] == \
        [ln for ln in new.splitlines() if ln.lstrip().startswith("#")]


def test_every_tunable_names_a_setting_of_its_scheme():
    for scheme in REGISTRY.values():
        fields = scheme.settings_class().json_schema()
        for tun in scheme.tunables:
            head, *rest = tun.path.split(".")
            assert head in fields, (scheme.name, tun.path)
            if rest and "properties" in fields[head]:
                assert rest[0] in fields[head]["properties"], (scheme.name, tun.path)
            assert 0 < tun.low < 1 < tun.high and tun.rule in ("scale", "roots")


@pytest.mark.parametrize("module", [tune_mod, rewrite, schemes])
def test_doctests(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and result.attempted >= 1
