"""The linear fast path (smcgen.analysis.lti) against python-control and the exact path.

Random stable-ish linear systems, minimal (so that the invariant zeros python-control
computes are the roots of the adjugate numerator), with well separated zeros: relative
degree from the Markov parameters, zeros from the Rosenbrock pencil, the zero polynomial;
then through a model file of MIN_STATES states or more, where the analysis takes the
fast path, against python-control and against the exact 40-digit path of smaller models.
"""
from __future__ import annotations

import functools
import sys

import control
import numpy as np
import pytest
from conftest import ROOT, same_roots
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import smcgen
from smcgen import budgets
from smcgen.analysis import lti

sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_analysis_scaling import backmixed_cascade_yaml  # noqa: E402

_same_roots = functools.partial(same_roots, atol=1e-7)   # tests/conftest.py


def _random_system(rng, n, sparse_c=False):
    A = rng.integers(-4, 5, size=(n, n)).astype(float) - 3 * np.eye(n)
    B = rng.integers(-3, 4, size=n).astype(float)
    C = rng.integers(-3, 4, size=n).astype(float)
    if sparse_c:                    # higher relative degree: C sees few states, B hits one
        B = np.zeros(n)
        B[0] = 1.0
        A = np.diag(rng.uniform(-3, -1, n)) + np.diag(rng.uniform(0.5, 2, n - 1), -1)
        A += np.triu(rng.integers(-1, 2, size=(n, n)).astype(float) * 0.3, 1)
        C = np.zeros(n)
        k = int(rng.integers(1, n))
        C[k] = 1.0
        C[:k] = rng.integers(-1, 2, size=k) * 0.5
    return A, B, C


def _minimal_and_well_conditioned(A, B, C, zeros) -> bool:
    n = len(A)
    if np.linalg.matrix_rank(control.ctrb(A, B.reshape(-1, 1))) < n:
        return False
    if np.linalg.matrix_rank(control.obsv(A, C.reshape(1, -1))) < n:
        return False
    return (all(abs(z) < 1e2 for z in zeros)
            and all(abs(a - b) > 1e-1 for i, a in enumerate(zeros) for b in zeros[i + 1:]))


def _markov_rho(A, B, C):
    v = B.copy()
    for k in range(1, len(A) + 1):
        if abs(C @ v) > 1e-9:
            return k
        v = A @ v
    return None


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), n=st.integers(2, 12), sparse=st.booleans())
def test_relative_degree_and_zeros_equal_python_control(seed, n, sparse):
    A, B, C = _random_system(np.random.default_rng(seed), n, sparse)
    rho = _markov_rho(A, B, C)
    assume(rho is not None)
    theirs = control.ss(A, B.reshape(-1, 1), C.reshape(1, -1), 0).zeros()
    assume(_minimal_and_well_conditioned(A, B, C, list(theirs)))
    assert lti.markov_relative_degree(A, B, C) == rho
    mine = lti.invariant_zeros(A, B, C)
    assert len(mine) == n - rho
    assert _same_roots(mine, theirs)
    P = lti.zero_polynomial(A, B, C, mine, rho)
    assert len(P) == n
    # P(s) = C Adj(sI - A) B = det(sI - A) G(s): compare at a test point
    s0 = 0.37 + 1.1j
    G = (C @ np.linalg.solve(s0 * np.eye(n) - A, B))
    det = np.prod(s0 - np.linalg.eigvals(A))
    assert abs(np.polyval(P, s0) - det * G) <= 1e-6 * max(1.0, abs(det * G))


def _model_text(A, B, C) -> str:
    n = len(A)
    names = [f"x{i + 1}" for i in range(n)]
    lines = ["smcgen: 1", "name: random_linear", "states:"]
    lines += [f"  {s}: 0" for s in names]
    out = " + ".join(f"({float(C[j])!r})*{names[j]}" for j in range(n))
    lines += ["input: {u: 0}", "output: " + out, "dynamics:"]
    for i in range(n):
        rhs = (" + ".join(f"({float(A[i][j])!r})*{names[j]}" for j in range(n))
               + f" + ({float(B[i])!r})*u")
        lines.append(f"  {names[i]}: {rhs}")
    return "\n".join(lines) + "\n"


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), n=st.integers(lti.MIN_STATES, lti.MIN_STATES + 4),
       sparse=st.booleans())
def test_fast_path_analysis_equals_python_control(seed, n, sparse):
    A, B, C = _random_system(np.random.default_rng(seed), n, sparse)
    rho = _markov_rho(A, B, C)
    assume(rho is not None)
    theirs = control.ss(A, B.reshape(-1, 1), C.reshape(1, -1), 0).zeros()
    assume(_minimal_and_well_conditioned(A, B, C, list(theirs)))
    assume(all(abs(z.real) > 1e-6 for z in theirs))
    an = smcgen.analyze(smcgen.load_model_text(_model_text(A, B, C)))
    assert an.relative_degree == rho
    assert _same_roots(an.linearization.zeros, theirs)
    assert an.minimum_phase == bool(all(z.real < 0 for z in theirs))
    assert np.allclose(an.linearization.A, A) and np.allclose(an.linearization.B, B)


@pytest.mark.parametrize("seed", range(4))
def test_fast_path_agrees_with_the_exact_path(seed, monkeypatch):
    n = lti.MIN_STATES
    A, B, C = _random_system(np.random.default_rng(seed), n, sparse_c=True)
    text = _model_text(A, B, C)
    fast = smcgen.analyze(smcgen.load_model_text(text))
    monkeypatch.setattr(lti, "MIN_STATES", budgets.MAX_STATES + 1)   # the exact path
    exact = smcgen.analyze(smcgen.load_model_text(text))
    assert fast.relative_degree == exact.relative_degree
    assert fast.minimum_phase == exact.minimum_phase
    assert _same_roots(fast.linearization.zeros, exact.linearization.zeros, rtol=1e-5)
    Pf = np.array(fast.linearization.zero_polynomial)
    Pe = np.array(exact.linearization.zero_polynomial)
    assert np.allclose(Pf, Pe, rtol=1e-6, atol=1e-9 * np.max(np.abs(Pe)))
    assert fast.steady_state == pytest.approx(exact.steady_state, abs=1e-12)


def test_a_150_state_linear_model_is_analysed_within_the_default_budgets():
    """150 tanks with back-mixing (tridiagonal A), fed and measured at tank 1 (the
    benchmark's model file): the analysis runs under the shipped budgets (MAX_LINEAR_STATES)
    and its poles and DC gain equal the ones computed here from the matrices written out
    independently of the file."""
    n, D, R, k = 150, 1.0, 0.5, 0.2
    A = np.zeros((n, n))
    for i in range(1, n + 1):
        A[i - 1, i - 1] = -D - k - (R if i < n else 0.0)
        if i > 1:
            A[i - 1, i - 2] = D
        if i < n:
            A[i - 1, i] = R
    B = np.zeros(n)
    B[0] = D
    C = np.zeros(n)
    C[0] = 1.0
    an = smcgen.analyze(smcgen.load_model_text(backmixed_cascade_yaml(n, D, R, k)))
    assert an.relative_degree == 1 and len(an.linearization.zeros) == n - 1
    assert _same_roots(an.linearization.poles, np.linalg.eigvals(A), rtol=1e-8, atol=1e-10)
    dc = -C @ np.linalg.solve(A, B)
    ours = an.linearization.zero_polynomial[-1] / np.prod(-np.asarray(an.linearization.poles))
    assert complex(ours).real == pytest.approx(dc, rel=1e-6)
