"""Analysis of transfer-function processes (thesis ch. 2): low-order parameters, RGA, decouplers.

- FOPDT K e^{−θs}/(τs + 1): a = 1/τ, b = K/τ (2.23); SOPDT K e^{−θs}/(τ²s² + 2ζτs + 1):
  a1 = 1/τ², a2 = 2ζ/τ, b1 = K/τ² (2.1).
- SOPDT with zero (−b2 s + b1) e^{−θs}/(s² + a2 s + a1) (2.20): the zero is replaced by an
  equivalent delay, numerator b1 and delay θ + b2/b1 (2.21)-(2.22).
- Optimal sliding surface for Q = [[q11, q12], [q12, q22]] > 0 (2.10)-(2.14):
  p = −q12 + √(q11 q22), c1 = p + q12 = √(q11 q22), c2 = q22 (docs/method.md, Conventions and
  thesis errata).
- Transfer matrices: RGA Λ = K ∘ (K⁻¹)ᵀ (Bristol 1966), pairing, static decouplers
  D_ij = −K_ij/K_ii, i the output (row) index (2.39).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import permutations

import numpy as np

from smcgen.analysis.linear import polynomial_roots
from smcgen.ir import TFForm, TransferFunction

__all__ = ["TFAnalysis", "MatrixAnalysis", "analyze_tf", "optimal_sliding_coefficients",
           "relative_gain_array", "suggest_pairing", "static_decouplers", "analyze_matrix"]


@dataclass(frozen=True)
class TFAnalysis:
    form: str
    num: tuple
    den: tuple
    theta: float
    gain: float
    poles: tuple
    zeros: tuple
    minimum_phase: bool
    parameters: dict        # K, tau, zeta, a1, a2, b1, ... as applicable
    equivalent: dict | None  # equivalent SOPDT of a sopdt_zero model (2.21)-(2.22)


def optimal_sliding_coefficients(Q) -> tuple[float, float]:
    """(c1, c2) of the optimal sliding surface, eq. (2.14).

    Examples
    --------
    >>> [round(c, 4) for c in optimal_sliding_coefficients([[0.03, 0], [0, 2]])]
    [0.2449, 2.0]
    """
    q11, q12, q22 = float(Q[0][0]), float(Q[0][1]), float(Q[1][1])
    if float(Q[1][0]) != q12:
        raise ValueError("Q must be symmetric: Q[0][1] == Q[1][0]")
    if not (q11 > 0 and q11 * q22 - q12 * q12 > 0):
        raise ValueError("Q must be positive definite (q11 > 0, q11 q22 > q12²)")
    p = -q12 + math.sqrt(q11 * q22)
    return p + q12, q22


def analyze_tf(tf: TransferFunction) -> TFAnalysis:
    """Poles, zeros, gain and the low-order parameters of one element."""
    num, den = np.array(tf.num, float), np.array(tf.den, float)
    gain = float(num[-1] / den[-1]) if den[-1] != 0 else math.inf
    poles = tuple(polynomial_roots(den))
    zeros = tuple(polynomial_roots(num))
    p = dict(tf.params)
    eq = None
    if tf.form is TFForm.FOPDT:
        p.update(a=1 / p["tau"], b=p["K"] / p["tau"])
    elif tf.form is TFForm.SOPDT:
        p.update(a1=1 / p["tau"] ** 2, a2=2 * p["zeta"] / p["tau"], b1=p["K"] / p["tau"] ** 2)
    elif tf.form is TFForm.SOPDT_ZERO:
        a1, a2, b1, b2 = p["a1"], p["a2"], p["b1"], p["b2"]
        theta_eq = tf.theta + b2 / b1
        eq = {"a1": a1, "a2": a2, "b1": b1, "theta": theta_eq, "K": b1 / a1,
              "tau": 1 / math.sqrt(a1), "zeta": a2 / (2 * math.sqrt(a1))}
        p.update(K=b1 / a1)
    return TFAnalysis(tf.form.value, tuple(tf.num), tuple(tf.den), tf.theta, gain, poles,
                      zeros, all(z.real < 0 for z in zeros), p, eq)


def relative_gain_array(K) -> np.ndarray:
    """Λ = K ∘ (K⁻¹)ᵀ.

    Examples
    --------
    >>> np.round(relative_gain_array([[12.8, 18.9], [6.6, 19.4]]), 2).tolist()
    [[2.01, -1.01], [-1.01, 2.01]]
    """
    K = np.asarray(K, float)
    return K * np.linalg.inv(K).T


def suggest_pairing(rga) -> tuple:
    """Input paired with each output: positive RGA elements closest to 1 (Bristol's rule).

    Returns a tuple p with output i controlled by input p[i] (0-based).
    """
    rga = np.asarray(rga)
    n = rga.shape[0]
    best, best_cost = None, math.inf
    for perm in permutations(range(n)):
        vals = [rga[i, perm[i]] for i in range(n)]
        if any(v <= 0 for v in vals):
            continue
        cost = sum(abs(v - 1) for v in vals)
        if cost < best_cost:
            best, best_cost = perm, cost
    return tuple(best) if best is not None else tuple(range(n))


def static_decouplers(K, pairing=None) -> np.ndarray:
    """D with D_ij = −K_ij/K_ii (inputs reordered by ``pairing``), unit diagonal (2.39).

    ``K @ D`` is diagonal for a 2x2 process (docs/method.md, Conventions and thesis errata).
    """
    K = np.asarray(K, float)
    n = K.shape[0]
    if pairing is not None:
        K = K[:, list(pairing)]
    D = np.eye(n)
    for i in range(n):
        for j in range(n):
            if i != j:
                D[i, j] = -K[i, j] / K[i, i]
    return D


@dataclass(frozen=True)
class MatrixAnalysis:
    elements: tuple       # rows of TFAnalysis
    gains: np.ndarray
    rga: np.ndarray
    pairing: tuple
    decouplers: np.ndarray


def analyze_matrix(rows) -> MatrixAnalysis:
    """Element analyses, gain matrix, RGA, suggested pairing and decouplers."""
    elements = tuple(tuple(analyze_tf(tf) for tf in row) for row in rows)
    K = np.array([[e.gain for e in row] for row in elements])
    if abs(np.linalg.det(K)) < 1e-12 * max(1.0, np.abs(K).max()) ** len(K):
        raise ValueError("the static gain matrix is singular: the outputs cannot be "
                         "controlled independently")
    rga = relative_gain_array(K)
    pairing = suggest_pairing(rga)
    return MatrixAnalysis(elements, K, rga, pairing, static_decouplers(K, pairing))
