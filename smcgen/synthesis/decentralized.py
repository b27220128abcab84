"""Synthesis of ``decentralized_smc`` (thesis §2.2): one FOPDT SMC per loop plus static decouplers.

In: an :class:`~smcgen.ir.Analysis` of an n×n transfer matrix of FOPDT elements. Out: a
:class:`~smcgen.ir.ControllerLaw` for the decentralized C template.

- Pairing by the RGA Λ = K ∘ (K⁻¹)ᵀ (``pairing: auto``) or given (1-based input per
  output); the inputs are reordered so that loop i is y_i – u_σ(i).
- Loop i is the ``fopdt_smc`` law (2.27) on G_ii (with ``w_max`` a constant bound when
  given, else (2.31)); its predictor is fed the actual input u_i after the decoupler
  (docs/method.md, decentralized_smc: feeding it v_i overshoots).
- Decouplers D_ij = −K_ij/K_ii (2.39). ``inverted`` (default): u_i = v_i + Σ_{j≠i} D_ij u_j,
  i.e. u = (I − D_off)⁻¹ v, which makes K (I − D_off)⁻¹ = diag(K_ii) so the loops see the
  gains they were designed on; ``forward``: u = D v; ``none``: u = v.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.linalg import expm

from smcgen.errors import SynthesisError
from smcgen.ir import Analysis, ControllerLaw, StateField, freeze
from smcgen.schemes import SchemeName, get_scheme
from smcgen.settings import DecentralizedSettings, controller_section
from smcgen.synthesis.guards import check_buffer, output_window

__all__ = ["synthesize_decentralized"]


def synthesize_decentralized(an: Analysis, overrides: Mapping | None = None) -> ControllerLaw:
    """Build the ``decentralized_smc`` ControllerLaw; see the module docstring."""
    model = an.model
    if model.kind not in get_scheme(SchemeName.DECENTRALIZED).process_kinds:
        raise SynthesisError(f"{SchemeName.DECENTRALIZED} needs a transfer_matrix process")
    settings = DecentralizedSettings.from_mapping(controller_section(model.controller, overrides))
    ma = an.matrix
    n = len(ma.gains)
    if settings.pairing == "auto":
        pairing = list(ma.pairing)
    else:
        pairing = [int(v) - 1 for v in settings.pairing]
        if sorted(pairing) != list(range(n)):
            raise SynthesisError(f"pairing {list(settings.pairing)} is not a permutation of "
                                 f"the {n} inputs (1-based)")
    for i in range(n):
        if ma.elements[i][pairing[i]].form != "fopdt":
            raise SynthesisError("decentralized_smc implements FOPDT diagonal elements (the "
                                 "thesis case); identify FOPDT models first")
    ts = float(settings.sample_time)          # > 0: checked by DecentralizedSettings
    K = np.array(ma.gains)[:, pairing]
    dec = settings.decoupler
    Doff = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i != j:
                Doff[i, j] = -K[i, j] / K[i, i]
    if dec == "inverted":
        M = np.linalg.inv(np.eye(n) - Doff)
    elif dec == "forward":
        M = np.eye(n) + Doff
    else:
        M = np.eye(n)
    sliding = settings.sliding or {}
    if "c" not in sliding or len(sliding["c"]) != 2:
        raise SynthesisError("decentralized_smc needs sliding: {c: [c1, c2]} (per loop)")
    c1, c2 = (float(v) for v in sliding["c"])
    if not c2 > 0 or c1 < 0:
        raise SynthesisError("sliding coefficients need c2 > 0 and c1 >= 0")
    lims = model.input_limits or (-1e12, 1e12)
    ubar = max(abs(lims[0]), abs(lims[1]))
    w_max = settings.w_max
    deltas = settings.delta
    deltas = [float(deltas)] * 2 if not isinstance(deltas, (list, tuple)) else \
        [float(v) for v in deltas]
    a, b, phi, gam, delays = [], [], [], [], []
    for i in range(n):
        p = ma.elements[i][pairing[i]].parameters
        ai, bi = 1 / p["tau"], p["K"] / p["tau"]
        E = expm(np.array([[-ai, bi], [0.0, 0.0]]) * ts)
        a.append(ai)
        b.append(bi)
        phi.append(E[0, 0])
        gam.append(E[0, 1])
        # each loop predicts with its element's delay: a null ``predictor`` was always
        # dropped by the settings merge, so it never turned the predictors off
        delays.append(int(round(p["theta"] / ts)))
    dmax = check_buffer(max(max(delays), 1), ts, f"the longest loop delay {max(delays) * ts:g}",
                        n)
    # the window of output i: 10x the largest steady deviation the inputs can reach (guards)
    Kmat = [[abs(float(ma.elements[i][j].parameters["K"])) for j in range(n)]
            for i in range(n)]
    win = [output_window(sum(Kmat[i]) * ubar) for i in range(n)]
    fields = (
        StateField("xs", n, "x2*: delay-free model output of each loop (2.24)"),
        StateField("xt", n, "x2~: model output with the loop's delay"),
        StateField("ubuf", n * dmax, "ring buffers of past inputs u_i, loop-major"),
        StateField("xint", n, "integral of each loop's corrected prediction minus r"),
        StateField("r", n, "setpoints of the outputs (set with NAME_set_setpoint)"),
        StateField("u_last", n, "last inputs"),
        StateField("t", 1, f"time since NAME_init, {model.time_unit}"),
        StateField("delta", n, "sliding variable of each loop"),
    )
    constants = {"TS": ts, "ALPHA": float(settings.alpha), "BETA": float(settings.beta),
                 "C1": c1, "C2": c2, "UBAR": ubar, "ULO": float(lims[0]), "UHI": float(lims[1]),
                 "D1": deltas[0], "D2": deltas[1], "WMAX": float(w_max if w_max is not None
                                                                 else -1.0)}
    resolved = {"scheme": SchemeName.DECENTRALIZED.value, "sample_time": ts,
                "pairing": [p + 1 for p in pairing],
                "decoupler": dec, "decoupling_matrix": M.tolist(), "sliding": {"c": [c1, c2]},
                "alpha": constants["ALPHA"], "beta": constants["BETA"], "w_max": w_max,
                "delays": [d * ts for d in delays], "input_limits": list(lims),
                "title": model.title, "time_unit": model.time_unit}
    return ControllerLaw(
        name=model.name, scheme=SchemeName.DECENTRALIZED.value, x=(), u=None, functions=freeze({}),
        constants=freeze(constants),
        int_constants=freeze({"NX": n, "NY": n, "NU": n, "NBUF": dmax, "NLOOP": n}),
        arrays=freeze({"AA": tuple(a), "BB": tuple(b), "PHI": tuple(phi), "GAM": tuple(gam),
                       "DELAY": tuple(delays), "MDEC": tuple(M.ravel()),
                       "PAIR": tuple(pairing), "XOP": (0.0,) * n,
                       "YLO": tuple(w[0] for w in win), "YHI": tuple(w[1] for w in win),
                       "MEAS_IDX": tuple(range(n)), "XO0": (0.0,)}),
        state_fields=fields, measured=tuple(f"y{i + 1}" for i in range(n)),
        states=tuple(f"y{i + 1}" for i in range(n)), input="u",
        operating_point=freeze({f"y{i + 1}": 0.0 for i in range(n)}),
        settings=freeze(resolved), model_hash="")
