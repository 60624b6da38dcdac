"""Where episodes run: in this process, in a local process pool, or on Ray.

Each executor takes episode specs and yields ``(spec, record)`` or ``(spec, exception)`` as
episodes finish, in any order; the driver (:func:`logmppi_gym.evaluation.runner.run_specs`)
writes records as they arrive and retries failures. One episode is one task everywhere, so a
crashed worker loses only the episodes it was running.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from logmppi_gym.evaluation.provenance import code_version

BACKENDS = ("serial", "process", "ray")

Outcome = tuple[Any, Any]  # (spec, record dict or the exception the episode raised)


# What torch (through OpenMP or MKL) and numba read for their thread counts when they load.
_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def set_thread_counts(threads: int) -> None:
    """Set torch's and numba's thread counts in this process (importing both)."""
    import numba
    import torch

    torch.set_num_threads(threads)
    try:
        numba.set_num_threads(threads)
    except ValueError:  # more than numba's pool was started with
        pass


def init_worker(threads: int) -> None:
    """Start a worker process: ``threads`` for torch and numba (and note the code version it
    runs). Neither is imported here, so that a worker whose episodes need neither starts
    quickly: the environment variables give a library its count when it loads, and one loaded
    already is set directly."""
    code_version()  # as the code is when the worker starts, which is the code it runs
    for var in _THREAD_VARS:
        os.environ[var] = str(threads)
    if "torch" in sys.modules or "numba" in sys.modules:
        set_thread_counts(threads)


def run_serial(specs: Sequence[Any], fn: Callable[[Any], dict], **_: Any) -> Iterator[Outcome]:
    """Every episode in this process, one after the other."""
    for spec in specs:
        try:
            yield spec, fn(spec)
        except Exception as exc:  # reported by the driver, the others go on
            yield spec, exc


def run_process_pool(specs: Sequence[Any], fn: Callable[[Any], dict], workers: int,
                     threads: int, **_: Any) -> Iterator[Outcome]:  # fmt: skip
    """``workers`` processes, at most one episode each at a time. A worker that dies (killed,
    out of memory) breaks the pool: the episodes it and the others were running come back as
    failures (the driver retries them) and a fresh pool takes the rest of the queue."""
    # "spawn": forked children inherit the parent's OpenMP thread pools, which then crawl.
    ctx = multiprocessing.get_context("spawn")
    queue = list(specs)[::-1]
    while queue:
        with ProcessPoolExecutor(workers, mp_context=ctx, initializer=init_worker,
                                 initargs=(threads,)) as pool:  # fmt: skip
            running = {}
            broken = False
            while (queue or running) and not broken:
                while queue and len(running) < workers:
                    try:
                        fut = pool.submit(fn, queue[-1])
                    except BrokenProcessPool:  # a worker died since the last wait
                        broken = True
                        break
                    running[fut] = queue.pop()
                if not running:
                    break
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    spec = running.pop(fut)
                    try:
                        yield spec, fut.result()
                    except BrokenProcessPool as exc:
                        broken = True
                        yield spec, exc
                    except Exception as exc:
                        yield spec, exc
            # A broken pool fails every future it still holds; one that finished first keeps
            # its record.
            for fut, spec in running.items():
                try:
                    yield spec, fut.result()
                except Exception as exc:
                    yield spec, exc


def _in_ray_worker(fn: Callable[[Any], dict], threads: int, spec: Any) -> dict:
    init_worker(threads)
    return fn(spec)


def run_ray(specs: Sequence[Any], fn: Callable[[Any], dict], workers: int, threads: int,
            address: str | None = None, **_: Any) -> Iterator[Outcome]:  # fmt: skip
    """Ray tasks of ``threads`` CPUs each, at most ``workers`` in flight (on a cluster joined
    with ``address``, or a local Ray started here). Ray does not retry: the driver does."""
    try:
        import ray
    except ImportError:
        raise ImportError("backend 'ray' needs Ray: pip install 'logmppi-gym[ray]'") from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)  # fmt: skip
    task = ray.remote(num_cpus=threads, max_retries=0)(_in_ray_worker)
    queue = list(specs)[::-1]
    running: dict[Any, Any] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                spec = queue.pop()
                running[task.remote(fn, threads, spec)] = spec
            (ref,), _ = ray.wait(list(running), num_returns=1)
            spec = running.pop(ref)
            try:
                yield spec, ray.get(ref)
            except Exception as exc:  # ray.exceptions.RayTaskError wraps the episode's error
                yield spec, getattr(exc, "cause", None) or exc
    finally:
        for ref in running:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


EXECUTORS: dict[str, Callable[..., Iterable[Outcome]]] = {
    "serial": run_serial,
    "process": run_process_pool,
    "ray": run_ray,
}
