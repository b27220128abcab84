"""Frozen data objects passed between the pipeline stages; no stage logic lives here.

``ProcessModel`` (model stage) -> ``Analysis`` (analysis stage) -> later stages.
Every object is immutable: a stage never mutates its input, it returns a new
object. Mappings are read-only views.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # SymPy is imported lazily: loading a cached controller must stay fast
    import sympy as sp

__all__ = [
    "ProcessKind", "TFForm", "UncertainParameter", "TransferFunction", "StateSpace",
    "ProcessModel", "StepResponse", "freeze", "ExprFunction", "RK4Function",
]


def freeze(obj: Any) -> Any:
    """Recursively turn dicts into read-only mappings and lists into tuples."""
    if isinstance(obj, Mapping):
        return MappingProxyType({k: freeze(v) for k, v in obj.items()})
    if isinstance(obj, (list, tuple)):
        return tuple(freeze(v) for v in obj)
    return obj


def thaw(obj: Any) -> Any:
    """Inverse of :func:`freeze`: plain dicts and lists (for JSON output)."""
    if isinstance(obj, Mapping):
        return {k: thaw(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [thaw(v) for v in obj]
    return obj


class ProcessKind(Enum):
    STATE_SPACE = "state_space"
    TRANSFER_FUNCTION = "transfer_function"
    TRANSFER_MATRIX = "transfer_matrix"


class TFForm(Enum):
    FOPDT = "fopdt"            # K e^{-θs}/(τs + 1)                       (2.23)
    SOPDT = "sopdt"            # K e^{-θs}/(τ²s² + 2ζτs + 1)              (2.1)
    SOPDT_ZERO = "sopdt_zero"  # (-b2 s + b1) e^{-θs}/(s² + a2 s + a1)    (2.20)
    RATIONAL = "rational"      # num(s)/den(s) e^{-θs}


@dataclass(frozen=True)
class UncertainParameter:
    """A parameter known only within a design range."""

    name: str
    nominal: float
    low: float
    high: float


@dataclass(frozen=True)
class TransferFunction:
    """One SISO element ``num(s)/den(s) e^{-θ s}``; coefficients highest power first."""

    form: TFForm
    num: tuple
    den: tuple
    theta: float
    params: Mapping = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True)
class StateSpace:
    """Nonlinear affine process in deviation variables, eq. (3.1).

    ``f, g`` are the nominal vector fields, ``df, dg`` the uncertainty terms
    Δf, Δg (they may contain the symbols of uncertain parameters), ``h`` the
    output; all are expressions of the deviation states ``x`` (SymPy symbols
    named like the states) and of parameter symbols. f(0) = 0 and h(0) = 0 at
    nominal parameters hold exactly: the operating-point residual
    ``residual`` (the exact constant F(X_op, U_op)) has been subtracted, as the
    thesis does in its deviation models (4.45).
    """

    states: tuple
    input: str
    x: tuple
    u: sp.Symbol
    operating_point: Mapping       # absolute values of states and input, floats
    f: tuple
    g: tuple
    df: tuple
    dg: tuple
    h: sp.Expr
    residual: tuple                # exact constants F_i(X_op, U_op)
    residual_relative: tuple       # |F_i| / largest term of F_i, floats
    eta: tuple | None              # user-given η (deviation), or None
    uncertainty_given: bool
    output_op: float = 0.0         # H(X_op): the output's absolute value at the operating point


@dataclass(frozen=True)
class StepResponse:
    """Step-response data (docs/model-format.md §5): time, inputs and outputs."""

    source: str
    t: tuple
    u: Mapping                     # column name -> tuple of floats
    y: Mapping


@dataclass(frozen=True)
class ProcessModel:
    """A validated model file, the output of the model stage."""

    name: str
    title: str
    time_unit: str
    source: str
    kind: ProcessKind
    parameters: Mapping            # name -> exact SymPy number (nominal)
    symbols: Mapping               # parameter / uncertain name -> SymPy symbol
    uncertain: Mapping             # name -> UncertainParameter
    state_space: StateSpace | None
    transfer: tuple | None         # rows of TransferFunction (1x1 for a SISO process)
    delay: float
    input_limits: tuple | None     # (low, high) of the deviation input
    measured: tuple
    region: Mapping                # state -> (low, high) absolute, for bounds
    controller: Mapping | None     # validated controller section, read-only
    scenarios: Mapping             # validated scenario sections, read-only
    identify: str | None
    design_model: TransferFunction | None  # low-order model for the ch. 2 schemes, if given
    lines: Mapping                 # dotted key path -> line number, for messages
    digest: str = ""               # sha256 of the model file's bytes
    baselines: Mapping = field(default_factory=lambda: MappingProxyType({}))  # settings
    #: measured name -> noise standard deviation the design assumes (``sensor_noise``)
    sensor_noise: Mapping = field(default_factory=lambda: MappingProxyType({}))
    #: (low, high) of the setpoints a user may ask for, absolute output units, or None
    setpoint_range: tuple | None = None
    #: state / input name (``y``/``u`` for a transfer-function model) -> engineering unit
    units: Mapping = field(default_factory=lambda: MappingProxyType({}))

    def nominal_values(self) -> dict:
        """Parameter symbol -> nominal exact value, uncertain ones included."""
        import sympy as sp
        out = {self.symbols[k]: v for k, v in self.parameters.items()}
        for k, p in self.uncertain.items():
            out[self.symbols[k]] = sp.nsimplify(p.nominal, rational=True)
        return out

    def where(self, path: str) -> str:
        """``file:line`` of a key path, for error context."""
        line = self.lines.get(path)
        return f"{self.source}:{line}" if line else self.source


@dataclass(frozen=True)
class Linearization:
    """A, B, C of the deviation model at the operating point and its poles/zeros (4.8)."""

    A: Any                # numpy (n, n)
    B: Any                # numpy (n,)
    C: Any                # numpy (n,)
    poles: tuple
    zeros: tuple
    zero_polynomial: tuple  # P̃(s) = C Adj(sI − A) B, highest power first (length n)
    states: tuple = ()      # state names, for the python-control labels
    input: str = "u"
    output: str = "y"
    delay: float = 0.0      # the model's input delay θ (time_unit)

    def to_control(self):
        """The linearization as a ``control.StateSpace`` with state, input and output names.

        Deviation variables at the operating point (A, B, C, D = 0); the input delay is not
        part of it (see :meth:`to_control_tf`). Needs python-control (``smcgen[control]``).
        """
        import numpy as np
        ct = _python_control()
        n = len(self.A)
        states = list(self.states) or [f"x{i + 1}" for i in range(n)]
        return ct.ss(np.asarray(self.A, float), np.asarray(self.B, float).reshape(n, 1),
                     np.asarray(self.C, float).reshape(1, n), np.zeros((1, 1)),
                     states=states, inputs=[self.input], outputs=[self.output])

    def to_control_tf(self, delay: str | None = None, pade_order: int = 3):
        """The transfer function C (sI − A)⁻¹ B = P̃(s)/det(sI − A) (4.8) as a
        ``control.TransferFunction``.

        ``delay`` None leaves the input delay θ out; ``"pade"`` multiplies by the
        ``pade_order`` Padé approximant of e^{−θs} (python-control 0.10 has no exact
        delay element). Needs python-control (``smcgen[control]``).
        """
        if delay not in (None, "pade"):
            raise ValueError(f"delay must be None or 'pade', not {delay!r}")
        import numpy as np
        ct = _python_control()
        # P̃(s)/det(sI − A), (4.8): the analysis's own numerator, not a state-space conversion
        num = np.trim_zeros(np.asarray(self.zero_polynomial, float), "f")
        tf = ct.tf(num, np.poly(np.asarray(self.A, float)), inputs=[self.input],
                   outputs=[self.output])
        if delay is None or self.delay == 0:
            return tf
        num, den = ct.pade(self.delay, pade_order)
        delayed = ct.series(ct.tf(num, den), tf)
        return ct.tf(delayed.num, delayed.den, inputs=[self.input], outputs=[self.output])


def _python_control():
    try:
        import control
    except ImportError:
        raise ImportError("python-control is not installed: `pip install smcgen[control]`")\
            from None
    return control


@dataclass(frozen=True)
class Analysis:
    """The output of the analysis stage (docs/method.md, Pipeline, stage 2, and Analysis).

    For state-space processes the fields from ``relative_degree`` to
    ``steady_state`` are set; ``normal_form`` is None when the output is
    non-minimum phase and no η could be found; ``psi`` (Ψ_j, Q̃_j, z⁰) is set when
    the output is non-minimum phase and there are at least two states. For
    transfer-function processes ``tf`` (SISO) or ``matrix`` (n×n) is set instead.
    Only facts of the process: the controller's design is a :class:`ControllerDesign`.
    """

    model: ProcessModel
    relative_degree: int | None = None
    lg_at_op: float | None = None
    kappa: int | None = None
    w: int | None = None
    matching: str | None = None
    lie: tuple = ()                  # L_f^k h, k = 0..ρ (nominal parameters)
    linearization: Linearization | None = None
    minimum_phase: bool | None = None
    normal_form: Any = None          # analysis.normal_form.NormalFormResult
    psi: Any = None                  # analysis.seom.PsiAnalysis
    setpoints: Any = None            # analysis.setpoints.SetpointSweep (setpoint_range)
    b_min: Any = None                # analysis.bounds.BMin
    steady_state: Mapping | None = None
    tf: Any = None                   # analysis.tf.TFAnalysis
    matrix: Any = None               # analysis.tf.MatrixAnalysis
    design_model: Any = None         # analysis.tf.TFAnalysis of model.design_model
    controller: Mapping | None = None  # the controller section with derived values
    recommended_scheme: str | None = None
    notes: tuple = ()


@dataclass(frozen=True)
class ControllerDesign:
    """The controller-dependent design the synthesis stage derives from an :class:`Analysis`
    and the controller settings (docs/architecture-decisions.md, 69).

    ``seom`` is set for a state-space process with at least two states whose output is
    non-minimum phase or whose scheme is ``seom_smc``; ``observer`` when the controller
    has a sliding observer. ``smcgen analyze`` reports it beside the analysis.
    """

    seom: Any = None                 # synthesis.zeros.SeomDesign: ε, z, redesign, t*
    observer: Any = None             # synthesis.observer.ObserverGains
    notes: tuple = ()                # what the design could not do


@dataclass(frozen=True)
class StateField:
    """One array of the generated controller's persistent state (all doubles)."""

    name: str
    length: int
    doc: str


@dataclass(frozen=True)
class ExprFunction:
    """A numeric function of the law, handed from synthesis to codegen.

    CasADi function ``NAME_<key>(in0, in1, ...)``: one input vector per group of
    ``inputs`` (SymPy symbols), one output vector holding ``outputs`` (SymPy
    expressions of those symbols) in order.
    """

    kind: ClassVar[str] = "expr"   # part of the law hash's canonical form
    inputs: tuple                  # groups of SymPy symbols
    outputs: tuple                 # SymPy expressions


@dataclass(frozen=True)
class RK4Function:
    """``x`` advanced over one sample by ``steps`` RK4 sub-steps of length ``h`` of
    ``ẋ = rhs(x, u, extra)`` with ``u`` and ``extra`` held (predictor, observer).

    CasADi function ``NAME_<key>(x, u, extra...) -> x_next``.
    """

    kind: ClassVar[str] = "rk4"    # part of the law hash's canonical form
    x: tuple                       # state symbols
    u: Any                         # input symbol
    extra: tuple                   # further held inputs (e.g. the measurement)
    rhs: tuple                     # SymPy expressions, one per state
    steps: int
    h: float


@dataclass(frozen=True)
class ControllerLaw:
    """The output of the synthesis stage: a scheme's equations and constants, in SymPy.

    All expressions are in the deviation states ``x`` with every parameter
    replaced by its nominal value; the code generator turns ``functions``
    into C and ``constants`` into ``#define``\\ s. ``step`` names the
    hand-written C step of the scheme (a template of the code generator).
    """

    name: str
    scheme: str
    x: tuple                       # deviation state symbols
    u: sp.Symbol
    functions: Mapping             # CasADi function key -> ExprFunction | RK4Function
    constants: Mapping             # name -> float (sample time, gains, limits, ...)
    int_constants: Mapping         # name -> int (sizes, indices)
    arrays: Mapping                # name -> tuple of floats (operating point, ...)
    state_fields: tuple            # StateField, in struct order
    measured: tuple                # measured state names, in y order
    states: tuple
    input: str
    operating_point: Mapping       # absolute operating values
    settings: Mapping              # resolved controller settings, for reports and manifest
    model_hash: str                # hash of the model file and compile options
    notes: tuple = ()


@dataclass(frozen=True)
class GeneratedCode:
    """Emitted sources (in memory, deterministic) and the manifest describing them."""

    name: str
    files: Mapping                 # file name -> bytes
    manifest: Mapping
    content_hash: str              # sha256 of the emitted files (manifest excluded)
    model_hash: str = ""           # cache key of the build (not part of the files)
