"""Where an evaluation's (or a sweep's) jobs run: this process, a process pool or Ray.

``open_backend(name, workers, address)`` is a context manager giving a ``Backend``; its
``map_unordered(function, keyed_jobs)`` yields ``(key, function(job))`` for each
``(key, job)`` as the jobs finish, in any order. Leaving the ``with`` block (the end, an
error, Ctrl-C) stops the jobs still running. The callers keep each finished job as it
comes (``evaluation.runner``'s partial file), so every backend resumes the same way.

"pool": ``workers`` spawn processes (one job in this process at a time when
``workers`` is 1). "ray": Ray tasks (``ray.remote(function)``, consumed with
``ray.wait``) on a local Ray of ``workers`` CPUs, or on the running cluster at
``address`` (``ray start --head``; "auto" finds the one on this machine). Ray is the
optional extra ``[distributed]``.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
from typing import Callable, Iterable, Iterator

BACKENDS = ("pool", "ray")
RAY_INSTALL = 'pip install -e ".[distributed]"'
WAIT_SECONDS = 1.0  # the longest Ray waits for a task before this process handles its signals


class Backend:
    """``map_unordered(function, keyed_jobs)``: yields ``(key, function(job))`` as each job
    finishes; ``function`` must be importable (a module-level function) for the spawn
    pool and Ray's workers."""

    def map_unordered(self, function: Callable, keyed_jobs: Iterable[tuple]) -> Iterator[tuple]:
        raise NotImplementedError


class InProcess(Backend):
    """Each job in this process, in the given order."""

    def map_unordered(self, function, keyed_jobs):
        for key, job in keyed_jobs:
            yield key, function(job)


class ProcessPool(Backend):
    """``pool``, a spawn ``multiprocessing.Pool``: spawn, not fork, because the caller may
    already run Meshcat's and torch's threads."""

    def __init__(self, pool):
        self.pool = pool

    def map_unordered(self, function, keyed_jobs):
        yield from self.pool.imap_unordered(_call_keyed, [(function, key, job) for key, job in keyed_jobs])


class RayTasks(Backend):
    """Each job a Ray task of one CPU on the Ray that this process is connected to."""

    def __init__(self, ray):
        self.ray = ray

    def map_unordered(self, function, keyed_jobs):
        remote = self.ray.remote(function)
        keys = {}
        for key, job in keyed_jobs:
            keys[remote.remote(job)] = key
        pending = list(keys)
        try:
            while pending:
                # a timeout, so that this thread handles Ctrl-C and SIGTERM while the tasks run
                ready, pending = self.ray.wait(pending, num_returns=1, timeout=WAIT_SECONDS)
                for ref in ready:
                    yield keys[ref], self.ray.get(ref)
        finally:
            if self.ray.is_initialized():  # not yet disconnected (which stops the tasks anyway)
                for ref in pending:
                    self.ray.cancel(ref, force=True)


def _call_keyed(function_key_job: tuple) -> tuple:
    function, key, job = function_key_job
    return key, function(job)


def import_ray():
    """The ``ray`` module; ImportError naming the extra to install when it is missing."""
    try:
        import ray
    except ImportError:
        raise ImportError(f"--backend ray needs Ray, the optional extra [distributed]: {RAY_INSTALL}") from None
    return ray


def check_backend(name: str, address: str | None = None) -> None:
    """ValueError naming an unknown backend or an address without Ray; ImportError naming
    the extra when ``name`` is "ray" and Ray is not installed."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; expected one of {BACKENDS}")
    if address and name != "ray":
        raise ValueError("--address is the address of a Ray cluster: give it with --backend ray")
    if name == "ray":
        import_ray()


@contextlib.contextmanager
def open_backend(name: str = "pool", workers: int = 1, address: str | None = None) -> Iterator[Backend]:
    """The backend ``name`` (module docstring) for the duration of the block; the errors
    of ``check_backend``."""
    check_backend(name, address)
    if name == "ray":
        with _connected_ray(workers, address) as ray:
            yield RayTasks(ray)
    elif workers == 1:
        yield InProcess()
    else:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            yield ProcessPool(pool)


def set_ray_environment() -> None:
    """The environment of a Ray started from this process (unless set already): no usage
    statistics, and workers at the pool's priority (Ray's default niceness is 15: on a
    shared machine they would wait behind every other process)."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_worker_niceness", "0")


@contextlib.contextmanager
def _connected_ray(workers: int, address: str | None):
    """Ray, connected to the cluster at ``address`` or to a new local one of ``workers``
    CPUs (or to the Ray this process already runs); disconnected at the end if connected
    here."""
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    set_ray_environment()
    options = dict(include_dashboard=False, logging_level="warning", log_to_driver=False)
    on_sigterm = signal.getsignal(signal.SIGTERM)
    try:
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=workers, **options)
    except ConnectionError as error:
        raise ValueError(f"cannot connect to the Ray cluster at {address}: {error}") from None
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, on_sigterm)  # Ray's own handler aborts: SIGTERM unwinds as before
    try:
        yield ray
    finally:
        ray.shutdown()
