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
from smcgen.symbolic import to_float

__all__ = ["Context", "parse_transfer_function", "transfer_function_from_spec",
           "check_references", "resolve_scenarios"]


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
        num, den = (fl["K"],), (fl["tau"] ** 2, 2 * fl["zeta"] * fl["tau"], 1.0)
    else:
        form = TFForm.FOPDT
        num, den = (fl["K"],), (fl["tau"], 1.0)
    if "K" in fl and fl["K"] == 0:
        raise ctx.error(path + ("K",), "gain K = 0: the output does not depend on the input")
    return TransferFunction(form, tuple(num), tuple(den), theta, freeze(fl))


def transfer_function_from_spec(spec, source: str = "<scenario>") -> TransferFunction:
    """A TransferFunction from a plain mapping (e.g. a scenario's plant override)."""
    from smcgen.ir import thaw
    doc = Document({"tf": thaw(spec)}, source, {})
    return parse_transfer_function(Context(doc), ("tf",), {})


def check_references(ctx: Context, data: dict, states: list, params: dict, uncertain: dict):
    ctrl = data.get("controller") or {}
    obs = ctrl.get("observer") or {}
    if obs.get("measured") and obs["measured"] not in states:
        raise ctx.error(("controller", "observer", "measured"),
                        f"'{obs['measured']}' is not a state")
    for k in (obs.get("initial") or {}):
        if k not in states:
            raise ctx.error(("controller", "observer", "initial", k), f"'{k}' is not a state",
                            at_key=True)
    for name, sc in (data.get("scenarios") or {}).items():
        base = ("scenarios", name)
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
        for i, d in enumerate(sc.get("disturbances", []) or []):
            if "state" in d and d["state"] not in states:
                raise ctx.error(base + ("disturbances", i, "state"),
                                f"'{d['state']}' is not a state")


def resolve_scenarios(ctx: Context, data: dict, const_names: dict) -> dict:
    """Scenario sections with constant expressions (initial values, plant values) as floats."""
    out = {}
    for name, sc in (data.get("scenarios") or {}).items():
        sc = dict(sc)
        base = ("scenarios", name)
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
                if isinstance(v, Mapping) or k in ("transfer_function", "transfer_matrix_scale"):
                    plant[k] = v
                else:
                    plant[k] = to_float(ctx.const(base + ("plant", k), const_names, k))
            sc["plant"] = plant
        out[name] = sc
    return out
