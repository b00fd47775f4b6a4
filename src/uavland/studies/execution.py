"""Where a study's tasks run: Dask's local schedulers or a ``dask.distributed`` cluster.

:func:`run_batches` calls ``function(batch, *args)`` once per batch of work items and hands
each result to ``on_done(batch, result)`` in this process as the batches finish, so the
process that started the study writes its rows (a cluster's workers need no file system in
common with it). ``scheduler``: "processes" (default, one process per core), "threads",
"synchronous" (in this process), or a ``dask.distributed.Client``.

"processes" runs on :func:`uavland.simulation.ensemble.process_pool`'s workers (forked from
simulate_many's warm fork server; without the main module from stdin or an unguarded script),
one task at a time each (Dask's ``chunksize`` 1: with its default of 6 a worker takes six
batches at once, and at a study's end one worker can still hold six while the other has none;
measured in docs/performance.md).

On a cluster a batch whose worker dies (a lost machine, ``kill -9``, the out-of-memory
killer) is run again on another worker by the scheduler. A batch that has killed every
worker it ran on (``distributed.scheduler.allowed-failures`` + 1 of them; Dask's default
allows 3 failures, so 4 workers) ends in ``KilledWorker``: its items are then run one task
each, one at a time, and an item that kills its workers on its own goes to
``on_lost(item, reason)``, which records it as failed, instead of being tried again.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Sequence
from typing import Any

from uavland.simulation.ensemble import process_pool

__all__ = ["LOST", "is_cluster", "batches", "compute", "run_batches"]

LOST = "worker_lost"  # the status of an item that killed every worker it ran on


def is_cluster(scheduler: Any) -> bool:
    """Whether ``scheduler`` is a ``dask.distributed.Client`` (or quacks like one)."""
    return all(hasattr(scheduler, name) for name in ("submit", "gather", "compute"))


def batches(items: Sequence, num_workers: int | None, batch_size: int | None) -> list[list]:
    """``items`` in batches of ``batch_size`` (default: about four batches per worker)."""
    workers = num_workers or os.cpu_count() or 1
    size = batch_size or max(1, math.ceil(len(items) / (4 * workers)))
    return [list(items[k : k + size]) for k in range(0, len(items), size)]


def compute(tasks: list, scheduler: Any, num_workers: int | None, progress: bool) -> tuple:
    """``dask.compute`` of delayed ``tasks`` on ``scheduler`` (a Client: on its cluster)."""
    import dask

    if is_cluster(scheduler):
        return tuple(scheduler.gather(scheduler.compute(tasks)))
    kwargs: dict[str, Any] = {"scheduler": scheduler}
    if num_workers is not None:
        kwargs["num_workers"] = num_workers
    with contextlib.ExitStack() as stack:
        if scheduler == "processes":
            workers = min(num_workers or os.cpu_count() or 1, max(1, len(tasks)))
            kwargs["pool"] = stack.enter_context(process_pool(workers))
            kwargs.pop("num_workers", None)
            stack.enter_context(dask.config.set(chunksize=1))
        if progress:
            from dask.diagnostics import ProgressBar

            stack.enter_context(ProgressBar())
        return dask.compute(*tasks, **kwargs)


def run_batches(
    function: Callable,
    work: list[list],
    args: tuple,
    *,
    scheduler: Any,
    num_workers: int | None,
    on_done: Callable[[list, Any], None],
    on_lost: Callable[[Any, str], None] | None = None,
    bar: bool = False,
) -> None:
    """``on_done(batch, function(batch, *args))`` for every batch of ``work``, in this process,
    in the order the batches finish; ``on_lost`` as in the module docstring (None: a
    ``KilledWorker`` is raised). bar: Dask's progress bar (local schedulers)."""
    if is_cluster(scheduler):
        _on_cluster(scheduler, function, work, args, on_done, on_lost)
        return
    import dask
    from dask.callbacks import Callback

    tasks = [
        dask.delayed(function)(batch, *args, dask_key_name=f"batch-{k}")
        for k, batch in enumerate(work)
    ]
    of_key = {task.key: batch for task, batch in zip(tasks, work, strict=True)}

    def posttask(key, result, dsk, state, worker_id):
        if key in of_key:
            on_done(of_key[key], result)

    with Callback(posttask=posttask):
        compute(tasks, scheduler, num_workers, bar)


def _on_cluster(client, function, work, args, on_done, on_lost) -> None:
    """The cluster path of :func:`run_batches`. ``KilledWorker`` only says that every worker a
    task was assigned to died, and a worker holds a few tasks at once: so the items of such a
    batch become suspects, run one at a time (one in flight), and only an item that kills its
    workers while it is the only suspect running is lost."""
    from collections import deque

    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    pending: dict = {}  # future -> (batch, whether it runs as the lone suspect)
    suspects: deque = deque()

    def submit(batch: list, alone: bool = False):
        future = client.submit(function, batch, *args, pure=False)
        pending[future] = (batch, alone)
        return future

    queue = as_completed([submit(batch) for batch in work])
    try:
        for future in queue:
            batch, alone = pending.pop(future)
            if future.status == "finished":
                on_done(batch, future.result())
            else:
                exc = future.exception()
                if not isinstance(exc, KilledWorker) or on_lost is None:
                    future.result()  # raises the worker's exception, with its traceback
                if alone:
                    on_lost(batch[0], lost_reason(exc.allowed_failures))
                else:
                    suspects.extend(batch)
            if suspects and not any(a for _, a in pending.values()):
                queue.add(submit([suspects.popleft()], alone=True))
    finally:
        if pending:
            client.cancel(list(pending))


def lost_reason(allowed_failures: int) -> str:
    """The message of an item that killed every worker it ran on."""
    return (
        f"every worker that ran it died ({allowed_failures + 1} workers; the cluster allows "
        f"{allowed_failures} failures, distributed.scheduler.allowed-failures); replay it "
        "alone to see why"
    )
