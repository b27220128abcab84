"""Ψ_j determinants and their zero polynomials, eqs. (4.5), (4.9): process facts of the SEOM.

Ψ_j(x) = f_j g_n − f_n g_j, j = 1..n−1 (4.5); they vanish on the equilibrium
curve. Q̃_j(s) = ∂Ψ_j/∂x(0) · Adj(sI − A) · g(0) (4.9) has no constant term.
Any auxiliary output h_e = h + Σ ε_j Ψ_j (4.4) has the zero polynomial
P̃ + Σ ε_j Q̃_j. The default desired zeros z⁰ keep the LHP zeros and mirror the
RHP ones (docs/method.md, Non-minimum-phase outputs).

These depend on the process only. Choosing ε — the zero assignment (4.6)-(4.10),
the ε-redesign (Fig. 4.2), the SEOM's λ_s and its singular time — is controller
design: :mod:`smcgen.synthesis.zeros` (docs/architecture-decisions.md, 69).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen.analysis.linear import adjugate_numerator

__all__ = ["PsiAnalysis", "psi_functions", "desired_zeros_default", "psi_analysis"]


@dataclass(frozen=True)
class PsiAnalysis:
    """What the zero assignment of a statically equivalent output is built from (4.4)-(4.9)."""

    functions: tuple                 # Ψ_j(x), j = 1..n−1 (4.5)
    zero_polynomials: tuple          # Q̃_j coefficient arrays (4.9), highest power first
    gradients: tuple                 # ∂Ψ_j/∂x(0) as float arrays (the rows of (4.9))
    default_zeros: tuple | None      # z⁰ (complex); None when P̃ has not n−1 zeros


def psi_functions(f, g) -> tuple:
    """Ψ_j = f_j g_n − f_n g_j, j = 1..n−1 (4.5), the sign of docs/method.md,
    Conventions and thesis errata."""
    n = len(f)
    return tuple(f[j] * g[n - 1] - f[n - 1] * g[j] for j in range(n - 1))


def desired_zeros_default(zeros) -> list:
    """z⁰: LHP zeros kept, RHP (and imaginary-axis) zeros mirrored into the LHP."""
    return [complex(-abs(z.real), z.imag) if z.real >= 0 else complex(z) for z in zeros]


def _grad(e, x, at_op) -> sp.Matrix:
    """Row gradient at the operating point in 40-digit arithmetic (keeps Q̃_j(0) exactly 0)."""
    return sp.Matrix([[sp.diff(e, xi).xreplace(at_op).evalf(40) for xi in x]])


def psi_analysis(f, g, x, A, B, zeros, at_op) -> PsiAnalysis:
    """Ψ_j (4.5), Q̃_j (4.9) and z⁰ of the nominal process.

    Parameters
    ----------
    f, g : nominal vector fields (deviation states ``x``)
    A, B : SymPy matrices ∂f/∂x(0) and g(0) in 40-digit arithmetic (4.8)
    zeros : the zeros of P̃ (4.8)
    at_op : the operating point, {x_i: 0}
    """
    n = len(x)
    psi = psi_functions(f, g)
    grads_exact = [_grad(p, x, at_op) for p in psi]
    Q = [adjugate_numerator(gr, A, B) for gr in grads_exact]
    grads = [np.array([float(v) for v in gr]) for gr in grads_exact]
    z0 = desired_zeros_default(zeros) if len(zeros) == n - 1 else None
    return PsiAnalysis(psi, tuple(Q), tuple(grads), None if z0 is None else tuple(z0))
