"""The process over its declared ``setpoint_range``: equilibria and zero dynamics.

In: a state-space model with ``setpoint_range: [low, high]`` (absolute output units).
Out: :class:`SetpointSweep`, for SETPOINT_POINTS setpoints spread over the range, the
equilibrium (x_r, u_r) with h(x_r) = r found by continuation from the operating point,
and the zeros of the linearization there, so the minimum-phase verdict covers every
setpoint a user may ask for, not only the operating point (the zero dynamics of a
chemical process move with its operating point: a CSTR's, a chemostat's).

Each equilibrium solves f(x) + g(x) u = 0, h(x) = r (n + 1 equations in x, u) by damped
Newton steps from the previous setpoint's equilibrium (at most
budgets.NEWTON_MAX_ITERATIONS steps each); the zeros are those of
C (sI − A)⁻¹ B with A = ∂(f + g u)/∂x, B = g, C = ∂h/∂x at (x_r, u_r).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.linalg import eigvals

from smcgen import budgets
from smcgen.symbolic import numeric_function

__all__ = ["SetpointSweep", "SetpointPoint", "setpoint_sweep", "sweep_json", "SETPOINT_POINTS",
           "unholdable_corners"]

#: Setpoints checked over the declared range (the operating value and both ends included).
SETPOINT_POINTS = 11


@dataclass(frozen=True)
class SetpointPoint:
    setpoint: float                 # absolute output units
    found: bool                     # an equilibrium was found
    states: dict | None             # absolute states of the equilibrium
    input: float | None             # absolute input
    zeros: tuple                    # zeros of the linearization there (complex)
    minimum_phase: bool | None
    in_region: bool | None          # every state inside its region
    input_ok: bool | None           # the input inside input_limits


@dataclass(frozen=True)
class SetpointSweep:
    low: float
    high: float
    points: tuple                   # SetpointPoint, in setpoint order

    @property
    def minimum_phase(self) -> bool:
        """Minimum phase at every setpoint whose equilibrium was found (and all found)."""
        return all(p.found and p.minimum_phase for p in self.points)

    def summary(self) -> str:
        """One line for the report: the zero dynamics over the range."""
        bad = [p for p in self.points if not p.found]
        found = [p for p in self.points if p.found]
        nmp = [p for p in found if not p.minimum_phase]
        limits = [p for p in found if not (p.input_ok and p.in_region)]
        text = f"setpoint range [{self.low:g}, {self.high:g}]: "
        if not nmp:
            text += f"minimum phase at all {len(found)} setpoints checked"
        elif len(nmp) == len(found):
            text += f"non-minimum phase at all {len(found)} setpoints checked"
        else:
            text += ("the zero dynamics CHANGE over the range: right-half-plane zeros at r = "
                     + ", ".join(f"{p.setpoint:.4g}" for p in nmp) + ", none at r = "
                     + ", ".join(f"{p.setpoint:.4g}" for p in found if p.minimum_phase))
        if bad:
            text += "; no equilibrium found for r = " + ", ".join(f"{p.setpoint:.4g}"
                                                                for p in bad)
        if limits:
            text += ("; the equilibrium leaves the region or the input limits at r = "
                     + ", ".join(f"{p.setpoint:.4g}" for p in limits))
        return text

    @property
    def changes(self) -> bool:
        """The verdict is not the same over the range (or an equilibrium is missing or
        outside the region or limits): worth a note."""
        found = [p for p in self.points if p.found]
        return (len(found) < len(self.points)
                or len({bool(p.minimum_phase) for p in found}) > 1
                or any(not (p.input_ok and p.in_region) for p in found))


def _newton(F, J, z0: np.ndarray, r: float) -> np.ndarray | None:
    z = z0.copy()
    for _ in range(budgets.NEWTON_MAX_ITERATIONS):
        with np.errstate(all="ignore"):
            fz = np.asarray(F(z, r), float).ravel()
        if not np.all(np.isfinite(fz)):
            return None
        norm = float(np.linalg.norm(fz))
        if norm <= 1e-12 * (1.0 + float(np.linalg.norm(z))):
            return z
        with np.errstate(all="ignore"):
            jz = np.asarray(J(z, r), float)
        try:
            dz = np.linalg.solve(jz, -fz)
        except np.linalg.LinAlgError:
            return None
        step = 1.0
        for _ in range(budgets.NEWTON_MAX_HALVINGS):
            with np.errstate(all="ignore"):
                fn = np.asarray(F(z + step * dz, r), float).ravel()
            if np.all(np.isfinite(fn)) and float(np.linalg.norm(fn)) < norm:
                break
            step *= 0.5
        z = z + step * dz
    with np.errstate(all="ignore"):
        fz = np.asarray(F(z, r), float).ravel()
    return z if np.all(np.isfinite(fz)) and float(np.linalg.norm(fz)) < 1e-9 else None


def transmission_zeros(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> tuple:
    """Zeros of C (sI − A)⁻¹ B: the finite generalized eigenvalues of the Rosenbrock pencil
    ([[A, B], [C, 0]], [[I, 0], [0, 0]]) (Emami-Naeini & Van Dooren, Automatica 18 (1982)
    415-430), C normalised; robust where the difference of two characteristic
    polynomials leaves rounding residue as spurious zeros."""
    n = len(A)
    scale = float(np.max(np.abs(C))) or 1.0
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n], M[n, :n] = A, B, C / scale
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    with np.errstate(all="ignore"):
        ev = eigvals(M, N)
    big = 1e8 * (1.0 + float(np.max(np.abs(A))))
    return tuple(complex(v) for v in ev if np.isfinite(v) and abs(v) < big)


def setpoint_sweep(model, f, g, h, x) -> SetpointSweep | None:
    """The sweep over ``model.setpoint_range`` (None without one); see the module."""
    if model.setpoint_range is None:
        return None
    ss = model.state_space
    lo, hi = model.setpoint_range
    y_op = float(ss.output_op)
    n = len(x)
    u = sp.Symbol("u_sweep", real=True)
    r = sp.Symbol("r_sweep", real=True)
    z = list(x) + [u]
    rhs = [fi + gi * u for fi, gi in zip(f, g)]
    eqs = sp.Matrix(rhs + [h - r])
    Jz = eqs.jacobian(sp.Matrix(z))
    F_ = numeric_function([z, r], eqs)
    J_ = numeric_function([z, r], Jz)
    A_ = numeric_function([z], sp.Matrix(rhs).jacobian(sp.Matrix(x)))
    B_ = numeric_function([z], sp.Matrix(g))
    C_ = numeric_function([z], sp.Matrix([h]).jacobian(sp.Matrix(x)))

    def F(zv, rv):
        return F_(list(zv), rv)

    def J(zv, rv):
        return J_(list(zv), rv)

    targets = sorted(set(np.linspace(lo, hi, SETPOINT_POINTS).tolist()) | {y_op})
    found: dict[float, np.ndarray | None] = {}
    # continuation outward from the operating point, each from its neighbour's equilibrium
    up = [t for t in targets if t >= y_op]
    down = [t for t in reversed(targets) if t <= y_op]
    for branch in (up, down):
        zc = np.zeros(n + 1)
        for t in branch:
            zn = _newton(F, J, zc, t - y_op) if zc is not None else None
            found[t] = zn
            zc = zn
    points = []
    states = list(ss.states)
    op = [ss.operating_point[s] for s in states]
    u_op = ss.operating_point[ss.input]
    for t in targets:
        zv = found.get(t)
        if zv is None:
            points.append(SetpointPoint(t, False, None, None, (), None, None, None))
            continue
        with np.errstate(all="ignore"):
            A = np.asarray(A_(list(zv)), float)
            B = np.asarray(B_(list(zv)), float).ravel()
            C = np.asarray(C_(list(zv)), float).ravel()
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
            points.append(SetpointPoint(t, False, None, None, (), None, None, None))
            continue
        zs = transmission_zeros(A, B, C)
        xs = {s: op[i] + float(zv[i]) for i, s in enumerate(states)}
        in_region = all(model.region[s][0] <= xs[s] <= model.region[s][1]
                        for s in states if s in model.region)
        uv = u_op + float(zv[n])
        lim = model.input_limits
        input_ok = lim is None or (u_op + lim[0] <= uv <= u_op + lim[1])
        points.append(SetpointPoint(t, True, xs, uv, zs,
                                    all(zz.real < 0 for zz in zs), in_region, input_ok))
    return SetpointSweep(float(lo), float(hi), tuple(points))


def unholdable_corners(model, f, g, df, dg, h, x) -> list[str]:
    """The corners of the uncertain box where no input inside ``input_limits`` holds the
    output at its operating value: one line each (the corner, the input it needs or that
    no equilibrium was found), for the analysis notes.

    At each corner θ (at most ``budgets.MAX_UNCERTAIN_CORNERS``) the equilibrium of the
    uncertain plant f + Δf(θ) + (g + Δg(θ)) u = 0 with h(x) = h(x_op) is followed from the
    nominal one by damped Newton steps as θ moves from its nominal value in four steps (the
    setpoint sweep's solver). A controller, any controller, cannot hold the output there
    without leaving the input limits: a sliding law that saturates, and Monte-Carlo draws
    near that corner that do not settle, are then the plant's limit, not the design's.
    """
    from itertools import product
    lim = model.input_limits
    if lim is None or not model.uncertain:
        return []
    syms = [model.symbols[k] for k in model.uncertain]
    boxes = [(p.low, p.high) for p in model.uncertain.values()]
    nominal = [float(p.nominal) for p in model.uncertain.values()]
    if 2 ** len(syms) > budgets.MAX_UNCERTAIN_CORNERS:
        return []
    n = len(x)
    u = sp.Symbol("u_hold", real=True)
    z = list(x) + [u]
    rhs = [fi + dfi + (gi + dgi) * u for fi, gi, dfi, dgi in zip(f, g, df, dg)]
    eqs = sp.Matrix(rhs + [h])
    F_ = numeric_function([z, syms], eqs)
    J_ = numeric_function([z, syms], eqs.jacobian(sp.Matrix(z)))
    ss = model.state_space
    u_op = float(ss.operating_point[ss.input])
    out = []
    for corner in product(*boxes):
        zc: np.ndarray | None = np.zeros(n + 1)
        for step in (0.25, 0.5, 0.75, 1.0):
            th = [a + step * (c - a) for a, c in zip(nominal, corner)]
            if zc is None:
                break
            zc = _newton(lambda zv, _r, th=th: F_(list(zv), th),
                         lambda zv, _r, th=th: J_(list(zv), th), zc, 0.0)
        where = ", ".join(f"{k} = {v:.6g}" for k, v in zip(model.uncertain, corner))
        if zc is None:
            out.append(f"at the uncertain corner {where} no equilibrium holding the output "
                       "at its operating value was found")
            continue
        uv = u_op + float(zc[n])
        if not (u_op + lim[0] - 1e-12 <= uv <= u_op + lim[1] + 1e-12):
            out.append(f"at the uncertain corner {where} holding the output at its "
                       f"operating value needs the input {ss.input} = {uv:.6g}, outside its "
                       f"limits [{u_op + lim[0]:.6g}, {u_op + lim[1]:.6g}]: no controller "
                       "holds it there")
    return out


def sweep_json(sw: SetpointSweep) -> dict:
    """The ``setpoint_range`` entry of ``analyze --json``."""
    def num(v):
        return None if v is None or not math.isfinite(v) else float(v)
    return {"range": [sw.low, sw.high], "minimum_phase": sw.minimum_phase,
            "points": [{"setpoint": p.setpoint, "found": p.found,
                        "states": None if p.states is None else
                        {k: num(v) for k, v in p.states.items()},
                        "input": num(p.input),
                        "zeros": [[z.real, z.imag] for z in p.zeros],
                        "minimum_phase": p.minimum_phase, "in_region": p.in_region,
                        "input_ok": p.input_ok} for p in sw.points]}
