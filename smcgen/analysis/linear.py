"""Linearization at the operating point, poles, zeros and zero polynomials, eq. (4.8)-(4.9).

A = ∂f/∂x(0) is the Jacobian of the *deviation* model (it includes u_s ∂g/∂x,
docs/method.md, Conventions and thesis errata), B = g(0), C = ∂h/∂x(0). The zero
polynomial is the adjugate numerator P̃(s) = C · Adj(sI − A) · B (4.8), not divided by
det(sI − A); Q̃_j (4.9) is the same with C replaced by ∂Ψ_j/∂x(0).

Above 4 states the symbolic adjugate's cost grows factorially (6 states take
seconds, 8 a minute and a half), so there the numerator is computed as
det(sI − A + b c) − det(sI − A) from two characteristic polynomials, the
identity the ε-redesign uses, in the same 40-digit arithmetic.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import sympy as sp

from smcgen.analysis.derivative import Differentiator
from smcgen.errors import AnalysisError

__all__ = ["jacobian_at", "vector_at", "adjugate_numerator", "polynomial_roots",
           "is_hurwitz"]

_s = sp.Symbol("s")
_DIGITS = 40
#: Largest order for which the adjugate is formed symbolically (every shipped model).
_SYMBOLIC_ADJUGATE_MAX = 4


def _finite(M: sp.Matrix, what: str) -> sp.Matrix:
    """M if every entry is a finite real number, else an AnalysisError naming ``what``."""
    for (i, j), v in np.ndenumerate(np.array(M.tolist(), dtype=object)):
        v = sp.sympify(v)
        try:
            ok = v.is_number and math.isfinite(float(v))
        except (TypeError, ValueError, OverflowError):
            ok = False              # complex, or DiracDelta(0) from the slope of sign()
        if not ok:
            where = f" [{i + 1}, {j + 1}]" if M.shape[1] > 1 else f" [{i + 1}]"
            raise AnalysisError(f"{what}{where} is not a finite real number at the operating "
                                f"point ({v}): the model is singular there (e.g. sqrt or log "
                                "of a state at 0, a division by a state); choose another "
                                "operating point or rewrite the formula")
    return M


def jacobian_at(exprs: Sequence[sp.Expr], x: Sequence[sp.Symbol], point: dict,
                diff: Differentiator | None = None) -> sp.Matrix:
    """∂exprs/∂x at ``point`` as a Matrix of 40-digit Floats (the entries of
    ``sp.Matrix(exprs).jacobian(x)``, differentiated by ``diff``)."""
    d = Differentiator() if diff is None else diff
    rows = [sp.sympify(e) for e in exprs]
    J = sp.Matrix(len(rows), len(x), [d.diff(e, xi) for e in rows for xi in x])
    return _finite(J.xreplace(point).evalf(_DIGITS), "the Jacobian entry")


def vector_at(exprs: Sequence[sp.Expr], point: dict) -> sp.Matrix:
    """Column of ``exprs`` evaluated at ``point`` (40-digit Floats)."""
    return _finite(sp.Matrix(exprs).xreplace(point).evalf(_DIGITS), "the entry")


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
    if n <= _SYMBOLIC_ADJUGATE_MAX:
        M = _s * sp.eye(n) - A
        expr = sp.expand((c_row * M.adjugate() * b_col)[0, 0])
        poly = sp.Poly(expr, _s)
        coeffs = [float(c) for c in poly.all_coeffs()]
    else:
        closed = (A - b_col * c_row).charpoly(_s).all_coeffs()
        open_ = A.charpoly(_s).all_coeffs()
        coeffs = [float(sp.Float(p - q, _DIGITS)) for p, q in zip(closed[1:], open_[1:])]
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
