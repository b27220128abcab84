"""Parallel and distributed Monte Carlo (docs/montecarlo.md): draw k depends only on
(seed, k), so every per-sample array and the summary are the same bit for bit in one
process, over local worker processes and on a Dask cluster."""
from __future__ import annotations

import json
import pickle

import numpy as np
import pytest
from conftest import MODELS

from smcgen.cli import main
from smcgen.errors import ModelError
from smcgen.pipeline import load_model
from smcgen.scenario.montecarlo import MonteCarloSpec, chunk_setup, draw_samples, run_montecarlo
from smcgen.scenario.parallel import chunked, payload_bytes

SPEC = MonteCarloSpec(samples=16, seed=7)


@pytest.fixture(scope="module")
def ch3():
    return load_model(MODELS / "ch3_cstr.yaml")


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return tmp_path_factory.mktemp("pmc-build")


@pytest.fixture(scope="module")
def serial(ch3, build):
    return run_montecarlo(ch3, "nominal", SPEC, build, workers=1)


def assert_same(a, b):
    """Bit-identical: every per-sample array, the baselines and the summary."""
    assert a.summary == b.summary
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    assert np.array_equal(a.draws, b.draws)
    for key in a.metrics:
        assert np.array_equal(a.metrics[key], b.metrics[key], equal_nan=True), key
    assert np.array_equal(a.settled, b.settled) and np.array_equal(a.diverged, b.diverged)
    assert np.array_equal(a.flags, b.flags)
    assert np.array_equal(a.y, b.y, equal_nan=True)
    assert np.array_equal(a.y_nominal, b.y_nominal) and np.array_equal(a.t, b.t)
    assert list(a.baselines) == list(b.baselines)
    for label, s in a.baselines.items():
        for key in s["metrics"]:
            assert np.array_equal(s["metrics"][key], b.baselines[label]["metrics"][key],
                                  equal_nan=True)


def test_two_worker_processes_give_the_one_process_result(ch3, build, serial):
    done = []
    par = run_montecarlo(ch3, "nominal", SPEC, build, workers=2, progress=done.append)
    assert par.execution["workers"] == 2 and par.execution["chunks"] > 1
    assert serial.execution == {"workers": 1, "scheduler": None, "chunks": 1}
    assert_same(serial, par)
    assert done == sorted(done) and done[-1] == SPEC.samples     # per chunk, number done


def test_a_draw_depends_only_on_the_seed_and_its_index(ch3, build, serial):
    half = run_montecarlo(ch3, "nominal", MonteCarloSpec(samples=8, seed=7), build,
                          workers=1)
    assert np.array_equal(half.draws, serial.draws[:8])
    assert np.array_equal(half.metrics["iae"], serial.metrics["iae"][:8])
    assert np.array_equal(half.y, serial.y[:8])
    # the same as NumPy's SeedSequence(seed).spawn(n)[k], whatever the chunks
    kids = np.random.SeedSequence(7).spawn(16)
    lo, hi = np.array([0.1]), np.array([0.3])
    expect = [lo + (hi - lo) * np.random.default_rng(kids[k]).random(1) for k in range(16)]
    assert np.array_equal(serial.draws, np.array(expect))
    parts = [draw_samples(7, c, lo, hi)[0] for c in chunked(range(16), 5)]
    assert np.array_equal(np.vstack(parts), serial.draws)


def test_noise_seeds_come_from_each_draw(ch3, build):
    """Measurement noise: its seed too is per draw (child k), identical for any K."""
    from dataclasses import replace
    from types import MappingProxyType
    sc = {**ch3.scenarios["nominal"], "measurement": {"noise_std": 0.002, "seed": 1}}
    model = replace(ch3, scenarios=MappingProxyType({**ch3.scenarios, "noisy": sc}))
    spec = MonteCarloSpec(samples=6, seed=2)
    a = run_montecarlo(model, "noisy", spec, build, workers=1)
    b = run_montecarlo(model, "noisy", spec, build, workers=2)
    assert_same(a, b)
    clean = run_montecarlo(ch3, "nominal", spec, build, workers=1)
    assert np.array_equal(a.draws, clean.draws)          # the noise seed is drawn after
    assert not np.array_equal(a.metrics["tv_u"], clean.metrics["tv_u"])


def test_baselines_run_in_the_workers(build):
    model = load_model(MODELS / "ex2_1_fopdt.yaml")
    spec = MonteCarloSpec(samples=6, seed=3, compare=True)
    a = run_montecarlo(model, "nominal", spec, build, workers=1)
    b = run_montecarlo(model, "nominal", spec, build, workers=2)
    assert list(b.baselines) == ["camacho_2000"]
    assert_same(a, b)


def test_a_worker_without_the_build_folder_compiles_its_own(ch3, build, tmp_path):
    """A cluster worker on another machine: the run's build folder is not there."""
    payload = payload_bytes((ch3, "nominal", SPEC, str(tmp_path / "not-here"),
                             np.arange(10)))
    plan, idx, seed = chunk_setup(payload, tmp_path / "worker")
    assert (tmp_path / "worker" / "smcgen-build").is_dir()
    assert not (tmp_path / "not-here").exists()
    assert seed == 7 and list(idx) == list(range(10)) and plan.names == ("e_f",)


def test_the_payload_keeps_a_model_changed_in_memory(ch3):
    from dataclasses import replace
    from types import MappingProxyType
    sc = {**ch3.scenarios["nominal"], "horizon": 3.0}
    model = replace(ch3, scenarios=MappingProxyType({**ch3.scenarios, "short": sc}))
    back = pickle.loads(payload_bytes(model))
    assert back == model and isinstance(back.scenarios, MappingProxyType)


def test_workers_must_be_whole_and_not_with_a_scheduler(ch3, build):
    with pytest.raises(ModelError, match="workers = 0"):
        run_montecarlo(ch3, "nominal", SPEC, build, workers=0)
    with pytest.raises(ModelError, match="not both"):
        run_montecarlo(ch3, "nominal", SPEC, build, workers=2, scheduler="tcp://x:1")


def test_a_dask_cluster_gives_the_one_process_result(ch3, build, serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        done = []
        res = run_montecarlo(ch3, "nominal", SPEC, build, progress=done.append,
                             scheduler=cluster.scheduler_address)
    assert res.execution["scheduler"] == cluster.scheduler_address
    assert done[-1] == SPEC.samples
    assert_same(serial, res)


def test_cli_workers_give_the_same_json(tmp_path, capsys):
    outs = []
    for k in ("1", "2"):
        rc = main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "6",
                   "--workers", k, "--json", "--no-progress", "--out", str(tmp_path / k)])
        assert rc == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    assert (tmp_path / "1" / "montecarlo.json").read_text() == \
        (tmp_path / "2" / "montecarlo.json").read_text()
    assert (tmp_path / "1" / "samples.csv").read_text() == \
        (tmp_path / "2" / "samples.csv").read_text()


def test_cli_unreachable_scheduler_is_exit_2(tmp_path, capsys):
    pytest.importorskip("distributed")
    rc = main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "2",
               "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no Dask scheduler answered at tcp://127.0.0.1:9" in err and "\n" == err[-1]
    assert not (tmp_path / "montecarlo.json").exists()


def test_cli_scheduler_without_dask_is_exit_2(tmp_path, capsys, monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "distributed", None)     # as if not installed
    rc = main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "2",
               "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path)])
    assert rc == 2
    assert "pip install 'smcgen[distributed]'" in capsys.readouterr().err


def test_cli_workers_and_scheduler_are_exclusive(capsys):
    with pytest.raises(SystemExit) as e:
        main(["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--workers", "2",
              "--scheduler", "tcp://127.0.0.1:9"])
    assert e.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_a_malformed_scheduler_address_is_a_usage_error_at_once(capsys):
    """``--scheduler x`` is refused before any connection attempt (no 5 s wait, no
    traceback from a half-built client), by montecarlo and tune alike, exit 2."""
    from smcgen.cli import main
    for argv in (["montecarlo", str(MODELS / "ch3_cstr.yaml"), "--samples", "2",
                  "--scheduler", "x"],
                 ["tune", str(MODELS / "ch3_cstr.yaml"), "--samples", "2", "--max-evals", "1",
                  "--scheduler", "x"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "not a scheduler address" in err and err.count("\n") == 1
