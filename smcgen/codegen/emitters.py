"""One emitter per C template: the scheme-specific substitutions of its step template.

Each emitter takes the :class:`~smcgen.ir.ControllerLaw`, the substitutions every
template shares (``base``: names, sizes, constants, operating-point tables, the
header's documentation; built by :func:`smcgen.codegen.emit.generate`) and the CasADi
functions of the law, and returns the substitutions its template adds or overrides.
The registry (:mod:`smcgen.schemes`) names each scheme's emitter and template.
"""
from __future__ import annotations

from collections.abc import Mapping

from smcgen.codegen.cstrings import comment
from smcgen.codegen.ctext import c_float, c_list, constant_defines, doc_lines, template
from smcgen.ir import ControllerLaw

__all__ = ["emit_nonlinear", "emit_nfc", "emit_linear", "emit_decentralized"]


def _casadi_sizes(name: str, functions) -> dict:
    """``KEY_SZ_ARG/RES/IW/W`` of each CasADi function (at least 1: C has no empty
    arrays); ``OBS_*``, ``OUT_*`` default to 1 for a law without observer, integral."""
    sizes = {f"{f}_SZ_{k}": 1 for f in ("OBS", "OUT") for k in ("ARG", "RES", "IW", "W")}
    for fn in functions:
        key = fn.name()[len(name) + 1:].upper()
        sizes.update({f"{key}_SZ_ARG": max(1, fn.sz_arg()), f"{key}_SZ_RES": max(1, fn.sz_res()),
                      f"{key}_SZ_IW": max(1, fn.sz_iw()), f"{key}_SZ_W": max(1, fn.sz_w())})
    return sizes


def _nonlinear_parts(base: Mapping, functions) -> dict:
    """CasADi sizes and the shared predictor/observer parts (${COMMON}: static functions
    the step templates call)."""
    out = _casadi_sizes(base["NAME"], functions)
    out["COMMON"] = template("nonlinear_common.c.tmpl").substitute({**base, **out})
    return out


def _setpoint_api(law: ControllerLaw, name: str) -> str:
    """The header's NAME_set_setpoint declaration of a nonlinear scheme, with the accepted
    range and NAME_ERR_RANGE."""
    rlo, rhi = law.constants["RLO"], law.constants["RHI"]
    yop = law.constants["YOP"]
    accepted = ("any finite value" if rhi >= 1e300 else
                f"[{c_float(yop + rlo)}, {c_float(yop + rhi)}]")
    return (f"\n/* setpoint of the output, absolute units (default: its operating "
            f"value {c_float(yop)});\n * accepted: {comment(accepted)}; returns "
            f"{name}_ERR_RANGE (the setpoint is kept) otherwise */"
            f"\n#define {name}_ERR_RANGE (-3)"
            f"\n{name}_API int {name}_set_setpoint({name}_state *s, double r);")


def emit_nonlinear(law: ControllerLaw, base: Mapping, functions) -> dict:
    """``adaptive_smc``, ``seom_smc``, ``nmp_smc``: their step templates (ch. 3 law, ch. 4
    on h_s, the auxiliary output), with the setpoint entry point."""
    return {**_nonlinear_parts(base, functions),
            "EXTRA_API": _setpoint_api(law, base["NAME"])}


#: Constant arrays of the smc_nfc networks (initial parameters), emitted as static tables.
_NFC_ARRAYS = ("W0", "AC0", "BW0", "W20", "TH20", "W30", "TH30")


def emit_nfc(law: ControllerLaw, base: Mapping, functions) -> dict:
    """``smc_nfc``: nfc_smc.c.tmpl, with the networks' initial parameters as tables."""
    arrays = "\n".join(f"static const double {k}[{len(law.arrays[k])}] = "
                       f"{{{c_list(law.arrays[k])}}};" for k in _NFC_ARRAYS if k in law.arrays)
    return {**_nonlinear_parts(base, functions), "ARRAYS": arrays,
            "EXTRA_API": _setpoint_api(law, base["NAME"])}


# The law of the linear schemes, in C (the template holds predictor, guards and buffer):
# (equations cited in the first line, the law, what a valid step commits).
_LINEAR_LAW = {
    "sopdt_smc": ("2.2-2.19", """\
        /* output correction (2.4), sliding function (2.16), bound (2.19), law (2.15) */
        double xh1 = s->xs[0] + yd - s->xt[0], xh2 = s->xs[1];
        double dmax = D1 * A1 * fabs(xh1) + D2 * A2 * fabs(xh2) + D3 * B1 * UBAR;
        delta = C1 * (xh1 - s->r[0]) + C2 * xh2;
        sat = delta / BETA;
        if (sat > 1.0) sat = 1.0; else if (sat < -1.0) sat = -1.0;
        cmd = (A1 * xh1 + (A2 - C1 / C2) * xh2) / B1 - (ALPHA + C2 * dmax) * sat / (B1 * C2);""",
                  ""),
    "fopdt_smc": ("2.23-2.31", """\
        /* corrected prediction of the output, sliding function on the integral state,
         * bound (2.31), law (2.27) with the r/K feed-forward of the equivalent control */
        double xh2 = s->xs[0] + yd - s->xt[0];
        double wmax = D1 * AA * fabs(xh2) + D2 * BB * UBAR;
        delta = C1 * s->xint[0] + C2 * (xh2 - s->r[0]);
        sat = delta / BETA;
        if (sat > 1.0) sat = 1.0; else if (sat < -1.0) sat = -1.0;
        cmd = ((AA * C2 - C1) * xh2 + C1 * s->r[0] - (ALPHA + C2 * wmax) * sat) / (BB * C2);""",
                  """\
            s->xint[0] += TS * (s->xs[0] + yd - s->xt[0] - s->r[0]);"""),
}


def emit_linear(law: ControllerLaw, base: Mapping, functions) -> dict:
    """``sopdt_smc``, ``fopdt_smc``: linear_smc.c.tmpl with the scheme's law (2.15)/(2.27)."""
    name = base["NAME"]
    equations, law_c, commit = _LINEAR_LAW[law.scheme]
    windows = [f"#define YLO {c_float(law.arrays['YLO'][0])}",
               f"#define YHI {c_float(law.arrays['YHI'][0])}"]
    design = dict(law.settings.get("design_model") or {})
    return {
        "CONSTANTS": constant_defines(law.constants, law.int_constants, windows),
        "Y_DOC": doc_lines([f"y[0] = the process output (operating value "
                         f"{law.constants['YOP']!r})"]),
        "EXTRA_API": ("\n/* setpoint of the output, absolute units (default: operating value) */"
                      f"\n{name}_API int {name}_set_setpoint({name}_state *s, double r);"),
        "EQUATIONS": equations, "LAW": law_c, "LAW_COMMIT": commit,
        "DESIGN": comment(", ".join(f"{k} = {v}" for k, v in design.items())),
        "PHI": c_list(law.arrays["PHI"]), "GAM": c_list(law.arrays["GAM"]),
    }


def emit_decentralized(law: ControllerLaw, base: Mapping, functions) -> dict:
    """``decentralized_smc``: decentralized_smc.c.tmpl, one FOPDT loop per output."""
    name = base["NAME"]
    a = law.arrays
    return {
        "Y_DOC": doc_lines([f"y[{i}] = output {i + 1} (deviation units)"
                         for i in range(int(law.int_constants["NY"]))]),
        "EXTRA_API": ("\n/* setpoint of output i (0-based), deviation units; returns "
                      f"{name}_ERR_INDEX for i outside 0..{name}_NY-1 */"
                      f"\n#define {name}_ERR_INDEX (-2)"
                      f"\n{name}_API int {name}_set_setpoint({name}_state *s, int i, double r);"),
        "U_DOC": doc_lines(f"u[{j}] = input {j + 1} of the process, limited to "
                           f"[{c_float(law.constants['ULO'])}, {c_float(law.constants['UHI'])}]"
                           for j in range(int(law.int_constants["NU"])))
        .replace(" *   u[0]", " * u[] -- the manipulated inputs in absolute units (the pairing "
                 "decides which loop drives which):\n *   u[0]", 1),
        "AA": c_list(a["AA"]), "BB": c_list(a["BB"]), "PHI": c_list(a["PHI"]),
        "GAM": c_list(a["GAM"]), "MDEC": c_list(a["MDEC"]),
        "DELAY": c_list(a["DELAY"], integer=True), "PAIR": c_list(a["PAIR"], integer=True),
        "PAIRING": comment(str([int(v) for v in law.settings.get("pairing") or []])),
    }
