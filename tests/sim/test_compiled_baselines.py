"""The baselines in the compiled scenario runner equal their Python loops (issue 12 item 4).

For every shipped scenario with a ``compare:`` list that the compiled runner covers, each
baseline runs in the Python plant loop (:func:`~smcgen.sim.closed_loop.run_closed_loop`,
:func:`~smcgen.sim.tf_matrix.run_matrix_loop`) and in its compiled runner
(:func:`~smcgen.sim.compiled_baselines.compile_baselines`) on the scenario's plant: y and
u agree to 1e-9 of their largest magnitude, the status bits exactly. One exception: Roh &
Oh on the van de Vusse reactor (ex2_4), to 1e-8. Its discontinuous law amplifies the last
bit of the plant's output -- the runner's CasADi right-hand side and the Python loop's
lambdified SymPy differ in rounding -- to ~2e-9 of u (the Python loop alone moves u by
3e-10 when x(0) moves by one ulp); the open-loop test below shows that its C step equals
the Python step to 1e-12 on the same measurements.
"""
from __future__ import annotations

import ctypes
import sys

import numpy as np
import pytest
import yaml
from conftest import MODELS, ROOT

from smcgen.pipeline import load_model, synthesize
from smcgen.scenario.plant import (
    plant_for_scenario,
    plant_model,
)
from smcgen.scenario.run import (
    compile_runner,
    controller_dir,
    runner_covers,
)
from smcgen.sim.compiled_baselines import compile_baselines
from smcgen.synthesis.baselines import make_baselines, make_matrix_baseline

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_compiled_baselines as bench  # noqa: E402

TOL = 1e-9
#: (model, baseline): closed-loop tolerance where the law amplifies plant rounding (above)
LOOSER = {("ex2_4_vdv_isothermal", "roh_oh_1999"): 1e-8}
#: horizon cap (samples) of this test: every shipped scenario runs whole (ch5_cstr: 10^4)
MAX_STEPS = 10_000


def _compare_scenarios():
    out = []
    for path in sorted(MODELS.glob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        for name, sc in (doc.get("scenarios") or {}).items():
            if sc.get("compare"):
                out.append(pytest.param(path.stem, name, id=f"{path.stem}-{name}"))
    return out


def _close(ref, got, what, tol=TOL):
    ref, got = np.asarray(ref, float), np.asarray(got, float)
    scale = max(float(np.max(np.abs(ref))), 1e-12)
    diff = float(np.max(np.abs(ref - got))) if ref.size else 0.0
    assert diff <= tol * scale, f"{what}: max |diff| {diff:.3g} > {tol:g} x {scale:.3g}"
    return diff / scale


def _pair(model, name, tmp_path):
    """{label: (python SimResult, compiled SimResult)} of the scenario's baselines, from the
    benchmark's pairs of runs (the same set-up, timed there)."""
    _, runs = bench.scenario_runs(model.name, name, tmp_path, max_steps=MAX_STEPS)
    return {label: (py(), c()) for label, (py, c) in runs.items()}


@pytest.mark.parametrize("model_name,scenario", _compare_scenarios())
def test_compiled_baselines_equal_their_python_loops(model_name, scenario, tmp_path):
    model = load_model(MODELS / f"{model_name}.yaml")
    if not runner_covers(model, model.scenarios[scenario]):
        pytest.skip("the compiled runner does not cover this plant (Python loop kept)")
    pairs = _pair(model, scenario, tmp_path)
    assert pairs
    for label, (py, c) in pairs.items():
        assert len(py.t) == len(c.t)
        tol = LOOSER.get((model_name, label), TOL)
        _close(py.y, c.y, f"{label} y", tol)
        _close(py.u, c.u, f"{label} u", tol)
        assert np.array_equal(py.status, c.status), label


def _replay(lib, name, base, ys, r, n):
    """u, status and delta of the C step of ``name`` and of ``base`` on measurements ``ys``
    (setpoint ``r`` sent first when given), open loop."""
    c = ctypes.CDLL(str(lib))
    state = ctypes.create_string_buffer(1 << 20)
    D = ctypes.POINTER(ctypes.c_double)
    step = getattr(c, f"{name}_step")
    step.restype = ctypes.c_int
    step.argtypes = [ctypes.c_void_p, D, D]
    getattr(c, f"{name}_init")(state)
    base.reset()
    if r is not None:
        sp = getattr(c, f"{name}_set_setpoint")
        if n == 1:
            sp.argtypes = [ctypes.c_void_p, ctypes.c_double]
            sp(state, float(r[0]))
            base.set_setpoint(float(r[0]))
        else:
            sp.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
            for i in range(n):
                sp(state, i, float(r[i]))
            base.set_setpoint(np.asarray(r, float))
    uc, up = np.zeros((len(ys), n)), np.zeros((len(ys), n))
    sc_, sp_ = [], []
    u = (ctypes.c_double * n)()
    for k, y in enumerate(ys):
        yv = np.ascontiguousarray(y, dtype=float)
        sc_.append(step(state, yv.ctypes.data_as(D), u))
        uc[k] = list(u)
        up[k] = np.atleast_1d(base.step(yv if len(yv) > 1 else yv))
        sp_.append(base.status)
    return uc, up, sc_, sp_


@pytest.mark.parametrize("model_name,scenario", [
    ("ex2_1_fopdt", "nominal"), ("ex2_2_sopdt", "nominal"),
    ("ex2_4_vdv_isothermal", "nominal"), ("ex2_5_wood_berry", "decoupled"),
    ("ch5_cstr", "pidsmc_comparison")])
def test_baseline_c_step_equals_the_python_step_on_the_same_measurements(
        model_name, scenario, tmp_path):
    """Open loop, the same measurements into both steps: the law itself, without the
    plant's rounding (which the closed loop amplifies through high-gain laws)."""
    model = load_model(MODELS / f"{model_name}.yaml")
    sc = model.scenarios[scenario]
    overrides = sc.get("controller") or None
    ctrl, _ = compile_runner(model, controller_dir(tmp_path, model.name, overrides), overrides)
    st = ctrl.manifest["settings"]
    ts, limits = float(st["sample_time"]), tuple(st["input_limits"])
    law = synthesize(model, overrides)
    rng = np.random.default_rng(3)
    if model.transfer is not None and len(model.transfer) > 1:
        made = {nm: make_matrix_baseline(nm, model, ts, limits) for nm in sc["compare"]}
        runners = compile_baselines(made, law, None, ctrl.directory / "baselines")
        n, ny, y0 = len(model.transfer), len(model.transfer), np.zeros(len(model.transfer))
        r = [1.0] + [0.0] * (n - 1)
    else:
        measured = list(ctrl.manifest["measured"])
        plant = plant_for_scenario(model, sc, measured)
        made = {}
        for nm in sc["compare"]:
            made.update(make_baselines(nm, model, ts, limits, plant.output_op, plant.input_op))
        runners = compile_baselines(made, law, plant_model(model), ctrl.directory / "baselines")
        n, ny = 1, int(law.int_constants["NY"])
        y0 = (np.full(1, plant.output_op) if measured == ["y"]
              else plant.operating_point[list(plant.measured_idx)])
        r = None if model_name == "ch5_cstr" else [plant.output_op + 0.3]
    k = np.arange(300)
    ys = y0[None, :] + 0.2 * np.sin(0.03 * k)[:, None] + 0.01 * rng.standard_normal((300, ny))
    for label, base in made.items():
        lib, name = runners.libraries[label]
        uc, up, sc_, sp_ = _replay(lib, name, base, ys, r, n)
        scale = max(float(np.max(np.abs(up))), 1e-12)
        assert float(np.max(np.abs(uc - up))) <= 1e-12 * scale, label
        assert sc_ == sp_, label


@pytest.mark.parametrize("model_name,scenario", [
    ("ex2_2_sopdt", "nominal"), ("ex2_4_vdv_isothermal", "plus50"),
    ("ex2_5_wood_berry", "decoupled")])
def test_montecarlo_baselines_on_drawn_plants_equal_the_python_loop(
        model_name, scenario, tmp_path, monkeypatch):
    """Monte Carlo --compare runs the baselines compiled; on the same draws (transfer
    function, state space with its operating point held, transfer matrix) their metrics
    equal those of the Python loop, which it keeps where there is no compiled runner."""
    import smcgen.sim.compiled_baselines as cb
    from smcgen.scenario.montecarlo import MonteCarloSpec, run_montecarlo
    model = load_model(MODELS / f"{model_name}.yaml")
    spec = MonteCarloSpec(samples=3, seed=5, compare=True, spread=0.2, delay_spread=0.2)
    fast = run_montecarlo(model, scenario, spec, tmp_path / "c")
    built = list((tmp_path / "c").rglob(f"lib{model.name}_bl_*_sim.so"))
    assert len(built) == len(fast.baselines)          # each baseline ran compiled
    monkeypatch.setattr(cb, "compile_baselines",
                        lambda baselines, *a: cb.BaselineRunners(
                            {label: None for label in baselines}))
    slow = run_montecarlo(model, scenario, spec, tmp_path / "p")
    assert list(fast.baselines) == list(slow.baselines) == list(model.scenarios[scenario]
                                                                ["compare"])
    for label in fast.baselines:
        for key in ("iae", "max_abs_u", "tv_u"):
            a, b = fast.baselines[label]["metrics"][key], slow.baselines[label]["metrics"][key]
            tol = LOOSER.get((model_name, label), TOL)
            assert np.allclose(a, b, rtol=10 * tol, atol=0), (label, key, a, b)
        assert np.array_equal(fast.baselines[label]["settled"], slow.baselines[label]["settled"])
