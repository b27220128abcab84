"""The derivation report (``smcgen report``, smcgen/scenario/derivation.py, docs/report.md).

- every section is there for a model of each kind of scheme: adaptive_smc (cstr_unstable),
  seom_smc (ch4_vdv_nonisothermal), nmp_smc (chemostat_nmp), a linear scheme (ex2_1_fopdt),
  smc_nfc with a sliding observer (ch5_cstr);
- every number in a table is the run's: parsed back from the HTML and the Markdown and
  compared with ``analysis_json`` and ``law.settings`` under the JSON path the row names;
- the bounds say how they were found: given, sampled (the sliding condition checked by
  sampling) or certified (with the sampled value and the gap);
- user text is escaped; Markdown has ``$`` math, HTML only MathML Core elements; large
  expressions are summarized; the report is byte-for-byte deterministic (no timestamps);
- the HTML opens in headless Chromium without console errors, its MathML is in the DOM and
  the screenshot is a real image (skipped when /usr/bin/chromium is absent).
"""
from __future__ import annotations

import functools
import html
import re
import shutil
import subprocess

import pytest
import sympy as sp
from conftest import MODELS

import smcgen
from smcgen.ir import thaw
from smcgen.pipeline import analysis_json
from smcgen.scenario.derivation import SECTIONS, derivation_report, flatten, write_derivation_report
from smcgen.scenario.document import MATHML_CORE, MAX_OPS, Math, mathml_core

MODELS_BY_SCHEME = {"adaptive_smc": "cstr_unstable", "seom_smc": "ch4_vdv_nonisothermal",
                    "nmp_smc": "chemostat_nmp", "fopdt_smc": "ex2_1_fopdt",
                    "smc_nfc": "ch5_cstr"}      # ch5_cstr: the one with a sliding observer
CHROMIUM = "/usr/bin/chromium"
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?(?:[-+](?:\d+\.?\d*)(?:e[-+]?\d+)?i)?")


@functools.cache
def _report(name: str, fmt: str) -> str:
    text, pngs = derivation_report(smcgen.load_model(MODELS / f"{name}.yaml"), fmt,
                                   "unused-build", scenarios=())
    assert pngs == {}
    return text


@functools.cache
def _truth(name: str) -> dict:
    """``{JSON path: value}`` of the run: the analysis JSON and the resolved settings."""
    an = smcgen.analyze(smcgen.load_model(MODELS / f"{name}.yaml"))
    aj = analysis_json(an)
    out = flatten({k: v for k, v in aj.items() if k not in ("controller", "notes")})
    settings = thaw(smcgen.synthesize(an).settings)
    out.update(flatten({"controller": {"settings": settings}}))
    return out


def _numbers(text: str) -> list:
    out = []
    for tok in NUMBER.findall(text):
        out.append(complex(tok.replace("i", "j")) if tok.endswith("i") else float(tok))
    return out


def _rows_html(text: str) -> dict:
    rows = re.findall(r'<tr data-key="([^"]+)">(.*?)</tr>', text)
    # the value is the 3rd cell (the settings table has a 4th, the unit)
    return {html.unescape(k): html.unescape(re.findall(r"<td>(.*?)</td>", r)[2])
            for k, r in rows}


def _rows_md(text: str) -> dict:
    """The key/value tables of the Markdown: ``| quantity | JSON path | value |`` (the
    settings table adds ``| unit |``)."""
    out = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if (len(cells) == 3 or len(cells) == 4 and cells[1].startswith("controller.")) \
                and re.fullmatch(r"[A-Za-z_][\w.]*", cells[1]) and cells[1] != "JSON path":
            out[cells[1]] = cells[2]
    return out


def _as_list(v) -> list:
    v = v if isinstance(v, list) else [v]
    return [complex(e) if isinstance(e, complex) else float(e) for e in v]


@pytest.mark.parametrize("fmt", ["html", "md"])
@pytest.mark.parametrize("scheme", list(MODELS_BY_SCHEME))
def test_every_section_is_present(scheme, fmt):
    text = _report(MODELS_BY_SCHEME[scheme], fmt)
    for anchor in SECTIONS:
        if fmt == "html":
            assert f'<h2 id="{anchor}">' in text, anchor
    assert text.count("<h2 " if fmt == "html" else "\n## ") == len(SECTIONS)
    assert scheme in text


@pytest.mark.parametrize("fmt", ["html", "md"])
@pytest.mark.parametrize("scheme", list(MODELS_BY_SCHEME))
def test_every_number_is_the_runs(scheme, fmt):
    name = MODELS_BY_SCHEME[scheme]
    text = _report(name, fmt)
    rows = _rows_html(text) if fmt == "html" else _rows_md(text)
    truth = _truth(name)
    must = ["controller.settings.sample_time", "controller.settings.sliding.c",
            "controller.settings.beta"]
    if scheme != "fopdt_smc":
        must += ["relative_degree", "linearization.poles", "controller.settings.bounds.f_max",
                 "controller.settings.bounds.b_min", "controller.settings.gain.k0"]
    if scheme in ("seom_smc", "nmp_smc"):
        must += ["seom.epsilon", "seom.psi_zero_polynomials.1"]
    if scheme == "nmp_smc":
        must += ["controller.settings.nmp.epsilon", "controller.settings.nmp.outer_gain"]
    if scheme == "smc_nfc":
        must = [m for m in must if ".bounds." not in m and ".gain." not in m and m != \
                "controller.settings.beta"] + ["observer.poles", "observer.gains.x2"]
    assert set(must) <= set(rows), set(must) - set(rows)
    _check_rows(rows, truth)


def _check_rows(rows: dict, truth: dict) -> None:
    for key, cell in rows.items():
        if key.startswith("operating_point."):     # the model section's table: 3rd column
            continue
        want = _as_list(truth[key])
        got = _numbers(cell)
        assert len(got) == len(want), (key, cell, want)
        for g, w in zip(got, want):
            assert abs(g - w) <= 1e-7 * max(1.0, abs(w)), (key, cell, want)


def test_certified_bounds_are_given_with_their_gap(tmp_path):
    text = (MODELS / "cstr_unstable.yaml").read_text()
    p = tmp_path / "cstr_certified.yaml"
    p.write_text(text.replace("  scheme: adaptive_smc\n", "  scheme: adaptive_smc\n"
                              "  bounds: certified\n", 1))
    model = smcgen.load_model(p)
    md, _ = derivation_report(model, "md", tmp_path / "b", scenarios=())
    settings = thaw(smcgen.synthesize(model).settings)
    cert = settings["bounds"]["certified"]
    for q in ("f_max", "b_min"):
        assert f"{q} ({'3.16' if q == 'f_max' else '3.17'}) = {settings['bounds'][q]:.8g}: " \
               f"guaranteed" in md
        assert f"sampled value {cert[q]['sampled']:.8g}, gap {cert[q]['gap']:.4g}" in md
    assert "checked over the uncertain box by sampling" not in md
    rows = _rows_md(md)
    assert "controller.settings.bounds.certified.f_max.gap" in rows
    _check_rows(rows, flatten({"controller": {"settings": settings}}) | flatten(
        {k: v for k, v in analysis_json(smcgen.analyze(model)).items()
         if k not in ("controller", "notes")}))


def test_the_operating_point_is_the_runs():
    text = _report("cstr_unstable", "html")
    truth = _truth("cstr_unstable")
    for s in ("CA", "T", "Tc"):
        row = re.search(rf'<tr data-key="operating_point.{s}">(.*?)</tr>', text).group(1)
        cell = re.findall(r"<td>(.*?)</td>", row)[2]
        assert float(cell) == pytest.approx(truth[f"operating_point.{s}"], rel=1e-8)


def test_bounds_say_how_they_were_found():
    text = _report("cstr_unstable", "md")      # bounds: auto
    f_max = _truth("cstr_unstable")["controller.settings.bounds.f_max"]
    assert f"f_max (3.16) = {f_max:.8g}: sup |Δb − Δa b/a| sampled" in text
    assert "checked over the uncertain box by sampling" in text
    given = _report("ch4_vdv_nonisothermal", "md")     # bounds: {f_max: 7.0, b_min: 0.3}
    assert "f_max (3.16) = 7: given in the model file" in given


def test_user_text_is_escaped_in_html(tmp_path):
    text = (MODELS / "ex2_1_fopdt.yaml").read_text()
    p = tmp_path / "evil.yaml"
    p.write_text(text.replace("title: FOPDT process (thesis Example 2.1)",
                              'title: "<script>alert(1)</script> & co"', 1))
    out, _ = derivation_report(smcgen.load_model(p), "html", tmp_path / "b", scenarios=())
    assert "<script" not in out
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in out


def test_markdown_has_dollar_math_and_no_mathml():
    text = _report("ch4_vdv_nonisothermal", "md")
    assert "$$\nL_f^{0} h = " in text
    assert r"$$" in text and r"\tilde Q_{1}(s) = " in text
    assert "<math" not in text


def test_html_has_only_mathml_core_elements():
    for name in MODELS_BY_SCHEME.values():
        text = _report(name, "html")
        assert "<math" in text
        for body in re.findall(r"<math[^>]*>(.*?)</math>", text, re.S):
            tags = set(re.findall(r"</?([a-zA-Z][\w-]*)", body))
            assert tags <= MATHML_CORE, tags - MATHML_CORE
        # no named character references a parser might not know
        names = set(re.findall(r"&([A-Za-z]+);", text)) - {"amp", "lt", "gt", "quot"}
        assert not names, names


def test_deprecated_mfenced_is_rewritten():
    from smcgen.scenario.document import _unfence
    got = _unfence('<mfenced open="[" close="]"><mi>x</mi></mfenced><mfenced><mn>1</mn>'
                   "</mfenced>")
    assert got == "<mrow><mo>[</mo><mi>x</mi><mo>]</mo></mrow><mrow><mo>(</mo><mn>1</mn>" \
                  "<mo>)</mo></mrow>"
    assert "&#x2062;" in mathml_core(sp.Symbol("a") * sp.Symbol("b"))   # InvisibleTimes


def test_large_expressions_are_summarized():
    x = sp.Symbol("x")
    big = sum(sp.sin(k * x) ** k for k in range(1, 80))
    n = int(sp.count_ops(big))
    assert n > MAX_OPS
    m = Math(("<mi>q</mi>", "q"), big)
    assert f"expression of {n} operations" in m.html()
    assert f"expression of {n} operations" in m.markdown()
    assert "sin" not in m.html() and "sin" not in m.markdown()


def test_report_is_deterministic_with_plots(tmp_path):
    model = smcgen.load_model(MODELS / "ex2_1_fopdt.yaml")
    a = derivation_report(model, "html", tmp_path / "b", scenarios=["nominal"])
    b = derivation_report(model, "html", tmp_path / "b", scenarios=["nominal"])
    assert a == b
    text, pngs = a
    assert list(pngs) == ["fig2_2.png"] and 'src="fig2_2.png"' in text
    assert "Thesis Fig. 2.2" in text
    assert not re.search(r"20\d\d-\d\d-\d\d", text)       # no date anywhere


def _chromium(tmp_path, url: str, *extra) -> subprocess.CompletedProcess:
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr",
         "--v=0", *extra, url], capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(shutil.which(CHROMIUM) is None,
                    reason=f"{CHROMIUM} is not installed (apt-get install chromium; .ci/run "
                           "installs it): the report's browser check needs a real browser")
def test_html_report_renders_in_headless_chromium(tmp_path):
    out = tmp_path / "derivation"
    files = write_derivation_report(smcgen.load_model(MODELS / "cstr_unstable.yaml"), out,
                                    "html", scenarios=["nominal"])
    assert {f.name for f in files} == {"report.html", "nominal.png"}
    url = (out / "report.html").as_uri()
    shot = tmp_path / "shot.png"
    run = _chromium(tmp_path, url, f"--screenshot={shot}", "--window-size=1280,4000")
    assert run.returncode == 0, run.stderr[-2000:]
    console = [line for line in run.stderr.splitlines()
               if "CONSOLE" in line or "Uncaught" in line or "Failed to load resource" in line]
    assert not console, console
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1280, 4000)
    dom = _chromium(tmp_path, url, "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    source = (out / "report.html").read_text()
    # the parser kept every formula as MathML (an unknown element would become HTML)
    assert dom.stdout.count("<math ") == source.count("<math ") > 10
    for tag in ("mfrac", "msubsup", "mtable"):
        assert f"<{tag}>" in dom.stdout
    assert '<img src="nominal.png"' in dom.stdout


SHIPPED = sorted(p.stem for p in MODELS.glob("*.yaml"))


def _first_closed_loop(name: str) -> str:
    model = smcgen.load_model(MODELS / f"{name}.yaml")
    return next(s for s, sc in model.scenarios.items() if not sc.get("open_loop"))


@pytest.mark.parametrize("name", SHIPPED)
def test_report_of_every_shipped_model_equals_analyze_and_simulate_json(name, tmp_path,
                                                                        capsys):
    """``smcgen report`` of every shipped model, with one closed-loop scenario: its law and
    analysis numbers equal ``smcgen analyze --json`` (and the resolved settings), and its
    metrics row equals ``smcgen simulate --json`` of the same scenario to the 4 significant
    digits the table prints (relative 5e-4)."""
    import json

    from smcgen.cli import main
    from smcgen.sim.report import METRIC_KEYS
    scenario = _first_closed_loop(name)
    out = tmp_path / "rep"
    assert main(["report", str(MODELS / f"{name}.yaml"), "--out", str(out),
                 "--scenario", scenario]) == 0
    text = (out / "report.html").read_text()
    for anchor in SECTIONS:
        assert f'<h2 id="{anchor}">' in text, anchor
    capsys.readouterr()
    assert main(["analyze", str(MODELS / f"{name}.yaml"), "--json"]) == 0
    aj = json.loads(capsys.readouterr().out)
    truth = flatten({k: v for k, v in aj.items() if k not in ("controller", "notes")})
    truth.update(_truth(name))            # the resolved settings (the report's law table)
    rows = _rows_html(text)
    assert rows
    _check_rows(rows, truth)
    assert main(["simulate", str(MODELS / f"{name}.yaml"), "--scenario", scenario, "--json",
                 "--out", str(tmp_path / "sim")]) == 0
    run = json.loads(capsys.readouterr().out)["scenarios"][scenario]
    sim = run["controller"]
    row = re.search(rf"<tr><td>{re.escape(scenario)}</td><td>[^<]*</td>(.*?)</tr>", text)
    assert row is not None
    cells = [html.unescape(c) for c in re.findall(r"<td>(.*?)</td>", row.group(1))]
    for key, cell in zip(METRIC_KEYS, cells):
        want = sim[key]
        if want is None:
            assert cell == "—", (key, cell)
        else:
            assert float(cell) == pytest.approx(want, rel=5e-4, abs=1e-12), (key, cell, want)
    assert int(cells[len(METRIC_KEYS)]) == sim["status_flags"]
    assert cells[len(METRIC_KEYS) + 1] == ("yes" if sim["settled"] else "no")
    assert cells[len(METRIC_KEYS) + 2] == run["verdict"]
