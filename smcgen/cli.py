"""Command line: parse arguments, call the pipeline, print. Nothing else.

Exit status: 0 success, 2 invalid model file (one line on stderr), 1 internal
failure. ``--debug`` shows tracebacks.
"""
from __future__ import annotations

import argparse
import json
import sys
import traceback

from smcgen import __version__
from smcgen.errors import AnalysisError, ModelError, SmcgenError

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
                   help="print the analysis as JSON (model-format.md §6)")
    a.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show tracebacks on errors")
    return p


def _analyze(args) -> int:
    from smcgen.analysis.report import analysis_json, analysis_text
    from smcgen.pipeline import analyze, load_model
    an = analyze(load_model(args.model))
    if args.json:
        sys.stdout.write(json.dumps(analysis_json(an), indent=2, allow_nan=False) + "\n")
    else:
        sys.stdout.write(analysis_text(an))
    return 0


def main(argv=None) -> int:
    """Entry point of the ``smcgen`` console script."""
    args = _parser().parse_args(argv)
    try:
        return {"analyze": _analyze}[args.command](args)
    except (ModelError, AnalysisError) as exc:
        # the model file is invalid, or describes a process the method cannot handle
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: error: {exc}", file=sys.stderr)
        return 2
    except SmcgenError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the CLI reports every failure in one line
        if args.debug:
            traceback.print_exc()
        print(f"smcgen: internal error: {type(exc).__name__}: {exc} (run with --debug and "
              "report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
