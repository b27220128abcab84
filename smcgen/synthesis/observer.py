"""Sliding observer gains by pole placement (Wang, Peng & Huang 1997; thesis 4.56, App. D).

With one measured state x_m and the n−1 others x_r, the observer is a copy of
the nominal model plus k̂_0i sat((y − ŷ)/β_ob). In the boundary layer the
reduced error dynamics are ė_r = (A_r − (K_r/k̂_0m) C_r) e_r, where
A_r = ∂f_r/∂x_r(0) and C_r = ∂f_m/∂x_r(0) (Appendix D). Appendix D's formula
[k01; k02] = k03 P1ᵀ R_r⁻¹ (b_r − a_r)ᵀ is exactly pole placement of that
matrix (docs/method.md, Conventions and thesis errata); here it is computed for any n by Ackermann's
formula on the pair (A_r, C_r).

Controller design (the poles and k̂_0m are settings): the analysis of the process does
not compute it (docs/architecture-decisions.md, 69). :func:`observer_gains` serves the
predictor/observer of the synthesis (:mod:`smcgen.synthesis.adaptive`), and
:func:`observer_design` the report of ``smcgen analyze``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen.errors import SynthesisError

__all__ = ["ObserverGains", "observer_gains", "observer_design"]


@dataclass(frozen=True)
class ObserverGains:
    measured: str
    poles: tuple
    switching_gain: float
    gains: dict           # state -> k̂_0i
    A_r: np.ndarray
    C_r: np.ndarray


def _unobservable(O: np.ndarray, names) -> list:
    """The states with a component in the null space of ``O`` (those it cannot see)."""
    _, sv, vt = np.linalg.svd(O)
    tol = max(O.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0)
    rank = int(np.sum(sv > tol))
    null = vt[rank:]
    if null.size == 0:
        return list(names)
    weight = np.max(np.abs(null), axis=0)
    return [nm for nm, w in zip(names, weight) if w > 1e-8] or list(names)


def _ackermann_output(A: np.ndarray, C: np.ndarray, poles, names=None,
                      measured: str = "the measured state") -> np.ndarray:
    """L with eig(A − L C) = poles, C a row (observer form of Ackermann's formula).

    ``names`` (the unmeasured states) and ``measured`` only word the errors.

    Examples
    --------
    Two decoupled states, the measured one seeing only the first:

    >>> _ackermann_output(np.diag([-2.0, -3.0]), np.array([1.0, 0.0]), [-4, -4],
    ...                   ["x2", "x3"], "x1")
    Traceback (most recent call last):
    ...
    smcgen.errors.SynthesisError: the states x3 are not observable from x1 (the observability \
matrix of the linearization is singular); measure another state or remove the observer
    """
    n = A.shape[0]
    names = list(names) if names is not None else [f"#{i + 1}" for i in range(n)]
    with np.errstate(all="ignore"):
        O = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)])
    if not np.all(np.isfinite(O)):
        raise SynthesisError(
            f"the observer gains of {', '.join(names)} from {measured} cannot be computed: the "
            "observability matrix of the linearization overflows double precision (Jacobian "
            f"entries up to {np.max(np.abs(np.concatenate([A.ravel(), C.ravel()]))):.3g}); "
            "rescale the states (other units) or remove the observer")

    def unobservable():
        states = _unobservable(O, names)
        return SynthesisError(
            f"the states {', '.join(states)} are not observable from {measured} (the "
            "observability matrix of the linearization is singular); measure another state "
            "or remove the observer")

    if np.linalg.matrix_rank(O) < n:
        raise unobservable()
    coeffs = np.real(np.poly(poles))
    e_last = np.zeros(n)
    e_last[-1] = 1.0
    with np.errstate(all="ignore"):
        pA = sum(c * np.linalg.matrix_power(A, n - k) for k, c in enumerate(coeffs))
        try:
            L = pA @ np.linalg.solve(O, e_last)
        except np.linalg.LinAlgError:
            raise unobservable() from None
    if not np.all(np.isfinite(L)):
        raise SynthesisError(
            f"the observer gains of {', '.join(names)} from {measured} are not finite (the "
            "observability matrix of the linearization is nearly singular or badly scaled); "
            "measure another state, rescale the states or remove the observer")
    return L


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
        raise SynthesisError(f"observer.measured '{measured}' is not a state")
    m = states.index(measured)
    rest = [i for i in range(len(states)) if i != m]
    if len(poles) != len(rest):
        raise SynthesisError(f"observer.poles needs {len(rest)} values (one per unmeasured "
                            f"state), got {len(poles)}")
    at0 = {xi: sp.S.Zero for xi in x}
    J = sp.Matrix(f).jacobian(sp.Matrix(x)).xreplace(at0).evalf(30)
    Jn = np.array(J.tolist(), dtype=float)
    A_r = Jn[np.ix_(rest, rest)]
    C_r = Jn[m, rest]
    L = (_ackermann_output(A_r, C_r, list(poles), [states[i] for i in rest], measured)
         if rest else np.zeros(0))
    gains = {states[m]: float(switching_gain)}
    for i, idx in enumerate(rest):
        gains[states[idx]] = float(switching_gain * L[i])
    ordered = {s: gains[s] for s in states}
    return ObserverGains(measured, tuple(poles), float(switching_gain), ordered, A_r, C_r)


def observer_design(model, spec) -> ObserverGains:
    """The gains of a controller's ``observer`` section ``spec`` (``measured``, ``poles``,
    ``switching_gain``) for the nominal process of ``model`` (a state-space ProcessModel);
    without ``measured``, the model's single measured state."""
    ss = model.state_space
    measured = spec.get("measured")
    if measured is None:
        if len(model.measured) != 1:
            raise SynthesisError("controller.observer: name the measured state "
                                 "(observer.measured) or list exactly one under 'measured'")
        measured = model.measured[0]
    nominal = model.nominal_values()
    f = [sp.sympify(e).xreplace(nominal) for e in ss.f]
    return observer_gains(ss.states, f, ss.x, measured, spec["poles"], spec["switching_gain"])
