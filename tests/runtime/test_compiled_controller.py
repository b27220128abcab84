"""Generated C: strict build, symbols, determinism, equality with the reference, guards, cache."""
from __future__ import annotations

import ctypes
import math
import random
import shutil
import subprocess

import numpy as np
import pytest
from conftest import MODELS, TESTS

from smcgen.pipeline import compile as compile_model
from smcgen.pipeline import generate, load_model, synthesize
from smcgen.runtime import StaleLibraryError, build, load
from smcgen.runtime.loader import CompiledController
from smcgen.runtime.reference import (
    STATUS_A_GUARD,
    STATUS_BAD_MEASUREMENT,
    STATUS_SATURATED,
    ReferenceController,
)
from smcgen.schemes import Status

GUARD_MODEL = TESTS / "models" / "guard_test.yaml"


@pytest.fixture(scope="module")
def ch3(tmp_path_factory):
    model = load_model(MODELS / "ch3_cstr.yaml")
    law = synthesize(model)
    gen = generate(law)
    built = build(gen, tmp_path_factory.mktemp("ch3"))
    return model, law, gen, built


@pytest.fixture(scope="module")
def guard(tmp_path_factory):
    model = load_model(GUARD_MODEL)
    law = synthesize(model)
    built = build(generate(law), tmp_path_factory.mktemp("guard"))
    return model, law, built


def _nm(args, lib):
    return subprocess.run(["nm", *args, str(lib)], capture_output=True, text=True,
                          check=True).stdout


ALLOWED_UNDEFINED = {"exp", "log", "sqrt", "sin", "cos", "tan", "tanh", "pow", "fabs", "fmin",
                     "fmax", "__cxa_finalize", "_ITM_deregisterTMCloneTable",
                     "_ITM_registerTMCloneTable", "__gmon_start__"}


def test_symbols(ch3):
    _, _, _, built = ch3
    undefined = {line.split()[-1].split("@")[0] for line in _nm(["-u"], built.library).splitlines()
                 if line.strip()}
    assert undefined <= ALLOWED_UNDEFINED, undefined - ALLOWED_UNDEFINED
    for heap in ("malloc", "calloc", "realloc", "free"):
        assert heap not in undefined
    exported = {line.split()[-1] for line in _nm(["-D", "--defined-only"], built.library)
                .splitlines() if line.strip()}
    assert exported and all(s.startswith("ch3_cstr_") for s in exported), exported
    assert {"ch3_cstr_init", "ch3_cstr_step", "ch3_cstr_version"} <= exported
    # no global mutable state: no writable data symbols in the library's own code
    data = [line for line in _nm(["--defined-only"], built.library).splitlines()
            if line.split()[1:2] and line.split()[1] in "BbDd" and "ch3_cstr" in line]
    assert data == []


def test_strict_flags_build_the_sources_separately(ch3, tmp_path):
    _, _, gen, built = ch3
    cc = shutil.which("cc") or shutil.which("gcc")
    obj = tmp_path / "x.o"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                    str(built.directory / "ch3_cstr.c"), "-o", str(obj)], check=True)


def test_generation_is_deterministic(ch3):
    model, law, gen, _ = ch3
    again = generate(synthesize(load_model(MODELS / "ch3_cstr.yaml")))
    assert again.files == gen.files
    assert again.content_hash == gen.content_hash
    header = gen.files["ch3_cstr.h"].decode()
    for token in ("ch3_cstr_NY 2", "ch3_cstr_NU 1", "ch3_cstr_state", "y[0] = x1",
                  "ubuf[50]", "STATUS_A_GUARD"):
        assert token in header


def test_two_instances_are_independent(ch3):
    *_, built = ch3
    a, b = load(built), load(built)
    rng = np.random.default_rng(1)
    ys = 0.05 * rng.standard_normal((200, 2)) + [0.144, 0.886]
    ua = [a.step(y) for y in ys[:100]]
    b.step([0.5, 1.5])           # b has a different history
    b.reset()
    ub = [b.step(y) for y in ys[:100]]
    assert ua == ub               # bit-identical sequences for identical inputs
    ua2 = [a.step(y) for y in ys[100:]]
    b.reset()
    assert ua2 != [b.step(y) for y in ys[100:]]   # a kept its own state


def _close(a, b, rel=1e-12, scale=1.0):
    return abs(a - b) <= rel * max(abs(a), abs(b), scale)


def _set_state(c: CompiledController, ref: ReferenceController, rng, law):
    n = law.int_constants["NX"]
    xs = [rng.uniform(-0.1, 0.1) for _ in range(n)]
    xt = [rng.uniform(-0.1, 0.1) for _ in range(n)]
    buf = [rng.uniform(-5, 5) for _ in range(law.int_constants["NBUF"])]
    k = rng.uniform(0, 5)
    head = rng.randrange(law.int_constants["NBUF"])
    s = c._struct
    for i in range(n):
        s.xs[i], s.xt[i] = xs[i], xt[i]
    for i, v in enumerate(buf):
        s.ubuf[i] = v
    for i in range(n * law.int_constants["NBUF"]):
        s.xhist[i] = rng.uniform(-0.1, 0.1)
    s.k_hat[0], s.head = k, head
    ref.xs, ref.xt, ref.ubuf, ref.k_hat, ref.head = list(xs), list(xt), list(buf), k, head


@pytest.mark.parametrize("which", ["ch3", "guard"])
def test_compiled_step_equals_reference_at_random_states(which, ch3, guard):
    model, law, built = (ch3[0], ch3[1], ch3[3]) if which == "ch3" else guard
    c, ref = load(built), ReferenceController(law)
    rng = random.Random(3)
    op = [law.operating_point[s] for s in law.measured]
    for _ in range(10_000):
        _set_state(c, ref, rng, law)
        y = [v + rng.uniform(-0.3, 0.3) for v in op]
        u1, u2 = c.step(y), ref.step(y)
        assert _close(u1, u2), (u1, u2)
        assert c.status == ref.status
        st = c.state
        assert all(_close(a, b) for a, b in zip(st["xs"], ref.xs))
        # the next x~ comes from the x* history (set at random here, so not comparable):
        # the identity x~(t) = x*(t - θ~) is checked over consecutive steps below
        assert _close(float(st["k_hat"][0]), ref.k_hat)


@pytest.mark.parametrize("which", ["ch3", "guard"])
def test_compiled_step_equals_reference_over_consecutive_steps(which, ch3, guard):
    model, law, built = (ch3[0], ch3[1], ch3[3]) if which == "ch3" else guard
    c, ref = load(built), ReferenceController(law)
    rng = np.random.default_rng(5)
    op = np.array([law.operating_point[s] for s in law.measured])
    y = op + 0.2
    for _ in range(1000):
        y = 0.98 * y + 0.02 * op + 0.01 * rng.standard_normal(len(op))
        u1, u2 = c.step(y), ref.step(y)
        assert _close(u1, u2), (u1, u2)
        assert c.status == ref.status
    st = c.state
    for a, b in zip(st["xs"], ref.xs):
        assert _close(a, b, scale=1e-3)
    # the C reads x~ from its x* history, the reference integrates (3.20b) as printed
    assert any(abs(v) > 1e-3 for v in ref.xt)
    for a, b in zip(st["xt"], ref.xt):
        assert _close(a, b, scale=1e-3)
    assert _close(float(st["k_hat"][0]), ref.k_hat)
    assert list(st["ubuf"]) == pytest.approx(ref.ubuf, rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e308])
def test_bad_measurement_holds_the_last_command_and_recovers(bad, guard):
    _, law, built = guard
    c = load(built)
    good = [0.05, 0.0]
    u_prev = c.step(good)
    k_prev = float(c.state["k_hat"][0])
    u_bad = c.step([bad, 0.0])
    assert c.status & STATUS_BAD_MEASUREMENT
    assert u_bad == u_prev and math.isfinite(u_bad)
    lo, hi = law.constants["ULO"], law.constants["UHI"]
    assert lo <= u_bad <= hi
    assert float(c.state["k_hat"][0]) == k_prev           # no adaptation on a bad sample
    u_next = c.step(good)
    assert not c.status & STATUS_BAD_MEASUREMENT and math.isfinite(u_next)


def test_division_guard(guard):
    _, law, built = guard
    c = load(built)
    # a(x^) = 1 + x1 with x^ = x (predictor at rest): x1 = -1 makes a vanish
    u = c.step([-1.0 + 1e-9, 0.0])
    assert c.status & STATUS_A_GUARD
    assert math.isfinite(u) and law.constants["ULO"] <= u <= law.constants["UHI"]
    c.step([0.01, 0.0])
    assert not c.status & STATUS_A_GUARD


def test_saturation_flag(ch3):
    *_, built = ch3
    c = load(built)
    c.step([0.144 + 0.4, 0.886 + 2.0])       # large error: command beyond |u| <= 10
    assert c.status & STATUS_SATURATED
    assert Status.SATURATED in c.flags and Status.BAD_MEASUREMENT not in c.flags


def test_null_pointer_is_an_error_code(ch3):
    *_, built = ch3
    c = load(built)
    assert c.library.ch3_cstr_step(None, None, None) == -1
    assert c.library.ch3_cstr_init(None) == -1


def test_cache_hit_rebuild_and_foreign_library(tmp_path):
    src = (MODELS / "ch3_cstr.yaml").read_text()
    p = tmp_path / "m.yaml"
    p.write_text(src)
    out = tmp_path / "out"
    first = compile_model(p, out)
    lib = out / "libch3_cstr.so"
    stamp = lib.stat().st_mtime_ns
    again = compile_model(p, out)
    assert lib.stat().st_mtime_ns == stamp                 # reused, not rebuilt
    assert again.manifest["model_hash"] == first.manifest["model_hash"]
    p.write_text(src.replace("beta: 0.05", "beta: 0.04"))
    changed = compile_model(p, out)
    assert changed.manifest["model_hash"] != first.manifest["model_hash"]
    assert lib.stat().st_mtime_ns != stamp                 # rebuilt
    assert changed.manifest["settings"]["beta"] == 0.04
    # a library of another model under this model's name is not a cache hit (its SHA-256
    # differs from the manifest's) and is refused by the loader
    other = tmp_path / "other"
    g = compile_model(GUARD_MODEL, other)
    assert g.name == "guard_test"
    shutil.copyfile(other / "libguard_test.so", out / "libch3_cstr.so")
    from smcgen.runtime.build import BuiltLibrary, cached_build
    assert cached_build(out, "ch3_cstr", changed.manifest["model_hash"]) is None
    with pytest.raises(StaleLibraryError, match="SHA-256"):
        load(BuiltLibrary("ch3_cstr", out / "libch3_cstr.so", out, dict(changed.manifest),
                          True))
    # without the hash in the manifest, the version string still tells them apart
    legacy = {k: v for k, v in changed.manifest.items() if k != "library_sha256"}
    with pytest.raises(StaleLibraryError, match="not the library of model ch3_cstr"):
        load(BuiltLibrary("ch3_cstr", out / "libch3_cstr.so", out, legacy, True))
    assert compile_model(p, out).manifest["settings"]["beta"] == 0.04     # rebuilt


def test_state_view_is_read_only(ch3):
    *_, built = ch3
    c = load(built)
    with pytest.raises(ValueError):
        c.state["xs"][0] = 1.0
    assert ctypes.sizeof(c._struct) == c.library.ch3_cstr_state_size()


def test_build_error_carries_the_compiler_output(ch3, tmp_path):
    from dataclasses import replace

    from smcgen.errors import BuildError
    _, _, gen, _ = ch3
    broken = replace(gen, files={**gen.files, "ch3_cstr.c": b"int broken( {\n"})
    with pytest.raises(BuildError) as info:
        build(broken, tmp_path)
    msg = str(info.value)
    assert "error while executing command" in msg and "-Werror" in msg and "error" in msg
    assert not (tmp_path / "libch3_cstr.so").exists()          # nothing half-built
    assert not list(tmp_path.glob(".lib*"))


def test_output_confined_to_the_folder(ch3, tmp_path):
    from dataclasses import replace

    from smcgen.errors import BuildError
    _, _, gen, _ = ch3
    evil = replace(gen, files={"../escape.c": b"x"})
    with pytest.raises(BuildError, match="outside"):
        build(evil, tmp_path / "out")
    assert not (tmp_path / "escape.c").exists()


@pytest.mark.parametrize("bad", [[0.1], [0.1, 0.2, 0.3], 0.5, "ab"])
def test_step_with_the_wrong_measurements_is_a_clear_error(ch3, bad):
    c = load(ch3[3])
    with pytest.raises(ValueError, match=r"takes 2 measured value\(s\) \(x1, x2\)"):
        c.step(bad)
