"""Linear fast path: a state-space process that is affine in the states, by numeric linear algebra.

In: f, g, h of the deviation model (f affine in x, g constant, h affine) and the states.
Out: the float matrices A = ∂f/∂x, B = g, C = ∂h/∂x and the offset r = f(0); from them
the relative degree min{k : C A^{k-1} B ≠ 0}, the zeros as the finite generalized
eigenvalues of the Rosenbrock pencil ([[A, B], [C, 0]], diag(I, 0)), the zero
polynomial C Adj(sI − A) B = C A^{ρ-1} B · Π(s − z_i) (4.8) and the steady state
A x = −r.

The exact 40-digit paths (symbolic adjugate, characteristic polynomials by
Berkowitz, 30-digit Newton) cost O(n⁴) in exact or multi-precision arithmetic; from
:data:`MIN_STATES` states on, the analysis of an affine model takes these instead
(O(n³) in doubles). Every shipped and test model has fewer states, so their results are
those of the exact paths (docs/architecture-decisions.md, decision 89).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import sympy as sp

from smcgen.analysis.derivative import Differentiator

__all__ = ["MIN_STATES", "AffineModel", "affine_model", "markov_relative_degree",
           "invariant_zeros", "zero_polynomial", "steady_state"]

#: Fewest states for which an affine model is analysed by the fast path.
MIN_STATES = 9


@dataclass(frozen=True)
class AffineModel:
    """ẋ = A x + B u + r, y = C x + d (deviation variables, floats)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    r: np.ndarray


def _number(e) -> float | None:
    e = sp.sympify(e)
    if not e.is_number:
        return None
    try:
        v = complex(e.evalf(17))
    except (TypeError, ValueError):
        return None
    if v.imag != 0 or not np.isfinite(v.real):
        return None
    return v.real


def affine_model(f: Sequence, g: Sequence, h, x: Sequence[sp.Symbol],
                 diff: Differentiator | None = None) -> AffineModel | None:
    """The matrices of an affine process, or None when f, g or h is not affine
    (a first derivative of f or h, or an entry of g, depends on the states)."""
    d = Differentiator() if diff is None else diff
    n = len(x)
    xs = set(x)
    A = np.zeros((n, n))
    for i, fi in enumerate(f):
        if not d.free_symbols(sp.sympify(fi)) <= xs:
            return None
        for j, xj in enumerate(x):
            dij = d.diff(fi, xj)
            if dij is sp.S.Zero:
                continue
            v = _number(dij)
            if v is None:
                return None
            A[i, j] = v
    B = _numbers(g)
    C = None if B is None else _numbers(d.diff(h, xj) for xj in x)
    at0 = {xi: sp.Integer(0) for xi in x}
    r = None if C is None else _numbers(d.at(fi, at0) for fi in f)
    return None if r is None else AffineModel(A, B, C, r)


def _numbers(exprs) -> np.ndarray | None:
    """The constant expressions as a vector of doubles, or None if one is not a number."""
    out = []
    for e in exprs:
        v = _number(e)
        if v is None:
            return None
        out.append(v)
    return np.array(out, dtype=float)


def markov_relative_degree(A, B, C, tol: float = 1e-12) -> int | None:
    """min{k ≥ 1 : |C A^{k-1} B| > tol · |C| |A|^{k-1} |B|}, or None if none up to n.

    Examples
    --------
    >>> A = np.array([[-1.0, 0.0], [1.0, -2.0]])
    >>> markov_relative_degree(A, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    2
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    n = A.shape[0]
    v = B.copy()
    scale = np.linalg.norm(C) * np.linalg.norm(B)
    norm_a = max(np.linalg.norm(A, 2), 1e-300)
    for k in range(1, n + 1):
        if abs(C @ v) > tol * scale * norm_a ** (k - 1):
            return k
        v = A @ v
    return None


def invariant_zeros(A, B, C) -> np.ndarray:
    """Finite generalized eigenvalues of the Rosenbrock pencil of (A, B, C, 0), sorted."""
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = B
    M[n, :n] = C
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    w = scipy.linalg.eigvals(M, N, homogeneous_eigvals=True)
    alpha, beta = w[0], w[1]
    scale = max(float(np.max(np.abs(alpha))), 1.0)
    finite = np.abs(beta) > 1e-9 * np.abs(alpha) + 1e-14 * scale
    z = (alpha[finite] / beta[finite]).astype(complex)
    return np.sort_complex(z)


def zero_polynomial(A, B, C, zeros, rho: int) -> np.ndarray:
    """C Adj(sI − A) B, highest power first, length n: C A^{ρ-1} B · Π(s − z_i)."""
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    n = A.shape[0]
    lead = float(C @ np.linalg.matrix_power(A, rho - 1) @ B)
    coeffs = lead * np.real(np.poly(zeros)) if len(zeros) else np.array([lead])
    return np.concatenate([np.zeros(n - len(coeffs)), coeffs])


def steady_state(model: AffineModel) -> np.ndarray | None:
    """Deviations x with A x + r = 0, or None when A is singular."""
    try:
        x = np.linalg.solve(model.A, -model.r)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(x)):
        return None
    residual = model.A @ x + model.r
    if np.linalg.norm(residual) > 1e-9 * (np.linalg.norm(model.r) + 1e-300) + 1e-300:
        return None
    return x
