"""A scenario runner already built for the model is loaded without any symbolic work.

``compile_runner`` compared the runner's stamp (``HASH SHA256``) with the bare model hash,
which never matched: every call, every Monte-Carlo worker's start among them, synthesized
the law again (~0.3 s on ch3) before ``build_runner`` found the runner current. Now the
stamp is read as ``build_runner`` writes it; a library changed after its build is rebuilt.
"""
from __future__ import annotations

import os

from conftest import MODELS

import smcgen.scenario.run as run_mod
from smcgen.model import load_model
from smcgen.runtime.build import cached_runner


def test_a_built_runner_is_reused_without_synthesis(tmp_path, monkeypatch):
    model = load_model(MODELS / "ch3_cstr.yaml")
    ctrl, _ = run_mod.compile_runner(model, tmp_path)
    mh = ctrl.manifest["model_hash"]
    assert cached_runner(tmp_path, model.name, mh) is not None

    def refuse(*args, **kwargs):
        raise AssertionError("synthesized although the runner is current")

    monkeypatch.setattr(run_mod, "synthesize", refuse)
    run_mod.compile_runner(model, tmp_path)          # no synthesis: the cache hit


def test_a_changed_runner_library_is_not_reused(tmp_path):
    model = load_model(MODELS / "ch3_cstr.yaml")
    ctrl, _ = run_mod.compile_runner(model, tmp_path)
    mh = ctrl.manifest["model_hash"]
    lib = tmp_path / f"lib{model.name}_sim.so"
    changed = lib.with_name(lib.name + ".new")     # replaced, as a build does: the old
    changed.write_bytes(lib.read_bytes() + b"\0")  # file stays mapped in this process
    os.replace(changed, lib)
    assert cached_runner(tmp_path, model.name, mh) is None
    assert cached_runner(tmp_path, model.name, "another hash") is None
    _, runner = run_mod.compile_runner(model, tmp_path)   # rebuilt, and it runs
    assert cached_runner(tmp_path, model.name, mh) == lib
    assert runner is not None
