"""Fuzzing the model stage and the analysis (issue #9, item 8).

Whatever the text of a model file, loading and analysing it ends, within a few
seconds, either in a result or in one of smcgen's own errors (an
:class:`~smcgen.errors.SmcgenError`; the expression parser's ``ExprError`` when
it is called directly). Two kinds of input are generated:

- expressions from the model grammar and just outside it (extreme numbers,
  high powers, wrong arities, stray characters), parsed directly and inside a
  small model;
- whole model documents: the shipped models (and two small ones) with numbers
  swapped for extreme values, expressions replaced by generated ones, keys
  dropped, values of the wrong type, chains of ``let:`` helpers added, and
  lines duplicated or deleted, so that most inputs pass the schema and reach
  the equilibrium check, the Lie derivatives and the steady-state refinement.

Every bad input found becomes ``tests/corpus/fuzz/NAME.yaml`` with
``NAME.expected`` (substrings of the message, one a line), checked below.
The default run tries a few hundred inputs; ``-m slow`` tries 20 000 of each kind.
"""
from __future__ import annotations

import json
import math
import time

import pytest
import sympy as sp
import yaml
from conftest import MODELS, TESTS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smcgen.errors import AnalysisError, ModelError, SmcgenError, SynthesisError
from smcgen.model.expr import FUNCTIONS, ExprError, parse_expr
from smcgen.model.loader import load_model_text
from smcgen.pipeline import analysis_json, analyze

CORPUS = TESTS / "corpus" / "fuzz"
SEEDS = sorted(MODELS.glob("*.yaml")) + [TESTS / "models" / "guard_test.yaml"]
SEED_TEXTS = {p.stem: p.read_text() for p in SEEDS}
SEED_TEXTS["tank"] = """smcgen: 1
name: tank
parameters: {A: 1.0, k: 0.5}
uncertain:
  e: {nominal: 0.0, range: [-0.1, 0.1]}
states: {h: 4.0}
input: {q: 1.0}
output: h
let:
  out: k*sqrt(h)
dynamics: {h: (q - out)/A}
uncertainty: {h: e*(q - q_op)}
"""

#: Wall-clock bound of one example; the budgets keep every input far below it.
DEADLINE_MS = 5000
SLOW_EXAMPLES = 20_000

EXTREME_NUMBERS = [0, -0.0, 1, -1, 2, 0.5, 100, 101, -101, 1e9, 1e308, -1e308, 1e-320,
                   5e-324, 1e-300, 1e300, 10**30, -(10**30), 2**64, 10**400,
                   math.nan, math.inf, -math.inf, 3.0e-7, 1.25, 407.15]
WEIRD_VALUES = ["abc", "", "x", "1/0", "__import__('os')", [], [1, 2], {}, {"a": 1}, None,
                True, "1e999", "9**9**9", "sqrt(-1)", "log(0)", "-" * 60 + "1"]


def _number_text(v) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    return repr(v)


def expressions(names):
    """Expression texts over ``names``: the grammar, with extreme numbers and high powers."""
    names = list(names) or ["x"]
    leaf = st.one_of(st.sampled_from(names),
                     st.sampled_from([_number_text(v) for v in EXTREME_NUMBERS]),
                     st.integers(-1000, 1000).map(str),
                     st.floats(allow_nan=False, allow_infinity=False).map(repr))
    ops = ["+", "-", "*", "/", "**"]

    def extend(children):
        return st.one_of(
            st.tuples(children, st.sampled_from(ops), children)
            .map(lambda t: f"({t[0]}){t[1]}({t[2]})"),
            st.tuples(children, st.sampled_from(ops), children).map(lambda t: "".join(t)),
            st.tuples(children, st.sampled_from(["**"]),
                      st.sampled_from(["2", "50", "100", "101", "1e9", "0.5", "-1", "n"]))
            .map(lambda t: f"({t[0]}){t[1]}{t[2]}"),
            st.tuples(st.sampled_from(sorted(FUNCTIONS)),
                      st.lists(children, min_size=1, max_size=3))
            .map(lambda t: f"{t[0]}({', '.join(t[1])})"),
            children.map(lambda c: f"-({c})"),
        )

    grammar = st.recursive(leaf, extend, max_leaves=24)
    junk = st.text(alphabet="xyu0123456789.+-*/()e_ ,[]'\"@:!=\x00\u00e9", max_size=24)
    return st.one_of(grammar, grammar, grammar, junk)


def _paths(node, path=(), _seen=None):
    """(path, value) of every node below the top of a parsed YAML document.

    A mutation may put a mapping inside itself (the 20 000-example run drew one, and this
    generator recursed until Python's limit): a node already on the current path is not
    entered again, so the walk ends on a cyclic document too."""
    seen = (_seen or frozenset()) | {id(node)}
    if isinstance(node, dict):
        for k, v in node.items():
            yield path + (k,), v
            if id(v) not in seen:
                yield from _paths(v, path + (k,), seen)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield path + (i,), v
            if id(v) not in seen:
                yield from _paths(v, path + (i,), seen)


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _drop(doc, path):
    node = doc
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


def _model_names(doc) -> list:
    names = []
    for section in ("parameters", "uncertain", "states", "input", "let"):
        sec = doc.get(section)
        if isinstance(sec, dict):
            names += [str(k) for k in sec]
            if section in ("states", "input"):
                names += [f"{k}_op" for k in sec]
    return names or ["x"]


_EXPR_SECTIONS = ("dynamics", "let", "output", "uncertainty", "parameters", "states",
                  "input", "uncertain", "delay", "input_limits", "region", "normal_form")


@st.composite
def model_documents(draw):
    """A seed model with one to four mutations, as YAML text."""
    seed = draw(st.sampled_from(sorted(SEED_TEXTS)))
    doc = yaml.safe_load(SEED_TEXTS[seed])
    names = _model_names(doc)
    if "states" in doc and draw(st.booleans()):
        # so that a changed operating value still reaches the analysis
        doc["equilibrium_tolerance"] = 1e300
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 2, 3, 4]))):
        kind = draw(st.sampled_from(["number", "number", "expr", "expr", "expr", "drop",
                                     "value", "let_chain", "exponent"]))
        paths = [(p, v) for p, v in _paths(doc) if p[0] != "smcgen" or
                 draw(st.integers(0, 9)) == 0]
        if not paths:
            break
        if kind == "number":
            nums = [p for p, v in paths if isinstance(v, (int, float))
                    and not isinstance(v, bool)]
            if nums:
                _set(doc, draw(st.sampled_from(nums)), draw(st.sampled_from(EXTREME_NUMBERS)))
        elif kind == "expr":
            spots = [p for p, v in paths if p[0] in _EXPR_SECTIONS
                     and isinstance(v, (str, int, float)) and not isinstance(v, bool)]
            if spots:
                _set(doc, draw(st.sampled_from(spots)), draw(expressions(names)))
        elif kind == "drop":
            _drop(doc, draw(st.sampled_from([p for p, _ in paths])))
        elif kind == "value":
            _set(doc, draw(st.sampled_from([p for p, _ in paths])),
                 draw(st.sampled_from(WEIRD_VALUES)))
        elif kind == "let_chain":
            states = [str(s) for s in (doc.get("states") or {})] if isinstance(
                doc.get("states"), dict) else []
            if states and isinstance(doc.get("dynamics"), dict):
                base = draw(st.sampled_from(states))
                step = draw(st.sampled_from(["(a{p} + 1)**{e}", "a{p}*{b} + a{p}",
                                             "a{p}*a{p}", "exp(a{p})", "a{p}**{e} - a{p}",
                                             "sqrt(a{p}**2 + 1)", "max(a{p}, {b}) + a{p}"]))
                length = draw(st.integers(2, 40))
                expo = draw(st.sampled_from([2, 3, 50, 100]))
                let = dict(doc.get("let") or {}) if isinstance(doc.get("let"), dict) else {}
                let["a0"] = f"{base} - {base}_op"
                for i in range(1, length + 1):
                    let[f"a{i}"] = step.format(p=i - 1, e=expo, b=base)
                doc["let"] = let
                target = draw(st.sampled_from(sorted(doc["dynamics"])))
                tail = (f"a{length} - a{length}" if draw(st.booleans()) else f"a{length}")
                doc["dynamics"][target] = f"{doc['dynamics'][target]} + 1e-9*({tail})"
        elif kind == "exponent":
            if isinstance(doc.get("parameters"), dict) and isinstance(doc.get("dynamics"),
                                                                        dict):
                doc["parameters"]["n_exp"] = draw(st.sampled_from([2, 50, 101, 1e9, 10**30,
                                                                   -1e9, 0.5, 1e-320]))
                where = draw(st.sampled_from(["dynamics", "output", "parameters"]))
                states = list(doc.get("states") or {"x": 0}) if isinstance(
                    doc.get("states"), dict) else ["x"]
                s = draw(st.sampled_from([str(v) for v in states]))
                if where == "dynamics":
                    tgt = draw(st.sampled_from(sorted(doc["dynamics"])))
                    doc["dynamics"][tgt] = f"{doc['dynamics'][tgt]} + 1e-9*(({s})**n_exp)"
                elif where == "output":
                    doc["output"] = f"({s})**n_exp"
                else:
                    doc["parameters"]["p_exp"] = draw(st.sampled_from(["2**n_exp",
                                                                       "n_exp**n_exp",
                                                                       "(1 + n_exp)**2"]))
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    lines = text.splitlines()
    edit = draw(st.sampled_from(["none"] * 8 + ["duplicate", "delete"]))
    if edit != "none" and len(lines) > 2:
        i = draw(st.integers(1, len(lines) - 1))
        if edit == "duplicate":
            lines.insert(i, lines[i])
        else:
            del lines[i]
        text = "\n".join(lines) + "\n"
    return text


def run_model(text: str, analyse: bool = True) -> str:
    """Load (and analyse) a model text; its result or smcgen's error message, as text.

    Anything that is not an SmcgenError propagates, so that hypothesis reports it.
    """
    try:
        model = load_model_text(text, "fuzz.yaml")
        if not analyse:
            return ""
        return json.dumps(analysis_json(analyze(model)), default=str)
    except SmcgenError as exc:
        return str(exc)


def run_expression(text: str, names: dict):
    try:
        return parse_expr(text, names)
    except ExprError as exc:
        assert 0 <= exc.offset <= max(len(text), 1)
        return None


_X = {n: sp.Symbol(n, real=True) for n in ("x", "y", "u", "k", "n")}
_X_MODEL = ("smcgen: 1\nname: m\nparameters: {k: 0.5, n: 3}\nstates: {x: 1.0, y: 0}\n"
            "input: {u: 0}\noutput: x\ndynamics:\n  x: -(x - x_op) + u + 1e-9*(%s)\n"
            "  y: -y + x - x_op\n")
_SETTINGS = dict(deadline=DEADLINE_MS, suppress_health_check=list(HealthCheck),
                 derandomize=True, database=None)
#: The long runs share the machine with other work for tens of minutes: a deadline four
#: times longer still catches a hang or a blow-up, not a busy core (the 20 000-example
#: run once took 8.1 s on an input that takes 2 s alone).
_SLOW_SETTINGS = {**_SETTINGS, "deadline": 4 * DEADLINE_MS}


@settings(max_examples=300, **_SETTINGS)
@given(expressions(list(_X)))
def test_fuzz_expressions(text):
    run_expression(text, _X)


@settings(max_examples=60, **_SETTINGS)
@given(expressions(["x", "y", "u", "k", "n", "x_op"]))
def test_fuzz_expression_in_a_model(text):
    run_model(_X_MODEL % text.replace("\n", " "))


@settings(max_examples=120, **_SETTINGS)
@given(model_documents())
def test_fuzz_model_documents(text):
    run_model(text)


@pytest.mark.slow
@settings(max_examples=SLOW_EXAMPLES, **_SLOW_SETTINGS)
@given(expressions(list(_X)))
def test_fuzz_expressions_long(text):
    run_expression(text, _X)


@pytest.mark.slow
@settings(max_examples=SLOW_EXAMPLES, **_SLOW_SETTINGS)
@given(model_documents())
def test_fuzz_model_documents_long(text):
    run_model(text)


CORPUS_FILES = sorted(CORPUS.glob("*.yaml"))


def test_corpus_is_complete():
    assert len(CORPUS_FILES) >= 10
    assert all(f.with_suffix(".expected").is_file() for f in CORPUS_FILES)


@pytest.mark.parametrize("path", CORPUS_FILES, ids=[p.stem for p in CORPUS_FILES])
def test_fuzz_corpus(path):
    """A found input ends in the expected message (or result), in bounded time."""
    start = time.perf_counter()
    try:
        out = json.dumps(analysis_json(analyze(load_model_text(path.read_bytes(),
                                                                path.name))))
    except (ModelError, AnalysisError, SynthesisError) as exc:
        out = str(exc)
    assert time.perf_counter() - start < DEADLINE_MS / 1000
    for fragment in path.with_suffix(".expected").read_text().splitlines():
        if fragment.strip():
            assert fragment in out, out
