"""``smcgen tune``'s selection on the validation draws (decision 93), on synthetic ensembles:
the design kept settles, paired draw by draw, at least as many plants as it loses and has
the lowest objective of those that do; a design with a net loss is never kept, however good
its IAE; and on a tanks_rd3-like case the former rule ("loses none of the plants", on 4 N
draws) keeps the design whose net over many draws is a loss, the new one does not."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MODELS

from smcgen.scenario import tune as tune_mod
from smcgen.scenario.montecarlo import METRICS
from smcgen.scenario.tune import (
    TV_FACTOR,
    VALIDATION_FACTOR,
    TuneSpec,
    _outcome,
    _paired,
    _score,
    choose_validated,
)


def _ensemble(iae, tv, settled, seed=1):
    """A stand-in for a MonteCarloResult: what _outcome and _paired read."""
    n = len(iae)
    metrics = {key: np.full(n, 1.0) for key in METRICS}
    metrics.update(iae=np.asarray(iae, float), tv_u=np.asarray(tv, float))
    return SimpleNamespace(metrics=metrics, settled=np.asarray(settled, bool),
                           diverged=np.zeros(n, bool), spec=SimpleNamespace(seed=seed))


def _scored(base, cands, cap):
    ref = _outcome(base, cap)
    out = []
    for i, res in cands:
        o = _outcome(res, cap)
        _paired(o, base, res)
        out.append((i, o))
    return ref, out


def _flip(settled, rng, lose, win):
    """``settled`` with ``lose`` settled plants lost and ``win`` unsettled ones won."""
    s = settled.copy()
    s[rng.choice(np.flatnonzero(settled), lose, replace=False)] = False
    s[rng.choice(np.flatnonzero(~settled), win, replace=False)] = True
    return s


@pytest.mark.parametrize("seed", range(12))
def test_kept_design_never_loses_the_settled_fraction_and_is_the_best_that_does(seed):
    rng = np.random.default_rng(seed)
    n = 2000
    settled = rng.random(n) < 0.85
    iae = rng.lognormal(5.0, 0.3, n)
    tv = rng.lognormal(2.0, 0.2, n)
    base = _ensemble(iae, tv, settled)
    cap = 10 * float(np.median(iae))
    cands = []
    for i in range(1, 9):
        lose, win = (int(v) for v in rng.integers(0, 15, 2))
        cands.append((i, _ensemble(iae * rng.uniform(0.8, 1.05), tv * rng.uniform(1.0, 2.4),
                                   _flip(settled, rng, lose, win))))
    ref, scored = _scored(base, cands, cap)
    pick, verdicts = choose_validated(ref, scored)
    net = {i: o["won_settled"] - o["lost_settled"] for i, o in scored}
    tv_ok = {i: o["tv_u_median"] <= TV_FACTOR * ref["tv_u_median"] for i, o in scored}
    feasible = [(f, i) for (i, _), (f, _) in zip(scored, verdicts)
                if net[i] >= -1e-12 and tv_ok[i] and f < 1.0]
    assert [ok for _, ok in verdicts] == [net[i] >= -1e-12 and tv_ok[i] for i, _ in scored]
    if not feasible:
        assert pick is None
    else:
        assert pick == min(feasible)[1]
        assert net[pick] >= 0 and tv_ok[pick]
    # a net loss is refused whatever the IAE: the same candidate, ten times better, still out
    i_loss = next((i for i, _ in scored if net[i] < 0), None)
    if i_loss is not None:
        better = dict(cands)[i_loss]
        better = _ensemble(better.metrics["iae"] / 10, better.metrics["tv_u"], better.settled)
        _, rescored = _scored(base, [(i_loss, better)], cap)
        assert choose_validated(ref, rescored)[0] is None


def test_on_a_tanks_like_case_the_former_rule_keeps_the_net_loser_and_the_new_one_not():
    """Like tanks_rd3 (docs/tuning.md): A has the best IAE and loses 8 of 4000 borderline
    plants, all beyond the first 800, while winning 5; B gains less IAE, loses 7 and wins 14.
    On the first 800 draws neither loses a plant: "loses none" keeps A, whose net on all
    draws is a loss; the paired net on all 4000 keeps B."""
    rng = np.random.default_rng(7)
    n = 4000
    settled = rng.random(n) < 0.84
    iae = rng.lognormal(5.5, 0.3, n)
    tv = rng.lognormal(2.3, 0.1, n)
    base = _ensemble(iae, tv, settled)
    late_in, late_out = (np.flatnonzero(settled[800:]) + 800, np.flatnonzero(~settled[800:]) + 800)

    def design(scale, lose, win):
        s = settled.copy()
        s[late_in[:lose]] = False
        s[late_out[:win]] = True
        return _ensemble(iae * scale, tv * 1.3, s)
    a, b = design(0.86, 8, 5), design(0.90, 7, 14)
    cap = 10 * float(np.median(iae))

    def first(res, m):
        return _ensemble(res.metrics["iae"][:m], res.metrics["tv_u"][:m], res.settled[:m])

    # the former rule: feasible by _score and lost_settled == 0, on 4 N = 800 draws
    ref8, scored8 = _scored(first(base, 800), [(1, first(a, 800)), (2, first(b, 800))], cap)
    former = [(f, i) for i, o in scored8 for f, ok in [_score(o, ref8)]
              if ok and o["lost_settled"] == 0]
    assert min(former)[1] == 1
    ref, scored = _scored(base, [(1, a), (2, b)], cap)
    pick, verdicts = choose_validated(ref, scored)
    assert pick == 2 and [ok for _, ok in verdicts] == [False, True]
    assert verdicts[0][0] < verdicts[1][0]        # A refused although its objective is lower


def test_validation_runs_on_many_new_draws(monkeypatch, tmp_path):
    """The selection's ensembles are VALIDATION_FACTOR x samples draws of seed + 1."""
    seen = []
    rng = np.random.default_rng(0)

    def fake(model, scenario, overrides, spec, out_dir, progress=None, **kw):
        seen.append((spec.seed, spec.samples))
        n = spec.samples
        return _ensemble(rng.lognormal(0, 0.1, n) + 1, np.ones(n), np.ones(n, bool), spec.seed)
    monkeypatch.setattr(tune_mod, "evaluate", fake)
    spec = TuneSpec(samples=6, seed=3, spread=0.25, max_evals=3)
    tune_mod.tune(MODELS / "ch3_cstr.yaml", "nominal", spec, tmp_path)
    assert (4, VALIDATION_FACTOR * 6) in seen
    assert all(s in ((3, 6), (4, VALIDATION_FACTOR * 6), (5, 6)) for s in seen)
    assert VALIDATION_FACTOR >= 20
