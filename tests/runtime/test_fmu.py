"""FMI 2.0 co-simulation export (issue 13 item 1), checked with fmpy, an independent importer.

- ``fmpy.validation.validate_fmu`` finds no problem in the FMU of a model of every scheme;
- driven step by step by fmpy with a recorded measurement sequence (and setpoint changes
  through the tunable parameter), the FMU's outputs equal ``CompiledController.step`` on the
  same sequence to 1e-12 (they are bit-identical: the same C);
- a closed loop of the fmpy-driven FMU and smcgen's plant equals smcgen's own run of the
  scenario to 1e-9;
- the FMI calls that must fail do (wrong step, wrong GUID, a setpoint the controller
  refuses), FMU states round-trip, and the wrapper runs clean under ASan/UBSan.
"""
from __future__ import annotations

import shutil
import subprocess
import textwrap
import zipfile

import numpy as np
import pytest
from conftest import MODELS

from smcgen.pipeline import compile as compile_model
from smcgen.pipeline import export_fmu, load_model
from smcgen.schemes import Status

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

#: one shipped model per scheme
SCHEMES = {"adaptive_smc": "cstr_unstable", "seom_smc": "ch4_vdv_nonisothermal",
           "nmp_smc": "chemostat_nmp", "smc_nfc": "ch5_cstr", "fopdt_smc": "ex2_1_fopdt",
           "sopdt_smc": "ex2_2_sopdt", "decentralized_smc": "ex2_5_wood_berry"}
CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """name -> (fmu path, model description, unzip folder, build folder)"""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(f"fmu_{name}")
            fmu = export_fmu(MODELS / f"{name}.yaml", out)
            cache[name] = (fmu, read_model_description(str(fmu)), extract(str(fmu)), out)
        return cache[name]
    return get


class FmuController:
    """An fmpy-driven FMU with the controller interface smcgen's closed loop calls."""

    def __init__(self, md, unzipped, name="under_test"):
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        var = md.modelVariables
        self.inputs = [v.valueReference for v in var if v.causality == "input"]
        self.outputs = [v.valueReference for v in var
                        if v.causality == "output" and v.type == "Real"]
        self.setpoints = [v.valueReference for v in var if v.causality == "parameter"]
        self.h = float(md.defaultExperiment.stepSize)
        self.t = 0.0
        self.state = {}

    def step(self, y):
        self.fmu.setReal(self.inputs, [float(v) for v in np.atleast_1d(y)])
        self.fmu.doStep(self.t, self.h)
        self.t += self.h
        u = self.fmu.getReal(self.outputs)
        return u[0] if len(u) == 1 else np.array(u)

    @property
    def status(self):
        return self.fmu.getInteger([0])[0]

    def set_setpoint(self, r, i=None):
        if i is None:
            self.fmu.setReal(self.setpoints[:1], [float(r)])
        else:
            self.fmu.setReal([self.setpoints[i]], [float(r)])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.mark.parametrize("name", sorted(SCHEMES.values()))
def test_validate_fmu_finds_no_problem(built, name):
    fmu, md, _, _ = built(name)
    assert validate_fmu(str(fmu)) == []
    man_vars = {v.name: v for v in md.modelVariables}
    model = load_model(MODELS / f"{name}.yaml")
    assert md.coSimulation.modelIdentifier == name
    assert not md.coSimulation.canHandleVariableCommunicationStepSize
    assert "status" in man_vars and man_vars["status"].causality == "output"
    files = zipfile.ZipFile(fmu).namelist()
    assert f"binaries/linux64/{name}.so" in files and f"sources/{name}.c" in files
    ts = float(model.controller["sample_time"])
    factor = {"min": 60.0, "h": 3600.0, "s": 1.0}.get(model.time_unit, 1.0)
    assert float(md.defaultExperiment.stepSize) == pytest.approx(ts * factor, rel=1e-15)


def test_units_and_limits_in_the_model_description(built):
    _, md, _, _ = built("cstr_unstable")
    v = {x.name: x for x in md.modelVariables}
    assert {u.name for u in md.unitDefinitions} == {"K", "mol/L"}
    assert v["T"].unit == "K" and v["CA"].unit == "mol/L" and v["Tc"].unit == "K"
    assert (float(v["Tc"].min), float(v["Tc"].max)) == (270.0, 330.0)      # T_c limits
    assert float(v["setpoint"].start) == pytest.approx(350.0055287)        # T_op
    assert (float(v["setpoint"].min), float(v["setpoint"].max)) == pytest.approx((345, 355))


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_fmu_steps_equal_the_compiled_step(built, tmp_path, scheme):
    name = SCHEMES[scheme]
    _, md, unzipped, _ = built(name)
    ctrl = compile_model(MODELS / f"{name}.yaml", tmp_path / "c")
    fmu = FmuController(md, unzipped)
    op = np.array([float(v.start) for v in md.modelVariables if v.causality == "input"])
    scale = np.maximum(np.abs(op), 1.0)
    rng = np.random.default_rng(7)
    y = op + 0.01 * scale * rng.standard_normal((400, len(op))).cumsum(axis=0) / 20
    sp = [v for v in md.modelVariables if v.causality == "parameter"]
    target = float(sp[0].start) + 0.2 * (float(sp[0].max) - float(sp[0].start)
                                         if sp[0].max is not None else 0.5)
    worst = 0.0
    for k, yk in enumerate(y):
        if k == 150:                                     # a setpoint change mid-sequence
            if scheme == "decentralized_smc":
                ctrl.set_setpoint([0.5, 0.0])
                fmu.set_setpoint(0.5, 0)
            else:
                ctrl.set_setpoint(target)
                fmu.set_setpoint(target)
        u_c = np.atleast_1d(ctrl.step(list(yk)))
        u_f = np.atleast_1d(fmu.step(yk))
        worst = max(worst, float(np.max(np.abs(u_c - u_f) / np.maximum(np.abs(u_c), 1.0))))
        assert fmu.status == ctrl.status, k
    fmu.close()
    assert worst <= 1e-12


@pytest.mark.parametrize("name,scenario", [("cstr_unstable", "setpoint_step"),
                                           ("tanks_rd3", "nominal"),
                                           ("ex2_1_fopdt", "nominal")])
def test_closed_loop_with_the_fmu_equals_smcgens_run(built, tmp_path, name, scenario):
    from smcgen.scenario import run_scenario
    from smcgen.scenario.plant import measurement_for, plant_for_scenario
    from smcgen.scenario.run import fastest_rate, scenario_setpoint
    from smcgen.sim.closed_loop import run_closed_loop
    model = load_model(MODELS / f"{name}.yaml")
    if scenario not in model.scenarios:
        scenario = next(s for s, sc in model.scenarios.items() if not sc.get("open_loop"))
    ref, _, settings = run_scenario(model, scenario, tmp_path)
    _, md, unzipped, _ = built(name)
    sc = model.scenarios[scenario]
    measured = list(settings.get("measured") or model.measured or ["y"])
    plant = plant_for_scenario(model, sc, measured)
    value, at = scenario_setpoint(sc)
    fmu = FmuController(md, unzipped)
    res = run_closed_loop(plant, fmu, float(settings["sample_time"]), float(sc["horizon"]),
                          measurement=measurement_for(model, sc.get("measurement"), measured),
                          fastest_rate=fastest_rate(model),
                          u_limits=tuple(settings["input_limits"]), setpoint=float(value),
                          setpoint_at=float(at))
    fmu.close()
    for a, b in ((res.y, ref.y), (res.u, ref.u), (res.x, ref.x)):
        a, b = np.asarray(a, float), np.asarray(b, float)
        assert np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)) <= 1e-9
    assert np.array_equal(res.status, ref.status)


def test_calls_that_must_fail(built):
    from fmpy.fmi1 import FMICallException
    _, md, unzipped, _ = built("cstr_unstable")
    fmu = FmuController(md, unzipped)
    with pytest.raises(FMICallException):
        fmu.fmu.doStep(0.0, 2 * fmu.h)                   # not the sample time
    before = fmu.fmu.getReal(fmu.setpoints)
    with pytest.raises(FMICallException):
        fmu.set_setpoint(400.0)                          # outside setpoint_range
    assert fmu.fmu.getReal(fmu.setpoints) == before      # kept
    with pytest.raises(FMICallException):
        fmu.fmu.setReal(fmu.outputs, [1.0])              # a command is an output
    fmu.close()
    bad = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
                    modelIdentifier="cstr_unstable", instanceName="wrong_guid")
    with pytest.raises(Exception, match="nstantiate"):
        bad.instantiate()


def test_fmu_state_round_trip(built):
    """get/set and serialize/deserialize an FMU state: replaying from it repeats the run."""
    _, md, unzipped, _ = built("chemostat_nmp")
    fmu = FmuController(md, unzipped)
    op = np.array([float(v.start) for v in md.modelVariables if v.causality == "input"])
    ys = [op * (1 + 0.02 * np.sin(0.1 * k)) for k in range(120)]
    for y in ys[:60]:
        fmu.step(y)
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    t0 = fmu.t
    first = [fmu.step(y) for y in ys[60:]]
    fmu.fmu.setFMUstate(state)
    fmu.t = t0
    again = [fmu.step(y) for y in ys[60:]]
    restored = fmu.fmu.deSerializeFMUstate(blob)
    fmu.fmu.setFMUstate(restored)
    fmu.t = t0
    third = [fmu.step(y) for y in ys[60:]]
    assert first == again == third
    fmu.fmu.freeFMUstate(state)
    fmu.fmu.freeFMUstate(restored)
    from fmpy.fmi1 import FMICallException
    with pytest.raises(FMICallException):
        fmu.fmu.deSerializeFMUstate(blob[:-1] + bytes([blob[-1] ^ 1]) + b"x")
    fmu.close()


def test_export_is_deterministic_and_escapes_the_title(tmp_path):
    text = (MODELS / "ex2_1_fopdt.yaml").read_text()
    text = text.replace("title:", 'title: "a <b> & \\"c\\" -- ]]>"  #', 1)
    text = text.replace("time_unit: min", 'time_unit: "a---b-"', 1)   # not a known unit
    path = tmp_path / "ex2_1_fopdt.yaml"
    path.write_text(text)
    a = export_fmu(path, tmp_path / "a").read_bytes()
    b = export_fmu(path, tmp_path / "b").read_bytes()
    assert a == b
    fmu = tmp_path / "a" / "ex2_1_fopdt.fmu"
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.modelName == 'a <b> & "c" -- ]]>'
    assert md.description.endswith("time unit: a---b-)")
    import xml.dom.minidom
    with zipfile.ZipFile(fmu) as zf:                      # well-formed, comments included
        xml.dom.minidom.parseString(zf.read("modelDescription.xml"))


def test_a_state_named_like_an_fmu_variable_is_refused(tmp_path):
    from smcgen.errors import ModelError
    text = (MODELS / "ch3_cstr.yaml").read_text()
    path = tmp_path / "ch3_cstr.yaml"
    path.write_text(text.replace("x1", "status"))
    with pytest.raises(ModelError, match="two variables named 'status'"):
        export_fmu(path, tmp_path / "out")
    assert not (tmp_path / "out" / "ch3_cstr.fmu").exists()


DRIVER = textwrap.dedent("""\
    #include <stdarg.h>
    #include <stdio.h>
    #include <stdlib.h>
    #include <string.h>
    typedef void *C;
    typedef struct {
        void (*logger)(void *, const char *, int, const char *, const char *, ...);
        void *(*alloc)(size_t, size_t);
        void (*release)(void *);
        void (*finished)(void *, int);
        void *env;
    } Callbacks;
    C fmi2Instantiate(const char *, int, const char *, const char *, const Callbacks *, int,
                      int);
    void fmi2FreeInstance(C);
    int fmi2SetupExperiment(C, int, double, double, int, double);
    int fmi2EnterInitializationMode(C);
    int fmi2ExitInitializationMode(C);
    int fmi2SetReal(C, const unsigned *, size_t, const double *);
    int fmi2GetReal(C, const unsigned *, size_t, double *);
    int fmi2GetInteger(C, const unsigned *, size_t, int *);
    int fmi2DoStep(C, double, double, int);
    int fmi2GetFMUstate(C, void **);
    int fmi2SetFMUstate(C, void *);
    int fmi2FreeFMUstate(C, void **);
    int fmi2SerializedFMUstateSize(C, void *, size_t *);
    int fmi2SerializeFMUstate(C, void *, char *, size_t);
    int fmi2DeSerializeFMUstate(C, const char *, size_t, void **);
    int fmi2Terminate(C);
    int fmi2Reset(C);
    static void logger(void *e, const char *n, int s, const char *c, const char *m, ...) {
        (void)e; (void)n; (void)s; (void)c; (void)m;
    }
    int main(int argc, char **argv) {
        Callbacks cb = {logger, calloc, free, NULL, NULL};
        unsigned in[2] = {0, 1}, out = 2, sp = 3, st = 0;
        double y[2], u, r = 352.0, h = %(h)s;
        int k, status, bad = 0;
        void *s1 = NULL, *s2 = NULL;
        size_t n;
        char *blob;
        C c = fmi2Instantiate("asan", 1, argv[1], "", &cb, 0, 1);
        (void)argc;
        if (c == NULL) return 2;
        if (fmi2Instantiate("x", 1, "{wrong}", "", &cb, 0, 0) != NULL) return 3;
        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        for (k = 0; k < 400; ++k) {
            y[0] = 0.5 + 0.01 * (k %% 7); y[1] = 350.0 + 0.3 * (k %% 11);
            if (k == 100) fmi2SetReal(c, &sp, 1, &r);
            if (k == 150) { double far = 1e300; bad |= fmi2SetReal(c, &sp, 1, &far) == 0; }
            if (k == 200) { y[0] = 0.0 / 0.0; }
            if (k == 250) bad |= fmi2DoStep(c, 0.0, 3.0 * h, 0) == 0;
            fmi2SetReal(c, in, 2, y);
            if (fmi2DoStep(c, k * h, h, 0) != 0) return 4;
            fmi2GetReal(c, &out, 1, &u);
            fmi2GetInteger(c, &st, 1, &status);
            printf("%%.17g %%d\\n", u, status);
        }
        fmi2GetFMUstate(c, &s1);
        fmi2SerializedFMUstateSize(c, s1, &n);
        blob = malloc(n);
        fmi2SerializeFMUstate(c, s1, blob, n);
        fmi2DeSerializeFMUstate(c, blob, n, &s2);
        bad |= fmi2DeSerializeFMUstate(c, blob, n - 1, &s2) == 0;
        fmi2SetFMUstate(c, s2);
        fmi2FreeFMUstate(c, &s1);
        fmi2FreeFMUstate(c, &s2);
        free(blob);
        bad |= fmi2Terminate(c) != 0;
        bad |= fmi2Reset(c) != 0;
        bad |= fmi2Terminate(c) == 0;        /* not initialized after the reset */
        fmi2FreeInstance(c);
        return bad ? 5 : 0;
    }
    """)


@pytest.mark.parametrize("opt", ["-O0", "-O2"])
def test_wrapper_under_sanitizers(built, tmp_path, opt):
    fmu, md, unzipped, _ = built("cstr_unstable")
    src = f"{unzipped}/sources"
    (tmp_path / "driver.c").write_text(DRIVER % {"h": md.defaultExperiment.stepSize})
    exe = tmp_path / "driver"
    cmd = [CC, "-std=c99", opt, "-Wall", "-Wextra", "-Werror", "-pedantic",
           "-Wno-unused-parameter", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
           "-g", "-I", src, f"{src}/cstr_unstable.c", f"{src}/fmi2_cstr_unstable.c",
           str(tmp_path / "driver.c"), "-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    run = subprocess.run([str(exe), md.guid], capture_output=True, text=True, timeout=120,
                         env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS":
                              "print_stacktrace=1:halt_on_error=1"})
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.split("\n")
    assert len([s for s in lines if s]) == 400
    assert int(lines[200].split()[1]) & Status.BAD_MEASUREMENT      # the NaN was flagged


def test_cli_writes_the_fmu_and_refuses_a_model_without_controller(tmp_path, capsys):
    from smcgen.cli import main
    assert main(["fmu", str(MODELS / "ex2_1_fopdt.yaml"), "-o", str(tmp_path)]) == 0
    assert validate_fmu(str(tmp_path / "ex2_1_fopdt.fmu")) == []
    bare = tmp_path / "bare.yaml"
    bare.write_text("smcgen: 1\nname: bare\ntransfer_function: {K: 1.0, tau: 2.0, theta: 0.5}\n")
    assert main(["fmu", str(bare), "-o", str(tmp_path / "b")]) == 2
    assert "controller" in capsys.readouterr().err
    assert not (tmp_path / "b" / "bare.fmu").exists()


@pytest.mark.parametrize("unit,step", [("mins", 6.0), ("Hours", 360.0), ("ms", 1e-4),
                                       ("batch", 0.1)])
def test_time_units_in_seconds_or_warned(tmp_path, capsys, unit, step):
    """ex2_1 samples every 0.1 time units: the FMI step is 0.1 × the unit in seconds, or
    0.1 in the model's own unit with a warning when smcgen does not know the unit."""
    from smcgen.cli import main
    path = tmp_path / "ex2_1_fopdt.yaml"
    path.write_text((MODELS / "ex2_1_fopdt.yaml").read_text()
                    .replace("time_unit: min", f"time_unit: {unit}", 1))
    assert main(["fmu", str(path), "-o", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    md = read_model_description(str(tmp_path / "o" / "ex2_1_fopdt.fmu"))
    assert float(md.defaultExperiment.stepSize) == pytest.approx(step, rel=1e-12)
    assert ("not a unit of time" in err) == (unit == "batch")


def test_an_output_folder_under_a_file_is_a_usage_error(tmp_path, capsys):
    from smcgen.cli import main
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert main(["fmu", str(MODELS / "ex2_1_fopdt.yaml"), "-o",
                 str(blocker / "sub" / "deeper")]) == 2
    assert "is a file" in capsys.readouterr().err
