"""Command line: parse arguments, call the pipeline, print. Nothing else.

Exit status: 0 success, 2 invalid model file (one line on stderr), 1 internal
failure, 130 interrupted (Ctrl-C: ``smcgen: interrupted``, no report written half-way).
``--debug`` shows tracebacks.
"""
from __future__ import annotations

import argparse
import json
import sys
import traceback

from smcgen.errors import AnalysisError, ModelError, SmcgenError, SynthesisError
from smcgen.version import __version__

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="smcgen",
        description="Compile process models into sliding mode controllers (Peng 2004).")
    p.add_argument("--version", action="version", version=f"smcgen {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    a = sub.add_parser("analyze", help="symbolic analysis of a model: relative degree, "
                                       "zero dynamics, minimum phase, zero polynomials")
    a.add_argument("model", help="model file (YAML, see docs/model-format.md)")
    a.add_argument("--json", action="store_true",
                   help="print the analysis as JSON (docs/model-format.md §6)")
    a.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    c = sub.add_parser("compile", help="synthesize the controller, generate C, build and load it")
    c.add_argument("model", help="model file with a controller section")
    c.add_argument("-o", "--out", help="output folder (default: build/NAME)")
    c.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    f = sub.add_parser("fmu", help="export the controller as an FMI 2.0 co-simulation FMU")
    f.add_argument("model", help="model file with a controller section")
    f.add_argument("-o", "--out", help="output folder (default: build/NAME)")
    f.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    s = sub.add_parser("simulate", help="closed-loop scenarios: plots, metrics, report")
    s.add_argument("model", help="model file with controller and scenarios")
    s.add_argument("--scenario", help="run only this scenario")
    s.add_argument("--out", help="report folder (default: reports/NAME)")
    s.add_argument("--controller", choices=["runner", "compiled", "reference"],
                   default="runner",
                   help="runner: plant and generated C in one compiled call (default); "
                        "compiled: the generated step from the Python plant loop; "
                        "reference: the Python reference step")
    s.add_argument("--json", action="store_true",
                   help="print the metrics as JSON (docs/model-format.md §8)")
    s.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    i = sub.add_parser("identify", help="fit a FOPDT/SOPDT model to step-response data")
    i.add_argument("data", help="step-response CSV (t,u,y) or a model file with a "
                                "transfer_function")
    i.add_argument("--model", choices=["fopdt", "sopdt", "sopdt_zero"], default="sopdt",
                   help="model structure (default: sopdt)")
    i.add_argument("--json", action="store_true", help="print docs/model-format.md §7 JSON")
    i.add_argument("--out", help="write a model file with the fit and a controller section")
    i.add_argument("--plot", help="write a PNG of data and fit")
    i.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    m = sub.add_parser("montecarlo", help="robustness: one scenario over random draws of the "
                                          "uncertain plant (compiled controller)")
    m.add_argument("model", help="model file with controller and scenarios")
    m.add_argument("--samples", type=_whole(1, 10_000_000), default=1000,
                   help="plants to draw (default 1000)")
    m.add_argument("--scenario", help="scenario to draw around (default: nominal, else the "
                                      "first closed-loop one)")
    m.add_argument("--seed", type=_whole(0), default=0, help="random seed, >= 0 (default 0)")
    m.add_argument("--spread", type=_fraction, help="also scale every physical parameter by "
                   "U(1-F, 1+F) (default 0; transfer functions: the controller's delta)")
    m.add_argument("--delay-spread", type=_fraction, help="scale the true delay by "
                   "U(1-F, 1+F) (default 0; transfer functions: the controller's delta)")
    m.add_argument("--hold-operating-point", action="store_true", default=None,
                   help="parameter changes keep the operating point an equilibrium "
                        "(the thesis's reading, docs/model-format.md §4)")
    m.add_argument("--compare", action="store_true",
                   help="also run the scenario's baselines (its compare: list) on the same "
                        "draws, side by side (Python plant loop: slower)")
    m.add_argument("--out", help="report folder (default: reports/NAME/montecarlo)")
    where = m.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_whole(1, 4096), metavar="K",
                       help="worker processes on this machine (default: its cores, at most "
                            "one per 256 samples); the result is the same for any K")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the draws on the Dask cluster of this scheduler "
                            "(tcp://host:8786; pip install 'smcgen[distributed]', "
                            "docs/montecarlo.md)")
    m.add_argument("--json", action="store_true", help="print the summary as JSON")
    m.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    m.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    t = sub.add_parser("tune", help="optimise the scheme's tunable settings over Monte-Carlo "
                                    "draws; write a tuned model file and a before/after report")
    t.add_argument("model", help="model file with controller and scenarios")
    t.add_argument("--scenario", help="scenario to draw around (default: nominal, else the "
                                      "first closed-loop one)")
    t.add_argument("--spread", type=_fraction, help="scale every physical parameter by "
                   "U(1-F, 1+F) (as montecarlo)")
    t.add_argument("--delay-spread", type=_fraction, help="scale the true delay by U(1-F, 1+F)")
    t.add_argument("--samples", type=_whole(1, 1_000_000), default=200,
                   help="plants drawn, the same for every candidate (default 200)")
    t.add_argument("--seed", type=_whole(0), default=0, help="seed of the tuning draws (default 0)")
    t.add_argument("--check-seed", type=_whole(0), help="seed of the out-of-sample check "
                   "(default: --seed + 2; --seed + 1 draws the selection's validation plants)")
    t.add_argument("--max-evals", type=_whole(1, 100_000), default=60,
                   help="candidates to compile and evaluate at most (default 60)")
    t.add_argument("--out", help="tuned model file (default: REPORT/STEM.tuned.yaml)")
    t.add_argument("--report", help="report folder (default: reports/NAME/tune)")
    t.add_argument("--json", action="store_true", help="print the report as JSON "
                   "(docs/json-outputs.md)")
    par = t.add_mutually_exclusive_group()
    par.add_argument("--workers", type=_whole(1, 1024), help="evaluate the draws in K local "
                     "processes (Monte-Carlo execution option)")
    par.add_argument("--scheduler", metavar="ADDRESS", help="evaluate the draws on a "
                     "cluster scheduler at ADDRESS (Monte-Carlo execution option)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    t.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    r = sub.add_parser("report", help="derivation report: the model, its analysis, the "
                                      "synthesized law and the scenarios, for review")
    r.add_argument("model", help="model file with a controller section")
    r.add_argument("--format", choices=["html", "md"], default="html",
                   help="html (formulas as MathML, no script) or md (LaTeX math); default html")
    r.add_argument("--out", help="report folder (default: reports/NAME/derivation)")
    r.add_argument("--scenario", action="append",
                   help="run only this scenario (repeatable; default: every scenario)")
    r.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    g = sub.add_parser("regenerate", help="emit the C of every shipped model into generated/")
    g.add_argument("--models", default="models", help="folder of model files (default: models)")
    g.add_argument("--out", default="generated", help="output folder (default: generated)")
    g.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if any generated folder is stale")
    g.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    return p


def _folder(given, default):
    """The output folder of a command; an existing file there is a usage error (exit 2)."""
    from pathlib import Path
    out = Path(given) if given else Path(default)
    for p in (out, *out.parents):          # the folder, or the first of its parents there
        if p.exists():
            if not p.is_dir():
                raise _UsageError(f"the output folder {out}: {p} is a file; give a folder "
                                  "(created if missing)")
            break
    return out


class _UsageError(SmcgenError):
    """A command-line argument the command cannot use (exit 2)."""


def _whole(lo: int, hi: int | None = None):
    """argparse type: a whole number in [lo, hi]."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(
                f"{v} is outside {lo} .. {hi}" if hi is not None else f"{v} is below {lo}")
        return v
    return parse


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not 0.0 <= v < 1.0:
        raise argparse.ArgumentTypeError(f"{v} is not a fraction in [0, 1) (0.25 = ±25 %)")
    return v


def _montecarlo(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from smcgen.pipeline import load_model
    from smcgen.scenario import MonteCarloSpec, run_montecarlo
    from smcgen.scenario.parallel import ClusterError
    from smcgen.sim.mc_report import percent, write_montecarlo_report
    model = load_model(args.model)
    if not model.scenarios:
        raise ModelError("the model has no scenarios; Monte Carlo draws plants around one "
                         "(docs/model-format.md §4)", None, model.source)
    spec = MonteCarloSpec(samples=args.samples, seed=args.seed, spread=args.spread,
                          delay_spread=args.delay_spread,
                          hold_operating_point=args.hold_operating_point,
                          compare=args.compare)
    out = _folder(args.out, Path("reports") / model.name / "montecarlo")
    bar = tqdm(total=args.samples, unit="plant", file=sys.stderr, leave=False,
               disable=True if args.no_progress else None)
    try:
        res = run_montecarlo(model, args.scenario, spec, out / "build",
                             progress=lambda k: bar.update(k - bar.n),
                             workers=args.workers, scheduler=args.scheduler)
    except ClusterError as exc:
        raise _UsageError(str(exc)) from None      # a cluster that is not there: exit 2
    finally:
        bar.close()
    files = write_montecarlo_report(res, out)
    s = res.summary
    if args.json:
        sys.stdout.write(json.dumps(s, indent=2, allow_nan=False) + "\n")
        return 0
    lo, hi = s["settled_fraction_ci95"]
    print(f"{model.name}, scenario {res.scenario}: {s['settled']} of {s['samples']} plants "
          f"settled ({percent(s['settled_fraction'])} %, 95 % interval {percent(lo)}-"
          f"{percent(hi)} %), {s['diverged']} diverged")
    print(f"{'metric':16s}{'min':>12s}{'5 %':>12s}{'median':>12s}{'95 %':>12s}{'max':>12s}")
    for key, q in s["metrics"].items():
        cells = ("".join(f"{q[c]:12.4g}" for c in ("min", "p5", "median", "p95", "max"))
                 if q else f"{'—':>12s}" * 5)
        print(f"{key:16s}{cells}")
    for label, b in (s.get("baselines") or {}).items():
        q = b["metrics"]["iae"] or {}
        print(f"baseline {label}: {b['settled']} of {s['samples']} settled, median IAE "
              f"{q.get('median', float('nan')):.4g}; the controller has the lower IAE on "
              f"{percent(b['controller_lower_iae_fraction'])} % of the draws")
    for f in files:
        print(f"wrote {f}")
    return 0


def _tune(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from smcgen.pipeline import load_model
    from smcgen.scenario.tune import TuneSpec, tune, tune_json, write_tune_report
    if args.scheduler is not None and not args.scheduler.strip():
        raise _UsageError("--scheduler needs an address (host:port)")
    model = load_model(args.model)
    if not model.scenarios:
        raise ModelError("the model has no scenarios; tuning draws plants around one "
                         "(docs/model-format.md §4)", None, model.source)
    report = _folder(args.report, Path("reports") / model.name / "tune")
    tuned = Path(args.out) if args.out else report / f"{Path(args.model).stem}.tuned.yaml"
    if tuned.is_dir():
        raise _UsageError(f"--out {tuned} is a folder; give the tuned model's file name")
    if tuned.resolve() == Path(args.model).resolve():
        raise _UsageError(f"--out {tuned} is the model file itself; give another file (the "
                          "original is kept to compare with)")
    if tuned.suffix.lower() not in (".yaml", ".yml"):
        raise _UsageError(f"--out {tuned}: give a .yaml file name")
    spec = TuneSpec(samples=args.samples, seed=args.seed, spread=args.spread,
                    delay_spread=args.delay_spread, max_evals=args.max_evals,
                    check_seed=args.check_seed, workers=args.workers, scheduler=args.scheduler)
    bar = tqdm(total=args.max_evals, unit="candidate", file=sys.stderr, leave=False,
               disable=True if args.no_progress else None)

    def progress(k, total, best):
        bar.update(k - bar.n)
        bar.set_postfix_str(f"best {best:.4g}")
    try:
        res = tune(model, args.scenario, spec, report / "build", progress)
    finally:
        bar.close()
    files = write_tune_report(res, report, tuned)
    if args.json:
        sys.stdout.write(json.dumps(tune_json(res, tuned), indent=2, allow_nan=False) + "\n")
        return 0
    from smcgen.sim.tune_report import tune_text
    print(tune_text(res, files))
    return 0


def _identify(args) -> int:
    import re
    from pathlib import Path

    from smcgen.errors import ModelError
    from smcgen.files import Staged
    from smcgen.model.identify import identify, model_text, plot_fit, step_from_data, step_from_tf
    path = Path(args.data)
    if args.out and args.plot and Path(args.out).absolute() == Path(args.plot).absolute():
        raise _UsageError(f"--out and --plot both name {args.out}; give two files")
    time_unit, limits = "time unit", None
    if path.suffix.lower() == ".csv":
        from smcgen.model import load_step_response
        t, y = step_from_data(load_step_response(path))
    else:
        from smcgen.pipeline import load_model
        model = load_model(path)
        if model.transfer is None or len(model.transfer) != 1:
            raise ModelError("identification from a model file needs a SISO transfer_function",
                             None, str(path))
        t, y = step_from_tf(model.transfer[0][0], source=str(path))
        time_unit, limits = model.time_unit, model.input_limits
    res = identify(args.model, t, y, source=path.name)
    # both files are rendered first and written together: neither appears without the other
    st = Staged()
    if args.out:
        out = Path(args.out)
        name = re.sub(r"[^a-z0-9_]+", "_", out.stem.lower()).strip("_") or "identified"
        if not name[0].isalpha():
            name = "m_" + name
        st.add(out, model_text(res, name, time_unit, limits))
    if args.plot:
        st.add(args.plot, plot_fit(res, None, time_unit))
    st.commit(make_folders=False)
    if args.json:
        sys.stdout.write(json.dumps(res.json(), indent=2) + "\n")
        return 0
    print(f"{res.kind.upper()} fit of {path.name}: "
          + ", ".join(f"{k} = {v:.6g}" for k, v in res.params.items())
          + f"; NRMSE {100 * res.nrmse:.3f} %")
    for f in (args.out, args.plot):
        if f:
            print(f"wrote {f}")
    return 0


def _report(args) -> int:
    from pathlib import Path

    from smcgen.pipeline import load_model
    from smcgen.scenario.derivation import write_derivation_report
    model = load_model(args.model)
    if model.controller is None:
        raise _UsageError(f"{model.source}: the model has no controller section; the "
                          "derivation report shows a controller's design (add 'controller:', "
                          "docs/model-format.md §3)")
    out = _folder(args.out, Path("reports") / model.name / "derivation")
    for f in write_derivation_report(model, out, args.format, args.scenario):
        print(f"wrote {f}")
    return 0


def _regenerate(args) -> int:
    from smcgen.pipeline import regenerate
    rows = regenerate(args.models, args.out, check=args.check)
    for name, status in rows:
        print(f"{name:28s} {status}")
    stale = [n for n, s in rows if s == "stale"]
    if stale:
        print(f"stale: {', '.join(stale)}; run `smcgen regenerate`", file=sys.stderr)
        return 1
    return 0


def _resolved_settings(an):
    """The controller settings, defaults filled (docs/model-format.md §3), or a note why not."""
    from smcgen.ir import thaw
    from smcgen.pipeline import synthesize
    from smcgen.schemes import scheme_names
    if an.model.controller is None or an.model.controller.get("scheme") not in scheme_names():
        return None, None, []
    try:
        law = synthesize(an)
    except SmcgenError as exc:
        return None, f"controller settings not resolved: {exc}", []
    settings = thaw(law.settings)
    settings.pop("scheme", None)
    for key in ("title", "time_unit"):
        settings.pop(key, None)
    return settings, None, list(law.notes)


def _analyze(args) -> int:
    from smcgen.pipeline import analysis_json, analysis_text, analyze, load_model
    an = analyze(load_model(args.model))
    settings, note, law_notes = _resolved_settings(an)
    if args.json:
        obj = analysis_json(an)
        if settings is not None:
            obj["controller"]["settings"] = settings
            obj["controller"]["notes"] = law_notes
        if note:
            obj["notes"].append(note)
        sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False, default=float) + "\n")
    else:
        sys.stdout.write(analysis_text(an))
        if settings is not None:
            derived = settings.pop("derived", None) or {}
            sys.stdout.write("Controller settings used (defaults filled):\n")
            for k, v in settings.items():
                sys.stdout.write(f"  {k}: {v}\n")
            if derived:
                sys.stdout.write("Derived from the model's scales (docs/tuning.md):\n")
                for k, rule in derived.items():
                    sys.stdout.write(f"  {k}: {rule}\n")
            for text in law_notes:
                sys.stdout.write(f"Design note: {text}\n")
            failed = settings.get("assumption_warnings") or []
            if failed:
                # the verdict above is about the process; these are about this design of it
                scheme = settings.get("scheme") or (an.controller or {}).get("scheme")
                sys.stdout.write(f"WARNING: the {scheme} design rests on "
                                 f"{len(failed)} assumption(s) that do not hold for this "
                                 "model; the verdict above is about the process, not this "
                                 "design: check it with simulate and montecarlo before use:\n")
                for text in failed:
                    sys.stdout.write(f"  - {text}\n")
        if note:
            sys.stdout.write(f"Note: {note}\n")
    return 0


def _compile(args) -> int:
    from pathlib import Path

    from smcgen.pipeline import compile, model_name
    name = model_name(Path(args.model)) or "model"
    out = _folder(args.out, Path("build") / name)
    ctrl = compile(args.model, out)
    man = ctrl.manifest
    for fname in man["files"] + [f"{ctrl.name}.manifest.json"]:
        print(f"wrote {out / fname}")
    print(f"library {out / ('lib' + ctrl.name + '.so')}")
    print(f"{man['version_string']} ({man['scheme']}, NY={man['sizes']['NY']}, "
          f"NU={man['sizes']['NU']})")
    return 0


def _fmu(args) -> int:
    from pathlib import Path

    from smcgen.codegen.fmi import seconds_per_time_unit
    from smcgen.pipeline import export_fmu, load_model
    model = load_model(args.model)
    out = _folder(args.out, Path("build") / model.name)
    print(f"wrote {export_fmu(model, out)}")
    if seconds_per_time_unit(model.time_unit) is None:
        print(f"smcgen: warning: time_unit '{model.time_unit}' is not a unit of time smcgen "
              "knows (s, min, h, d, ...): the FMU's time and step are in that unit, not in "
              "seconds; an importer that assumes seconds runs it at another rate",
              file=sys.stderr)
    return 0


def _simulate(args) -> int:
    from pathlib import Path

    from smcgen.pipeline import load_model
    from smcgen.scenario import simulate
    from smcgen.sim.report import METRIC_KEYS, write_report
    model = load_model(args.model)
    if not model.scenarios:
        raise ModelError("the model has no scenarios to simulate; add a 'scenarios:' section "
                         "(docs/model-format.md §4)", None, model.source)
    out = _folder(args.out, Path("reports") / model.name)
    results = simulate(model, args.scenario, out / "build", args.controller)
    ss = model.state_space
    rep = write_report(out, title=model.title, time_unit=model.time_unit,
                       output=str(ss.h) if ss is not None else "y",
                       input_name=ss.input if ss is not None else "u",
                       input_op=ss.operating_point[ss.input] if ss is not None else 0.0,
                       results=results, scenarios=model.scenarios,
                       states=list(ss.states) if ss is not None else None,
                       units=dict(model.units) or None)
    if args.json:
        sys.stdout.write(json.dumps(rep["json"], indent=2, allow_nan=False) + "\n")
        return 0
    rows = [name for name in results] + [
        "  vs " + label for _, _, st in results.values() for label in st.get("baselines") or {}]
    width = max([24] + [len(r) + 1 for r in rows])
    head = f"{'scenario':{width}s}" + "".join(f"{k:>15s}" for k in METRIC_KEYS) + "  flags"
    print(head)

    def cells(met):
        return "".join(f"{'—' if met.get(k) is None else format(met[k], '.4g'):>15s}"
                       for k in METRIC_KEYS)

    for name, (_, met, settings) in results.items():
        print(f"{name:{width}s}{cells(met)}  {met['status_flags']}")
        # the scenario's compare: baselines, on the same plant (status bits: their own)
        for label, (_, bmet) in (settings.get("baselines") or {}).items():
            print(f"{'  vs ' + label:{width}s}{cells(bmet)}")
    # a failed assumption of the design is the same in every scenario that runs it: once
    shared: dict = {}
    for name, (_, _, settings) in results.items():
        for w in settings.get("assumption_warnings") or ():
            shared.setdefault(w, []).append(name)
    for w, names in shared.items():
        where = ("every scenario" if len(names) == len(results) > 1 else
                 f"scenario{'s' if len(names) > 1 else ''} {', '.join(names)}")
        print(f"warning: {where}: {w}")
    for name, (_, _, settings) in results.items():
        own = {f"scenario {name}: {w}" for w in settings.get("assumption_warnings") or ()}
        for w in settings.get("warnings", []):
            if w not in own:
                print(f"warning: {w}")
    for f in rep["files"]:
        print(f"wrote {f}")
    return 0


#: set by the SIGINT handler :func:`main` installs: a Ctrl-C that lands in a C extension's
#: module initialisation comes back as ``ImportError: initialization failed``, not as
#: KeyboardInterrupt, and is still an interruption
_INTERRUPTED: list = []


def _on_sigint(signum, frame):
    _INTERRUPTED.append(signum)
    raise KeyboardInterrupt


def main(argv=None) -> int:
    """Entry point of the ``smcgen`` console script."""
    import signal
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    _INTERRUPTED.clear()
    previous = None
    try:
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:                  # not the main thread: leave the handler alone
        previous = None
    try:
        args = _parser().parse_args(argv)
        debug = args.debug
        code = _run(args)
        if _INTERRUPTED and code != 130:
            raise KeyboardInterrupt
        return code
    except KeyboardInterrupt:
        # Ctrl-C: every file smcgen writes is renamed into place whole (smcgen.files),
        # so stopping here leaves the previous report or none, and no temporary files
        if debug:
            traceback.print_exc()
        print("smcgen: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _run(args) -> int:
    """Run the command; map its failures to one line on stderr and an exit status."""
    from smcgen.scenario.parallel import ClusterError
    try:
        try:
            return {"analyze": _analyze, "compile": _compile, "fmu": _fmu,
                    "simulate": _simulate, "regenerate": _regenerate, "identify": _identify,
                    "montecarlo": _montecarlo, "tune": _tune,
                    "report": _report}[args.command](args)
        except Exception as exc:
            if _INTERRUPTED:
                raise KeyboardInterrupt from exc    # a Ctrl-C turned into another error
            raise
    except BrokenPipeError:
        # the reader of stdout went away (`smcgen ... | head`): stop quietly, as Unix tools do
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except (ModelError, AnalysisError, SynthesisError, _UsageError, ClusterError) as exc:
        if _INTERRUPTED:
            raise KeyboardInterrupt from exc    # a Ctrl-C turned into another error
        # the model file is invalid, asks for something the method cannot do, or the
        # cluster named on the command line is not there
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: error: {exc}", file=sys.stderr)
        return 2
    except SmcgenError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        # the file system refused (permissions, a full disk, a file where a folder goes)
        if args.debug:
            traceback.print_exc()
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"smcgen: error: cannot write or read{where}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the CLI reports every failure in one line
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: internal error: {type(exc).__name__}: {exc} (run with --debug and "
              "report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
