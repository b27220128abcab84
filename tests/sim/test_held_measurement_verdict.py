"""A verdict says when the controller held its command on a rejected measurement.

The generated step rejects a measurement outside its window (the region widened by its
width on each side, decision 56) and holds its last command (status bit 1). A process upset
that takes a state there is held as a sensor fault would be; the verdict only said which
state left its region. cstr_unstable with a +120 K/min heat release from t = 1 min: T
passes 380 K, the top of its window [340 − 20, 360 + 20], and the verdict now names the
hold, its start, its length (the samples with bit 1 × T_s) and T's value there.
"""
from __future__ import annotations

import re

import numpy as np
from conftest import MODELS

from smcgen.model import load_model_text
from smcgen.scenario.run import simulate


def test_the_verdict_names_the_hold(tmp_path):
    text = (MODELS / "cstr_unstable.yaml").read_text().replace(
        "scenarios:\n", "scenarios:\n  upset:\n    title: heat release\n    horizon: 4\n"
        "    disturbances:\n      - {state: T, value: 120.0, from: 1.0}\n", 1)
    model = load_model_text(text, str(tmp_path / "upset.yaml"))
    res, met, _ = simulate(model, "upset", tmp_path / "b")["upset"]
    held = np.nonzero(np.asarray(res.status) & 1)[0]
    assert held.size > 0
    v = met["verdict"]
    assert "held its command for " f"{held.size * res.sample_time:.4g} min" in v
    assert f"from t = {res.t[held[0]]:.4g} min" in v
    m = re.search(r"T = ([0-9.]+) outside its window \[320, 380\]", v)
    assert m is not None and float(m.group(1)) > 380.0
    assert not met["settled"]
