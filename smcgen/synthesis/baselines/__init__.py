"""Baseline controllers run beside smcgen's on the same scenarios (docs/method.md,
Baselines).

Each is a Python controller with the generated controllers' interface
(``step(y) -> u`` in absolute units, ``status``, ``state``, ``set_setpoint``). Names for a
scenario's ``compare:`` list: ``camacho_2000``, ``camacho_2003`` (FOPDT SMC, with its
internal model), ``roh_oh_1999`` (delay-compensated SMC with a discontinuous law, on
the SOPDT design model), ``pi_blt`` (PI tuned by smcgen with Luyben's BLT method),
``pidsmc`` (Li, Wang & Gao 2001 PID sliding mode control of a nonlinear state-space model,
one run per adaptation rate of ``baselines: {pidsmc: {gamma: [...]}}``) and, for
transfer matrices, ``pi_sequential`` (PI with the settings of the model's ``baselines:``).
"""
from __future__ import annotations

from smcgen.errors import SynthesisError
from smcgen.schemes import BASELINES, MATRIX_BASELINES
from smcgen.synthesis.baselines.camacho import CamachoSMC, two_point_fopdt
from smcgen.synthesis.baselines.pi import PIController, blt_tuning
from smcgen.synthesis.baselines.roh_oh import RohOhSMC

__all__ = ["BASELINES", "MATRIX_BASELINES", "make_baseline", "make_baselines",
           "make_matrix_baseline", "fopdt_for_baselines"]


def make_baselines(name: str, model, ts: float, limits, y_op: float, u_op: float) -> dict:
    """{label: fresh controller} for a ``compare:`` entry (``pidsmc`` gives one per γ)."""
    if name != "pidsmc":
        return {name: make_baseline(name, model, ts, limits, y_op, u_op)}
    from smcgen.analysis import analyze_model
    from smcgen.synthesis import synthesize
    from smcgen.synthesis.baselines.pidsmc import DEFAULTS, PidSmc
    if model.state_space is None:
        raise SynthesisError("pidsmc needs a state-space model (it compensates the "
                             "nonlinearity through the normal form)")
    cfg = dict((model.baselines or {}).get("pidsmc") or {})
    an = analyze_model(model)
    law = synthesize(an)          # the model's own controller: its observer and limits
    gammas = cfg.get("gamma", DEFAULTS["gamma"])
    gammas = [gammas] if isinstance(gammas, (int, float)) else list(gammas)
    return {f"pidsmc (γ1 = γ2 = {g:g})": PidSmc(an, law, float(g), cfg) for g in gammas}


def fopdt_for_baselines(model) -> tuple[float, float, float]:
    """(K, τ, θ): the process's FOPDT model, else the two-point fit of its step response."""
    from smcgen.analysis.tf import analyze_tf
    from smcgen.model.identify import step_from_tf
    tf = model.design_model or (model.transfer[0][0] if model.transfer else None)
    if tf is None:
        raise SynthesisError("the baselines need a transfer function (or design_model)")
    if tf.form.value == "fopdt":
        p = tf.params
        return p["K"], p["tau"], p["theta"]
    if tf.form.value == "sopdt_zero":
        eq = analyze_tf(tf).equivalent
        from smcgen.ir import TFForm, TransferFunction, freeze
        tf = TransferFunction(TFForm.SOPDT, (eq["b1"],), (1.0, eq["a2"], eq["a1"]), eq["theta"],
                              freeze({}))
    t, y = step_from_tf(tf)
    return two_point_fopdt(t, y)


def make_baseline(name: str, model, ts: float, limits, y_op: float, u_op: float):
    """A fresh baseline controller for ``model``."""
    if name in ("camacho_2000", "camacho_2003"):
        K, tau, theta = fopdt_for_baselines(model)
        return CamachoSMC(K, tau, theta, ts, limits, y_op, u_op,
                          internal_model=name == "camacho_2003")
    if name == "roh_oh_1999":
        from smcgen.analysis import analyze_model
        from smcgen.synthesis.linear import design_parameters
        an = analyze_model(model)
        p = design_parameters(an, "roh_oh_1999")
        if "zeta" not in p:
            raise SynthesisError("roh_oh_1999 needs a SOPDT design model")
        ctrl = dict(model.controller or {})
        sliding = dict(ctrl.get("sliding") or {})
        if "Q" in sliding:
            from smcgen.analysis.tf import optimal_sliding_coefficients
            c = optimal_sliding_coefficients(sliding["Q"])
        else:
            c = tuple(float(v) for v in sliding.get("c", (1.0, 1.0)))
        delta = ctrl.get("delta", 0.25)
        deltas = [float(delta)] * 3 if not isinstance(delta, (list, tuple)) else \
            [float(v) for v in delta]
        return RohOhSMC(p["K"], p["tau"], p["zeta"], round(p["theta"] / ts) * ts, c,
                        float(ctrl.get("alpha", 0.1)), deltas, ts, limits, y_op, u_op)
    if name == "pi_blt":
        K, tau, theta = fopdt_for_baselines(model)
        tun = blt_tuning([[(K, tau, theta)]])
        return PIController(tun.Kc, tun.tau_i, ts, limits, y_op, u_op)
    raise SynthesisError(f"unknown baseline '{name}'; available: {', '.join(BASELINES)}")


def make_matrix_baseline(name: str, model, ts: float, limits):
    """A multi-loop baseline for an n×n transfer matrix (diagonal pairing)."""
    if name == "camacho_rojas_2000":
        from smcgen.synthesis.baselines.camacho import DecentralizedCamacho
        cfg = (model.baselines or {}).get("camacho_rojas_2000") or {}
        loops = [(row[i].params["K"], row[i].params["tau"], row[i].theta)
                 for i, row in enumerate(model.transfer)]
        return DecentralizedCamacho(loops, ts, limits, cfg.get("lambda1"), cfg.get("lambda0"))
    if name == "pi_sequential":
        cfg = (model.baselines or {}).get("pi_sequential")
        if cfg is None:
            raise SynthesisError("pi_sequential needs its settings: baselines: {pi_sequential: "
                                 "{kc: [...], ki: [...]}} (ki = Kc/τ_I)")
        kc = [float(v) for v in cfg["kc"]]
        ki = [float(v) for v in cfg["ki"]]
        return PIController(kc, [k / i for k, i in zip(kc, ki)], ts, limits)
    if name != "pi_blt":
        raise SynthesisError(f"baseline '{name}' is not available for transfer matrices "
                             f"(available: {', '.join(MATRIX_BASELINES)})")
    rows = [[(e.params["K"], e.params["tau"], e.theta) for e in row] for row in model.transfer]
    tun = blt_tuning(rows)
    return PIController(tun.Kc, tun.tau_i, ts, limits)
