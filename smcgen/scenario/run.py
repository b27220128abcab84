"""Scenario runs: the closed-loop, open-loop and transfer-matrix simulations of a model.

In: a :class:`~smcgen.ir.ProcessModel` and a scenario name. Out: ``(SimResult, metrics,
settings)``. This module strings the stages together for one scenario — the compiled
controller or the Python reference (pipeline, runtime.reference), the true plant
(scenario.plant), the simulation engine (sim) and the baselines (synthesis.baselines) —
and adds the
horizon warnings of the SEOM.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path

from smcgen.errors import SynthesisError
from smcgen.pipeline import analyze, compile, design, load_model, synthesize
from smcgen.schemes import get_scheme

__all__ = ["process_of", "scenario_errors", "controller_dir", "compile_runner", "check_plant_steps",
           "run_scenario", "simulate", "fastest_rate", "matrix_plant", "matrix_setpoint",
           "scenario_setpoint"]


def fastest_rate(model) -> float:
    """Largest |pole| of the nominal linearization (sizes the plant's RK4 sub-steps).

    The poles of the analysis stage, without running the rest of it (ε-redesign, normal
    form) once per scenario.
    """
    import numpy as np
    import sympy as sp

    from smcgen.analysis.linear import jacobian_at, polynomial_roots
    ss = model.state_space
    if ss is None:
        poles = polynomial_roots(model.transfer[0][0].den)
    else:
        nominal = model.nominal_values()
        f = [sp.sympify(e).xreplace(nominal) for e in ss.f]
        A = jacobian_at(f, ss.x, {xi: sp.S.Zero for xi in ss.x})
        poles = np.linalg.eigvals(np.array(A.tolist(), dtype=float))
    return float(max((abs(complex(p)) for p in poles), default=1.0))


def _finite_metrics(met: dict, name: str, label: str, warnings: list) -> dict:
    """Metrics with non-finite values as None (JSON null), and a warning saying so: a
    closed loop that diverged to inf or NaN is a result to report, not a crash.

    Examples
    --------
    >>> w = []
    >>> _finite_metrics({"iae": 1.0, "ise": float("inf"), "status_flags": 0}, "s", "pi", w)
    {'iae': 1.0, 'ise': None, 'status_flags': 0}
    >>> w[0].startswith("scenario s: pi: ise not finite")
    True
    """
    bad = [k for k, v in met.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        warnings.append(f"scenario {name}: {label}: {', '.join(bad)} not finite (the loop "
                        "diverged or its errors overflow a double); reported as null")
    out = {k: (None if k in bad else v) for k, v in met.items()}
    if isinstance(out.get("per_loop"), list):
        out["per_loop"] = [_finite_metrics(m, name, label, []) for m in out["per_loop"]]
    return out


def designed_rate(settings: Mapping) -> tuple[float, str] | None:
    """(the slowest rate of the designed sliding dynamics, what it is) from the resolved
    settings: the slowest root of c_0 + c_1 s + … + c_ρ s^ρ (the surface (3.18) with the
    integral's c_0, or the ch. 2 surface c_1 + c_2 s), in 1/time unit; None without a
    surface.

    Examples
    --------
    >>> designed_rate({"sliding": {"c": [1.0]}, "integral": {"gain": 0.25, "c0": 0.25}})
    (0.25, 'the integral rate λ_I')
    >>> designed_rate({"sliding": {"c": [4.0, 1.0]}})
    (4.0, 'the surface root')
    """
    import numpy as np

    from smcgen.settings import surface_polynomial
    got = surface_polynomial(settings)
    if got is None or len(got[0]) < 2:
        return None
    coeffs, has_integral = got
    roots = np.roots(coeffs[::-1])
    if not len(roots) or np.any(roots.real >= 0):
        return None
    k = int(np.argmin(np.abs(roots.real)))
    rate = float(-roots[k].real)
    is_int = has_integral and math.isclose(
        rate, float(settings["integral"].get("gain", math.nan)), rel_tol=1e-6)
    return rate, "the integral rate λ_I" if is_int else "the surface root"


def slow_design_warning(settings: Mapping, met: Mapping, sc: Mapping, horizon: float,
                        time_unit: str) -> str | None:
    """Why an unsettled run may not have settled, when the design says so: an error in its
    slowest designed mode (rate p) enters the 2 % band only after about ln(50)/p, and the
    horizon leaves less after the scenario's last event (setpoint change, disturbance
    onset), the last 10 % of it excepted (what ``settled`` asks, docs/json-outputs.md).
    Only for a run that did not settle: how much of the error is in that mode depends on
    the scenario (a model error that only the integral removes is all in it)."""
    if met.get("settled") or met.get("settling_time") is not None:
        return None
    got = designed_rate(settings)
    if got is None:
        return None
    rate, what = got
    events = [0.0] + [float(d.get("from", 0.0)) for d in sc.get("disturbances") or []]
    setpoint = sc.get("setpoint")
    if isinstance(setpoint, Mapping):
        events.append(float(setpoint.get("at", 0.0)))
    t_event = max(events)
    need, left = math.log(50.0) / rate, 0.9 * horizon - t_event
    if need <= left:
        return None
    return (f"the design's slowest closed-loop rate is {rate:.4g} 1/{time_unit} ({what}): "
            f"an error in that mode enters the 2 % band only after about ln(50)/{rate:.4g} = "
            f"{need:.4g} {time_unit}, more than the {max(left, 0.0):.4g} {time_unit} the "
            f"horizon leaves after t = {t_event:.4g} (its last 10 % excepted); lengthen the "
            "horizon, or make the design faster (integral.gain, sliding; smcgen tune)")


def process_of(model):
    """What the whole-process metrics read of a run of ``model``
    (:class:`~smcgen.sim.metrics.Process`): the states, their operating point and the
    ``region`` of a state-space model; the output(s) ``y`` (``y1``, ``y2``, ... of a
    transfer matrix) of a transfer-function model, which has no physical states."""
    from smcgen.sim.metrics import Process
    ss = model.state_space
    if ss is None:
        n = len(model.transfer)
        return Process(("y",) if n == 1 else tuple(f"y{i + 1}" for i in range(n)),
                       outputs=True)
    return Process(tuple(ss.states), tuple(float(ss.operating_point[s]) for s in ss.states),
                   dict(model.region), float(ss.operating_point[ss.input]))


def _judged(res, met: dict, process, model, name: str, label: str, warnings: list) -> dict:
    """``met`` with the whole-process metrics, ``settled`` and the ``verdict`` sentence; a
    state that left its region is also a warning (the output alone is no success)."""
    from smcgen.sim.metrics import verdict, whole_process
    met = whole_process(res, met, process)
    met["verdict"] = verdict(res, met, process, model.time_unit)
    if met["left_region_time"] > 0:
        warnings.append(f"scenario {name}: {label}: {met['verdict']}")
    return met


def _override_paths(node, prefix=()):
    """Every key path of a controller override (mappings only; lists are leaves)."""
    for k, v in node.items():
        yield prefix + (k,)
        if isinstance(v, Mapping):
            yield from _override_paths(v, prefix + (k,))


def _blamed_key(overrides, message: str) -> tuple:
    """The override key a synthesis message names (``predictor.delay``, ``b_min``), the
    most specific first; ``()`` when it names none of them."""
    best, score = (), (0, 0)
    for path in _override_paths(overrides):
        dotted = ".".join(str(p) for p in path)
        for text, weight in ((dotted, 2), (str(path[-1]), 1)):
            if re.search(rf"(?<![\w.]){re.escape(text)}(?![\w])", message):
                if (weight, len(path)) > score:
                    best, score = path, (weight, len(path))
    return best


@contextmanager
def scenario_errors(model, name: str, sc, key: str | None = None):
    """Re-raise a synthesis or code-generation error of a scenario's controller override
    with the scenario's name and the override's ``file:line`` (the key the message names
    when it names one), instead of the model's ``controller`` section. With ``key`` (e.g.
    ``compare[0]``) the error is that scenario key's, located at it."""
    from smcgen.errors import CodegenError
    try:
        yield
    except (SynthesisError, CodegenError) as exc:
        inner = exc.__cause__ if isinstance(exc.__cause__, type(exc)) else exc
        if key is not None:
            dotted = f"scenarios.{name}.{key}"
            raise type(exc)(f"{model.where(dotted)}: {dotted}: scenario {name}: "
                            f"{inner}") from exc
        overrides = sc.get("controller")
        if not overrides:
            raise
        blamed = _blamed_key(overrides, str(inner))
        dotted = ".".join(["scenarios", name, "controller", *map(str, blamed)])
        stage = "synthesis" if isinstance(exc, SynthesisError) else "codegen"
        what = ("" if blamed else " (the model's controller section merged with this "
                "override)")
        raise type(exc)(f"stage {stage} ({model.where(dotted)}): {dotted}: scenario {name}, "
                        f"controller override{what}: {inner}") from exc


def check_plant_steps(model, name: str, ts: float, horizon: float, rate: float) -> None:
    """Refuse a scenario whose plant integration would not end (a process far stiffer
    than its sample time needs ~ts * rate / PLANT_STEP_BOUND RK4 steps per sample)."""
    from smcgen.errors import ModelError
    from smcgen.sim.closed_loop import MAX_PLANT_STEPS, plant_steps
    steps = plant_steps(ts, horizon, rate)
    if steps > MAX_PLANT_STEPS:
        raise ModelError(f"the plant's fastest pole (rate {rate:.3g} per {model.time_unit}) "
                         f"needs {steps:.3g} integration steps over the horizon {horizon:g}, "
                         f"more than {MAX_PLANT_STEPS:.0e}; check the time constants (a "
                         "process this stiff is not sampled at "
                         f"{ts:g}) or shorten the horizon", None,
                         f"{model.where(f'scenarios.{name}')}: scenarios.{name}")


def controller_dir(out_dir, name: str, overrides) -> Path:
    """Build folder of a controller variant: ``out_dir`` itself without overrides."""
    base = Path(out_dir)
    if not overrides:
        return base
    from smcgen.ir import thaw
    key = hashlib.sha256(json.dumps(thaw(overrides), sort_keys=True).encode()).hexdigest()[:12]
    return base / "variants" / f"{name}-{key}"


def compile_runner(model, out_dir, overrides=None):
    """The compiled scenario runner (plant + generated controller in one library)."""
    from smcgen.runtime.build import build_runner, cached_runner
    from smcgen.sim.compiled_runner import CompiledMatrixRunner, CompiledRunner
    ctrl = compile(model, out_dir, overrides)
    mh = ctrl.manifest["model_hash"]
    matrix = model.transfer is not None and len(model.transfer) > 1
    # a runner built for this model hash is used without any symbolic work (the stamp
    # records the hash and the library's SHA-256)
    lib = cached_runner(ctrl.directory, model.name, mh)
    if lib is None:
        from smcgen.codegen.plant import generate_matrix_runner, generate_runner
        from smcgen.runtime.build import cached_build
        from smcgen.scenario.plant import plant_model
        law = synthesize(model, overrides)
        files = (generate_matrix_runner(law) if matrix
                 else generate_runner(law, plant_model(model)))
        lib = build_runner(cached_build(ctrl.directory, model.name, mh), files, mh)
    ny = int(ctrl.manifest["sizes"]["NY"])
    return ctrl, (CompiledMatrixRunner(lib, model.name, ny) if matrix
                  else CompiledRunner(lib, model.name, ny))


def runner_covers(model, sc) -> bool:
    """Whether the compiled scenario runner can simulate this scenario: a state-space
    plant, a transfer matrix of FOPDT elements, or a SISO transfer function of the model's
    order (the runner's plant is generated for that order)."""
    if model.state_space is not None:
        return True
    if model.transfer is None:
        return False
    if len(model.transfer) > 1:
        return True                    # the matrix runner takes the elements as arguments
    from smcgen.scenario.plant import scenario_transfer_function
    tf = scenario_transfer_function(model, sc)
    return len(tf.den) == len(model.transfer[0][0].den) and len(tf.num) < len(tf.den)


def check_setpoint(model, name: str, value: float, constants: dict) -> None:
    """A scenario setpoint (deviation units) outside the interval the controller accepts
    (``RLO``..``RHI``: ``setpoint_range`` or the output's region) is an error of the
    scenario: the controller would keep its old setpoint while the metrics are taken
    against the new one."""
    lo, hi = constants.get("RLO"), constants.get("RHI")
    if lo is None or hi is None or float(lo) - 1e-12 <= value <= float(hi) + 1e-12:
        return
    from smcgen.errors import ModelError
    y_op = float(model.state_space.output_op) if model.state_space is not None else 0.0
    raise ModelError(f"scenario {name}: the setpoint {y_op + value:g} (step {value:g}) is "
                     f"outside [{y_op + float(lo):g}, {y_op + float(hi):g}], the interval the "
                     "controller accepts (setpoint_range, else the output's region); widen "
                     "setpoint_range or make the step smaller", None,
                     model.where(f"scenarios.{name}.setpoint"))


def run_scenario(model, name: str, out_dir, controller: str = "runner"):
    """Simulate one scenario: returns (SimResult, metrics dict, controller settings).

    ``controller`` selects the engine: ``runner`` (plant and generated controller in
    one compiled call), ``compiled`` (Python plant loop calling the generated C step
    through ctypes) or ``reference`` (Python loop with the Python reference step).
    """
    import numpy as np

    from smcgen.errors import ModelError
    from smcgen.scenario.plant import plant_for_scenario
    from smcgen.sim.closed_loop import run_closed_loop
    from smcgen.sim.metrics import metrics
    if name not in model.scenarios:
        raise ModelError(f"no scenario '{name}'; the model has: "
                         f"{', '.join(model.scenarios) or 'none'}", None, model.source)
    sc = model.scenarios[name]
    if sc.get("open_loop"):
        return _open_loop(model, name, sc)
    if model.transfer is not None and len(model.transfer) > 1:
        return _matrix_scenario(model, name, sc, out_dir, controller)
    overrides = sc.get("controller") or None
    ts = (overrides or {}).get("sample_time", (model.controller or {}).get("sample_time"))
    if ts is not None:                  # before anything is built
        check_plant_steps(model, name, float(ts), float(sc["horizon"]), fastest_rate(model))
    runner = None
    if controller == "runner" and not runner_covers(model, sc):
        controller = "compiled"
    with scenario_errors(model, name, sc):
        if controller == "reference":
            from smcgen.runtime.reference import make_reference
            law = synthesize(model, overrides)
            ctrl = make_reference(law)
            settings = dict(law.settings)
            measured = list(law.measured)
            constants = dict(law.constants)
        elif controller == "runner":
            ctrl, runner = compile_runner(model, controller_dir(out_dir, model.name,
                                                                overrides), overrides)
            settings = dict(ctrl.manifest["settings"])
            measured = list(ctrl.manifest["measured"])
            constants = dict(ctrl.manifest.get("constants") or {})
        else:
            ctrl = compile(model, controller_dir(out_dir, model.name, overrides), overrides)
            settings = dict(ctrl.manifest["settings"])
            measured = list(ctrl.manifest["measured"])
            constants = dict(ctrl.manifest.get("constants") or {})
    value, at = scenario_setpoint(sc)
    check_setpoint(model, name, float(value), constants)
    if value != 0.0 and not get_scheme(settings["scheme"]).tracks_setpoint:
        raise SynthesisError(f"scenario {name}: setpoint changes are not supported by "
                             f"{settings['scheme']} (a regulator); remove 'setpoint'")
    plant = plant_for_scenario(model, sc, measured)
    from smcgen.scenario.plant import measurement_for
    meas = measurement_for(model, sc.get("measurement"), measured)
    rate = fastest_rate(model)
    ts, horizon = float(settings["sample_time"]), float(sc["horizon"])
    observed = settings.get("observer") is not None
    if runner is not None:
        from smcgen.scenario.plant import plant_model, scenario_parameters
        p, shift = scenario_parameters(model, plant_model(model), sc)
        res = runner.run(x0=plant.x0, p=p, shift=shift, ts=ts, horizon=horizon,
                         delay=plant.delay, disturbances=plant.disturbances,
                         measurement=meas, fastest_rate=rate,
                         u_limits=tuple(settings["input_limits"]), record_observer=observed,
                         setpoint=float(value), setpoint_at=float(at))
    else:
        res = run_closed_loop(plant, ctrl, ts, horizon, measurement=meas,
                              fastest_rate=rate, u_limits=tuple(settings["input_limits"]),
                              setpoint=float(value), setpoint_at=float(at),
                              record_observer=observed)
    # the law's failed assumptions come first: they explain what the metrics show
    warnings: list = [f"scenario {name}: {w}" for w in settings.get("assumption_warnings") or ()]
    process = process_of(model)
    met = _judged(res, metrics(res), process, model, name, "the closed loop", warnings)
    met["final_abs_error"] = float(np.abs(res.y[-1] - res.r[-1]))
    met = _finite_metrics(met, name, "the closed loop", warnings)
    slow = slow_design_warning(settings, met, sc, horizon, model.time_unit)
    if slow:
        warnings.append(f"scenario {name}: the closed loop: {slow}")
    baselines = {}
    bl_law = None                  # the law the baselines' runners measure and set up like
    for i, bname in enumerate(sc.get("compare") or []):
        from smcgen.synthesis.baselines import make_baselines
        # the output-feedback baselines read the output, whatever the controller measures;
        # PIDSMC reads the controller's measured states
        bplant, bmeas = plant, meas
        own_plant = bname != "pidsmc" and measured != ["y"] and model.state_space is not None
        if own_plant:
            bplant = plant_for_scenario(model, sc, ["y"])
            bmeas = measurement_for(model, sc.get("measurement"), ["y"])
        with scenario_errors(model, name, sc, f"compare[{i}]"):
            made = make_baselines(bname, model, ts, tuple(settings["input_limits"]),
                                  bplant.output_op, bplant.input_op)
        # with the controller's compiled runner, each baseline in one of its own (plant and
        # baseline in one C call, equal to the Python loop to rounding: decision 88); the
        # Python loop for a baseline without C, or one that needs its own output plant
        compiled_bl = {}
        if runner is not None and not own_plant:
            from smcgen.sim.compiled_baselines import compile_baselines
            bl_law = bl_law or synthesize(model, overrides)     # once per scenario
            compiled_bl = compile_baselines(made, bl_law, plant_model(model),
                                            ctrl.directory / "baselines").runners
        for label, base in made.items():
            brunner = compiled_bl.get(label)
            if brunner is not None:
                bres = brunner.run(x0=plant.x0, p=p, shift=shift, ts=ts, horizon=horizon,
                                   delay=plant.delay, disturbances=plant.disturbances,
                                   measurement=meas, fastest_rate=rate,
                                   u_limits=tuple(settings["input_limits"]),
                                   setpoint=float(value), setpoint_at=float(at))
            else:
                bres = run_closed_loop(bplant, base, ts, horizon, measurement=bmeas,
                                       fastest_rate=rate,
                                       u_limits=tuple(settings["input_limits"]),
                                       setpoint=float(value), setpoint_at=float(at))
            bmet = _judged(bres, metrics(bres), process, model, name, label, warnings)
            baselines[label] = (bres, _finite_metrics(bmet, name, label, warnings))
    settings["baselines"] = baselines
    seom_info = settings.get("seom") or {}
    t_hold = seom_info.get("hold_time")
    for key, what in (("margin_lost_time", "the SEOM's b_min margin is lost"),
                      ("singular_time", "L_g h_s(0, t) vanishes (singular time)")):
        t_crit = seom_info.get(key)
        if t_crit is not None and seom_info.get("lambda_s", 0) > 0 and horizon >= t_crit:
            if t_hold is not None and t_hold < t_crit:
                continue       # the blend is held before (the note below)
            warnings.append(f"scenario {name}: horizon {horizon:g} reaches t = {t_crit:.3g} "
                            f"{model.time_unit}, where {what}")
    if t_hold is not None and horizon >= t_hold:
        warnings.append(f"scenario {name}: the SEOM blend is held from t = {t_hold:.3g} "
                        f"{model.time_unit} (status bit 8), before its singular time "
                        f"{seom_info.get('singular_time'):.3g}: from then y_s is a fixed "
                        "statically equivalent output, whose offset under model mismatch "
                        "the hold keeps (nmp_smc removes it with its outer loop)")
    settings["warnings"] = warnings
    return res, met, settings


def _matrix_scenario(model, name, sc, out_dir, controller):
    """A scenario of an n×n transfer-matrix process (decentralized_smc and baselines)."""
    from smcgen.sim.tf_matrix import matrix_metrics, run_matrix_loop
    overrides = sc.get("controller") or None
    runner = None
    with scenario_errors(model, name, sc):
        if controller == "reference":
            from smcgen.runtime.reference import make_reference
            law = synthesize(model, overrides)
            ctrl, settings = make_reference(law), dict(law.settings)
        elif controller == "runner":
            ctrl, runner = compile_runner(model, controller_dir(out_dir, model.name,
                                                                overrides), overrides)
            settings = dict(ctrl.manifest["settings"])
        else:
            ctrl = compile(model, controller_dir(out_dir, model.name, overrides), overrides)
            settings = dict(ctrl.manifest["settings"])
    plant = matrix_plant(model, sc)
    spv, at = matrix_setpoint(sc, len(plant.elements))
    ts, horizon = float(settings["sample_time"]), float(sc["horizon"])
    limits = tuple(settings["input_limits"])
    if runner is not None:
        res = runner.run(plant, ts, horizon, setpoint=spv, setpoint_at=at, u_limits=limits,
                         measurement=sc.get("measurement"))
    else:
        res = run_matrix_loop(plant, ctrl, ts, horizon, setpoint=spv, setpoint_at=at,
                              u_limits=limits, measurement=sc.get("measurement"))
    warnings: list = []
    process = process_of(model)
    met = _finite_metrics(_judged(res, matrix_metrics(res), process, model, name,
                                  "the closed loop", warnings), name, "the closed loop",
                          warnings)
    baselines = {}
    for i, bname in enumerate(sc.get("compare") or []):
        from smcgen.synthesis.baselines import make_matrix_baseline
        with scenario_errors(model, name, sc, f"compare[{i}]"):
            base = make_matrix_baseline(bname, model, ts, limits)
        bres = run_matrix_loop(plant, base, ts, horizon, setpoint=spv, setpoint_at=at,
                               u_limits=limits, measurement=sc.get("measurement"))
        bmet = _judged(bres, matrix_metrics(bres), process, model, name, bname, warnings)
        baselines[bname] = (bres, _finite_metrics(bmet, name, bname, warnings))
    settings["baselines"] = baselines
    settings["warnings"] = warnings
    return res, met, settings


def matrix_plant(model, sc, elements=None):
    """The true plant of a transfer-matrix scenario: rows of (K, τ, θ) per element, the
    scenario's ``transfer_matrix_scale`` applied (unless ``elements`` are given), and its
    feed disturbance."""
    from smcgen.ir import thaw
    from smcgen.sim.tf_matrix import MatrixPlant
    if elements is None:
        scale = thaw(sc.get("plant") or {}).get("transfer_matrix_scale", {})
        elements = tuple(tuple((e.params["K"] * scale.get("K", 1.0),
                                e.params["tau"] * scale.get("tau", 1.0),
                                e.theta * scale.get("theta", 1.0)) for e in row)
                         for row in model.transfer)
    dist, dval, dfrom = (), 0.0, 0.0
    for d in sc.get("disturbances") or []:
        if "transfer_functions" in d:
            dist = tuple((t["K"], t["tau"], t["theta"]) for t in d["transfer_functions"])
            dval, dfrom = float(d.get("value", 1.0)), float(d.get("from", 0.0))
    return MatrixPlant(elements, dist, dval, dfrom)


def _setpoint_config(sc):
    """(value as written, time) of a scenario's ``setpoint`` (a number or {value, at})."""
    sp_cfg = sc.get("setpoint", 0.0)
    return ((sp_cfg, 0.0) if isinstance(sp_cfg, (int, float))
            else (sp_cfg["value"], sp_cfg.get("at", 0.0)))


def matrix_setpoint(sc, n: int):
    """(setpoint vector, time of the step) of a transfer-matrix scenario."""
    value, at = _setpoint_config(sc)
    spv = list(value) if isinstance(value, (list, tuple)) else [float(value)] + [0.0] * (n - 1)
    return spv, float(at)


def scenario_setpoint(sc):
    """(value, time) of a SISO scenario's setpoint step."""
    value, at = _setpoint_config(sc)
    return float(value), float(at)


class _HoldOperatingInput:
    """The "controller" of an open-loop scenario: the input stays at its operating value."""

    status = 0
    state: dict = {}

    def __init__(self, u_op: float):
        self.u_op = u_op

    def step(self, y) -> float:
        return self.u_op


def _open_loop(model, name: str, sc):
    """Open-loop run (input at its operating value) with y_e and y_s for the report."""
    import numpy as np
    import sympy as sp

    from smcgen.scenario.plant import plant_for_scenario
    from smcgen.sim.closed_loop import run_closed_loop
    from smcgen.sim.metrics import metrics
    ss = model.state_space
    an = analyze(model)
    ctrl = model.controller or {}
    ts = float(ctrl.get("sample_time", float(sc["horizon"]) / 2000))
    plant = plant_for_scenario(model, sc)
    rate = fastest_rate(model)
    check_plant_steps(model, name, ts, float(sc["horizon"]), rate)
    limits = model.input_limits or (-np.inf, np.inf)
    res = run_closed_loop(plant, _HoldOperatingInput(ss.operating_point[ss.input]), ts,
                          float(sc["horizon"]), fastest_rate=rate, u_limits=tuple(limits))
    extra = {}
    se = design(an).seom
    if se is not None and se.epsilon is not None:
        nominal = model.nominal_values()
        aux = sp.Add(*[e * p for e, p in zip(se.epsilon, se.psi.functions)])
        f_aux = sp.lambdify([list(ss.x)], sp.sympify(aux).xreplace(nominal), "numpy")
        d = np.array([float(f_aux(list(xk))) for xk in res.x])
        extra["y_e"] = res.y + d
        for lam in sc.get("seom_lambdas") or []:
            extra[f"y_s (λ_s = {lam:g})"] = res.y + d * np.exp(-float(lam) * res.t)
    from dataclasses import replace
    res = replace(res, extra=extra)
    warnings: list = []
    met = _judged(res, metrics(res), process_of(model), model, name, "the open-loop plant",
                  warnings)
    met["final_abs_error"] = float(abs(res.y[-1]))
    met = _finite_metrics(met, name, "the open-loop plant", warnings)
    return res, met, {"scheme": "open_loop", "sample_time": ts, "input_limits": list(limits),
                      "warnings": warnings}


def simulate(model, scenario=None, out_dir="build", controller="runner"):
    """Run one scenario (or all) and return ``{name: (SimResult, metrics, settings)}``.

    Parameters
    ----------
    model : ProcessModel or str or pathlib.Path
        A loaded model or the path of a model file with ``scenarios:``.
    scenario : str, optional
        The scenario to run; default: every scenario of the model.
    out_dir : str or pathlib.Path, default "build"
        The build folder of the compiled controller and runner.
    controller : {"runner", "compiled", "reference"}, default "runner"
        The simulation engine: the compiled closed-loop runner, a Python loop calling the
        compiled step, or a Python loop calling the Python reference (docs/decisions.md 32).

    Returns
    -------
    dict
        Scenario name -> ``(SimResult, metrics, settings)``: the trajectories, the
        metrics of docs/model-format.md §8 (``iae``, ``ise``, ``settling_time``, ...,
        ``status_flags``) and the controller settings used.

    Raises
    ------
    ModelError
        The file is invalid or has no such scenario.
    AnalysisError, SynthesisError, CodegenError, BuildError
        The controller cannot be made (see :func:`smcgen.compile`).

    Examples
    --------
    >>> import tempfile, smcgen
    >>> runs = smcgen.simulate("models/ex2_1_fopdt.yaml", "nominal", tempfile.mkdtemp())
    >>> res, metrics, settings = runs["nominal"]
    >>> round(metrics["iae"], 3), round(metrics["max_abs_u"], 4), metrics["status_flags"]
    (6.513, 0.5513, 0)
    >>> len(res.t), round(float(res.y[-1]), 3), float(res.r[-1])   # y(T) and setpoint r
    (1000, 0.508, 0.5)
    >>> smcgen.simulate("models/ex2_1_fopdt.yaml", "nope", tempfile.mkdtemp())
    Traceback (most recent call last):
    ...
    smcgen.errors.ModelError: models/ex2_1_fopdt.yaml: no scenario 'nope'; the model has: ...
    """
    if isinstance(model, (str, Path)):
        model = load_model(model)
    names = [scenario] if scenario else list(model.scenarios)
    return {n: run_scenario(model, n, out_dir, controller) for n in names}
