"""Zero assignment of a statically equivalent output, eqs. (4.4)-(4.11), and the ε-redesign.

Controller design on the process facts of :mod:`smcgen.analysis.seom` (Ψ_j, their
zero polynomials Q̃_j (4.9), the default zeros z⁰). The auxiliary output
h_e = h + Σ ε_j Ψ_j (4.4) has the zero polynomial P̃ + Σ ε_j Q̃_j; Lemma 4.2 assigns
it to P̃_d(s) = P̃(0) Π (1 − s/z_j) (4.10), a linear system in the coefficients of
s¹…s^{n−1} (4.6)-(4.7). The desired zeros are the controller's ``seom.zeros`` or z⁰
(docs/method.md, Non-minimum-phase outputs); the ε-redesign (Fig. 4.2) shifts them
until h_e is minimum phase over the uncertain ranges.

The SEOM y_s = y + (y_e − y) e^{−λ_s t} (4.11) has L_g h_s(0, t) =
L_g h(0) + (L_g h_e(0) − L_g h(0)) e^{−λ_s t}. When L_g h and L_g h_e have
opposite signs it vanishes at the *singular time*
t* = ln(1 − L_g h_e/L_g h)/λ_s (docs/method.md, Non-minimum-phase outputs), and the
b̂_min margin of the sliding law is lost earlier, when 1 − sup|Δa/a| falls below b̂_min.

:func:`design_zeros` runs all of it for a controller's ``seom`` settings; the
``seom_smc`` synthesis and the report of ``smcgen analyze`` call it (decision 69).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from itertools import product

import numpy as np
import sympy as sp

from smcgen.analysis import nominal_dynamics, process_psi
from smcgen.analysis.linear import polynomial_roots
from smcgen.analysis.seom import PsiAnalysis
from smcgen.analysis.setpoints import transmission_zeros
from smcgen.errors import SynthesisError
from smcgen.ir import Analysis
from smcgen.symbolic import numeric_function
from smcgen.synthesis.defaults import default_lambda_s

__all__ = ["DEFAULT_LAMBDA_S", "SeomDesign", "Redesign", "assign_zeros", "seom",
           "redesign_epsilon", "b_min_hat_of", "design_zeros"]

#: Default SEOM transition rate λ_s [1/time unit]: the thesis's ch. 4 value.
DEFAULT_LAMBDA_S = 0.3


@dataclass(frozen=True)
class SeomDesign:
    """The auxiliary output h_e and the SEOM y_s of a controller (4.4)-(4.11)."""

    psi: PsiAnalysis                 # the process facts it is built on (Ψ_j, Q̃_j, z⁰)
    desired_zeros: tuple | None      # z_j used (complex)
    desired_polynomial: np.ndarray | None
    epsilon: tuple | None
    he_zeros: tuple | None           # zeros of P̃ + Σ ε Q̃ (check of the assignment)
    lambda_s: float
    lgh: float                       # L_g h(0)
    lghe: float | None               # L_g h_e(0)
    singular_time: float | None
    margin_lost_time: float | None   # first t with b_min(t) = 1 − sup|Δa/a| <= 0
    b_min_hat: float | None          # the controller's b̂_min, if given
    b_min_hat_lost_time: float | None  # first t with b_min(t) < b̂_min
    note: str | None
    redesign: Redesign | None = None  # when uncertain ranges were checked


def assign_zeros(P: np.ndarray, Q: list, zeros: list) -> tuple[np.ndarray, np.ndarray]:
    """Solve P̃ + Σ ε_j Q̃_j = P̃(0) Π(1 − s/z_j) for ε, eqs. (4.6)-(4.7), (4.10).

    Parameters
    ----------
    P : array, length n, highest power first
    Q : list of n−1 arrays like P
    zeros : n−1 desired zeros (complex allowed, in conjugate pairs)

    Returns
    -------
    epsilon, desired polynomial (length n)
    """
    n = len(P)
    m = len(Q)
    if len(zeros) != n - 1 or m != n - 1:
        raise ValueError(f"need {n - 1} desired zeros and Ψ polynomials, got {len(zeros)}, {m}")
    p0 = P[-1]
    prod = np.real(np.poly(zeros))                         # Π(s − z_j), leading 1
    scale = p0 / np.real(np.prod([-z for z in zeros]))     # so that the constant term is P̃(0)
    Pd = scale * prod
    # coefficient of s^k sits at index n-1-k
    M = np.array([[Q[j][n - 1 - k] for j in range(m)] for k in range(1, n)])
    rhs = np.array([Pd[n - 1 - k] - P[n - 1 - k] for k in range(1, n)])
    eps = np.linalg.solve(M, rhs)
    return eps, Pd


def _margin_lost_time(c, grad_he, g0, dg_exprs, x, at_op, boxes, lam, bhat, t_end):
    """First t with 1 − sup_e |Δa(t)/a(t)| < bhat at the operating point (bisection)."""
    if not dg_exprs or all(e == 0 for e in dg_exprs):
        return None
    syms = sorted(set().union(*[sp.sympify(e).free_symbols for e in dg_exprs]) - set(x),
                  key=str)
    corners = list(product(*[boxes.get(s, (0.0, 0.0)) for s in syms])) or [()]
    dgs = []
    for corner in corners:
        sub = {**at_op, **{s: sp.Float(v) for s, v in zip(syms, corner)}}
        dgs.append(np.array([float(sp.sympify(e).xreplace(sub).evalf(30)) for e in dg_exprs]))

    def bmin(t):
        grad = c + (grad_he - c) * math.exp(-lam * t)
        a = grad @ g0
        if a == 0:
            return -math.inf
        return 1 - max(abs(grad @ d / a) for d in dgs)

    if bmin(0.0) < bhat:
        return 0.0
    ts = np.linspace(0.0, t_end, 2001)
    prev = 0.0
    for t in ts[1:]:
        if bmin(t) < bhat:
            lo, hi = prev, t
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if bmin(mid) >= bhat else (lo, mid)
            return 0.5 * (lo + hi)
        prev = t
    return None


def seom(psi: PsiAnalysis, dg, x, B, C_row, P, zeros, at_op, boxes, given_zeros=None,
         lambda_s=DEFAULT_LAMBDA_S, b_min_hat=None) -> SeomDesign:
    """Zero assignment (4.6)-(4.10) on the facts ``psi`` and the SEOM singular time; see
    module docstring. ``B``, ``C_row``, ``P`` and ``zeros`` are those of the linearization
    (4.8); ``given_zeros`` None takes z⁰."""
    n = len(x)
    c = np.array([float(v) for v in C_row])
    g0 = np.array([float(v) for v in B])
    Q = list(psi.zero_polynomials)
    grads = list(psi.gradients)
    note = None
    z = None
    eps = Pd = he_zeros = None
    lghe = singular = lost = lost_hat = None
    if given_zeros is not None:
        z = [complex(v) for v in given_zeros]
    elif len(zeros) == n - 1:
        z = list(psi.default_zeros or ())
    else:
        note = (f"the output has {len(zeros)} zeros but h_e needs {n - 1} desired zeros; "
                "give them as controller.seom.zeros")
    if z is not None:
        if P[-1] == 0:
            note = "P̃(0) = 0 (a zero at the origin): the static gain is zero, no SEOM exists"
            z = None
        else:
            try:
                eps, Pd = assign_zeros(P, Q, z)
            except np.linalg.LinAlgError:
                note = "the zero-assignment system (4.6)-(4.7) is singular for this process"
                z = None
            except ValueError as exc:
                note = str(exc)
                z = None
    lgh = float(c @ g0)
    if eps is not None:
        total = P + sum(e * q for e, q in zip(eps, Q))
        he_zeros = tuple(polynomial_roots(total))
        grad_he = c + sum(e * gr for e, gr in zip(eps, grads))
        lghe = float(grad_he @ g0)
        if lambda_s > 0 and lgh * lghe < 0:
            singular = math.log(1 - lghe / lgh) / lambda_s
        if lambda_s > 0:
            horizon = singular if singular is not None else 50.0 / lambda_s
            lost = _margin_lost_time(c, grad_he, g0, dg, x, at_op, boxes, lambda_s,
                                     0.0, horizon)
            if b_min_hat is not None:
                lost_hat = _margin_lost_time(c, grad_he, g0, dg, x, at_op, boxes, lambda_s,
                                             b_min_hat, horizon)
    return SeomDesign(psi, None if z is None else tuple(z), Pd,
                      None if eps is None else tuple(float(e) for e in eps), he_zeros,
                      float(lambda_s), lgh, lghe, singular, lost,
                      None if b_min_hat is None else float(b_min_hat), lost_hat, note)


@dataclass(frozen=True)
class Redesign:
    """Result of the ε-redesign loop (thesis Fig. 4.2)."""

    passed: bool
    iterations: int                # shifts applied (0: the first ε passed)
    zeros: tuple                   # desired zeros finally used
    epsilon: tuple
    worst_zeros: tuple             # zeros of the worst Monte-Carlo sample (largest real part)
    worst_sample: dict             # its uncertain-parameter values
    samples: int


def _numerator_roots(A: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Zeros of c (sI − A)^{-1} b at one uncertain-parameter sample, sorted.

    The Rosenbrock-pencil zeros of :func:`smcgen.analysis.setpoints.transmission_zeros` (the
    setpoint sweep's, c normalised there: an output like T**50 has a gradient of 1e129);
    a linearization that is not finite is a clear error naming the ranges to narrow."""
    scale = float(np.max(np.abs(c))) if len(c) else 0.0
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b)) and math.isfinite(scale)):
        raise SynthesisError("the ε-redesign (Fig. 4.2) met a linearization that is not "
                             "finite at an uncertain-parameter sample; narrow the `uncertain` "
                             "ranges or rescale the output")
    gain = float(np.max(np.abs(b))) if len(b) else 0.0
    b = b / gain if gain > 0 else b   # the zeros depend on neither scale
    return np.sort_complex(np.array(transmission_zeros(A, b, c), dtype=complex))


def redesign_epsilon(f, g, df, dg, x, psi: PsiAnalysis, C_row, P, z0, at_op,
                     unc_boxes: dict, shift=None, samples: int = 200, max_iterations: int = 20,
                     seed: int = 0) -> Redesign:
    """ε-redesign (Fig. 4.2): shift the desired zeros until h_e is minimum phase for every
    Monte-Carlo sample of the uncertain parameters.

    Each sample linearizes the *uncertain* model f + Δf, g + Δg at the operating point and
    takes the zeros of u -> y_e = ∇h_e(0)·x; the samples are the corners of the box and
    ``samples`` uniform draws (seeded). While a sample has a zero with Re >= 0, the
    desired zeros move left, z_j <- z_j − Δz_j (default Δz_j = 2 % of |z_j|). ``psi`` gives
    Q̃_j and ∇Ψ_j(0) (:func:`smcgen.analysis.seom.psi_analysis`).
    """
    grads = list(psi.gradients)
    Q = list(psi.zero_polynomials)
    c = np.array([float(v) for v in C_row])
    syms = sorted(unc_boxes, key=str)
    drift = [fi + dfi for fi, dfi in zip(f, df)]
    gain = [gi + dgi for gi, dgi in zip(g, dg)]
    J = sp.Matrix(drift).jacobian(sp.Matrix(x)).xreplace(at_op)
    G = sp.Matrix(gain).xreplace(at_op)
    fJ = numeric_function([syms], J, "numpy")
    fG = numeric_function([syms], G, "numpy")
    rng = np.random.default_rng(seed)
    lows = np.array([unc_boxes[s][0] for s in syms], float)
    highs = np.array([unc_boxes[s][1] for s in syms], float)
    pts = [np.where(np.array(cn), highs, lows) for cn in product([0, 1], repeat=len(syms))]
    pts += list(rng.uniform(lows, highs, size=(samples, len(syms)))) if syms else []
    mats = [(np.array(fJ(list(p)), float), np.array(fG(list(p)), float).ravel()) for p in pts]
    z = [complex(v) for v in z0]
    dz = ([float(v) for v in shift] if shift is not None else [0.02 * abs(v) for v in z])
    if len(dz) != len(z):
        raise ValueError(f"seom.shift needs {len(z)} values, one per desired zero")
    for it in range(max_iterations + 1):
        eps, _ = assign_zeros(P, Q, z)
        ce = c + sum(e * gr for e, gr in zip(eps, grads))
        worst, worst_z, worst_p = -np.inf, (), {}
        for p, (Am, Bm) in zip(pts, mats):
            zs = _numerator_roots(Am, Bm, ce)
            m = max((zz.real for zz in zs), default=-np.inf)
            if m > worst:
                worst, worst_z = m, tuple(zs)
                worst_p = {str(s): float(v) for s, v in zip(syms, p)}
        if worst < 0:
            return Redesign(True, it, tuple(z), tuple(float(e) for e in eps), worst_z,
                            worst_p, len(pts))
        z = [zj - d for zj, d in zip(z, dz)]
    return Redesign(False, max_iterations, tuple(z), tuple(float(e) for e in eps), worst_z,
                    worst_p, len(pts))


def b_min_hat_of(bounds) -> float | None:
    """The controller's b̂_min (3.17) when ``bounds`` gives it as a number, else None."""
    bhat = bounds.get("b_min") if isinstance(bounds, Mapping) else None
    return float(bhat) if isinstance(bhat, (int, float)) else None


def design_zeros(an: Analysis, options, b_min_hat: float | None = None
                 ) -> tuple[SeomDesign, tuple]:
    """The SEOM design of a state-space process with at least two states: ε for the desired
    zeros (4.6)-(4.10), the ε-redesign over the uncertain ranges (Fig. 4.2) and the singular
    and margin-lost times of y_s (4.11).

    Parameters
    ----------
    an : Analysis
        The process analysis; its Ψ_j facts (``an.psi``, computed for a non-minimum-phase
        output) or, for a minimum-phase one, :func:`smcgen.analysis.process_psi`.
    options : smcgen.settings.SeomOptions
        ``zeros`` (None or ``auto``: z⁰), ``lambda_s`` (None: derived,
        :func:`smcgen.synthesis.defaults.default_lambda_s`),
        ``shift``, ``samples`` (None: 200) and ``max_iterations`` (None: 20).
    b_min_hat : float, optional
        The controller's b̂_min, for ``b_min_hat_lost_time``.

    Returns
    -------
    (SeomDesign, notes)
        ``notes``: what the design could not do (the assignment failed, the redesign did
        not pass), for the report.
    """
    model = an.model
    ss = model.state_space
    x = ss.x
    f, g, df, dg, _ = nominal_dynamics(model)
    at_op = {xs: sp.Integer(0) for xs in x}
    unc_boxes = {model.symbols[k]: (p.low, p.high) for k, p in model.uncertain.items()}
    lin = an.linearization
    zeros = lin.zeros
    P = np.array(lin.zero_polynomial)
    psi = an.psi if an.psi is not None else process_psi(model, zeros)
    notes = []
    given = options.zeros
    lam = float(default_lambda_s(an)[0] if options.lambda_s is None else options.lambda_s)
    bhat = b_min_hat
    seom_res = seom(psi, dg, x, lin.B, lin.C, P, zeros, at_op, unc_boxes,
                    None if given in (None, "auto") else given, lam, bhat)
    if seom_res.epsilon is not None and unc_boxes:
        red = redesign_epsilon(f, g, df, dg, x, psi, lin.C, P, seom_res.desired_zeros,
                               at_op, unc_boxes, options.shift,
                               int(200 if options.samples is None else options.samples),
                               int(20 if options.max_iterations is None
                                   else options.max_iterations))
        if red.iterations:
            seom_res = seom(psi, dg, x, lin.B, lin.C, P, zeros, at_op, unc_boxes,
                            list(red.zeros), lam, bhat)
        seom_res = replace(seom_res, redesign=red)
        if not red.passed:
            notes.append(f"ε-redesign did not make h_e minimum phase over the uncertain "
                         f"ranges in {red.iterations} shifts (worst sample {red.worst_sample}"
                         f", zeros {[round(complex(z).real, 4) for z in red.worst_zeros]})"
                         "; give other seom.zeros or a larger seom.shift")
    if seom_res.note:
        notes.append(seom_res.note)
    return seom_res, tuple(notes)
