"""Chunks of independent work over local worker processes or a Dask distributed cluster.

In: a ``setup(payload, local_dir)`` function run once per worker process, a
``work(state, chunk)`` function run per chunk, a picklable ``payload`` and the items.
Out: ``(chunk, result)`` pairs, in the order of the items whatever order they finished
in; the items are cut into chunks of :func:`default_chunk` for the number of workers.

This module knows nothing about what is computed; :mod:`smcgen.scenario.montecarlo`
gives it the draws of a run (docs/montecarlo.md). ``setup`` and ``work`` must be
module-level functions (they travel by reference, so every worker must have the same
smcgen installed). Local workers are separate processes started by ``forkserver`` (or
``spawn`` where there is none): a ctypes library is never inherited half-initialised
through ``fork``, and each worker loads its own. On a Dask cluster the payload is sent to
every worker once (``scatter``) and ``setup``'s state is kept per worker process, keyed
by the payload's digest.
"""
from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable, Sequence

from smcgen.errors import SmcgenError

__all__ = ["ClusterError", "available_cores", "chunked", "connect", "default_chunk",
           "map_chunks", "payload_bytes", "read_only", "CONNECT_TIMEOUT"]

#: Seconds to wait for a Dask scheduler before giving up (``ClusterError``).
CONNECT_TIMEOUT = 5.0

# per worker process: payload digest -> setup's state (one entry: a worker serves one run
# at a time; the next run's payload replaces it)
_STATE: dict = {}


class ClusterError(SmcgenError):
    """The Dask cluster cannot be used: ``distributed`` is not installed, or the scheduler
    does not answer (the CLI exits 2)."""


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                     # macOS, Windows: no affinity call
        return max(1, os.cpu_count() or 1)


def chunked(indices: Sequence[int], size: int) -> list:
    """``indices`` cut into consecutive chunks of at most ``size``."""
    size = max(1, int(size))
    return [list(indices[i:i + size]) for i in range(0, len(indices), size)]


def read_only(mapping: dict):
    """A read-only view of ``mapping`` (what :func:`payload_bytes` turns a view back into)."""
    from types import MappingProxyType
    return MappingProxyType(mapping)


def payload_bytes(obj) -> bytes:
    """``obj`` pickled, read-only mappings included (frozen smcgen data such as a
    :class:`~smcgen.ir.ProcessModel` holds ``MappingProxyType``, which pickle refuses).

    Examples
    --------
    >>> import pickle
    >>> from types import MappingProxyType
    >>> pickle.loads(payload_bytes({"a": MappingProxyType({"b": 1})}))["a"]["b"]
    1
    """
    import io
    import pickle
    from types import MappingProxyType

    class _Pickler(pickle.Pickler):
        def reducer_override(self, o):
            if type(o) is MappingProxyType:
                return read_only, (dict(o),)
            return NotImplemented

    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


def _state_of(setup, payload, key, local_dir):
    if key not in _STATE:
        _STATE.clear()
        _STATE[key] = setup(payload, local_dir)
    return _STATE[key]


def _init_local(setup, payload, key):
    _state_of(setup, payload, key, None)


def _run_local(work, key, chunk):
    return work(_STATE[key], chunk)


def _run_dask(setup, work, payload, key, chunk):
    from pathlib import Path

    from distributed import get_worker
    local = Path(get_worker().local_directory)
    return work(_state_of(setup, payload, key, local), chunk)


def map_chunks(setup: Callable, work: Callable, payload: bytes, items: Sequence, *,
               workers: int = 1, client=None, local_state=None,
               progress: Callable | None = None) -> list:
    """``[(c, work(setup(payload, local_dir), c)) for c in chunks of items]``, spread
    over processes.

    Parameters
    ----------
    setup, work : callable
        Module-level functions; ``setup``'s state is built once per worker process.
        ``local_dir`` is None for a local worker and the Dask worker's own folder on a
        cluster.
    payload : bytes
        What ``setup`` needs, sent once per worker.
    items : sequence
        Picklable items (indices), cut into consecutive chunks (lists).
    workers : int, default 1
        Local processes (ignored with ``client``); 1 runs in this process.
    local_state : optional
        ``setup``'s state already built in this process. Then this process is one of the
        ``workers``: it starts on the last chunks at once while ``workers - 1`` worker
        processes start (about a second each) and take the first ones, so that no core
        waits for a worker to start.
    client : distributed.Client, optional
        A client of a Dask cluster (:func:`connect`): run the chunks on its workers.
    progress : callable, optional
        Called with the number of items (``len`` of the chunks) finished so far.

    Raises
    ------
    ClusterError
        The cluster has no worker.

    Examples
    --------
    >>> from smcgen.scenario.parallel import chunked, map_chunks
    >>> chunked(range(5), 2)
    [[0, 1], [2, 3], [4]]
    """
    key = hashlib.sha256(payload).hexdigest()
    if client is not None:
        return _map_dask(setup, work, payload, key, items, client, progress)
    chunks = chunked(items, default_chunk(len(items), workers))
    if workers <= 1 or len(chunks) <= 1:
        state = local_state if local_state is not None else _state_of(setup, payload,
                                                                       key, None)
        out, done = [], 0
        for c in chunks:
            out.append((c, work(state, c)))
            done += len(c)
            if progress is not None:
                progress(done)
        return out
    return _map_local(setup, work, payload, key, chunks, workers, local_state, progress)


def _context():
    import multiprocessing as mp
    methods = mp.get_all_start_methods()
    return mp.get_context("forkserver" if "forkserver" in methods else "spawn")


def _map_local(setup, work, payload, key, chunks, workers, local_state, progress):
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    out: list = [None] * len(chunks)
    done = 0
    pool = workers - 1 if local_state is not None else workers
    ex = ProcessPoolExecutor(max_workers=min(pool, len(chunks)), mp_context=_context(),
                             initializer=_init_local, initargs=(setup, payload, key))
    try:
        futures = [ex.submit(_run_local, work, key, c) for c in chunks]
        pending = {f: i for i, f in enumerate(futures)}
        back = len(futures) - 1 if local_state is not None else -1
        while pending:
            for f in [f for f in pending if f.done()]:
                i = pending.pop(f)
                out[i] = (chunks[i], f.result())
                done += len(chunks[i])
                if progress is not None:
                    progress(done)
            # this process takes the last chunk no worker has started; the pool takes
            # chunks first to last, so once one has started, all before it have too
            if back >= 0 and futures[back].cancel():
                i = back
                back -= 1
                pending.pop(futures[i])
                out[i] = (chunks[i], work(local_state, chunks[i]))
                done += len(chunks[i])
                if progress is not None:
                    progress(done)
                continue
            back = -1
            if pending:
                wait(pending, return_when=FIRST_COMPLETED)
    finally:
        # on an error or Ctrl-C: drop the chunks not started, do not wait for them
        ex.shutdown(wait=True, cancel_futures=True)
    return out


def connect(scheduler: str):
    """A ``distributed.Client`` of the scheduler at ``scheduler`` (:class:`ClusterError` if
    ``distributed`` is missing or nothing answers within :data:`CONNECT_TIMEOUT` s)."""
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError("--scheduler needs Dask distributed, which is not installed; "
                           "install it with: pip install 'smcgen[distributed]'") from None
    import re
    if not re.fullmatch(r"(?:[a-z]+://)?[^\s/:]+:\d{1,5}", scheduler):
        raise ClusterError(f"--scheduler {scheduler!r} is not a scheduler address; give "
                           "HOST:PORT or tcp://HOST:PORT (e.g. tcp://10.0.0.5:8786)")
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"no Dask scheduler answered at {scheduler} within "
                           f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc}); start one "
                           "with 'dask scheduler' and workers with 'dask worker "
                           "tcp://HOST:8786' (docs/montecarlo.md)") from None


def _map_dask(setup, work, payload, key, items, client, progress):
    from distributed import as_completed
    if not client.scheduler_info().get("workers"):
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT * 6)
        except TimeoutError:
            raise ClusterError(f"the Dask scheduler at {client.scheduler.address} has no "
                               "worker; start one with 'dask worker ADDRESS'") from None
    n_workers = len(client.scheduler_info().get("workers", ())) or 1
    chunks = chunked(items, default_chunk(len(items), n_workers))
    data = client.scatter(payload, broadcast=True, hash=False)
    futures = [client.submit(_run_dask, setup, work, data, key, c, pure=False)
               for c in chunks]
    index = {f.key: i for i, f in enumerate(futures)}
    out: list = [None] * len(chunks)
    done = 0
    try:
        for f in as_completed(futures, loop=client.loop):
            i = index[f.key]
            out[i] = (chunks[i], f.result())
            done += len(chunks[i])
            if progress is not None:
                progress(done)
    finally:
        client.cancel(futures)       # an error or Ctrl-C: the cluster stops the rest
    return out


def default_chunk(samples: int, workers: int) -> int:
    """Chunk size: about sixteen chunks per worker (balance at the end, progress), at most
    128 items."""
    return max(1, min(128, math.ceil(samples / (16 * max(1, workers)))))
