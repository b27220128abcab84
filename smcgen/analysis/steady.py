"""Steady state at the operating input, refined from the operating point by bounded Newton steps.

In: the process's dX/dt in deviation variables at the nominal parameters and
the operating input, and the deviation states. Out: the deviations of the
nearest steady state, or None when Newton's method does not find one from
the operating point (the analysis then reports the given operating point).

The work is bounded (smcgen.budgets, docs/budgets.md): at most
NEWTON_MAX_ITERATIONS damped Newton steps in double precision, each halving
its step at most NEWTON_MAX_HALVINGS times while the residual does not
decrease or is not finite (a square root of a negative level), then at most
NEWTON_POLISH_STEPS Newton steps in NEWTON_DIGITS-digit arithmetic, so that
the result is the 30-digit root, as ``sympy.nsolve`` gave before it was
replaced: nsolve's iteration has no bound of its own, and on a square-root
tank with tiny or huge coefficients it never returned.
"""
from __future__ import annotations

from collections.abc import Sequence

import mpmath
import numpy as np
import sympy as sp

from smcgen import budgets
from smcgen.symbolic import numeric_function

__all__ = ["refine_steady_state"]


def _finite(v: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(v)))


def _float_newton(F, J, n: int) -> np.ndarray | None:
    """Damped Newton from 0 in double precision; None if it fails within the budget."""
    x = np.zeros(n)
    fx = np.asarray(F(*x), dtype=float).ravel()
    if not _finite(fx):
        return None
    for _ in range(budgets.NEWTON_MAX_ITERATIONS):
        norm = float(np.linalg.norm(fx))
        if norm == 0.0:
            return x
        jx = np.asarray(J(*x), dtype=float).reshape(n, n)
        if not _finite(jx):
            return None
        try:
            dx = np.linalg.solve(jx, -fx)
        except np.linalg.LinAlgError:
            return None
        if not _finite(dx):
            return None
        small = float(np.linalg.norm(dx)) <= 1e-13 * (1.0 + float(np.linalg.norm(x)))
        step = 1.0
        for _ in range(budgets.NEWTON_MAX_HALVINGS):
            xn = x + step * dx
            fn = np.asarray(F(*xn), dtype=float).ravel()
            if _finite(fn) and float(np.linalg.norm(fn)) < norm:
                break
            step *= 0.5
        else:
            # no decrease: at the rounding floor of the residual (converged) or stuck
            return x if small else None
        x, fx = xn, fn
        if small:
            return x
    return x


def _polish(F, J, x0: np.ndarray):
    """Newton steps in NEWTON_DIGITS digits from x0; the root as mpf values or None."""
    n = len(x0)
    with mpmath.workdps(budgets.NEWTON_DIGITS):
        x = mpmath.matrix([mpmath.mpf(float(v)) for v in x0])
        tol = mpmath.mpf(10) ** (-(budgets.NEWTON_DIGITS - 2))

        def at(fun, v):
            out = fun(*[v[i] for i in range(n)])
            return mpmath.matrix(out if isinstance(out, (list, mpmath.matrix)) else [out])

        for _ in range(budgets.NEWTON_POLISH_STEPS):
            dx = mpmath.lu_solve(at(J, x), -at(F, x))
            x = x + dx
            if mpmath.norm(dx) <= tol * (1 + mpmath.norm(x)):
                break
        # sympy.nsolve's acceptance test (verify=True): |F|^2 below 2^10 machine epsilons
        if not mpmath.norm(at(F, x)) ** 2 < mpmath.eps * 2 ** 10:
            return None
        root = [x[i] for i in range(n)]
        if any(mpmath.im(v) != 0 for v in root):
            return None
        return [mpmath.re(v) for v in root]


def refine_steady_state(f_abs: Sequence[sp.Expr], x: Sequence[sp.Symbol]) -> list | None:
    """Deviations (mpf, NEWTON_DIGITS digits) of the steady state nearest the operating point.

    ``f_abs`` is dX/dt in the deviations ``x`` (not shifted by the equilibrium
    residual). None when the bounded iteration does not converge, a value is not
    finite or real on the way, or the Jacobian is singular.

    Examples
    --------
    A tank with outflow k sqrt(h): h' = q - k sqrt(h), written around h = 3.9 (the
    steady level for q = 1, k = 0.5 is 4):

    >>> x = sp.Symbol("x", real=True)
    >>> dev = refine_steady_state([1 - sp.Rational(1, 2)*sp.sqrt(x + sp.Rational(39, 10))], [x])
    >>> float(dev[0])
    0.1
    """
    x = list(x)
    n = len(x)
    f_abs = [sp.sympify(e) for e in f_abs]
    jac = sp.Matrix(f_abs).jacobian(sp.Matrix(x))
    try:
        F = numeric_function(x, f_abs)
        J = numeric_function(x, jac)
        Fm = numeric_function(x, f_abs if n > 1 else f_abs[0], "mpmath")
        Jm = numeric_function(x, jac, "mpmath")
    except (SyntaxError, RecursionError, TypeError, ValueError, NameError):
        return None
    try:
        with np.errstate(all="ignore"):
            x0 = _float_newton(F, J, n)
        if x0 is None:
            return None
        return _polish(Fm, Jm, x0)
    except (ValueError, TypeError, ZeroDivisionError, OverflowError, ArithmeticError,
            np.linalg.LinAlgError):
        return None
