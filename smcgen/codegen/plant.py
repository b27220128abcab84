"""Code generation of the compiled scenario runner (plant + controller loop in C).

In: the :class:`~smcgen.scenario.plant.PlantModel` of a model and its
:class:`~smcgen.ir.ControllerLaw`. Out: ``NAME_sim.c`` and ``NAME_plant_casadi.inc``
(CasADi: the plant right-hand side with the parameters as inputs, and the output),
built together with ``NAME.c`` into ``libNAME_sim.so`` by the runtime. One library
serves every scenario and Monte-Carlo sample of the model: parameters, shift,
disturbances and measurement perturbations are run-time arguments.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from smcgen.codegen.casadi_bridge import to_casadi
from smcgen.codegen.ctext import c_float as _f
from smcgen.codegen.ctext import casadi_static
from smcgen.codegen.ctext import template as _template
from smcgen.ir import ControllerLaw
from smcgen.schemes import get_scheme
from smcgen.version import __version__

__all__ = ["generate_runner", "generate_matrix_runner", "MAX_DISTURBANCES"]

#: Most step disturbances a scenario may have in the compiled runner.
MAX_DISTURBANCES = 16


def _measurement(law: ControllerLaw, n: int, name: str) -> dict:
    """How the runner forms y and sends a setpoint: measured states (nonlinear schemes)
    or the process output H(X_op) + h(x) with setpoint steps (linear schemes, "y")."""
    if list(law.measured) == ["y"]:
        yop = _f(law.constants["YOP"])
        return {"MEASURE_DECL": f"#define YOP {yop}",
                "MEASURE": "        y[0] = YOP + output(x, p) + ypert[k];",
                "SETPOINT": f"{name}_set_setpoint(&s, YOP + sp_value);"}
    xop = ", ".join(_f(v) for v in law.arrays["XOP"])
    idx = ", ".join(str(int(v)) for v in law.arrays["MEAS_IDX"])
    tracks = get_scheme(law.scheme).tracks_setpoint
    yop = _f(law.constants.get("YOP", 0.0))
    return {"MEASURE_DECL": f"static const double XOP[NX] = {{{xop}}};\n"
                            f"static const int MEAS_IDX[NY] = {{{idx}}};"
                            + (f"\n#define YOUT_OP {yop}  /* the output at the operating point */"
                               if tracks else ""),
            "MEASURE": "        for (i = 0; i < NY; ++i)\n"
                       "            y[i] = XOP[MEAS_IDX[i]] + x[MEAS_IDX[i]] + ypert[k * NY + i];",
            "SETPOINT": (f"{name}_set_setpoint(&s, YOUT_OP + sp_value);" if tracks else
                         "/* a regulator: no setpoint (run_scenario refuses one) */")}


def generate_runner(law: ControllerLaw, pm, controller: str | None = None) -> dict:
    """{file name: bytes} of the runner sources for ``law`` and plant ``pm``.

    ``controller``: the C name of another controller with the generated controllers'
    calling convention (a baseline of :mod:`smcgen.codegen.baselines`) that the runner
    drives instead of ``law``'s (measurement and setpoint as for ``law``); the runner is
    then ``CONTROLLER_simulate`` in ``CONTROLLER_sim.c``.
    """
    name = law.name if controller is None else controller
    n = len(pm.x)
    X = ca.SX.sym("x", n)
    U = ca.SX.sym("u")
    Dv = ca.SX.sym("d", n)
    P = ca.SX.sym("p", max(len(pm.params), 1))
    SH = ca.SX.sym("shift", n)
    table = {s: X[i] for i, s in enumerate(pm.x)}
    table.update({s: P[i] for i, s in enumerate(pm.params)})
    cache: dict = {}
    drift = [to_casadi(e, table, cache) for e in pm.drift]
    gain = [to_casadi(e, table, cache) for e in pm.gain]
    rhs = ca.vertcat(*[drift[i] - SH[i] + gain[i] * U + Dv[i] for i in range(n)])
    f_rhs = ca.Function(f"{name}_plant_rhs", [X, U, Dv, P, SH], ca.cse([rhs]))
    f_out = ca.Function(f"{name}_plant_out", [X, P], [to_casadi(pm.output, table, {})])
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}_plant_casadi.c", {"with_header": False,
                                                          "verbose": False})
        cg.add(f_rhs)
        cg.add(f_out)
        cg.generate(str(Path(tmp)) + "/")
        plant_c = casadi_static((Path(tmp) / f"{name}_plant_casadi.c").read_bytes())
    sizes = {}
    for key, fn in (("RHS", f_rhs), ("OUT", f_out)):
        sizes.update({f"{key}_SZ_ARG": max(1, fn.sz_arg()), f"{key}_SZ_RES": max(1, fn.sz_res()),
                      f"{key}_SZ_IW": max(1, fn.sz_iw()), f"{key}_SZ_W": max(1, fn.sz_w())})
    subst = {"NAME": name, "VERSION": __version__, "NX": n,
             "NY": law.int_constants["NY"], "NP": max(len(pm.params), 1),
             "UOP": _f(law.constants["UOP"]),
             **_measurement(law, n, name),
             "MAX_DIST": MAX_DISTURBANCES, "MAX_CUTS": MAX_DISTURBANCES + 4,
             # the adaptive gain k^ of the ch. 3/4 law (smc_nfc has none), as closed_loop.py
             "GAIN": "s.k_hat[0]" if controller is not None or any(
                 f.name == "k_hat" for f in law.state_fields) else "0.0",
             "OBS_STATE": "s.xo[i]" if controller is None and any(
                 f.name == "xo" for f in law.state_fields) else "0.0",
             **sizes}
    source = _template("sim_runner.c.tmpl").substitute(subst)
    return {f"{name}_sim.c": source.encode(), f"{name}_plant_casadi.inc": plant_c}


def generate_matrix_runner(law: ControllerLaw, controller: str | None = None) -> dict:
    """{file name: bytes} of the runner of an n×n transfer-matrix model (FOPDT elements,
    exact piecewise integration; the elements are run-time arguments), driving ``law``'s
    controller or the one named ``controller`` (see :func:`generate_runner`)."""
    name = law.name if controller is None else controller
    subst = {"NAME": name, "VERSION": __version__, "N": int(law.int_constants["NY"])}
    return {f"{name}_sim.c": _template("matrix_runner.c.tmpl").substitute(subst).encode()}
