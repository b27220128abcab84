"""Linearization at the operating point, poles, zeros and zero polynomials, eq. (4.8)-(4.9).

A = ∂f/∂x(0) is the Jacobian of the *deviation* model (it includes u_s ∂g/∂x,
SPEC Conventions), B = g(0), C = ∂h/∂x(0). The zero polynomial is the
adjugate numerator P̃(s) = C · Adj(sI − A) · B (4.8), not divided by
det(sI − A); Q̃_j (4.9) is the same with C replaced by ∂Ψ_j/∂x(0).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp

__all__ = ["jacobian_at", "vector_at", "adjugate_numerator", "polynomial_roots",
           "is_hurwitz"]

_s = sp.Symbol("s")
_DIGITS = 40


def jacobian_at(exprs: Sequence[sp.Expr], x: Sequence[sp.Symbol], point: dict) -> sp.Matrix:
    """∂exprs/∂x at ``point`` as a Matrix of 40-digit Floats."""
    J = sp.Matrix(exprs).jacobian(sp.Matrix(x))
    return J.xreplace(point).evalf(_DIGITS)


def vector_at(exprs: Sequence[sp.Expr], point: dict) -> sp.Matrix:
    """Column of ``exprs`` evaluated at ``point`` (40-digit Floats)."""
    return sp.Matrix(exprs).xreplace(point).evalf(_DIGITS)


def adjugate_numerator(c_row: sp.Matrix, A: sp.Matrix, b_col: sp.Matrix) -> np.ndarray:
    """Coefficients (highest power first, length n) of c · Adj(sI − A) · b.

    The constant term is the last entry. Coefficients below 1e-25 of the
    largest are rounding residue of the 40-digit arithmetic and set to 0.

    Examples
    --------
    >>> A = sp.Matrix([[-1, 0], [1, -2]])
    >>> adjugate_numerator(sp.Matrix([[0, 1]]), A, sp.Matrix([1, 0])).tolist()
    [0.0, 1.0]
    """
    n = A.shape[0]
    M = _s * sp.eye(n) - A
    expr = sp.expand((c_row * M.adjugate() * b_col)[0, 0])
    poly = sp.Poly(expr, _s)
    coeffs = [float(c) for c in poly.all_coeffs()]
    coeffs = [0.0] * (n - len(coeffs)) + coeffs
    big = max((abs(c) for c in coeffs), default=0.0)
    return np.array([0.0 if abs(c) <= 1e-25 * big else c for c in coeffs])


def polynomial_roots(coeffs: Sequence[float]) -> np.ndarray:
    """Roots of a polynomial given highest power first (leading zeros ignored)."""
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    if c.size <= 1:
        return np.array([], dtype=complex)
    return np.sort_complex(np.roots(c).astype(complex))


def is_hurwitz(values) -> bool:
    """All values strictly in the open left half-plane (True for none)."""
    return bool(all(np.real(v) < 0 for v in values))
