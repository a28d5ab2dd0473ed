"""Dask glue: the one place that knows about schedulers.

:func:`map_tasks` runs a picklable top-level function over a list of tasks and returns the
results in task order, so a study's numbers do not depend on where they ran: serially
(``workers = 0``), on a local cluster of ``workers`` single-threaded processes (the
default), or on an existing cluster (``scheduler = "tcp://HOST:PORT"``).  Randomness must
come with the tasks (seeds spawned per task by the caller), never from the worker.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence

from rings_payload.errors import RingsError


class SchedulerError(RingsError):
    """The Dask scheduler cannot be reached or used."""


@contextlib.contextmanager
def client_for(scheduler: str | None, workers: int):
    """A ``distributed.Client``: on ``scheduler`` if given, else on a new local cluster.

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler (``tcp://HOST:PORT``); empty or None: a new
        ``LocalCluster``.
    workers : int
        Worker processes of the local cluster (one thread each, bound to 127.0.0.1, the
        dashboard on any free port).

    Yields
    ------
    distributed.Client
        Closed on exit, with the local cluster if one was made.

    Raises
    ------
    SchedulerError
        ``scheduler`` cannot be reached within 10 s (or is not a valid address).
    """
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise SchedulerError(f"--scheduler {scheduler}: cannot connect ({e}); accepted: "
                                 "the address of a running dask scheduler, "
                                 "e.g. tcp://127.0.0.1:8786") from e
        try:
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", host="127.0.0.1")  # any free port:
    # the scheduler's HTTP server binds one even without a dashboard, 8787 by default, and a
    # busy 8787 (a user's own Dask dashboard) would otherwise fail the start
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def map_tasks(fn: Callable, tasks: Sequence, scheduler: str | None = None, workers: int = 2,
              progress: Callable[[int], None] | None = None) -> list:
    """``[fn(t) for t in tasks]``, in order, serially or on Dask (see module docstring).

    Parameters
    ----------
    fn : callable
        A picklable top-level function of one task.
    tasks : sequence
        The tasks (picklable).
    scheduler : str, optional
        Address of a running Dask scheduler; None: a local cluster, or serial.
    workers : int, optional
        Local worker processes; ``<= 0`` (and no ``scheduler``) runs serially in this
        process.
    progress : callable, optional
        Called with 1 as each task completes (in completion order on Dask).

    Returns
    -------
    list
        The results, in the order of ``tasks``.

    Raises
    ------
    SchedulerError
        ``scheduler`` cannot be reached.

    Notes
    -----
    On Dask the tasks are submitted with ``pure=False`` (every task runs, even two equal
    ones); an exception in a task is re-raised here by ``Future.result``.
    """
    if not scheduler and workers <= 0:
        out = []
        for t in tasks:
            out.append(fn(t))
            if progress:
                progress(1)
        return out
    from distributed import as_completed

    with client_for(scheduler, workers) as client:
        futures = client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(futures)
        for f in as_completed(futures):
            out[index[f.key]] = f.result()
            if progress:
                progress(1)
        return out
