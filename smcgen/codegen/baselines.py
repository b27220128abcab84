"""Code generation of the baseline controllers for the compiled scenario runner.

In: a baseline controller of :mod:`smcgen.synthesis.baselines` (a Python object with
``step(y) -> u``) and a C name. Out: ``{file name: bytes}`` of ``NAME.h`` and ``NAME.c``
(and ``NAME_casadi.inc`` for PIDSMC): a step function in C with its own state struct,
``NAME_init``, ``NAME_set_setpoint`` and ``NAME_step(&s, y, u)`` with the generated
controllers' calling convention, so that the runner templates of
:mod:`smcgen.codegen.plant` drive it in place of the model's controller. Every constant
is printed with ``repr`` (an exact round trip) and the C repeats the Python step's
operations in the same order, so the two agree to rounding (tests/sim/
test_compiled_baselines.py). The label is comment text (:func:`~smcgen.codegen.cstrings.
comment`), the name an identifier (:func:`~smcgen.codegen.cstrings.identifier`).

:func:`baseline_sources` returns None for a baseline it has no C for; it raises
:class:`~smcgen.errors.CodegenError` for one whose delay line would not fit the state
struct (more than :data:`MAX_DELAY_SAMPLES` samples): the caller then keeps the Python loop.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import casadi as ca

from smcgen.codegen.casadi_bridge import casadi_function, to_casadi
from smcgen.codegen.cstrings import comment, identifier
from smcgen.codegen.ctext import c_float, casadi_static, template
from smcgen.errors import CodegenError
from smcgen.schemes import Status
from smcgen.version import __version__

__all__ = ["baseline_sources", "MAX_DELAY_SAMPLES"]

#: Longest delay line (samples, all loops together) a baseline's C state may hold: the
#: state lives on the runner's stack (256 KiB of doubles at most).
MAX_DELAY_SAMPLES = 32768

_SAT = str(int(Status.SATURATED))


def _num(v) -> str:
    """A C double expression of ``v`` (infinite limits as HUGE_VAL)."""
    v = float(v)
    if math.isnan(v):
        raise CodegenError("a baseline constant is NaN")
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "(-HUGE_VAL)"
    return c_float(v)


def _nums(values) -> str:
    return ", ".join(_num(v) for v in values)


def _setpoint(n: int, yop_array: bool) -> dict:
    """Arguments and body of NAME_set_setpoint: (s, r) for one loop, (s, i, r) for n."""
    yop = "YOP[0]" if yop_array else "YOP"
    if n == 1:
        return {"SP_ARGS": "double r", "SP_BODY": f"s->r[0] = r - {yop};"}
    return {"SP_ARGS": "int i, double r",
            "SP_BODY": "if (i < 0 || i >= N) return -1;\n    s->r[i] = r - YOP[i];"}


def _header(name: str, label: str, what: str, source: str, n: int, fields, sp_args) -> bytes:
    lines = "\n".join(f"    {decl};" for decl in fields)
    return template("baseline.h.tmpl").substitute(
        NAME=name, LABEL=comment(label, "baseline label"), WHAT=what, SOURCE=source,
        VERSION=__version__, GUARD=f"{name.upper()}_H", FIELDS=lines, N=n,
        SP_ARGS=sp_args).encode()


def _camacho(ctrl, name, label, loops, y_op, u_op) -> dict:
    from smcgen.synthesis.baselines.camacho import CamachoSMC
    loops = list(loops)
    if not all(isinstance(c, CamachoSMC) for c in loops):
        return {}
    internal = {c.internal for c in loops}
    if len(internal) != 1:
        return {}
    n = len(loops)
    steps = [int(c.steps) for c in loops]
    nh = sum(steps)
    if nh > MAX_DELAY_SAMPLES:
        raise CodegenError(f"the Camacho internal-model delay line holds {nh} samples, more "
                           f"than the compiled runner's {MAX_DELAY_SAMPLES}")
    off = [sum(steps[:i]) for i in range(n)]
    ts = {float(c.ts) for c in loops}
    lo = {float(c.lo) for c in loops}
    hi = {float(c.hi) for c in loops}
    if len(ts) != 1 or len(lo) != 1 or len(hi) != 1:
        return {}
    pred = ("        X = s->ym[i] + (X - h[s->head[i]]);   /* Smith-predicted output */"
            if internal.pop() else "")
    sp = _setpoint(n, True)
    fields = [f"double r[{n}]", f"double integral[{n}]", f"double x_prev[{n}]",
              f"double ym[{n}]", f"double hist[{max(nh, 1)}]", f"int head[{n}]"]
    subst = {"NAME": name, "LABEL": comment(label, "baseline label"), "VERSION": __version__,
             "INTERNAL_DOC": (", or its Smith prediction y_m(t) + y - y_m(t - theta)" if pred
                              else ""),
             "N": n, "TS": _num(ts.pop()), "ULO": _num(lo.pop()), "UHI": _num(hi.pop()),
             "SATURATED": _SAT,
             "K": _nums(c.K for c in loops), "TH": _nums(c.theta * c.tau for c in loops),
             "LAM1": _nums(c.lam1 for c in loops), "LAM0": _nums(c.lam0 for c in loops),
             "KD": _nums(c.KD for c in loops), "DLT": _nums(c.dlt for c in loops),
             "PHI": _nums(c.phi for c in loops),
             "SGN": _nums(math.copysign(1.0, c.K) for c in loops),
             "YOP": _nums(y_op), "UOP": _nums(u_op),
             "STEPS": ", ".join(str(s) for s in steps), "OFF": ", ".join(str(o) for o in off),
             "NH": max(nh, 1), "PREDICT": pred, **sp}
    return {f"{name}.h": _header(name, label, "Camacho SMC", "camacho.py", n, fields,
                                 sp["SP_ARGS"]),
            f"{name}.c": template("baseline_camacho.c.tmpl").substitute(subst).encode()}


def _pi(ctrl, name, label) -> dict:
    n = len(ctrl.kc)
    yop = [float(v) for v in ctrl.y_op] * (n if len(ctrl.y_op) == 1 else 1)
    uop = [float(v) for v in ctrl.u_op] * (n if len(ctrl.u_op) == 1 else 1)
    if len(yop) != n or len(uop) != n or n != len(ctrl.ti):
        return {}
    sp = _setpoint(n, True)
    fields = [f"double r[{n}]", f"double integral[{n}]"]
    subst = {"NAME": name, "LABEL": comment(label, "baseline label"), "VERSION": __version__,
             "N": n, "TS": _num(ctrl.ts), "ULO": _num(ctrl.lo), "UHI": _num(ctrl.hi),
             "SATURATED": _SAT, "KC": _nums(ctrl.kc), "TI": _nums(ctrl.ti),
             "YOP": _nums(yop), "UOP": _nums(uop), **sp}
    return {f"{name}.h": _header(name, label, "PI", "pi.py", n, fields, sp["SP_ARGS"]),
            f"{name}.c": template("baseline_pi.c.tmpl").substitute(subst).encode()}


def _roh_oh(ctrl, name, label) -> dict:
    steps = int(ctrl.steps)
    nh = max(steps, 1)
    if nh > MAX_DELAY_SAMPLES:
        raise CodegenError(f"the Roh & Oh delay line holds {nh} samples, more than the "
                           f"compiled runner's {MAX_DELAY_SAMPLES}")
    d1, d2, d3 = (float(v) for v in ctrl.deltas)
    sp = _setpoint(1, False)
    fields = ["double xs[2]", "double xt[2]", f"double hist[{nh}]", "int head[1]",
              "double y_prev[1]", "double r[1]"]
    subst = {"NAME": name, "LABEL": comment(label, "baseline label"), "VERSION": __version__,
             "TS": _num(ctrl.ts), "ULO": _num(ctrl.lo), "UHI": _num(ctrl.hi),
             "UBAR": _num(ctrl.ubar), "SATURATED": _SAT,
             "A1": _num(ctrl.a1), "A2": _num(ctrl.a2), "B1": _num(ctrl.b1),
             "C1": _num(ctrl.c1), "C2": _num(ctrl.c2), "ALPHA": _num(ctrl.alpha),
             "D1": _num(d1), "D2": _num(d2), "D3": _num(d3),
             "YOP": _num(ctrl.y_op), "UOP": _num(ctrl.u_op), "STEPS": steps, "NH": nh,
             "PHI": _nums(ctrl.phi.ravel()), "GAM": _nums(ctrl.gam), **sp}
    return {f"{name}.h": _header(name, label, "Roh & Oh SMC", "roh_oh.py", 1, fields,
                                 sp["SP_ARGS"]),
            f"{name}.c": template("baseline_roh_oh.c.tmpl").substitute(subst).encode()}


def _sizes(key: str, fn) -> dict:
    return {f"{key}_SZ_ARG": max(1, fn.sz_arg()), f"{key}_SZ_RES": max(1, fn.sz_res()),
            f"{key}_SZ_IW": max(1, fn.sz_iw()), f"{key}_SZ_W": max(1, fn.sz_w())}


_OBS_FN = """
static void observe(double *xo, double u, double ym) {   /* RK4 over one sample */
    const casadi_real *arg[${OBS_SZ_ARG}];
    casadi_real *res[${OBS_SZ_RES}];
    casadi_int iw[${OBS_SZ_IW}];
    casadi_real w[${OBS_SZ_W}];
    double next[NX];
    int i;
    arg[0] = xo; arg[1] = &u; arg[2] = &ym;
    res[0] = next;
    ${NAME}_obs(arg, res, iw, w, 0);
    for (i = 0; i < NX; ++i) xo[i] = next[i];
}
"""
_LAW_AT_MEASURED = """    double x[NX];
    int i;
    for (i = 0; i < NX; ++i) x[i] = 0.0;
    for (i = 0; i < NY; ++i) x[MEAS_IDX[i]] = y[i] - XOP[MEAS_IDX[i]];
    law(x, f);"""
_OBS_STEP = "    observe(s->xo, uu, y[0] - XOP[MEAS_IDX[0]]);"


def _pidsmc(ctrl, name, label) -> dict:
    x, exprs = ctrl.c_law
    obs = ctrl.c_observer
    if obs is not None and len(obs.extra) != 1:
        return {}
    nx, ny = len(x), len(ctrl.meas)
    X = ca.SX.sym("x", nx)
    table = {s: X[i] for i, s in enumerate(x)}
    cache: dict = {}
    f_law = ca.Function(f"{name}_law", [X],
                        ca.cse([ca.vertcat(*[to_casadi(e, table, cache) for e in exprs])]))
    funcs = [f_law]
    if obs is not None:
        funcs.append(casadi_function(obs, f"{name}_obs"))
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_casadi.c", {"with_header": False, "verbose": False})
        for fn in funcs:
            cg.add(fn)
        cg.generate(str(Path(tmp)) + "/")
        inc = casadi_static((Path(tmp) / f"{name}_casadi.c").read_bytes())
    sizes = _sizes("F", f_law)
    obs_fn, obs_step = "", ""
    if obs is not None:
        from string import Template
        obs_fn = Template(_OBS_FN).substitute(NAME=name, **_sizes("OBS", funcs[1]))
        obs_step = _OBS_STEP
    sp = {"SP_ARGS": "double r", "SP_BODY": "s->r[0] = r - YOP;"}
    fields = ["double kp[1]", "double ki[1]", "double si[1]", "double s_prev[1]",
              f"double xo[{nx}]", "double r[1]"]
    subst = {"NAME": name, "LABEL": comment(label, "baseline label"), "VERSION": __version__,
             "NX": nx, "NY": ny, "TS": _num(ctrl.ts), "ULO": _num(ctrl.lo),
             "UHI": _num(ctrl.hi), "UOP": _num(ctrl.u_op), "SATURATED": _SAT,
             "KP0": _num(ctrl.kp0), "KI0": _num(ctrl.ki0), "KD": _num(ctrl.kd),
             "G1": _num(ctrl.g1), "G2": _num(ctrl.g2), "XOP": _nums(ctrl.xop),
             "C1": _num(ctrl.c1), "YOP": _num(ctrl.y_op),
             "MEAS_IDX": ", ".join(str(int(i)) for i in ctrl.meas),
             "XO0": _nums(ctrl.xo0 if obs is not None else [0.0] * nx),
             "LAW_AT": "    law(s->xo, f);                 /* at the observer's estimate */"
             if obs is not None else _LAW_AT_MEASURED,
             "OBS_FN": obs_fn, "OBS_STEP": obs_step, **sizes, **sp}
    return {f"{name}.h": _header(name, label, "PIDSMC", "pidsmc.py", 1, fields,
                                 sp["SP_ARGS"]),
            f"{name}.c": template("baseline_pidsmc.c.tmpl").substitute(subst).encode(),
            f"{name}_casadi.inc": inc}


def baseline_sources(ctrl, name: str, label: str = "") -> dict | None:
    """``{file: bytes}`` of the C of baseline ``ctrl`` named ``name`` (see module), or None
    when there is no C for it.

    Examples
    --------
    >>> from smcgen.synthesis.baselines.pi import PIController
    >>> files = baseline_sources(PIController(2.0, 5.0, 0.1, (-1.0, 1.0)), "demo_pi")
    >>> sorted(files)
    ['demo_pi.c', 'demo_pi.h']
    >>> b"static const double KC[N] = {2.0};" in files["demo_pi.c"]
    True
    >>> baseline_sources(object(), "demo") is None
    True
    """
    from smcgen.synthesis.baselines.camacho import CamachoSMC, DecentralizedCamacho
    from smcgen.synthesis.baselines.pi import PIController
    from smcgen.synthesis.baselines.pidsmc import PidSmc
    from smcgen.synthesis.baselines.roh_oh import RohOhSMC
    identifier(name, "baseline name", model=True)
    label = label or name
    if isinstance(ctrl, CamachoSMC):
        out = _camacho(ctrl, name, label, [ctrl], [ctrl.y_op], [ctrl.u_op])
    elif isinstance(ctrl, DecentralizedCamacho):
        out = _camacho(ctrl, name, label, ctrl.loops, [c.y_op for c in ctrl.loops],
                       [c.u_op for c in ctrl.loops])
    elif isinstance(ctrl, PIController):
        out = _pi(ctrl, name, label)
    elif isinstance(ctrl, RohOhSMC):
        out = _roh_oh(ctrl, name, label)
    elif isinstance(ctrl, PidSmc):
        out = _pidsmc(ctrl, name, label)
    else:
        return None
    return out or None
