"""Controller settings: the model's controller section merged with overrides, defaults filled.

A scenario's ``controller:`` overrides (model-format §4) are merged key by key
into the model's section; a ``null`` removes a setting (``predictor: null``
runs without predictor). Defaults are documented here and in
docs/decisions.md; ``smcgen analyze`` prints the values used.
"""
from __future__ import annotations

import copy
from collections.abc import Mapping

from smcgen.ir import thaw

__all__ = ["merge_settings", "ADAPTIVE_DEFAULTS", "NFC_DEFAULTS"]

#: Defaults of ``adaptive_smc`` (thesis ch. 3 values).
ADAPTIVE_DEFAULTS = {
    "beta": 0.05,                       # boundary layer (3.19), Fig. 3.2
    "gain": {"k0": 1.0, "gamma": 1.0},  # k̂(0), γ̃ (3.15)
}

#: Defaults of ``smc_nfc`` (thesis §5.4 values).
NFC_DEFAULTS = {
    "gamma": 50.0,                      # reaching margin of (5.18)
    "bounds": "auto",                   # B(x), A(x) from the uncertainty (5.15)-(5.16)
    "nfc": {"terms": 7, "alpha": [1.0, 0.01], "K3": 0.5, "eta": 0.5, "momentum": 0.0,
            "psi": 3.0, "width": 0.25, "mode": "blend"},        # §5.4, Table 5.1, (5.49)
    "estimator": {"q": 2, "hidden": 5, "eta": 0.3, "momentum": 0.01, "init": 0.01,
                  "seed": 1},                                    # MNN 4-5-1, §5.4
}


#: Settings whose forms exclude each other (``sliding: {c}`` or ``{Q}``): an override
#: replaces them whole instead of merging.
REPLACED_WHOLE = ("sliding",)


def merge_settings(base: Mapping | None, overrides: Mapping | None,
                   keep_null: bool = False) -> dict:
    """Deep-merge ``overrides`` into ``base``; a None value deletes the key.

    With ``keep_null`` a None value stays in place instead: the model loader validates
    that merge, so a null is accepted only where the controller schema allows one.

    Examples
    --------
    >>> merge_settings({"a": 1, "p": {"delay": 0.5}, "g": {"k0": 1}},
    ...                {"p": None, "g": {"gamma": 2}})
    {'a': 1, 'g': {'k0': 1, 'gamma': 2}}
    >>> merge_settings({"a": 1, "p": {"delay": 0.5}}, {"p": None}, keep_null=True)
    {'a': 1, 'p': None}
    """
    out = copy.deepcopy(thaw(base) if base is not None else {})
    for k, v in (thaw(overrides) if overrides else {}).items():
        if v is None and not keep_null:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict) and k not in REPLACED_WHOLE:
            out[k] = merge_settings(out[k], v, keep_null)
        else:
            out[k] = copy.deepcopy(v)
    return out
