"""Cross-checks of the analysis against independent implementations.

- poles and zeros of every shipped nonlinear model's linearization against
  python-control, with A, B, C recomputed by central finite differences;
- zero polynomial roots against python-control's zeros for random linear
  systems (hypothesis), minimum and non-minimum phase, through a model file;
- each Lie derivative step against a finite-difference directional derivative.
"""
from __future__ import annotations

import functools
import random

import control
import numpy as np
import pytest
import sympy as sp
from conftest import NONLINEAR, analysis_of, same_roots
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import smcgen


def _numeric_model(an):
    """Plain-float callables f(x), g(x), h(x) at nominal parameters."""
    m = an.model
    ss = m.state_space
    nom = m.nominal_values()
    x = list(ss.x)
    f = sp.lambdify([x], [sp.sympify(e).xreplace(nom) for e in ss.f], "math")
    g = sp.lambdify([x], [sp.sympify(e).xreplace(nom) for e in ss.g], "math")
    h = sp.lambdify([x], sp.sympify(ss.h).xreplace(nom), "math")
    return x, f, g, h


def _fd_jacobian(fun, n, eps=1e-6):
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        J[:, j] = (np.array(fun(list(e))) - np.array(fun(list(-e)))) / (2 * eps)
    return J


@pytest.mark.parametrize("name", NONLINEAR)
def test_linearization_against_finite_differences_and_python_control(name):
    an = analysis_of(name)
    x, f, g, h = _numeric_model(an)
    n = len(x)
    A = _fd_jacobian(f, n)
    B = np.array(g([0.0] * n))
    C = _fd_jacobian(lambda v: [h(v)] * n, n)[0]
    scale = np.abs(an.linearization.A).max()
    assert np.allclose(A, an.linearization.A, rtol=1e-5, atol=1e-7 * scale)
    assert np.allclose(B, an.linearization.B, rtol=1e-12)
    assert np.allclose(C, an.linearization.C, rtol=1e-6, atol=1e-9)
    sys = control.ss(A, B.reshape(-1, 1), C.reshape(1, -1), 0)
    assert _same_roots(an.linearization.poles, sys.poles(), rtol=1e-5)
    assert _same_roots(an.linearization.zeros, sys.zeros(), rtol=1e-4)


@pytest.mark.parametrize("name", NONLINEAR)
def test_lie_derivatives_against_finite_differences(name):
    an = analysis_of(name)
    m = an.model
    x, f, g, _ = _numeric_model(an)
    nom = m.nominal_values()
    rng = random.Random(7)
    ops = m.state_space.operating_point
    for _ in range(5):
        pt = np.array([rng.uniform(-0.05, 0.05) * max(1.0, abs(ops[s]))
                       for s in m.state_space.states])
        fv = np.array(f(list(pt)))
        gv = np.array(g(list(pt)))
        for k in range(an.relative_degree):
            lk = sp.lambdify([x], an.lie[k], "math")
            lk1 = sp.lambdify([x], an.lie[k + 1], "math")
            eps = 1e-6 / max(1.0, np.linalg.norm(fv))
            fd = (lk(list(pt + eps * fv)) - lk(list(pt - eps * fv))) / (2 * eps)
            assert fd == pytest.approx(lk1(list(pt)), rel=1e-5, abs=1e-7)
        # a = L_g L_f^{ρ-1} h
        lr = sp.lambdify([x], an.lie[an.relative_degree - 1], "math")
        a = sp.lambdify([x], an.normal_form.a.xreplace(nom) if an.normal_form else
                        sp.Add(*[sp.diff(an.lie[an.relative_degree - 1], xi) * gi
                                 for xi, gi in zip(x, [sp.sympify(e).xreplace(nom)
                                                       for e in m.state_space.g])]), "math")
        eps = 1e-6 / max(1.0, np.linalg.norm(gv))
        fd = (lr(list(pt + eps * gv)) - lr(list(pt - eps * gv))) / (2 * eps)
        assert fd == pytest.approx(a(list(pt)), rel=1e-5, abs=1e-8)


@pytest.mark.parametrize("name", [n for n in NONLINEAR if analysis_of(n).minimum_phase])
def test_zero_dynamics_eigenvalues_equal_linear_zeros(name):
    an = analysis_of(name)
    assert _same_roots(an.normal_form.zd_eigenvalues, an.linearization.zeros, rtol=1e-8)


_same_roots = functools.partial(same_roots, atol=1e-8)   # tests/conftest.py


def _linear_model_text(A, B, C) -> str:
    n = len(A)
    names = [f"x{i + 1}" for i in range(n)]
    lines = ["smcgen: 1", "name: random_linear", "states:"]
    lines += [f"  {s}: 0" for s in names]
    lines += ["input: {u: 0}", "output: " + " + ".join(f"({C[j]})*{names[j]}" for j in range(n)),
              "dynamics:"]
    for i in range(n):
        rhs = " + ".join(f"({A[i][j]})*{names[j]}" for j in range(n)) + f" + ({B[i]})*u"
        lines.append(f"  {names[i]}: {rhs}")
    return "\n".join(lines) + "\n"


_entry = st.integers(min_value=-6, max_value=6)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(min_value=2, max_value=4), data=st.data())
def test_zero_polynomial_roots_equal_python_control_zeros(n, data):
    A = [[data.draw(_entry) for _ in range(n)] for _ in range(n)]
    B = [data.draw(_entry) for _ in range(n)]
    C = [data.draw(_entry) for _ in range(n)]
    An, Bn, Cn = np.array(A, float), np.array(B, float).reshape(-1, 1), np.array(C, float)
    # the input must reach the output: C Adj(sI - A) B not identically zero
    markov = [float((Cn @ np.linalg.matrix_power(An, k) @ Bn)[0]) for k in range(n)]
    assume(any(abs(v) > 0 for v in markov))
    # minimal realizations: then the invariant zeros python-control computes are exactly the
    # roots of the adjugate numerator (no decoupling zeros)
    assume(np.linalg.matrix_rank(control.ctrb(An, Bn)) == n)
    assume(np.linalg.matrix_rank(control.obsv(An, Cn.reshape(1, -1))) == n)
    theirs = control.ss(An, Bn, Cn.reshape(1, -1), 0).zeros()
    # well-conditioned zeros only: distinct and finite
    assume(all(abs(z) < 1e3 for z in theirs))
    assume(all(abs(a - b) > 1e-2 for i, a in enumerate(theirs) for b in theirs[i + 1:]))
    an = smcgen.analyze(smcgen.load_model_text(_linear_model_text(A, B, C)))
    assert _same_roots(an.linearization.zeros, theirs)
    # a zero on the imaginary axis (python-control returns it with roundoff) is not min. phase
    assert an.minimum_phase == bool(all(z.real < -1e-9 for z in theirs))
    assert an.relative_degree == next(k + 1 for k, v in enumerate(markov) if v != 0)


def test_ch5_observer_reduced_error_dynamics_appendix_d():
    # Appendix D: A_r = [[-4, 0.8796], [3, -3.6388]], C_r = [0, 1.7592] (printed, 4 decimals)
    from smcgen.synthesis.observer import observer_gains
    an = analysis_of("ch5_cstr")
    m = an.model
    nom = m.nominal_values()
    f = [sp.sympify(e).xreplace(nom) for e in m.state_space.f]
    for poles in ([-2, -2], [-4, -4]):
        og = observer_gains(m.state_space.states, f, m.state_space.x, "x3", poles, 2.0)
        assert np.allclose(og.A_r, [[-4, 0.8796], [3, -3.6388]], atol=6e-5)
        assert np.allclose(og.C_r, [0, 1.7592], atol=6e-5)
        K = np.array([og.gains["x1"], og.gains["x2"]])
        eig = np.linalg.eigvals(og.A_r - np.outer(K / og.gains["x3"], og.C_r))
        assert np.allclose(np.sort(eig.real), poles, atol=1e-6)   # double pole: sqrt(eps)
        assert np.allclose(eig.imag, 0, atol=1e-6)
        # characteristic polynomial is exact to 1e-9
        assert np.allclose(np.poly(og.A_r - np.outer(K / og.gains["x3"], og.C_r)),
                           np.poly(poles), atol=1e-9)
