"""Sliding observer gains by pole placement (Wang, Peng & Huang 1997; thesis 4.56, App. D).

With one measured state x_m and the n−1 others x_r, the observer is a copy of
the nominal model plus k̂_0i sat((y − ŷ)/β_ob). In the boundary layer the
reduced error dynamics are ė_r = (A_r − (K_r/k̂_0m) C_r) e_r, where
A_r = ∂f_r/∂x_r(0) and C_r = ∂f_m/∂x_r(0) (Appendix D). Appendix D's formula
[k01; k02] = k03 P1ᵀ R_r⁻¹ (b_r − a_r)ᵀ is exactly pole placement of that
matrix (docs/method.md, Conventions and thesis errata); here it is computed for any n by Ackermann's
formula on the pair (A_r, C_r).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen.errors import AnalysisError

__all__ = ["ObserverGains", "observer_gains"]


@dataclass(frozen=True)
class ObserverGains:
    measured: str
    poles: tuple
    switching_gain: float
    gains: dict           # state -> k̂_0i
    A_r: np.ndarray
    C_r: np.ndarray


def _ackermann_output(A: np.ndarray, C: np.ndarray, poles) -> np.ndarray:
    """L with eig(A − L C) = poles, C a row (observer form of Ackermann's formula)."""
    n = A.shape[0]
    O = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)])
    if np.linalg.matrix_rank(O) < n:
        raise AnalysisError("the unmeasured states are not observable from the measured one "
                            "at the operating point; measure another state")
    coeffs = np.real(np.poly(poles))
    pA = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(coeffs))
    e_last = np.zeros(n)
    e_last[-1] = 1.0
    return pA @ np.linalg.solve(O, e_last)


def observer_gains(states, f, x, measured: str, poles, switching_gain: float) -> ObserverGains:
    """Switching gains k̂_0i that place the reduced error dynamics at ``poles``.

    Examples
    --------
    Chapter 5 CSTR linearization (Appendix D), poles −2, −2:

    >>> x1, x2, x3 = sp.symbols("x1 x2 x3")
    >>> f = [-4*x1 + 0.8796*x2, 3*x1 - 3.6388*x2, 1.7592*x2 - x3]
    >>> og = observer_gains(["x1", "x2", "x3"], f, [x1, x2, x3], "x3", [-2, -2], 2.0)
    >>> np.round(np.sort(np.linalg.eigvals(og.A_r - np.outer([og.gains["x1"], og.gains["x2"]],
    ...                                    og.C_r) / 2.0).real), 9).tolist()
    [-2.0, -2.0]
    """
    states = list(states)
    if measured not in states:
        raise AnalysisError(f"observer.measured '{measured}' is not a state")
    m = states.index(measured)
    rest = [i for i in range(len(states)) if i != m]
    if len(poles) != len(rest):
        raise AnalysisError(f"observer.poles needs {len(rest)} values (one per unmeasured "
                            f"state), got {len(poles)}")
    at0 = {xi: sp.S.Zero for xi in x}
    J = sp.Matrix(f).jacobian(sp.Matrix(x)).xreplace(at0).evalf(30)
    Jn = np.array(J.tolist(), dtype=float)
    A_r = Jn[np.ix_(rest, rest)]
    C_r = Jn[m, rest]
    L = _ackermann_output(A_r, C_r, list(poles)) if rest else np.zeros(0)
    gains = {states[m]: float(switching_gain)}
    for i, idx in enumerate(rest):
        gains[states[idx]] = float(switching_gain * L[i])
    ordered = {s: gains[s] for s in states}
    return ObserverGains(measured, tuple(poles), float(switching_gain), ordered, A_r, C_r)
