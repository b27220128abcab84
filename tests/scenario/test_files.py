"""Files smcgen writes outside the C build (smcgen.files, docs/files.md): atomic
replacement that never follows a link, whole reports or none, literal user text in
plots, safe bounded file names, and Ctrl-C."""
from __future__ import annotations

import doctest
import json
import os
import re
import signal

import numpy as np
import pytest
from conftest import MODELS

import smcgen.files as files
from smcgen.cli import main
from smcgen.files import Staged, atomic_write_text, safe_filename, unique_filenames
from smcgen.model import load_model
from smcgen.sim import report
from smcgen.sim.closed_loop import SimResult
from smcgen.sim.metrics import metrics
from smcgen.sim.report import write_report

WEIRD = "$x$ and $ \\frac{ 50 % | ^_^"      # mathtext specials, an odd $, a table bar


def _temps(folder):
    return [p for p in folder.rglob("*") if p.name.endswith(files.TEMP_SUFFIX)]


def _result(seed=0, n=200):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n)
    y = 0.5 * (1 - np.exp(-t)) + 1e-3 * rng.standard_normal(n)
    return SimResult(t=t, x=y[:, None], y=y, u=np.tanh(0.5 - y), r=np.full(n, 0.5),
                     status=np.zeros(n, np.int32), delta=0.5 - y, k_hat=np.zeros(n),
                     sample_time=t[1] - t[0], u_limits=(-1.0, 1.0))


def _report(out, names, *, title="a model", figure=None, scenario_title=None):
    """write_report of synthetic runs (no C build) for scenarios ``names``."""
    scenarios = {n: ({"figure": figure} if figure else {})
                 | ({"title": scenario_title} if scenario_title else {}) for n in names}
    results = {}
    for k, n in enumerate(names):
        res = _result(k)
        results[n] = (res, metrics(res), {"scheme": "fopdt_smc"})
    return write_report(out, title=title, time_unit="min", output="y", input_name="u",
                        input_op=0.0, results=results, scenarios=scenarios)


def test_doctests():
    result = doctest.testmod(files, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0


# --- the helper ---------------------------------------------------------------------

def test_a_link_at_the_target_is_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.md").symlink_to(victim)
    atomic_write_text(out / "metrics.md", "new\n")
    assert victim.read_text() == "keep me"
    assert not (out / "metrics.md").is_symlink()
    assert (out / "metrics.md").read_text() == "new\n"
    assert oct((out / "metrics.md").stat().st_mode & 0o777) == oct(0o644)


def test_a_dangling_link_is_replaced_and_nothing_created_at_its_target(tmp_path):
    (tmp_path / "f.png").symlink_to(tmp_path / "elsewhere")
    atomic_write_text(tmp_path / "f.png", "x")
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "f.png").is_symlink()


def test_a_link_to_a_folder_is_replaced_and_the_folder_untouched(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "inside").write_text("keep me")
    (tmp_path / "f.png").symlink_to(tmp_path / "d")
    atomic_write_text(tmp_path / "f.png", "x")
    assert (tmp_path / "f.png").read_text() == "x"
    assert [q.name for q in (tmp_path / "d").iterdir()] == ["inside"]


def test_a_failure_while_staging_leaves_every_target_as_it_was(tmp_path, monkeypatch):
    (tmp_path / "a").write_text("old a")
    st = Staged()
    st.add(tmp_path / "a", "new a")
    st.add(tmp_path / "b", "new b")
    real = files._temp_beside
    calls = []

    def second_fails(target, data):
        calls.append(target)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(target, data)
    monkeypatch.setattr(files, "_temp_beside", second_fails)
    with pytest.raises(OSError):
        st.commit()
    assert (tmp_path / "a").read_text() == "old a" and not (tmp_path / "b").exists()
    assert _temps(tmp_path) == []


def test_a_failed_commit_removes_the_folders_it_made(tmp_path, monkeypatch):
    def full(target, data):
        raise OSError(28, "No space left on device", str(target))
    monkeypatch.setattr(files, "_temp_beside", full)
    st = Staged()
    st.add(tmp_path / "reports" / "m" / "metrics.md", "x")
    with pytest.raises(OSError):
        st.commit()
    assert list(tmp_path.iterdir()) == []


def test_a_missing_folder_is_an_error_naming_it(tmp_path):
    with pytest.raises(FileNotFoundError) as exc:
        atomic_write_text(tmp_path / "nope" / "m.yaml", "x")
    assert exc.value.filename == str(tmp_path / "nope") and not (tmp_path / "nope").exists()


def test_a_folder_in_the_way_fails_before_any_rename(tmp_path):
    (tmp_path / "b").mkdir()
    st = Staged()
    st.add(tmp_path / "a", "a")
    st.add(tmp_path / "b", "b")
    with pytest.raises(IsADirectoryError):
        st.commit()
    assert not (tmp_path / "a").exists() and _temps(tmp_path) == []


def test_names_are_safe_bounded_and_distinct():
    assert safe_filename("nominal", ".png") == "nominal.png"
    assert safe_filename("../../etc/passwd") == "etc_passwd"
    assert safe_filename("$$$") == "unnamed"
    long_a, long_b = "a" * 300, "a" * 299 + "b"
    na, nb = safe_filename(long_a, ".png"), safe_filename(long_b, ".png")
    assert na != nb and len(na.encode()) <= 100 and len(nb.encode()) <= 100
    assert safe_filename("ü" * 200, ".png") == "unnamed.png"     # ASCII only
    u = unique_filenames({1: "A b", 2: "a_b", 3: "c"}, ".png")
    assert u[3] == "c.png" and u[1] != u[2] and all(n.endswith(".png") for n in u.values())
    for n in u.values():
        assert set(n[:-4]) <= set("abcdefghijklmnopqrstuvwxyz0123456789_-")


# --- reports ------------------------------------------------------------------------

def test_links_in_the_report_folder_are_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim"
    victim.write_bytes(b"precious")
    out = tmp_path / "rep"
    out.mkdir()
    for name in ("metrics.json", "metrics.md", "fig3_2.png"):
        (out / name).symlink_to(victim)
    rep = _report(out, ["nominal"], figure="3.2")
    assert victim.read_bytes() == b"precious"
    assert {p.name for p in rep["files"]} == {"metrics.json", "metrics.md", "fig3_2.png"}
    for p in rep["files"]:
        assert not p.is_symlink() and p.stat().st_size > 0
    assert (out / "fig3_2.png").read_bytes()[:4] == b"\x89PNG"


def test_user_text_with_dollars_is_shown_literally(tmp_path):
    rep = _report(tmp_path / "r", [WEIRD, "plain"], title=f"model {WEIRD}",
                  scenario_title=WEIRD)
    assert len(rep["files"]) == 4                     # two metrics files, two figures
    for p in rep["files"]:
        assert p.is_file() and p.stat().st_size > 0
    rows = (tmp_path / "r" / "metrics.md").read_text().splitlines()[2:5]
    assert WEIRD.replace("|", "\\|") in rows[2]        # the bar does not split the table
    assert len({len(re.split(r"(?<!\\)\|", row)) for row in rows}) == 1


def test_a_figure_title_with_dollars(tmp_path):
    rep = _report(tmp_path / "r", ["nominal"], figure="$2.2$", title="cost in $")
    names = {p.name for p in rep["files"]}
    assert "fig2_2.png" in names


def test_a_300_character_scenario_name(tmp_path):
    a, b = "s" * 300, "s" * 299 + "t"
    rep = _report(tmp_path / "r", [a, b])
    pngs = [p for p in rep["files"] if p.suffix == ".png"]
    assert len(pngs) == 2 and pngs[0] != pngs[1]
    assert all(len(p.name.encode()) <= 100 and p.is_file() for p in pngs)
    assert set(json.loads((tmp_path / "r" / "metrics.json").read_text())["scenarios"]) == {a, b}


def test_scenario_and_figure_names_that_collide_get_distinct_files(tmp_path):
    scenarios = {"a": {"figure": "3.2"}, "fig3_2": {}, "Fig3.2": {}}
    results = {n: (r := _result(k), metrics(r), {}) for k, n in enumerate(scenarios)}
    rep = write_report(tmp_path, title="m", time_unit="s", output="y", input_name="u",
                       input_op=0.0, results=results, scenarios=scenarios)
    pngs = {p.name for p in rep["files"] if p.suffix == ".png"}
    assert len(pngs) == 3


def test_a_failure_midway_leaves_no_report_and_no_temporaries(tmp_path, monkeypatch):
    real = report.scenario_png
    calls = []

    def second_fails(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("injected")
        return real(*args, **kw)
    monkeypatch.setattr(report, "scenario_png", second_fails)
    with pytest.raises(RuntimeError, match="injected"):
        _report(tmp_path / "r", ["one", "two"])
    assert not (tmp_path / "r").exists()


def test_a_failure_midway_leaves_the_previous_report(tmp_path, monkeypatch):
    out = tmp_path / "r"
    _report(out, ["one", "two"])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = report.scenario_png
    calls = []

    def second_fails(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("injected")
        return real(*args, **kw)
    monkeypatch.setattr(report, "scenario_png", second_fails)
    with pytest.raises(RuntimeError):
        _report(out, ["one", "two"], title="another title")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _temps(tmp_path) == []


# --- the command line ---------------------------------------------------------------

@pytest.fixture()
def fake_simulate(monkeypatch):
    """``smcgen simulate`` of ex2_1_fopdt with synthetic runs instead of the C build."""
    import smcgen.scenario

    def simulate(model, scenario=None, out_dir="build", controller="runner"):
        names = [scenario] if scenario else list(model.scenarios)
        out = {}
        for k, n in enumerate(names):
            res = _result(k)
            out[n] = (res, metrics(res), {"scheme": "fopdt_smc"})
        return out
    monkeypatch.setattr(smcgen.scenario, "simulate", simulate)
    return MODELS / "ex2_1_fopdt.yaml"


def _interrupt(*args, **kw):
    raise KeyboardInterrupt


def test_ctrl_c_while_plotting_exits_130_with_one_line(fake_simulate, tmp_path, monkeypatch,
                                                       capsys):
    monkeypatch.setattr(report, "scenario_png", _interrupt)
    code = main(["simulate", str(fake_simulate), "--out", str(tmp_path / "r")])
    _, err = capsys.readouterr()
    assert code == 130 and err == "smcgen: interrupted\n"
    assert not (tmp_path / "r").exists() and _temps(tmp_path) == []


def test_ctrl_c_while_renaming_removes_the_temporaries(fake_simulate, tmp_path, monkeypatch,
                                                       capsys):
    monkeypatch.setattr(files.os, "replace", _interrupt)
    code = main(["simulate", str(fake_simulate), "--out", str(tmp_path / "r")])
    _, err = capsys.readouterr()
    assert code == 130 and err == "smcgen: interrupted\n"
    assert _temps(tmp_path) == [] and not (tmp_path / "r").exists()


def test_a_real_sigint_during_the_renames_finishes_the_report_first(fake_simulate, tmp_path,
                                                                    monkeypatch, capsys):
    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)      # Ctrl-C between two renames
        real(src, dst)
    monkeypatch.setattr(files.os, "replace", replace)
    code = main(["simulate", str(fake_simulate), "--out", str(tmp_path / "r")])
    _, err = capsys.readouterr()
    assert code == 130 and err == "smcgen: interrupted\n"
    assert len(calls) == 4                            # every file of the report renamed
    assert {p.name for p in (tmp_path / "r").iterdir()} == {
        "metrics.json", "metrics.md", "fig2_2.png", "fig2_3.png"}
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_simulate_replaces_a_link_and_prints_the_files(fake_simulate, tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    out = tmp_path / "r"
    out.mkdir()
    (out / "fig2_2.png").symlink_to(victim)
    code = main(["simulate", str(fake_simulate), "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 0, err
    assert victim.read_text() == "keep me" and not (out / "fig2_2.png").is_symlink()
    assert f"wrote {out / 'fig2_2.png'}" in text


def test_identify_writes_both_files_through_no_link(tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    (tmp_path / "fit.png").symlink_to(victim)
    (tmp_path / "m.yaml").symlink_to(victim)
    code = main(["identify", str(MODELS / "ex2_1_fopdt.yaml"), "--model", "fopdt",
                 "--out", str(tmp_path / "m.yaml"), "--plot", str(tmp_path / "fit.png")])
    assert code == 0, capsys.readouterr().err
    assert victim.read_text() == "keep me"
    assert (tmp_path / "fit.png").read_bytes()[:4] == b"\x89PNG"
    assert load_model(tmp_path / "m.yaml").controller["scheme"] == "fopdt_smc"
    assert _temps(tmp_path) == []


def test_identify_interrupted_writes_neither_file(tmp_path, monkeypatch, capsys):
    import smcgen.model.identify as ident
    monkeypatch.setattr(ident, "plot_fit", _interrupt)
    code = main(["identify", str(MODELS / "ex2_1_fopdt.yaml"), "--model", "fopdt",
                 "--out", str(tmp_path / "m.yaml"), "--plot", str(tmp_path / "fit.png")])
    assert code == 130 and capsys.readouterr().err == "smcgen: interrupted\n"
    assert list(tmp_path.iterdir()) == []


def test_identify_out_and_plot_the_same_file_is_a_usage_error(tmp_path, capsys):
    code = main(["identify", str(MODELS / "ex2_1_fopdt.yaml"), "--out", str(tmp_path / "x"),
                 "--plot", str(tmp_path / "x")])
    assert code == 2 and "give two files" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_identify_into_a_missing_folder_exits_1_naming_it(tmp_path, capsys):
    code = main(["identify", str(MODELS / "ex2_1_fopdt.yaml"), "--model", "fopdt",
                 "--out", str(tmp_path / "nope" / "m.yaml")])
    err = capsys.readouterr().err
    assert code == 1 and f"cannot write or read {tmp_path / 'nope'}" in err
    assert err.count("\n") == 1 and list(tmp_path.iterdir()) == []


def test_identify_plot_title_from_a_file_name_with_dollars(tmp_path, capsys):
    src = tmp_path / "cost $x$ and $.yaml"
    src.write_text((MODELS / "ex2_1_fopdt.yaml").read_text())
    code = main(["identify", str(src), "--model", "fopdt", "--plot", str(tmp_path / "f.png")])
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_simulate_end_to_end_with_awkward_names(tmp_path, capsys):
    """The probe of issue #9: a `$` title and a 300-character scenario name, real build."""
    text = (MODELS / "ex2_1_fopdt.yaml").read_text()
    text = text.replace("title: FOPDT process (thesis Example 2.1)",
                        "title: 'cost $x$ and $\\frac'")
    text = text.replace("  nominal:\n    title: nominal plant\n    figure: \"2.2\"\n",
                        f"  {'n' * 300}:\n    title: '$x$ and $'\n")
    p = tmp_path / "m.yaml"
    p.write_text(text)
    code = main(["simulate", str(p), "--out", str(tmp_path / "r")])
    assert code == 0, capsys.readouterr().err
    names = sorted(q.name for q in (tmp_path / "r").iterdir() if q.is_file())
    assert len(names) == 4 and all(len(n.encode()) <= 100 for n in names)


def test_ctrl_c_of_a_running_command(tmp_path):
    """A real SIGINT to a running `smcgen montecarlo`: one line, status 130, no report and
    no temporary file anywhere under the output folder (the C build's included)."""
    import subprocess
    import sys
    import time
    out = tmp_path / "mc"
    proc = subprocess.Popen([sys.executable, "-m", "smcgen.cli", "montecarlo",
                             str(MODELS / "ex2_1_fopdt.yaml"), "--samples", "10000000",
                             "--no-progress", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (out / "build").exists():           # main() is running
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.02)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert stderr == "smcgen: interrupted\n" and stdout == ""
    assert not (out / "montecarlo.json").exists()
    # hidden files but the build's lock files (kept on purpose) are temporaries
    assert [p for p in out.rglob(".*") if p.suffix != ".lock"] == []


def test_an_ignored_sigint_stays_ignored_while_a_report_is_written(tmp_path, monkeypatch):
    real = os.replace

    def replace(src, dst):
        os.kill(os.getpid(), signal.SIGINT)
        real(src, dst)
    monkeypatch.setattr(files.os, "replace", replace)
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)   # as for a job started with `&`
    try:
        rep = _report(tmp_path / "r", ["one"])
    finally:
        signal.signal(signal.SIGINT, old)
    assert all(p.is_file() for p in rep["files"])


def test_montecarlo_report_with_dollars_replaces_a_link(tmp_path, capsys):
    text = (MODELS / "ex2_1_fopdt.yaml").read_text().replace(
        "title: FOPDT process (thesis Example 2.1)", "title: 'cost $x$ and $\\frac'").replace(
        "time_unit: min", "time_unit: '$ per min'")
    p = tmp_path / "m.yaml"
    p.write_text(text)
    victim = tmp_path / "victim"
    victim.write_text("keep me")
    out = tmp_path / "mc"
    out.mkdir()
    (out / "montecarlo.png").symlink_to(victim)
    code = main(["montecarlo", str(p), "--samples", "8", "--no-progress", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert victim.read_text() == "keep me"
    assert (out / "montecarlo.png").read_bytes()[:4] == b"\x89PNG"
    assert "cost $x$ and $\\frac" in (out / "montecarlo.md").read_text()
    assert _temps(tmp_path) == []


def test_scenarios_of_one_figure_with_the_same_title_are_both_drawn(tmp_path, monkeypatch):
    seen = []
    real = report.scenario_png

    def spy(runs, **kw):
        seen.append(list(runs))
        return real(runs, **kw)
    monkeypatch.setattr(report, "scenario_png", spy)
    _report(tmp_path, ["a", "b"], figure="3.2", scenario_title="same")
    assert seen == [["same", "same (b)"]]
