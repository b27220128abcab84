"""Monte-Carlo robustness: one scenario of a model over random draws of its true plant.

In: a :class:`~smcgen.ir.ProcessModel`, a scenario name and a :class:`MonteCarloSpec`.
Out: :class:`MonteCarloResult` — the drawn plant of every sample, its closed-loop metrics
(docs/model-format.md §8), a decimated output trajectory, and a summary.

The controller is the model's, synthesized and compiled once and never changed: only the
plant varies, as it would on the real process. Each sample draws, independently and
uniformly (sample k from child k of NumPy's ``SeedSequence(seed)``, so a run is
reproducible and a draw is the same whatever the number of samples or of workers,
:func:`draw_samples`):

- every uncertain parameter over its design range (docs/model-format.md §1, ``uncertain:``) —
  the ranges (3.16)-(3.17) the bounds f_max, b_min are meant to cover;
- with ``spread`` F > 0, every physical parameter p → p·U(1 − F, 1 + F) (state-space
  models); for a transfer-function process the gain K → K·U(1 ± F) and the time scale of
  its dynamics s_τ = U(1 ± F), G(s) → G(s_τ s) (every pole and zero scaled by 1/s_τ);
  for a transfer matrix K and τ of every element independently;
- with ``delay_spread`` F_θ > 0, the true input delay θ → θ·U(1 − F_θ, 1 + F_θ) (per
  element for a transfer matrix);
- a new noise seed when the scenario has measurement noise.

With ``compare``, the scenario's baselines (its ``compare:`` list) run on the same draws
(Python plant loop), and the summary adds their settled fractions, metric percentiles
and, paired draw by draw, how often the controller has the lower IAE.

A transfer-function model has no ``uncertain:`` section; its design uncertainty is the
controller's ``delta`` (±Δ on K, τ, θ, thesis (2.31)), which is then the default of both
spreads. The scenario's own ``plant:`` overrides are the centre of the draws (uncertain
parameters are drawn over their ranges whatever the scenario sets). Physical parameter
changes move the equilibrium unless ``hold_operating_point`` (docs/model-format.md §4) is set,
in the scenario or here.

A sample is *settled* when its settling time (2 % band, docs/model-format.md §8) exists and
leaves at least the last 10 % of the horizon inside the band, its states stay finite and
none leaves its ``region`` (docs/decisions.md 71), *diverged* when its output is not finite
or leaves 10× the initial error (or setpoint step). The summary also counts the samples
that left the region and the longest time outside. The summary gives the
settled fraction with its 95 % Wilson interval, percentiles of the metrics, the worst
sample, and Spearman rank correlations between each drawn quantity and the IAE (which
uncertainty matters).

Engines: every plant runs in the compiled scenario runner (plant and generated controller
in one C call per sample) except a SISO transfer function of another order than the
model's, which runs the compiled step in the
Python loop with the exact transfer-function plant.

Execution: the draws run in chunks of indices (:func:`chunk_run`) in this process, over
local worker processes or on a Dask cluster (:mod:`smcgen.scenario.parallel`,
docs/montecarlo.md); each worker builds the run's plan once (:func:`chunk_setup`) and the
chunks are put back at their indices, so the result does not depend on where they ran.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from smcgen.errors import ModelError, SynthesisError
from smcgen.sim.metrics import DIVERGENCE_FACTOR, SETTLED_DWELL  # noqa: F401 (re-exported)

__all__ = ["MonteCarloSpec", "MonteCarloResult", "run_montecarlo", "default_scenario",
           "METRICS", "TRAJECTORY_POINTS", "DIVERGENCE_FACTOR", "SETTLED_DWELL"]

#: Metrics recorded per sample (docs/model-format.md §8 names; final_error as |e(T)|;
#: left_region_time of the whole process, docs/json-outputs.md).
METRICS = ("iae", "ise", "settling_time", "overshoot", "tv_u", "max_abs_u", "saturated_time",
           "final_abs_error", "left_region_time")
#: Points of the output trajectory kept per sample (for the envelope plot).
TRAJECTORY_POINTS = 400


@dataclass(frozen=True)
class MonteCarloSpec:
    """What to draw. ``spread``/``delay_spread`` None: the model's default (see module)."""

    samples: int = 1000
    seed: int = 0
    spread: float | None = None
    delay_spread: float | None = None
    hold_operating_point: bool | None = None     # None: as the scenario says
    compare: bool = False                        # also run the scenario's baselines

    def __post_init__(self):
        if not (isinstance(self.samples, int) and 1 <= self.samples <= 10_000_000):
            raise ModelError(f"samples = {self.samples!r}: give a whole number from 1 to 1e7")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ModelError(f"seed = {self.seed!r}: give a whole number >= 0")
        for name in ("spread", "delay_spread"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and 0.0 <= v < 1.0):
                raise ModelError(f"{name} = {v!r}: give a fraction in [0, 1) (0.25 = ±25 %)")


@dataclass(frozen=True)
class MonteCarloResult:
    model: str
    title: str
    scenario: str
    figure: str | None
    time_unit: str
    spec: MonteCarloSpec
    spread: float
    delay_spread: float
    names: tuple                    # drawn quantities, columns of ``draws``
    draws: np.ndarray               # (samples, len(names))
    nominal_draw: np.ndarray        # the scenario's plant: its value of each drawn quantity
    metrics: dict                   # metric -> (samples,) float array (NaN = none)
    settled: np.ndarray             # bool (samples,)
    diverged: np.ndarray            # bool (samples,)
    flags: np.ndarray               # OR of the controller status bits per sample
    t: np.ndarray                   # (TRAJECTORY_POINTS,) times of the kept trajectory
    y: np.ndarray                   # (samples, points, outputs) deviation outputs
    y_nominal: np.ndarray           # (points, outputs): the undisturbed scenario
    r: np.ndarray                   # (points, outputs) setpoint
    engine: str
    hold_operating_point: bool
    # label -> {"metrics": {metric: array}, "settled": array, "diverged": array}: the
    # scenario's baselines on the same draws (``MonteCarloSpec.compare``)
    baselines: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    # (low, high) of the uniform box each quantity is drawn on: an uncertain parameter's
    # declared range (whatever the scenario's value), ±spread around the scenario's value
    # for a physical parameter and the delay
    box: tuple = ()
    # how the run was executed: {"workers": K or None, "scheduler": address or None,
    # "chunks": count}; not in ``summary``, which is the same however it ran
    execution: dict = field(default_factory=dict)
    # the output's name and its declared unit (``units:``; None if undeclared), for the
    # report's axis labels
    output: str = "y"
    output_unit: str | None = None


def _output_name(model) -> str:
    """The output as the report names it: h(x) of a state-space model, else ``y``."""
    return str(model.state_space.h) if model.state_space is not None else "y"


def default_scenario(model) -> str:
    """``nominal`` if the model has it, else its first closed-loop scenario."""
    closed = [n for n, sc in model.scenarios.items() if not sc.get("open_loop")]
    if not closed:
        raise ModelError("the model has no closed-loop scenario to draw around; add one "
                         "(docs/model-format.md §4)", None, model.source)
    return "nominal" if "nominal" in closed else closed[0]


def _design_delta(model) -> float:
    """The controller's Δ (2.31): as given, else for a SISO transfer function its scheme's
    default (0.25 of ``sopdt_smc``/``fopdt_smc``, whose Δ bounds K, τ and θ); 0 otherwise
    (a transfer matrix's Δ1, Δ2 bound K and τ only: its spreads are asked for)."""
    ctrl = model.controller or {}
    d = ctrl.get("delta")
    if d is None and (model.transfer is None or len(model.transfer) != 1):
        return 0.0
    if d is None:
        from dataclasses import fields

        from smcgen.schemes import get_scheme
        try:
            cls = get_scheme(ctrl.get("scheme")).settings_class()
        except (KeyError, ValueError, TypeError, AttributeError):
            return 0.0
        d = next((f.default for f in fields(cls) if f.name == "delta"), None)
        if d is None or not isinstance(d, (int, float, list, tuple)):
            return 0.0
    return float(max(d)) if isinstance(d, (list, tuple)) else float(d)


class _Plan:
    """How one sample is turned into a plant and simulated (built once per run)."""

    def __init__(self, model, name, spec, out_dir):
        from smcgen.scenario.run import fastest_rate
        self.model, self.name = model, name
        sc = dict(model.scenarios[name])
        hold = spec.hold_operating_point
        if hold is not None:
            sc["hold_operating_point"] = bool(hold)
        self.sc = sc
        self.rate = fastest_rate(model)
        self.horizon = float(sc["horizon"])
        self.measurement = sc.get("measurement")
        tf_model = model.state_space is None
        delta = _design_delta(model) if tf_model else 0.0
        if delta >= 1 and (spec.spread is None or spec.delay_spread is None):
            # a spread of ±100 % or more draws zero or negative gains and time scales
            raise ModelError(f"delta = {delta:g} is the default Monte Carlo spread of a "
                             "transfer function, and a spread must be below 1 (a draw would "
                             "have a zero or negative gain or time scale); give --spread and "
                             "--delay-spread", None,
                             f"{model.where('controller.delta')}: controller.delta")
        self.spread = spec.spread if spec.spread is not None else delta
        self.delay_spread = spec.delay_spread if spec.delay_spread is not None else delta
        overrides = sc.get("controller") or None
        if model.controller is None:
            raise SynthesisError("the model has no controller section to test; add "
                                 "'controller:' (docs/model-format.md §3)")
        self.kind = ("matrix" if tf_model and len(model.transfer) > 1 else
                     "tf" if tf_model else "state")
        getattr(self, f"_setup_{self.kind}")()     # errors here come before any build
        ts = (overrides or {}).get("sample_time", model.controller.get("sample_time"))
        if self.kind != "matrix" and ts is not None:
            from smcgen.scenario.run import check_plant_steps
            check_plant_steps(model, name, float(ts), self.horizon, self.rate)
        if spec.compare and not sc.get("compare"):
            self._setup_baselines(None)               # the error, before any build
        from smcgen.scenario.run import scenario_errors
        with scenario_errors(model, name, sc):
            self._compile(overrides, out_dir)
        from smcgen.scenario.plant import measurement_for
        # per-state noise in the order of the values the controller reads
        self.measurement = measurement_for(model, self.measurement, self.measured)
        self.baselines, self.baseline_runners, self.output_baselines = {}, {}, {}
        if spec.compare:
            self._setup_baselines(list(sc["compare"]))
            if self.runner is not None:   # each baseline in its own compiled runner
                from smcgen.pipeline import synthesize
                from smcgen.scenario.plant import plant_model
                from smcgen.sim.compiled_baselines import compile_baselines
                pm = None if self.kind == "matrix" else plant_model(model)
                compiled = {k: v for k, v in self.baselines.items()
                            if k not in self.output_baselines}
                self.baseline_runners = compile_baselines(
                    compiled, synthesize(model, overrides), pm,
                    self.ctrl.directory / "baselines").runners if compiled else {}

    # -- controller -------------------------------------------------------------------
    def _compile(self, overrides, out_dir):
        from smcgen.pipeline import compile
        from smcgen.scenario.run import compile_runner, controller_dir
        folder = controller_dir(out_dir, self.model.name, overrides)
        self.runner = None
        from smcgen.scenario.run import runner_covers
        if runner_covers(self.model, self.sc):
            self.ctrl, self.runner = compile_runner(self.model, folder, overrides)
            self.engine = "compiled runner"
        else:
            self.ctrl = compile(self.model, folder, overrides)
            self.engine = "compiled step, Python plant loop"
        st = self.ctrl.manifest["settings"]
        self.ts = float(st["sample_time"])
        self.limits = tuple(st["input_limits"])
        self.measured = list(self.ctrl.manifest["measured"])
        if self.model.transfer is None or len(self.model.transfer) == 1:
            from smcgen.scenario.run import check_setpoint, scenario_setpoint
            check_setpoint(self.model, self.name, float(scenario_setpoint(self.sc)[0]),
                           dict(self.ctrl.manifest.get("constants") or {}))

    # -- state-space plants -----------------------------------------------------------
    def _setup_state(self):
        import sympy as sp

        from smcgen.scenario.plant import plant_for_scenario, plant_model, scenario_parameters
        m = self.model
        self.plant = plant_for_scenario(m, self.sc)    # x0, delay, disturbances
        pm = plant_model(m)
        self.p0, self.shift0 = scenario_parameters(m, pm, self.sc)
        self.param_names = [str(s) for s in pm.params]
        names, lows, highs, kinds = [], [], [], []
        for i, key in enumerate(list(m.parameters) + list(m.uncertain)):
            if key in m.uncertain:
                u = m.uncertain[key]
                if u.high > u.low:
                    names.append(key)
                    lows.append(u.low)
                    highs.append(u.high)
                    kinds.append(("abs", i))
            elif self.spread > 0 and self.p0[i] != 0:
                names.append(key)
                lows.append(self.p0[i] * (1 - self.spread))
                highs.append(self.p0[i] * (1 + self.spread))
                kinds.append(("abs", i))
        if self.delay_spread > 0 and self.plant.delay > 0:
            names.append("delay")
            lows.append(self.plant.delay * (1 - self.delay_spread))
            highs.append(self.plant.delay * (1 + self.delay_spread))
            kinds.append(("delay", None))
        self._box(names, lows, highs, kinds)
        # margin on the plant integrator's rate bound for faster drawn physics
        self.rate /= (1 - self.spread)
        self.hold = bool(self.sc.get("hold_operating_point"))
        ss = m.state_space
        zero = {xi: sp.S.Zero for xi in ss.x}
        self._f0 = sp.lambdify([list(pm.params)], [sp.sympify(f).xreplace(zero) for f in ss.f],
                               "math")
        centre = []
        for kind, i in kinds:
            centre.append(self.plant.delay if kind == "delay" else self.p0[i])
        self.nominal_draw = np.array(centre, dtype=float)

    def _box(self, names, lows, highs, kinds):
        if not names:
            raise ModelError("nothing to draw: the model has no uncertain range of non-zero "
                             "width and no spread was given; give --spread (physical "
                             "parameters) or --delay-spread", None, self.model.source)
        self.names = tuple(names)
        self.lows, self.highs = np.array(lows, float), np.array(highs, float)
        self.kinds = kinds

    def _state_draw(self, draw):
        p, delay = self.p0.copy(), self.plant.delay
        for (kind, i), v in zip(self.kinds, draw):
            if kind == "delay":
                delay = float(v)
            else:
                p[i] = v
        return p, delay

    def _run_state(self, draw, meas):
        if self.runner is None:
            return self._loop(self._plant_state(draw), self.ctrl, meas)
        p, delay = self._state_draw(draw)
        shift = (np.array(self._f0(list(p)), dtype=float) if self.hold
                 else np.zeros(len(self.shift0)))
        value, at = self._setpoint()
        return self.runner.run(x0=self.plant.x0, p=p, shift=shift, ts=self.ts,
                               horizon=self.horizon, delay=delay,
                               disturbances=self.plant.disturbances, measurement=meas,
                               fastest_rate=self.rate, u_limits=self.limits,
                               setpoint=value, setpoint_at=at)

    def _plant_state(self, draw):
        """The drawn plant as numeric functions, for the Python loop."""
        from smcgen.scenario.plant import plant_for_scenario
        p, delay = self._state_draw(draw)
        values = dict(zip(self.param_names, (float(v) for v in p)))
        sc = {**self.sc, "plant": {**values, "delay": delay}}
        return plant_for_scenario(self.model, sc, self.measured)

    def _loop(self, plant, controller, meas):
        """The Python closed loop of ``controller`` (reset first) on a drawn plant."""
        controller.reset()
        if self.kind == "matrix":
            from smcgen.scenario.run import matrix_setpoint
            from smcgen.sim.tf_matrix import run_matrix_loop
            spv, at = matrix_setpoint(self.sc, len(plant.elements))
            return run_matrix_loop(plant, controller, self.ts, self.horizon, setpoint=spv,
                                   setpoint_at=at, u_limits=self.limits, measurement=meas)
        from smcgen.sim.closed_loop import run_closed_loop
        value, at = self._setpoint()
        return run_closed_loop(plant, controller, self.ts, self.horizon, measurement=meas,
                               fastest_rate=self.rate, u_limits=self.limits,
                               setpoint=value, setpoint_at=at)

    def _setpoint(self):
        from smcgen.scenario.run import scenario_setpoint
        return scenario_setpoint(self.sc)

    # -- SISO transfer function -------------------------------------------------------
    def _setup_tf(self):
        from smcgen.scenario.plant import scenario_transfer_function
        plant = self.sc.get("plant") or {}
        self.tf = scenario_transfer_function(self.model, self.sc)
        self.theta = float(plant.get("delay", self.tf.theta))
        names, lows, highs, kinds = [], [], [], []
        if self.spread > 0:
            for nm in ("K", "time_scale"):
                names.append(nm)
                lows.append(1 - self.spread)
                highs.append(1 + self.spread)
                kinds.append((nm, None))
        if self.delay_spread > 0 and self.theta > 0:
            names.append("theta")
            lows.append(self.theta * (1 - self.delay_spread))
            highs.append(self.theta * (1 + self.delay_spread))
            kinds.append(("theta", None))
        self._box(names, lows, highs, kinds)
        self.nominal_draw = np.array([self.theta if k == "theta" else 1.0 for k, _ in kinds])
        # the rate bound of the plant integrator must hold for the fastest draw
        self.rate /= (1 - self.spread)

    def _tf_draw(self, draw):
        """The drawn transfer function (gain, time scale and delay applied)."""
        gain, scale, theta = 1.0, 1.0, self.theta
        for (kind, _), v in zip(self.kinds, draw):
            if kind == "K":
                gain = float(v)
            elif kind == "time_scale":
                scale = float(v)
            else:
                theta = float(v)
        tf = self.tf
        dn, dd = len(tf.num) - 1, len(tf.den) - 1
        num = tuple(gain * c * scale ** (dn - j) for j, c in enumerate(tf.num))
        den = tuple(c * scale ** (dd - j) for j, c in enumerate(tf.den))
        return replace(tf, num=num, den=den, theta=theta)

    def _plant_tf(self, draw):
        from smcgen.scenario.plant import transfer_function_plant
        tf = self._tf_draw(draw)
        return transfer_function_plant(tf, tf.theta, self.model.source)

    def _run_tf(self, draw, meas):
        if self.runner is None:
            return self._loop(self._plant_tf(draw), self.ctrl, meas)
        from smcgen.scenario.plant import transfer_function_parameters
        tf = self._tf_draw(draw)
        n = len(tf.den) - 1
        value, at = self._setpoint()
        return self.runner.run(x0=np.zeros(n), p=transfer_function_parameters(tf),
                               shift=np.zeros(n), ts=self.ts,
                               horizon=self.horizon, delay=tf.theta, measurement=meas,
                               fastest_rate=self.rate, u_limits=self.limits,
                               setpoint=value, setpoint_at=at)

    # -- transfer matrix --------------------------------------------------------------
    def _setup_matrix(self):
        from smcgen.scenario.run import matrix_plant
        base = matrix_plant(self.model, self.sc)
        self.base = base
        names, lows, highs, kinds, centre = [], [], [], [], []
        for i, row in enumerate(base.elements):
            for j, (K, tau, theta) in enumerate(row):
                for label, v, spread, k in (("K", K, self.spread, 0), ("tau", tau, self.spread, 1),
                                            ("theta", theta, self.delay_spread, 2)):
                    if spread > 0 and v != 0:
                        names.append(f"{label}{i + 1}{j + 1}")
                        lo, hi = sorted((v * (1 - spread), v * (1 + spread)))
                        lows.append(lo)
                        highs.append(hi)
                        kinds.append((i, j, k))
                        centre.append(v)
        self._box(names, lows, highs, kinds)
        self.nominal_draw = np.array(centre, float)

    def _plant_matrix(self, draw):
        from smcgen.scenario.run import matrix_plant
        el = [[list(e) for e in row] for row in self.base.elements]
        for (i, j, k), v in zip(self.kinds, draw):
            el[i][j][k] = float(v)
        return matrix_plant(self.model, self.sc, tuple(tuple(tuple(e) for e in row)
                                                       for row in el))

    def _run_matrix(self, draw, meas):
        plant = self._plant_matrix(draw)
        if self.runner is None:
            return self._loop(plant, self.ctrl, meas)
        from smcgen.scenario.run import matrix_setpoint
        spv, at = matrix_setpoint(self.sc, len(plant.elements))
        return self.runner.run(plant, self.ts, self.horizon, setpoint=spv, setpoint_at=at,
                               u_limits=self.limits, measurement=meas)

    # -- baselines --------------------------------------------------------------------
    def _setup_baselines(self, names):
        """{label: controller} of the scenario's ``compare:`` list, built once."""
        self.baselines, self.output_baselines = {}, {}
        if not names:
            raise ModelError(f"scenario '{self.name}' has no 'compare:' list; add the "
                             "baselines to run beside the controller (docs/model-format.md §4)",
                             None, self.model.source)
        from smcgen.scenario.run import scenario_errors
        if self.kind == "matrix":
            from smcgen.synthesis.baselines import make_matrix_baseline
            for i, nm in enumerate(names):
                with scenario_errors(self.model, self.name, self.sc, f"compare[{i}]"):
                    self.baselines[nm] = make_matrix_baseline(nm, self.model, self.ts,
                                                              self.limits)
            return
        from smcgen.synthesis.baselines import make_baselines
        y_op, u_op = ((self.plant.output_op, self.plant.input_op) if self.kind == "state"
                      else (0.0, 0.0))
        for i, nm in enumerate(names):
            with scenario_errors(self.model, self.name, self.sc, f"compare[{i}]"):
                made = make_baselines(nm, self.model, self.ts, self.limits, y_op, u_op)
            self.baselines.update(made)
            # an output-feedback baseline reads the output, whatever the controller
            # measures: on a plant of its own in the Python loop (as smcgen simulate does)
            if self.kind == "state" and nm != "pidsmc" and list(self.measured) != ["y"]:
                self.output_baselines.update(made)

    def run_baselines(self, draw, meas) -> dict:
        """{label: SimResult} of every baseline on the drawn plant: in its compiled runner
        (plant and baseline in one C call, with the controller's run arguments) where it
        has one, else in the Python loop (smcgen.sim.compiled_baselines)."""
        out, plant = {}, None
        for label, ctrl in self.baselines.items():
            if label in self.output_baselines:
                from smcgen.scenario.plant import measurement_for, plant_for_scenario
                p, delay = self._state_draw(draw)
                values = dict(zip(self.param_names, (float(v) for v in p)))
                sc = {**self.sc, "plant": {**values, "delay": delay}}
                ymeas = measurement_for(self.model, self.sc.get("measurement"), ["y"])
                if meas and ymeas and "seed" in meas:
                    ymeas = {**ymeas, "seed": meas["seed"]}
                out[label] = self._loop(plant_for_scenario(self.model, sc, ["y"]), ctrl,
                                        ymeas)
                continue
            runner = self.baseline_runners.get(label)
            if runner is None:
                if plant is None:
                    plant = getattr(self, f"_plant_{self.kind}")(draw)
                out[label] = self._loop(plant, ctrl, meas)
                continue
            own, self.runner = self.runner, runner
            try:
                out[label] = self.run(draw, meas)
            finally:
                self.runner = own
        return out

    def run(self, draw, meas):
        return getattr(self, f"_run_{self.kind}")(draw, meas)

    def metrics(self, res) -> dict:
        from smcgen.scenario.run import process_of
        from smcgen.sim.metrics import metrics, process_metrics
        from smcgen.sim.tf_matrix import matrix_metrics
        met = matrix_metrics(res) if self.kind == "matrix" else metrics(res)
        met["final_abs_error"] = abs(float(met["final_error"]))
        if not hasattr(self, "process"):
            self.process = process_of(self.model)
        met.update(process_metrics(res, self.process))
        return met


def _decimate(res, idx):
    y = np.asarray(res.y, float)
    r = np.asarray(res.r, float)
    if y.ndim == 1:
        y, r = y[:, None], r[:, None]
    return y[idx], r[idx]


def _classify(res, met) -> tuple[bool, bool]:
    """(settled, diverged); for a transfer matrix the settling time is replaced by that of
    the worst loop against 2 % of the largest step or initial error of any loop (a loop
    without its own step has no band of its own). Settled also needs the whole process:
    finite states that never left their region (``met`` has the whole-process metrics of
    :func:`~smcgen.sim.metrics.process_metrics`)."""
    from smcgen.sim.metrics import output_outcome, output_settling_time
    e = np.asarray(res.y, float) - np.asarray(res.r, float)
    if not np.all(np.isfinite(e)):
        met["settling_time"] = None
        return False, True
    met["settling_time"] = output_settling_time(res, met["settling_time"])
    out_ok, diverged = output_outcome(res, met["settling_time"])
    whole = met.get("_states_finite", True) and not met.get("left_region_time")
    return bool(out_ok and whole), diverged


#: With ``workers=None``, at least this many draws per process. A worker's start (Python,
#: NumPy, SymPy, the synthesis that checks the build cache, loading the library) takes about
#: 1 s of CPU, some 500 ch. 3 draws (~2 ms each) or a few dozen of a heavy model; with the
#: calling process working meanwhile, two processes break even near 2 x 256 ch. 3 draws.
AUTO_MIN_DRAWS = 256


def draw_samples(seed: int, indices, lows: np.ndarray, highs: np.ndarray):
    """(draws, noise seeds) of the draws ``indices`` of a run with ``seed``.

    Draw k uses only child k of ``SeedSequence(seed)`` (NumPy's ``spawn``; built directly
    with ``spawn_key=(k,)``, which is what ``SeedSequence(seed).spawn(n)[k]`` is): the
    uniform box point first, then its noise seed. A draw therefore depends on (seed, k)
    only, not on the number of samples, the chunking or the worker that ran it.

    Examples
    --------
    >>> import numpy as np
    >>> a, _ = draw_samples(3, range(4), np.zeros(2), np.ones(2))
    >>> b, _ = draw_samples(3, [2, 3], np.zeros(2), np.ones(2))
    >>> bool(np.array_equal(a[2:], b))
    True
    """
    indices = list(indices)
    draws = np.empty((len(indices), len(lows)))
    seeds = np.empty(len(indices), np.int64)
    width = highs - lows
    for row, k in enumerate(indices):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(k),)))
        draws[row] = lows + width * rng.random(len(lows))
        seeds[row] = rng.integers(0, 2 ** 31 - 1)
    return draws, seeds


def _new_store(n):
    return {"metrics": {key: np.full(n, np.nan) for key in METRICS},
            "settled": np.zeros(n, bool), "diverged": np.zeros(n, bool)}


def _record(plan, store, k, res):
    met = plan.metrics(res)
    store["settled"][k], store["diverged"][k] = _classify(res, met)
    for key in METRICS:
        v = met.get(key)
        store["metrics"][key][k] = np.nan if v is None else float(v)
    return met


def chunk_run(state, chunk, progress: Callable | None = None) -> dict:
    """Simulate the draws ``chunk`` (indices) of a run: their draws, metrics, settled and
    diverged flags, status bits, decimated outputs and baselines' outcomes, row by row.

    ``state`` is ``(plan, idx, seed)`` — the run's plan, the kept trajectory points, the
    seed — from :func:`chunk_setup` in a worker process or the run's own plan in-process.
    ``progress(k)`` is called after each draw with the number of draws of the chunk done.
    """
    plan, idx, seed = state
    m = len(chunk)
    draws, noise_seeds = draw_samples(seed, chunk, plan.lows, plan.highs)
    base_meas = dict(plan.measurement or {})
    noisy = bool(base_meas.get("noise_std"))
    own = _new_store(m)
    base = {label: _new_store(m) for label in plan.baselines}
    flags = np.zeros(m, np.int64)
    ys = None
    with np.errstate(all="ignore"):
        for row in range(m):
            meas = ({**base_meas, "seed": int(noise_seeds[row])} if noisy
                    else plan.measurement)
            res = plan.run(draws[row], meas)
            met = _record(plan, own, row, res)
            flags[row] = int(met.get("status_flags", 0))
            y = _decimate(res, idx)[0]
            if ys is None:
                ys = np.full((m, len(idx), y.shape[1]), np.nan, dtype=np.float32)
            ys[row] = y
            if base:
                for label, bres in plan.run_baselines(draws[row], meas).items():
                    _record(plan, base[label], row, bres)
            if progress is not None:
                progress(row + 1)
    return {"indices": list(chunk), "draws": draws, "own": own, "baselines": base,
            "flags": flags, "ys": ys}


def chunk_setup(payload: bytes, local_dir) -> tuple:
    """The state :func:`chunk_run` needs, built once in a worker process from the run's
    payload (model, scenario, spec, build folder, kept points): the controller and
    runner are loaded from the run's build folder, or — on a cluster worker that does
    not have that folder — compiled into ``local_dir``/smcgen-build."""
    import pickle
    from pathlib import Path
    model, name, spec, out_dir, idx = pickle.loads(payload)
    if local_dir is not None and not Path(out_dir).is_dir():
        out_dir = Path(local_dir) / "smcgen-build"
    return _Plan(model, name, spec, out_dir), idx, spec.seed


def _workers_for(workers, scheduler, n) -> int:
    from smcgen.scenario.parallel import available_cores
    if scheduler is not None:
        if workers is not None:
            raise ModelError("give workers or a scheduler, not both: a scheduler's cluster "
                             "has its own workers")
        return 0
    if workers is None:
        return max(1, min(available_cores(), n // AUTO_MIN_DRAWS))
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ModelError(f"workers = {workers!r}: give a whole number >= 1")
    return min(workers, n)


def run_montecarlo(model, scenario: str | None = None, spec: MonteCarloSpec | None = None,
                   out_dir="build", progress: Callable | None = None, *,
                   workers: int | None = None, scheduler: str | None = None
                   ) -> MonteCarloResult:
    """Draw ``spec.samples`` plants around ``scenario`` and simulate each (see module).

    The controller is synthesized and compiled once; only the plant is drawn. Draw k
    depends only on (``spec.seed``, k), so the result — every per-sample array and the
    summary — is the same bit for bit whatever ``workers`` or ``scheduler`` ran it
    (on one machine; docs/montecarlo.md).

    Parameters
    ----------
    model : ProcessModel or str or pathlib.Path
        A loaded model or the path of a model file with a closed-loop scenario.
    scenario : str, optional
        The scenario to draw around; default ``nominal``, else the first closed-loop one.
    spec : MonteCarloSpec, optional
        Samples, seed, spreads, ``hold_operating_point``, ``compare``; default
        ``MonteCarloSpec()`` (1000 samples, seed 0).
    out_dir : str or pathlib.Path, default "build"
        The build folder of the compiled controller and runner.
    progress : callable, optional
        Called as ``progress(k)`` with the number of samples done, after every chunk.
    workers : int, optional
        Local worker processes; 1 runs in this process. Default: the cores this process
        may use, but at most one per :data:`AUTO_MIN_DRAWS` samples.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``) whose workers run
        the draws (``pip install 'smcgen[distributed]'``); not with ``workers``.

    Returns
    -------
    MonteCarloResult
        The draws, per-sample metrics, settled and diverged flags, status bits, the
        decimated trajectories and ``summary``, the object ``smcgen montecarlo --json``
        prints (docs/model-format.md §9; docs/json-outputs.md); ``execution`` says how
        it ran (not part of the summary).

    Raises
    ------
    ModelError
        No such scenario, an open-loop scenario, no scenario at all, a transfer
        function whose default spread (``controller.delta`` >= 1) must be given, or
        invalid ``workers``.
    SynthesisError
        The model has no controller section.
    smcgen.scenario.parallel.ClusterError
        ``scheduler`` given, but Dask distributed is not installed or nothing answers.

    Examples
    --------
    >>> import tempfile, smcgen
    >>> mc = smcgen.run_montecarlo("models/ch3_cstr.yaml", "nominal",
    ...                            smcgen.MonteCarloSpec(samples=5, seed=1), tempfile.mkdtemp())
    >>> mc.names, mc.draws.shape
    (('e_f',), (5, 1))
    >>> mc.summary["samples"], mc.summary["settled_fraction"], mc.summary["diverged"]
    (5, 1.0, 0)
    >>> round(mc.summary["metrics"]["iae"]["median"], 3)
    0.52
    """
    from smcgen.pipeline import load_model
    if not hasattr(model, "scenarios"):
        model = load_model(model)
    spec = spec or MonteCarloSpec()
    name = scenario or default_scenario(model)
    if name not in model.scenarios:
        raise ModelError(f"no scenario '{name}'; the model has: "
                         f"{', '.join(model.scenarios) or 'none'}", None, model.source)
    if model.scenarios[name].get("open_loop"):
        raise ModelError(f"scenario '{name}' is open loop; Monte Carlo tests a controller, "
                         "choose a closed-loop scenario", None, model.source)
    n = spec.samples
    k_workers = _workers_for(workers, scheduler, n)
    client = None
    if scheduler is not None:
        from smcgen.scenario.parallel import connect
        client = connect(scheduler)              # an absent cluster fails before any build
    try:
        return _run(model, name, spec, out_dir, progress, k_workers, client, scheduler)
    finally:
        if client is not None:
            client.close()


def _run(model, name, spec, out_dir, progress, k_workers, client, scheduler):
    n = spec.samples
    plan = _Plan(model, name, spec, out_dir)

    nominal = plan.run(plan.nominal_draw, plan.measurement)
    n_steps = len(nominal.t)
    idx = np.unique(np.linspace(0, n_steps - 1, min(TRAJECTORY_POINTS, n_steps)).astype(int))
    y_nom, r_nom = _decimate(nominal, idx)

    if k_workers == 1:
        # every draw in this process: progress after every draw
        parts = [chunk_run((plan, idx, spec.seed), list(range(n)), progress)]
    else:
        from pathlib import Path

        from smcgen.scenario.parallel import map_chunks, payload_bytes
        payload = payload_bytes((model, name, spec, str(Path(out_dir).resolve()), idx))
        # locally, this process (plan built) is one of the workers
        pairs = map_chunks(chunk_setup, chunk_run, payload, range(n), workers=k_workers,
                           client=client, progress=progress,
                           local_state=(plan, idx, spec.seed) if client is None else None)
        parts = [part for _, part in pairs]

    draws = np.empty((n, len(plan.names)))
    flags = np.zeros(n, np.int64)
    ys = np.full((n, len(idx), y_nom.shape[1]), np.nan, dtype=np.float32)
    own = _new_store(n)
    base = {label: _new_store(n) for label in plan.baselines}

    def put(store, rows, part):
        for key in METRICS:
            store["metrics"][key][rows] = part["metrics"][key]
        store["settled"][rows] = part["settled"]
        store["diverged"][rows] = part["diverged"]
    for part in parts:
        rows = np.asarray(part["indices"], int)
        draws[rows] = part["draws"]
        flags[rows] = part["flags"]
        ys[rows] = part["ys"]
        put(own, rows, part["own"])
        for label in base:
            put(base[label], rows, part["baselines"][label])
    sc = model.scenarios[name]
    result = MonteCarloResult(
        model=model.name, title=model.title, scenario=name, figure=sc.get("figure"),
        time_unit=model.time_unit, spec=spec, spread=float(plan.spread),
        delay_spread=float(plan.delay_spread), names=plan.names, draws=draws,
        nominal_draw=plan.nominal_draw, metrics=own["metrics"], settled=own["settled"],
        diverged=own["diverged"],
        flags=flags, t=np.asarray(nominal.t)[idx], y=ys, y_nominal=y_nom, r=r_nom,
        engine=plan.engine, hold_operating_point=bool(plan.sc.get("hold_operating_point")),
        baselines=base,
        box=tuple((float(lo), float(hi)) for lo, hi in zip(plan.lows, plan.highs)),
        execution={"workers": k_workers or None, "scheduler": scheduler,
                   "chunks": len(parts)},
        output=_output_name(model), output_unit=model.units.get(_output_name(model)))
    return replace(result, summary=summarize(result))


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k/n (Wilson 1927)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def _pct(v: np.ndarray) -> dict | None:
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return None
    q = np.percentile(v, [0, 5, 50, 95, 100])
    return {"min": float(q[0]), "p5": float(q[1]), "median": float(q[2]), "p95": float(q[3]),
            "max": float(q[4])}


def _outcome(metrics: dict, settled: np.ndarray, diverged: np.ndarray) -> dict:
    """Settled count, fraction and its Wilson interval, diverged count, metric percentiles
    (settling time over the settled draws) of one controller over the draws."""
    n = len(settled)
    k = int(settled.sum())
    lrt = metrics["left_region_time"]
    # a sample whose states are not finite has no left_region_time: counted as having left
    left = ~(np.isfinite(lrt) & (lrt == 0))
    finite = lrt[np.isfinite(lrt)]
    return {"settled": k, "settled_fraction": k / n,
            "settled_fraction_ci95": list(wilson_interval(k, n)),
            "diverged": int(diverged.sum()),
            "left_region": int(left.sum()), "left_region_fraction": float(left.sum()) / n,
            "worst_left_region_time": float(finite.max()) if len(finite) else None,
            "metrics": {key: _pct(v if key != "settling_time" else v[settled])
                        for key, v in metrics.items()}}


def summarize(res: MonteCarloResult) -> dict:
    """Summary object of a run (docs/model-format.md §9; docs/json-outputs.md)."""
    from scipy.stats import spearmanr
    n = len(res.settled)
    iae = res.metrics["iae"]
    sens = {}
    for j, nm in enumerate(res.names):
        col = res.draws[:, j]
        ok = np.isfinite(iae)
        if n >= 3 and np.ptp(col[ok]) > 0 and np.ptp(iae[ok]) > 0:
            rho = spearmanr(col[ok], iae[ok]).statistic
            sens[nm] = None if not np.isfinite(rho) else float(rho)
        else:
            sens[nm] = None
    bad = np.where(np.isfinite(iae), iae, np.inf)
    worst = int(np.argmax(bad))
    out = {
        "model": res.model, "scenario": res.scenario, "samples": n, "seed": res.spec.seed,
        "engine": res.engine,
        "drawn": {nm: {"low": float(res.draws[:, j].min()), "high": float(res.draws[:, j].max()),
                       "centre": float(res.nominal_draw[j]),
                       **({"box": list(res.box[j])} if res.box else {})}
                  for j, nm in enumerate(res.names)},
        "spread": res.spread, "delay_spread": res.delay_spread,
        "hold_operating_point": res.hold_operating_point,
        **_outcome(res.metrics, res.settled, res.diverged),
        "flagged": {"bad_measurement": int(np.count_nonzero(res.flags & 1)),
                    "saturated": int(np.count_nonzero(res.flags & 2)),
                    "division_guard": int(np.count_nonzero(res.flags & 4))},
        "iae_rank_correlation": sens,
        "worst": {"sample": worst, "draw": {nm: float(res.draws[worst, j])
                                            for j, nm in enumerate(res.names)},
                  "iae": None if not np.isfinite(iae[worst]) else float(iae[worst]),
                  "settled": bool(res.settled[worst])},
    }
    if res.baselines:
        out["baselines"] = {}
        for label, b in res.baselines.items():
            out["baselines"][label] = {
                **_outcome(b["metrics"], b["settled"], b["diverged"]),
                # paired over the same draws: how often the controller beats the baseline
                "controller_lower_iae_fraction": float(np.mean(iae < b["metrics"]["iae"])),
            }
    return out
