"""One interface to run a study's work units: local processes, or a Dask cluster.

An :class:`Executor` takes a picklable function and a list of work items, runs them (in any
order, on any worker) and returns the results in the order of the items, calling a callback as
each one finishes. The work items carry everything they need (their own starts), so the results
depend on neither the executor nor the number of workers.

* :class:`LocalExecutor`: :class:`concurrent.futures.ProcessPoolExecutor` (``spawn``), one
  process per core by default; no set-up.
* :class:`InlineExecutor`: the calling process, one item after the other (``--workers 1``;
  debugging and profiling).
* :class:`DaskExecutor`: a running Dask ``distributed`` scheduler (optional extra
  ``study-dask``); the workers need this package installed. No scheduler of our own.
"""

from __future__ import annotations

import abc
import multiprocessing
import os
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

__all__ = ["DaskExecutor", "Executor", "InlineExecutor", "LocalExecutor", "make_executor"]

Done = Callable[[int, Any], None]


def _order(count: int, order: Sequence[int] | None) -> list[int]:
    order = list(range(count)) if order is None else list(order)
    if sorted(order) != list(range(count)):
        raise ValueError("order must be a permutation of the item indices")
    return order


class Executor(abc.ABC):
    """Runs work items and gathers their results in order.

    Attributes:
        name: Short description for logs (``local processes x2``, ``dask tcp://...``).
        workers: Number of items that can run at once.
    """

    name = "executor"
    workers = 1

    @abc.abstractmethod
    def run(self, fn: Callable[[Any], Any], items: Sequence[Any], on_done: Done | None = None,
            order: Sequence[int] | None = None) -> list[Any]:
        """``[fn(item) for item in items]``, computed by the executor's workers.

        Args:
            fn: A picklable (module-level) function of one item.
            items: Picklable work items.
            on_done: Called in the calling process as ``on_done(index, result)`` when item
                ``index`` finishes.
            order: Submission order (a permutation of the indices; e.g. the costliest
                first); the returned list is in item order regardless.
        """

    def close(self) -> None:  # noqa: B027 (optional hook: nothing to release by default)
        """Release the workers or the connection."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """Runs every item in the calling process, in submission order."""

    name = "inline (this process)"
    workers = 1

    def run(self, fn, items, on_done=None, order=None):  # noqa: D102
        results: list[Any] = [None] * len(items)
        for i in _order(len(items), order):
            results[i] = fn(items[i])
            if on_done is not None:
                on_done(i, results[i])
        return results


class LocalExecutor(Executor):
    """A pool of ``workers`` local processes (``spawn``: each imports numpy afresh).

    ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` default to 1 in the
    workers, so that the processes do not fight over the cores with BLAS threads.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self.name = f"local processes x{self.workers}"
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # inherited by the spawned workers
        self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                         mp_context=multiprocessing.get_context("spawn"))

    def run(self, fn, items, on_done=None, order=None):  # noqa: D102
        results: list[Any] = [None] * len(items)
        futures = {self._pool.submit(fn, items[i]): i for i in _order(len(items), order)}
        pending = set(futures)
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=futures.__getitem__):
                    i = futures[fut]
                    results[i] = fut.result()
                    if on_done is not None:
                        on_done(i, results[i])
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise
        return results

    def close(self) -> None:  # noqa: D102
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(Executor):
    """Submits the items to a Dask ``distributed`` scheduler at ``address``.

    Args:
        address: ``tcp://HOST:PORT`` of a running scheduler (``dask scheduler``, a
            ``LocalCluster``, a batch-system cluster, ...).
        timeout_s: Time to wait for the connection [s].
    """

    def __init__(self, address: str, timeout_s: float = 10.0) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise RuntimeError("--scheduler needs Dask distributed: pip install "
                               "'usv_control[study-dask]'") from None
        try:
            self._client = Client(address, timeout=f"{timeout_s}s", set_as_default=False)
        except OSError as exc:
            raise RuntimeError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
        threads = self._client.nthreads()
        self.workers = max(1, sum(threads.values()))
        self.name = f"dask {address} ({len(threads)} workers, {self.workers} threads)"

    def run(self, fn, items, on_done=None, order=None):  # noqa: D102
        from distributed import as_completed

        token = uuid.uuid4().hex[:8]
        order = _order(len(items), order)
        keys = {}
        futures = []
        for rank, i in enumerate(order):
            key = f"usv-study-{token}-{i}"
            keys[key] = i
            # higher priority runs first: keep the submission order on the scheduler too
            futures.append(self._client.submit(fn, items[i], key=key, pure=False,
                                               priority=len(order) - rank))
        results: list[Any] = [None] * len(items)
        try:
            for fut in as_completed(futures, loop=self._client.loop):
                i = keys[fut.key]
                results[i] = fut.result()
                if on_done is not None:
                    on_done(i, results[i])
        except BaseException:
            self._client.cancel(futures)
            raise
        return results

    def close(self) -> None:  # noqa: D102
        self._client.close()


def make_executor(scheduler: str | None = None, workers: int | None = None,
                  connect_timeout_s: float = 10.0) -> Executor:
    """The executor of the command line.

    Dask at ``scheduler`` if given (reached within ``connect_timeout_s``), else local
    processes (``workers`` of them, default one per core), inline for ``workers == 1``.
    """
    if scheduler:
        if not connect_timeout_s > 0.0:
            raise ValueError(f"--connect-timeout must be > 0 s, got {connect_timeout_s:g}")
        return DaskExecutor(scheduler, connect_timeout_s)
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    if workers == 1:
        return InlineExecutor()
    return LocalExecutor(workers)
