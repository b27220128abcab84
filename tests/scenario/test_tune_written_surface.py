"""``smcgen tune``'s written surface: the tuned file, loaded again, has the surface
polynomial c_0..c_ρ of the candidate that was evaluated, equal to the one computed here from
the factors alone (roots scaled by the ``sliding.c`` factor, c_0 by the ``integral.gain``
one), whether the model derives the surface, writes ``sliding.c`` and ``integral.gain``, or
writes ``integral.c0``; the report's untuned ``integral.gain`` is the one the synthesis
resolves (``smcgen analyze``), the tuned one the written file's, the factor their ratio;
and the command-noise comparison warns when the tuned design chatters more.

The trial that found it: on a ρ = 2 column with a derived surface the report printed
``integral.gain: 0.0424 -> 0.0643 (x1.07)`` — 0.0424 was c_0/c_1 = λ λ_I/(λ + λ_I) of the
derived surface, not its λ_I = 0.0530, and 1.07 the search factor of integral.gain alone.
"""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS

from smcgen.ir import thaw
from smcgen.model.loader import load_model_text
from smcgen.model.rewrite import tuned_model_text
from smcgen.pipeline import synthesize
from smcgen.scenario.tune import (
    _candidate_model,
    active_tunables,
    candidate_overrides,
    command_noise,
    reported_tunables,
)
from smcgen.schemes import get_scheme

TANKS = MODELS / "tanks_rd3.yaml"          # ρ = 3, integral action, derived surface
#: non-trivial search factors; the roots and integral.gain ones move the surface
FACTORS = {"sliding.c": 1.7, "integral.gain": 0.6, "beta": 1.3, "gain.k0": 0.8,
           "gain.gamma": 2.1}
#: the variants of the model's controller section (None: as shipped, everything derived)
VARIANTS = {
    "derived": None,
    "written_gain": {"sliding": {"c": [0.003, 0.1]}, "integral": {"gain": 0.01}},
    "written_c0": {"sliding": {"c": [0.003, 0.1]}, "integral": {"c0": 2e-5}},
}


def _variant(name):
    text = TANKS.read_text(encoding="utf-8")
    if VARIANTS[name] is not None:
        text = tuned_model_text(text, VARIANTS[name], str(TANKS))
    return text, load_model_text(text, str(TANKS))


def _six(v: float) -> float:
    return float(f"{v:.6g}")              # the report's and the written file's digits


def _poly(law) -> list:
    """(c_0, c_1, ..., c_ρ) of a synthesized law's surface, as the C code uses it."""
    s = thaw(law.settings)
    return [float(s["integral"]["c0"])] + [float(v) for v in s["sliding"]["c"]]


def _expected(untuned: list, a_roots: float, a_int: float) -> list:
    """The tuned polynomial from the factors: every root × a_roots, then c_0 × a_int."""
    roots = np.roots(untuned[::-1]) * a_roots
    c = list(np.real(np.poly(roots))[::-1])         # monic: c_ρ = 1
    c[0] *= a_int
    return c


def _tune_inputs(model):
    law0 = synthesize(model)
    r0 = thaw(law0.settings)
    scheme = get_scheme(r0["scheme"])
    active, skipped = active_tunables(scheme, r0, thaw(model.controller), {})
    factors = [FACTORS[t.path] for t, _ in active]
    return law0, r0, active, factors


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_written_file_reproduces_the_evaluated_surface(variant):
    text, model = _variant(variant)
    law0, r0, active, factors = _tune_inputs(model)
    paths = [t.path for t, _ in active]
    assert "sliding.c" in paths
    assert ("integral.gain" in paths) == (variant != "written_c0")
    untuned = _poly(law0)
    if variant == "derived":
        # independently of the tuner: (s + λ)^2 (s + λ_I), λ = κ (derived κ = λ), λ_I the gain
        lam, lam_i = r0["gain"]["kappa"], r0["integral"]["gain"]
        np.testing.assert_allclose(untuned, np.poly([-lam, -lam, -lam_i])[::-1], rtol=1e-12)
    a_int = FACTORS["integral.gain"] if "integral.gain" in paths else 1.0
    want = _expected(untuned, FACTORS["sliding.c"], a_int)

    over = candidate_overrides(active, factors)
    # the candidate as tune evaluates it (the scenario's controller: override) ...
    cand = _candidate_model(model, "nominal", over)
    evaluated = synthesize(cand, thaw(cand.scenarios["nominal"]["controller"]))
    # ... and the tuned file, written and loaded again
    written = synthesize(load_model_text(tuned_model_text(text, over, str(TANKS)), str(TANKS)))
    assert _poly(written) == _poly(evaluated)                    # exactly the same design
    np.testing.assert_allclose(_poly(written), want, rtol=2e-5)  # 6 written digits
    # the other tunables, scaled by their own factor
    ws = thaw(written.settings)
    for path in ("beta", "gain.k0", "gain.gamma"):
        key = path.split(".")
        got = ws[key[0]] if len(key) == 1 else ws[key[0]][key[1]]
        ref = r0[key[0]] if len(key) == 1 else r0[key[0]][key[1]]
        assert got == pytest.approx(ref * FACTORS[path], rel=1e-5), path


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_report_gives_the_resolved_untuned_the_written_tuned_and_their_ratio(variant):
    text, model = _variant(variant)
    law0, r0, active, factors = _tune_inputs(model)
    over = candidate_overrides(active, factors)
    rows = {r["path"]: r for r in reported_tunables(active, factors, over, True)}
    back = thaw(load_model_text(tuned_model_text(text, over, str(TANKS)), str(TANKS)).controller)
    c = rows["sliding.c"]
    assert c["untuned"] == [_six(v) for v in r0["sliding"]["c"]]
    assert c["tuned"] == back["sliding"]["c"]
    assert c["factor"] == c["search_factor"] == FACTORS["sliding.c"]
    if variant == "written_c0":
        assert "integral.gain" not in rows
        assert back["integral"]["c0"] == pytest.approx(2e-5 * 1.7 ** 3, rel=1e-5)
        return
    g = rows["integral.gain"]
    assert g["untuned"] == _six(r0["integral"]["gain"])                      # analyze's λ_I
    assert g["tuned"] == back["integral"]["gain"]                            # the file's
    assert g["factor"] == pytest.approx(g["tuned"] / g["untuned"], rel=1e-12)
    assert g["search_factor"] == FACTORS["integral.gain"]
    # what the factor is made of: the roots' and its own, and the change of form c_0/(c_1 λ_I)
    # of a derived surface ((s + λ)^2 (s + λ_I) has c_0/c_1 = λ^2 λ_I/(λ^2 + 2 λ λ_I) < λ_I)
    p = _poly(law0)
    form = p[0] / p[1] / r0["integral"]["gain"]
    if variant == "derived":
        lam, lam_i = r0["gain"]["kappa"], r0["integral"]["gain"]
        assert form == pytest.approx(lam / (lam + 2 * lam_i), rel=1e-9)
        assert form < 0.9 and "from that form" in g["note"]
    else:
        assert form == pytest.approx(1.0, rel=1e-12)
        assert "from that form" not in g["note"]
    assert g["factor"] == pytest.approx(form * 1.7 * 0.6, rel=2e-5)
    # unchanged (the untuned design kept): tuned = untuned, every factor 1
    same = {r["path"]: r for r in reported_tunables(active, factors, over, False)}
    assert all(r["tuned"] == r["untuned"] and r["factor"] == 1.0 and r["note"] is None
               for r in same.values())


def test_command_noise_warns_when_the_tuned_design_chatters_more():
    model = load_model_text((MODELS / "cstr_unstable.yaml").read_text(encoding="utf-8"),
                            str(MODELS / "cstr_unstable.yaml"))
    law0 = synthesize(model)
    beta = thaw(law0.settings)["beta"]
    lo, hi = model.input_limits
    thin = synthesize(model, {"beta": 0.2 * beta})     # a 5 times stiffer layer
    wide = synthesize(model, {"beta": 2.0 * beta})
    cn = command_noise(law0, thin, "nominal")
    b, a = cn["untuned"], cn["tuned"]
    assert not b["chatters"] and a["chatters"]         # 7 % untuned (docs/tuning.md)
    for o in (b, a):
        assert o["share"] == pytest.approx(o["sigma_u"] / (0.5 * (hi - lo)), rel=2e-2)
    assert cn["ratio"] > 2 and "crosses the chatter threshold" in cn["warning"]
    # the other way round, and a quieter design: no warning
    assert command_noise(thin, law0, "nominal")["warning"] is None
    assert command_noise(law0, wide, "nominal")["warning"] is None
    # both above the threshold, the tuned one worse: still a warning
    thinner = synthesize(model, {"beta": 0.1 * beta})
    assert "chatters more" in command_noise(thin, thinner, "nominal")["warning"]


def test_tune_reports_the_command_noise_in_json_markdown_and_text(tmp_path):
    """A tiny tune of cstr_unstable (sensor_noise declared): the estimate of both designs in
    the JSON, the Markdown and the text; the tunables' rows with their search factor."""
    import json

    from smcgen.scenario.tune import TuneSpec, tune, write_tune_report
    from smcgen.sim.tune_report import tune_json, tune_markdown, tune_text
    res = tune(MODELS / "cstr_unstable.yaml", None,
               TuneSpec(samples=6, max_evals=3, spread=0.1), tmp_path / "build")
    cn = res.command_noise
    assert cn is not None and cn["untuned"]["share"] == pytest.approx(0.07, abs=0.005)
    obj = json.loads(json.dumps(tune_json(res, tmp_path / "t.yaml"), allow_nan=False))
    assert obj["command_noise"] == cn
    assert all({"search_factor", "note"} <= set(t) for t in obj["tunables"])
    md = tune_markdown(res, tmp_path / "t.yaml")
    assert f"{100 * cn['untuned']['share']:.3g} → {100 * cn['tuned']['share']:.3g} %" in md
    text = tune_text(res, [tmp_path / "t.yaml"])
    assert "command noise (sensor_noise, linear estimate): sigma_u" in text
    assert text.endswith(f"wrote {tmp_path / 't.yaml'}")
    files = write_tune_report(res, tmp_path / "rep", tmp_path / "rep" / "t.yaml")
    assert len(files) == 4
    # no sensor_noise: no estimate (ch3_cstr)
    ch3 = synthesize(load_model_text((MODELS / "ch3_cstr.yaml").read_text(encoding="utf-8")))
    assert command_noise(ch3, ch3, "nominal") is None
