"""Units of the controller's own quantities (δ, k̂, the law's settings) for plots and reports.

In: a law's resolved settings (``scheme``, ``sliding.c``), the model's ``time_unit`` and the
declared unit of the output and the input (``units:``, docs/model-format.md §1). Out: unit
texts, or None where a unit cannot be stated. smcgen converts no units: these are labels.

The sliding variable of the monic schemes (3.18), (5.17) is
δ = c_0 σ + c_1 e + … + c_{ρ−1} e^{(ρ−2)} + e^{(ρ−1)} (c_ρ = 1), so δ is in output units ×
(1/time unit)^{ρ−1}, c_i in (1/time unit)^{ρ−i}, c_0 in (1/time unit)^ρ; the SEOM and the
auxiliary output of ``nmp_smc`` are outputs of relative degree 1 (δ in output units). The
reaching law δ̇ = −k̂ δ − sat(δ/β)(f̂_max + κ|δ|)/b̂_min (3.22) then fixes k̂, κ, the leakage
(1/time unit), β, the dead zone (δ units), f̂_max (δ units/time unit) and b̂_min
(dimensionless). The linear schemes of ch. 2 weight the output and its integral or
derivative by c_1, c_2 with neither normalised to 1: δ is in c_2's unit × the output's.

Examples
--------
>>> settings = {"scheme": "adaptive_smc", "sliding": {"c": [0.002, 0.08, 1.0]}}
>>> delta_unit(settings, "cm", "s")
'cm/s²'
>>> delta_unit({"scheme": "adaptive_smc", "sliding": {"c": [1.0]}}, "g/L", "h")
'g/L'
>>> gain_unit(settings, "min")
'1/min'
>>> per_time("g/L", "h")
'(g/L)/h'
>>> per_time("cm/s²", "s")
'cm/s³'
>>> product("g/L", "h")
'(g/L) × h'
"""
from __future__ import annotations

import re

__all__ = ["OUTPUT_FALLBACK", "INPUT_FALLBACK", "per_time", "product", "inverse_time",
           "sliding_order", "delta_unit", "gain_unit", "setting_units"]

#: What an axis says when the model declares no unit for its output or input.
OUTPUT_FALLBACK = "output unit"
INPUT_FALLBACK = "input unit"

_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_PLAIN = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹", "0123456789")
#: Schemes whose sliding variable is monic in the output's derivatives (c_ρ = 1).
_MONIC = ("adaptive_smc", "seom_smc", "nmp_smc", "smc_nfc")
#: Schemes that adapt the gain k̂ of (3.22) (smc_nfc reports none).
_ADAPTIVE = ("adaptive_smc", "seom_smc", "nmp_smc")


def _group(unit: str) -> str:
    """``unit`` as one factor: parenthesised when it is a quotient, product or phrase."""
    return f"({unit})" if any(ch in unit for ch in " /·×*^") else unit


def _power(unit: str, k: int) -> str:
    return _group(unit) + (str(k).translate(_SUPERSCRIPT) if k > 1 else "")


def per_time(unit: str, time_unit: str, power: int = 1) -> str:
    """``unit`` divided by ``time_unit`` to ``power`` (0: ``unit`` itself); a unit already
    per time unit gets the higher power (``cm/s²`` per ``s``: ``cm/s³``)."""
    if power <= 0:
        return unit
    m = re.fullmatch(rf"(.+)/{re.escape(_group(time_unit))}([⁰¹²³⁴⁵⁶⁷⁸⁹]*)", unit)
    num = m.group(1) if m else ""
    if m and ("/" not in num or (num[0] == "(" and num[-1] == ")" and num.count("(") == 1)):
        have = int(m.group(2).translate(_PLAIN)) if m.group(2) else 1
        return f"{m.group(1)}/{_power(time_unit, have + power)}"
    return f"{_group(unit)}/{_power(time_unit, power)}"


def product(unit: str, other: str) -> str:
    """``unit`` × ``other``, each a factor (``(g/L) × h``)."""
    return f"{_group(unit)} × {_group(other)}"


def inverse_time(time_unit: str, power: int = 1) -> str:
    """(1/``time_unit``)^``power``; power 0 is dimensionless (``1``)."""
    return "1" if power <= 0 else f"1/{_power(time_unit, power)}"


def _get(settings, key: str):
    node = settings
    for part in key.split("."):
        if not hasattr(node, "get"):
            return None
        node = node.get(part)
    return node


def sliding_order(settings) -> int | None:
    """ρ of a monic sliding variable: the length of ``sliding.c`` = (c_1, …, c_ρ = 1), or
    None (a linear scheme, or settings without the surface)."""
    if settings is None or settings.get("scheme") not in _MONIC:
        return None
    c = _get(settings, "sliding.c")
    try:
        c = [float(v) for v in c]
    except TypeError:
        return None
    return len(c) if c and c[-1] == 1.0 else None


def delta_unit(settings, output_unit: str | None, time_unit: str) -> str | None:
    """The unit of the sliding variable δ the controller reports, or None if unknown.

    ``output_unit`` None (undeclared) is written as :data:`OUTPUT_FALLBACK`.
    """
    out = output_unit or OUTPUT_FALLBACK
    rho = sliding_order(settings)
    if rho is not None:
        return per_time(out, time_unit, rho - 1)
    scheme = settings.get("scheme") if settings is not None else None
    if scheme in ("fopdt_smc", "decentralized_smc"):     # δ = c_1 ∫e + c_2 e (2.27)
        return f"c₂ × {_group(out)}"
    if scheme == "sopdt_smc":                             # δ = c_1 e + c_2 ẏ (2.16)
        return f"c₂ × {per_time(out, time_unit)}"
    return None


def gain_unit(settings, time_unit: str) -> str | None:
    """The unit of the adaptive gain k̂ (3.22), 1/time unit, or None for a scheme without
    one."""
    if settings is None or settings.get("scheme") not in _ADAPTIVE:
        return None
    return inverse_time(time_unit)


def setting_units(settings, *, time_unit: str, output_unit: str | None = None,
                  input_unit: str | None = None) -> dict:
    """``{dotted settings path: unit}`` for the settings whose unit can be stated.

    Paths not in the result have no unit smcgen can state (a count, a text, a weight of a
    linear scheme's surface, whose unit is the user's choice).
    """
    t = time_unit
    inp = input_unit or INPUT_FALLBACK
    out = output_unit or OUTPUT_FALLBACK
    units = {"sample_time": t, "input_limits": inp, "predictor.delay": t,
             "measurement_filter.time_constant": t, "delays": t}
    rho = sliding_order(settings)
    if rho is not None:
        d = per_time(out, t, rho - 1)
        units.update({
            "sliding.c": ", ".join(inverse_time(t, rho - i) for i in range(1, rho + 1)),
            "integral.c0": inverse_time(t, rho),
            "integral.gain": inverse_time(t),
            "observer.poles": inverse_time(t)})
    if rho is not None and settings.get("scheme") in _ADAPTIVE:
        units.update({
            "beta": d, "gain.dead_zone": d, "bounds.f_max": per_time(d, t),
            "bounds.b_min": "dimensionless",
            "gain.k0": inverse_time(t), "gain.k_max": inverse_time(t),
            "gain.leakage": inverse_time(t), "gain.kappa": inverse_time(t),
            # k̂' = γ̃ δ_Δ² (3.22): 1/time² per δ²
            "gain.gamma": f"1/({_power(t, 2)} × {_power(d, 2)})"})
    if settings is not None and settings.get("scheme") in ("fopdt_smc", "sopdt_smc"):
        # (2.1), (2.27): K in output per input; a = 1/τ, b = K/τ, a1 = 1/τ², a2 = 2ζ/τ,
        # b1 = K/τ²; Δ are relative errors
        k = f"{_group(out)}/{_group(inp)}"
        units.update({
            "delta": "dimensionless", "design_model.K": k, "design_model.tau": t,
            "design_model.theta": t, "design_model.zeta": "dimensionless",
            "design_model.a": inverse_time(t), "design_model.b": per_time(k, t),
            "design_model.a1": inverse_time(t, 2), "design_model.a2": inverse_time(t),
            "design_model.b1": per_time(k, t, 2)})
    return units
