"""Model stage: a model file -> a validated, frozen :class:`~smcgen.ir.ProcessModel`.

In: a path to a YAML model file (docs/model-format.md). Out: ``ProcessModel`` with
the process in deviation variables, split into f, g, Δf, Δg by affinity in
the input, or with its transfer function(s). Every problem is a
:class:`~smcgen.errors.ModelError` located at the YAML node that causes it.

Order of work: safe YAML -> structure (jsonschema) -> parameters -> names ->
operating point -> expressions -> affine split -> equilibrium check ->
references in the controller and scenario sections.
"""
from __future__ import annotations

import hashlib
import keyword
from collections.abc import Mapping
from pathlib import Path as FsPath

import sympy as sp

from smcgen.errors import ModelError
from smcgen.ir import (
    ProcessKind,
    ProcessModel,
    StateSpace,
    UncertainParameter,
    freeze,
)
from smcgen.model.expr import FUNCTIONS
from smcgen.model.schema import validate_scenario_controllers, validate_structure
from smcgen.model.sections import (
    Context,
    check_baselines,
    check_noise,
    check_references,
    parse_transfer_function,
    resolve_scenarios,
)
from smcgen.model.yamlsafe import Document, format_path, read_yaml
from smcgen.symbolic import Undecidable, to_float, vanishes

__all__ = ["load_model", "load_model_text", "DEFAULT_EQUILIBRIUM_TOLERANCE"]

#: Relative equilibrium tolerance: |dX/dt| at the operating point over the largest
#: term of that balance. The thesis prints operating points to 4-5 digits (docs/method.md,
#: Conventions and thesis errata: the ch. 4 point is an equilibrium to ~1e-5 relative).
DEFAULT_EQUILIBRIUM_TOLERANCE = 1e-4

_RESERVED = set(FUNCTIONS)


def _split_affine(ctx: Context, path, expr: sp.Expr, u: sp.Symbol, nominal: dict,
                  boxes: dict, absolute: dict) -> tuple[sp.Expr, sp.Expr]:
    """Split ``expr = f + g u``; an error names the term that is not affine in u.

    First every exponent is checked with the nominal parameters and the operating
    point substituted (smcgen.budgets.MAX_EXPONENT): ``x**n`` with ``n: 1e9``
    is refused here, before anything evaluates it.
    """
    from smcgen.budgets import BudgetExceeded
    from smcgen.symbolic import check_exponents, float_value, short_str

    at_op = {**{s: sp.S.Zero for s in absolute}, **nominal}
    try:
        check_exponents(expr, at_op, boxes, what="the formula")
        float_value(expr, at_op)
    except BudgetExceeded as exc:
        raise ctx.error(path, str(exc)) from None
    except OverflowError:
        raise ctx.error(path, "the formula, or a part of it, is outside the range of a double "
                              "at the operating point (e.g. exp of a large number); check the "
                              "formula, the parameters and the operating values") from None
    except (ZeroDivisionError, TypeError, ValueError):
        pass                        # singular at the operating point: reported below
    try:
        second = sp.diff(expr, u, 2)
        affine = vanishes(second.xreplace(nominal), boxes)
    except Undecidable:
        affine = False              # e.g. abs(u): zero almost everywhere, never provably
    except BudgetExceeded as exc:
        raise ctx.error(path, str(exc)) from None
    if not affine:
        bad = [t for t in sp.Add.make_args(expr) if sp.diff(t, u, 2) != 0]
        # show the term in the user's absolute variables, not the internal deviations
        term = short_str((bad[0] if bad else expr).xreplace(absolute))
        raise ctx.error(path, f"not affine in the input: term '{term}' is nonlinear in "
                              f"{u}; the process must read f(x) + g(x)*u (eq. 3.1): "
                              "move the nonlinearity into a state or linearize it")
    return expr.xreplace({u: sp.S.Zero}), sp.diff(expr, u)


def _largest_term(expr: sp.Expr, point: dict) -> float:
    """Largest |term| of the expanded balance at ``point`` (the equilibrium tolerance's scale).

    A balance too large to expand (smcgen.budgets.MAX_EXPANDED_TERMS) is measured by
    the terms of its sum as written.
    """
    from smcgen.budgets import BudgetExceeded
    from smcgen.symbolic import bounded_expand

    try:
        terms = sp.Add.make_args(bounded_expand(expr))
    except BudgetExceeded:
        terms = sp.Add.make_args(expr)
    vals = []
    for t in terms:
        try:
            vals.append(abs(to_float(t.xreplace(point))))
        except (ValueError, TypeError, ZeroDivisionError):
            continue                # a term singular on its own: the others give the scale
    return max(vals) if vals else 0.0


_NOT_REAL = (sp.I, sp.zoo, sp.nan, sp.oo)


def _exponents_ok(ctx: Context, path, expr, point: dict, boxes: dict, what: str) -> None:
    """Every exponent of ``expr`` within budget once ``point`` is substituted (the output
    and eta get the check the balances get in _split_affine: ``CB**n`` with ``n: -1e9``
    would make SymPy compute 0.9**-1e9 exactly)."""
    from smcgen.budgets import BudgetExceeded
    from smcgen.symbolic import check_exponents
    try:
        check_exponents(expr, point, boxes, what=what)
    except BudgetExceeded as exc:
        raise ctx.error(path, str(exc)) from None


def _finite_at(ctx: Context, path, exprs, point: dict, what: str, nominal=None) -> None:
    """Raise a located error unless every expression is a finite real number at ``point``
    and, with the ``nominal`` parameter values alone, has no complex or infinite constant.

    A formula that is complex or singular at the operating point (``log`` of a negative
    constant, ``1/(x - x_op)``) would otherwise fail deep in the analysis or the plant.
    """
    for e in exprs:
        e = sp.sympify(e)
        if nominal is not None and e.xreplace(nominal).has(*_NOT_REAL):
            raise ctx.error(path, f"{what} has a complex or infinite constant with the "
                                  "nominal parameters (log or sqrt of a negative number, a "
                                  "division by zero); check the formula and the parameters")
        try:
            to_float(e.xreplace(point))
        except (ValueError, TypeError, ZeroDivisionError):
            raise ctx.error(path, f"{what} is not a finite real number at the operating "
                                  "point (complex or singular there); check the formula, the "
                                  "parameters and the operating values") from None


def _check_names(ctx: Context, data: dict) -> None:
    seen: dict[str, str] = {}
    for section in ("parameters", "uncertain", "states", "input", "let"):
        for name in data.get(section, {}) or {}:
            path = (section, name)
            if name in _RESERVED:
                raise ctx.error(path, f"'{name}' is a function name; rename it", at_key=True)
            if keyword.iskeyword(name):
                raise ctx.error(path, f"'{name}' is a reserved word of the expression syntax "
                                      f"(Python's '{name}'); rename it, e.g. '{name}_'",
                                at_key=True)
            if name.endswith("_op"):
                raise ctx.error(path, f"names ending in '_op' are reserved for operating-point "
                                      f"constants; rename '{name}'", at_key=True)
            if name in seen:
                raise ctx.error(path, f"'{name}' is already declared under '{seen[name]}'; "
                                      "use distinct names", at_key=True)
            seen[name] = section


def _state_space(ctx: Context, data: dict, params: dict, psyms: dict, uncertain: dict):
    states = list(data["states"])
    for key in ("input", "output", "dynamics"):
        if key not in data:
            raise ctx.error((), f"missing required key '{key}' for a state-space process; "
                                "add it (docs/model-format.md §1)")
    (uname,) = list(data["input"])
    cnames = {**psyms}
    for n, p in uncertain.items():
        cnames[n] = sp.nsimplify(p.nominal, rational=True)
    cnames_const = {**params, **{n: sp.nsimplify(p.nominal, rational=True)
                                 for n, p in uncertain.items()}}
    op_exact = {}
    for s in states:
        op_exact[s] = ctx.const(("states", s), cnames_const, f"operating value of {s}")
    op_exact[uname] = ctx.const(("input", uname), cnames_const, f"operating value of {uname}")
    x = tuple(sp.Symbol(s, real=True) for s in states)
    u = sp.Symbol(uname, real=True)
    names = dict(psyms)
    for s in uncertain:
        names[s] = psyms[s]
    for k, v in op_exact.items():
        names[f"{k}_op"] = v
    for s, xs in zip(states, x):
        names[s] = op_exact[s] + xs
    names[uname] = op_exact[uname] + u
    for k in data.get("let", {}) or {}:
        names[k] = ctx.expr(("let", k), names)

    nominal = {psyms[k]: v for k, v in params.items()}
    nominal.update({psyms[k]: sp.nsimplify(p.nominal, rational=True)
                    for k, p in uncertain.items()})
    boxes = {psyms[k]: (p.low, p.high) for k, p in uncertain.items()}
    zero = {xs: sp.S.Zero for xs in x}
    zero[u] = sp.S.Zero
    absolute = {xs: sp.Symbol(s, real=True) - op_exact[s] for s, xs in zip(states, x)}
    absolute[u] = sp.Symbol(uname, real=True) - op_exact[uname]

    dyn = data["dynamics"]
    for k in dyn:
        if k not in states:
            raise ctx.error(("dynamics", k), f"'{k}' is not a state; dynamics keys are the "
                                             f"states: {', '.join(states)}", at_key=True)
    for s in states:
        if s not in dyn:
            raise ctx.error(("dynamics",), f"no equation for state '{s}'; add 'd{s}/dt' "
                                           f"as dynamics.{s}", at_key=True)
    f_list, g_list, residual, rel = [], [], [], []
    tol = float(data.get("equilibrium_tolerance", DEFAULT_EQUILIBRIUM_TOLERANCE))
    bad_eq = []
    for s in states:
        path = ("dynamics", s)
        F = ctx.expr(path, names)
        fa, ga = _split_affine(ctx, path, F, u, nominal, boxes, absolute)
        point = {**zero, **nominal}
        try:
            r = sp.nsimplify(0) + fa.xreplace(point)
            rv = to_float(r)
            to_float(ga.xreplace(point))
        except (ValueError, TypeError, ZeroDivisionError):
            raise ctx.error(path, f"d{s}/dt is not finite at the operating point; check the "
                                  "formula and the operating values") from None
        _finite_at(ctx, path, (fa, ga), point, f"d{s}/dt", nominal)
        scale = _largest_term(fa, point)
        rr = abs(rv) / scale if scale > 0 else 0.0
        if rr > tol:
            bad_eq.append((s, rv, rr))
        f_list.append(fa - r)
        g_list.append(ga)
        residual.append(r)
        rel.append(rr)
    if bad_eq:
        desc = "; ".join(f"d{s}/dt = {rv:.4g} ({rr:.2g} of its largest term)"
                         for s, rv, rr in bad_eq)
        raise ctx.error(("states", bad_eq[0][0]),
                        f"the operating point is not an equilibrium: {desc}, "
                                     f"tolerance {tol:g}; correct the operating values (or the "
                                     "input's) or set equilibrium_tolerance")

    unc = data.get("uncertainty", {}) or {}
    df, dg = [], []
    for k in unc:
        if k not in states:
            raise ctx.error(("uncertainty", k), f"'{k}' is not a state; uncertainty keys are "
                                                f"states: {', '.join(states)}", at_key=True)
    for s in states:
        if s in unc:
            D = ctx.expr(("uncertainty", s), names)
            a, b = _split_affine(ctx, ("uncertainty", s), D, u, nominal, boxes,
                                 absolute)
            _finite_at(ctx, ("uncertainty", s), (a, b), {**zero, **nominal},
                       f"the uncertainty of d{s}/dt", nominal)
        else:
            a, b = sp.Integer(0), sp.Integer(0)
        df.append(a)
        dg.append(b)

    H = ctx.expr(("output",), names)
    if H.has(u):
        raise ctx.error(("output",), f"the output depends on the input '{uname}'; it must "
                                     "be a function of the states only")
    _exponents_ok(ctx, ("output",), H, {**zero, **nominal}, boxes, "the formula")
    H_op = H.xreplace({**zero, **nominal})
    _finite_at(ctx, ("output",), (H_op, H), {**zero, **nominal}, "the output", nominal)
    h = H - H_op
    if not any(h.has(xs) for xs in x):
        raise ctx.error(("output",), "the output does not depend on any state; name a state "
                                     "or a formula of states")
    eta = None
    if "normal_form" in data:
        eta_list = []
        for i in range(len(data["normal_form"]["eta"])):
            e = ctx.expr(("normal_form", "eta", i), names)
            if e.has(u):
                raise ctx.error(("normal_form", "eta", i), "eta must not depend on the input")
            _exponents_ok(ctx, ("normal_form", "eta", i), e, {**zero, **nominal}, boxes,
                          "the formula")
            # parameters take their nominal values, as in the f and g the analysis
            # checks L_g η = 0 against
            eta_list.append((e - e.xreplace({**zero, **nominal})).xreplace(nominal))
        eta = tuple(eta_list)
    op_float = {k: to_float(v) for k, v in op_exact.items()}
    return StateSpace(
        states=tuple(states), input=uname, x=x, u=u, operating_point=freeze(op_float),
        f=tuple(f_list), g=tuple(g_list), df=tuple(df), dg=tuple(dg), h=h,
        residual=tuple(residual), residual_relative=tuple(rel), eta=eta,
        uncertainty_given=bool(unc), output_op=to_float(H_op))


def _load(doc: Document, digest: str) -> ProcessModel:
    validate_structure(doc)
    validate_scenario_controllers(doc)
    ctx = Context(doc)
    data = doc.data
    kinds = [k for k in ("dynamics", "transfer_function", "transfer_matrix") if k in data]
    if len(kinds) != 1:
        what = "none" if not kinds else " and ".join(kinds)
        raise ctx.error((), f"a model needs exactly one of dynamics (with states, input, "
                            f"output), transfer_function or transfer_matrix; found {what}")
    kind = {"dynamics": ProcessKind.STATE_SPACE, "transfer_function":
            ProcessKind.TRANSFER_FUNCTION, "transfer_matrix": ProcessKind.TRANSFER_MATRIX}[kinds[0]]
    if kind is not ProcessKind.STATE_SPACE:
        for key in ("states", "input", "output", "let", "uncertainty", "normal_form",
                    "measured", "region", "delay"):
            if key in data:
                hint = ("give the delay as theta in the transfer function" if key == "delay"
                        else "it belongs to state-space models")
                raise ctx.error((key,), f"'{key}' is not used by a {kind.value} model; {hint}",
                                at_key=True)
    elif "states" not in data:
        raise ctx.error((), "missing required key 'states' for a state-space process; add it")
    _check_names(ctx, data)

    params: dict[str, sp.Expr] = {}
    # states and inputs are known names here, so that using one gets "must be a constant"
    variables = {k: sp.Symbol(k) for sec in ("states", "input", "let")
                 for k in (data.get(sec) or {})}
    for k in data.get("parameters", {}) or {}:
        params[k] = ctx.const(("parameters", k), {**variables, **params}, f"parameter {k}")
    uncertain: dict[str, UncertainParameter] = {}
    for k in data.get("uncertain", {}) or {}:
        nom = to_float(ctx.const(("uncertain", k, "nominal"), params, "nominal"))
        lo = to_float(ctx.const(("uncertain", k, "range", 0), params, "range"))
        hi = to_float(ctx.const(("uncertain", k, "range", 1), params, "range"))
        if not lo <= nom <= hi:
            raise ctx.error(("uncertain", k), f"nominal {nom:g} is outside its range "
                                              f"[{lo:g}, {hi:g}]; fix the range or nominal")
        uncertain[k] = UncertainParameter(k, nom, lo, hi)
    psyms = {k: sp.Symbol(k, real=True) for k in list(params) + list(uncertain)}

    ss = None
    transfer = None
    states: list = []
    const_names = {**params, **{k: sp.nsimplify(p.nominal, rational=True)
                                for k, p in uncertain.items()}}
    if kind is ProcessKind.STATE_SPACE:
        ss = _state_space(ctx, data, params, psyms, uncertain)
        states = list(ss.states)
        const_names.update({f"{k}_op": sp.nsimplify(v, rational=True)
                            for k, v in ss.operating_point.items()})
    elif kind is ProcessKind.TRANSFER_FUNCTION:
        transfer = ((parse_transfer_function(ctx, ("transfer_function",), params),),)
    else:
        rows = data["transfer_matrix"]
        n = len(rows)
        for i, row in enumerate(rows):
            if len(row) != n:
                raise ctx.error(("transfer_matrix", i), f"row {i + 1} has {len(row)} elements; "
                                                        f"a {n}x{n} process needs {n}")
        transfer = tuple(tuple(parse_transfer_function(ctx, ("transfer_matrix", i, j), params)
                               for j in range(n)) for i in range(n))

    delay = 0.0
    if "delay" in data:
        delay = to_float(ctx.const(("delay",), const_names, "delay"))
        if delay < 0:
            raise ctx.error(("delay",), f"delay {delay:g} is negative; an input delay is >= 0")
    limits = None
    if "input_limits" in data:
        lo = to_float(ctx.const(("input_limits", 0), const_names, "input limit"))
        hi = to_float(ctx.const(("input_limits", 1), const_names, "input limit"))
        if not lo < hi:
            raise ctx.error(("input_limits",), f"input_limits [{lo:g}, {hi:g}] must be "
                                               "[low, high] with low < high")
        if not lo <= 0 <= hi:
            raise ctx.error(("input_limits",), "the operating input (deviation 0) is outside "
                                               f"input_limits [{lo:g}, {hi:g}]; the limits "
                                               "bound the deviation u = U - U_op")
        limits = (lo, hi)
    measured = tuple(data.get("measured", states))
    for i, m in enumerate(measured):
        if m not in states:
            raise ctx.error(("measured", i), f"'{m}' is not a state; measured lists states")
        if measured.index(m) != i:
            raise ctx.error(("measured", i), f"'{m}' is listed twice")
    region = {}
    for k in data.get("region", {}) or {}:
        if k not in states:
            raise ctx.error(("region", k), f"'{k}' is not a state", at_key=True)
        lo = to_float(ctx.const(("region", k, 0), const_names, "region bound"))
        hi = to_float(ctx.const(("region", k, 1), const_names, "region bound"))
        op = ss.operating_point[k]
        if not lo <= op <= hi:
            raise ctx.error(("region", k), f"region [{lo:g}, {hi:g}] of {k} does not contain "
                                           f"its operating value {op:g}")
        region[k] = (lo, hi)
    setpoint_range = None
    if "setpoint_range" in data:
        if ss is None:
            raise ctx.error(("setpoint_range",), "setpoint_range needs a state-space model "
                            "(dynamics): its equilibria are checked over the range")
        lo = to_float(ctx.const(("setpoint_range", 0), const_names, "setpoint bound"))
        hi = to_float(ctx.const(("setpoint_range", 1), const_names, "setpoint bound"))
        y_op = float(ss.output_op)
        if not lo < hi:
            raise ctx.error(("setpoint_range",), f"setpoint_range [{lo:g}, {hi:g}]: the low "
                            "bound must be below the high one")
        if not lo <= y_op <= hi:
            raise ctx.error(("setpoint_range",), f"setpoint_range [{lo:g}, {hi:g}] does not "
                            f"contain the output's operating value {y_op:g}")
        setpoint_range = (lo, hi)
    design = None
    if "design_model" in data:
        design = parse_transfer_function(ctx, ("design_model", "transfer_function"), params)
    check_references(ctx, data, states, params, uncertain)
    sensor_noise = _sensor_noise(ctx, data, states, measured)
    units = _units(ctx, data, states, ss)
    check_baselines(ctx, data)
    scenarios = resolve_scenarios(ctx, data, const_names)
    controller = data.get("controller")
    obs = (controller or {}).get("observer")
    if isinstance(obs, Mapping) and "initial" in obs:
        path = ("controller", "observer", "initial")
        controller = {**controller, "observer": {**obs, "initial": {
            k: to_float(ctx.const(path + (k,), const_names, f"observer start of {k}"))
            for k in obs["initial"]}}}

    lines = {format_path(p): info.line for p, info in doc._info.items()}
    return ProcessModel(
        name=data["name"], title=data.get("title", data["name"]),
        time_unit=data.get("time_unit", "time unit"), source=doc.file, kind=kind,
        parameters=freeze(params), symbols=freeze(psyms), uncertain=freeze(uncertain),
        state_space=ss, transfer=transfer, delay=delay, input_limits=limits,
        measured=measured, region=freeze(region), controller=freeze(controller),
        scenarios=freeze(scenarios), identify=data.get("identify"),
        design_model=design, sensor_noise=freeze(sensor_noise),
        setpoint_range=setpoint_range, units=freeze(units),
        lines=freeze(lines), digest=digest, baselines=freeze(data.get("baselines") or {}))


def load_model_text(data: bytes | str, file: str = "<string>") -> ProcessModel:
    """Load a model from its text (``file`` is used in messages only).

    Examples
    --------
    >>> m = load_model_text('''
    ... smcgen: 1
    ... name: tank
    ... parameters: {k: 0.5}
    ... states: {h: 2.0}
    ... input: {q: 1.0}
    ... output: h
    ... dynamics: {h: -k*h + q}
    ... ''')
    >>> k, h = m.symbols["k"], m.state_space.x[0]
    >>> m.state_space.f == (1 - k*(h + 2),), m.state_space.g
    (True, (1,))
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    return _load(read_yaml(raw, file), hashlib.sha256(raw).hexdigest())


def _units(ctx, data: dict, states: list, ss) -> dict:
    """``units``: state or input name -> unit text; ``y``/``u`` name every output/input of a
    transfer-function model."""
    names = (states + [ss.input]) if ss is not None else ["y", "u"]
    out = {}
    for k, v in (data.get("units") or {}).items():
        if k not in names:
            raise ctx.error(("units", k), f"'{k}' is not "
                            + ("a state or the input" if ss is not None else
                               "y or u (a transfer-function model names its outputs y and "
                               "its inputs u)") + f"; units name one of {', '.join(names)}",
                            at_key=True)
        out[k] = v.strip()
    return out


def _sensor_noise(ctx, data: dict, states: list, measured) -> dict:
    """``sensor_noise``: measured name -> standard deviation (its units); a number applies
    to every measured value, a mapping names measured states (checked like a scenario's
    ``measurement.noise_std``)."""
    raw = data.get("sensor_noise")
    if raw is None:
        return {}
    if isinstance(raw, Mapping):
        check_noise(ctx, data, states, raw, ("sensor_noise",))
        return {str(k): float(v) for k, v in raw.items()}
    return {str(m): float(raw) for m in measured}


def load_model(path) -> ProcessModel:
    """Load and validate a model file (docs/model-format.md) into a :class:`ProcessModel`.

    Raises
    ------
    ModelError
        With ``file:line:col: key.path: what is wrong; what to change``.
    """
    p = FsPath(path)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(2 * (1 << 20) + 1)
    except OSError as exc:
        raise ModelError(f"cannot read model file: {exc.strerror}", None, str(p)) from None
    return _load(read_yaml(raw, str(path)), hashlib.sha256(raw).hexdigest())
