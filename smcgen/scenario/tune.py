"""Automatic tuning: a scheme's tunable settings optimised over the Monte-Carlo ensemble.

In: a :class:`~smcgen.ir.ProcessModel`, a scenario and a :class:`TuneSpec`. Out:
:class:`TuneResult` — the tuned settings (only the keys changed, as a ``controller:``
override), the search history, and the untuned and tuned designs on the tuning draws, on the
selection's validation draws and on fresh draws (out of sample), each tunable's untuned value
as the synthesis resolves it and tuned value as the written file gives it
(:func:`reported_tunables`), and with ``sensor_noise`` both designs' command-noise estimate
(:func:`command_noise`);
:func:`~smcgen.model.rewrite.tuned_model_text` writes them into the model file's own text,
:func:`~smcgen.sim.tune_report.write_tune_report` the report (docs/tuning.md, Automatic
tuning).

Each candidate is the model with changed controller settings, synthesized and compiled
(through the scenario's ``controller:`` override, so the build cache of
:func:`~smcgen.scenario.run.controller_dir` keys every variant by its settings and a rerun
builds nothing), and evaluated by :func:`evaluate` on the same ``spec.samples`` draws of the
true plant: the same seed gives every candidate the same plants and noise (common random
numbers), so two candidates differ by their settings only and the objective is a
deterministic function of them.

Objective (minimised): the mean IAE, every non-finite IAE and every IAE above
``IAE_CAP`` times the untuned median replaced by that cap (a diverged draw counts as a bad
one, not as NaN), divided by the untuned value; plus penalties for the two constraints,
``SETTLED_PENALTY`` per unit of settled fraction below the untuned design's and the relative
excess of the median TV(u) over twice the untuned one. With common random numbers the draws
are paired, and a candidate also pays ``SETTLED_PENALTY`` per unit fraction of the draws it
loses (settled untuned, not settled with it) even when it wins as many others: a design
that trades plants is a gamble on the next draws, one that keeps every plant generalises
(the out-of-sample check, below, is what shows it). The penalties keep the objective finite
and graded for the simplex. (A penalty on draws newly clipping the command was tried as a
proxy of rare losses and dropped: on tanks_rd3 every stiffer candidate clips the pump in the
first seconds on 98 % of the draws, harmlessly, so it forbade every improvement.)

Selection: the search's successive improvements (its best feasible candidate each time it
improved, the last ``VALIDATED``) are scored again on ``VALIDATION_FACTOR`` ×
``spec.samples`` *validation* draws (seed + 1) against the untuned design there, and
:func:`choose_validated` returns the one with the lowest objective there among those that
settle, paired draw by draw, at least as many of those plants as they lose (won ≥ lost: the
settled fraction not lower on the same plants) within the TV(u) limit; none: the untuned
design (the file is written unchanged). The objective still pays ``SETTLED_PENALTY`` per unit
fraction lost, so of two designs a trader ranks lower. Why paired net on many draws, not
"loses none" on fewer (decision 93): the plants a design loses are the few that the untuned
design settles within a hair of a bound (on tanks_rd3 a tank level 0.008 cm inside its
region); every candidate of the tanks_rd3 search, k̂(0) × 2 alone included, loses 3 to 14 of
4000 validation plants, so a zero-loss rule only said whether a sample of 800 happened to hold
one of them, and it chose the design whose net on 4000 (and on 8000 new) draws is negative —
the one that then lost 2 of 400 check plants. The paired net (won − lost) has the sign of its
8000-draw value for every candidate at 4000 draws, not at 800 or 2000: the validation draws
must be many because status changes are rare (about 0.5 % of the plants on tanks_rd3), and
they are cheap beside the compile of a candidate. ``check`` then reports both designs on draws
neither step saw (seed + 2, or ``check_seed``).

Search: :func:`scipy.optimize.minimize` with Nelder–Mead over log a, a the factor of each
tunable in its bounds (``Tunable.low``..``high``), started from a = 1 with a simplex of
factors 2 (docs/tuning.md: change settings by factors of 2 to 3), at most
``spec.max_evals`` distinct candidates.
"""
from __future__ import annotations

import inspect
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from smcgen.errors import ModelError
from smcgen.model.rewrite import tuned_model_text
from smcgen.scenario.montecarlo import (
    METRICS,
    MonteCarloSpec,
    default_scenario,
    run_montecarlo,
)
from smcgen.settings import surface_polynomial
from smcgen.sim.tune_report import tune_json, write_tune_report

__all__ = ["TuneSpec", "TuneResult", "tune", "evaluate", "active_tunables",
           "candidate_overrides", "tuned_model_text", "write_tune_report", "tune_json",
           "choose_validated", "reported_tunables", "command_noise", "IAE_CAP",
           "SETTLED_PENALTY", "TV_FACTOR", "VALIDATED", "VALIDATION_FACTOR"]

#: IAE of a draw is capped at this multiple of the untuned median IAE (and NaN -> the cap).
IAE_CAP = 10.0
#: Objective penalty per unit of settled fraction below the untuned design's.
SETTLED_PENALTY = 20.0
#: Median TV(u) allowed, as a multiple of the untuned design's.
TV_FACTOR = 2.0
#: Improvements of the search re-scored on the validation draws to choose the result.
VALIDATED = 10
#: Validation draws per tuning draw: the paired net won - lost of a candidate counts rare
#: status changes (~0.5 % of the plants on tanks_rd3); its sign is right at 20 N = 4000
#: draws there, not at 4 N or 10 N (decision 93).
VALIDATION_FACTOR = 20
_DIGITS = 6               # significant digits of a written setting


@dataclass(frozen=True)
class TuneSpec:
    """What to tune over: draws (as :class:`MonteCarloSpec`), budget and check seed."""

    samples: int = 200
    seed: int = 0
    spread: float | None = None
    delay_spread: float | None = None
    max_evals: int = 60
    check_seed: int | None = None          # fresh draws for the out-of-sample check
    workers: int | None = None
    scheduler: str | None = None

    def __post_init__(self):
        self.mc(self.seed)                 # the Monte-Carlo checks, with their messages
        if not (isinstance(self.max_evals, int) and 1 <= self.max_evals <= 100_000):
            raise ModelError(f"max_evals = {self.max_evals!r}: give a whole number from 1 "
                             "to 100000")
        if self.check_seed is not None and self.check_seed in (self.seed, self.validation_seed):
            raise ModelError(f"check_seed = {self.check_seed}: the out-of-sample check needs "
                             "other draws than the tuning's (seed) and the selection's "
                             "(seed + 1); give another seed")
        if self.workers is not None and self.scheduler is not None:
            raise ModelError("give workers or scheduler, not both")

    def mc(self, seed: int) -> MonteCarloSpec:
        return MonteCarloSpec(samples=self.samples, seed=seed, spread=self.spread,
                              delay_spread=self.delay_spread)

    @property
    def validation_seed(self) -> int:
        return self.seed + 1

    @property
    def out_of_sample_seed(self) -> int:
        return self.check_seed if self.check_seed is not None else self.seed + 2


@dataclass(frozen=True)
class TuneResult:
    model: str
    source: str
    scenario: str
    scheme: str
    time_unit: str
    spec: TuneSpec
    tunables: tuple               # ({path, rule, bounds, untuned, tuned, factor}, ...)
    skipped: tuple                # ({path, reason}, ...)
    overrides: dict               # the tuned keys, nested as under controller:
    history: tuple                # one dict per distinct candidate, in evaluation order
    before: dict                  # the untuned design on the tuning draws (an outcome)
    after: dict                   # the tuned design on the tuning draws
    check_before: dict            # the same two on fresh draws (out of sample)
    check_after: dict
    validation: dict              # {seed, candidates, before, after} of the selection draws
    constraints: dict
    ensembles: dict = field(default_factory=dict)   # (before|after, in|out) -> MonteCarloResult
    command_noise: dict | None = None   # {untuned, tuned, ratio, warning}: with sensor_noise


# -- settings -------------------------------------------------------------------------------

def _get(d, path: str):
    for key in path.split("."):
        if not isinstance(d, dict) or key not in d:
            return None
        d = d[key]
    return d


def _set(d: dict, path: str, value) -> None:
    *head, last = path.split(".")
    for key in head:
        d = d.setdefault(key, {})
    d[last] = value


def _round(v: float) -> float:
    return float(f"{v:.{_DIGITS}g}")


def _positive_numbers(v) -> bool:
    vals = v if isinstance(v, list) else [v]
    return bool(vals) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                              and math.isfinite(x) and x > 0 for x in vals)


class _Roots(NamedTuple):
    """The untuned value of a ``roots`` tunable: the resolved surface polynomial, (c_0, c_1,
    ..., c_rho) with integral action, (c_1, ..., c_deg) without, and how the tuned file
    writes c_0: as ``integral.c0`` when the model gives c_0 itself, else as
    ``integral.gain`` = c_0/c_1 (the synthesis's c_0 = λ_I c_1 for a written surface)."""

    poly: list
    integral: bool
    c0_written: bool = False


def _surface(resolved: dict, c0_written: bool = False) -> _Roots | None:
    """The resolved surface as a :class:`_Roots`, or None."""
    got = surface_polynomial(resolved)
    if got is None or not _positive_numbers(got[0][got[1]:]):
        return None
    poly, integral = got
    return _Roots(poly, integral, integral and c0_written)


def active_tunables(scheme, resolved: dict, section: dict, scenario_overrides: dict):
    """``(active, skipped)``: the scheme's :class:`~smcgen.schemes.Tunable` s that apply to
    this design, each with its untuned value, and the others with the reason.

    ``resolved`` is the synthesized law's settings, ``section`` the model's effective
    controller section and ``scenario_overrides`` the scenario's own ``controller:``. A
    tunable the scenario overrides would not reach the scenario's controller; one that is
    off or 0 has no scale to search around. The untuned value of a ``roots`` tunable is
    the :class:`_Roots` of the resolved surface.
    """
    active, skipped = [], []
    for tun in scheme.tunables:
        head = tun.path.split(".")[0]
        if head in scenario_overrides:
            skipped.append({"path": tun.path, "reason": "the scenario's controller: sets it"})
        elif tun.rule == "roots":
            surface = _surface(resolved, "c0" in (section.get("integral") or {}))
            if surface is None or len(surface.poly) - surface.integral < 2:
                # relative degree 1: δ = e (+ c_0 σ), whose only root is integral.gain's
                skipped.append({"path": tun.path, "reason": "no surface root to move "
                                "(relative degree 1; the integral root is integral.gain)"})
            elif "Q" in (section.get("sliding") or {}):
                skipped.append({"path": tun.path, "reason": "an optimal surface (sliding.Q)"})
            else:
                active.append((tun, surface))
        else:
            value = _get(resolved, tun.path)
            if tun.path == "integral.gain" and "c0" in (section.get("integral") or {}):
                skipped.append({"path": tun.path, "reason": "integral.c0 is written (tune it "
                                "by hand)"})
            elif value is None:
                skipped.append({"path": tun.path, "reason": "off in this design"})
            elif not _positive_numbers(value):
                skipped.append({"path": tun.path, "reason": f"untuned value {value!r} is not "
                                "positive (no scale to search around)"})
            else:
                active.append((tun, value))
    return active, skipped


def candidate_overrides(active, factors) -> dict:
    """The ``controller:`` keys of the candidate with factors a (rounded to 6 digits).

    A ``roots`` tunable writes ``sliding.c``; with integral action also ``integral.gain`` =
    c_0/c_1 of the scaled polynomial (c_0 times the ``integral.gain`` factor), which the
    synthesis turns back into c_0 = λ_I c_1 for a written surface (docs/tuning.md), or
    ``integral.c0`` itself when the model writes c_0 (which would win over a gain).

    Examples
    --------
    >>> from smcgen.schemes import Tunable
    >>> act = [(Tunable("sliding.c", "roots"), _Roots([0.5, 1.5, 1.0], True)),
    ...        (Tunable("beta"), 0.05)]
    >>> candidate_overrides(act, [2.0, 0.5])
    {'sliding': {'c': [3.0, 1.0]}, 'integral': {'gain': 0.666667}, 'beta': 0.025}
    >>> candidate_overrides([(Tunable("sliding.c", "roots"), _Roots([0.5, 1.5, 1.0], True,
    ...                                                            True))], [2.0])
    {'sliding': {'c': [3.0, 1.0]}, 'integral': {'c0': 2.0}}
    """
    out: dict = {}
    scale_i = 1.0
    for (tun, _), a in zip(active, factors):
        if tun.path == "integral.gain":
            scale_i = float(a)
    surface = any(t.rule == "roots" for t, _ in active)
    for (tun, base), a in zip(active, factors):
        a = float(a)
        if tun.rule == "roots":
            deg = len(base.poly) - 1
            poly = [p * a ** (deg - i) for i, p in enumerate(base.poly)]
            if base.integral:
                c = [_round(v) for v in poly[1:]]
                out["sliding"] = {"c": c}
                if base.c0_written:
                    _set(out, "integral.c0", _round(poly[0] * scale_i))
                else:
                    _set(out, "integral.gain", _round(poly[0] * scale_i / c[0]))
            else:
                out["sliding"] = {"c": [_round(v) for v in poly]}
        elif tun.path == "integral.gain" and surface:
            continue                       # written with the surface, above
        elif isinstance(base, list):
            _set(out, tun.path, [_round(v * a) for v in base])
        else:
            _set(out, tun.path, _round(base * a))
    return out


def _candidate_model(model, scenario: str, overrides: dict):
    """The model whose ``scenario`` runs the candidate: ``overrides`` merged under the
    scenario's own ``controller:`` (the scenario's keys win, as they would in the tuned file)."""
    from smcgen.ir import freeze, thaw
    from smcgen.settings import merge_settings
    scenarios = {k: thaw(v) for k, v in model.scenarios.items()}
    sc = scenarios[scenario]
    sc["controller"] = merge_settings(overrides, sc.get("controller"), keep_null=True)
    return replace(model, scenarios=freeze(scenarios))


# -- evaluation -----------------------------------------------------------------------------

def evaluate(model, scenario: str, overrides: dict, spec: MonteCarloSpec, out_dir,
             progress: Callable | None = None, workers: int | None = None,
             scheduler: str | None = None):
    """The Monte-Carlo ensemble of one candidate: the one place the tuner runs the draws.

    ``workers``/``scheduler`` are passed to :func:`run_montecarlo` when it takes them (its
    parallel execution options); asked for without that support they are an error rather
    than silently ignored.
    """
    kwargs: dict[str, Any] = {}
    params = inspect.signature(run_montecarlo).parameters
    for name, value in (("workers", workers), ("scheduler", scheduler)):
        if value is None:
            continue
        if name not in params:
            raise ModelError(f"--{name} is not available: this smcgen's Monte Carlo runs in "
                             "one process (run_montecarlo has no {name}= option)")
        kwargs[name] = value
    return run_montecarlo(_candidate_model(model, scenario, overrides), scenario, spec, out_dir,
                          progress, **kwargs)


def _outcome(res, cap: float | None = None) -> dict:
    """The numbers the objective and the report use, from one ensemble."""
    iae = np.asarray(res.metrics["iae"], float)
    tv = np.asarray(res.metrics["tv_u"], float)
    fin = iae[np.isfinite(iae)]
    out: dict[str, Any]
    out = {"samples": int(len(iae)), "seed": int(res.spec.seed),
           "settled_fraction": float(np.mean(res.settled)),
           "diverged": int(np.sum(res.diverged)),
           "mean_iae": float(fin.mean()) if len(fin) == len(iae) and len(iae) else None,
           "median_iae": float(np.median(np.where(np.isfinite(iae), iae, np.inf)))
           if len(iae) else None,
           "tv_u_median": float(np.median(tv[np.isfinite(tv)])) if np.isfinite(tv).any()
           else None}
    if out["median_iae"] is not None and not math.isfinite(out["median_iae"]):
        out["median_iae"] = None
    medians = {}
    for key in METRICS:
        v = np.asarray(res.metrics[key], float)
        v = v[np.isfinite(v) & (res.settled if key == "settling_time" else True)]
        medians[key] = float(np.median(v)) if len(v) else None
    out["medians"] = medians
    if cap is not None:
        out["mean_capped_iae"] = float(np.mean(np.minimum(np.where(np.isfinite(iae), iae, cap),
                                                          cap)))
    return out


def _paired(o: dict, base, res) -> None:
    """Add the draw-by-draw comparisons with the untuned ensemble ``base`` (same draws)."""
    won, lost = ~base.settled & res.settled, base.settled & ~res.settled
    o["lost_settled"] = float(np.mean(lost))
    o["won_settled"] = float(np.mean(won))

    def saturates(r):
        return np.nan_to_num(np.asarray(r.metrics["saturated_time"], float)) > 0
    o["new_saturated"] = float(np.mean(saturates(res) & ~saturates(base)))
    # one-sided 95 % bound on (won - lost)/N: a tie of rare events is not a proof of no loss
    n = len(base.settled)
    o["settled_gain_lower"] = float((won.sum() - lost.sum()
                                     - 1.645 * math.sqrt(won.sum() + lost.sum())) / n)


def _score(o: dict, ref: dict) -> tuple[float, bool]:
    """(objective, feasible) of an outcome against the untuned one (module docstring)."""
    f = o["mean_capped_iae"] / ref["mean_capped_iae"]
    short = max(0.0, ref["settled_fraction"] - o["settled_fraction"])
    tv_max = TV_FACTOR * (ref["tv_u_median"] or 0.0)
    tv = o["tv_u_median"] if o["tv_u_median"] is not None else math.inf
    excess = max(0.0, tv / tv_max - 1.0) if tv_max > 0 else (0.0 if tv <= 0 else 1.0)
    f += SETTLED_PENALTY * (short + o["lost_settled"]) + min(excess, 1e3)
    return float(f), bool(short <= 1e-12 and excess <= 0.0)


def choose_validated(ref: dict, scored) -> tuple[int | None, list]:
    """The design kept by the selection on the validation draws (module docstring).

    ``ref`` is the untuned design's outcome on those draws, ``scored`` a list of ``(index,
    outcome)`` of candidates on the same draws, outcomes with the paired fields of
    :func:`_paired` (``won_settled``, ``lost_settled``: fractions of the draws). Feasible:
    the candidate settles, draw by draw, at least as many of the plants as it loses
    (won ≥ lost, so its settled fraction is not lower on the same plants) and meets the
    TV(u) limit of :func:`_score`. Returns the index of the feasible candidate with the
    lowest objective (the first of equals; ``None`` when none is feasible or none beats
    the untuned objective 1) and each candidate's ``(objective, feasible)``.

    Examples
    --------
    >>> ref = {"mean_capped_iae": 10.0, "settled_fraction": 0.8, "tv_u_median": 1.0}
    >>> trader = {"mean_capped_iae": 8.0, "settled_fraction": 0.8, "tv_u_median": 1.5,
    ...           "won_settled": 0.002, "lost_settled": 0.002}
    >>> loser = {**trader, "mean_capped_iae": 7.0, "settled_fraction": 0.799,
    ...          "won_settled": 0.001}
    >>> choose_validated(ref, [(3, loser), (5, trader)])[0]
    5
    """
    pick, best, verdicts = None, 1.0, []
    for i, o in scored:
        f, ok = _score(o, ref)
        ok = ok and o["won_settled"] >= o["lost_settled"] - 1e-12
        verdicts.append((f, ok))
        if ok and f < best:
            pick, best = i, f
    return pick, verdicts


def reported_tunables(active, factors, over: dict, changed: bool) -> list:
    """The report's row of each tunable: ``untuned`` as the synthesis resolves it (the value
    ``smcgen analyze`` gives, written or derived), ``tuned`` as the written file gives it,
    ``factor`` their ratio (for a ``roots`` tunable or a list: the search factor, the scale
    of every root or element), ``search_factor`` the simplex's a, and a ``note`` where the
    two factors differ.

    ``integral.gain`` with a tuned surface is written as c_0/c_1 of the scaled polynomial
    (:func:`candidate_overrides`), so its ratio is the roots' factor times its own, times
    c_0/(c_1 λ_I) of the untuned surface when that surface was derived ((s + λ)^{ρ−1}
    (s + λ_I) has c_0/c_1 = λ_I λ^{ρ−1}/c_1, not λ_I). Unchanged (``changed`` false: the
    untuned design kept), tuned = untuned and every factor is 1.

    Examples
    --------
    >>> from smcgen.schemes import Tunable
    >>> lam, lam_i = 0.2, 0.05      # (s + λ)(s + λ_I) = s² + 0.25 s + 0.01
    >>> act = [(Tunable("sliding.c", "roots"), _Roots([lam * lam_i, lam + lam_i, 1.0], True)),
    ...        (Tunable("integral.gain"), lam_i)]
    >>> over = candidate_overrides(act, [2.0, 1.5])
    >>> rows = reported_tunables(act, [2.0, 1.5], over, True)
    >>> [(r["untuned"], r["tuned"], round(r["factor"], 4)) for r in rows]
    [([0.25, 1.0], [0.5, 1.0], 2.0), (0.05, 0.12, 2.4)]
    """
    rows = []
    roots = next(((base, float(a)) for (t, base), a in zip(active, factors)
                  if t.rule == "roots"), None)
    for (tun, base), a in zip(active, factors):
        a = float(a) if changed else 1.0
        if tun.rule == "roots":
            untuned = [_round(v) for v in base.poly[int(base.integral):]]
        elif isinstance(base, list):
            untuned = [_round(v) for v in base]
        else:
            untuned = _round(base)
        tuned = _get(over, tun.path) if changed else untuned
        scalar = not isinstance(untuned, list) and tun.rule != "roots"
        factor = tuned / untuned if scalar else a
        note = None
        if (changed and tun.path == "integral.gain" and roots is not None
                and roots[0].integral and not roots[0].c0_written):
            poly, a_r = roots[0].poly, roots[1]
            form = poly[0] / poly[1] / base          # c_0/c_1 of the untuned surface, / λ_I
            scaled = [p * a_r ** (len(poly) - 1 - i) for i, p in enumerate(poly)]
            scaled[0] *= a
            slow = [min(abs(r) for r in np.roots(p[::-1])) for p in (poly, scaled)]
            note = ("written with sliding.c, integral.gain is c_0/c_1 of the tuned surface "
                    "(c_0 = λ_I c_1); its factor is "
                    + (f"×{form:.4g} from that form (the derived untuned surface has c_0/c_1 "
                       f"= {_round(poly[0] / poly[1]):g}, its root at −λ_I) "
                       if abs(form - 1) > 1e-6 else "")
                    + f"×{a_r:.4g} the roots ×{a:.4g} its own search factor; the surface's "
                    f"slowest root moves from −{slow[0]:.4g} to −{slow[1]:.4g}")
        rows.append({"path": tun.path, "rule": tun.rule, "bounds": [tun.low, tun.high],
                     "untuned": untuned, "tuned": tuned, "factor": float(factor),
                     "search_factor": a, "note": note})
    return rows


#: The synthesis's note on the command's noise (smcgen.synthesis.adaptive._command_noise).
_SIGMA_U = re.compile(r"σ_u = (\S+) \(linear estimate at the operating point\), (\S+) % of "
                      r"the half input range")


def _noise_estimate(law) -> dict | None:
    """``{sigma_u, share, chatters}`` from the law's design note on the command's noise (σ_u
    in input units, share of the half input range, and whether the synthesis counts it
    among its failed assumptions: "it will chatter"), or None when the law has none."""
    from smcgen.ir import thaw
    warnings = thaw(law.settings).get("assumption_warnings") or []
    for text in law.notes:
        m = _SIGMA_U.search(text)
        if m:
            return {"sigma_u": float(m[1]), "share": float(m[2]) / 100.0,
                    "chatters": text in warnings, "note": text}
    return None


def command_noise(untuned_law, tuned_law, scenario: str) -> dict | None:
    """The command-noise estimate σ_u of both designs with the model's ``sensor_noise``:
    ``{untuned, tuned, ratio, warning}`` (each design's :func:`_noise_estimate`), or None
    when the scheme gives no estimate.

    ``warning`` (else None) when the tuned design is above the synthesis's chatter threshold
    with a larger σ_u than the untuned one: it crosses the threshold, or it makes a design
    that already chattered chatter more. The objective does not weigh it: it is measured on
    ``scenario``, which need not have any measurement noise.
    """
    before, after = _noise_estimate(untuned_law), _noise_estimate(tuned_law)
    if before is None or after is None:
        return None
    ratio = after["sigma_u"] / before["sigma_u"] if before["sigma_u"] > 0 else None
    warning = None
    if after["chatters"] and after["sigma_u"] > before["sigma_u"]:
        what = ("crosses the chatter threshold the untuned design is below"
                if not before["chatters"] else
                f"chatters more than the untuned design (×{ratio:.3g})")
        warning = (f"the tuned design amplifies the declared sensor_noise into a command noise "
                   f"σ_u = {after['sigma_u']:.3g}, {100 * after['share']:.3g} % of the half "
                   f"input range (untuned {100 * before['share']:.3g} %): it {what}. The "
                   f"tuning scored scenario '{scenario}' only: run a scenario with "
                   "measurement noise on the tuned file, widen beta, or keep the untuned "
                   "design")
    return {"untuned": before, "tuned": after, "ratio": ratio, "warning": warning}


class _Budget(Exception):
    """The evaluation budget is spent (ends the simplex search)."""


def tune(model, scenario: str | None = None, spec: TuneSpec | None = None, out_dir="build",
         progress: Callable | None = None) -> TuneResult:
    """Tune the model's controller on ``scenario`` (see module).

    Parameters
    ----------
    model : ProcessModel or str or pathlib.Path
        A model with a controller section and a closed-loop scenario.
    scenario : str, optional
        The scenario to draw around; default ``nominal``, else the first closed-loop one.
    spec : TuneSpec, optional
        Draws, seed, evaluation budget, out-of-sample seed, execution options.
    out_dir : str or pathlib.Path
        The build folder; each candidate is compiled into its own variant folder.
    progress : callable, optional
        ``progress(k, total, best)`` after every distinct candidate evaluated.

    Returns
    -------
    TuneResult
        ``overrides`` are the tuned keys (:func:`tuned_model_text` writes them).

    Raises
    ------
    ModelError
        No such scenario or no closed-loop one, nothing to draw, no tunable setting, or an
        untuned design whose IAE is not finite on any draw.
    """
    from scipy.optimize import minimize

    from smcgen.ir import thaw
    from smcgen.pipeline import load_model, synthesize
    from smcgen.schemes import get_scheme
    from smcgen.settings import controller_section
    if not hasattr(model, "scenarios"):
        model = load_model(model)
    spec = spec or TuneSpec()
    name = scenario or default_scenario(model)
    if name not in model.scenarios:
        raise ModelError(f"no scenario '{name}'; the model has: "
                         f"{', '.join(model.scenarios) or 'none'}", None, model.source)
    if model.controller is None:
        raise ModelError("the model has no controller section to tune; add 'controller:' "
                         "(docs/model-format.md §3)", None, model.source)
    sc_over = thaw(model.scenarios[name].get("controller") or {})
    section = controller_section(model.controller, sc_over)
    scheme = get_scheme(section.get("scheme"))
    law0 = synthesize(model, sc_over or None)
    resolved = thaw(law0.settings)
    active, skipped = active_tunables(scheme, resolved, thaw(model.controller), sc_over)
    if not active:
        raise ModelError(f"nothing to tune: {scheme.name.value} on scenario '{name}' has no "
                         "tunable setting that applies ("
                         + "; ".join(f"{s['path']}: {s['reason']}" for s in skipped) + ")",
                         None, model.source)
    run: dict[str, Any] = dict(workers=spec.workers, scheduler=spec.scheduler)
    mc = spec.mc(spec.seed)
    base = evaluate(model, name, {}, mc, out_dir, **run)
    ref = _outcome(base)
    if ref["median_iae"] is None:
        raise ModelError(f"the untuned design has no finite IAE on half the draws of scenario "
                         f"'{name}'; tuning needs a design that works on most plants (narrow "
                         "--spread, or change the settings by hand first)", None, model.source)
    cap = IAE_CAP * ref["median_iae"]
    ref = _outcome(base, cap)
    if not ref["mean_capped_iae"] > 0:
        raise ModelError(f"the untuned design has an IAE of 0 on every draw of scenario "
                         f"'{name}': nothing to improve (choose a scenario with an initial "
                         "error, a setpoint step or a disturbance)", None, model.source)
    lo = np.log([t.low for t, _ in active])
    hi = np.log([t.high for t, _ in active])
    cache: dict = {}
    ensembles: dict = {}
    history: list = []
    best = {"key": None, "f": math.inf}
    path: list = []                    # evaluations that improved the best feasible objective

    def objective(x):
        factors = np.exp(np.clip(x, lo, hi))
        over = candidate_overrides(active, factors)
        key = json.dumps(over, sort_keys=True)
        if key in cache:
            return cache[key]
        if len(cache) >= spec.max_evals:
            raise _Budget
        res = base if not history else evaluate(model, name, over, mc, out_dir, **run)
        o = _outcome(res, cap)
        _paired(o, base, res)
        f, ok = _score(o, ref)
        cache[key] = f
        ensembles[len(history)] = res
        history.append({"evaluation": len(history), "factors": [float(v) for v in factors],
                        "overrides": over, "objective": f, "feasible": ok, **o})
        if ok and f < best["f"]:
            best.update(key=key, f=f, index=len(history) - 1)
            path.append(len(history) - 1)
        if progress is not None:
            progress(len(history), spec.max_evals, best["f"])
        return f

    x0 = np.zeros(len(active))
    objective(x0)                             # the untuned design, evaluation 0
    simplex = [x0] + [np.minimum(x0 + np.log(2.0) * e, hi) for e in np.eye(len(active))]
    try:
        minimize(objective, x0, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                 options={"initial_simplex": np.array(simplex), "maxfev": 10 * spec.max_evals,
                          "xatol": 0.01, "fatol": 1e-4})
    except _Budget:
        pass
    # Selection on validation draws (seed + 1): the last VALIDATED improvements of the search,
    # from the mildest to the best on the tuning draws, each scored on new plants against the
    # untuned design there (choose_validated). A design tuned to its own draws can lose plants
    # it never saw; this is where that shows.
    val_spec = replace(spec.mc(spec.validation_seed),
                       samples=min(VALIDATION_FACTOR * spec.samples, 10_000_000))
    val_base = evaluate(model, name, {}, val_spec, out_dir, **run)
    val_ref = _outcome(val_base, cap)
    scored = []
    for i in [i for i in path if i != 0][-VALIDATED:]:
        res = evaluate(model, name, history[i]["overrides"], val_spec, out_dir, **run)
        o = _outcome(res, cap)
        _paired(o, val_base, res)
        scored.append((i, o))
    pick, verdicts = choose_validated(val_ref, scored)
    for (i, o), (f, ok) in zip(scored, verdicts):
        history[i]["validation"] = {"objective": f, "feasible": ok, **o}
    chosen, chosen_val, val_best = history[0], val_ref, 1.0
    if pick is not None:
        chosen, chosen_val = history[pick], dict(scored)[pick]
        val_best = chosen["validation"]["objective"]
    over = chosen["overrides"]
    tunables = reported_tunables(active, chosen["factors"], over, chosen["evaluation"] != 0)
    after_in = ensembles[chosen["evaluation"]]
    check = spec.mc(spec.out_of_sample_seed)
    before_out = evaluate(model, name, {}, check, out_dir, **run)
    after_out = evaluate(model, name, over, check, out_dir, **run)
    # no change at all (every candidate infeasible or worse): nothing is overridden
    if chosen["evaluation"] == 0:
        over = {}
    after = {"objective": chosen["objective"], **_outcome(after_in, cap)}
    noise = None
    if model.sensor_noise:
        from smcgen.settings import merge_settings
        law1 = synthesize(model, merge_settings(over, sc_over, keep_null=True)) if over else law0
        noise = command_noise(law0, law1, name)
    return TuneResult(
        model=model.name, source=model.source, scenario=name, scheme=scheme.name.value,
        time_unit=model.time_unit, spec=spec, tunables=tuple(tunables), skipped=tuple(skipped),
        overrides=over, history=tuple(history),
        before={"objective": history[0]["objective"], **_outcome(base, cap)}, after=after,
        check_before=_outcome(before_out, cap), check_after=_outcome(after_out, cap),
        validation={"seed": spec.validation_seed, "candidates": len(
            [h for h in history if "validation" in h]),
                    "before": {"objective": 1.0, **val_ref},
                    "after": {"objective": val_best, **chosen_val}},
        constraints={"settled_fraction_min": ref["settled_fraction"],
                     "tv_u_median_max": TV_FACTOR * (ref["tv_u_median"] or 0.0),
                     "iae_cap": cap},
        ensembles={("before", "in"): base, ("after", "in"): after_in,
                   ("before", "out"): before_out, ("after", "out"): after_out},
        command_noise=noise)
