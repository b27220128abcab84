"""The "true" plant of a scenario as plain numeric functions (docs/model-format.md §4).

In: a state-space :class:`~smcgen.ir.ProcessModel` and one scenario section.
Out: :class:`PlantFunctions` (NumPy callables, no SymPy), for the simulator.

Parameter overrides in ``plant:`` change the physics: f_p(x) = F(X_op + x; p_true)
− r, with r the residual of the printed operating point at nominal parameters,
so the plant's equilibrium moves. With ``hold_operating_point: true`` the change
is applied to the deviation model, f_p(x) = F(X_op + x; p_true) − F(X_op; p_true),
so the origin stays an equilibrium (the thesis's reading). Uncertain parameters
take their scenario values (default: nominal) in Δf and Δg.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import sympy as sp

from smcgen.errors import ModelError
from smcgen.ir import ProcessModel

__all__ = ["PlantFunctions", "plant_for_scenario", "transfer_function_plant", "plant_model",
           "scenario_parameters", "transfer_function_plant_model",
           "transfer_function_parameters", "measurement_for"]


@dataclass(frozen=True)
class PlantFunctions:
    states: tuple
    measured_idx: tuple
    operating_point: np.ndarray     # absolute operating values of the states
    input_op: float
    rhs: Callable                   # (x, u) -> dx/dt, deviation units, true plant
    output: Callable                # x -> h(x), deviation units
    delay: float                    # true input delay
    disturbances: tuple             # (state index, value, from)
    x0: np.ndarray                  # initial deviation state
    equilibrium_shift: np.ndarray   # f_p(0): non-zero when the physics moved the equilibrium
    measure: Callable | None = None  # x -> measured values (absolute), when not states
    output_op: float = 0.0          # absolute value of the output at the operating point


def _true_values(model: ProcessModel, scenario) -> dict:
    values = model.nominal_values()
    for key, v in (scenario.get("plant") or {}).items():
        if key in ("delay", "transfer_function"):
            continue
        sym = model.symbols[key]
        if isinstance(v, Mapping):
            values[sym] = values[sym] * sp.nsimplify(v["scale"], rational=True)
        else:
            values[sym] = sp.nsimplify(v, rational=True)
    return values


def _tf_plant(model: ProcessModel, scenario) -> PlantFunctions:
    """State-space realization (controllable canonical form) of a SISO transfer function."""
    plant = scenario.get("plant") or {}
    if len(model.transfer) != 1 or len(model.transfer[0]) != 1:
        raise ModelError("closed-loop simulation of transfer matrices is not available yet",
                         None, model.source)
    tf = scenario_transfer_function(model, scenario)
    if scenario.get("disturbances"):
        raise ModelError("state disturbances are not defined for a transfer-function plant",
                         None, model.source)
    return transfer_function_plant(tf, float(plant.get("delay", tf.theta)), model.source)


def scenario_transfer_function(model: ProcessModel, scenario):
    """The true transfer function of a SISO scenario (its ``plant.transfer_function`` or
    the model's)."""
    from smcgen.model.sections import transfer_function_from_spec
    plant = scenario.get("plant") or {}
    return (transfer_function_from_spec(plant["transfer_function"], model.source)
            if "transfer_function" in plant else model.transfer[0][0])


def transfer_function_plant(tf, delay: float, source=None) -> PlantFunctions:
    """Plant of one SISO :class:`~smcgen.ir.TransferFunction` with the given true delay."""
    from scipy import signal
    num, den = np.array(tf.num, float), np.array(tf.den, float)
    if len(num) >= len(den):
        raise ModelError("the plant transfer function must be strictly proper", None, source)
    A, B, C, _ = signal.tf2ss(num, den)
    b = B.ravel()
    c = C.ravel()

    def rhs(xv, uv):
        return A @ xv + b * uv

    n = A.shape[0]
    return PlantFunctions(("y",), (), np.zeros(n), 0.0, rhs, lambda xv: float(c @ xv), delay,
                          (), np.zeros(n), np.zeros(n), measure=lambda xv: np.array([c @ xv]))


def plant_for_scenario(model: ProcessModel, scenario, measured=None) -> PlantFunctions:
    """Numeric true plant of ``scenario`` (see module docstring).

    ``measured`` lists the states the controller reads, in its y order (default: the
    model's measured states); ``["y"]`` means the process output.
    """
    ss = model.state_space
    if ss is None:
        return _tf_plant(model, scenario)
    values = _true_values(model, scenario)
    x = list(ss.x)
    zero = {xi: sp.S.Zero for xi in x}
    f = [sp.sympify(e).xreplace(values) for e in ss.f]
    if scenario.get("hold_operating_point"):
        f = [e - e.xreplace(zero) for e in f]
    g = [sp.sympify(e).xreplace(values) for e in ss.g]
    df = [sp.sympify(e).xreplace(values) for e in ss.df]
    dg = [sp.sympify(e).xreplace(values) for e in ss.dg]
    drift = [fi + dfi for fi, dfi in zip(f, df)]
    gain = [gi + dgi for gi, dgi in zip(g, dg)]
    fd = sp.lambdify([x], drift, "math")
    fg = sp.lambdify([x], gain, "math")
    fh = sp.lambdify([x], sp.sympify(ss.h).xreplace(values), "math")

    def rhs(xv, uv):
        a = fd(xv)
        b = fg(xv)
        return np.array([ai + bi * uv for ai, bi in zip(a, b)])

    op = np.array([ss.operating_point[s] for s in ss.states])
    init = scenario.get("initial") or {}
    x0 = np.array([init.get(s, ss.operating_point[s]) for s in ss.states]) - op
    dist = []
    for d in scenario.get("disturbances") or []:
        if "state" in d:
            dist.append((list(ss.states).index(d["state"]), float(d["value"]),
                         float(d.get("from", 0.0))))
    delay = float((scenario.get("plant") or {}).get("delay", model.delay))
    shift = np.array([float(sp.sympify(e).xreplace(zero).evalf(20)) for e in f])
    measured = list(measured or model.measured)

    def out(xv):
        return float(fh(list(xv)))

    if measured == ["y"]:
        y_op = float(ss.output_op)
        return PlantFunctions(tuple(ss.states), (), op, float(ss.operating_point[ss.input]),
                              rhs, out, delay, tuple(dist), x0, shift,
                              measure=lambda xv: np.array([y_op + out(xv)]), output_op=y_op)
    # output_op: a setpoint is sent to the controller in absolute units (y_op + r) whatever
    # the controller measures
    return PlantFunctions(tuple(ss.states), tuple(list(ss.states).index(m) for m in
                                                  measured), op,
                          float(ss.operating_point[ss.input]), rhs,
                          out, delay, tuple(dist), x0, shift, output_op=float(ss.output_op))


@dataclass(frozen=True)
class PlantModel:
    """The plant with its parameters as inputs, for the compiled scenario runner.

    drift(x, p) and gain(x, p) give dx/dt = drift − shift + gain·u + d, with
    ``shift`` = 0 for a physical parameter change and drift(0, p) when the
    operating point is held; ``params`` orders p.
    """

    x: tuple
    params: tuple           # SymPy symbols, in the order of the runtime vector p
    drift: tuple
    gain: tuple
    output: object


def plant_model(model: ProcessModel) -> PlantModel:
    """Symbolic plant of a state-space model with every parameter left free (of a SISO
    transfer function: its realization's entries, :func:`transfer_function_plant_model`)."""
    ss = model.state_space
    if ss is None:
        return transfer_function_plant_model(len(model.transfer[0][0].den) - 1)
    params = tuple(model.symbols[k] for k in list(model.parameters) + list(model.uncertain))
    drift = tuple(sp.sympify(f) + sp.sympify(df) for f, df in zip(ss.f, ss.df))
    gain = tuple(sp.sympify(g) + sp.sympify(dg) for g, dg in zip(ss.g, ss.dg))
    return PlantModel(tuple(ss.x), params, drift, gain, sp.sympify(ss.h))


def transfer_function_plant_model(order: int) -> PlantModel:
    """Symbolic plant of a SISO transfer function of the given order: ẋ = A x + B u,
    y = C x with every entry of A, B, C a runtime parameter (row-major A, then B, C), so
    one compiled runner serves any transfer function of that order (see
    :func:`transfer_function_parameters`)."""
    n = int(order)
    x = sp.symbols(f"x1:{n + 1}", real=True)
    A = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"A{i}_{j}", real=True))
    B = sp.symbols(f"B0:{n}", real=True)
    C = sp.symbols(f"C0:{n}", real=True)
    drift = tuple(sp.Add(*[A[i, j] * x[j] for j in range(n)]) for i in range(n))
    return PlantModel(tuple(x), tuple(A) + tuple(B) + tuple(C), drift, tuple(B),
                      sp.Add(*[C[j] * x[j] for j in range(n)]))


def transfer_function_parameters(tf) -> np.ndarray:
    """The runtime parameters of :func:`transfer_function_plant_model` for ``tf``: the
    realization that :func:`transfer_function_plant` simulates."""
    from scipy import signal
    A, B, C, _ = signal.tf2ss(np.array(tf.num, float), np.array(tf.den, float))
    return np.concatenate([np.asarray(A).ravel(), np.asarray(B).ravel(), np.asarray(C).ravel()])


def scenario_parameters(model: ProcessModel, pm: PlantModel, scenario) -> tuple:
    """(p vector, shift vector) of a scenario for :class:`PlantModel` (see its docstring)."""
    if model.state_space is None:
        return transfer_function_parameters(scenario_transfer_function(model, scenario)), \
            np.zeros(len(pm.x))
    values = _true_values(model, scenario)
    p = np.array([float(values[s]) for s in pm.params])
    if scenario.get("hold_operating_point"):
        ss = model.state_space
        zero = {xi: sp.S.Zero for xi in ss.x}
        shift = np.array([float(sp.sympify(f).xreplace(values).xreplace(zero).evalf(30))
                          for f in ss.f])
    else:
        shift = np.zeros(len(pm.x))
    return p, shift


def measurement_for(model: ProcessModel, measurement, measured) -> dict | None:
    """A scenario's ``measurement`` section with a per-state ``noise_std: {STATE: std}``
    turned into one standard deviation per value the controller reads, in its ``y[]``
    order ``measured`` (a state missing from the mapping gets none). A controller that
    reads the output (``measured == ["y"]``, the chapter 2 schemes) gets the noise of
    the state the output is, when it is one. A single number is left as it is: every
    measured value (docs/model-format.md §4)."""
    if not measurement or not isinstance(measurement.get("noise_std"), Mapping):
        return measurement
    noise = measurement["noise_std"]
    names = list(measured)
    ss = model.state_space
    if names == ["y"] and ss is not None:
        by_symbol = {str(x): s for x, s in zip(ss.x, ss.states)}
        names = [by_symbol.get(str(ss.h), "")]
    return {**measurement, "noise_std": [float(noise.get(n, 0.0)) for n in names]}
