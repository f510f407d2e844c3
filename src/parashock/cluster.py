"""The execution engine of long runs: in process, or on a Dask cluster.

Sweeps, the folds of a leave-out validation and the folds of ``derive
--intervals`` run their pieces in process by default; ``workers`` starts a local
dask.distributed cluster of that many single-threaded processes, ``scheduler``
submits to a running one by address. Dask is the optional extra
``parashock[distributed]``.
"""

from __future__ import annotations

from contextlib import contextmanager

from parashock.exceptions import OptionsError

__all__ = ["dask_client", "local_cluster", "run_all", "SCHEDULER_TIMEOUT"]

SCHEDULER_TIMEOUT = "10s"
"""How long to try reaching a scheduler given by address before giving up."""


def local_cluster(workers: int):
    """A local dask.distributed cluster of ``workers`` single-threaded processes.

    Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, so that freed memory
    goes back to the system at once; the batch solver frees and takes arrays of
    30-500 KiB at every step, and the pages faulted back cost 30 % of a sweep's time
    (1,430 against 2,020 cases/s on one worker). These workers keep glibc's own
    threshold, and Dask's other settings (one thread for OpenMP, MKL, OpenBLAS).
    """
    import dask
    from distributed import LocalCluster

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: never a clash with a running one
            silence_logs=50,
        )


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """A Dask client for ``workers`` local processes or ``scheduler``; None in process."""
    if scheduler is None and (workers is None or workers <= 1):
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise OptionsError(
            "--workers and --scheduler need Dask: pip install 'parashock[distributed]'"
        ) from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise OptionsError(
                f"--scheduler: cannot reach the Dask scheduler at {scheduler} ({exc})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = local_cluster(int(workers))
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def run_all(function, items, client=None, progress=None):
    """``[function(item) for item in items]``, in process or on the client's cluster.

    Results come back in the order of ``items``. ``progress`` is a tqdm bar (or
    None) updated as pieces finish.
    """
    items = list(items)
    if client is None:
        out = []
        for item in items:
            out.append(function(item))
            if progress is not None:
                progress.update(1)
        return out
    from distributed import as_completed

    futures = [client.submit(function, item, pure=False) for item in items]
    for _ in as_completed(futures):
        if progress is not None:
            progress.update(1)
    return [f.result() for f in futures]
