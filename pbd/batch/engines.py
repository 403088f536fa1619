"""Execution engines: a local process pool (default) and Ray (the ``pbd[ray]`` extra).

Both call :func:`pbd.batch.store.run_item` on every pending item and give identical results for
the same spec and seeds: an item's result depends only on its input, parameters and seed.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from pbd.batch.orphans import exit_with_parent
from pbd.batch.spec import BatchItem
from pbd.batch.store import ItemResult, run_item
from pbd.errors import ConfigError

__all__ = ["ENGINES", "run_local", "run_ray"]

OnResult = Callable[[ItemResult], None]


def _died(item: BatchItem, why: str) -> ItemResult:
    return {"item": item.item, "status": "failed", "error": why, "input": item.input, "params": item.flat_params()}


def _run_item_task(item: BatchItem, out_dir: str, runner: str) -> ItemResult:
    """:func:`run_item` with every argument given (a Ray task's signature)."""
    return run_item(item, out_dir, runner)


def run_local(items: Sequence[BatchItem], out_dir: str, runner: str, *, workers: int, on_result: OnResult) -> None:
    """Run items in a pool of ``workers`` processes (spawned, one thread each).

    Workers exit when the coordinator dies (:func:`pbd.batch.orphans.exit_with_parent`), so a
    ``kill -9`` of ``pbd batch`` leaves no process behind. A worker that dies (killed, segfault)
    breaks the pool: the pool is rebuilt and the items it was running are retried once; a second
    death records them as failed.
    """
    ctx = multiprocessing.get_context("spawn")
    pending = list(items)
    retried: set[str] = set()
    while pending:
        pool = ProcessPoolExecutor(
            max_workers=max(1, workers), mp_context=ctx, initializer=exit_with_parent, initargs=(os.getpid(),)
        )
        futures: dict[Future[ItemResult], BatchItem] = {}
        broken: list[BatchItem] = []
        try:
            for it in pending:
                futures[pool.submit(run_item, it, out_dir, runner)] = it
            pending = []
            not_done = set(futures)
            while not_done:
                done, not_done = wait(not_done, return_when=FIRST_COMPLETED)
                for fut in done:
                    it = futures[fut]
                    try:
                        on_result(fut.result())
                    except BrokenProcessPool:
                        broken.append(it)
        except BaseException:
            procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown() sets it to None
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
            raise
        pool.shutdown(wait=True)
        for it in broken:
            if it.item in retried:
                on_result(_died(it, "worker process died twice while running this item"))
            else:
                retried.add(it.item)
                pending.append(it)


def run_ray(
    items: Sequence[BatchItem],
    out_dir: str,
    runner: str,
    *,
    workers: int,
    on_result: OnResult,
    address: str | None = None,
) -> None:
    """Run items as Ray tasks: ``address=None`` starts a local Ray with ``workers`` CPUs; else joins a cluster."""
    try:
        import ray
    except ImportError:
        raise ConfigError("engine 'ray' needs Ray: pip install 'pbd[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        init_kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        env = {"env_vars": {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}
        pythonpath = os.environ.get("PYTHONPATH")
        if pythonpath:
            env["env_vars"]["PYTHONPATH"] = pythonpath
        if address:
            ray.init(address=address, runtime_env=env, **init_kw)
        else:
            ray.init(num_cpus=max(1, workers), runtime_env=env, **init_kw)
    remote = ray.remote(num_cpus=1, max_retries=1)(_run_item_task)
    refs = {remote.remote(it, out_dir, runner): it for it in items}
    try:
        waiting = list(refs)
        while waiting:
            done, waiting = ray.wait(waiting, num_returns=1)
            for ref in done:
                try:
                    on_result(ray.get(ref))
                except ray.exceptions.RayError as exc:
                    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                    on_result(_died(refs[ref], f"ray task failed: {first}"))
    except BaseException:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started_here:
            ray.shutdown()


ENGINES = ("local", "ray")
