"""Sections of a model file that the loader delegates: located-error context, transfer
functions, and the references and constants of the controller and scenario sections.

In: the parsed :class:`~smcgen.model.yamlsafe.Document`. Out: validated pieces for the
:class:`~smcgen.ir.ProcessModel` (see :mod:`smcgen.model.loader`).
"""
from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from smcgen.errors import ModelError
from smcgen.ir import TFForm, TransferFunction, freeze
from smcgen.model.expr import ExprError, parse_expr
from smcgen.model.yamlsafe import Document, format_path
from smcgen.schemes import BASELINES, MATRIX_BASELINES, get_scheme, scheme_names
from smcgen.symbolic import to_float

__all__ = ["Context", "parse_transfer_function", "transfer_function_from_spec",
           "check_references", "check_baselines", "check_noise", "resolve_scenarios",
           "MAX_SCENARIO_SAMPLES"]

#: Most controller samples one scenario may take (horizon / sample_time); the shipped
#: scenarios take at most 20 000, and 10^7 samples already hold ~1 GB of results.
MAX_SCENARIO_SAMPLES = 10_000_000


class Context:
    """The document being loaded, with helpers that raise located errors."""

    def __init__(self, doc: Document):
        self.doc = doc

    def error(self, path, message: str, offset: int | None = None, at_key: bool = False):
        loc = self.doc.key_loc(path) if at_key else self.doc.loc(path, offset)
        return ModelError(message, loc, format_path(path))

    def expr(self, path, names: dict) -> sp.Expr:
        value = self.doc.raw(path)
        if value is None:
            value = self._get(path)
        try:
            return parse_expr(value, names)
        except ExprError as exc:
            raise self.error(path, exc.message, exc.offset) from None

    def const(self, path, names: dict, what: str = "value") -> sp.Expr:
        """A constant expression (number, or formula of parameters) -> exact SymPy number."""
        e = self.expr(path, names)
        if not e.is_number:
            names_used = ", ".join(sorted(str(s) for s in e.free_symbols))
            raise self.error(path, f"{what} must be a constant, but uses {names_used}; "
                                   "use numbers and parameters only")
        try:
            to_float(e)
        except ValueError:
            raise self.error(path, f"{what} is not a finite real number") from None
        return e

    def _get(self, path):
        node = self.doc.data
        for p in path:
            node = node[p]
        return node


def parse_transfer_function(ctx: Context, path, names: dict) -> TransferFunction:
    spec = ctx._get(path)
    c = {k: ctx.const(path + (k,), names, k) for k in spec if k not in ("num", "den")}
    fl = {k: to_float(v) for k, v in c.items()}
    theta = fl.get("theta", 0.0)
    if theta < 0:
        raise ctx.error(path + ("theta",), f"delay theta = {theta:g} is negative; "
                                           "a dead time is >= 0")
    if "num" in spec:
        num = [to_float(ctx.const(path + ("num", i), names, "coefficient"))
               for i in range(len(spec["num"]))]
        den = [to_float(ctx.const(path + ("den", i), names, "coefficient"))
               for i in range(len(spec["den"]))]
        while len(num) > 1 and num[0] == 0:
            num.pop(0)
        if den[0] == 0:
            raise ctx.error(path + ("den", 0), "leading denominator coefficient is zero; "
                                               "write den highest power first")
        if all(v == 0 for v in num):
            raise ctx.error(path + ("num",), "numerator is zero: the output does not "
                                             "depend on the input")
        if len(num) > len(den):
            raise ctx.error(path + ("num",), "improper transfer function (numerator degree "
                                             "above denominator degree); a process is proper")
        return TransferFunction(TFForm.RATIONAL, tuple(num), tuple(den), theta,
                                freeze({"theta": theta}))
    for k in ("tau", "zeta", "a1"):
        if k in fl and fl[k] <= 0:
            raise ctx.error(path + (k,), f"{k} = {fl[k]:g} must be > 0 for a stable "
                                         "low-order model")
    if "b1" in spec:
        form = TFForm.SOPDT_ZERO
        num, den = (-fl["b2"], fl["b1"]), (1.0, fl["a2"], fl["a1"])
        if fl["b1"] == 0:
            raise ctx.error(path + ("b1",), "b1 = 0 gives a zero static gain")
    elif "zeta" in spec:
        form = TFForm.SOPDT
        tau2 = fl["tau"] * fl["tau"]           # float product: inf or 0.0, never an exception
        if not MIN_TAU2 <= tau2 <= MAX_TAU2:
            raise ctx.error(path + ("tau",), f"tau = {fl['tau']:g}: tau**2 = {tau2:g} is outside "
                                             "what the SOPDT realization and its laws (1/tau**2) "
                                             "can use in a double; use a time unit in which the "
                                             "time constants are moderate numbers")
        num, den = (fl["K"],), (tau2, 2 * fl["zeta"] * fl["tau"], 1.0)
    else:
        form = TFForm.FOPDT
        num, den = (fl["K"],), (fl["tau"], 1.0)
    if "K" in fl and fl["K"] == 0:
        raise ctx.error(path + ("K",), "gain K = 0: the output does not depend on the input")
    return TransferFunction(form, tuple(num), tuple(den), theta, freeze(fl))


#: Range of tau**2 of a SOPDT that the realization and the ch. 2 laws (a1 = 1/tau**2) can use
#: within a double.
MIN_TAU2 = 1e-300
MAX_TAU2 = 1e300


def transfer_function_from_spec(spec, source: str = "<scenario>") -> TransferFunction:
    """A TransferFunction from a plain mapping (e.g. a scenario's plant override)."""
    from smcgen.ir import thaw
    doc = Document({"tf": thaw(spec)}, source, {})
    return parse_transfer_function(Context(doc), ("tf",), {})


def _check_observer(ctx: Context, data: dict, states: list, obs: dict, path: tuple,
                    own: dict) -> None:
    """An observer (the model's, or merged with a scenario's override ``own``) reads one
    measured state and places one pole per other state."""
    if obs.get("measured") and obs["measured"] not in states:
        raise ctx.error(path + ("measured",), f"'{obs['measured']}' is not a state")
    measured = data.get("measured", states)
    if obs.get("measured") and obs["measured"] not in measured:
        raise ctx.error(path + ("measured",), f"the observer reads '{obs['measured']}', "
                        f"which is not measured (measured: {', '.join(measured)}); list it "
                        "under 'measured' or read a measured state")
    if not obs.get("measured") and len(measured) != 1 and states:
        raise ctx.error(path, "name the state the observer reads (observer.measured): the "
                        f"model measures {len(measured)} states", at_key=True)
    poles = obs.get("poles")
    if poles is not None and states and len(poles) != len(states) - 1:
        p = path + ("poles",) if "poles" in own else path
        raise ctx.error(p, f"{len(poles)} observer pole(s) for {len(states) - 1} unmeasured "
                        f"state(s); give one pole per state besides the measured one")
    for k in (own.get("initial") or {}):
        if k not in states:
            raise ctx.error(path + ("initial", k), f"'{k}' is not a state", at_key=True)


def _check_seom(ctx: Context, states: list, seom: dict, path: tuple, own: dict) -> None:
    """The SEOM places n − 1 zeros of the auxiliary output (4.34): ``zeros`` and
    ``shift`` give one value per zero."""
    for key in ("zeros", "shift"):
        values = seom.get(key)
        if isinstance(values, list) and states and len(values) != len(states) - 1:
            where = path + (key,) if key in own else path
            raise ctx.error(where, f"{len(values)} value(s) for the {len(states) - 1} "
                            f"zeros of y_e ({len(states)} states); give one per zero")


def check_noise(ctx: Context, data: dict, states: list, noise: dict, path: tuple) -> None:
    """Per-state measurement noise ``{STATE: std}`` names measured states of a state-space
    model (a transfer-function model measures its output: one number)."""
    if "dynamics" not in data:
        raise ctx.error(path, "noise per state needs a state-space model; a transfer-function "
                        "model measures its output(s): give noise_std as one number")
    measured = list(data.get("measured", states))
    for k in noise:
        if k not in measured:
            what = "a state but not measured" if k in states else "not a state"
            raise ctx.error(path + (k,), f"'{k}' is {what}; noise_std names measured "
                            f"states: {', '.join(measured)}", at_key=True)


def check_references(ctx: Context, data: dict, states: list, params: dict, uncertain: dict):
    ctrl = data.get("controller") or {}
    obs = ctrl.get("observer") or {}
    if obs:
        _check_observer(ctx, data, states, obs, ("controller", "observer"), obs)
    seom = ctrl.get("seom") or {}
    if seom:
        _check_seom(ctx, states, seom, ("controller", "seom"), seom)
    for name, sc in (data.get("scenarios") or {}).items():
        base = ("scenarios", name)
        over = (sc.get("controller") or {}).get("observer")
        if isinstance(over, dict):
            _check_observer(ctx, data, states, {**obs, **over}, base + ("controller",
                                                                        "observer"), over)
        over = (sc.get("controller") or {}).get("seom")
        if isinstance(over, dict):
            _check_seom(ctx, states, {**seom, **over}, base + ("controller", "seom"), over)
        for k in sc.get("initial", {}) or {}:
            if k not in states:
                raise ctx.error(base + ("initial", k), f"'{k}' is not a state; initial values "
                                                       f"are given per state", at_key=True)
        for k in sc.get("plant", {}) or {}:
            if k not in ("delay", "transfer_function", "transfer_matrix_scale") \
                    and k not in params and k not in uncertain:
                raise ctx.error(base + ("plant", k), f"'{k}' is not a parameter; plant "
                                                     "overrides name parameters, uncertain "
                                                     "parameters or 'delay'", at_key=True)
        noise = (sc.get("measurement") or {}).get("noise_std")
        if isinstance(noise, dict):
            check_noise(ctx, data, states, noise, base + ("measurement", "noise_std"))
        for i, d in enumerate(sc.get("disturbances", []) or []):
            if "state" in d and d["state"] not in states and "dynamics" in data:
                raise ctx.error(base + ("disturbances", i, "state"),
                                f"'{d['state']}' is not a state")


def _tf_floats(tf: TransferFunction) -> dict:
    """A validated transfer function as the plain mapping of numbers it was read from."""
    if tf.form is TFForm.RATIONAL:
        return {"num": list(tf.num), "den": list(tf.den), "theta": tf.theta}
    return dict(tf.params)


def _sample_time(data: dict, sc: dict):
    """The sample time a scenario runs with: its override's, else the controller's."""
    over = sc.get("controller") or {}
    return over.get("sample_time", (data.get("controller") or {}).get("sample_time"))


def _check_timing(ctx: Context, data: dict, name: str, sc: dict) -> None:
    """The scenario's horizon against the sample time it runs with (its override's, else
    the controller section's): at least one sample, at most MAX_SCENARIO_SAMPLES."""
    base = ("scenarios", name)
    over = sc.get("controller") or {}
    ts = _sample_time(data, sc)
    if ts is None:
        return
    where = ("controller", "sample_time") if "sample_time" not in over \
        else base + ("controller", "sample_time")
    horizon = sc["horizon"]
    if horizon < ts:
        raise ctx.error(base + ("horizon",), f"horizon {horizon:g} is shorter than one "
                        f"sample (sample_time {ts:g}, {format_path(where)}); make the "
                        "horizon at least one sample time")
    if horizon / ts > MAX_SCENARIO_SAMPLES:
        raise ctx.error(base + ("horizon",), f"horizon {horizon:g} is {horizon / ts:.3g} "
                        f"samples of {ts:g}, more than {MAX_SCENARIO_SAMPLES:.0e}; shorten "
                        "the horizon or lengthen the sample time")


def _check_process_kind(ctx: Context, data: dict, name: str, sc: dict, params: dict) -> None:
    """Scenario entries that only one kind of process can use."""
    base = ("scenarios", name)
    matrix = "transfer_matrix" in data
    siso_tf = "transfer_function" in data
    n_out = len(data["transfer_matrix"]) if matrix else 1
    plant = sc.get("plant") or {}
    if sc.get("open_loop") and "dynamics" not in data:
        raise ctx.error(base + ("open_loop",), "an open-loop run holds the input at its "
                        "operating value, which needs a state-space model; remove "
                        "open_loop", at_key=True)
    if siso_tf:
        # the plant is simulated as its state-space realization: strictly proper
        tf_path = (base + ("plant", "transfer_function") if "transfer_function" in plant
                   else ("transfer_function",))
        tf = parse_transfer_function(ctx, tf_path, params)
        if len(tf.num) >= len(tf.den):
            raise ctx.error(tf_path + ("num",), f"scenario {name} simulates this transfer "
                            "function, and a plant must be strictly proper (numerator "
                            "degree below the denominator's); drop the leading numerator "
                            "coefficient or add a lag")
    for i, row in enumerate(data["transfer_matrix"] if matrix else []):
        for j, element in enumerate(row):
            if set(element) != {"K", "tau", "theta"}:
                raise ctx.error(("transfer_matrix", i, j), f"scenario {name} simulates the "
                                "matrix, whose elements are integrated as FOPDT "
                                "{K, tau, theta}; give this element in that form (identify "
                                "it) or remove the scenarios")
    if matrix and "delay" in plant:
        raise ctx.error(base + ("plant", "delay"), "a transfer matrix has a dead time per "
                        "element; scale them with transfer_matrix_scale: {theta: ...}",
                        at_key=True)
    if "dynamics" not in data:
        for k in plant:
            if k not in ("delay", "transfer_function", "transfer_matrix_scale"):
                raise ctx.error(base + ("plant", k), f"a parameter override ('{k}') changes "
                                "the physics of a state-space model; for a transfer "
                                "function give plant.transfer_function instead",
                                at_key=True)
    if "transfer_function" in plant and not siso_tf:
        raise ctx.error(base + ("plant", "transfer_function"), "a plant transfer_function "
                        "replaces the model's own, so it needs a model with a "
                        "transfer_function; remove it", at_key=True)
    if "transfer_matrix_scale" in plant and not matrix:
        raise ctx.error(base + ("plant", "transfer_matrix_scale"), "transfer_matrix_scale "
                        "needs a model with a transfer_matrix; remove it", at_key=True)
    for i, d in enumerate(sc.get("disturbances") or []):
        path = base + ("disturbances", i)
        if "state" in d and "dynamics" not in data:
            raise ctx.error(path, "a state disturbance needs a state-space model; for a "
                            "transfer matrix give transfer_functions (one per output)")
        if "transfer_functions" in d:
            if not matrix:
                raise ctx.error(path, "input-disturbance transfer_functions need a model "
                                "with a transfer_matrix; remove them")
            tfs = d["transfer_functions"]
            if len(tfs) != n_out:
                raise ctx.error(path + ("transfer_functions",), f"{len(tfs)} transfer "
                                f"function(s) for {n_out} outputs; give one per output")
            for j, t in enumerate(tfs):
                if set(t) != {"K", "tau", "theta"}:
                    raise ctx.error(path + ("transfer_functions", j), "a disturbance "
                                    "transfer function is a FOPDT {K, tau, theta}")
    value = sc.get("setpoint", {}).get("value") if isinstance(sc.get("setpoint"), dict) \
        else sc.get("setpoint")
    scheme = (sc.get("controller") or {}).get("scheme",
                                              (data.get("controller") or {}).get("scheme"))
    if not matrix and not sc.get("open_loop") and value not in (None, 0) \
            and scheme in scheme_names() and not get_scheme(scheme).tracks_setpoint:
        tracking = ", ".join(n for n in scheme_names() if get_scheme(n).tracks_setpoint)
        raise ctx.error(base + ("setpoint",), f"{scheme} is a regulator (it holds the "
                        f"operating point): setpoint changes are for {tracking}; "
                        "remove 'setpoint'", at_key=True)
    if isinstance(value, list) and (not matrix or len(value) != n_out):
        raise ctx.error(base + ("setpoint", "value"), f"{len(value)} setpoint(s) for "
                        f"{n_out} output(s); give "
                        + ("one number" if n_out == 1 else f"a list of {n_out}"))


def _check_compare(ctx: Context, data: dict, name: str, sc: dict, params: dict) -> None:
    """Baselines a scenario compares against: known names that this process can run."""
    matrix = "transfer_matrix" in data
    names = MATRIX_BASELINES if matrix else BASELINES
    for i, b in enumerate(sc.get("compare") or []):
        path = ("scenarios", name, "compare", i)
        if b not in names:
            kind = "a transfer matrix" if matrix else "this process"
            raise ctx.error(path, f"'{b}' is not a baseline for {kind}; available: "
                            f"{', '.join(names)}")
        if b == "pidsmc" and "dynamics" not in data:
            raise ctx.error(path, "pidsmc needs a state-space model (it compensates the "
                            "nonlinearity through the normal form); remove it")
        if b in ("camacho_2000", "camacho_2003", "pi_blt", "roh_oh_1999") and not matrix \
                and "transfer_function" not in data and "design_model" not in data:
            raise ctx.error(path, f"{b} is designed on a transfer function; add a "
                            "design_model or remove it")
        if b in ("camacho_2000", "camacho_2003", "pi_blt", "camacho_rojas_2000"):
            _check_fopdt_delay(ctx, data, path, b, params)
        if b == "roh_oh_1999" and not matrix:
            design = (data.get("design_model") or {}).get("transfer_function") \
                or data.get("transfer_function") or {}
            fopdt = set(design) == {"K", "tau", "theta"}
            if fopdt or ("num" in design and data.get("identify") != "sopdt"):
                raise ctx.error(path, "roh_oh_1999 is designed on a SOPDT model, and the "
                                "design model is " + ("a FOPDT" if fopdt else "not identified "
                                                      "as SOPDT (identify: sopdt)")
                                + "; remove it or give a SOPDT design model")


def _check_fopdt_delay(ctx: Context, data: dict, path, baseline: str, params: dict) -> None:
    """Camacho's tuning divides by the dead time and a FOPDT without one has no ultimate
    gain (BLT): the FOPDT these baselines are designed on needs θ > 0."""
    spec_paths = []
    if "transfer_matrix" in data:
        spec_paths = [("transfer_matrix", i, i) for i in range(len(data["transfer_matrix"]))]
    elif "design_model" in data:
        spec_paths = [("design_model", "transfer_function")]
    elif "transfer_function" in data:
        spec_paths = [("transfer_function",)]
    for sp_path in spec_paths:
        spec = ctx._get(sp_path)
        if set(spec) != {"K", "tau", "theta"}:
            continue            # fitted by two points: the fit has a positive dead time
        theta = to_float(ctx.const(sp_path + ("theta",), params, "theta"))
        ts = _sample_time(data, ctx._get(path[:2]))
        if ts and theta / ts > MAX_SCENARIO_SAMPLES:
            raise ctx.error(path, f"{baseline} keeps a delay line of theta / sample_time = "
                            f"{theta / ts:.3g} samples ({format_path(sp_path)}.theta = "
                            f"{theta:g}), more than {MAX_SCENARIO_SAMPLES:.0e}; check the "
                            "dead time or remove the baseline")
        if theta == 0:
            why = ("its tuning divides by the dead time" if baseline.startswith("camacho")
                   else "a FOPDT without dead time has no ultimate gain")
            raise ctx.error(path, f"{baseline} needs a dead time θ > 0 ({why}), and "
                            f"{format_path(sp_path)} has theta = 0; remove {baseline} from "
                            "compare or give the process its dead time")


def check_baselines(ctx: Context, data: dict) -> None:
    """Settings of the ``baselines:`` section against the process: one entry per loop of a
    transfer matrix, and PI settings that define an integral time τ_I = Kc/ki > 0."""
    cfg = data.get("baselines") or {}
    n = len(data["transfer_matrix"]) if "transfer_matrix" in data else None
    for name, keys in (("pi_sequential", ("kc", "ki")),
                       ("camacho_rojas_2000", ("lambda1", "lambda0"))):
        if name not in cfg:
            continue
        if n is None:
            raise ctx.error(("baselines", name), f"{name} is a baseline of a transfer "
                            "matrix; remove it", at_key=True)
        for k in keys:
            values = cfg[name].get(k)
            if values is not None and len(values) != n:
                raise ctx.error(("baselines", name, k), f"{len(values)} value(s) for {n} "
                                f"loops; give one per loop")
    pi = cfg.get("pi_sequential")
    if pi:
        for i, (kc, ki) in enumerate(zip(pi["kc"], pi["ki"])):
            if ki == 0 or kc / ki <= 0:
                raise ctx.error(("baselines", "pi_sequential", "ki", i),
                                f"ki = {ki:g} with kc = {kc:g} gives no integral time "
                                "tau_I = kc/ki > 0; give ki with the sign of kc, non-zero")


def resolve_scenarios(ctx: Context, data: dict, const_names: dict) -> dict:
    """Scenario sections with constant expressions (initial values, plant values) as floats.

    Also checks what the schema cannot: the horizon against the sample time, the entries
    that only one kind of process uses, and the baselines of ``compare:``.
    """
    out = {}
    params = {k: v for k, v in const_names.items() if not k.endswith("_op")}
    for name, sc in (data.get("scenarios") or {}).items():
        _check_timing(ctx, data, name, sc)
        _check_process_kind(ctx, data, name, sc, params)
        _check_compare(ctx, data, name, sc, params)
        sc = dict(sc)
        base = ("scenarios", name)
        if "disturbances" in sc:
            dist = []
            for i, d in enumerate(sc["disturbances"]):
                if "transfer_functions" in d:
                    path = base + ("disturbances", i, "transfer_functions")
                    d = {**d, "transfer_functions": [
                        _tf_floats(parse_transfer_function(ctx, path + (j,), params))
                        for j in range(len(d["transfer_functions"]))]}
                dist.append(d)
            sc["disturbances"] = dist
        if "initial" in sc:
            sc["initial"] = {k: to_float(ctx.const(base + ("initial", k), const_names,
                                                   f"initial value of {k}"))
                             for k in sc["initial"]}
        obs = (sc.get("controller") or {}).get("observer")
        if isinstance(obs, Mapping) and "initial" in obs:
            path = base + ("controller", "observer", "initial")
            ctrl = dict(sc["controller"])
            ctrl["observer"] = {**obs, "initial": {
                k: to_float(ctx.const(path + (k,), const_names, f"observer start of {k}"))
                for k in obs["initial"]}}
            sc["controller"] = ctrl
        if "plant" in sc:
            plant = {}
            for k, v in sc["plant"].items():
                if k == "transfer_function":
                    plant[k] = _tf_floats(parse_transfer_function(
                        ctx, base + ("plant", k), params))
                elif isinstance(v, Mapping) or k == "transfer_matrix_scale":
                    plant[k] = v
                else:
                    plant[k] = to_float(ctx.const(base + ("plant", k), const_names, k))
            sc["plant"] = plant
        out[name] = sc
    return out
