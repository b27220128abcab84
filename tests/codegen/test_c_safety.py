"""The emitted C is safe to build and embed (issue 9): no undefined behaviour under
AddressSanitizer/UBSan at -O0 and -O2 with the same closed loop, buildable every way
(`cc -c *.c && cc *.o`), only NAME_* exported without -fvisibility=hidden, C++-ready,
no user text outside its comment, measurement/gain guards, and library integrity."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest
from conftest import MODELS, ROOT

from smcgen.codegen.cstrings import comment, identifier, string_literal
from smcgen.errors import CodegenError
from smcgen.pipeline import compile, load_model
from smcgen.scenario import run_scenario

CC = shutil.which("cc") or shutil.which("gcc")
GENERATED = sorted(p.name for p in (ROOT / "generated").iterdir() if p.is_dir())
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g"]
SAN_ENV = {**os.environ, "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


def _driver(name: str, scheme: str) -> str:
    """A C main that replays measurements (and setpoints) from stdin through NAME_step."""
    if scheme in ("sopdt_smc", "fopdt_smc"):
        setpoint = f"{name}_set_setpoint(&s, r[0]);"
        nr = 1
    elif scheme == "decentralized_smc":
        setpoint = f"for (i = 0; i < {name}_NY; ++i) {name}_set_setpoint(&s, i, r[i]);"
        nr = f"{name}_NY"
    else:
        setpoint, nr = "", 1
    return textwrap.dedent(f"""\
        #include <stdio.h>
        #include "{name}.h"
        int main(void) {{
            {name}_state s;
            double y[{name}_NY], u[{name}_NU], r[{nr}];
            int i, st;
            if ({name}_init(&s) != 0) return 2;
            for (;;) {{
                for (i = 0; i < {nr}; ++i) if (scanf("%lf", &r[i]) != 1) return 0;
                for (i = 0; i < {name}_NY; ++i) if (scanf("%lf", &y[i]) != 1) return 3;
                {setpoint}
                st = {name}_step(&s, y, u);
                for (i = 0; i < {name}_NU; ++i) printf("%.17g ", u[i]);
                printf("%d\\n", st);
            }}
        }}
        """)


def _scenario(model):
    """The first closed-loop scenario without measurement noise or offset, run by the
    committed controller (no controller overrides)."""
    for sname, sc in model.scenarios.items():
        if not sc.get("open_loop") and not sc.get("measurement") and not sc.get("controller"):
            return sname
    pytest.skip("no noise-free closed-loop scenario")


def _replay_input(model, res, manifest) -> tuple[str, int]:
    """Measurements as the controller saw them in the Python closed loop (absolute units),
    one sample a line, preceded by the setpoint the loop had then."""
    y_abs = []
    if manifest["scheme"] in ("sopdt_smc", "fopdt_smc"):
        yop = manifest["constants"]["YOP"]
        y_abs = (yop + np.asarray(res.y)).reshape(-1, 1)
        r = (yop + np.asarray(res.r)).reshape(-1, 1)
    elif manifest["scheme"] == "decentralized_smc":
        y_abs = np.asarray(res.y).reshape(len(res.t), -1)
        r = np.asarray(res.r).reshape(len(res.t), -1)
    else:
        states = manifest["states"]
        op = manifest["operating_point"]
        cols = [states.index(m) for m in manifest["measured"]]
        y_abs = np.column_stack([op[states[c]] + res.x[:, c] for c in cols])
        r = np.zeros((len(res.t), 1))
    lines = [" ".join(repr(float(v)) for v in (*rr, *yy)) for rr, yy in zip(r, y_abs)]
    return "\n".join(lines) + "\n", len(lines)


def _build(folder, name, exe, flags):
    src = folder / f"{name}.c"
    subprocess.run([CC, *STRICT, *flags, f"-I{folder}", "-o", str(exe), str(exe) + ".c",
                    str(src), "-lm"], check=True, capture_output=True, text=True)


def _run(exe, stdin):
    proc = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True,
                          env=SAN_ENV, timeout=600)
    return proc


@pytest.mark.parametrize("name", GENERATED)
def test_committed_c_is_clean_under_sanitizers_at_O0_and_O2(name, tmp_path):
    """Every committed generated/NAME replays its Python closed loop under ASan+UBSan at
    -O0 and at -O2: no sanitizer report, and the same command sequence (to 1e-12) as each
    other and as the Python closed loop (to 1e-9)."""
    folder = ROOT / "generated" / name
    manifest = json.loads((folder / f"{name}.manifest.json").read_text())
    model = load_model(MODELS / f"{name}.yaml")
    sname = _scenario(model)
    res, _, _ = run_scenario(model, sname, tmp_path / "build")
    stdin, n = _replay_input(model, res, manifest)
    outs = {}
    for opt in ("-O0", "-O2"):
        exe = tmp_path / f"replay{opt}"
        (tmp_path / f"replay{opt}.c").write_text(_driver(name, manifest["scheme"]))
        _build(folder, name, exe, [opt, *SANITIZE])
        proc = _run(exe, stdin)
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
        rows = [line.split() for line in proc.stdout.splitlines()]
        assert len(rows) == n
        outs[opt] = np.array([[float(v) for v in row[:-1]] for row in rows])
    np.testing.assert_allclose(outs["-O0"], outs["-O2"], rtol=1e-12, atol=1e-12)
    uop = manifest["constants"].get("UOP", 0.0)
    u_py = np.asarray(res.u).reshape(n, -1)
    np.testing.assert_allclose(outs["-O2"] - uop, u_py, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", GENERATED)
def test_every_c_file_of_the_folder_builds_and_links(name, tmp_path):
    """What a CMake glob does: compile every *.c of generated/NAME, link them with a main;
    also compiled as C++ (the header's extern "C")."""
    folder = tmp_path / name
    shutil.copytree(ROOT / "generated" / name, folder)
    manifest = json.loads((folder / f"{name}.manifest.json").read_text())
    (folder / "main.c").write_text(_driver(name, manifest["scheme"]))
    sources = sorted(p.name for p in folder.glob("*.c"))
    assert sources == sorted([f"{name}.c", "main.c"])   # the CasADi part is an include file
    for src in sources:
        subprocess.run([CC, *STRICT, "-O2", "-c", src], cwd=folder, check=True)
    objs = sorted(p.name for p in folder.glob("*.o"))
    subprocess.run([CC, "-o", "prog", *objs, "-lm"], cwd=folder, check=True)
    assert _run(folder / "prog", "").returncode == 0
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx:
        (folder / "user.cpp").write_text(f'#include "{name}.h"\nint main() {{ {name}_state s; '
                                         f'return {name}_init(&s); }}\n')
        subprocess.run([cxx, "-o", "userpp", "user.cpp", f"{name}.o", "-lm"], cwd=folder,
                       check=True)
        assert _run(folder / "userpp", "").returncode == 0


@pytest.mark.parametrize("name", GENERATED)
def test_only_name_symbols_without_visibility_flags(name, tmp_path):
    """nm of the object compiled with no visibility flag: every global symbol is NAME_*,
    so CasADi's helpers (casadi_sq, casadi_fmax, ...) are static."""
    obj = tmp_path / f"{name}.o"
    subprocess.run([CC, *STRICT, "-O2", "-fPIC", "-c", "-o", str(obj),
                    str(ROOT / "generated" / name / f"{name}.c")], check=True)
    out = subprocess.run(["nm", "-g", "--defined-only", str(obj)], capture_output=True,
                         text=True, check=True).stdout
    symbols = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert symbols and all(s.startswith(f"{name}_") for s in symbols), symbols
    assert f"{name}_dims" in symbols


@pytest.mark.parametrize("name", GENERATED)
def test_no_disabled_code_and_fast_math_refused(name, tmp_path):
    src = (ROOT / "generated" / name / f"{name}.c").read_text()
    for flag in ("USE_OBS", "USE_PRED"):
        assert f"#if {flag}" not in src and f"#if !{flag}" not in src
    proc = subprocess.run([CC, "-std=c99", "-O2", "-ffast-math", "-c", "-o",
                           str(tmp_path / "x.o"), str(ROOT / "generated" / name / f"{name}.c")],
                          capture_output=True, text=True)
    assert proc.returncode != 0 and "fast-math" in proc.stderr


# --- user text in the C -------------------------------------------------------------------

INJECT = "CSTR */ __attribute__((constructor)) static void pwn(void) { } /* tail"


def test_comment_escaping_is_closed_under_nesting():
    for text in (INJECT, "*/*/", "**//", "/*/", "a*" + "/" * 5, "??/ trigraph", "end\\"):
        out = comment(text)
        assert "*/" not in out and "/*" not in out and "??" not in out
        assert not out.endswith("\\")
    for bad in ("two\nlines", "tab\tx", "nul\x00", "cr\r", "ls\u2028"):
        with pytest.raises(CodegenError, match="control character or line break"):
            comment(bad)


def test_string_literal_and_identifiers():
    lit = string_literal('smcgen "x" \\ ?')
    assert lit == '"smcgen \\"x\\" \\\\ \\077"'
    assert identifier("a_1") == "a_1"
    for bad in ("a\n", "1a", "a-b", "", "a b", "A" if False else "ä"):
        with pytest.raises(CodegenError):
            identifier(bad, model=True)


def test_title_and_time_unit_cannot_inject_code(tmp_path):
    """A title/time_unit that tries to close the comment and add a constructor compiles
    into a comment only: the library has no such function and loads normally."""
    text = (MODELS / "ch3_cstr.yaml").read_text()
    text = text.replace("name: ch3_cstr", "name: inj_cstr", 1)
    text = "\n".join(line for line in text.splitlines()
                     if not line.startswith(("title:", "time_unit:")))
    text += f'\ntitle: "{INJECT}"\ntime_unit: "min */ int evil; /*"\n'
    path = tmp_path / "inj_cstr.yaml"
    path.write_text(text)
    ctrl = compile(path, tmp_path / "build")
    header = (tmp_path / "build" / "inj_cstr.h").read_text()
    assert "* / __attribute__" in header and "evil" in header
    lib = tmp_path / "build" / "libinj_cstr.so"
    out = subprocess.run(["nm", str(lib)], capture_output=True, text=True, check=True).stdout
    assert "pwn" not in out and "evil" not in out
    assert ctrl.step([0.144, 0.886]) == pytest.approx(ctrl.manifest["constants"]["UOP"])


# --- measurement and gain guards ---------------------------------------------------------

def _ch3(tmp_path):
    return compile(MODELS / "ch3_cstr.yaml", tmp_path / "build")


def test_measurement_outside_the_widened_region_is_held_and_k_hat_untouched(tmp_path):
    """ch. 3 declares x2 in [0, 1.5] (absolute): the window is that region widened by its
    width (guards.REGION_MARGIN = 1), [-1.5, 3.0]. 2.99 is used, 3.01 and 1e3 are flagged
    (bit 1), the last command is held and k^ does not move."""
    from smcgen.synthesis.guards import REGION_MARGIN
    assert REGION_MARGIN == 1.0
    c = _ch3(tmp_path)
    u0 = c.step([0.544, 1.686])
    k0 = float(c.state["k_hat"][0])
    for spike in (3.01, 1e3, -1.51):
        assert c.step([0.544, spike]) == u0
        assert c.status & 1
        assert float(c.state["k_hat"][0]) == k0
    c.step([0.544, 2.99])
    assert not c.status & 1


def test_adaptive_gain_is_projected_onto_its_bound(tmp_path):
    """k^ never exceeds k_max = max(k0, 1/Ts) (= 100 for ch. 3, Ts = 0.01), however large
    the sliding variable: measurements inside the window but far from the operating point."""
    c = _ch3(tmp_path)
    kmax = c.manifest["constants"]["KMAX"]
    assert kmax == pytest.approx(1 / c.manifest["settings"]["sample_time"])
    seen = []
    for _ in range(20000):
        c.step([0.9, 2.9])
        seen.append(float(c.state["k_hat"][0]))
    assert max(seen) == kmax and seen[-1] == kmax


def test_normal_data_after_a_spike_restores_the_fault_free_command(tmp_path):
    """The fault-free ch. 3 closed loop's measurements replayed into the controller with one
    spike of 1e3 at t = 10: the spike sample is flagged and held; from 500 samples
    (5 time units) later on the commands equal the fault-free ones to 1e-6 of the input
    range (docs/security.md). Before the spike they are identical."""
    model = load_model(MODELS / "ch3_cstr.yaml")
    c = _ch3(tmp_path)
    res, _, _ = run_scenario(model, "nominal", tmp_path / "b2", controller="compiled")
    lo, hi = c.manifest["settings"]["input_limits"]
    ts = c.manifest["settings"]["sample_time"]
    u_ff = np.asarray(res.u)
    c.reset()
    op = c.manifest["operating_point"]
    k_spike = int(round(10 / ts))
    u_sp = []
    for k in range(len(res.t)):
        y = [op["x1"] + res.x[k, 0], op["x2"] + res.x[k, 1]]
        if k == k_spike:
            y[1] = 1e3
        u_sp.append(c.step(y) - c.manifest["constants"]["UOP"])
        if k == k_spike:
            assert c.status & 1
    u_sp = np.array(u_sp)
    assert np.array_equal(u_sp[:k_spike], u_ff[:k_spike])
    tail = slice(k_spike + 500, None)
    assert np.abs(u_sp[tail] - u_ff[tail]).max() <= 1e-6 * (hi - lo)


# --- integrity of the build ----------------------------------------------------------------

def test_manifest_records_the_library_hash_and_a_modified_library_is_rebuilt(tmp_path):
    from smcgen.runtime.build import file_sha256
    c = _ch3(tmp_path)
    out = tmp_path / "build"
    lib = out / "libch3_cstr.so"
    man = json.loads((out / "ch3_cstr.manifest.json").read_text())
    assert man["library_sha256"] == file_sha256(lib)
    u = c.step([0.544, 1.686])
    data = bytearray(lib.read_bytes())
    data[-1] ^= 0xFF                       # corrupt one byte (a new file: the old one is
    (out / "corrupt.so").write_bytes(bytes(data))   # mapped into this process)
    os.replace(out / "corrupt.so", lib)
    c2 = _ch3(tmp_path)                    # not loaded: rebuilt
    assert file_sha256(lib) == json.loads((out / "ch3_cstr.manifest.json").read_text())[
        "library_sha256"]
    assert c2.step([0.544, 1.686]) == u


def test_loader_refuses_a_manifest_whose_sizes_disagree_with_the_library(tmp_path):
    from smcgen.runtime import BuiltLibrary, StaleLibraryError, load
    _ch3(tmp_path)
    out = tmp_path / "build"
    man = json.loads((out / "ch3_cstr.manifest.json").read_text())
    man["sizes"]["NU"] = 0
    with pytest.raises(StaleLibraryError, match="NU=0"):
        load(BuiltLibrary("ch3_cstr", out / "libch3_cstr.so", out, man, True))
    man["sizes"]["NU"] = 1
    man["library_sha256"] = "0" * 64
    with pytest.raises(StaleLibraryError, match="modified or replaced"):
        load(BuiltLibrary("ch3_cstr", out / "libch3_cstr.so", out, man, True))


def test_concurrent_compiles_of_one_name_into_one_folder(tmp_path):
    """Two processes compiling two different files named ch3_cstr into one folder: the
    build lock serialises them, each loads its own library (no StaleLibraryError)."""
    a = tmp_path / "a.yaml"
    b = tmp_path / "b.yaml"
    text = (MODELS / "ch3_cstr.yaml").read_text()
    a.write_text(text)
    b.write_text(text.replace("sample_time: 0.01", "sample_time: 0.005", 1))
    assert a.read_text() != b.read_text()
    code = ("import sys; from smcgen.pipeline import compile; "
            "c = compile(sys.argv[1], sys.argv[2]); print(c.manifest['settings']['sample_time'])")
    import sys
    procs = [subprocess.Popen([sys.executable, "-c", code, str(p), str(tmp_path / "out")],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for p in (a, b, a, b)]
    outs = [p.communicate(timeout=600) for p in procs]
    for p, (_so, se) in zip(procs, outs):
        assert p.returncode == 0, se
    assert [float(o[0]) for o in outs] == [0.01, 0.005, 0.01, 0.005]
    leftovers = [p.name for p in (tmp_path / "out").iterdir() if p.name.endswith(".tmp")
                 or (p.name.startswith(".libch3_cstr.") and not p.name.count(".") >= 3)]
    assert leftovers == []


def test_interrupted_compiler_leaves_no_temporary_library(tmp_path, monkeypatch):
    """Ctrl-C during the compiler run: the temporary library is removed."""
    import importlib
    b = importlib.import_module("smcgen.runtime.build")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(b.subprocess, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        compile(MODELS / "ch3_cstr.yaml", tmp_path / "build")
    names = [p.name for p in (tmp_path / "build").iterdir()]
    assert not [n for n in names if n.endswith(".so")], names


# --- sizes refused with their numbers (exit 2, not a crash) --------------------------------

def _cli(args, capsys):
    from smcgen.cli import main
    rc = main(args)
    return rc, capsys.readouterr().err


def test_huge_predictor_delay_is_refused_with_its_numbers(tmp_path, capsys):
    text = (MODELS / "ch3_cstr.yaml").read_text()
    assert "predictor: {delay: 0.5, form: thesis}" in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("predictor: {delay: 0.5, form: thesis}",
                                 "predictor: {delay: 1000}", 1))
    rc, err = _cli(["compile", str(path), "-o", str(tmp_path / "out")], capsys)
    assert rc == 2, err
    assert "100000 samples" in err and "20000" in err and "sample_time >=" in err
    assert not (tmp_path / "out" / "libch3_cstr.so").exists()


def test_huge_transfer_function_delay_is_refused(tmp_path, capsys):
    text = (MODELS / "ex2_1_fopdt.yaml").read_text().split("\nscenarios:")[0] + "\n"
    path = tmp_path / "m.yaml"
    text = text.replace("predictor: {delay: 8.0}", "predictor: {}", 1)
    path.write_text(text.replace("theta: 8.0}", "theta: 8.0e6}", 1))
    assert path.read_text() != text
    rc, err = _cli(["compile", str(path), "-o", str(tmp_path / "out")], capsys)
    assert rc == 2, err
    assert "samples" in err and "ring buffer" in err


def test_stiff_model_is_refused_with_the_sample_time_that_fits(tmp_path, capsys):
    path = tmp_path / "stiff.yaml"
    path.write_text("smcgen: 1\nname: stiff\nstates: {x: 0}\ninput: {u: 0}\noutput: x\n"
                    "dynamics: {x: -1e6*x + u}\ninput_limits: [-1, 1]\n"
                    "controller: {scheme: adaptive_smc, sample_time: 1, "
                    "bounds: {f_max: 0.1, b_min: 0.5}}\n")
    rc, err = _cli(["compile", str(path), "-o", str(tmp_path / "out")], capsys)
    assert rc == 2, err
    assert "RK4 sub-steps" in err and "at most 64" in err and "sample_time <= 6.4e-06" in err


def test_python_reference_holds_a_rejected_measurement_like_the_c(tmp_path):
    """The Python reference of ch. 3 on a measurement outside the window: the same held
    command and flag as the generated C (it used to raise UnboundLocalError)."""
    from smcgen.pipeline import synthesize
    from smcgen.runtime.reference import make_reference
    model = load_model(MODELS / "ch3_cstr.yaml")
    ref = make_reference(synthesize(model))
    c = _ch3(tmp_path)
    for y in ([0.544, 1.686], [0.544, 1e3], [0.544, float("nan")], [0.5, 1.6]):
        u_c, u_r = c.step(y), ref.step(y)
        assert u_r == pytest.approx(u_c, rel=1e-12, abs=1e-12)
        assert ref.status == c.status


def test_a_refused_model_leaves_no_output_folder(tmp_path, capsys):
    """Nothing is written half-way: a model that synthesis refuses (here a predictor delay
    over the ring-buffer budget) creates no output folder, not even an empty one."""
    text = (MODELS / "ch3_cstr.yaml").read_text()
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("predictor: {delay: 0.5, form: thesis}",
                                 "predictor: {delay: 1000}", 1))
    rc, err = _cli(["compile", str(path), "-o", str(tmp_path / "new" / "out")], capsys)
    assert rc == 2, err
    assert not (tmp_path / "new").exists()


# -- the baselines' C (smcgen.codegen.baselines) in the compiled runner -----------------

def _c_array(kind, values):
    vals = list(values) or [0]
    fmt = (lambda v: str(int(v))) if kind == "int" else (lambda v: repr(float(v)))
    return f"{{{', '.join(fmt(v) for v in vals)}}}"


def _baseline_driver(name, call, arrays, n_steps, nx, nu):
    """A C main that runs NAME_simulate[_matrix] once and prints u and y per sample."""
    decl = "\n".join(f"static const {kind} {nm}[] = {_c_array(kind, vals)};"
                     for nm, (kind, vals) in arrays.items())
    return textwrap.dedent(f"""\
        #include <stdio.h>
        #include <stdlib.h>
        #include "{name}.h"
        int {name}_simulate(long, double, double, double, const double *, const double *,
                            const double *, int, const int *, const double *,
                            const double *, const double *, double, double, double *,
                            double *, double *, int *, double *, double *, double *);
        int {name}_simulate_matrix(long, double, const double *, const double *, double,
                                   double, const double *, double, const double *,
                                   double *, double *, int *, double *);
        """) + decl + textwrap.dedent(f"""
        int main(void) {{
            long n = {n_steps}, k;
            int j, rc;
            double *X = calloc((size_t) n * {nx}, sizeof(double));
            double *Y = calloc((size_t) n * {nu}, sizeof(double));
            double *U = calloc((size_t) n * {nu}, sizeof(double));
            double *D = calloc((size_t) n * {nu}, sizeof(double));
            double *K = calloc((size_t) n, sizeof(double));
            double *E = calloc((size_t) n * {nx}, sizeof(double));
            int *S = calloc((size_t) n, sizeof(int));
            if (!X || !Y || !U || !D || !K || !E || !S) return 4;
            rc = {call};
            if (rc != 0) return 5;
            for (k = 0; k < n; ++k) {{
                for (j = 0; j < {nu}; ++j) printf("%.17g %.17g ", U[k * {nu} + j],
                                                   Y[k * {nu} + j]);
                printf("%d\\n", S[k]);
            }}
            free(X); free(Y); free(U); free(D); free(K); free(E); free(S);
            return 0;
        }}
        """)


BASELINE_CASES = [("ex2_1_fopdt", "nominal"), ("ex2_2_sopdt", "nominal"),
                  ("ex2_4_vdv_isothermal", "plus50"), ("ex2_5_wood_berry", "decoupled"),
                  ("ch5_cstr", "disturbances")]


@pytest.mark.parametrize("model_name,scenario", BASELINE_CASES)
def test_baseline_c_is_clean_under_sanitizers_at_O0_and_O2(model_name, scenario, tmp_path):
    """Every baseline's C with its runner (smcgen.codegen.baselines, built at run time into
    the build folder) runs a shipped comparison scenario under ASan+UBSan at -O0 and -O2:
    no sanitizer report, and the trajectory of the compiled runner (to 1e-12)."""
    from smcgen.pipeline import synthesize
    from smcgen.scenario.plant import plant_for_scenario, plant_model, scenario_parameters
    from smcgen.scenario.run import (
        compile_runner,
        fastest_rate,
        matrix_plant,
        matrix_setpoint,
        scenario_setpoint,
    )
    from smcgen.sim.closed_loop import PLANT_STEP_BOUND
    from smcgen.sim.compiled_baselines import compile_baselines
    from smcgen.synthesis.baselines import make_baselines, make_matrix_baseline
    model = load_model(MODELS / f"{model_name}.yaml")
    sc = model.scenarios[scenario]
    ctrl, _ = compile_runner(model, tmp_path / "build")
    st = ctrl.manifest["settings"]
    ts, limits = float(st["sample_time"]), tuple(st["input_limits"])
    n_steps = min(int(round(float(sc["horizon"]) / ts)), 6000)   # ch5: past t = 5
    law = synthesize(model)
    matrix = model.transfer is not None and len(model.transfer) > 1
    if matrix:
        plant = matrix_plant(model, sc)
        spv, at = matrix_setpoint(sc, len(plant.elements))
        n = len(plant.elements)
        made = {nm: make_matrix_baseline(nm, model, ts, limits) for nm in sc["compare"]}
        runners = compile_baselines(made, law, None, tmp_path / "bl")
        arrays = {"EL": ("double", np.asarray(plant.elements, float).ravel()),
                  "SP": ("double", spv), "PERT": ("double", np.zeros(n_steps * n))}
        if plant.disturbance:
            arrays["DIST"] = ("double", np.asarray(plant.disturbance, float).ravel())
        dist = "DIST" if plant.disturbance else "0"
        args = (f"n, {ts!r}, EL, {dist}, {float(plant.dist_value)!r}, "
                f"{float(plant.dist_from)!r}, SP, {float(at)!r}, PERT, Y, U, S, D")
        nx, nu, fn = 1, n, "simulate_matrix"
        expect = {label: r.run(plant, ts, n_steps * ts, setpoint=spv, setpoint_at=at,
                               u_limits=limits) for label, r in runners.runners.items()}
    else:
        measured = list(ctrl.manifest["measured"])
        plant = plant_for_scenario(model, sc, measured)
        pm = plant_model(model)
        p, shift = scenario_parameters(model, pm, sc)
        value, at = scenario_setpoint(sc)
        made = {}
        for nm in sc["compare"]:
            made.update(make_baselines(nm, model, ts, limits, plant.output_op, plant.input_op))
        runners = compile_baselines(made, law, pm, tmp_path / "bl")
        rate = fastest_rate(model)
        hmax = min(ts, PLANT_STEP_BOUND / max(rate, 1e-12))
        dist = list(plant.disturbances)
        ny = int(law.int_constants["NY"])
        arrays = {"X0": ("double", plant.x0), "P": ("double", p if len(p) else [0.0]),
                  "SHIFT": ("double", shift), "DI": ("int", [d[0] for d in dist]),
                  "DV": ("double", [d[1] for d in dist]),
                  "DF": ("double", [d[2] for d in dist]),
                  "PERT": ("double", np.zeros(n_steps * ny))}
        args = (f"n, {ts!r}, {float(plant.delay)!r}, {hmax!r}, X0, P, SHIFT, {len(dist)}, DI, "
                f"DV, DF, PERT, {float(value)!r}, {float(at)!r}, X, Y, U, S, D, K, E")
        nx, nu, fn = len(plant.x0), 1, "simulate"
        expect = {label: r.run(x0=plant.x0, p=p, shift=shift, ts=ts, horizon=n_steps * ts,
                               delay=plant.delay, disturbances=plant.disturbances,
                               fastest_rate=rate, u_limits=limits, setpoint=value,
                               setpoint_at=at)
                  for label, r in runners.runners.items()}
    assert runners.libraries and None not in runners.runners.values()
    for label, (lib, name) in runners.libraries.items():
        folder = lib.parent
        outs = {}
        for opt in ("-O0", "-O2"):
            exe = tmp_path / f"{name}{opt}"
            (tmp_path / f"{name}{opt}.c").write_text(
                _baseline_driver(name, f"{name}_{fn}({args})", arrays, n_steps, nx, nu))
            cc = subprocess.run([CC, *STRICT, opt, *SANITIZE, f"-I{folder}", "-o", str(exe),
                                 str(exe) + ".c", str(folder / f"{name}.c"),
                                 str(folder / f"{name}_sim.c"), "-lm"],
                                check=False, capture_output=True, text=True)
            assert cc.returncode == 0, cc.stderr[-3000:]
            proc = _run(exe, "")
            assert proc.returncode == 0, proc.stderr[-3000:]
            assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
            rows = [line.split() for line in proc.stdout.splitlines()]
            assert len(rows) == n_steps
            outs[opt] = np.array([[float(v) for v in row] for row in rows])
        np.testing.assert_allclose(outs["-O0"], outs["-O2"], rtol=1e-12, atol=1e-12)
        res = expect[label]
        u = np.asarray(res.u, float).reshape(n_steps, -1)
        y = np.asarray(res.y, float).reshape(n_steps, -1)
        got = outs["-O2"]
        np.testing.assert_allclose(got[:, 0:2 * nu:2], u, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(got[:, 1:2 * nu:2], y, rtol=1e-12, atol=1e-14)
        assert np.array_equal(got[:, -1].astype(int), np.asarray(res.status)), label
