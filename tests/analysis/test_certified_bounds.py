"""``bounds: certified``: guaranteed f_max (3.16) and b_min (3.17) by interval branch and bound.

- the interval enclosure holds: for random boxes and random points inside them, the value
  of an expression (exp, log, sqrt, powers, division, tanh, abs, max) is inside the
  enclosure over the box, and |value| below the branch-and-bound bound (hypothesis);
- on a small two-state nonlinear reactor, the certified f_max is >= the sampled one and
  within a stated factor of a dense 400 × 400 grid maximum; the certified b_min is <= the
  sampled one and within the factor of the grid minimum;
- a narrow spike of Δa/a that 4000 samples miss: the sampled b_min looks safe, the
  certified one is <= 0 and compiling the model is a SynthesisError naming b_min;
- a model with ``bounds: certified`` compiles end to end (``smcgen compile``), and
  ``analyze --json`` reports the certified bound beside the sampled one.
"""
from __future__ import annotations

import json
from itertools import product

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smcgen.analysis.bounds import b_min, f_max
from smcgen.analysis.intervals import interval, sup_abs
from smcgen.cli import main
from smcgen.model import load_model_text
from smcgen.pipeline import analyze, synthesize

X, Y = sp.symbols("x y")

#: expressions over x in [-2, 2], y in [0.1, 3] (where y is the argument of log/sqrt/powers)
EXPRESSIONS = [
    sp.exp(X) * Y - X**3,
    sp.log(Y) + sp.sqrt(Y) / (1 + X**2),
    Y**sp.Rational(3, 2) - X**2 * Y,
    1 / (X - sp.Rational(1, 2)),                 # a division by an interval that may hold 0
    sp.tanh(X) + sp.Abs(X - Y) + sp.Max(X, Y),
    sp.exp(X / (1 + X / 20)) * (1 - Y),          # Arrhenius
    Y**-2 + Y**sp.Float(0.7) - sp.Float("0.1") * X,
    sp.sin(X) * sp.cos(Y) + (X + Y) ** 4,
    sp.log(2 + X) * Y / (1 + Y),                 # log of an interval that may reach below 0
]


def _exact(expr, px: float, py: float):
    """The value at the point (doubles taken exactly), to 40 digits."""
    v = sp.N(expr.subs({X: sp.Rational(px), Y: sp.Rational(py)}), 40)
    return None if not v.is_real else mpmath.mpf(str(v))


@st.composite
def _box_and_point(draw):
    x = sorted(draw(st.floats(-2, 2)) for _ in range(2))
    y = sorted(draw(st.floats(0.1, 3)) for _ in range(2))
    tx, ty = draw(st.floats(0, 1)), draw(st.floats(0, 1))
    return (x[0], x[1]), (y[0], y[1]), x[0] + tx * (x[1] - x[0]), y[0] + ty * (y[1] - y[0])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=_box_and_point(), k=st.integers(0, len(EXPRESSIONS) - 1))
def test_the_enclosure_holds_at_every_point_of_the_box(data, k):
    (xlo, xhi), (ylo, yhi), px, py = data
    px, py = min(max(px, xlo), xhi), min(max(py, ylo), yhi)
    expr = EXPRESSIONS[k]
    lo, hi = interval(expr, [X, Y], {X: (xlo, xhi), Y: (ylo, yhi)})
    v = _exact(expr, px, py)
    if v is None:                      # undefined at the point: the enclosure must say so
        assert (lo, hi) == (-np.inf, np.inf)
        return
    assert lo <= v <= hi, (expr, (xlo, xhi), (ylo, yhi), px, py, lo, hi, v)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=_box_and_point(), k=st.integers(0, len(EXPRESSIONS) - 1))
def test_the_branch_and_bound_bound_holds_at_every_point_of_the_box(data, k):
    """Also through the mean-value form f(m) + ∇f(X)·(X − m) the search intersects with."""
    (xlo, xhi), (ylo, yhi), px, py = data
    px, py = min(max(px, xlo), xhi), min(max(py, ylo), yhi)
    expr = EXPRESSIONS[k]
    s = sup_abs(expr, [X, Y], {X: (xlo, xhi), Y: (ylo, yhi)}, max_boxes=25)
    v = _exact(expr, px, py)
    if v is not None:
        assert abs(v) <= s.upper, (expr, (xlo, xhi), (ylo, yhi), px, py, s, v)


def test_the_branch_and_bound_bound_is_above_the_supremum():
    s = sup_abs(sp.exp(X) * Y - X**3, [X, Y], {X: (-2, 2), Y: (0.1, 3)}, max_boxes=5000)
    # at x = 2, y = 3: 3 e^2 − 8 = 14.167; |·| is largest there
    assert s.complete and 3 * np.e**2 - 8 <= s.upper <= (3 * np.e**2 - 8) * 1.001
    unbounded = sup_abs(1 / X, [X], {X: (-1, 1)}, max_boxes=200)
    assert unbounded.upper == np.inf and not unbounded.complete


def test_a_spent_budget_still_gives_a_bound_above_the_supremum():
    spike = 1.2 / (1 + 1e8 * ((X - sp.Float("0.7123")) ** 2 + (Y - sp.Float("0.4321")) ** 2))
    s = sup_abs(spike, [X, Y], {X: (0.5, 1.0), Y: (0.0, 1.0)}, max_boxes=9)
    assert not s.complete and s.boxes <= 9
    assert s.upper >= 1.2


# ------------------------------------------------------------------- the two-state reactor

REACTOR = """\
smcgen: 1
name: small_reactor
title: two-state nonlinear reactor (certified bounds)
time_unit: min
parameters:
  k: 0.1
  B: 5.0
uncertain:
  e_k: {nominal: 0.0, range: [-0.03, 0.03]}   # rate-constant error
  e_g: {nominal: 0.0, range: [-0.25, 0.25]}   # input-gain error
states:
  x1: 0.88205091
  x2: 0.29487272
input:
  u: 0.0
output: x2
let:
  r: k*x1*exp(x2/(1 + x2/20))
dynamics:
  x1: 1 - x1 - r
  x2: -2*x2 + B*r + sqrt(1 + x1)*u
uncertainty:
  x2: e_k*B*x1*exp(x2/(1 + x2/20)) + log(2 + x2)*e_g*u/(1 + x2)
input_limits: [-10, 10]
region:
  x1: [0.5, 1.0]
  x2: [0.0, 1.0]
controller:
  scheme: adaptive_smc
  sample_time: 0.01
  bounds: certified
"""

#: The certified bound may exceed the dense-grid extremum by at most this factor. The
#: branch and bound stops when its bound is within rtol = 1e-3 of a value it found at a
#: point (which is <= the true supremum); the grid misses at most L·h/2 of the supremum
#: (h = region width / 399, L the Lipschitz constant; here |∇f| h / 2 < 2e-3 relative). So
#: 1.01 holds with room; 1.5 (the brief's example) would hide a tenfold-too-loose search.
FACTOR = 1.01


@pytest.fixture(scope="module")
def reactor():
    an = analyze(load_model_text(REACTOR))
    m = an.model
    ss = m.state_space
    x = list(ss.x)
    region = {xs: (m.region[s][0] - ss.operating_point[s], m.region[s][1] - ss.operating_point[s])
              for s, xs in zip(ss.states, x)}
    unc = {m.symbols[k]: (p.low, p.high) for k, p in m.uncertain.items()}
    return an, x, region, unc, m.nominal_values()


def _grid(expr, x, region, unc, n=400):
    """|expr| on an n × n grid of the region at every corner of the uncertain box (f and
    Δa/a are affine in the uncertain parameters, so |·| is largest at a corner)."""
    syms = sorted(unc, key=str)
    fun = sp.lambdify(x + syms, expr, "numpy")
    g1, g2 = (np.linspace(*region[xi], n) for xi in x)
    G1, G2 = np.meshgrid(g1, g2)
    vals = [np.abs(np.broadcast_to(fun(G1, G2, *corner), G1.shape))
            for corner in product(*[unc[s] for s in syms])]
    return np.array(vals)


def test_certified_f_max_is_above_the_sampled_and_near_the_grid_maximum(reactor):
    an, x, region, unc, nominal = reactor
    nf = an.normal_form
    fm = f_max(nf.a, nf.b, nf.da, nf.db, x, region, unc, nominal, certified=True)
    cert = fm.certified
    a, b = sp.sympify(nf.a).xreplace(nominal), sp.sympify(nf.b).xreplace(nominal)
    fixed = {k: v for k, v in nominal.items() if k not in unc}
    expr = sp.sympify(nf.db).xreplace(fixed) - sp.sympify(nf.da).xreplace(fixed) * b / a
    grid = float(_grid(expr, x, region, unc).max())
    assert cert.complete and cert.sampled == fm.value
    assert cert.value >= fm.value
    assert cert.value >= grid
    assert cert.value <= FACTOR * grid, (cert.value, fm.value, grid)


def test_certified_b_min_is_below_the_sampled_and_near_the_grid_minimum(reactor):
    an, x, region, unc, nominal = reactor
    nf = an.normal_form
    bm = b_min(nf.a, nf.da, x, region, unc, nominal, certified=True)
    cert = bm.certified
    assert an.b_min.certified == cert          # the analysis asked for it (bounds: certified)
    a = sp.sympify(nf.a).xreplace(nominal)
    grid = 1.0 - float(_grid(sp.sympify(nf.da) / a, x, region, unc).max())
    assert cert.complete
    assert cert.value <= bm.value
    assert cert.value <= grid
    assert cert.value >= grid / FACTOR, (cert.value, bm.value, grid)


def test_a_model_with_certified_bounds_compiles_and_reports_them(tmp_path, capsys):
    path = tmp_path / "small_reactor.yaml"
    path.write_text(REACTOR)
    assert main(["compile", str(path), "-o", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    assert main(["analyze", "--json", str(path)]) == 0
    out = json.loads(capsys.readouterr().out)
    cert = out["bounds"]["certified"]
    assert cert["complete"] and cert["b_min"] <= out["bounds"]["b_min"]
    bounds = out["controller"]["settings"]["bounds"]
    assert bounds["b_min"] == cert["b_min"]          # the law uses the guaranteed values
    assert bounds["f_max"] >= bounds["certified"]["f_max"]["sampled"]
    assert any(n.startswith("f_max = ") and "certified f_max" in n
               for n in out["controller"]["notes"])


def test_certified_f_max_alone_keeps_the_sampled_b_min():
    text = REACTOR.replace("bounds: certified", "bounds: {f_max: certified}")
    an = analyze(load_model_text(text))
    assert an.b_min.certified is None
    law = synthesize(an)
    bounds = law.settings["bounds"]
    assert bounds["b_min"] == an.b_min.value
    assert set(bounds["certified"]) == {"f_max"}
    assert bounds["f_max"] >= bounds["certified"]["f_max"]["sampled"]


# ----------------------------------------------------- a spike the samples miss: b_min <= 0

SPIKE = REACTOR.replace(
    "  x2: e_k*B*x1*exp(x2/(1 + x2/20)) + log(2 + x2)*e_g*u/(1 + x2)",
    # a spike of width 1e-6: the samples and the local search from the best of them miss it
    # (at width 1e-4 the local search climbs it: sampled b_min = 1 - 1.2, as certified)
    "  x2: e_g*u*1.2*sqrt(1 + x1)/(1 + 1e12*((x1 - 0.7123)**2 + (x2 - 0.4321)**2))").replace(
    "e_g: {nominal: 0.0, range: [-0.25, 0.25]}", "e_g: {nominal: 0.0, range: [0.0, 1.0]}")


def test_a_spike_the_samples_miss_makes_the_certified_b_min_an_error(tmp_path, capsys):
    an = analyze(load_model_text(SPIKE))
    assert an.b_min.value > 0.5                 # the sampled search does not see the spike
    assert an.b_min.certified.value <= 1 - 1.2  # the enclosure of every box holding it does
    path = tmp_path / "spike.yaml"
    path.write_text(SPIKE)
    assert main(["compile", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bounds: certified: the guaranteed lower bound of b_min" in err
    assert "<= 0" in err
